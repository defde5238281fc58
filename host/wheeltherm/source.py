"""What a replay plays: the input frames of a CAN log or session CSV, and its measurement.

A CAN log (``.log`` candump, ``.asc``, ``.blf``, ``.trc``, read by
:func:`wheeltherm.logio.read_log`) or a session CSV (encoded through the DBC
by :func:`wheeltherm.codec.encode_session`). Only the frames of input
messages go to the firmware: the log's own prediction frames would collide
with the ones under test, and the validation sensors (IR liner, disc
thermocouple) are compared, not fed. The measured channels come from the
whole log.

Timestamps are handled as integer microseconds, as the firmware parses them,
so that every back end puts every frame before the same tick.
"""

from __future__ import annotations

import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from cantools.database.can import Database

from .codec import DBC_NAME, Frames, encode_session, frames_to_session, input_frames
from .errors import WheelthermError
from .logio import read_log
from .session import MAX_GAP_S, Session, check_gap, read_session

log = logging.getLogger(__name__)

TICK_US = 10_000


def to_us(ts: float) -> int:
    return int(round(ts * 1e6))


def last_tick(t_us: int, t0_us: int) -> int:
    """The last tick run at or before t: tick k runs at t0 + 10 ms * k, a frame
    at t goes before tick last_tick(t) + 1, and an output stamped at tick k's
    time belongs to tick k."""
    return (t_us - t0_us) // TICK_US


@dataclass
class Source:
    path: Path
    inputs: Frames  # sorted by time, only input messages of the DBC
    measured: Session | None  # session time = time since the first input frame, as predictions()
    t0_us: int  # frame time of the first input frame
    broken: WheelthermError | None = None  # the log broke here; inputs hold what came before

    @classmethod
    def from_session(cls, session: Session, path: Path, dbc: Database,
                     max_gap_s: float = MAX_GAP_S) -> Source:
        """The session's input frames (frame time = session time) and the session
        itself as the measurement, moved to start where the first input frame is."""
        check_gap(session, max_gap_s)
        inputs = input_frames(encode_session(session, dbc, predictions=False), dbc)
        if not len(inputs):
            raise WheelthermError(path, None, None, f"no input frames for {DBC_NAME}")
        t0_us = to_us(float(inputs.t[0]))
        measured = Session(session.time - t0_us / 1e6, session.channels, source=session.source)
        return cls(path, inputs, measured, t0_us)


def check_frame_gaps(path: Path, t: np.ndarray, max_gap_s: float) -> None:
    """Bad input if sorted frame times jump by more than max_gap_s (see session.check_gap)."""
    if t.size < 2:
        return
    steps = np.diff(t)
    i = int(np.argmax(steps))
    if steps[i] > max_gap_s:
        raise WheelthermError(path, None, "timestamp",
                              f"a gap of {steps[i]:.6g} s after frame time {t[i]:.6f} "
                              f"(more than {max_gap_s:g} s; --max-gap sets the limit)")


def _read_prefix(path: Path, err: WheelthermError, dbc: Database) -> Frames:
    """The frames of a text log before the line ``err`` names (read_log fails as a whole)."""
    assert err.line is not None
    with open(path, encoding="utf-8", errors="replace") as fh:
        head = [line for _, line in zip(range(err.line - 1), fh)]
    fd, tmp = tempfile.mkstemp(suffix=path.suffix)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.writelines(head)
        return read_log(tmp, dbc, require_inputs=False).frames
    except WheelthermError:
        return Frames.empty()
    finally:
        os.unlink(tmp)


def load_source(path: Path, dbc: Database, *, allow_partial: bool = False,
                max_gap_s: float = MAX_GAP_S) -> Source:
    broken: WheelthermError | None = None
    if path.suffix.lower() == ".csv":
        return Source.from_session(read_session(path), path, dbc, max_gap_s)
    try:
        result = read_log(path, dbc)
        frames = result.frames
        if result.partial and not allow_partial:
            broken = WheelthermError(path, None, None, f"{result.partial_reason} "
                                     "(--allow-partial accepts what was read)")
    except WheelthermError as exc:
        if exc.line is None:
            raise
        frames = _read_prefix(path, exc, dbc)
        broken = exc
    frames = frames.take(np.argsort(frames.t, kind="stable"))
    check_frame_gaps(path, frames.t, max_gap_s)
    inputs = input_frames(frames, dbc)
    if not len(inputs):
        if broken is not None:
            raise broken
        raise WheelthermError(path, None, None, f"no input frames for {DBC_NAME}")
    t0 = float(inputs.t[0])
    measured: Session | None
    try:
        measured = frames_to_session(frames, dbc, source=str(path), t0=t0, require_inputs=False)
    except WheelthermError as exc:
        log.warning("%s: no measured channels to compare with (%s)", path, exc.message)
        measured = None
    return Source(path, inputs, measured, to_us(t0), broken)
