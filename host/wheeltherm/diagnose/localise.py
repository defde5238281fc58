"""diagnose, localisation: where the residual is (driving phase, speed band,
axle, corner, minute), and what the model cannot explain (held-out residual
well above the sensor's noise somewhere)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..calibrate import QUANTITIES
from ..core import CORNERS, Model, model_to_csv_units
from ..inputs import raw_input_matrix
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


def residuals_of(session: Session, phys: Phys, raw: np.ndarray | None = None) -> Residuals:
    """``raw``: the session's input matrix, if at hand (``Problem.raw``), so that
    it is not built again.  Only the outputs compared are converted (as
    ``core.outputs_to_channels`` converts them)."""
    model = Model(phys, "ref")
    lib = model.lib
    # frames off (wt_hl_run_quiet): the same outputs, a fifth less work
    out = model.run_raw(raw_input_matrix(session, lib.in_names) if raw is None else raw, frames=False)
    # the columns used, gathered in one pass over the run's rows (each of its
    # columns on its own is a strided walk through all of them)
    names = [*QUANTITIES.values(), "started", "v_x_ms", "a_y_ms2"]
    used = out[:, :, [lib.out_names.index(n) for n in names]]
    col = {name: i for i, name in enumerate(names)}
    del out
    speed = used[:, 0, col["v_x_ms"]].copy()
    ph = phases(session, speed, used[:, 0, col["a_y_ms2"]].copy())
    err = {}
    for q, output in QUANTITIES.items():
        for c, corner in enumerate(CORNERS):
            if q + corner in session and session.has_values(q + corner):
                pred = model_to_csv_units(output, used[:, c, col[output]])
                pred[~(used[:, c, col["started"]] > 0)] = np.nan
                err[q + corner] = pred - session[q + corner]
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
    if np.all(np.diff(res.time) > 0):  # the 100 Hz grid: each window is a slice
        lo = np.searchsorted(res.time, edges[:-1], side="left")
        hi = np.searchsorted(res.time, edges[:-1] + window_s, side="left")
        windows: list[slice | np.ndarray] = [slice(int(a), int(b)) for a, b in zip(lo, hi)]
    else:
        windows = [(res.time >= a) & (res.time < a + window_s) for a in edges[:-1]]
    for name, e in res.err.items():
        best = (-1.0, 0.0)
        for a, sel in zip(edges[:-1], windows):
            v = _rms(e[sel])
            if math.isfinite(v) and v > best[0]:
                best = (v, float(a))
        if best[0] >= 0:
            out.append((best[1], best[0] / scales.get(name, 1.0), name))
    return out


# --- what the model cannot explain ----------------------------------------------------

# A held-out residual counts as unexplained where its RMSE exceeds this many
# times the sensor's noise: below it, what is left is the sensor, not physics.
UNEXPLAINED_FACTOR = 3.0
NOISE_PERIOD_S = 0.5  # the noise estimate's sample period (that of the fit residuals)


@dataclass(frozen=True)
class Unexplained:
    quantity: str
    where: str        # "all corners", "corner RR", "phase braking", "speed 25-35 m/s"
    rmse: float       # held-out, CSV units (bar, degC)
    noise: float      # the sensor's noise, same units

    def as_json(self) -> dict:
        return {"quantity": self.quantity, "where": self.where, "rmse": round(self.rmse, 6),
                "noise": round(self.noise, 6)}


def sensor_noise(time: np.ndarray, values: np.ndarray) -> float:
    """The measurement's own noise, 1 sigma, from the data: second differences of
    successive readings at least NOISE_PERIOD_S apart cancel a smooth signal and
    leave 6 sigma^2 of white noise (median absolute deviation, so braking steps
    do not count).  A held reading (TPMS between updates) is one reading.
    Floored at the resolution's quantisation noise (smallest step / sqrt(12))."""
    ok = np.isfinite(values)
    t, v = time[ok], values[ok]
    if v.size < 10:
        return math.nan
    new = np.r_[True, np.diff(v) != 0.0]       # a held value counts once
    t, v = t[new], v[new]
    slot = np.floor((t - t[0]) / NOISE_PERIOD_S)
    x = v[np.r_[True, np.diff(slot) > 0]]
    steps = np.abs(np.diff(np.unique(v)))
    lsb = float(steps.min()) if steps.size else 0.0
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    mad = float(np.median(np.abs(d2 - np.median(d2)))) if d2.size else 0.0
    return max(1.4826 * mad / math.sqrt(6.0), lsb / math.sqrt(12.0))


def noise_by_quantity(session: Session, names: list[str]) -> dict[str, float]:
    """Per measured quantity, the median over its corners of ``sensor_noise``."""
    acc: dict[str, list[float]] = {}
    for n in names:
        s = sensor_noise(session.time, session[n])
        if math.isfinite(s):
            acc.setdefault(n[:-2], []).append(s)
    return {q: float(np.median(v)) for q, v in acc.items()}


def unexplained(loc: dict[str, dict[str, dict[str, float]]], res: Residuals, mask: np.ndarray,
                noise: dict[str, float], factor: float = UNEXPLAINED_FACTOR) -> list[Unexplained]:
    """Where the held-out residual (``localise`` over ``mask``) stays above ``factor``
    times the noise: per quantity all corners together, and the worst bucket of
    each view (corner, phase, speed band) that is above, worst first."""
    out: list[Unexplained] = []
    for q, sigma in noise.items():
        names = [n for n in res.err if n[:-2] == q]
        if not names or not sigma > 0:
            continue
        overall = _rms(np.concatenate([res.err[n][mask] for n in names]))
        found = []
        if math.isfinite(overall) and overall > factor * sigma:
            found.append(Unexplained(q, "all corners", overall, sigma))
        for view in ("corner", "phase", "speed"):
            rows = [(b, v.get(q, math.nan)) for b, v in loc[view].items()]
            rows = [(b, r) for b, r in rows if math.isfinite(r) and r > factor * sigma]
            if rows:
                b, r = max(rows, key=lambda x: x[1])
                found.append(Unexplained(q, f"{view} {b}", r, sigma))
        out += found
    return sorted(out, key=lambda u: -u.rmse / u.noise)
