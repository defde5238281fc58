"""What a replay's output frames say: the predictions, and how they compare.

:func:`predictions` decodes the ECU's output frames (CRC and alive counter
checked on the way) onto the time axis of the source's measurement;
:func:`check_expected` holds them against golden predictions (a
``.pred.csv`` of an earlier replay) within a tolerance per prediction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from cantools.database.can import Database

from .backends import Outputs, RunResult
from .codec import DecodeStats, Frames, frames_to_session
from .errors import WheelthermError
from .metrics import ErrorRow
from .session import CHANNELS, Kind, Session, held, hold, hold_index
from .source import TICK_US, Source

PRED_PREFIXES: tuple[str, ...] = tuple(
    dict.fromkeys(n[:-2] for n, c in CHANNELS.items() if c.kind is Kind.PREDICTION)
)


class NoPredictions(Exception):
    """No prediction could be decoded from the ECU's output frames."""


def predictions(src: Source, run: RunResult, dbc: Database, stats: DecodeStats) -> Session:
    """Predictions on the time axis of ``src.measured`` (time since the first
    input frame); NoPredictions says why there are none."""
    outs = Outputs.of(run.outputs)
    if not len(outs):
        raise NoPredictions("the ECU sent no output frames")
    if outs.tick[0] >= 0:
        t0 = src.t0_us / 1e6
        # on the wire: standard IDs, stamped with their tick's time
        frames = Frames(t0 + (outs.tick * TICK_US) / 1e6, outs.ids, outs.dlc, outs.data)
    else:
        if run.t0_bus is None:
            raise NoPredictions("no input frame of ours on the bus to start the time axis")
        t0 = run.t0_bus
        frames = outs
    try:
        return frames_to_session(frames, dbc, source="replay", t0=t0, require_inputs=False, stats=stats,
                                 counter_step=outs.every, max_gap_s=None)
    except WheelthermError as exc:
        raise NoPredictions(exc.message) from None


def no_overlap(rows: list[ErrorRow], pred: Session, measured: Session) -> str | None:
    """Why nothing was compared although the measurement has values, or None."""
    rows = [r for r in rows if measured.has_values(r.measured)]
    if not rows or any(r.n > 0 for r in rows):
        return None
    return (f"no prediction overlaps a measured value: predictions {pred.time[0]:.2f}..{pred.time[-1]:.2f} s, "
            f"measurement {measured.time[0]:.2f}..{measured.time[-1]:.2f} s")


def with_inputs(pred: Session, measured: Session | None) -> Session:
    """The predictions with the log's channels beside them: a session CSV that
    reads back (read_session wants the inputs) and serves as ``--expect``."""
    chans = dict(pred.channels)
    if measured is not None:
        idx = hold_index(measured.time, pred.time)
        for name, values in measured.channels.items():
            chans.setdefault(name, held(values, idx))
    return Session(pred.time, chans, source=pred.source)


def parse_tol(specs: Sequence[str]) -> dict[str, float]:
    """``VALUE`` for every prediction, or ``PREFIX=VALUE`` (TLinerPred=0.5) for one kind."""
    tol: dict[str, float] = {}
    for spec in specs:
        name, sep, value = spec.rpartition("=")
        try:
            v = float(value)
        except ValueError:
            raise WheelthermError(None, None, "--tol", f"not a number: {value!r}") from None
        if not math.isfinite(v) or v < 0:
            raise WheelthermError(None, None, "--tol", f"must be >= 0: {spec!r}")
        if not sep:
            tol.update(dict.fromkeys(PRED_PREFIXES, v))
        elif name in PRED_PREFIXES:
            tol[name] = v
        else:
            raise WheelthermError(None, None, "--tol", f"{name!r} is none of {', '.join(PRED_PREFIXES)}")
    return tol


def default_tol(dbc: Database) -> dict[str, float]:
    """One DBC step of each prediction signal: the firmware is deterministic."""
    out: dict[str, float] = {}
    for msg in dbc.messages:
        for s in msg.signals:
            if s.name[:-2] in PRED_PREFIXES:
                out[s.name[:-2]] = float(s.scale)
    return out


@dataclass(frozen=True)
class Deviation:
    channel: str
    n: int
    max_abs: float
    tol: float

    @property
    def ok(self) -> bool:
        return self.n > 0 and self.max_abs <= self.tol * (1 + 1e-9) + 1e-12


def check_expected(pred: Session, expected: Session, tol: dict[str, float]) -> tuple[list[Deviation], list[str]]:
    """Max |pred - expected| per prediction channel; problems that are not deviations."""
    problems: list[str] = []
    rows: list[Deviation] = []
    span = float(pred.time[-1]) if len(pred) else -math.inf
    if len(expected) and span < float(expected.time[-1]) - TICK_US / 1e6:
        problems.append(f"predictions end at {span:.2f} s, the expected ones at {float(expected.time[-1]):.2f} s")
    for name in expected.names[1:]:
        prefix = name[:-2]
        if prefix not in PRED_PREFIXES or not expected.has_values(name):
            continue
        if name not in pred:
            problems.append(f"{name}: expected, not predicted")
            continue
        inside = expected.time <= span + 1e-6
        ours = hold(pred.time, pred[name], expected.time)
        mask = inside & np.isfinite(expected[name]) & np.isfinite(ours)
        diff = np.abs(ours[mask] - expected[name][mask])
        rows.append(Deviation(name, int(diff.size), float(diff.max()) if diff.size else math.nan, tol[prefix]))
    return rows, problems


def format_deviations(rows: list[Deviation]) -> str:
    lines = [f"{'channel':<14} {'n':>7} {'max|diff|':>10} {'tol':>8}  result"]
    for r in rows:
        lines.append(f"{r.channel:<14} {r.n:>7} {r.max_abs:>10.4g} {r.tol:>8.4g}  {'ok' if r.ok else 'EXCEEDED'}")
    return "\n".join(lines)
