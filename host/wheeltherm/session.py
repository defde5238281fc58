"""CSV session files: the channel contract of issue 2 section 5.

A session is a table of channels over ``time`` [s]. Every channel except
``time`` is also a signal of ``dbc/wheeltherm.dbc`` with the same name and
unit (the DBC spells units ``degC`` and ``m/s^2``, and so does this table).

File format: comma separated, one header line with channel names, then one
row per instant with ``time`` strictly increasing. An empty cell means "not
measured at that instant" and is allowed only in optional channels (it reads
as NaN). Columns not in the catalogue are ignored with a warning, so a user's
extra logger channels do not stop a run.
"""

from __future__ import annotations

import csv
import enum
import io
import logging
import os
import re
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import AtomicFile, check_new, commit_temp, exists_error, write_atomic  # noqa: F401 - re-exported
from .errors import WheelthermError

log = logging.getLogger(__name__)

CORNERS: tuple[str, ...] = ("FL", "FR", "RL", "RR")


class Kind(enum.Enum):
    INPUT = "input"  # driven by the car, fed to the model
    TPMS = "tpms"  # per-corner TPMS reading, sample-and-hold at the sensor rate
    MEASURED = "measured"  # validation sensors of an instrumented car
    PREDICTION = "prediction"  # what the model says


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str
    required: bool
    kind: Kind


_REQ, _OPT = True, False

# The catalogue. "{c}" expands to the four corners FL, FR, RL, RR.
_TABLE: tuple[tuple[str, str, bool, Kind], ...] = (
    ("time", "s", _REQ, Kind.INPUT),
    ("nWheel{c}", "rad/s", _REQ, Kind.INPUT),
    ("pBrakeF", "bar", _REQ, Kind.INPUT),
    ("pBrakeR", "bar", _REQ, Kind.INPUT),
    ("aLong", "m/s^2", _OPT, Kind.INPUT),
    ("aLat", "m/s^2", _OPT, Kind.INPUT),
    ("yawRate", "rad/s", _OPT, Kind.INPUT),
    ("rThrottle", "%", _OPT, Kind.INPUT),
    ("TAir", "degC", _REQ, Kind.INPUT),
    ("TTrack", "degC", _REQ, Kind.INPUT),
    ("blanking{c}", "%", _REQ, Kind.INPUT),
    ("pTyre{c}", "bar", _REQ, Kind.TPMS),
    ("TTyreGas{c}", "degC", _REQ, Kind.TPMS),
    ("TpmsStatus{c}", "", _OPT, Kind.TPMS),
    ("TLiner{c}", "degC", _OPT, Kind.MEASURED),
    ("TDisc{c}", "degC", _OPT, Kind.MEASURED),
    ("TLinerPred{c}", "degC", _OPT, Kind.PREDICTION),
    ("pTyrePred{c}", "bar", _OPT, Kind.PREDICTION),
    ("TGasPred{c}", "degC", _OPT, Kind.PREDICTION),
    ("TDiscPred{c}", "degC", _OPT, Kind.PREDICTION),
    ("TRimPred{c}", "degC", _OPT, Kind.PREDICTION),
    ("TBulkPred{c}", "degC", _OPT, Kind.PREDICTION),
    ("TSurfPred{c}", "degC", _OPT, Kind.PREDICTION),
)


def _expand() -> dict[str, Channel]:
    out: dict[str, Channel] = {}
    for pattern, unit, required, kind in _TABLE:
        names = [pattern.format(c=c) for c in CORNERS] if "{c}" in pattern else [pattern]
        for name in names:
            out[name] = Channel(name, unit, required, kind)
    return out


CHANNELS: dict[str, Channel] = _expand()
REQUIRED: tuple[str, ...] = tuple(n for n, c in CHANNELS.items() if c.required)


@dataclass
class Session:
    """Channels over time. ``channels`` never holds ``time``; index with [] for both."""

    time: np.ndarray
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=np.float64)
        if self.time.ndim != 1:
            raise ValueError("time must be one-dimensional")
        if self.time.size > 1 and not np.all(np.diff(self.time) > 0):
            raise ValueError("time must be strictly increasing")
        for name, values in list(self.channels.items()):
            if name == "time" or name not in CHANNELS:
                raise ValueError(f"{name!r} is not a session channel")
            arr = np.asarray(values, dtype=np.float64)
            if arr.shape != self.time.shape:
                raise ValueError(f"{name}: {arr.shape} values for {self.time.shape} times")
            self.channels[name] = arr

    def __getitem__(self, name: str) -> np.ndarray:
        return self.time if name == "time" else self.channels[name]

    def __contains__(self, name: object) -> bool:
        return name == "time" or name in self.channels

    def __len__(self) -> int:
        return int(self.time.size)

    @property
    def names(self) -> list[str]:
        """Channel names in catalogue order, ``time`` first."""
        return [n for n in CHANNELS if n in self]

    def has_values(self, name: str) -> bool:
        return name in self and bool(np.any(np.isfinite(self[name])))


# A strict decimal number: what a logger writes. Python's float() would also
# take "nan", "inf" and "1_000", which in a session file are mistakes.
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


MAX_GAP_S = 60.0  # default limit of check_gap
FAST_CHUNK_BYTES = 8 << 20
TRANSPOSE_ROWS = 512
_NUMERIC_BYTES = b"0123456789.,+-eE \n"


def _check_header(p: str, header: list[str]) -> None:
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise WheelthermError(p, 1, name, "column appears twice")
        seen.add(name)
    missing = [n for n in REQUIRED if n not in seen]
    if missing:
        more = f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""
        raise WheelthermError(p, 1, missing[0], f"required column missing{more}")


def read_session(path: str | os.PathLike[str]) -> Session:
    """Read and check a session CSV; every problem is a WheelthermError naming file, line, field.

    Plain numeric files are parsed column-wise by numpy, streamed from the
    file a block at a time; a file that is not, or that fails a check, is
    read again row by row to name the first bad cell."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as fb:
            fast = _read_fast(p, fb)
            if fast is not None:
                return fast
            fb.seek(0)
            data = fb.read()
    except OSError as exc:
        raise WheelthermError(p, None, None, f"cannot open: {exc.strerror}") from None
    if not data.isascii():
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = data.count(b"\n", 0, exc.start) + 1
            raise WheelthermError(p, line, None, f"not UTF-8 text: {exc.reason}") from None
    return _read_rows(p, data.decode("utf-8-sig"))


def _blocks(fb: io.BufferedReader) -> Iterator[bytes]:
    """The rest of the file in blocks of whole lines (the last may lack its newline)."""
    rest = b""
    while True:
        block = fb.read(FAST_CHUNK_BYTES)
        if not block:
            if rest:
                yield rest
            return
        block = rest + block
        cut = block.rfind(b"\n") + 1
        rest = block[cut:]
        if cut:
            yield block[:cut]


def _read_fast(p: str, fb: io.BufferedReader) -> Session | None:
    first = fb.readline()
    if first.startswith(b"\xef\xbb\xbf"):
        first = first[3:]
    if not first.endswith(b"\n") or b"\r" in first or b'"' in first:
        return None  # the row reader names what is odd
    try:
        header = next(csv.reader([first[:-1].decode("utf-8")]), [])
    except (UnicodeDecodeError, csv.Error):
        return None
    header = [h.strip() for h in header]
    if not any(header):
        return None
    _check_header(p, header)
    # One column-major table, filled block by block: the channels are its
    # rows (contiguous, no copy). Sized from the file's length and the first
    # block's bytes per line, a little over, so that the unused end of each
    # row (paged in by huge pages) stays small; grown if the guess was short.
    body_bytes = os.fstat(fb.fileno()).st_size - fb.tell()
    table_all = np.empty((len(header), 0))
    required = [col for col, name in enumerate(header) if name in CHANNELS and CHANNELS[name].required]
    rows = 0
    for chunk in _blocks(fb):
        if chunk.translate(None, _NUMERIC_BYTES):
            return None  # a letter, a quote, a CR or other sign: the row reader names it
        table = _load_block(chunk)
        if table is None:
            return None
        if table.size == 0:
            continue
        if table.shape[1] != len(header):
            return None
        n = table.shape[0]
        if rows + n > table_all.shape[1]:
            guess = int(body_bytes / len(chunk) * n * 1.02) + 1024
            bigger = np.empty((len(header), max(guess, rows + n, 2 * table_all.shape[1])))
            bigger[:, :rows] = table_all[:, :rows]
            table_all = bigger
        # Transposed a few hundred rows at a time: each piece stays in cache.
        for a in range(0, n, TRANSPOSE_ROWS):
            b = min(a + TRANSPOSE_ROWS, n)
            table_all[:, rows + a: rows + b] = table[a:b].T
        block = table_all[:, rows: rows + n]
        # checked per block, while it is in cache: no infinities, no empty required cell
        if np.isinf(block).any() or any(np.isnan(block[col]).any() for col in required):
            return None
        rows += n
        del chunk, table
    if rows == 0:
        return None
    values = {name: table_all[col, :rows] for col, name in enumerate(header) if name in CHANNELS}
    time = values.pop("time")
    if time.size > 1 and not np.all(np.diff(time) > 0):
        return None
    unknown = [h for h in header if h not in CHANNELS]
    if unknown:
        log.warning("%s: ignoring columns not in the session contract: %s", p, ", ".join(unknown))
    return Session(time, values, source=p)


def _load_block(chunk: bytes) -> np.ndarray | None:
    """The numbers of a block of whole lines as a 2-D table; an empty cell reads
    as NaN ("nan" itself cannot be in the file: no letters). None if numpy's
    parser refuses the block."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return np.loadtxt(io.BytesIO(chunk), delimiter=",", dtype=np.float64, ndmin=2)
        except ValueError:
            pass  # an empty cell, or a row the row reader will name
        lines = b"\n" + chunk + (b"" if chunk.endswith(b"\n") else b"\n")
        lines = lines.replace(b",,", b",nan,").replace(b",,", b",nan,")
        lines = lines.replace(b"\n,", b"\nnan,").replace(b",\n", b",nan\n")
        try:
            return np.loadtxt(io.BytesIO(lines), delimiter=",", dtype=np.float64, ndmin=2)
        except ValueError:
            return None


def _read_rows(p: str, text: str) -> Session:
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if header is None or not any(h.strip() for h in header):
            raise WheelthermError(p, 1, None, "empty file: no header line")
        header = [h.strip() for h in header]
        _check_header(p, header)
        rows: list[list[str]] = []
        lines: list[int] = []
        for row in reader:
            if not row or (len(row) == 1 and not row[0].strip()):
                continue
            if len(row) != len(header):
                raise WheelthermError(
                    p, reader.line_num, None, f"{len(row)} cells, the header has {len(header)}"
                )
            rows.append(row)
            lines.append(reader.line_num)
    except csv.Error as exc:
        raise WheelthermError(p, reader.line_num, None, f"CSV syntax: {exc}") from None

    unknown = [n for n in header if n not in CHANNELS]
    if unknown:
        log.warning("%s: ignoring columns not in the session contract: %s", p, ", ".join(unknown))
    if not rows:
        raise WheelthermError(p, 2, None, "no data rows after the header")

    table = np.array(rows, dtype=str)
    line_of = np.array(lines)
    values: dict[str, np.ndarray] = {}
    for col, name in enumerate(header):
        if name not in CHANNELS:
            continue
        values[name] = _parse_column(p, name, np.char.strip(table[:, col]), line_of)

    time = values.pop("time")
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise WheelthermError(
            p, int(line_of[i]), "time", f"not increasing: {time[i]:g} after {time[i - 1]:g}"
        )
    return Session(time, values, source=p)


def _parse_column(path: str, name: str, cells: np.ndarray, line_of: np.ndarray) -> np.ndarray:
    empty = cells == ""
    if CHANNELS[name].required and np.any(empty):
        i = int(np.argmax(empty))
        raise WheelthermError(path, int(line_of[i]), name, "empty cell in a required channel")
    out = np.full(cells.shape, np.nan)
    filled = ~empty
    try:
        out[filled] = cells[filled].astype(np.float64)
        suspicious = np.char.find(cells[filled], "_") >= 0
        ok = not np.any(suspicious) and np.all(np.isfinite(out[filled]))
    except ValueError:
        ok = False
    if not ok:
        # Slow path only to name the first bad cell.
        for i in np.flatnonzero(filled):
            if not _NUMBER.fullmatch(str(cells[i])):
                raise WheelthermError(
                    path, int(line_of[i]), name, f"not a number: {str(cells[i])!r}"
                )
        i = int(np.flatnonzero(filled & ~np.isfinite(out))[0])
        raise WheelthermError(
            path, int(line_of[i]), name, f"not a finite number: {str(cells[i])!r}"
        )
    return out


def check_gap(session: Session, limit_s: float = MAX_GAP_S, what: str = "time") -> None:
    """A gap between two instants longer than ``limit_s`` is bad input: holding
    the inputs over it would invent an hour of driving (or ask for terabytes)."""
    if len(session) < 2:
        return
    steps = np.diff(session.time)
    i = int(np.argmax(steps))
    if steps[i] > limit_s:
        raise WheelthermError(session.source, None, what,
                              f"a gap of {steps[i]:.6g} s after {session.time[i]:.6g} s "
                              f"(more than {limit_s:g} s; --max-gap sets the limit)")


# --- writing -------------------------------------------------------------------

WRITE_CHUNK_ROWS = 8192
_POW10 = 10.0 ** np.arange(0, 14)


def _format_column(values: np.ndarray) -> list[str]:
    """Reference formatting of one column ("%.10g", empty for not a number)."""
    return ["" if not np.isfinite(v) else f"{v:.10g}" for v in values.tolist()]


def _digit_matrix(values: np.ndarray, width: int) -> np.ndarray:
    out = np.empty((values.size, width), dtype=np.uint8)
    v = values.copy()
    for col in range(width - 1, -1, -1):
        q = v // 10  # (np.divmod on integers is many times slower)
        out[:, col] = v - q * 10
        v = q
    return out


def format_g10(values: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """``f"{v:.10g}"`` of many values, as pieces (chars (n, w), keep mask (n, w))
    that joined and masked give the text ("" for NaN and infinities).

    A value is its 10 significant digits m times 10**-d, written as m // 10**d,
    a point and m % 10**d without trailing zeros. Values whose rounding the
    float arithmetic cannot decide, or that %g writes with an exponent, go
    through Python."""
    v = np.asarray(values, dtype=np.float64)
    n = v.size
    finite = np.isfinite(v)
    a = np.abs(np.where(finite, v, 1.0))
    zero = a == 0
    a = np.where(zero, 1.0, a)
    e = np.clip(np.floor(np.log10(a)), -5, 10).astype(np.int64)
    e = np.where(a * _POW10[np.clip(9 - e, 0, 13)] < 1e9, e - 1, e)
    d = np.clip(9 - e, 0, 13)
    s = a * _POW10[d]
    m = np.rint(s)
    frac = s - np.floor(s)
    carry = m >= 1e10
    m = np.where(carry, 1e9, m)
    e = np.where(carry, e + 1, e)
    d = np.where(carry, d - 1, d)
    slow = finite & ~zero & ((np.abs(frac - 0.5) < 1e-5) | (e < -4) | (e > 9) | (9 - e != d) | (m < 1e9))
    fast = finite & ~slow
    mi = np.where(fast & ~zero, m, 0).astype(np.int64)
    d = np.where(fast & ~zero, d, 0)
    p10 = 10 ** np.arange(0, 14, dtype=np.int64)
    ipart = mi // p10[d]
    fpart = mi - ipart * p10[d]
    sign = (np.full((n, 1), 45, dtype=np.uint8), (fast & np.signbit(v))[:, None])
    # Only as many digit columns as this batch needs (DBC values have few decimals).
    iw = len(str(int(ipart.max()))) if n else 1
    int_chars = _digit_matrix(ipart, iw)
    ndig = 1 + sum(((ipart >= p10[j]).astype(np.int64) for j in range(1, iw)), np.zeros(n, np.int64))
    int_keep = (np.arange(iw)[None, :] >= (iw - ndig)[:, None]) & fast[:, None]
    f13 = fpart * p10[13 - d]
    # fraction digits needed: the fewest q with f13 a multiple of 10**(13 - q)
    # (a floor division by a scalar is fast in numpy, its % is not)
    q = next(q for q in range(14) if not np.any(f13 - f13 // p10[13 - q] * p10[13 - q]))
    fq = f13 // p10[13 - q]
    frac_chars = _digit_matrix(fq, q)
    # digits kept: q less the trailing zeros, one for each k with fq % 10**k != 0
    last = np.zeros(n, np.int64)
    for k in range(1, q + 1):
        last += fq - fq // p10[k] * p10[k] != 0
    frac_keep = np.arange(q)[None, :] < last[:, None]
    dot = (np.full((n, 1), 46, dtype=np.uint8), (last > 0)[:, None])
    pieces = [sign, (int_chars + 48, int_keep), dot, (frac_chars + 48, frac_keep)]
    if np.any(slow):
        idx = np.flatnonzero(slow)
        texts = [f"{x:.10g}".encode() for x in v[idx].tolist()]
        w = max(len(t) for t in texts)
        chars = np.zeros((n, w), dtype=np.uint8)
        keep = np.zeros((n, w), dtype=bool)
        for i, t in zip(idx.tolist(), texts):
            chars[i, : len(t)] = np.frombuffer(t, dtype=np.uint8)
            keep[i, : len(t)] = True
        pieces.append((chars, keep))
    return pieces


def session_csv_chunks(session: Session) -> Iterator[bytes]:
    """The CSV text of a session, a few thousand rows at a time."""
    names = session.names
    yield (",".join(names) + "\n").encode()
    columns = [session[name] for name in names]
    for a in range(0, len(session), WRITE_CHUNK_ROWS):
        parts: list[tuple[np.ndarray, np.ndarray]] = []
        for j, col in enumerate(columns):
            piece = col[a: a + WRITE_CHUNK_ROWS]
            parts += format_g10(piece)
            end = b"\n" if j == len(columns) - 1 else b","
            parts.append((np.full((piece.size, 1), end[0], dtype=np.uint8),
                          np.ones((piece.size, 1), dtype=bool)))
        chars = np.concatenate([c for c, _ in parts], axis=1)
        keep = np.concatenate([k for _, k in parts], axis=1)
        yield chars[keep].tobytes()


def write_session(
    path: str | os.PathLike[str], session: Session, overwrite: bool = False,
    progress: Callable[[int], None] | None = None,
) -> None:
    """Write a session CSV atomically; an existing file is kept unless overwrite is set."""
    p = Path(path)
    out = AtomicFile(p, overwrite)
    try:
        with out as fh:
            for i, chunk in enumerate(session_csv_chunks(session)):
                fh.write(chunk)
                if progress is not None and i:
                    progress(min(WRITE_CHUNK_ROWS, len(session) - (i - 1) * WRITE_CHUNK_ROWS))
    except OSError as exc:
        raise WheelthermError(p, None, None, f"cannot write: {exc.strerror}") from None
    log.info("wrote %s: %d rows, %d channels", p, len(session), len(session.names) - 1)


# --- resampling --------------------------------------------------------------

# A sample stamped up to this long after a grid instant still counts at that
# instant: timestamps go through text with microsecond resolution.
HOLD_TOLERANCE_S = 1e-5


def hold_index(t_src: np.ndarray, t_dst: np.ndarray) -> np.ndarray:
    """For each t_dst the index of the last t_src at or before it (-1 before the first)."""
    return np.searchsorted(t_src, np.asarray(t_dst) + HOLD_TOLERANCE_S, side="right") - 1


def held(v_src: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Values at a hold_index (NaN where it is -1); one index serves every channel of a time base."""
    out = np.take(np.asarray(v_src, dtype=np.float64), np.maximum(idx, 0))
    before = idx < 0
    if before.any():
        out[before] = np.nan
    return out


def hold(t_src: np.ndarray, v_src: np.ndarray, t_dst: np.ndarray) -> np.ndarray:
    """Sample-and-hold: at each t_dst the last v_src at or before it (NaN before the first)."""
    idx = hold_index(t_src, t_dst)
    if not np.asarray(v_src).size:
        return np.full(np.shape(t_dst), np.nan)
    return held(v_src, idx)


def grid(t_start: float, t_end: float, rate_hz: float = 100.0) -> np.ndarray:
    """Instants t_start + k/rate_hz up to t_end (inclusive within the hold tolerance)."""
    n = int(np.floor((t_end - t_start) * rate_hz + HOLD_TOLERANCE_S * rate_hz)) + 1
    return t_start + np.arange(max(n, 0)) / rate_hz


def resample(session: Session, rate_hz: float = 100.0) -> Session:
    """The session on a regular grid from its first instant, every channel held."""
    t = grid(float(session.time[0]), float(session.time[-1]), rate_hz)
    chans = {n: hold(session.time, v, t) for n, v in session.channels.items()}
    return Session(t, chans, source=session.source)
