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
from dataclasses import dataclass, field, replace

import numpy as np
from tqdm import tqdm

from .. import effects as fx
from ..calibrate import Channel, FitResult, Problem
from ..core import AXLE_CORNERS
from ..parallel import frozen_heap
from ..params import Phys

log = logging.getLogger(__name__)

# Measured with the proper fits on 20-minute sessions of the independent truth
# (seeds 3 and 8, tools/bench_fidelity.py --blind, two-start screen and both
# rankings): what is not missing scores up to 0.26 on the controls
# (contact_patch, seed 8; 0.07 on seed 3) but 0.44-0.50 (contact_patch) and
# 0.82-0.86 (exhaust_heating, all of it on the front, where the jet does not
# blow: ACTS_ON) with sidewall_heating hidden, which itself scores 0.72 / 0.87
# since its S1 rebuild (docs/MODEL.md; named on seed 8); a missing effect
# that is named scores 1.0 (blanking_cooling removed) to 7.4
# (strain_energy_loss removed), exhaust_heating hidden 0.60 / 1.06.  The
# threshold sits between, the margin below the smallest real lead.
SCORE_THRESHOLD = 0.3
SCORE_MARGIN = 0.25
BASE_NFEV = 40
CANDIDATE_STEPS = 3  # Gauss-Newton steps of a candidate's quick screen
# The screen: Gauss-Newton steps from one Jacobian taken afresh at the
# calibrated values with the candidate on.  The calibration's own Jacobian,
# which the screen once reused, is stale for a candidate that changes how the
# other knobs act: road_conduction on the diagnose bench session screened
# -2.28 with it and +0.36 with a fresh one.  Each candidate is screened from
# two starts (``_barely_on``).  A screen whose steps leave the fit-part cost
# above the calibration's has not found where the candidate stands (barely on,
# the candidate all but contains the calibration, so its fit is no worse on
# the part it is fitted to): its steps outran the Jacobian they came from, and
# it takes CANDIDATE_STEPS more from one taken afresh where it ended (not an
# effect whose term stays as its coefficient goes to zero, ``effects.NOT_NESTED``:
# barely on it does not contain the calibration).  Removed
# road_conduction, seed 8: the two starts' steps left the fit part e^0.78 above
# the calibration (held-out -1.40, out of both rankings); stepped on, e^0.15
# below it and +0.53 (its proper fit +0.54, named).  That is for its rank
# only: its proper fit goes on from the screen's own end as before, so every
# proper fit the search made without the step is made the same.  From the
# stepped-on values the proper fit lands elsewhere in its eight iterations
# (removed road_conduction on the diagnose bench session, seed 21: 0.12
# against 0.64; fidelity seed 3: 0.60 against 1.14).  The screen only ranks;
# the chosen candidates are then fitted properly (trf from the screen's
# values, a fresh Jacobian every iteration, at most ``FULL_NFEV`` iterations)
# side by side, and the decision is taken on those scores.
FULL_FITS = 2
FULL_NFEV = 8
# At 16 (tried on fidelity seeds 3 / 8: the controls, hidden sidewall_heating, removed
# blanking_cooling) the controls stay clean and their CPU about the same (trf stops on its
# tolerances first), blanking_cooling seed 8 stays ambiguous, and hidden sidewall_heating
# is named on neither seed (seed 8: 0.64 behind exhaust_heating's 0.75, where at 8 it leads)
# The proper fits go to the best ``FULL_FITS`` by each of two rankings of the
# screen, as a candidate's evidence can lie in either part of the session:
# how much of the fit part's residual its steps explain (ln of the fit-part
# cost before / after, what the steps minimise: removed rim_to_gas, seed 8,
# ranked first there and out of the best 3 by held-out score), and its
# held-out score (removed blanking_cooling, seed 8: the fit part's levels
# barely show it, e^0.008, the open duct of the held-out part does, +1.07).
# The held-out score of the proper fits decides.
#
# Identifiability.  Two candidates are told apart only when the lead of the
# best over the next is larger than its noise: the delete-one-block jackknife
# of the score difference over ``NOISE_BLOCKS`` time blocks of the held-out
# part (the before-model cancels in a difference, so it costs no model run).
# A proper fit within ``NOISE_SIGMAS`` of that noise (or within SCORE_MARGIN)
# above the threshold makes the round ambiguous: the candidates are reported
# side by side and none is switched on.  A candidate whose coefficient trades
# off with a knob already calibrated (|correlation| >= COLLINEAR in the
# Gauss-Newton covariance) while its score is within the noise of nothing
# cannot be told from that knob's effect on this session: reported as
# indistinguishable from it.  (Removed brake_conduction with hub_conduction's
# disc-hub link left on once was such a case, k_cond_scale against hub_scale
# -0.95, score -0.32 +- 0.30; the switch now cuts the whole path, as the
# truth's does: docs/MODEL.md eq 9, D3.)
#
# The fit part breaks a tie.  A rival within the held-out
# noise of the best is still told apart from it when the best also leads on
# the fit part by more than NOISE_SIGMAS of that part's own jackknife (and
# SCORE_MARGIN): two candidates bring one coefficient each, so on the part
# both were fitted to neither has more freedom than the other and the
# difference of their fit-part errors is a likelihood ratio at equal degrees
# of freedom; the held-out part still has the last word on the order (the best
# leads there) and on the threshold, so an effect that only fits the fit part
# (exhaust_heating on the controls: fit part +1.6, held-out -1.8) is not
# named by it.  Hidden tpms_lag, seeds 3 / 8: held-out lead over
# contact_patch 0.36 +- 0.24 / 0.40 +- 0.28 (within 2 sigma: ambiguous), on
# the fit part 2.46 +- 0.23 / 2.70 +- 0.22, where contact_patch's own
# coefficient sits on its bound and its fit-part cost does not move.
NOISE_BLOCKS = 8
NOISE_SIGMAS = 2.0
COLLINEAR = 0.95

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

# Effects whose term reaches only some corners' measurements (CORNERS' indices):
# the exhaust jet heats the rear treads ([002] eq 13).  Such an effect is
# named only if it pays where it acts (``score_where_it_acts``): a gain on
# the other corners is the other knobs' refit, which any candidate's fit gets.
# Exhaust_heating's held-out gain on the pressure, gas and liner (the AFFECTS
# quantities), front / rear: hidden, seeds 3 / 8, -2.2 / +5.0 and -2.0 / +4.5
# (the rear pays, the front is the price of the compromise); with
# sidewall_heating hidden instead, seeds 3 / 8 / 5, +0.97 / -0.01,
# +1.00 / +0.20, +0.89 / +0.02: all of it where the jet does not blow, where
# it was named (seed 3) or stood in an ambiguous pair.
ACTS_ON: dict[str, tuple[int, ...]] = {"exhaust_heating": (2, 3)}


@dataclass
class Candidate:
    effect: str
    coefficient: str | None
    score: float
    fit: FitResult
    screen: float = math.nan  # the quick screen's score (score: the proper fit's, if it had one)
    screen_fit: float = math.nan  # the screen's ln(fit-part cost before / after): its rank
    full: bool = False  # had a proper fit
    # a screen's own end, where its proper fit would go on from (fit: where it is
    # ranked, stepped on if it ended above the calibration's cost)
    fit_start: FitResult | None = field(default=None, repr=False)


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
    # the last round's proper fits that could not be told apart (best first), if any
    ambiguous: list[str] = field(default_factory=list)
    ambiguous_noise: float = math.nan  # the jackknife 1-sigma of the lead they were within
    # a rival within the held-out noise that the fit part told apart:
    # effect -> (the named effect's lead over it on the fit part, its jackknife 1-sigma)
    told_apart_on_fit: dict[str, tuple[float, float]] = field(default_factory=dict)
    # the best of the last round, whose score lay where it does not act (ACTS_ON):
    # effect -> its score where it acts
    not_where_it_acts: dict[str, float] = field(default_factory=dict)
    # effect -> (calibrated knob its coefficient trades off with, correlation), per round 1
    indistinguishable: dict[str, tuple[str, float]] = field(default_factory=dict)
    # every round's candidates, best first, and the fit each round started from
    candidates: list[list[Candidate]] = field(default_factory=list, repr=False)
    round_start: list[FitResult] = field(default_factory=list, repr=False)

    @property
    def named(self) -> list[str]:
        return [s.effect for s in self.steps]


def group_errors(problem: Problem, rmse: dict[str, float],
                 channels: list[Channel] | None = None) -> dict[str, float]:
    """Held-out normalised RMS per quantity over the corners (over ``channels``
    only, if given)."""
    acc: dict[str, list[float]] = {}
    for ch in problem.channels if channels is None else channels:
        v = rmse.get(ch.name, math.nan)
        acc.setdefault(ch.quantity, []).append((v / ch.scale) ** 2 if math.isfinite(v) else math.inf)
    return {q: math.sqrt(float(np.mean(v))) for q, v in acc.items()}


def _part_rms(problem: Problem, pred: dict[str, np.ndarray], keep: np.ndarray,
              fit_part: bool = False) -> dict[str, float]:
    """Normalised RMS per quantity over the held-out (``fit_part``: the fit
    part's) samples whose tick is in ``keep``."""
    acc: dict[str, list[float]] = {}
    for ch in problem.channels:
        e = (pred[ch.name] - ch.meas) / ch.scale
        m = (ch.fit if fit_part else ~ch.fit) & np.isfinite(e) & keep[ch.idx]
        acc.setdefault(ch.quantity, []).append(float(np.mean(e[m] ** 2)) if m.any() else math.nan)
    return {q: math.sqrt(float(np.nanmean(v))) for q, v in acc.items()}


def part_lead(problem: Problem, a: FitResult, b: FitResult, fit_part: bool = False,
              blocks: int = NOISE_BLOCKS) -> tuple[float, float]:
    """How much better a is than b on one part of the session, sum over
    quantities of ln(err_b / err_a) (held-out: score(a) - score(b), the
    before-model cancels), and its 1-sigma: delete-one-block jackknife over
    ``blocks`` contiguous time blocks of that part."""
    if not a.evaluation.pred or not b.evaluation.pred:
        return math.nan, math.inf
    lo, hi = (0, problem.n_fit) if fit_part else (problem.n_fit, problem.n)
    edges = np.linspace(lo, hi, blocks + 1).astype(int)
    block = np.full(problem.n, -1)
    for i in range(blocks):
        block[edges[i]:edges[i + 1]] = i

    def lead(keep: np.ndarray) -> float:
        ea = _part_rms(problem, a.evaluation.pred, keep, fit_part)
        eb = _part_rms(problem, b.evaluation.pred, keep, fit_part)
        return sum(math.log(max(eb[q], 1e-12) / max(ea[q], 1e-12)) for q in ea
                   if math.isfinite(ea[q]) and math.isfinite(eb[q]))

    leave = np.array([lead(block != i) for i in range(blocks)])
    return lead(np.ones(problem.n, dtype=bool)), float(
        math.sqrt((blocks - 1) / blocks * float(np.sum((leave - leave.mean()) ** 2))))


def lead_noise(problem: Problem, a: FitResult, b: FitResult, blocks: int = NOISE_BLOCKS) -> float:
    """1-sigma of score(a) - score(b): ``part_lead``'s jackknife over the held-out part."""
    return part_lead(problem, a, b, blocks=blocks)[1]


def signature_similarity(problem: Problem, current: FitResult, a: FitResult, b: FitResult) -> float:
    """Cosine between what two candidates change in the held-out predictions
    (normalised per channel): near 1, they act alike on this session."""
    da, db = [], []
    for ch in problem.channels:
        p0, pa, pb = (f.evaluation.pred.get(ch.name) for f in (current, a, b))
        if p0 is None or pa is None or pb is None:
            continue
        m = ~ch.fit & np.isfinite(p0) & np.isfinite(pa) & np.isfinite(pb)
        da.append((pa[m] - p0[m]) / ch.scale / math.sqrt(max(m.sum(), 1)))
        db.append((pb[m] - p0[m]) / ch.scale / math.sqrt(max(m.sum(), 1)))
    if not da:
        return math.nan
    va, vb = np.concatenate(da), np.concatenate(db)
    den = float(np.linalg.norm(va) * np.linalg.norm(vb))
    return float(va @ vb / den) if den > 0 else math.nan


def trades_off_with(cand: Candidate, calibrated: list[str], noise: float) -> tuple[str, float] | None:
    """The calibrated knob a properly fitted candidate cannot be told from, if
    any: its coefficient trades off with that knob (|correlation| >=
    COLLINEAR) and its score is within ``NOISE_SIGMAS`` x ``noise`` (the
    score's jackknife 1-sigma) of nothing, so the knob already does its work."""
    if abs(cand.score) >= NOISE_SIGMAS * noise:
        return None  # first: a proper fit's estimates may still be to take (PendingJacobian)
    est = (cand.fit.estimates or {}).get(cand.coefficient or "")
    if est is None or est.correlated_with not in calibrated:
        return None
    if not math.isfinite(est.correlation) or abs(est.correlation) < COLLINEAR:
        return None
    return est.correlated_with, est.correlation


def score(problem: Problem, before: dict[str, float], after: dict[str, float],
          channels: list[Channel] | None = None) -> float:
    gb, ga = group_errors(problem, before, channels), group_errors(problem, after, channels)
    total = 0.0
    for q, b in gb.items():
        a = ga[q]
        if not math.isfinite(a):
            return -math.inf
        total += math.log(max(b, 1e-12) / max(a, 1e-12))
    return total


def score_where_it_acts(problem: Problem, effect: str, before: dict[str, float],
                        after: dict[str, float]) -> float | None:
    """``score`` over the AFFECTS quantities of the corners in ACTS_ON only;
    None for an effect that acts on every corner."""
    corners = ACTS_ON.get(effect)
    if corners is None:
        return None
    quantities = AFFECTS.get(effect, ())
    return score(problem, before, after,
                 [ch for ch in problem.channels if ch.quantity in quantities and ch.corner in corners])


def progress(total: int, desc: str) -> tqdm:  # type: ignore[type-arg]
    """The search's progress bar over a round's candidates; disable=None: no
    bar when stderr is not a terminal (CI logs, benches, tests)."""
    return tqdm(total=total, desc=desc, unit="effect", disable=None, leave=False)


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
    phys = _candidate_phys(start, current, effect)
    knobs = _candidate_knobs(knobs, current, effect, _WORK.get("reach"))  # type: ignore[arg-type]
    held = _held(current, knobs + ([coef] if coef else []))
    low = _barely_on(phys, current, coef)
    fits = [problem.extend(phys, at, knobs, coef, iterations=CANDIDATE_STEPS, fresh=True,
                           with_uncertainty=True, held=held)
            for at in ((current,) if low is current else (current, low))]
    own = fit = min(fits, key=lambda f: f.evaluation.cost_fit)
    if fit.evaluation.cost_fit > current.evaluation.cost_fit and effect not in fx.NOT_NESTED:
        # not back to the calibration's fit-part cost, which the candidate barely on all
        # but contains: its steps outran the Jacobian they were taken from (``_barely_on``);
        # stepped on for its rank only, the proper fit still goes on from its own end
        fit = problem.extend(phys, fit, knobs, coef, iterations=CANDIDATE_STEPS, fresh=True,
                             with_uncertainty=True, held=held)
    cand = Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit, fit_start=own)
    c0, c1 = current.evaluation.cost_fit, fit.evaluation.cost_fit
    cand.screen_fit = math.log(max(c0, 1e-300) / c1) if c1 > 0 and math.isfinite(c1) else -math.inf
    return cand


def _barely_on(phys: Phys, current: FitResult, coef: str | None) -> FitResult:
    """The calibrated fit with the candidate's coefficient at its lower bound:
    where a candidate's fit starts.  The calibration without the effect has
    already made up for part of it (a removed road_conduction or
    strain_energy_loss: the tyre's heat transfer knobs moved), so switching
    it on at the parameter set's full value jumps away from the calibrated
    point (road_conduction removed, seed 8: fit-part cost up by e^0.95 at the
    jump, the quick screen's steps did not recover; nor, from either start,
    did they come back to the calibration's cost, so it now steps on:
    ``_try_candidate``) and is judged at that jump; barely on, the fit starts where the calibration stands and the
    steps find how much of the effect the data want.  Neither start is always
    the better one (removed rim_to_gas, seed 8: from the full value the
    screen explains e^1.05 of the fit part's cost, barely on e^0.23), so the
    screen takes both and keeps the one with the lower fit-part cost (the
    held-out part plays no part in the choice); the proper fit goes on from
    there."""
    if coef is None or coef in current.knobs:
        return current
    space = fx.KnobSpace(phys, [coef])
    low = float(space.x0[0] * math.exp(space.lo[0] + 1e-6))
    return replace(current, knobs={**current.knobs, coef: low})


def _candidate_knobs(knobs: list[str], current: FitResult, effect: str,
                     reach: dict[str, frozenset[int]] | None = None) -> list[str]:
    """The knobs a candidate is fitted with beside its coefficient: the
    calibration's, and the coefficient of each effect it brings along
    (``effects.WORKS_THROUGH``) that is off in the calibration.  With
    ``reach`` (``Problem.knob_axles``; given only when a named effect is
    adopted, ``_adopted_fit``), an effect that acts on some corners only
    (ACTS_ON) is fitted with only the knobs of those corners' axles, the others
    held where the calibration has them (``_held``): a term that does not
    reach the front has nothing to say about the front's knobs, nor about the
    knobs both axles share (the tyre's heat transfer laws, SEL, the rim's
    heat paths: one tyre and one wheel on all four corners), and refitted
    with it they bought a better fit part on the front with a worse held-out
    part (hidden exhaust_heating, seeds 3 / 8: front gas, liner and pressure
    held-out RMSE x1.2 to x3 for a fit part x0.4 to x1.4)."""
    on = current.phys.effects()
    more = [k for e in fx.WORKS_THROUGH.get(effect, ())
            if not on.get(e) and (k := fx.coefficient_of(e)) and k not in knobs]
    names = knobs + more
    corners = ACTS_ON.get(effect)
    if corners is None or reach is None:
        return names
    axles = {a for a, mask in enumerate(AXLE_CORNERS) if any((mask >> c) & 1 for c in corners)}
    return [k for k in names if reach.get(k) and reach[k] <= axles]


def _held(current: FitResult, names: list[str]) -> dict[str, float]:
    """The calibrated knobs a candidate fitted with ``names`` keeps where the
    calibration has them: none for a candidate fitted with every knob in round
    1; in a later round also a knob the calibration fitted that is not in the
    round's list (the path's ``brake.k_cond_scale`` a named hub_conduction
    brought along, ``effects.WORKS_THROUGH``), which went back to its start
    value before."""
    return {k: v for k, v in current.knobs.items() if k not in names}


def _carry_estimates(fit: FitResult, current: FitResult) -> FitResult:
    """A fit that held knobs (``FitResult.held``) with those knobs'
    estimates taken from ``current``, where they were fitted, beside its own:
    the new calibration's every knob with its uncertainty."""
    if not fit.held:
        return fit
    own, before = fit.estimates or {}, current.estimates or {}
    merged = {k: e for k in fit.knobs if (e := own.get(k) or before.get(k)) is not None}
    return replace(fit, _estimates=merged, _jac=fit.jac, pending=None)


def _candidate_phys(start: Phys, current: FitResult, effect: str) -> Phys:
    phys = start.copy()
    for name, on in current.phys.effects().items():
        phys[f"effects.{name}"] = on
    for name in (effect, *fx.WORKS_THROUGH.get(effect, ())):
        phys[f"effects.{name}"] = True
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
    names = _candidate_knobs(knobs, current, effect, _WORK.get("reach"))  # type: ignore[arg-type]
    names += [coef] if coef and coef not in names else []
    phys = _candidate_phys(start, current, effect)
    screened: dict[str, FitResult] = _WORK.get("screened", {})  # type: ignore[assignment]
    init = screened[effect].knobs if effect in screened else current.knobs
    fit = problem.fit(phys, names, init=init, max_nfev=FULL_NFEV, held=_held(current, names))
    return Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit, full=True)


def _starts(current: FitResult, effect: str) -> int:
    """How many starts the effect's screen takes (``_barely_on``)."""
    coef = fx.coefficient_of(effect)
    return 1 if coef is None or coef in current.knobs else 2


def _run_candidates(problem: Problem, start: Phys, current: FitResult, knobs: list[str],
                    effects: list[str], workers: int, desc: str, full: bool = False,
                    screened: dict[str, FitResult] | None = None,
                    reach: dict[str, frozenset[int]] | None = None) -> list[Candidate]:
    """Each effect's screen (``full``: proper fit, from its screen's values in
    ``screened``), in the order of ``effects``; when ``workers`` > 1 in
    ``workers`` forked processes, each with the problem's model threads, the
    screens from two starts first.  One process per effect put 7 processes of
    2 threads on 2 cores, whose working sets (each fit's Jacobian and its QR,
    the runs' outputs) kept pushing each other out of the caches: the first
    round's screens took a fifth more CPU.  A process left alone at the end
    still runs its Jacobian's columns on both cores."""
    _WORK.update(problem=problem, start=start, current=current, knobs=knobs, screened=screened or {},
                 reach=reach)
    job = _fit_candidate if full else _try_candidate
    order = effects if full else sorted(effects, key=lambda e: -_starts(current, e))  # stable
    done: dict[str, Candidate] = {}
    bar = progress(len(effects), desc)
    if workers > 1 and len(effects) > 1:
        ctx = multiprocessing.get_context("fork")
        with frozen_heap(), ProcessPoolExecutor(max_workers=min(workers, len(effects)), mp_context=ctx) as pool:
            for cand in pool.map(job, order):
                done[cand.effect] = cand
                bar.update()
    else:
        for e in order:
            done[e] = job(e)
            bar.update()
    bar.close()
    _WORK.clear()
    for cand in done.values():
        problem.adopt(cand.fit)  # fitted in a worker: a pending Jacobian is taken here
    return [done[e] for e in effects]


def _adopted_fit(problem: Problem, start: Phys, current: FitResult, knobs: list[str],
                 best: Candidate) -> FitResult:
    """The fit a named effect becomes the calibration with.  Its proper fit,
    except for an effect that acts on some corners only (ACTS_ON): the same
    screen and proper fit again with only the knobs of those corners' axles
    and its coefficient moved, every other knob held where the calibration has
    it (``_candidate_knobs``), so the corners it does not reach keep their
    calibration to the bit.  Hidden exhaust_heating, seeds 3 / 8: the
    affected channels' held-out RMSE x0.62 / x0.60 (x0.51 / x0.51 on the
    rear), where its fit with every knob gave x0.91 / x0.80 (rear x0.19 /
    x0.22, the front's error doubled).  The naming is still decided on the fit
    with every knob, as every rival's fit is made: fitted on the rear's knobs
    alone for its score as well, the exhaust led removed friction_power on
    seed 3 (3.23 against 2.86, held-out lead 0.37 +- 0.15; friction_power's
    own refit pays for the front's fit part with its held-out part, as the
    exhaust's did) and was named for it.  If the fit on its axle's knobs does
    not itself clear the threshold, the proper fit is kept."""
    if best.effect not in ACTS_ON:
        return _carry_estimates(best.fit, current)
    reach = _reach(problem, start, current, knobs, [best.effect])
    screen = _run_candidates(problem, start, current, knobs, [best.effect], 1, "adopting", reach=reach)[0]
    own = _run_candidates(problem, start, current, knobs, [best.effect], 1, "adopting", full=True,
                          screened={best.effect: screen.fit_start or screen.fit}, reach=reach)[0]
    log.info("%s fitted with %s alone (held: %s): score %.3f (with every knob %.3f)", best.effect,
             ", ".join(k for k in own.fit.knobs if k not in own.fit.held), ", ".join(own.fit.held),
             own.score, best.score)
    if own.score < SCORE_THRESHOLD:
        return _carry_estimates(best.fit, current)
    return _carry_estimates(own.fit, current)


def _reach(problem: Problem, start: Phys, current: FitResult, knobs: list[str],
           effects: list[str]) -> dict[str, frozenset[int]] | None:
    """Which axles each knob of an ACTS_ON candidate reaches (``_candidate_knobs``),
    at the calibrated parameters with the candidates on; None if no candidate acts
    on some corners only."""
    acting = [e for e in effects if e in ACTS_ON]
    if not acting:
        return None
    phys = _candidate_phys(start, current, acting[0])
    for e in acting[1:]:
        for name in (e, *fx.WORKS_THROUGH.get(e, ())):
            phys[f"effects.{name}"] = True
    names = list(dict.fromkeys(k for e in acting for k in _candidate_knobs(knobs, current, e)
                               + [fx.coefficient_of(e) or ""] if k))
    return problem.knob_axles(fx.apply(phys, current.knobs), names)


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
        screened = _run_candidates(problem, start, current, knobs, off, workers, f"round {round_no}")
        top = list(dict.fromkeys(
            [c.effect for c in sorted(screened, key=lambda c: -c.screen_fit)[:FULL_FITS]]
            + [c.effect for c in sorted(screened, key=lambda c: -c.score)[:FULL_FITS]]))
        full = {c.effect: c for c in _run_candidates(problem, start, current, knobs, top, workers,
                                                     f"round {round_no}, fits", full=True,
                                                     screened={c.effect: c.fit_start or c.fit
                                                               for c in screened})}
        cands = []
        for c in screened:
            chosen = full.get(c.effect, c)
            chosen.screen, chosen.screen_fit = c.score, c.screen_fit
            cands.append(chosen)
        cands.sort(key=lambda c: -c.score)
        table = [(c.effect, c.score) for c in cands]
        result.rounds.append(table)
        result.candidates.append(cands)
        result.round_start.append(current)
        log.info("round %d: %s", round_no, ", ".join(
            f"{c.effect} {c.score:+.3f}" + (f" (screen {c.screen:+.3f}, fit part {c.screen_fit:+.3f})"
                                            if c.full else f" (fit part {c.screen_fit:+.3f})")
            for c in cands))
        if round_no == 1:
            for c in cands:
                tie = trades_off_with(c, knobs, lead_noise(problem, c.fit, current))
                if tie is not None:
                    result.indistinguishable[c.effect] = tie
                    log.info("%s: its %s trades off with the calibrated %s (correlation %+.2f)",
                             c.effect, c.coefficient, *tie)
        # only a properly fitted candidate is named; any other is the runner-up
        best = next(c for c in cands if c.full)
        log.info("round %d: %s's score %.3f, its jackknife noise %.3f (1 sigma)", round_no, best.effect,
                 best.score, lead_noise(problem, best.fit, current))
        if best.score < SCORE_THRESHOLD:
            break
        own = score_where_it_acts(problem, best.effect, current.evaluation.rmse_test,
                                  best.fit.evaluation.rmse_test)
        if own is not None and own < SCORE_THRESHOLD:
            # its gain is the other knobs' refit, and what is left below it no
            # candidate can be told from such a refit: nothing is named
            log.info("round %d: %s scores %.3f, but %.3f where it acts: not named",
                     round_no, best.effect, best.score, own)
            result.not_where_it_acts[best.effect] = own
            break
        rivals, told_apart = [], set()
        for c in cands:
            if c is best or not c.full or c.score < SCORE_THRESHOLD:
                continue
            noise = lead_noise(problem, best.fit, c.fit)
            sim = signature_similarity(problem, current, best.fit, c.fit)
            log.info("round %d: %s leads %s by %.3f, noise %.3f (1 sigma), signatures' cosine %.2f",
                     round_no, best.effect, c.effect, best.score - c.score, noise, sim)
            if best.score - c.score >= max(SCORE_MARGIN, NOISE_SIGMAS * noise):
                continue
            fit_lead, fit_noise = part_lead(problem, best.fit, c.fit, fit_part=True)
            log.info("round %d: on the fit part %s leads %s by %.3f, noise %.3f (1 sigma)",
                     round_no, best.effect, c.effect, fit_lead, fit_noise)
            if fit_lead >= max(SCORE_MARGIN, NOISE_SIGMAS * fit_noise):
                result.told_apart_on_fit[c.effect] = (fit_lead, fit_noise)
                told_apart.add(c.effect)
                continue
            rivals.append((c, noise))
        if rivals:
            result.ambiguous = [best.effect] + [c.effect for c, _ in rivals]
            result.ambiguous_noise = max(n for _, n in rivals)
            break
        # a rival the fit part told apart is not close behind (the docstring's tie-break)
        runner_up = max((c.score for c in cands if c is not best and c.effect not in told_apart),
                        default=-math.inf)
        if best.score - runner_up < SCORE_MARGIN:
            break  # close behind but under the threshold (or only screened): not named
        refit = _adopted_fit(problem, start, current, knobs, best)
        if best.coefficient and best.coefficient not in knobs:
            knobs = knobs + [best.coefficient]
        value = refit.knobs.get(best.coefficient) if best.coefficient else None
        result.steps.append(Step(best.effect, best.score, current.evaluation.rmse_test,
                                 refit.evaluation.rmse_test, best.coefficient, value))
        current = refit
    result.final = current
    return result
