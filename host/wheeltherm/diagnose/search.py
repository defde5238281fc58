"""diagnose, the search: base calibration, then candidate effects fitted and
scored on the held-out part, the best named while it clears the threshold
(method: the package docstring, steps 3-6)."""

from __future__ import annotations

import logging
import math
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from .. import effects as fx
from ..calibrate import FitResult, Problem
from ..params import Phys

log = logging.getLogger(__name__)

# Measured with the proper fits on 20-minute sessions of the independent truth
# (seeds 3 and 8, tools/bench_fidelity.py --blind): what is not missing scores
# up to 0.26 on the controls (contact_patch, seed 8) but 0.51 (contact_patch,
# named) with sidewall_heating hidden, a missing effect that reaches the
# proper fits 0.96 (blanking_cooling removed) to 2.96 (friction_power
# removed); the threshold sits between, the margin below the smallest real
# lead.
SCORE_THRESHOLD = 0.3
SCORE_MARGIN = 0.25
BASE_NFEV = 40
CANDIDATE_STEPS = 3  # Gauss-Newton steps of a candidate's quick screen
# The screen: Gauss-Newton steps from one Jacobian taken afresh at the
# calibrated values with the candidate on.  The calibration's own Jacobian,
# which the screen once reused, is stale for a candidate that changes how the
# other knobs act: road_conduction on the diagnose bench session screened
# -2.28 with it and +0.36 with a fresh one.  The screen only ranks; the best
# ``FULL_FITS`` are then fitted properly (trf from the calibrated values, a
# fresh Jacobian every iteration, at most ``FULL_NFEV`` iterations) side by
# side, and the decision is taken on those scores.
FULL_FITS = 3
FULL_NFEV = 8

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
    screen: float = math.nan  # the quick screen's score (score: the proper fit's, if it had one)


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
    # meaning from round to round): Gauss-Newton steps from a fresh Jacobian
    # (``Problem.extend``): a ranking only, the best are fitted properly
    # (``_fit_candidate``).
    coef = fx.coefficient_of(effect)
    fit = problem.extend(_candidate_phys(start, current, effect), current, knobs, coef,
                         iterations=CANDIDATE_STEPS, fresh=True)
    return Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit)


def _candidate_phys(start: Phys, current: FitResult, effect: str) -> Phys:
    phys = start.copy()
    for name, on in current.phys.effects().items():
        phys[f"effects.{name}"] = on
    phys[f"effects.{effect}"] = True
    return phys


def _fit_candidate(effect: str) -> Candidate:
    """The proper fit of one candidate: every knob and its coefficient by trf
    from the calibrated values, with each knob's uncertainty (the fit the
    effect is named with).  One thread per worker: the candidates run side by
    side."""
    problem: Problem = _WORK["problem"]  # type: ignore[assignment]
    start: Phys = _WORK["start"]  # type: ignore[assignment]
    current: FitResult = _WORK["current"]  # type: ignore[assignment]
    knobs: list[str] = _WORK["knobs"]  # type: ignore[assignment]
    coef = fx.coefficient_of(effect)
    names = knobs + ([coef] if coef and coef not in knobs else [])
    fit = problem.fit(_candidate_phys(start, current, effect), names, init=current.knobs,
                      max_nfev=FULL_NFEV)
    return Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit)


def _run_candidates(problem: Problem, start: Phys, current: FitResult, knobs: list[str],
                    effects: list[str], workers: int, desc: str, full: bool = False) -> list[Candidate]:
    """Each effect's screen (``full``: proper fit), when ``workers`` > 1 each
    in its own forked process with the problem's model threads: the cores
    stay busy to the end (three fits in two processes left one core idle
    through a whole fit)."""
    _WORK.update(problem=problem, start=start, current=current, knobs=knobs)
    job = _fit_candidate if full else _try_candidate
    out: list[Candidate] = []
    bar = tqdm(total=len(effects), desc=desc, unit="effect", disable=None, leave=False)
    if workers > 1 and len(effects) > 1:
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=len(effects), mp_context=ctx) as pool:
            for cand in pool.map(job, effects):
                out.append(cand)
                bar.update()
    else:
        for e in effects:
            out.append(job(e))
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


def diagnose(problem: Problem, start: Phys, *, workers: int = 2,
             on_calibrated: Callable[[FitResult], None] | None = None,
             max_rounds: int | None = None) -> Diagnosis:
    """``on_calibrated(baseline)`` is called once the base calibration is done
    (the caller may start work on it while the candidates run); ``max_rounds``
    stops the search after that many rounds (a bench that judges only the
    first effect named)."""
    problem.normalise_by(start)
    default_eval = problem.evaluate(start)
    knobs = fx.calibration_knobs(start, fit_blanking_levels(problem))
    t0 = time.perf_counter()
    current = problem.fit(start, knobs, max_nfev=BASE_NFEV)
    log.info("base calibration (%s): %s in %.1f s", ", ".join(knobs),
             ", ".join(f"{k}={v:.4g}" for k, v in current.knobs.items()), time.perf_counter() - t0)
    if on_calibrated is not None:
        on_calibrated(current)
    result = Diagnosis(start, default_eval.rmse_test, current, current)
    for round_no in range(1, min(len(fx.effect_names()), max_rounds or 99) + 1):
        off = [e for e, on in current.phys.effects().items() if not on and e not in fx.NOT_SEARCHED]
        if not off:
            break
        screened = sorted(_run_candidates(problem, start, current, knobs, off, workers,
                                          f"round {round_no}"), key=lambda c: -c.score)
        top = [c.effect for c in screened[:FULL_FITS]]
        full = {c.effect: c for c in _run_candidates(problem, start, current, knobs, top, workers,
                                                     f"round {round_no}, fits", full=True)}
        cands = []
        for c in screened:
            chosen = full.get(c.effect, c)
            chosen.screen = c.score
            cands.append(chosen)
        cands.sort(key=lambda c: -c.score)
        table = [(c.effect, c.score) for c in cands]
        result.rounds.append(table)
        log.info("round %d: %s", round_no, ", ".join(
            f"{c.effect} {c.score:+.3f}" + (f" (screen {c.screen:+.3f})" if c.effect in full else "")
            for c in cands))
        # only a properly fitted candidate is named; any other is the runner-up
        best = next(c for c in cands if c.effect in full)
        runner_up = max((c.score for c in cands if c is not best), default=-math.inf)
        if best.score < SCORE_THRESHOLD or best.score - runner_up < SCORE_MARGIN:
            break
        if best.coefficient and best.coefficient not in knobs:
            knobs = knobs + [best.coefficient]
        refit = best.fit
        value = refit.knobs.get(best.coefficient) if best.coefficient else None
        result.steps.append(Step(best.effect, best.score, current.evaluation.rmse_test,
                                 refit.evaluation.rmse_test, best.coefficient, value))
        current = refit
    result.final = current
    return result
