"""Predicted vs measured: error metrics per corner and channel, and driving phases.

Errors are prediction minus measurement, counted only at instants where the
measurement has a value (an empty CSV cell is "not measured", not zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .session import CHANNELS, CORNERS, Session, hold

# (measured prefix, predicted prefix): what the sensors of issue 2 can check.
PAIRS: tuple[tuple[str, str], ...] = (
    ("pTyre", "pTyrePred"),
    ("TTyreGas", "TGasPred"),
    ("TLiner", "TLinerPred"),
    ("TDisc", "TDiscPred"),
)


@dataclass(frozen=True)
class ErrorRow:
    corner: str
    measured: str
    predicted: str
    unit: str
    n: int
    rmse: float
    max_abs: float
    bias: float  # mean of predicted - measured


def _align(pred: Session, meas: Session, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Prediction values at the measurement's instants (held), inside the prediction's span."""
    if len(pred) == len(meas) and np.allclose(pred.time, meas.time, rtol=0, atol=1e-6):
        return pred[name], np.ones(len(meas), dtype=bool)
    inside = (meas.time >= pred.time[0] - 1e-6) & (meas.time <= pred.time[-1] + 1e-6)
    return hold(pred.time, pred[name], meas.time), inside


def compare(
    pred: Session,
    meas: Session,
    *,
    corners: tuple[str, ...] = CORNERS,
    t_from: float | None = None,
    t_to: float | None = None,
) -> list[ErrorRow]:
    """RMSE, max |error|, bias and sample count for every pair present in both sessions."""
    rows: list[ErrorRow] = []
    for corner in corners:
        for m_prefix, p_prefix in PAIRS:
            m_name, p_name = m_prefix + corner, p_prefix + corner
            if m_name not in meas or p_name not in pred:
                continue
            p_vals, inside = _align(pred, meas, p_name)
            mask = inside & np.isfinite(meas[m_name]) & np.isfinite(p_vals)
            if t_from is not None:
                mask &= meas.time >= t_from
            if t_to is not None:
                mask &= meas.time <= t_to
            err = p_vals[mask] - meas[m_name][mask]
            n = int(err.size)
            rows.append(ErrorRow(
                corner, m_name, p_name, CHANNELS[m_name].unit, n,
                float(np.sqrt(np.mean(err**2))) if n else math.nan,
                float(np.max(np.abs(err))) if n else math.nan,
                float(np.mean(err)) if n else math.nan,
            ))
    return rows


def _fmt(value: float, unit: str) -> str:
    if math.isnan(value):
        return "-"
    # Pressures in mbar read better than in bar with four decimals.
    return f"{value * 1000:.1f}" if unit == "bar" else f"{value:.2f}"


def format_table(rows: list[ErrorRow]) -> str:
    """Plain-text table, columns aligned; pressures shown in mbar."""
    header = ("corner", "measured", "predicted", "unit", "n", "RMSE", "max|err|", "bias")
    body = [
        (r.corner, r.measured, r.predicted, "mbar" if r.unit == "bar" else r.unit, str(r.n),
         _fmt(r.rmse, r.unit), _fmt(r.max_abs, r.unit), _fmt(r.bias, r.unit))
        for r in rows
    ]
    widths = [max(len(x) for x in col) for col in zip(header, *body)]
    left = 4  # text columns are left-aligned, numbers right-aligned

    def line(cells: tuple[str, ...]) -> str:
        return "  ".join(
            c.ljust(w) if i < left else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))
        ).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), rule, *(line(b) for b in body)])


# --- driving phases ------------------------------------------------------------------

STANDSTILL, BRAKING, CORNER, STRAIGHT = "standstill", "braking", "corner", "straight"
PHASES: tuple[str, ...] = (STANDSTILL, BRAKING, CORNER, STRAIGHT)


def phases(
    session: Session,
    speed_ms: np.ndarray,
    a_lat_ms2: np.ndarray,
    *,
    brake_bar: float = 2.0,
    standstill_mps: float = 1.0,
    corner_mps2: float = 3.0,
) -> np.ndarray:
    """One label per instant, in this priority: standstill, braking, corner, straight.

    Speed and lateral acceleration are the core estimator's (``Model.run``:
    ``vVehicle``, ``aLatVehicle``), so that there is one estimator, in C."""
    brake = np.maximum(session["pBrakeF"], session["pBrakeR"])
    return np.select(
        [speed_ms < standstill_mps, brake > brake_bar, np.abs(a_lat_ms2) > corner_mps2],
        [STANDSTILL, BRAKING, CORNER],
        default=STRAIGHT,
    )
