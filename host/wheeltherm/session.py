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
import logging
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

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


def read_session(path: str | os.PathLike[str]) -> Session:
    """Read and check a session CSV; every problem is a WheelthermError naming file, line, field."""
    p = os.fspath(path)
    try:
        fh = open(p, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise WheelthermError(p, None, None, f"cannot open: {exc.strerror}") from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
            if header is None or not any(h.strip() for h in header):
                raise WheelthermError(p, 1, None, "empty file: no header line")
            header = [h.strip() for h in header]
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
        except UnicodeDecodeError as exc:
            raise WheelthermError(p, None, None, f"not UTF-8 text: {exc.reason}") from None
        except csv.Error as exc:
            raise WheelthermError(p, reader.line_num, None, f"CSV syntax: {exc}") from None

    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise WheelthermError(p, 1, name, "column appears twice")
        seen.add(name)
    missing = [n for n in REQUIRED if n not in seen]
    if missing:
        more = f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""
        raise WheelthermError(p, 1, missing[0], f"required column missing{more}")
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


def _format_column(values: np.ndarray) -> list[str]:
    return ["" if not np.isfinite(v) else f"{v:.10g}" for v in values.tolist()]


def write_session(
    path: str | os.PathLike[str], session: Session, overwrite: bool = False
) -> None:
    """Write a session CSV atomically; an existing file is kept unless overwrite is set."""
    p = Path(path)
    columns = [_format_column(session[name]) for name in session.names]
    body = "\n".join(",".join(cells) for cells in zip(*columns))
    text = ",".join(session.names) + "\n" + (body + "\n" if body else "")
    write_atomic(p, text.encode("utf-8"), overwrite)
    log.info("wrote %s: %d rows, %d channels", p, len(session), len(session.names) - 1)


def exists_error(path: str | os.PathLike[str], hint: str = "use --force") -> WheelthermError:
    return WheelthermError(path, None, None, f"exists; not overwritten ({hint})")


def check_new(path: Path, overwrite: bool = False, hint: str = "use --force") -> None:
    """Refuse an output that exists unless overwrite is set; called before the
    work, so that bad input fails fast, and again when the file is written."""
    if not overwrite and path.exists():
        raise exists_error(path, hint)


def write_atomic(path: Path, data: bytes, overwrite: bool) -> None:
    """Put ``data`` at ``path`` in one step, so a failure never leaves half a file."""
    check_new(path, overwrite)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        commit_temp(Path(tmp), path, overwrite)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def commit_temp(tmp: Path, path: Path, overwrite: bool) -> None:
    """Move a finished temp file to its place; without overwrite, a file that
    appeared meanwhile still wins (link fails instead of replacing)."""
    if overwrite:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise exists_error(path) from None
    os.unlink(tmp)


# --- resampling --------------------------------------------------------------

# A sample stamped up to this long after a grid instant still counts at that
# instant: timestamps go through text with microsecond resolution.
HOLD_TOLERANCE_S = 1e-5


def hold(t_src: np.ndarray, v_src: np.ndarray, t_dst: np.ndarray) -> np.ndarray:
    """Sample-and-hold: at each t_dst the last v_src at or before it (NaN before the first)."""
    idx = np.searchsorted(t_src, np.asarray(t_dst) + HOLD_TOLERANCE_S, side="right") - 1
    out = np.full(np.shape(t_dst), np.nan)
    ok = idx >= 0
    out[ok] = np.asarray(v_src, dtype=np.float64)[idx[ok]]
    return out


def grid(t_start: float, t_end: float, rate_hz: float = 100.0) -> np.ndarray:
    """Instants t_start + k/rate_hz up to t_end (inclusive within the hold tolerance)."""
    n = int(np.floor((t_end - t_start) * rate_hz + HOLD_TOLERANCE_S * rate_hz)) + 1
    return t_start + np.arange(max(n, 0)) / rate_hz


def resample(session: Session, rate_hz: float = 100.0) -> Session:
    """The session on a regular grid from its first instant, every channel held."""
    t = grid(float(session.time[0]), float(session.time[-1]), rate_hz)
    chans = {n: hold(session.time, v, t) for n, v in session.channels.items()}
    return Session(t, chans, source=session.source)
