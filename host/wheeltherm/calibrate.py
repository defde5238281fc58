"""Least-squares calibration of knobs against a session, through the core.

The session is converted once to the raw input matrix the batch runner
takes; every evaluation then compiles a parameter set (wt_params_compile,
which also rejects unphysical values) and runs the reference build of
firmware/core over it at 10 ms.  Only the comparison is decimated: the
residuals are taken every ``sample_period_s`` (default 0.5 s, twice the
TPMS rate), where the measured channel has a value.

Residuals are normalised per channel (``Channel.scale``): by the channel's
spread over the fit part at first, and by ``normalise_by(start)`` by the
fit-part RMSE of the starting model (floored by the sensor class in
``ACCURACY``), and divided by sqrt(samples) so that every channel counts once
whatever its rate.  The fit uses the first ``fit_fraction`` of the session
(the model runs only that far while fitting); the rest is held out.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .core import CORNERS, Model, library, model_to_csv_units
from .errors import WheelthermError
from .effects import KnobSpace
from .inputs import TPMS_OK_STATUS, raw_input_matrix
from .params import Phys
from .session import Session

log = logging.getLogger(__name__)

# measured prefix -> the core output it is compared with
QUANTITIES: dict[str, str] = {
    "pTyre": "p_gauge_kpa",
    "TTyreGas": "t_gas_k",
    "TLiner": "t_liner_k",
    "TDisc": "t_disc_k",
}
# Floors of the normalising spread: about what the sensors resolve and drift.
ACCURACY: dict[str, float] = {"pTyre": 0.005, "TTyreGas": 0.5, "TLiner": 1.0, "TDisc": 3.0}
BAD_POINT = 1e3  # residual of a parameter set the core refuses to compile


@dataclass
class Channel:
    name: str            # CSV contract name, e.g. TLinerRR
    quantity: str        # prefix, e.g. TLiner
    corner: int
    idx: np.ndarray      # session ticks of the samples
    meas: np.ndarray
    fit: np.ndarray      # bool per sample: in the fit part
    scale: float


@dataclass
class Evaluation:
    pred: dict[str, np.ndarray]          # per channel, at its samples
    rmse_fit: dict[str, float]
    rmse_test: dict[str, float]
    cost_fit: float                      # sum of squared normalised residuals


@dataclass
class FitResult:
    knobs: dict[str, float]
    phys: Phys
    evaluation: Evaluation
    nfev: int


class Problem:
    """One session made ready for many model runs."""

    def __init__(self, session: Session, *, fit_fraction: float = 0.6,
                 sample_period_s: float = 0.5) -> None:
        self.session = session
        self.lib = library("ref")
        self.raw = raw_input_matrix(session, self.lib.in_names)
        self.n = len(session)
        self.n_fit = int(round(self.n * fit_fraction))
        self.t_split = float(session.time[min(self.n_fit, self.n - 1)])
        self.col = {name: i for i, name in enumerate(self.lib.out_names)}
        step = max(1, int(round(sample_period_s / float(np.median(np.diff(session.time[:1000]))))))
        grid_idx = np.arange(0, self.n, step)
        self.channels: list[Channel] = []
        for quantity in QUANTITIES:
            for c, corner in enumerate(CORNERS):
                name = quantity + corner
                if name not in session:
                    continue
                v = session[name][grid_idx]
                ok = np.isfinite(v)
                status = f"TpmsStatus{corner}"
                if quantity in ("pTyre", "TTyreGas") and status in session:
                    ok &= np.isin(np.nan_to_num(session[status][grid_idx], nan=3.0), TPMS_OK_STATUS)
                idx = grid_idx[ok]
                fit = idx < self.n_fit
                if fit.sum() < 10 or (~fit).sum() < 10:
                    continue
                vals = v[ok]
                if float(np.ptp(vals)) == 0.0:
                    continue  # a constant reading measures nothing
                scale = max(float(np.std(vals[fit])), ACCURACY[quantity])
                self.channels.append(Channel(name, quantity, c, idx, vals, fit, scale))

    @property
    def names(self) -> list[str]:
        return [ch.name for ch in self.channels]

    def run(self, phys: Phys, upto: int | None = None) -> np.ndarray | None:
        try:
            model = Model(phys, "ref")
        except WheelthermError:
            return None
        raw = self.raw if upto is None else self.raw[:upto]
        return model.run_raw(raw)

    def predictions(self, out: np.ndarray) -> dict[str, np.ndarray]:
        return {ch.name: self.predictions_of(out, ch) for ch in self.channels}

    def residuals(self, out: np.ndarray | None) -> np.ndarray:
        """Normalised fit-part residuals of a run (``BAD_POINT`` everywhere if it failed)."""
        parts = []
        for ch in self.channels:
            n_fit = int(ch.fit.sum())
            if out is None:
                parts.append(np.full(n_fit, BAD_POINT))
                continue
            pred = self.predictions_of(out, ch)[:n_fit]
            r = (pred - ch.meas[:n_fit]) / ch.scale / math.sqrt(n_fit)
            parts.append(np.where(np.isfinite(r), r, 0.0))
        return np.concatenate(parts)

    def predictions_of(self, out: np.ndarray, ch: Channel) -> np.ndarray:
        """Predicted values at the channel's samples (NaN before its corner started)."""
        idx = ch.idx[ch.idx < out.shape[0]]
        v = model_to_csv_units(QUANTITIES[ch.quantity], out[idx, ch.corner, self.col[QUANTITIES[ch.quantity]]])
        v[out[idx, ch.corner, self.col["started"]] <= 0] = np.nan
        return v

    def normalise_by(self, phys: Phys) -> None:
        """Scale every channel by the fit-part RMSE of this (starting) model."""
        ev = self.evaluate(phys)
        for ch in self.channels:
            r = ev.rmse_fit[ch.name]
            ch.scale = max(r if math.isfinite(r) else ch.scale, ACCURACY[ch.quantity])

    def evaluate(self, phys: Phys) -> Evaluation:
        out = self.run(phys)
        if out is None:
            nan = {ch.name: math.nan for ch in self.channels}
            return Evaluation({}, nan, dict(nan), math.inf)
        pred = self.predictions(out)
        rmse_fit, rmse_test = {}, {}
        cost = 0.0
        for ch in self.channels:
            e = pred[ch.name] - ch.meas
            good = np.isfinite(e)
            f, t = good & ch.fit, good & ~ch.fit
            rmse_fit[ch.name] = float(np.sqrt(np.mean(e[f] ** 2))) if f.any() else math.nan
            rmse_test[ch.name] = float(np.sqrt(np.mean(e[t] ** 2))) if t.any() else math.nan
            cost += float(np.mean((e[f] / ch.scale) ** 2)) if f.any() else 0.0
        return Evaluation(pred, rmse_fit, rmse_test, cost)

    def fit(self, start: Phys, knob_names: list[str], init: dict[str, float] | None = None,
            max_nfev: int = 60) -> FitResult:
        """Move the knobs to minimise the fit-part residuals; score on everything."""
        space = KnobSpace(start, knob_names)
        theta0 = space.theta(init or {})

        def fun(theta: np.ndarray) -> np.ndarray:
            return self.residuals(self.run(space.phys(theta), self.n_fit))

        res = least_squares(fun, theta0, bounds=(space.lo - 1e-12, space.hi + 1e-12),
                            method="trf", diff_step=1e-2, x_scale=1.0, ftol=1e-4, xtol=1e-4,
                            max_nfev=max_nfev)
        values = space.values(res.x)
        phys = space.phys(res.x)
        return FitResult(values, phys, self.evaluate(phys), int(res.nfev))
