"""diagnose, localisation: where the residual is (driving phase, speed band,
axle, corner, minute), and what the model cannot explain (held-out residual
well above the sensor's noise somewhere)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import CORNERS, Model
from ..metrics import PHASES, phases
from ..params import Phys
from ..session import Session

SPEED_BANDS_MS = (0.0, 1.0, 15.0, 25.0, 35.0, math.inf)


@dataclass
class Residuals:
    """Prediction minus measurement at every 100 Hz instant a channel has a value."""
    time: np.ndarray
    phase: np.ndarray
    speed_ms: np.ndarray
    err: dict[str, np.ndarray]


def residuals_of(session: Session, phys: Phys) -> Residuals:
    pred = Model(phys, "ref").run(session)
    speed = pred["vVehicle"]
    ph = phases(session, speed, pred["aLatVehicle"])
    pred_prefix = {"pTyre": "pTyrePred", "TTyreGas": "TGasPred", "TLiner": "TLinerPred",
                   "TDisc": "TDiscPred"}
    err = {}
    for q, p in pred_prefix.items():
        for c in CORNERS:
            if q + c in session and session.has_values(q + c):
                err[q + c] = pred[p + c] - session[q + c]
    return Residuals(session.time, ph, speed, err)


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan


def localise(res: Residuals, mask: np.ndarray) -> dict[str, dict[str, dict[str, float]]]:
    """{view: {bucket: {quantity-or-channel: rmse}}} over the instants in mask."""
    out: dict[str, dict[str, dict[str, float]]] = {"phase": {}, "speed": {}, "axle": {}, "corner": {}}
    quantities = list(dict.fromkeys(n[:-2] for n in res.err))
    for p in PHASES:
        sel = mask & (res.phase == p)
        out["phase"][p] = {q: _rms(np.concatenate([res.err[n][sel] for n in res.err if n[:-2] == q]))
                           for q in quantities}
    for lo, hi in zip(SPEED_BANDS_MS[:-1], SPEED_BANDS_MS[1:]):
        sel = mask & (res.speed_ms >= lo) & (res.speed_ms < hi)
        label = f"{lo:.0f}-{hi:.0f} m/s" if math.isfinite(hi) else f">{lo:.0f} m/s"
        out["speed"][label] = {q: _rms(np.concatenate([res.err[n][sel] for n in res.err
                                                       if n[:-2] == q])) for q in quantities}
    for axle, corners in (("front", ("FL", "FR")), ("rear", ("RL", "RR"))):
        out["axle"][axle] = {q: _rms(np.concatenate([res.err[n][mask] for n in res.err
                                                     if n[:-2] == q and n[-2:] in corners]))
                             for q in quantities}
    for c in CORNERS:
        out["corner"][c] = {q: _rms(res.err[q + c][mask]) for q in quantities if q + c in res.err}
    return out


def worst_windows(res: Residuals, scales: dict[str, float], window_s: float = 60.0
                  ) -> list[tuple[float, float, str]]:
    """Per channel, the window with the largest normalised RMS residual."""
    out = []
    edges = np.arange(res.time[0], res.time[-1] + window_s, window_s)
    for name, e in res.err.items():
        best = (-1.0, 0.0)
        for a in edges[:-1]:
            sel = (res.time >= a) & (res.time < a + window_s)
            v = _rms(e[sel])
            if math.isfinite(v) and v > best[0]:
                best = (v, float(a))
        if best[0] >= 0:
            out.append((best[1], best[0] / scales.get(name, 1.0), name))
    return out
