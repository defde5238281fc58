"""diagnose, the search: base calibration, then candidate effects fitted and
scored on the held-out part, the best named while it clears the threshold
(method: the package docstring, steps 3-6)."""

from __future__ import annotations

import logging
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from .. import effects as fx
from ..calibrate import FitResult, Problem
from ..params import Phys

log = logging.getLogger(__name__)

# Measured on 20-minute sessions of the independent truth (seed 3): what is
# not missing scores up to 0.2 (contact_patch on the control), a missing
# effect 0.49 (exhaust_heating hidden) to 0.76 (brake_radiation removed);
# the threshold sits between, the margin below the smallest real lead (0.28).
SCORE_THRESHOLD = 0.3
SCORE_MARGIN = 0.25
BASE_NFEV = 40
REFIT_STEPS = 6  # Gauss-Newton steps of the named effect's refit
CANDIDATE_STEPS = 3  # Gauss-Newton steps of a candidate's quick fit

# Which measured quantities an effect drives most: the report and the tests
# judge a named effect by these.
AFFECTS: dict[str, tuple[str, ...]] = {
    "brake_radiation": ("pTyre", "TTyreGas"),
    "brake_conduction": ("pTyre", "TTyreGas"),
    "rim_to_gas": ("pTyre", "TTyreGas"),
    "blanking_cooling": ("TDisc",),
    "friction_power": ("pTyre", "TTyreGas", "TLiner"),
    "strain_energy_loss": ("pTyre", "TTyreGas", "TLiner"),
    "road_conduction": ("pTyre", "TTyreGas", "TLiner"),
    "sidewall_heating": ("pTyre", "TTyreGas", "TLiner"),
    "exhaust_heating": ("pTyre", "TTyreGas", "TLiner"),
    "tpms_lag": ("TTyreGas",),
}


@dataclass
class Candidate:
    effect: str
    coefficient: str | None
    score: float
    fit: FitResult


@dataclass
class Step:
    effect: str
    score: float
    rmse_before: dict[str, float]
    rmse_after: dict[str, float]
    coefficient: str | None
    value: float | None


@dataclass
class Diagnosis:
    start: Phys
    default_rmse: dict[str, float]
    baseline: FitResult
    final: FitResult
    steps: list[Step] = field(default_factory=list)
    rounds: list[list[tuple[str, float]]] = field(default_factory=list)

    @property
    def named(self) -> list[str]:
        return [s.effect for s in self.steps]


def group_errors(problem: Problem, rmse: dict[str, float]) -> dict[str, float]:
    """Held-out normalised RMS per quantity over the corners."""
    acc: dict[str, list[float]] = {}
    for ch in problem.channels:
        v = rmse.get(ch.name, math.nan)
        acc.setdefault(ch.quantity, []).append((v / ch.scale) ** 2 if math.isfinite(v) else math.inf)
    return {q: math.sqrt(float(np.mean(v))) for q, v in acc.items()}


def score(problem: Problem, before: dict[str, float], after: dict[str, float]) -> float:
    gb, ga = group_errors(problem, before), group_errors(problem, after)
    total = 0.0
    for q, b in gb.items():
        a = ga[q]
        if not math.isfinite(a):
            return -math.inf
        total += math.log(max(b, 1e-12) / max(a, 1e-12))
    return total


# Worker state for the forked candidate fits: set before the pool starts.
_WORK: dict[str, object] = {}


def _try_candidate(effect: str) -> Candidate:
    problem: Problem = _WORK["problem"]  # type: ignore[assignment]
    start: Phys = _WORK["start"]  # type: ignore[assignment]
    current: FitResult = _WORK["current"]  # type: ignore[assignment]
    knobs: list[str] = _WORK["knobs"]  # type: ignore[assignment]
    # Every knob and the coefficient, from the calibrated values (knob values
    # are relative to the starting parameter set, so that scale knobs keep one
    # meaning from round to round): Gauss-Newton steps that reuse the
    # calibration's Jacobian (``Problem.extend``); the winner is refitted in
    # full (``_refit``).
    phys = start.copy()
    for name, on in current.phys.effects().items():
        phys[f"effects.{name}"] = on
    phys[f"effects.{effect}"] = True
    coef = fx.coefficient_of(effect)
    fit = problem.extend(phys, current, knobs, coef, iterations=CANDIDATE_STEPS)
    return Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit)


def _refit(problem: Problem, start: Phys, current: FitResult, cand: Candidate,
           knobs: list[str]) -> FitResult:
    """Every knob and the named effect's coefficient: more Gauss-Newton steps
    from the calibrated values, with the uncertainty of each knob."""
    phys = start.copy()
    for name, on in cand.fit.phys.effects().items():
        phys[f"effects.{name}"] = on
    base = [k for k in knobs if k != cand.coefficient]
    return problem.extend(phys, current, base, cand.coefficient, iterations=REFIT_STEPS,
                          with_uncertainty=True)


def _run_candidates(problem: Problem, start: Phys, current: FitResult, knobs: list[str],
                    effects: list[str], workers: int, desc: str) -> list[Candidate]:
    _WORK.update(problem=problem, start=start, current=current, knobs=knobs)
    out: list[Candidate] = []
    bar = tqdm(total=len(effects), desc=desc, unit="effect", disable=None, leave=False)
    if workers > 1 and len(effects) > 1:
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            for cand in pool.map(_try_candidate, effects):
                out.append(cand)
                bar.update()
    else:
        for e in effects:
            out.append(_try_candidate(e))
            bar.update()
    bar.close()
    _WORK.clear()
    return out


def fit_blanking_levels(problem: Problem) -> set[float]:
    """The blanking levels (to 5 %) either axle ran on in the fit part, pits included."""
    levels: set[float] = set()
    for corner in ("FL", "RL"):
        name = f"blanking{corner}"
        if name in problem.session:
            b = np.asarray(problem.session[name][:problem.n_fit], dtype=float)
            levels.update(float(x) for x in 5.0 * np.unique(np.round(b[np.isfinite(b)] / 5.0)))
    return levels


def diagnose(problem: Problem, start: Phys, *, workers: int = 2) -> Diagnosis:
    problem.normalise_by(start)
    default_eval = problem.evaluate(start)
    knobs = fx.calibration_knobs(start, fit_blanking_levels(problem))
    t0 = time.perf_counter()
    current = problem.fit(start, knobs, max_nfev=BASE_NFEV)
    log.info("base calibration (%s): %s in %.1f s", ", ".join(knobs),
             ", ".join(f"{k}={v:.4g}" for k, v in current.knobs.items()), time.perf_counter() - t0)
    result = Diagnosis(start, default_eval.rmse_test, current, current)
    for round_no in range(1, len(fx.effect_names()) + 1):
        off = [e for e, on in current.phys.effects().items() if not on and e not in fx.NOT_SEARCHED]
        if not off:
            break
        cands = sorted(_run_candidates(problem, start, current, knobs, off, workers,
                                       f"round {round_no}"),
                       key=lambda c: -c.score)
        table = [(c.effect, c.score) for c in cands]
        result.rounds.append(table)
        log.info("round %d: %s", round_no, ", ".join(f"{e} {s:+.3f}" for e, s in table))
        best = cands[0]
        runner_up = cands[1].score if len(cands) > 1 else -math.inf
        if best.score < SCORE_THRESHOLD or best.score - runner_up < SCORE_MARGIN:
            break
        if best.coefficient and best.coefficient not in knobs:
            knobs = knobs + [best.coefficient]
        refit = _refit(problem, start, current, best, knobs)
        value = refit.knobs.get(best.coefficient) if best.coefficient else None
        result.steps.append(Step(best.effect, best.score, current.evaluation.rmse_test,
                                 refit.evaluation.rmse_test, best.coefficient, value))
        current = refit
    result.final = current
    return result
