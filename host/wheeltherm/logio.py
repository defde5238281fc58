"""CAN log files: python-can's readers and writers, and a fast path for candump text.

Reading (:func:`read_log`)
    ``.log`` (candump -l), ``.asc``, ``.blf``, ``.trc``. Error frames, remote
    frames and IDs the DBC does not know are skipped and counted. candump
    text of classic data frames is parsed column-wise (:func:`parse_candump`);
    anything else in a ``.log`` goes through python-can's reader with a strict
    pattern checked first, and every parse failure of a text log names its
    line, including a line of an ASC file that python-can would skip. A
    truncated file (BLF shorter than its header says, ASC without its closing
    ``End TriggerBlock``) does not raise: the result has ``partial=True`` and
    ``partial_reason`` says where it broke; the frames read before are kept.

Writing (:func:`write_log`)
    Through :class:`wheeltherm.atomic.AtomicFile`; ``.log`` is formatted
    column-wise in chunks (:func:`candump_text`, byte for byte what
    python-can's CanutilsLogWriter writes), the others by python-can.

The DBC codec (sessions to frames and back) is :mod:`wheeltherm.codec`; its
names are re-exported here for the modules written against this one.
"""

from __future__ import annotations

import logging
import os
import re
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import can
import numpy as np
from cantools.database.can import Database

from .atomic import AtomicFile, check_new
from .codec import (  # noqa: F401 - re-exported
    DBC_NAME, DBC_PATH, E2E_SIGNALS, DecodeStats, EncodeStats, Frames, FrameCheck, Role, _dbc_message,
    _phys, _raw_limits, decode_frame, encode_session, frames_to_session, input_frames, is_e2e,
    is_input, load_dbc, not_available_raw, role_of, roles, session_to_frames, signal, to_raw,
)
from .errors import WheelthermError

log = logging.getLogger(__name__)

LOG_SUFFIXES = (".log", ".asc", ".blf", ".trc")
CHUNK_FRAMES = 1 << 14  # frames formatted at once when writing candump text


# --- candump text, column-wise ----------------------------------------------------

_HEX = np.frombuffer(b"0123456789ABCDEF", dtype=np.uint8)
_HEXVAL = np.full(256, 255, dtype=np.uint8)
for _i, _c in enumerate(b"0123456789"):
    _HEXVAL[_c] = _i
for _i, _c in enumerate(b"abcdef"):
    _HEXVAL[_c] = 10 + _i
    _HEXVAL[_c - 32] = 10 + _i
_NAMECHAR = np.zeros(256, dtype=bool)
for _c in b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-":
    _NAMECHAR[_c] = True


# Lookup tables, gathered with np.take (several times faster than indexing
# with small-integer arrays): a byte's two hex digits as one uint16, the
# three hex digits of a standard ID, the three decimal digits of 0..999.
_HEX2 = np.ascontiguousarray(np.stack([_HEX[np.arange(256) >> 4], _HEX[np.arange(256) & 0xF]], axis=1)
                             ).view(np.uint16).ravel()
_HEX3 = np.stack([_HEX[(np.arange(4096) >> s) & 0xF] for s in (8, 4, 0)], axis=1)
_DEC3 = np.stack([48 + np.arange(1000) // 100, 48 + np.arange(1000) // 10 % 10, 48 + np.arange(1000) % 10],
                 axis=1).astype(np.uint8)


def _digits(values: np.ndarray, width: int) -> np.ndarray:
    """(n, width) ASCII decimal digits of non-negative integers, zero padded."""
    out = np.empty((values.size, width), dtype=np.uint8)
    v = values.astype(np.int64)
    col = width
    while col > 0:  # three digits a lookup, from the right
        q = v // 1000  # (np.divmod on integers is many times slower)
        take = min(3, col)
        out[:, col - take: col] = np.take(_DEC3, v - q * 1000, axis=0)[:, 3 - take:]
        v = q
        col -= take
    return out


def channel_name(channel: Any, default: str = "vcan0") -> str:
    """The channel as python-can's CanutilsLogWriter spells it."""
    if channel is None:
        channel = default
    if isinstance(channel, int) or (isinstance(channel, str) and channel.isdigit()):
        return f"can{channel}"
    return str(channel)


def candump_text(frames: Frames, channels: list[str] | None = None, direction: str | None = " R",
                 us: np.ndarray | None = None) -> bytes:
    """candump -L lines of data frames: ``(sec.usec) CHANNEL ID#DATA`` + direction.

    ``us`` gives the timestamps as integer microseconds; without it they are
    the frames' float times written as ``f"{t:f}"`` does. ``channels`` names
    each channel code (default: :func:`channel_name` of ``frames.channels``).
    """
    n = len(frames)
    if n == 0:
        return b""
    names = channels if channels is not None else [channel_name(c) for c in frames.channels]
    exact = us is not None
    if us is None:
        scaled = frames.t * 1e6
        us = np.rint(scaled).astype(np.int64)
    sec = us // 1_000_000
    usec = us - sec * 1_000_000
    if np.any(sec < 0) or np.any(sec >= 10**15):
        raise ValueError("timestamp out of the candump range")
    nd = np.maximum(1, np.floor(np.log10(np.maximum(sec, 1))).astype(np.int64) + 1)
    nd = np.where(sec >= 10 ** np.minimum(nd, 15), nd + 1, nd)  # log10 rounding at powers of ten
    sec_w = int(nd.max())
    sec_chars = _digits(sec, sec_w)
    sec_keep = None if int(nd.min()) == sec_w else np.arange(sec_w)[None, :] >= (sec_w - nd)[:, None]
    name_w = max(len(x) for x in names)
    name_tab = np.zeros((len(names), name_w), dtype=np.uint8)
    name_len = np.zeros(len(names), dtype=np.int64)
    for i, x in enumerate(names):
        b = x.encode()
        name_tab[i, : len(b)] = np.frombuffer(b, dtype=np.uint8)
        name_len[i] = len(b)
    ch = frames.channel.astype(np.int64)
    name_chars = np.take(name_tab, ch, axis=0)
    name_keep = None if np.all(name_len == name_w) else np.arange(name_w)[None, :] < name_len[ch][:, None]
    if frames.ext.any():
        ids = frames.ids.astype(np.int64)
        id_chars = np.stack([_HEX[(ids >> (4 * k)) & 0xF] for k in range(7, -1, -1)], axis=1)
        id_keep = np.ones((n, 8), dtype=bool)
        id_keep[~frames.ext, :5] = False
    else:  # standard IDs only: three digits each
        id_chars, id_keep = np.take(_HEX3, frames.ids & 0xFFF, axis=0), None
    data_chars = np.take(_HEX2, frames.byte_matrix()).view(np.uint8).reshape(n, 16)
    data_keep = np.arange(16)[None, :] < (2 * frames.dlc.astype(np.int64))[:, None]
    tail = (direction or "").encode() + b"\n"
    pieces = [(b"(", None), (sec_chars, sec_keep), (b".", None), (_digits(usec, 6), None), (b") ", None),
              (name_chars, name_keep), (b" ", None), (id_chars, id_keep), (b"#", None),
              (data_chars, data_keep), (tail, None)]
    width = sum(len(p) if isinstance(p, bytes) else p.shape[1] for p, _ in pieces)
    chars = np.empty((n, width), dtype=np.uint8)
    keep = np.ones((n, width), dtype=bool)  # filled where a piece has a mask
    col = 0
    for piece, mask in pieces:
        if isinstance(piece, bytes):
            chars[:, col: col + len(piece)] = np.frombuffer(piece, dtype=np.uint8)
            col += len(piece)
            continue
        w = piece.shape[1]
        chars[:, col: col + w] = piece
        if mask is not None:
            keep[:, col: col + w] = mask
        col += w
    text = chars[keep].tobytes() if any(m is not None for _, m in pieces) else chars.tobytes()
    if not exact:
        # f"{t:f}" rounds the exact binary value; where t * 1e6 lies next to a
        # half, the product's own rounding could decide otherwise: redo those.
        frac = np.abs(scaled - np.floor(scaled) - 0.5)
        if np.any(frac < 1e-3):
            return _patch_times(frames, text, frac < 1e-3, names, direction)
    return text


def _patch_times(frames: Frames, text: bytes, redo: np.ndarray, names: list[str], direction: str | None) -> bytes:
    lines = text.split(b"\n")
    for i in np.flatnonzero(redo).tolist():
        m = frames.message(i)
        ident = f"{m.arbitration_id:08X}" if m.is_extended_id else f"{m.arbitration_id:03X}"
        lines[i] = (f"({m.timestamp:f}) {names[int(frames.channel[i])]} {ident}#{m.data.hex().upper()}"
                    f"{direction or ''}").encode()
    return b"\n".join(lines)


class _NotSimple(Exception):
    """Text the column-wise parser does not take; python-can's reader will."""


def parse_candump(buf: bytes) -> tuple[Frames, np.ndarray]:
    """Classic data frames of candump -L text, column-wise: the frames and their
    timestamps in integer microseconds. Raises _NotSimple for anything else
    (remote, FD or error frames, odd spacing, garbage), which the caller then
    hands to the line-by-line reader that names the line."""
    a = np.frombuffer(buf, dtype=np.uint8)
    if a.size == 0:
        return Frames.empty(), np.zeros(0, dtype=np.int64)
    if a[-1] != 10:
        a = np.concatenate([a, np.array([10], dtype=np.uint8)])
    if np.any(a == 13) or np.any(a == 9) or np.any(a == 0):
        raise _NotSimple
    nl = np.flatnonzero(a == 10)
    starts = np.concatenate([[0], nl[:-1] + 1])
    lengths = nl - starts
    keep = lengths > 0
    starts, lengths, ends = starts[keep], lengths[keep], nl[keep]
    n = starts.size
    close = np.flatnonzero(a == 41)
    hashes = np.flatnonzero(a == 35)
    if close.size != n or hashes.size != n:
        raise _NotSimple
    # one ")" and one "#" per line, in order
    if np.any(close < starts) or np.any(close >= ends) or np.any(hashes <= close) or np.any(hashes >= ends):
        raise _NotSimple
    c_off = close - starts
    h_off = hashes - starts
    has_dir = a[ends - 2] == 32
    id8 = a[np.maximum(hashes - 9, 0)] == 32
    id3 = a[hashes - 4] == 32
    id_len = np.where(id3, 3, np.where(id8, 8, 0))
    if np.any(id_len == 0) or np.any(c_off < 9):
        raise _NotSimple
    key = (lengths.astype(np.int64) << 32) | (c_off.astype(np.int64) << 16) | (h_off.astype(np.int64) << 2) \
        | (has_dir.astype(np.int64) << 1) | (id_len == 8)
    groups, inverse = np.unique(key, return_inverse=True)
    us = np.zeros(n, dtype=np.int64)
    ids = np.zeros(n, dtype=np.uint32)
    dlc = np.zeros(n, dtype=np.uint8)
    data = np.zeros(n, dtype="<u8")
    ext = np.zeros(n, dtype=bool)
    chan = np.zeros(n, dtype=np.uint8)
    names: list[Any] = []
    for g, k in enumerate(groups.tolist()):
        rows = np.flatnonzero(inverse == g)
        L, co, ho = k >> 32, (k >> 16) & 0xFFFF, (k >> 2) & 0x3FFF
        d_dir, e8 = (k >> 1) & 1, k & 1
        il = 8 if e8 else 3
        m = a[starts[rows][:, None] + np.arange(L)[None, :]]
        data_end = L - (2 if d_dir else 0)
        nbytes2 = data_end - ho - 1
        sp2 = ho - il - 1
        if (co - 8 < 1 or nbytes2 % 2 or nbytes2 > 16 or sp2 <= co + 2
                or np.any(m[:, 0] != 40) or np.any(m[:, co - 7] != 46) or np.any(m[:, co + 1] != 32)
                or np.any(m[:, sp2] != 32)):
            raise _NotSimple
        sec_d = m[:, 1: co - 7].astype(np.int64) - 48
        usec_d = m[:, co - 6: co].astype(np.int64) - 48
        if co - 8 > 15 or np.any((sec_d < 0) | (sec_d > 9)) or np.any((usec_d < 0) | (usec_d > 9)):
            raise _NotSimple
        if d_dir and np.any(~np.isin(m[:, L - 1], np.frombuffer(b"RTrt", dtype=np.uint8))):
            raise _NotSimple
        name = m[:, co + 2: sp2]
        if not np.all(np.take(_NAMECHAR, name)):
            raise _NotSimple
        idv = np.take(_HEXVAL, m[:, sp2 + 1: ho]).astype(np.int64)
        dv = np.take(_HEXVAL, m[:, ho + 1: data_end]).astype(np.uint64)
        if np.any(idv == 255) or np.any(dv == 255):
            raise _NotSimple
        p10 = 10 ** np.arange(sec_d.shape[1] - 1, -1, -1, dtype=np.int64)
        us[rows] = (sec_d @ p10) * 1_000_000 + usec_d @ (10 ** np.arange(5, -1, -1, dtype=np.int64))
        ident = idv @ (16 ** np.arange(il - 1, -1, -1, dtype=np.int64))
        if e8 and np.any(ident & 0x20000000):
            raise _NotSimple  # error frames: python-can's reader marks them
        ids[rows] = ident & 0x1FFFFFFF
        ext[rows] = bool(e8)
        nb = nbytes2 // 2
        dlc[rows] = nb
        word = np.zeros(rows.size, dtype=np.uint64)
        for j in range(nb):
            word |= ((dv[:, 2 * j] << np.uint64(4)) | dv[:, 2 * j + 1]) << np.uint64(8 * j)
        data[rows] = word
        if np.all(name == name[:1]):
            uniq, inv = name[:1], np.zeros(rows.size, dtype=np.int64)
        else:
            uniq, inv = np.unique(name, axis=0, return_inverse=True)
        for u, row in enumerate(uniq):
            text = row.tobytes().decode("ascii")
            value: Any = int(text) if text.isdigit() else text
            if value not in names:
                names.append(value)
            chan[rows[inv.reshape(-1) == u]] = names.index(value)
    # float("sec.usec") is the correctly rounded N / 10**6, and so is this division
    t = us.astype(np.float64) / 1e6
    return Frames(t, ids, dlc, data, ext, chan, names or [None]), us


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
    frames: Frames  # a sequence of can.Message too
    stats: LogStats
    partial: bool = False
    partial_reason: str | None = None


class _Lines:
    """A text file for a python-can reader that knows which line the reader is on.

    python-can's text readers raise without a line number and accept some
    malformed lines; this wrapper counts lines and lets a checker veto them.
    """

    def __init__(self, fh: IO[str], check: Callable[[str, int], None] | None = None,
                 hold_cut_last: bool = False) -> None:
        self._fh = fh
        self._check = check
        self._hold_cut_last = hold_cut_last
        self.lineno = 0
        self.last_terminated = True
        self.last_line = ""

    def __iter__(self) -> Iterator[str]:
        for line in self._fh:
            self.lineno += 1
            self.last_terminated = line.endswith("\n")
            self.last_line = line
            if self._hold_cut_last and not self.last_terminated:
                return  # the last line, maybe cut short by a writer that died: kept from the reader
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


# An ASC line is a header keyword or an event that starts with its time;
# python-can's reader skips any other line without a word.
_ASC_HEADER = re.compile(
    r"(date|base|internal events logged|no internal events logged|// version|//|"
    r"begin triggerblock|end triggerblock)\b.*", re.IGNORECASE)
_ASC_EVENT = re.compile(r"-?\d+(?:\.\d+)?\s+\S.*")


def _asc_checker(path: str) -> Callable[[str, int], None]:
    def check(line: str, lineno: int) -> None:
        text = line.strip()
        if text and not _ASC_EVENT.fullmatch(text) and not _ASC_HEADER.fullmatch(text):
            raise WheelthermError(path, lineno, None, f"not an ASC line: {text[:60]!r}")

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


def _read_frames(path: str) -> tuple[list[can.Message] | Frames, bool, str | None]:
    suffix = check_log_suffix(path)
    if not os.path.isfile(path):
        raise WheelthermError(path, None, None, "no such file")
    if suffix == ".blf":
        return _read_blf(path)
    if suffix == ".log":
        try:
            with open(path, "rb") as fb:
                buf = fb.read()
            buf.decode("utf-8")
            return parse_candump(buf)[0], False, None
        except (_NotSimple, UnicodeDecodeError):
            pass  # the line-by-line reader names what is wrong
        except OSError as exc:
            raise WheelthermError(path, None, None, f"cannot read: {exc.strerror}") from None
    frames: list[can.Message] = []
    try:
        fh = open(path, encoding="utf-8", errors="replace", newline=None)
    except OSError as exc:
        raise WheelthermError(path, None, None, f"cannot read: {exc.strerror}") from None
    with fh:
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
        # the writer may have died inside the last line: a line without its newline is not read
        lines = _Lines(fh, _asc_checker(path), hold_cut_last=True)
        per_line = list(_iterate_text(path, can.ASCReader(lines), lines, "ASC"))
    if lines.last_line.strip().lower() == "end triggerblock":
        return [m for m, _ in per_line], False, None
    # The writer died before closing the block (a last line without its newline was not read).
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
    if not isinstance(raw, Frames):
        st.error_frames = sum(1 for m in raw if m.is_error_frame)
        st.remote_frames = sum(1 for m in raw if m.is_remote_frame and not m.is_error_frame)
    frames = Frames.from_messages(raw)
    known = np.zeros(len(frames), dtype=bool)
    long_enough = np.zeros(len(frames), dtype=bool)
    inputs = np.zeros(len(frames), dtype=bool)
    for (fid, ext), role in roles(db).items():
        mine = (frames.ids == fid) & (frames.ext == ext)
        known |= mine
        ok = mine & (frames.dlc >= role.length)
        long_enough |= ok
        if role.input:
            inputs |= ok
    st.unknown_ids = int(np.count_nonzero(~known))
    st.wrong_length = int(np.count_nonzero(known & ~long_enough))
    kept = frames.take(long_enough)
    st.kept = len(kept)
    st.inputs = int(np.count_nonzero(inputs))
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


def _monotonic(t: np.ndarray) -> np.ndarray:
    """CanutilsLogWriter's rule: a time before the last one written is written as that one."""
    if t.size == 0:
        return t
    first = t[0] if t[0] else 0.0
    return np.maximum.accumulate(np.concatenate([[first], t]))[1:]


def write_candump(frames: Frames, fh: IO[bytes], progress: Callable[[int], None] | None = None) -> None:
    """candump -L text of ``frames`` to a binary file, in chunks, as CanutilsLogWriter would write it."""
    names = [channel_name(c) for c in frames.channels]
    last = None
    for a in range(0, len(frames), CHUNK_FRAMES):
        part = frames.take(slice(a, a + CHUNK_FRAMES))
        t = _monotonic(part.t if last is None else np.concatenate([[last], part.t]))
        part.t = t if last is None else t[1:]
        last = float(part.t[-1])
        fh.write(candump_text(part, names))
        if progress is not None:
            progress(len(part))


def write_log(
    frames: Iterable[can.Message] | Frames, path: str | os.PathLike[str], overwrite: bool = False,
    progress: Callable[[int], None] | None = None,
) -> int:
    """Write frames with python-can's writer for the suffix (candump text column-wise);
    atomic, no overwrite unless asked."""
    p = Path(path)
    suffix = check_log_suffix(p)
    check_new(p, overwrite)
    out = AtomicFile(p, overwrite, suffix=suffix)  # the temp file keeps the suffix: some writers look at it
    n = 0
    if not isinstance(frames, Frames):
        frames = list(frames)
        if not any(m.is_error_frame or m.is_remote_frame or m.is_fd or len(m.data) > 8 for m in frames):
            frames = Frames.from_messages(frames)
    try:
        if suffix == ".log" and isinstance(frames, Frames):
            table = frames
            with out as fh:
                write_candump(table, fh, progress)
            n = len(table)
        else:
            tmp = out.open_temp()
            try:
                writer = _WRITERS[suffix](str(tmp))
                try:
                    for fr in frames:
                        writer.on_message_received(fr)
                        n += 1
                        if progress is not None and n % 4096 == 0:
                            progress(4096)
                finally:
                    writer.stop()
                out.commit()
            finally:
                out.discard()
    except OSError as exc:
        raise WheelthermError(p, None, None, f"cannot write: {exc.strerror}") from None
    log.info("wrote %s: %d frames", p, n)
    return n
