"""The DBC codec: sessions to CAN frames and back, through dbc/wheeltherm.dbc.

Frames are held column-wise (:class:`Frames`: times, IDs, lengths and the
payload as one little-endian 64-bit word per frame), so that packing,
unpacking, the AUTOSAR E2E profile 2 CRC and the alive-counter check run over
whole arrays, grouped by message ID. The bit layout of every message comes
from cantools' database; a message whose layout is not a set of plain
little-endian signals (big-endian, multiplexed) goes through cantools frame
by frame. :func:`decode_frame` decodes one frame (a live display's API).

Encoding (:func:`encode_session`)
    Periodic messages go out at their DBC ``GenMsgCycleTime`` from the first
    session instant, each value held from the latest session row. TPMS
    messages go out when the quantised reading changes, and at least once a
    second. Values are clamped into the signal's DBC range before packing
    (cantools would wrap them) and the clamps are counted.

Not available
    A NaN (optional channel not measured at that instant, or a column absent
    from a message that has other columns present) is sent as a raw value just
    outside the signal's DBC range (the raw extreme), which decodes back to
    NaN. A receiver that checks ranges, like the firmware, sees it as out of
    range. Two absences mean "nominal" instead and are sent as 0: ``yawRate``
    (the model does not use it) and ``TpmsStatus..`` (a sensor that sends a
    reading without a status is taken as OK).
"""

from __future__ import annotations

import bisect
import functools
import logging
import os
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import cantools
import numpy as np
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage
from cantools.database.can import Signal

from .errors import WheelthermError
from .session import CHANNELS, MAX_GAP_S, REQUIRED, Kind, Session, check_gap, grid, held, hold_index

log = logging.getLogger(__name__)

DBC_PATH = Path(__file__).resolve().parents[2] / "dbc" / "wheeltherm.dbc"
DBC_NAME = "dbc/wheeltherm.dbc"

E2E_SIGNALS = ("Crc", "AliveCounter")
TPMS_HEARTBEAT_S = 1.0
CLASSIC_MAX = 8  # payload bytes a Frames row holds

# Absent columns that mean "nominal" rather than "not available" (see module doc).
_ABSENT_AS_ZERO = {"yawRate"} | {f"TpmsStatus{c}" for c in ("FL", "FR", "RL", "RR")}


@functools.lru_cache(maxsize=4)
def _load_dbc_cached(path: str) -> Database:
    db = cantools.database.load_file(path)
    assert isinstance(db, Database)
    return db


def load_dbc(path: str | os.PathLike[str] | None = None) -> Database:
    return _load_dbc_cached(os.fspath(path) if path is not None else str(DBC_PATH))


def is_e2e(msg: DbcMessage) -> bool:
    return any(s.name == "Crc" for s in msg.signals)


def is_input(msg: DbcMessage) -> bool:
    """A message the model consumes (not validation sensors, not ECU outputs)."""
    return any(
        s.name in CHANNELS and CHANNELS[s.name].kind in (Kind.INPUT, Kind.TPMS)
        for s in msg.signals
    )


@functools.lru_cache(maxsize=4)
def _signals_by_name(db: Database) -> dict[str, Signal]:
    return {s.name: s for m in db.messages for s in m.signals}


def signal(name: str, dbc: Database | None = None) -> Signal:
    """The DBC signal of that name (KeyError if there is none)."""
    return _signals_by_name(dbc if dbc is not None else load_dbc())[name]


def _data_signals(msg: DbcMessage) -> list[Signal]:
    return [s for s in msg.signals if s.name not in E2E_SIGNALS]


def _raw_limits(sig: Signal) -> tuple[int, int]:
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def _phys(sig: Signal, raw: np.ndarray | int) -> np.ndarray:
    return np.asarray(raw, dtype=np.float64) * float(sig.scale) + float(sig.offset)


def not_available_raw(sig: Signal) -> int | None:
    """The raw value that stands for "not available": an extreme outside the DBC range."""
    lo, hi = _raw_limits(sig)
    half = float(sig.scale) / 2
    for raw in (hi, lo):
        v = float(_phys(sig, raw))
        if (sig.maximum is not None and v > sig.maximum + half) or (
            sig.minimum is not None and v < sig.minimum - half
        ):
            return raw
    return None


# --- roles of a frame ID -------------------------------------------------------------


@dataclass(frozen=True)
class Role:
    """What a frame ID is to wheeltherm: looked up once per ID, not per frame."""

    msg: DbcMessage
    input: bool  # consumed by the model
    e2e: bool  # carries Crc and AliveCounter
    decoded: bool  # has session channels

    @property
    def length(self) -> int:
        return int(self.msg.length)


@functools.lru_cache(maxsize=4)
def roles(db: Database) -> dict[tuple[int, bool], Role]:
    """(frame ID, extended) -> Role for every message of the DBC."""
    return {
        (m.frame_id, bool(m.is_extended_frame)): Role(
            m, is_input(m), is_e2e(m), any(s.name in CHANNELS for s in m.signals))
        for m in db.messages
    }


def role_of(db: Database, frame_id: int, extended: bool = False) -> Role | None:
    return roles(db).get((int(frame_id), bool(extended)))


# --- frames, column-wise ---------------------------------------------------------------


class Frames:
    """CAN frames as columns. ``data`` holds payload byte i in bits 8i..8i+7.

    Behaves as a sequence of :class:`can.Message` (index, iterate, len) so
    that code written for python-can keeps working; the fast paths use the
    columns. ``channel`` indexes ``channels`` (the python-can channel of the
    frame, None for "not said").
    """

    __slots__ = ("t", "ids", "dlc", "data", "ext", "channel", "channels")

    def __init__(self, t: np.ndarray, ids: np.ndarray, dlc: np.ndarray, data: np.ndarray,
                 ext: np.ndarray | None = None, channel: np.ndarray | None = None,
                 channels: Sequence[Any] = (None,)) -> None:
        n = len(t)
        self.t = np.asarray(t, dtype=np.float64)
        self.ids = np.asarray(ids, dtype=np.uint32)
        self.dlc = np.asarray(dlc, dtype=np.uint8)
        self.data = np.asarray(data, dtype="<u8")
        self.ext = np.zeros(n, dtype=bool) if ext is None else np.asarray(ext, dtype=bool)
        self.channel = np.zeros(n, dtype=np.uint8) if channel is None else np.asarray(channel, dtype=np.uint8)
        self.channels = list(channels)

    @classmethod
    def empty(cls) -> Frames:
        z = np.zeros(0)
        return cls(z, z, z, z)

    @classmethod
    def from_messages(cls, msgs: Iterable[can.Message]) -> Frames:
        """Data frames only; payloads longer than 8 bytes are cut to 8 (no DBC message is longer)."""
        if isinstance(msgs, Frames):
            return msgs
        msgs = [m for m in msgs if not m.is_error_frame and not m.is_remote_frame]
        n = len(msgs)
        buf = bytearray(8 * n)
        dlc = np.zeros(n, dtype=np.uint8)
        chans: dict[Any, int] = {}
        chan = np.zeros(n, dtype=np.uint8)
        for i, m in enumerate(msgs):
            d = bytes(m.data[:CLASSIC_MAX])
            buf[8 * i: 8 * i + len(d)] = d
            dlc[i] = len(d)
            key = m.channel
            if key not in chans:
                chans[key] = len(chans)
            chan[i] = chans[key]
        names = [None] * max(len(chans), 1)
        for key, i in chans.items():
            names[i] = key
        return cls(np.array([m.timestamp for m in msgs], dtype=np.float64),
                   np.array([m.arbitration_id for m in msgs], dtype=np.uint32), dlc,
                   np.frombuffer(bytes(buf), dtype="<u8").copy(),
                   np.array([m.is_extended_id for m in msgs], dtype=bool), chan, names)

    def __len__(self) -> int:
        return int(self.t.size)

    def message(self, i: int) -> can.Message:
        return can.Message(timestamp=float(self.t[i]), arbitration_id=int(self.ids[i]),
                           is_extended_id=bool(self.ext[i]), data=self.payload(i),
                           channel=self.channels[int(self.channel[i])])

    def payload(self, i: int) -> bytes:
        return int(self.data[i]).to_bytes(8, "little")[: int(self.dlc[i])]

    def __iter__(self) -> Iterator[can.Message]:
        for i in range(len(self)):
            yield self.message(i)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, (int, np.integer)):
            return self.message(int(key) if key >= 0 else len(self) + int(key))
        return self.take(key)

    def take(self, key: Any) -> Frames:
        """Rows by slice, index array or mask, as the same type."""
        out = type(self).__new__(type(self))
        # an index array by np.take: several times faster than indexing with it
        by_index = isinstance(key, np.ndarray) and key.dtype.kind in "iu"
        for name in Frames.__slots__:
            if name == "channels":
                out.channels = list(self.channels)
            elif by_index:
                setattr(out, name, np.take(getattr(self, name), key, axis=0))
            else:
                setattr(out, name, getattr(self, name)[key])
        self._copy_extra(out, key)
        return out

    def _copy_extra(self, out: Frames, key: Any) -> None:
        """Subclasses with more columns take them here."""

    def us(self) -> np.ndarray:
        """Timestamps as integer microseconds (as the firmware parses them)."""
        return np.rint(self.t * 1e6).astype(np.int64)

    def byte_matrix(self) -> np.ndarray:
        """Payload bytes as an (n, 8) uint8 array."""
        return self.data.view(np.uint8).reshape(-1, 8)

    @staticmethod
    def concat(parts: Sequence[Frames]) -> Frames:
        parts = [p for p in parts if len(p)] or list(parts[:1]) or [Frames.empty()]
        names: list[Any] = []
        remap: list[np.ndarray] = []
        for p in parts:
            m = []
            for c in p.channels:
                if c not in names:
                    names.append(c)
                m.append(names.index(c))
            remap.append(np.asarray(m, dtype=np.uint8))
        return Frames(np.concatenate([p.t for p in parts]), np.concatenate([p.ids for p in parts]),
                      np.concatenate([p.dlc for p in parts]), np.concatenate([p.data for p in parts]),
                      np.concatenate([p.ext for p in parts]),
                      np.concatenate([r[p.channel] for p, r in zip(parts, remap)]), names or [None])


# --- bit layout ---------------------------------------------------------------------


def _simple_layout(msg: DbcMessage) -> bool:
    return msg.length <= CLASSIC_MAX and not msg.is_multiplexed() and all(
        s.byte_order == "little_endian" and s.start + s.length <= 64 for s in msg.signals)


def unpack(msg: DbcMessage, sig: Signal, data: np.ndarray) -> np.ndarray:
    """Raw integers of one signal from payload words (layout as cantools reads it)."""
    raw = ((data >> np.uint64(sig.start)) & np.uint64((1 << sig.length) - 1)).astype(np.int64)
    if sig.is_signed:
        top = 1 << (sig.length - 1)
        raw = np.where(raw >= top, raw - (1 << sig.length), raw)
    return raw


def pack(msg: DbcMessage, raws: dict[str, np.ndarray], n: int) -> np.ndarray:
    """Payload words of ``n`` frames from raw integers per signal (absent signals 0)."""
    if not _simple_layout(msg):
        return _pack_slow(msg, raws, n)
    out = np.zeros(n, dtype="<u8")
    for s in msg.signals:
        if s.name in raws:
            v = np.asarray(raws[s.name], dtype=np.int64) & ((1 << s.length) - 1)
            out |= v.astype(np.uint64) << np.uint64(s.start)
    return out


def _pack_slow(msg: DbcMessage, raws: dict[str, np.ndarray], n: int) -> np.ndarray:
    cols = {k: np.asarray(v).tolist() for k, v in raws.items()}
    out = np.zeros(n, dtype="<u8")
    for i in range(n):
        values = {s.name: cols[s.name][i] if s.name in cols else 0 for s in msg.signals}
        payload = msg.encode(values, scaling=False, padding=False, strict=False)
        out[i] = int.from_bytes(bytes(payload[:CLASSIC_MAX]).ljust(8, b"\0"), "little")
    return out


def unpack_signal(msg: DbcMessage, sig: Signal, data: np.ndarray) -> np.ndarray:
    """Raw integers of one signal, whatever the message's layout."""
    if _simple_layout(msg):
        return unpack(msg, sig, data)
    return _unpack_all(msg, data, [sig.name])[sig.name]


def _unpack_all(msg: DbcMessage, data: np.ndarray, names: Iterable[str]) -> dict[str, np.ndarray]:
    if _simple_layout(msg):
        return {s.name: unpack(msg, s, data) for s in msg.signals if s.name in names}
    wanted = set(names)
    out: dict[str, list[int]] = {n: [] for n in wanted}
    for word in data.tolist():
        decoded = msg.decode(int(word).to_bytes(8, "little")[: msg.length], decode_choices=False,
                             scaling=False)
        for n in wanted:
            out[n].append(int(decoded[n]))  # type: ignore[arg-type]
    return {n: np.asarray(v, dtype=np.int64) for n, v in out.items()}


# --- AUTOSAR E2E profile 2 -----------------------------------------------------------


def _crc8_h2f_table() -> np.ndarray:
    """CRC-8 polynomial 0x2F (AUTOSAR CRC8H2F), MSB first, one entry per byte value."""
    table = np.zeros(256, dtype=np.uint8)
    for b in range(256):
        crc = b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[b] = crc
    return table


_CRC_TABLE = _crc8_h2f_table()


def profile2_crc(data: np.ndarray, length: int, data_id: int) -> np.ndarray:
    """E2E profile 2 CRC of many payloads at once: CRC8H2F over bytes 1..length-1
    and the data ID (what cantools' compute_profile2_crc does for one)."""
    b = data.view(np.uint8).reshape(-1, 8)
    crc = np.full(len(data), 0xFF, dtype=np.uint8)
    for i in range(1, length):
        crc = np.take(_CRC_TABLE, crc ^ b[:, i])
    crc = np.take(_CRC_TABLE, crc ^ np.uint8(data_id & 0xFF))
    return crc ^ np.uint8(0xFF)


def counter_jumps(counter: np.ndarray, step: int = 1) -> int:
    """Alive-counter values that do not follow the one before by ``step`` (mod 16)."""
    if counter.size < 2:
        return 0
    return int(np.count_nonzero(counter[1:] != (counter[:-1] + step) % 16))


# --- encoding -------------------------------------------------------------------


@dataclass
class EncodeStats:
    frames: int = 0
    clamped: Counter[str] = field(default_factory=Counter)
    not_available: Counter[str] = field(default_factory=Counter)
    skipped: Counter[str] = field(default_factory=Counter)  # frames with an unsendable NaN


def to_raw(
    sig: Signal, values: np.ndarray, stats: EncodeStats
) -> tuple[np.ndarray, np.ndarray]:
    """Raw integers for physical values, clamped into the DBC range, NaN as the
    not-available code; and a mask of instants that cannot be sent."""
    lo_raw, hi_raw = _raw_limits(sig)
    nan = ~np.isfinite(values)
    lo = sig.minimum if sig.minimum is not None else float(_phys(sig, lo_raw))
    hi = sig.maximum if sig.maximum is not None else float(_phys(sig, hi_raw))
    finite = np.where(nan, lo, values)
    clamped = (finite < lo) | (finite > hi)
    if np.any(clamped):
        stats.clamped[sig.name] += int(np.count_nonzero(clamped))
    raw = np.rint((np.clip(finite, lo, hi) - float(sig.offset)) / float(sig.scale))
    raw = np.clip(raw, lo_raw, hi_raw).astype(np.int64)
    unsendable = np.zeros(values.shape, dtype=bool)
    if np.any(nan):
        marker = not_available_raw(sig)
        if marker is None:
            unsendable = nan
        else:
            raw[nan] = marker
            stats.not_available[sig.name] += int(np.count_nonzero(nan))
    return raw, unsendable


def _send_times(msg: DbcMessage, session: Session) -> np.ndarray:
    period = msg.cycle_time / 1000.0
    return grid(float(session.time[0]), float(session.time[-1]), 1.0 / period)


def _tpms_rows(raws: list[np.ndarray], t: np.ndarray) -> np.ndarray:
    """Rows where the quantised TPMS reading changed, plus a heartbeat at least every second."""
    stacked = np.stack(raws, axis=1)
    changed = np.ones(len(t), dtype=bool)
    changed[1:] = np.any(stacked[1:] != stacked[:-1], axis=1)
    # Between two changes the heartbeats depend only on the last row sent:
    # walk the stretches of a second or more without a change, not every row.
    change_rows = np.flatnonzero(changed)
    due = TPMS_HEARTBEAT_S - 1e-9
    ends = np.append(change_rows[1:], len(t))
    span_end_t = np.append(t[change_rows[1:]], np.inf)
    long_gaps = np.flatnonzero(span_end_t - t[change_rows] >= due)
    keep = [change_rows]
    tl = t.tolist()
    for g in long_gaps.tolist():
        last, stop = tl[int(change_rows[g])], int(ends[g])
        r = int(change_rows[g]) + 1
        beats = []
        while r < stop:
            r = bisect.bisect_left(tl, last + due, r, stop)
            # the row-by-row test decides at the rows next to the guess
            while r > 0 and tl[r - 1] - last >= due and r - 1 > (beats[-1] if beats else int(change_rows[g])):
                r -= 1
            while r < stop and not tl[r] - last >= due:
                r += 1
            if r >= stop:
                break
            beats.append(r)
            last = tl[r]
            r += 1
        keep.append(np.asarray(beats, dtype=np.int64))
    return np.unique(np.concatenate(keep))


def encode_session(
    session: Session,
    dbc: Database | None = None,
    *,
    epoch: float = 0.0,
    predictions: bool = True,
    stats: EncodeStats | None = None,
    max_gap_s: float | None = MAX_GAP_S,
) -> Frames:
    """Encode a session as the frames a car (and, with predictions, the ECU) would
    send, sorted by time (then ID). Frame timestamps are session time + ``epoch``.
    ``stats`` (if given) is filled with frame, clamp and not-available counts;
    clamps are also logged. A gap between session rows longer than
    ``max_gap_s`` is bad input (see :func:`wheeltherm.session.check_gap`)."""
    db = dbc if dbc is not None else load_dbc()
    st = stats if stats is not None else EncodeStats()
    if max_gap_s is not None:
        check_gap(session, max_gap_s)
    parts: list[Frames] = []
    for msg in db.messages:
        sigs = _data_signals(msg)
        present = [s for s in sigs if s.name in session.channels]
        if not present or msg.cycle_time in (None, 0):
            continue
        e2e = is_e2e(msg)
        if e2e and not predictions:
            continue
        tpms = CHANNELS[present[0].name].kind is Kind.TPMS
        if tpms:
            t = session.time
            cols = {s.name: session[s.name] for s in present}
        else:
            t = _send_times(msg, session)
            idx = hold_index(session.time, t)
            cols = {s.name: held(session[s.name], idx) for s in present}
        raws: dict[str, np.ndarray] = {}
        bad = np.zeros(len(t), dtype=bool)
        for s in sigs:
            if s.name in cols:
                values = cols[s.name]
            elif s.name in _ABSENT_AS_ZERO:
                values = np.zeros(len(t))
            else:
                values = np.full(len(t), np.nan)
            raws[s.name], unsendable = to_raw(s, values, st)
            bad |= unsendable
        rows = _tpms_rows(list(raws.values()), t) if tpms else np.arange(len(t))
        if np.any(bad[rows]):
            st.skipped[msg.name] += int(np.count_nonzero(bad[rows]))
            rows = rows[~bad[rows]]
        n = rows.size
        sel = {k: v[rows] for k, v in raws.items()}
        if e2e:
            sel["Crc"] = np.zeros(n, dtype=np.int64)
            sel["AliveCounter"] = np.arange(n, dtype=np.int64) % 16
        data = pack(msg, sel, n)
        if e2e:
            data = (data & ~np.uint64(0xFF)) | profile2_crc(data, msg.length, msg.frame_id & 0xFF).astype(np.uint64)
        parts.append(Frames(t[rows] + epoch, np.full(n, msg.frame_id), np.full(n, msg.length), data,
                            np.full(n, bool(msg.is_extended_frame))))
    frames = Frames.concat(parts)
    order = np.lexsort((frames.ids, frames.t))
    frames = frames.take(order)
    st.frames += len(frames)
    for name, n in st.clamped.items():
        log.warning("%s: %d values clamped into the DBC range", name, n)
    for name, n in st.skipped.items():
        log.warning("%s: %d frames not sent (a value with no not-available code)", name, n)
    return frames


def session_to_frames(session: Session, dbc: Database | None = None, **kw: Any) -> list[can.Message]:
    """:func:`encode_session` as a list of python-can messages."""
    return list(encode_session(session, dbc, **kw))


def input_frames(frames: Iterable[can.Message] | Frames, dbc: Database) -> Frames:
    """The frames of input messages: what goes to the firmware."""
    f = Frames.from_messages(frames)
    return f.take(_role_mask(f, dbc, lambda r: r.input))


def _role_mask(f: Frames, dbc: Database, pred: Any) -> np.ndarray:
    mask = np.zeros(len(f), dtype=bool)
    for (fid, ext), role in roles(dbc).items():
        if pred(role):
            mask |= (f.ids == fid) & (f.ext == ext)
    return mask


# --- decoding -------------------------------------------------------------------


@dataclass
class DecodeStats:
    frames: Counter[str] = field(default_factory=Counter)  # per DBC message name
    crc_errors: int = 0
    counter_errors: int = 0
    bad_length: int = 0
    out_of_range: Counter[str] = field(default_factory=Counter)
    trimmed_s: float = 0.0  # dropped from the start until every required channel had a value

    def summary(self) -> str:
        return (
            f"{self.crc_errors} CRC errors, {self.counter_errors} alive-counter jumps, "
            f"{self.bad_length} frames shorter than their message, "
            f"{sum(self.out_of_range.values())} values outside the DBC range"
        )


def _dbc_message(db: Database, frame: can.Message) -> DbcMessage | None:
    role = role_of(db, frame.arbitration_id, frame.is_extended_id)
    return role.msg if role is not None else None


def physical(sig: Signal, raw: np.ndarray) -> np.ndarray:
    """Physical values of raw integers, NaN for the not-available code."""
    values = _phys(sig, raw)
    marker = not_available_raw(sig)
    if marker is not None:
        values[raw == marker] = np.nan
    return values


@dataclass
class FrameCheck:
    """One decoded frame: signal values and the E2E verdict (None where the message has no E2E)."""

    name: str
    values: dict[str, float]
    crc_ok: bool | None
    counter: int | None


def decode_frame(frame: can.Message, dbc: Database | None = None) -> FrameCheck | None:
    """Decode one frame (None if the DBC does not know it or it is too short)."""
    db = dbc if dbc is not None else load_dbc()
    role = role_of(db, frame.arbitration_id, frame.is_extended_id)
    if role is None or len(frame.data) < role.length or frame.is_error_frame or frame.is_remote_frame:
        return None
    word = np.array([int.from_bytes(bytes(frame.data[:8]).ljust(8, b"\0"), "little")], dtype="<u8")
    raws = _unpack_all(role.msg, word, [s.name for s in role.msg.signals])
    values = {s.name: float(physical(s, raws[s.name])[0]) for s in _data_signals(role.msg)}
    crc_ok = counter = None
    if role.e2e:
        crc_ok = bool(profile2_crc(word, role.length, role.msg.frame_id & 0xFF)[0] == (word[0] & 0xFF))
        counter = int(raws["AliveCounter"][0])
    return FrameCheck(role.msg.name, values, crc_ok, counter)


def frames_to_session(
    frames: Iterable[can.Message] | Frames,
    dbc: Database | None = None,
    *,
    source: str = "<frames>",
    rate_hz: float = 100.0,
    t0: float | None = None,
    require_inputs: bool = True,
    stats: DecodeStats | None = None,
    counter_step: int = 1,
    max_gap_s: float | None = MAX_GAP_S,
) -> Session:
    """Decode frames into a session on a ``rate_hz`` grid, every channel sample-and-hold.

    Session time is frame time minus ``t0`` (default: the first input frame,
    or the first frame of the DBC if there is no input). With
    ``require_inputs`` every required channel must be in the frames, and the
    start is trimmed to the first instant all of them have a value. Output
    frames are checked for CRC and alive counter (counted in ``stats``);
    ``counter_step`` is how far the counter moves between two frames given
    (more than 1 where only every n-th frame of each message was kept). Frame times
    more than ``max_gap_s`` apart are bad input: the grid would hold the
    values over the gap (and an absurd timestamp would ask for terabytes).
    """
    db = dbc if dbc is not None else load_dbc()
    st = stats if stats is not None else DecodeStats()
    f = Frames.from_messages(frames)
    if max_gap_s is not None and len(f) > 1:
        ts = np.sort(f.t[_role_mask(f, db, lambda r: True)])
        steps = np.diff(ts)
        if steps.size and steps.max() > max_gap_s:
            i = int(np.argmax(steps))
            raise WheelthermError(source, None, "timestamp",
                                  f"a gap of {steps[i]:.6g} s after frame time {ts[i]:.6f} "
                                  f"(more than {max_gap_s:g} s; --max-gap sets the limit)")
    decoded: list[tuple[DbcMessage, np.ndarray, np.ndarray]] = []  # (message, sorted times, payloads)
    first_input: float | None = None
    first_any: float | None = None
    end: float | None = None
    for (fid, ext), role in roles(db).items():
        sel = np.flatnonzero((f.ids == fid) & (f.ext == ext))
        if sel.size == 0:
            continue
        short = f.dlc[sel] < role.length
        if np.any(short):
            st.bad_length += int(np.count_nonzero(short))
            sel = sel[~short]
            if sel.size == 0:
                continue
        data = f.data[sel]
        t = f.t[sel]
        msg = role.msg
        if role.length < CLASSIC_MAX:
            data = data & np.uint64((1 << (8 * role.length)) - 1)
        if role.e2e:
            crc = profile2_crc(data, role.length, msg.frame_id & 0xFF)
            st.crc_errors += int(np.count_nonzero(crc != (data & np.uint64(0xFF)).astype(np.uint8)))
            st.counter_errors += counter_jumps(((data >> np.uint64(8)) & np.uint64(0xF)).astype(np.int64),
                                               counter_step)
        st.frames[msg.name] += int(sel.size)
        tmin = float(t.min())
        first_any = tmin if first_any is None else min(first_any, tmin)
        if role.input:
            first_input = tmin if first_input is None else min(first_input, tmin)
        if not role.decoded:
            continue
        tmax = float(t.max())
        end = tmax if end is None else max(end, tmax)
        order = np.argsort(t, kind="stable")
        decoded.append((msg, t[order], data[order]))

    if st.crc_errors or st.counter_errors:
        log.warning(
            "%s: %d CRC errors, %d alive-counter jumps in output frames",
            source, st.crc_errors, st.counter_errors,
        )
    if st.bad_length:
        log.warning("%s: %d frames shorter than their DBC message, skipped", source, st.bad_length)
    if first_any is None:
        raise WheelthermError(source, None, None, f"no frames of {DBC_NAME}")
    origin = t0 if t0 is not None else (first_input if first_input is not None else first_any)
    end = end if end is not None else first_any

    def signals_of(msg: DbcMessage) -> list[Signal]:
        return [s for s in _data_signals(msg) if s.name in CHANNELS]

    start = origin
    if require_inputs:
        where = {s.name: (msg, s, t_arr, data) for msg, t_arr, data in decoded for s in signals_of(msg)}
        for name in REQUIRED:
            if name == "time":
                continue
            if name not in where:
                raise WheelthermError(source, None, name, "required channel not in the log")
            msg, sig, t_arr, data = where[name]
            finite = np.flatnonzero(np.isfinite(physical(sig, unpack_signal(msg, sig, data))))
            if finite.size == 0:
                raise WheelthermError(source, None, name, "required channel never has a value")
            start = max(start, float(t_arr[finite[0]]))
    # Keep the grid phase at origin + k/rate so that trimmed sessions stay on it.
    k0 = int(np.ceil((start - origin) * rate_hz - 1e-6))
    t_grid = grid(origin + k0 / rate_hz, end, rate_hz)
    st.trimmed_s = k0 / rate_hz if start > origin else 0.0
    if st.trimmed_s:
        log.info("%s: first %.2f s dropped until every required channel had a value",
                 source, st.trimmed_s)
    # One signal at a time onto the grid: the decoded values of all never coexist.
    chans: dict[str, np.ndarray] = {}
    while decoded:
        msg, t_arr, data = decoded.pop(0)
        idx = hold_index(t_arr, t_grid)
        for sig in signals_of(msg):
            values = physical(sig, unpack_signal(msg, sig, data))
            outside = (values < (sig.minimum if sig.minimum is not None else -np.inf)) | (
                values > (sig.maximum if sig.maximum is not None else np.inf)
            )
            if np.any(outside):
                st.out_of_range[sig.name] += int(np.count_nonzero(outside))
            chans[sig.name] = held(values, idx)
    for name, n in st.out_of_range.items():
        log.warning("%s: %s: %d values outside the DBC range", source, name, n)
    return Session(t_grid - origin, chans, source=source)
