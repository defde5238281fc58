"""Least-squares calibration of knobs against a session, through the core.

The session is converted once to the raw input matrix the batch runner
takes; every evaluation then compiles a parameter set (wt_params_compile,
which also rejects unphysical values) and runs the reference build of
firmware/core over it at 10 ms.  Only the comparison is decimated: the
residuals are taken every ``sample_period_s`` (default 0.5 s, twice the
TPMS rate), where the measured channel has a value, and the core returns
only the ticks of that grid.  The app runs once per session
(``wt_hl_record``: what it hands the model each tick, which depends on the
parameters only through the few fields of ``WT_HL_APP_PARAMS``, none of them
a knob); every evaluation then runs the model alone over that recording
(``wt_hl_run_recorded``: the same doubles as the app's run with its output
frames off, ``wt_hl_run_quiet``, for half the work), or the app again when a
parameter set changes one of those fields.

Evaluations run side by side (``wheeltherm.parallel``): the columns of the
finite-difference Jacobian on ``workers`` threads (the core releases the
GIL), BLAS on one thread.  A parameter set run before over the same ticks is
not run again (``RUN_CACHE`` runs kept), and one that differs from a kept run
only in one axle's part of the per-axle parameters (a column of the disc
mass, pad mu or k_conv of one axle) runs only that axle's corners, the other
axle's taken from the kept run (``Problem._axle_base``: the same doubles).

Residuals are normalised per channel (``Channel.scale``): by the channel's
spread over the fit part at first, and by ``normalise_by(start)`` by the
fit-part RMSE of the starting model (floored by the sensor class in
``ACCURACY``), and divided by sqrt(samples) so that every channel counts once
whatever its rate.  The fit uses the first ``fit_fraction`` of the session
(the model runs only that far while fitting); the rest is held out.

Uncertainty (``Estimate``).  At the solution, the Jacobian J of the
normalised residuals with respect to theta = ln(knob value) gives the
Gauss-Newton covariance  cov = s^2 (J^T J)^+,  s^2 = sum r^2 / (m - p), as
scipy's curve_fit does; sqrt(cov_ii) is then the relative (1-sigma)
uncertainty of knob i.  Thermal residuals are strongly autocorrelated, so m
samples hold far fewer independent ones: cov is inflated by m / m_eff, with
m_eff = sum over channels of n (1 - rho1) / (1 + rho1) (rho1 the lag-one
autocorrelation of the channel's fit-part residual).  A knob the session
cannot determine is one whose relative uncertainty exceeds
``UNDETERMINED_REL`` or that lies along a direction of J whose singular value
is below ``RANK_TOL`` of the largest (rank deficient: another knob can take
its place; J^T J gets a ridge of (RANK_TOL sigma_max)^2, so such a knob shows
a huge uncertainty rather than breaking the inverse); a knob fitted onto its
bound is reported as such (its uncertainty is not defined there).
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from scipy.linalg import qr
from scipy.optimize import least_squares, lsq_linear
from scipy.optimize._numdiff import approx_derivative  # what least_squares' own '2-point' Jacobian calls

from .core import AXLE_CORNERS, CORNERS, Model, Recording, library, model_to_csv_units
from .errors import WheelthermError
from .effects import KnobSpace
from .inputs import TPMS_OK_STATUS, raw_input_matrix
from .parallel import Evaluations, single_threaded_blas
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
UNDETERMINED_REL = 0.5   # relative 1-sigma above which a knob is "not determined"
RANK_TOL = 1e-3          # singular value / largest below which a direction is unobserved
RUN_CACHE = 16           # runs kept by Problem.run
DIFF_STEP = 1e-2         # relative finite-difference step of Problem.fit's Jacobian
FRESH_STEP = 0.02        # finite-difference step in ln(knob) of Problem.extend(fresh=True)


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
class Estimate:
    """One fitted knob and how well the session determines it."""
    name: str
    value: float
    start: float
    lo: float
    hi: float
    rel_sigma: float          # 1-sigma relative uncertainty (inf: unobserved)
    at_bound: bool
    determined: bool
    correlated_with: str | None  # the knob it trades off most with
    correlation: float

    def as_json(self) -> dict:
        def num(v: float) -> float | None:
            return round(v, 6) if math.isfinite(v) else None
        return {"value": num(self.value), "start": num(self.start), "bounds": [num(self.lo), num(self.hi)],
                "rel_sigma": num(self.rel_sigma), "at_bound": self.at_bound, "determined": self.determined,
                "correlated_with": self.correlated_with, "correlation": num(self.correlation)}


@dataclass
class PendingJacobian:
    """A fit's Jacobian at its solution, not taken while the fit ran
    (``Problem.fit`` stopped at its last evaluation, where least_squares would
    have taken it only to return it): taken on first use of the fit's
    ``jac`` or ``estimates`` through ``problem``, the same doubles."""
    start: Phys
    names: list[str]
    theta: np.ndarray
    f0: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray]
    with_uncertainty: bool
    # None in a process the fit was not made in, until ``Problem.adopt``
    problem: "Problem | None" = field(default=None, repr=False, compare=False)
    taken: "tuple[np.ndarray, dict[str, Estimate] | None] | None" = field(default=None, repr=False)
    held: dict[str, float] = field(default_factory=dict)  # the fit's held knobs (KnobSpace)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "problem": None}  # not the problem: pickled back from a worker

    def take(self) -> "tuple[np.ndarray, dict[str, Estimate] | None]":
        if self.taken is None:
            if self.problem is None:
                raise RuntimeError("a fit's pending Jacobian without its problem: Problem.adopt(fit) first")
            self.taken = self.problem.jacobian_at(self)
        return self.taken


@dataclass
class FitResult:
    knobs: dict[str, float]
    phys: Phys
    evaluation: Evaluation
    nfev: int
    _estimates: dict[str, Estimate] | None = None
    _jac: np.ndarray | None = None       # d residuals / d theta at the solution
    residuals: np.ndarray | None = None  # normalised fit-part residuals there
    pending: PendingJacobian | None = None  # _jac and _estimates when first used
    # knobs of ``knobs`` the fit held where an earlier fit left them (``Problem.fit``'s
    # ``held``): the Jacobian and the estimates are the moved knobs' only
    held: tuple[str, ...] = ()

    @property
    def estimates(self) -> dict[str, Estimate] | None:
        return self.pending.take()[1] if self.pending is not None else self._estimates

    @property
    def jac(self) -> np.ndarray | None:
        return self.pending.take()[0] if self.pending is not None else self._jac

    @property
    def undetermined(self) -> list[str]:
        return [e.name for e in (self.estimates or {}).values() if not e.determined]


def effective_fraction(problem: "Problem", residuals: np.ndarray) -> float:
    """m_eff / m of a residual vector laid out as ``Problem.residuals`` lays it out."""
    m_eff, m, start = 0.0, 0, 0
    for ch in problem.channels:
        n = int(ch.fit.sum())
        r = residuals[start:start + n]
        start += n
        m += n
        if n < 3 or not np.any(r):
            m_eff += n
            continue
        rc = r - r.mean()
        den = float(np.dot(rc, rc))
        rho = float(np.dot(rc[1:], rc[:-1]) / den) if den > 0 else 0.0
        rho = min(max(rho, 0.0), 0.999)
        m_eff += n * (1.0 - rho) / (1.0 + rho)
    return max(m_eff, 1.0) / max(m, 1)


def estimates(space: KnobSpace, theta: np.ndarray, jac: np.ndarray, residuals: np.ndarray,
              eff_fraction: float) -> dict[str, Estimate]:
    """Per-knob uncertainty from the Jacobian at the solution (module docstring)."""
    m, p = jac.shape
    values = space.values(theta)
    at_lo = theta <= space.lo + 1e-6
    at_hi = theta >= space.hi - 1e-6
    free = ~(at_lo | at_hi)
    dof = max(m - p, 1)
    s2 = float(np.dot(residuals, residuals)) / dof / max(eff_fraction, 1e-6)
    cov = np.full((p, p), np.inf)
    if free.any():
        # a ridge of RANK_TOL * the largest singular value: a direction the
        # data do not see gets a huge variance instead of breaking the inverse
        jf = jac[:, free]
        sv_max = float(np.linalg.norm(jf, 2))
        lam = (RANK_TOL * sv_max) ** 2 if sv_max > 0 else 1.0
        cov_f = np.linalg.inv(jf.T @ jf + lam * np.eye(jf.shape[1])) * s2
        idx = np.flatnonzero(free)
        cov[np.ix_(idx, idx)] = cov_f
    out: dict[str, Estimate] = {}
    sig = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    for i, name in enumerate(space.names):
        rel = float(sig[i]) if math.isfinite(sig[i]) else math.inf
        partner, corr = None, math.nan
        if math.isfinite(rel) and rel > 0:
            best = 0.0
            for j in range(p):
                if j != i and math.isfinite(sig[j]) and sig[j] > 0 and math.isfinite(cov[i, j]):
                    c = float(cov[i, j] / (sig[i] * sig[j]))
                    if abs(c) > abs(best):
                        best, partner = c, space.names[j]
            corr = best
        x0 = float(space.x0[i])
        bound = bool(at_lo[i] or at_hi[i])
        out[name] = Estimate(name, values[name], x0, x0 * math.exp(space.lo[i]), x0 * math.exp(space.hi[i]),
                             rel, bound, (not bound) and rel <= UNDETERMINED_REL, partner, corr)
    return out


def bounded_lstsq(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``lsq_linear(a, b, bounds=(lo, hi)).x`` for a tall ``a`` (m residuals,
    p knobs, m >> p), solved on p + 1 rows instead of m.  The QR of [a | b]
    is [[R, Q^T b], [0, c]] with |c| the part of b no column of a reaches,
    so ||a x - b||^2 = ||R x - Q^T b||^2 + c^2 for every x: [R; 0] x ~
    [Q^T b; |c|] has the same cost function (also the cost lsq_linear's
    stopping rule divides by) and the same bounded minimum, found by the same
    trf iterations on 18 rows instead of some 23,000, whose matrix-vector
    products (some 200 a call, each a pass over a 3 MB Jacobian) made the
    screens' steps a tenth of diagnose's CPU.  The two agree to rounding,
    which in the directions the session hardly sees (undetermined knobs:
    tiny singular values) reaches about 1e-7 of the step; the cost to 1e-11."""
    m, p = a.shape
    if m <= p + 1:
        return lsq_linear(a, b, bounds=(lo, hi)).x
    ab = np.empty((m, p + 1), order="F")  # LAPACK's own layout: no copy inside qr
    ab[:, :p] = a
    ab[:, p] = b
    r = qr(ab, mode="r", overwrite_a=True, check_finite=False)[0]
    reduced_a = np.vstack([r[:p, :p], np.zeros((1, p))])
    return lsq_linear(reduced_a, np.append(r[:p, p], abs(r[p, p])), bounds=(lo, hi)).x


class _FitSamples:
    """Where ``Problem.residuals`` takes every channel's fit-part samples from
    in a run (flat indices of row of the sample grid, corner, output column),
    laid out channel after channel, with each sample's measurement and
    divisors; the blocks of one core output (channels are ordered by
    quantity)."""

    def __init__(self, problem: "Problem", scales: tuple[float, ...]) -> None:
        self.scales = scales
        rows, corners, cols, meas, scale, sqrt_n = [], [], [], [], [], []
        self.blocks: list[tuple[str, int, int]] = []
        start = 0
        for ch in problem.channels:
            n_fit = int(ch.fit.sum())
            output = QUANTITIES[ch.quantity]
            rows.append(ch.idx[:n_fit] // problem.every)
            corners.append(np.full(n_fit, ch.corner))
            cols.append(np.full(n_fit, problem.col[output]))
            meas.append(ch.meas[:n_fit])
            scale.append(np.full(n_fit, ch.scale))
            sqrt_n.append(np.full(n_fit, math.sqrt(n_fit)))
            if self.blocks and self.blocks[-1][0] == output:
                self.blocks[-1] = (output, self.blocks[-1][1], start + n_fit)
            else:
                self.blocks.append((output, start, start + n_fit))
            start += n_fit
        at = (np.concatenate(rows) * len(CORNERS) + np.concatenate(corners)) * len(problem.col)
        self.value_at = at + np.concatenate(cols)
        self.started_at = at + problem.col["started"]
        self.meas, self.scale, self.sqrt_n = (np.concatenate(x) for x in (meas, scale, sqrt_n))
        self.last_row = int(np.concatenate(rows).max()) if at.size else -1


F = TypeVar("F", bound=Callable[..., Any])


def _evaluating(method: F) -> F:
    """Run a fit with ``self._evaluations`` (the Jacobian's columns on
    ``self.workers`` threads) and BLAS on one thread."""
    @functools.wraps(method)
    def wrapper(self: "Problem", *args: Any, **kwargs: Any) -> Any:
        if self._evaluations is not None:  # nested
            return method(self, *args, **kwargs)
        with single_threaded_blas(), Evaluations(self.workers) as evaluations:
            self._evaluations = evaluations
            try:
                return method(self, *args, **kwargs)
            finally:
                self._evaluations = None
    return wrapper  # type: ignore[return-value]


class Problem:
    """One session made ready for many model runs."""

    def __init__(self, session: Session, *, fit_fraction: float = 0.6,
                 sample_period_s: float = 0.5, workers: int | None = None,
                 sampled_runs: bool = True, quiet_runs: bool = True, recorded_runs: bool = True) -> None:
        self.session = session
        self.workers = workers  # threads of the Jacobian's evaluations (None: parallel.default_workers)
        self.lib = library("ref")
        self.raw = raw_input_matrix(session, self.lib.in_names)
        self.n = len(session)
        self.n_fit = int(round(self.n * fit_fraction))
        self.t_split = float(session.time[min(self.n_fit, self.n - 1)])
        self.col = {name: i for i, name in enumerate(self.lib.out_names)}
        step = max(1, int(round(sample_period_s / float(np.median(np.diff(session.time[:1000]))))))
        grid_idx = np.arange(0, self.n, step)
        # the core returns every `every`-th tick: the sample grid (1: every tick)
        self.every = step if sampled_runs else 1
        # the app's output frames off (wt_hl_run_quiet): the same outputs
        self.frames = not quiet_runs
        # the model alone on the app's recorded inputs (recorded at the first run)
        self.recorded = recorded_runs
        self._recording: Recording | None = None
        self._runs: dict[tuple[bytes, int | None], np.ndarray | None] = {}
        self._runs_lock = threading.Lock()
        # the cached runs made on the recording (``_axle_base``), and each
        # compiled double's axle (-1: shared)
        self._recorded_runs: set[tuple[bytes, int | None]] = set()
        self._param_axles = self.lib.param_axles()
        self._evaluations: Evaluations | None = None  # set while a fit runs (_evaluating)
        self._samples: _FitSamples | None = None  # residuals' gather indices (_fit_samples)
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
        """The core over the first ``upto`` ticks (all: None), at the sample
        grid's ticks (row j is tick j * ``every``); None if the parameter set
        does not compile.  Callers do not modify the array (it may be cached).
        Only the prediction columns and ``started`` are certain to be written
        (``CoreLibrary.run_recorded``)."""
        try:
            model = Model(phys, "ref")
        except WheelthermError:
            return None
        key = (bytes(model.compiled), upto)
        with self._runs_lock:
            if key in self._runs:
                return self._runs[key]
            whole = self._runs.get((key[0], None))
            base = self._axle_base(key) if whole is None else None
        if whole is not None and upto is not None:
            # the first ticks of a whole run are the shorter run: the same state, step by step
            return whole[:-(-upto // self.every)]
        out = self._run_recorded(model, upto, base)
        recorded = out is not None
        if out is None:
            raw = self.raw if upto is None else self.raw[:upto]
            out = model.run_raw(raw, self.every, self.frames)
        out.flags.writeable = False
        with self._runs_lock:
            self._runs[key] = out
            if recorded:
                self._recorded_runs.add(key)
            while len(self._runs) > RUN_CACHE:
                self._recorded_runs.discard(old := next(iter(self._runs)))
                del self._runs[old]
        return out

    def knob_axles(self, start: Phys, names: list[str]) -> dict[str, frozenset[int]]:
        """The axles (0 front, 1 rear; -1: a field both share) whose compiled
        parameters each knob moves, read off the core's compiled doubles
        (``CoreLibrary.param_axles``) with the knob stepped from its start:
        a knob of one axle only reaches that axle's corners
        (``_axle_base``).  Empty for a knob that moves nothing there."""
        out: dict[str, frozenset[int]] = {}
        for name in names:
            space = KnobSpace(start, [name])
            h = 0.1 if space.hi[0] >= 0.1 else -0.1
            try:
                a, b = (np.frombuffer(bytes(Model(space.phys(np.array([t])), "ref").compiled), dtype=np.uint64)
                        for t in (0.0, h))
            except WheelthermError:
                out[name] = frozenset({-1})  # not compiled there: taken as reaching everything
                continue
            out[name] = frozenset(int(x) for x in np.unique(self._param_axles[a != b]))
        return out

    def _axle_base(self, key: tuple[bytes, int | None]) -> tuple[int, np.ndarray] | None:
        """A cached run on the recording over the same ticks whose parameters
        differ from ``key``'s only in one axle's part of the per-axle fields
        (a Jacobian's column of an axle's knob, beside its centre): that axle
        and the run, whose other axle's corners are this run's (the corners
        share nothing a parameter of the other axle reaches:
        ``wt_hl_run_recorded_corners``).  Called with the lock held."""
        if not self.recorded or self.frames:
            return None
        mine = np.frombuffer(key[0], dtype=np.uint64)
        for other in reversed(self._runs):
            if other[1] != key[1] or other not in self._recorded_runs or self._runs[other] is None:
                continue
            axles = np.unique(self._param_axles[mine != np.frombuffer(other[0], dtype=np.uint64)])
            if axles.size == 1 and axles[0] >= 0:
                base = self._runs.pop(other)
                self._runs[other] = base  # kept as the most recent: the next columns' centre too
                return int(axles[0]), base
        return None

    def _run_recorded(self, model: Model, upto: int | None,
                      base: tuple[int, np.ndarray] | None = None) -> np.ndarray | None:
        """The model alone on the recording; with ``base`` (``_axle_base``),
        only the changed axle's corners, the other's from the base run."""
        if not self.recorded or self.frames or model.kind != "ref":
            return None
        with self._runs_lock:
            if self._recording is None:
                self._recording = model.lib.record(model.params, self.raw)
        if base is None:
            return model.lib.run_recorded(model.params, self._recording, self.every, upto)
        axle, run = base
        out = model.lib.run_recorded(model.params, self._recording, self.every, upto, AXLE_CORNERS[axle])
        if out is not None:
            kept = [c for c in range(len(CORNERS)) if not (AXLE_CORNERS[axle] >> c) & 1]
            out[:, kept, :] = run[:, kept, :]
        return out

    def predictions(self, out: np.ndarray) -> dict[str, np.ndarray]:
        return {ch.name: self.predictions_of(out, ch) for ch in self.channels}

    def residuals(self, out: np.ndarray | None) -> np.ndarray:
        """Normalised fit-part residuals of a run (``BAD_POINT`` everywhere if it
        failed): every channel's samples gathered from the run at once, then
        the same operations as ``residuals_by_channel``, element by element
        (the same doubles)."""
        g = self._fit_samples()
        if out is None:
            return np.full(g.meas.size, BAD_POINT)
        if out.shape[0] <= g.last_row:
            return self.residuals_by_channel(out)  # a shorter run than the fit part
        flat = out.reshape(-1)  # (rows, corners, outputs) C-ordered: flat indices
        values = flat.take(g.value_at)
        pred = np.empty_like(values)
        for output, a, b in g.blocks:
            pred[a:b] = model_to_csv_units(output, values[a:b])
        pred[flat.take(g.started_at) <= 0] = np.nan
        r = (pred - g.meas) / g.scale / g.sqrt_n
        return np.where(np.isfinite(r), r, 0.0)

    def _fit_samples(self) -> "_FitSamples":
        scales = tuple(ch.scale for ch in self.channels)
        if self._samples is None or self._samples.scales != scales:  # normalise_by changes them
            self._samples = _FitSamples(self, scales)
        return self._samples

    def residuals_by_channel(self, out: np.ndarray | None) -> np.ndarray:
        """``residuals``, one channel at a time."""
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
        rows = ch.idx // self.every
        idx = rows[rows < out.shape[0]]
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

    @_evaluating
    def fit(self, start: Phys, knob_names: list[str], init: dict[str, float] | None = None,
            max_nfev: int = 60, with_uncertainty: bool = True,
            held: dict[str, float] | None = None) -> FitResult:
        """Move the knobs to minimise the fit-part residuals; score on everything.
        ``held``: more knobs, set to these values and not moved (``KnobSpace``);
        the result's ``knobs`` has them too.

        least_squares (trf) takes the Jacobian again after every step it
        accepts, also after the last evaluation it may make (``max_nfev``),
        where it stops at once and only returns it: that one is left to the
        fit's first use of it (``PendingJacobian``), as a candidate's proper
        fit needs it only when it is named.  The Jacobian is least_squares'
        own finite differences, called here (``jac``) so that it can be left."""
        space = KnobSpace(start, knob_names, held)
        theta0 = space.theta(init or {})
        bounds = (space.lo - 1e-12, space.hi + 1e-12)
        evaluations = 0  # least_squares' nfev: its own calls of fun, not the Jacobian's
        last: tuple[np.ndarray, np.ndarray] | None = None
        left: tuple[np.ndarray, np.ndarray] | None = None

        def resid(theta: np.ndarray) -> np.ndarray:
            return self.residuals(self.run(space.phys(theta), self.n_fit))

        def fun(theta: np.ndarray) -> np.ndarray:
            nonlocal evaluations, last
            evaluations += 1
            last = (theta.copy(), resid(theta))
            return last[1]

        def jac(theta: np.ndarray) -> np.ndarray:
            nonlocal left
            # taken where fun was last called (least_squares' f0 there)
            f0 = last[1] if last is not None and np.array_equal(last[0], theta) else resid(theta)
            if evaluations >= max_nfev:
                # trf stops before it uses this one (nfev == max_nfev)
                left = (theta.copy(), f0)
                return np.zeros((f0.size, theta.size))
            return self._jacobian(resid, theta, f0, bounds)

        res = least_squares(fun, theta0, jac=jac, bounds=bounds, method="trf", x_scale=1.0, ftol=1e-4,
                            xtol=1e-4, max_nfev=max_nfev)
        values = space.all_values(res.x)
        phys = space.phys(res.x)
        evaluation = self.evaluate(phys)
        kept = tuple(space.held)
        if left is not None:
            if not np.array_equal(left[0], res.x):
                raise RuntimeError("least_squares went on from a Jacobian left for later")
            pending = PendingJacobian(start, list(knob_names), left[0], left[1], bounds, with_uncertainty, self,
                                      held=dict(space.held))
            return FitResult(values, phys, evaluation, int(res.nfev), residuals=np.asarray(res.fun),
                             pending=pending, held=kept)
        est = self._estimates_at(space, res.x, np.asarray(res.jac), res.fun) if with_uncertainty else None
        return FitResult(values, phys, evaluation, int(res.nfev), est, np.asarray(res.jac), np.asarray(res.fun),
                         held=kept)

    def _jacobian(self, resid: Callable[[np.ndarray], np.ndarray], theta: np.ndarray, f0: np.ndarray,
                  bounds: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """least_squares' '2-point' Jacobian (``diff_step``), its columns on the
        evaluation threads."""
        assert self._evaluations is not None
        jac, _ = approx_derivative(resid, theta, method="2-point", rel_step=DIFF_STEP, f0=f0, bounds=bounds,
                                   workers=self._evaluations.map, full_output=True)
        return np.atleast_2d(jac)

    def _estimates_at(self, space: KnobSpace, theta: np.ndarray, jac: np.ndarray,
                      residuals: np.ndarray) -> dict[str, Estimate] | None:
        if not np.all(np.isfinite(jac)):
            return None
        return estimates(space, theta, jac, residuals, effective_fraction(self, residuals))

    @_evaluating
    def jacobian_at(self, pending: PendingJacobian) -> tuple[np.ndarray, dict[str, Estimate] | None]:
        """A fit's pending Jacobian and, if it was asked for, its estimates."""
        space = KnobSpace(pending.start, pending.names, pending.held)

        def resid(theta: np.ndarray) -> np.ndarray:
            return self.residuals(self.run(space.phys(theta), self.n_fit))

        jac = self._jacobian(resid, pending.theta, pending.f0, pending.bounds)
        est = self._estimates_at(space, pending.theta, jac, pending.f0) if pending.with_uncertainty else None
        return jac, est

    def adopt(self, fit: FitResult) -> FitResult:
        """A fit made on a copy of this problem in another process: its pending
        Jacobian is taken here when used."""
        if fit.pending is not None and fit.pending.problem is None:
            fit.pending.problem = self
        return fit

    @_evaluating
    def extend(self, start: Phys, current: FitResult, knob_names: list[str], new: str | None,
               iterations: int = 2, with_uncertainty: bool = False, fresh: bool = False,
               held: dict[str, float] | None = None) -> FitResult:
        """A quick fit of one more knob (or none) with every other knob free:
        Gauss-Newton steps that reuse the current Jacobian for the knobs already
        fitted and take only the new knob's column (and the residual) afresh,
        within the bounds, each step halved until it lowers the cost.  ``start``
        may switch on what ``current`` lacked (a candidate effect); ``fresh``
        takes the old knobs' columns afresh too, once, at the start (what
        that effect changed in them).  The returned Jacobian is the one the
        last step used.  ``held``: as ``fit``'s (with ``fresh``: the current
        fit's Jacobian has columns for every one of its knobs)."""
        if held and not fresh:
            raise ValueError("held knobs need the Jacobian afresh (fresh=True)")
        names = list(knob_names) + ([new] if new and new not in knob_names else [])
        space = KnobSpace(start, names, held)
        theta = space.theta(current.knobs)
        fresh = fresh and bool(knob_names)
        if not fresh:  # (a fresh one does not need the current fit's Jacobian taken)
            j_old = current.jac if current.jac is not None else np.zeros((0, 0))
            if j_old.shape[1] != len(knob_names):
                raise ValueError("current fit's Jacobian does not match the knobs")

        def resid(th: np.ndarray) -> np.ndarray:
            return self.residuals(self.run(space.phys(th), self.n_fit))

        r = resid(theta)
        nfev = 1
        if fresh:
            def column(i: int) -> np.ndarray:
                h = FRESH_STEP if theta[i] + FRESH_STEP <= space.hi[i] else -FRESH_STEP
                th = theta.copy()
                th[i] += h
                return (resid(th) - r) / h
            j_old = np.column_stack(self._evaluations.map(column, range(len(knob_names))))
            nfev += len(knob_names)
        jac = j_old
        for _ in range(iterations):
            cols = [j_old]
            if len(names) > len(knob_names):
                i = len(names) - 1
                h = 0.05 if theta[i] + 0.05 <= space.hi[i] else -0.05
                th = theta.copy()
                th[i] += h
                cols.append(((resid(th) - r) / h)[:, None])
                nfev += 1
            jac = np.hstack(cols)
            lo = np.maximum(space.lo - theta, -1.0)
            hi = np.minimum(space.hi - theta, 1.0)
            step = bounded_lstsq(jac, -r, np.minimum(lo, 0.0), np.maximum(hi, 0.0))
            cost = float(r @ r)
            for _halving in range(4):
                r_new = resid(theta + step)
                nfev += 1
                if float(r_new @ r_new) < cost:
                    theta, r = theta + step, r_new
                    break
                step = step / 2.0
            else:
                break
        phys = space.phys(theta)
        if jac.shape[1] != len(names):  # no step taken: the new knob's column is unknown
            jac = np.hstack([j_old, np.zeros((r.size, 1))])
        est = estimates(space, theta, jac, r, effective_fraction(self, r)) if with_uncertainty else None
        return FitResult(space.all_values(theta), phys, self.evaluate(phys), nfev, est, jac, r,
                         held=tuple(space.held))
