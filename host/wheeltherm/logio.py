"""Sessions to CAN frames and back, through dbc/wheeltherm.dbc; CAN log files
through python-can's readers and writers.

Encoding (:func:`session_to_frames`)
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

Reading logs (:func:`read_log`)
    ``.log`` (candump -l), ``.asc``, ``.blf``, ``.trc``. Error frames, remote
    frames and IDs the DBC does not know are skipped and counted. candump
    lines are checked with a strict pattern before python-can parses them,
    and every parse failure of a text log names its line. A truncated file
    (BLF shorter than its header says, ASC without its closing
    ``End TriggerBlock``) does not raise: the result has ``partial=True`` and
    ``partial_reason`` says where it broke; the frames read before are kept.
"""

from __future__ import annotations

import functools
import logging
import os
import re
import struct
import tempfile
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import can
import cantools
import numpy as np
from cantools.autosar.end_to_end import compute_profile2_crc
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage
from cantools.database.can import Signal

from .errors import WheelthermError
from .session import CHANNELS, REQUIRED, Kind, Session, check_new, commit_temp, grid, hold

log = logging.getLogger(__name__)

DBC_PATH = Path(__file__).resolve().parents[2] / "dbc" / "wheeltherm.dbc"
DBC_NAME = "dbc/wheeltherm.dbc"

E2E_SIGNALS = ("Crc", "AliveCounter")
TPMS_HEARTBEAT_S = 1.0

# Absent columns that mean "nominal" rather than "not available" (see module doc).
_ABSENT_AS_ZERO = {"yawRate"} | {f"TpmsStatus{c}" for c in ("FL", "FR", "RL", "RR")}

LOG_SUFFIXES = (".log", ".asc", ".blf", ".trc")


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


def input_frames(frames: Iterable[can.Message], dbc: Database) -> list[can.Message]:
    """The frames of input messages: what goes to the firmware."""
    out = []
    for f in frames:
        msg = _dbc_message(dbc, f)
        if msg is not None and is_input(msg):
            out.append(f)
    return out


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
    keep: list[int] = []
    last_sent = -np.inf
    for i in range(len(t)):
        if changed[i] or t[i] - last_sent >= TPMS_HEARTBEAT_S - 1e-9:
            keep.append(i)
            last_sent = t[i]
    return np.array(keep, dtype=np.int64)


def session_to_frames(
    session: Session,
    dbc: Database | None = None,
    *,
    epoch: float = 0.0,
    predictions: bool = True,
    stats: EncodeStats | None = None,
) -> list[can.Message]:
    """Encode a session as the frames a car (and, with predictions, the ECU) would send.

    Frame timestamps are session time + ``epoch``. ``stats`` (if given) is filled
    with frame, clamp and not-available counts; clamps are also logged.
    """
    db = dbc if dbc is not None else load_dbc()
    st = stats if stats is not None else EncodeStats()
    out: list[tuple[float, int, can.Message]] = []
    for msg in db.messages:
        sigs = _data_signals(msg)
        present = [s for s in sigs if s.name in session.channels]
        if not present or msg.cycle_time in (None, 0):
            continue
        if is_e2e(msg) and not predictions:
            continue
        if CHANNELS[present[0].name].kind is Kind.TPMS:
            t = session.time
            cols = {s.name: session[s.name] for s in present}
        else:
            t = _send_times(msg, session)
            cols = {s.name: hold(session.time, session[s.name], t) for s in present}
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
        rows = (
            _tpms_rows(list(raws.values()), t)
            if CHANNELS[present[0].name].kind is Kind.TPMS
            else np.arange(len(t))
        )
        if np.any(bad[rows]):
            st.skipped[msg.name] += int(np.count_nonzero(bad[rows]))
            rows = rows[~bad[rows]]
        out.extend(_encode_rows(msg, raws, t, rows, epoch))
    out.sort(key=lambda x: (x[0], x[1]))
    frames = [m for _, _, m in out]
    st.frames += len(frames)
    for name, n in st.clamped.items():
        log.warning("%s: %d values clamped into the DBC range", name, n)
    for name, n in st.skipped.items():
        log.warning("%s: %d frames not sent (a value with no not-available code)", name, n)
    return frames


def _encode_rows(
    msg: DbcMessage, raws: dict[str, np.ndarray], t: np.ndarray, rows: np.ndarray, epoch: float
) -> Iterator[tuple[float, int, can.Message]]:
    e2e = is_e2e(msg)
    data_id = msg.frame_id & 0xFF
    names = list(raws)
    columns = [raws[n].tolist() for n in names]
    for k, i in enumerate(rows.tolist()):
        values: dict[str, int] = {n: col[i] for n, col in zip(names, columns)}
        if e2e:
            values["Crc"] = 0
            values["AliveCounter"] = k % 16
        payload = bytearray(msg.encode(values, scaling=False, padding=False, strict=False))
        if e2e:
            crc = compute_profile2_crc(bytes(payload), data_id)
            assert crc is not None
            payload[0] = crc
        ts = float(t[i]) + epoch
        yield ts, msg.frame_id, can.Message(
            timestamp=ts,
            arbitration_id=msg.frame_id,
            is_extended_id=msg.is_extended_frame,
            data=bytes(payload),
        )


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
    try:
        msg = db.get_message_by_frame_id(frame.arbitration_id)
    except KeyError:
        return None
    return msg if msg.is_extended_frame == frame.is_extended_id else None


def frames_to_session(
    frames: Iterable[can.Message],
    dbc: Database | None = None,
    *,
    source: str = "<frames>",
    rate_hz: float = 100.0,
    t0: float | None = None,
    require_inputs: bool = True,
    stats: DecodeStats | None = None,
) -> Session:
    """Decode frames into a session on a ``rate_hz`` grid, every channel sample-and-hold.

    Session time is frame time minus ``t0`` (default: the first input frame,
    or the first frame of the DBC if there is no input). With
    ``require_inputs`` every required channel must be in the frames, and the
    start is trimmed to the first instant all of them have a value. Output
    frames are checked for CRC and alive counter (counted in ``stats``).
    """
    db = dbc if dbc is not None else load_dbc()
    st = stats if stats is not None else DecodeStats()
    times: dict[str, list[float]] = {}
    raws: dict[str, list[dict[str, int]]] = {}
    last_counter: dict[int, int] = {}
    first_input: float | None = None
    first_any: float | None = None
    for fr in frames:
        msg = _dbc_message(db, fr)
        if msg is None or fr.is_error_frame or fr.is_remote_frame:
            continue
        if len(fr.data) < msg.length:
            st.bad_length += 1
            continue
        data = bytes(fr.data[: msg.length])
        if is_e2e(msg):
            if compute_profile2_crc(data, msg.frame_id & 0xFF) != data[0]:
                st.crc_errors += 1
            counter = data[1] & 0x0F
            prev = last_counter.get(msg.frame_id)
            if prev is not None and counter != (prev + 1) % 16:
                st.counter_errors += 1
            last_counter[msg.frame_id] = counter
        st.frames[msg.name] += 1
        first_any = fr.timestamp if first_any is None else min(first_any, fr.timestamp)
        if is_input(msg):
            first_input = fr.timestamp if first_input is None else min(first_input, fr.timestamp)
        if not any(s.name in CHANNELS for s in msg.signals):
            continue
        decoded = msg.decode(data, decode_choices=False, scaling=False)
        times.setdefault(msg.name, []).append(fr.timestamp)
        raws.setdefault(msg.name, []).append(decoded)  # type: ignore[arg-type]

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
    end = max(max(ts) for ts in times.values()) if times else first_any

    channel_series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, ts in times.items():
        msg = db.get_message_by_name(name)
        t_arr = np.asarray(ts)
        order = np.argsort(t_arr, kind="stable")
        t_arr = t_arr[order]
        for sig in _data_signals(msg):
            if sig.name not in CHANNELS:
                continue
            raw = np.array([r[sig.name] for r in raws[name]], dtype=np.int64)[order]
            values = _phys(sig, raw)
            marker = not_available_raw(sig)
            if marker is not None:
                values[raw == marker] = np.nan
            outside = (values < (sig.minimum if sig.minimum is not None else -np.inf)) | (
                values > (sig.maximum if sig.maximum is not None else np.inf)
            )
            if np.any(outside):
                st.out_of_range[sig.name] += int(np.count_nonzero(outside))
            channel_series[sig.name] = (t_arr, values)

    for name, n in st.out_of_range.items():
        log.warning("%s: %s: %d values outside the DBC range", source, name, n)
    start = origin
    if require_inputs:
        for name in REQUIRED:
            if name == "time":
                continue
            if name not in channel_series:
                raise WheelthermError(source, None, name, "required channel not in the log")
            t_arr, values = channel_series[name]
            finite = np.flatnonzero(np.isfinite(values))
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
    chans = {n: hold(t_arr, v, t_grid) for n, (t_arr, v) in channel_series.items()}
    return Session(t_grid - origin, chans, source=source)


# --- log files ------------------------------------------------------------------


@dataclass
class LogStats:
    read: int = 0  # every frame the reader produced
    error_frames: int = 0
    remote_frames: int = 0
    unknown_ids: int = 0  # not in the DBC (or standard/extended mismatch)
    wrong_length: int = 0  # a DBC ID with fewer bytes than the message: another bus's frame
    kept: int = 0
    inputs: int = 0  # kept frames of input messages

    def summary(self) -> str:
        return (
            f"{self.read} frames read: {self.kept} of {DBC_NAME} ({self.inputs} inputs), "
            f"{self.error_frames} error frames, {self.remote_frames} remote frames, "
            f"{self.unknown_ids} unknown IDs, {self.wrong_length} DBC IDs with too few bytes"
        )


@dataclass
class LogRead:
    frames: list[can.Message]
    stats: LogStats
    partial: bool = False
    partial_reason: str | None = None


class _Lines:
    """A text file for a python-can reader that knows which line the reader is on.

    python-can's text readers raise without a line number and accept some
    malformed lines; this wrapper counts lines and lets a checker veto them.
    """

    def __init__(self, fh: IO[str], check: Callable[[str, int], None] | None = None) -> None:
        self._fh = fh
        self._check = check
        self.lineno = 0
        self.last_terminated = True
        self.last_line = ""

    def __iter__(self) -> Iterator[str]:
        for line in self._fh:
            self.lineno += 1
            self.last_terminated = line.endswith("\n")
            self.last_line = line
            if self._check is not None:
                self._check(line, self.lineno)
            yield line

    def read(self, *args: Any) -> str:
        return self._fh.read(*args)

    def close(self) -> None:
        self._fh.close()


_CANDUMP = re.compile(
    r"\((?P<timestamp>\d+\.\d+)\)\s+(?P<channel>[\w.-]+)\s+"
    r"(?P<id>[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#"
    r"(?P<data>(?:[0-9A-Fa-f]{2}){0,8}|[Rr]\d?|#[0-9A-Fa-f](?:[0-9A-Fa-f]{2}){0,64})"
    r"(?:\s+[RTrt])?"
)


def _candump_checker(path: str) -> Callable[[str, int], None]:
    def check(line: str, lineno: int) -> None:
        text = line.strip()
        if not text or _CANDUMP.fullmatch(text):
            return
        parts = text.split()
        if len(parts) < 3:
            raise WheelthermError(path, lineno, None, f"not a candump line: {text[:60]!r}")
        ts, _, frame = parts[0], parts[1], parts[2]
        if not re.fullmatch(r"\(\d+\.\d+\)", ts):
            raise WheelthermError(path, lineno, "timestamp", f"not a candump timestamp: {ts!r}")
        can_id, _, data = frame.partition("#")
        if not re.fullmatch(r"[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8}", can_id):
            raise WheelthermError(path, lineno, "id", f"not a CAN ID: {can_id!r}")
        raise WheelthermError(path, lineno, "data", f"not candump data: {data[:40]!r}")

    return check


# A TRC record starts with its number and its time offset in every version;
# python-can's reader would drop a line that does not, with only a log message.
_TRC_RECORD = re.compile(r"\s*\d+\)?\s+-?\d+(?:\.\d+)?\s+\S.*")


def _trc_checker(path: str) -> Callable[[str, int], None]:
    def check(line: str, lineno: int) -> None:
        text = line.strip()
        if text and not text.startswith(";") and not _TRC_RECORD.fullmatch(text):
            raise WheelthermError(path, lineno, None, f"not a TRC record: {text[:60]!r}")

    return check


def _iterate_text(
    path: str, reader: Iterable[can.Message], lines: _Lines, fmt: str
) -> Iterator[tuple[can.Message, int]]:
    """Frames with the line they came from; reader failures become WheelthermErrors."""
    it = iter(reader)
    while True:
        try:
            msg = next(it)
        except StopIteration:
            return
        except WheelthermError:
            raise
        except (ValueError, IndexError, KeyError, struct.error) as exc:
            text = lines.last_line.strip()[:60]
            raise WheelthermError(
                path, lines.lineno, None, f"unreadable {fmt} line ({exc}): {text!r}"
            ) from None
        yield msg, lines.lineno


class _TrcWarnings(logging.Handler):
    """python-can's TRC reader logs unparsable lines and goes on; collect them."""

    def __init__(self, lines: _Lines) -> None:
        super().__init__(logging.WARNING)
        self.lines = lines
        self.bad: list[tuple[int, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        if "Failed to parse" in record.getMessage():
            self.bad.append((self.lines.lineno, self.lines.last_line.strip()))


def check_log_suffix(path: str | os.PathLike[str]) -> str:
    """The log format's suffix; anything else (a .csv too) is bad input."""
    suffix = Path(path).suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise WheelthermError(
            path, None, None,
            f"not a CAN log format: {suffix or 'no suffix'!r} (use {' '.join(LOG_SUFFIXES)})",
        )
    return suffix


def _read_frames(path: str) -> tuple[list[can.Message], bool, str | None]:
    suffix = check_log_suffix(path)
    if not os.path.isfile(path):
        raise WheelthermError(path, None, None, "no such file")
    if suffix == ".blf":
        return _read_blf(path)
    frames: list[can.Message] = []
    with open(path, encoding="utf-8", errors="replace", newline=None) as fh:
        if suffix == ".log":
            lines = _Lines(fh, _candump_checker(path))
            reader = can.CanutilsLogReader(lines)
            return [m for m, _ in _iterate_text(path, reader, lines, "candump")], False, None
        if suffix == ".trc":
            lines = _Lines(fh, _trc_checker(path))
            handler = _TrcWarnings(lines)
            trc_log = logging.getLogger("can.io.trc")
            trc_log.addHandler(handler)
            try:
                for m, _ in _iterate_text(path, can.TRCReader(lines), lines, "TRC"):
                    if handler.bad:
                        break
                    frames.append(m)
            finally:
                trc_log.removeHandler(handler)
            if handler.bad:
                lineno, text = handler.bad[0]
                raise WheelthermError(path, lineno, None, f"unreadable TRC line: {text[:60]!r}")
            return frames, False, None
        lines = _Lines(fh)
        per_line = list(_iterate_text(path, can.ASCReader(lines), lines, "ASC"))
    if lines.last_line.strip().lower() == "end triggerblock":
        return [m for m, _ in per_line], False, None
    # The writer died before closing the block; a last line without its newline may be cut short.
    if not lines.last_terminated:
        per_line = [(m, n) for m, n in per_line if n != lines.lineno]
    reason = f"truncated at line {lines.lineno}: no 'End TriggerBlock'"
    return [m for m, _ in per_line], True, reason


def _read_blf(path: str) -> tuple[list[can.Message], bool, str | None]:
    size = os.path.getsize(path)
    frames: list[can.Message] = []
    with open(path, "rb") as fh:
        try:
            reader = can.BLFReader(fh)
        except (struct.error, can.io.blf.BLFParseError) as exc:
            raise WheelthermError(path, None, None, f"not a BLF file ({exc})") from None
        try:
            for m in reader:
                frames.append(m)
        except (struct.error, zlib.error, can.io.blf.BLFParseError) as exc:
            what = str(exc) or type(exc).__name__
            return frames, True, f"broken at byte {fh.tell()} of {size} ({what})"
        declared = reader.file_size
    if declared != size:
        return frames, True, f"truncated: {size} bytes, the BLF header says {declared}"
    return frames, False, None


def read_log(
    path: str | os.PathLike[str],
    dbc: Database | None = None,
    *,
    require_inputs: bool = True,
) -> LogRead:
    """Frames of our DBC in a log file, with counts of what was skipped.

    With ``require_inputs`` a log without any input frame of the DBC is an error.
    """
    p = os.fspath(path)
    db = dbc if dbc is not None else load_dbc()
    raw, partial, reason = _read_frames(p)
    st = LogStats(read=len(raw))
    kept: list[can.Message] = []
    for fr in raw:
        if fr.is_error_frame:
            st.error_frames += 1
            continue
        if fr.is_remote_frame:
            st.remote_frames += 1
            continue
        msg = _dbc_message(db, fr)
        if msg is None:
            st.unknown_ids += 1
            continue
        if len(fr.data) < msg.length:
            st.wrong_length += 1
            continue
        kept.append(fr)
        st.inputs += is_input(msg)
    st.kept = len(kept)
    log.info("%s: %s", p, st.summary())
    if partial:
        log.warning("%s: %s; keeping the %d frames before it", p, reason, len(raw))
    if require_inputs and st.inputs == 0:
        raise WheelthermError(p, None, None, f"no input frames for {DBC_NAME} ({st.summary()})")
    return LogRead(kept, st, partial, reason)


_WRITERS: dict[str, type[can.io.generic.MessageWriter]] = {
    ".log": can.CanutilsLogWriter,
    ".asc": can.ASCWriter,
    ".blf": can.BLFWriter,
    ".trc": can.TRCWriter,
}


def write_log(
    frames: Iterable[can.Message], path: str | os.PathLike[str], overwrite: bool = False
) -> int:
    """Write frames with python-can's writer for the suffix; atomic, no overwrite unless asked."""
    p = Path(path)
    suffix = check_log_suffix(p)
    check_new(p, overwrite)
    # The temp file keeps the suffix: some writers look at the name.
    fd, tmp = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=suffix, dir=p.parent or ".")
    os.close(fd)
    n = 0
    try:
        writer = _WRITERS[suffix](tmp)
        try:
            for fr in frames:
                writer.on_message_received(fr)
                n += 1
        finally:
            writer.stop()
        commit_temp(Path(tmp), p, overwrite)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    log.info("wrote %s: %d frames", p, n)
    return n
