"""Verb ``diagnose``: where model and sensors disagree, which effect is missing,
how much better the model is with it.

    wheeltherm diagnose SESSION --car CAR.toml [--params P.toml] [--without EFFECT]...
                        --report DIR --json OUT.json [--params-out NEW.toml] [--force]

Method (what the numbers in the report mean)

1. Split.  The first ``--fit-fraction`` (60 %) of the session is fitted, the
   rest is held out; every RMSE in the JSON is on the held-out part.
2. Normalisation.  Each measured channel's residual is divided by the fit-part
   RMSE of the starting model (floored at the sensor class, see
   ``calibrate.ACCURACY``), so every channel starts at weight one and a fit
   cannot buy a better disc with a worse tyre.
3. Base calibration.  ``effects.BASE_KNOBS``: pad mu and the brake convection
   scale of each axle, fitted with scipy's least_squares (trf, log-space
   bounds of x0.2..x5) through the reference build of firmware/core.  Tyre
   heat-transfer coefficients are deliberately not in the base set: on
   sessions from tools/gen_session.py they fit the first part better and the
   held-out part worse (they soak up the truth's distributed carcass and tread
   ribs), and they would absorb exactly the signatures an effect must explain.
4. Candidates.  Every effect of the catalogue that is off is switched on with
   its coefficient (``effects.EFFECT_COEFFICIENT``), and the coefficient is
   fitted together with the base knobs, on the fit part.  Candidates run in
   parallel in forked worker processes: the core is reentrant, but a fit's
   Python side (scipy's least_squares, the residuals) holds the GIL, so
   threads would take turns.
5. Score.  Per measured quantity q (pTyre, TTyreGas, TLiner, TDisc) the
   held-out normalised RMS over the corners, E_q; the score of a candidate is
   sum_q ln(E_q before / E_q after).  Each quantity counts once whatever its
   error level, and a candidate that helps one quantity by hurting another
   gains nothing.
6. Selection.  The best candidate is named when its score is at least
   ``SCORE_THRESHOLD`` (1.0: e.g. a 63 % lower RMSE in one quantity, or 28 %
   in each of three, the others unchanged) and exceeds the runner-up by
   ``SCORE_MARGIN`` (0.5).  It is enabled with its fitted coefficient, its
   coefficient joins the knobs, and the search repeats until no candidate
   qualifies.  Measured on 15-minute sessions of tools/gen_session.py: a
   missing effect scores 1.6 (road_conduction) to 5.8 (strain_energy_loss);
   what is not missing scores up to 0.6 -- exhaust_heating standing in for a
   missing tyre heat source, and sidewall_heating soaking up the truth's
   distributed carcass once the rest is right.  The threshold sits between.
   The price: exhaust_heating (0.34) and tpms_lag (0.1-0.2) hidden in those
   sessions stay below it, their signatures being smaller than what the
   truth's extra structure leaves in any calibrated reduced model.
7. Localisation.  Residuals (prediction minus measurement) of the calibrated
   start and of the final model by driving phase (``metrics.phases``), speed
   band, axle and corner, and per minute; tables and PNGs in the report.
8. Firmware.  Unless ``--no-firmware``: the firmware is built twice with
   ``make BUILD=<tmp>/{before,after}``, once from the starting parameters and
   once from the new ones, the session's input frames (``replay.Source.from_session``)
   are replayed through ``wheeltherm-ecu --stdio``, and the held-out RMSE of
   the decoded predictions (``replay.predictions``, ``metrics.compare``) is
   printed side by side.  Only every 50th tick's output frames are parsed and
   decoded (twice the TPMS rate): parsing and decoding all million output
   frames of a 20-minute replay would take longer than the diagnosis.

Checks on input
    A truncated CAN log, a session without a measured channel that varies in
    both parts, a car file whose tyre radius does not match the session (wheel
    speed x radius against aLat / yawRate in corners, and a top speed no car
    reaches), a car file whose cold pressure is far from the session's first
    TPMS readings, and unknown effect names are WheelthermErrors (exit 2).  Outputs that exist are not
    overwritten without ``--force``.
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import math
import multiprocessing
import os
import subprocess
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from tqdm import tqdm

from . import effects as fx
from .calibrate import FitResult, Problem
from .core import CORNERS, REPO, Model
from .errors import WheelthermError
from .logio import LOG_SUFFIXES, DecodeStats, frames_to_session, load_dbc, read_log
from .logio import log as logio_log
from .metrics import PHASES, compare, phases
from .params import Phys, _line_of, apply_toml, schema
from .replay import NoPredictions, RunResult, Source, no_overlap, predictions, run_stdio
from .session import Session, check_new, read_session, resample, write_atomic

log = logging.getLogger(__name__)

SCORE_THRESHOLD = 1.0
SCORE_MARGIN = 0.5
BASE_NFEV = 60
CANDIDATE_NFEV = 40
SPEED_BANDS_MS = (0.0, 1.0, 15.0, 25.0, 35.0, math.inf)
# car-file checks
RADIUS_RATIO_TOL = 0.15
TOP_SPEED_MS = 110.0
COLD_PRESSURE_TOL_BAR = 0.6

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


# --- input --------------------------------------------------------------------------


def load_session(path: Path) -> Session:
    """A session CSV or a CAN log, on the 100 Hz grid the model steps on."""
    if path.suffix.lower() in LOG_SUFFIXES:
        result = read_log(path)
        if result.partial:
            raise WheelthermError(path, None, None, f"{result.partial_reason}: diagnose needs the whole log")
        session = frames_to_session(result.frames, source=str(path))
    else:
        session = read_session(path)
    if len(session) < 2:
        raise WheelthermError(path, None, "time", "fewer than two instants")
    if not np.allclose(np.diff(session.time), 0.01, atol=1e-6):
        session = resample(session, 100.0)
    return session


def check_car(session: Session, phys: Phys, car_path: Path, session_path: Path) -> None:
    """Refuse a car file that cannot be the car of this session."""
    text = car_path.read_text()
    r = float(phys["vehicle.tyre_radius_m"])
    n = np.mean([session[f"nWheel{c}"] for c in CORNERS], axis=0)
    v_wheel = n * r
    radius_line = _line_of(text, "vehicle", "tyre_radius_m")
    if np.nanmax(v_wheel) > TOP_SPEED_MS:
        raise WheelthermError(car_path, radius_line, "vehicle.tyre_radius_m",
                              f"wheel speeds of {session_path} reach {np.nanmax(v_wheel):.0f} m/s "
                              f"with this radius ({r} m): not the car of this session")
    if "aLat" in session and "yawRate" in session:
        a, w = session["aLat"], session["yawRate"]
        corner = (np.abs(w) > 0.15) & (np.abs(a) > 3.0) & (v_wheel > 5.0)
        if corner.sum() > 200:
            ratio = float(np.median(v_wheel[corner] / (a[corner] / w[corner])))
            if abs(ratio - 1.0) > RADIUS_RATIO_TOL:
                raise WheelthermError(
                    car_path, radius_line, "vehicle.tyre_radius_m",
                    f"wheel speed x radius is {ratio:.2f} x the speed aLat/yawRate of "
                    f"{session_path} gives in corners: the radius ({r} m) does not fit this session")
    p_cold = float(phys["tyre.cold_pressure_bar"])
    for c in CORNERS:
        p = session[f"pTyre{c}"]
        first = p[np.isfinite(p)][:100]
        if first.size and abs(float(np.median(first)) - p_cold) > COLD_PRESSURE_TOL_BAR:
            raise WheelthermError(
                car_path, _line_of(text, "tyre", "cold_pressure_bar"), "tyre.cold_pressure_bar",
                f"{p_cold} bar, but pTyre{c} of {session_path} starts at "
                f"{float(np.median(first)):.2f} bar: not the tyres of this session")


def check_effects(names: list[str]) -> None:
    known = fx.effect_names()
    for name in names:
        if name not in known:
            raise WheelthermError(None, None, "--without",
                                  f"unknown effect {name!r}; known: {', '.join(known)}")


# --- the search ---------------------------------------------------------------------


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
    # knob values are always relative to the starting parameter set, so that
    # scale knobs keep one meaning from round to round
    phys = start.copy()
    for name, on in current.phys.effects().items():
        phys[f"effects.{name}"] = on
    phys[f"effects.{effect}"] = True
    coef = fx.coefficient_of(effect)
    names = knobs + ([coef] if coef else [])
    fit = problem.fit(phys, names, init=current.knobs, max_nfev=CANDIDATE_NFEV)
    return Candidate(effect, coef, score(problem, current.evaluation.rmse_test,
                                         fit.evaluation.rmse_test), fit)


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


def diagnose(problem: Problem, start: Phys, *, workers: int = 2) -> Diagnosis:
    problem.normalise_by(start)
    default_eval = problem.evaluate(start)
    knobs = list(fx.BASE_KNOBS)
    t0 = time.perf_counter()
    current = problem.fit(start, knobs, max_nfev=BASE_NFEV)
    log.info("base calibration (%s): %s in %.1f s", ", ".join(knobs),
             ", ".join(f"{k}={v:.4g}" for k, v in current.knobs.items()), time.perf_counter() - t0)
    result = Diagnosis(start, default_eval.rmse_test, current, current)
    for round_no in range(1, len(fx.effect_names()) + 1):
        off = [e for e, on in current.phys.effects().items() if not on]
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
        value = best.fit.knobs.get(best.coefficient) if best.coefficient else None
        result.steps.append(Step(best.effect, best.score, current.evaluation.rmse_test,
                                 best.fit.evaluation.rmse_test, best.coefficient, value))
        if best.coefficient:
            knobs = knobs + [best.coefficient]
        current = best.fit
    result.final = current
    return result


# --- localisation -------------------------------------------------------------------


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


# --- outputs -----------------------------------------------------------------------


def _fmt_toml_value(name: str, v: float | np.ndarray, count: int) -> str:
    if count == 1:
        return repr(float(v)) if not float(v).is_integer() else f"{float(v):.1f}"
    if name in fx.KCONV_FIELDS:
        rows = ",\n".join("  [" + ", ".join(f"{x:.6g}" for x in row) + "]"
                          for row in np.asarray(v).reshape(fx.KCONV_ROWS, -1))
        return "[\n" + rows + ",\n]"
    return "[" + ", ".join(f"{x:.9g}" for x in np.asarray(v)) + "]"


def params_toml(phys: Phys, set_by_params: set[str], changed: set[str], header: list[str]) -> str:
    """A parameter file in the schema of data/params.toml: every effect, every key
    the input parameter file set, every key the diagnosis changed."""
    fields = schema()
    keep = set_by_params | changed
    lines = [f"# {h}" for h in header] + [""]
    lines.append("[effects]")
    for name, on in phys.effects().items():
        lines.append(f"{name} = {'true' if on else 'false'}")
    sections: dict[str, list[str]] = {}
    for f in fields.values():
        if f.section == "effects" or f.name not in keep:
            continue
        sections.setdefault(f.toml_section, []).append(
            f"{f.key} = {_fmt_toml_value(f.name, phys[f.name], f.count)}")
    for sec, body in sections.items():
        lines += ["", f"[{sec}]", *body]
    return "\n".join(lines) + "\n"


def changed_fields(a: Phys, b: Phys) -> set[str]:
    out = set()
    for f in schema().values():
        if f.section != "effects" and not np.allclose(np.asarray(a[f.name]), np.asarray(b[f.name]),
                                                      rtol=1e-12, atol=0.0):
            out.add(f.name)
    return out


def result_json(problem: Problem, d: Diagnosis) -> dict:
    def clean(rmse: dict[str, float]) -> dict[str, float | None]:
        return {k: (round(v, 6) if math.isfinite(v) else None) for k, v in rmse.items()}
    return {
        "baseline_rmse": clean(d.baseline.evaluation.rmse_test),
        "steps": [{"effect": s.effect, "score": round(s.score, 4),
                   "rmse_before": clean(s.rmse_before), "rmse_after": clean(s.rmse_after),
                   "coefficient": s.coefficient,
                   "value": None if s.value is None else round(s.value, 6)} for s in d.steps],
        "named": d.named,
        "final_rmse": clean(d.final.evaluation.rmse_test),
        "default_rmse": clean(d.default_rmse),
        "calibrated": {k: round(v, 6) for k, v in d.final.knobs.items()},
        "rounds": [[{"effect": e, "score": round(s, 4) if math.isfinite(s) else None}
                    for e, s in r] for r in d.rounds],
        "held_out_from_s": round(problem.t_split, 2),
        "threshold": SCORE_THRESHOLD,
        "margin": SCORE_MARGIN,
    }


# --- firmware ------------------------------------------------------------------------


def build_firmware(build_dir: Path, car: Path, params: Path) -> Path:
    ecu = build_dir / "bin" / "wheeltherm-ecu"
    cmd = ["make", "-s", "-C", str(REPO), f"BUILD={build_dir}", f"CAR={car.resolve()}",
           f"PARAMS={params.resolve()}", str(ecu)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"firmware build failed: {' '.join(cmd)}\n{proc.stderr[-2000:]}")
    return ecu


class _CounterJumps(logging.Filter):
    """Decoding every 50th tick's frames makes every alive counter jump: expected here."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "alive-counter" not in record.getMessage()


def firmware_rmse(src: Source, ecu: Path, t_from: float, every: int = 50) -> dict[str, float]:
    """RMSE from ``t_from`` (time of ``src.measured``) of the firmware's own
    predictions, replayed on stdio."""
    assert src.measured is not None
    run = run_stdio(src, ecu, every)
    if run.stopped:
        raise RuntimeError(run.stopped)
    outputs = run.outputs
    quiet = _CounterJumps()
    logio_log.addFilter(quiet)
    try:
        pred = predictions(src, RunResult(outputs, [], len(src.inputs), len(outputs), 0.0),
                           load_dbc(), DecodeStats())
    except NoPredictions as exc:
        raise RuntimeError(f"{ecu}: no prediction frames decoded: {exc}") from None
    finally:
        logio_log.removeFilter(quiet)
    rows = compare(pred, src.measured, t_from=t_from)
    why = no_overlap(rows, pred, src.measured)
    if why:
        raise RuntimeError(f"{ecu}: {why}")
    return {r.measured: r.rmse for r in rows}


def _firmware_worker(key: str) -> dict[str, float]:
    src: Source = _WORK["src"]  # type: ignore[assignment]
    ecus: dict[str, Path] = _WORK["ecus"]  # type: ignore[assignment]
    return firmware_rmse(src, ecus[key], _WORK["t_from"])  # type: ignore[arg-type]


def run_firmware(session: Session, session_path: Path, car: Path, start_params: Path,
                 new_params: Path, t_from: float) -> dict[str, dict[str, float]]:
    """Build the firmware from both parameter sets and replay the session through each.

    The builds run as two make processes while the frames are encoded; the
    replays run in two forked processes, because feeding and parsing candump
    text is Python work that two threads would do one at a time."""
    dbc = load_dbc()
    with tempfile.TemporaryDirectory(prefix="wt-diagnose-") as tmp:
        dirs = {"before": Path(tmp) / "before", "after": Path(tmp) / "after"}
        params = {"before": start_params, "after": new_params}
        with ThreadPoolExecutor(max_workers=2) as pool:
            builds = {k: pool.submit(build_firmware, dirs[k], car, params[k]) for k in dirs}
            src = Source.from_session(session, session_path, dbc)
            ecus = {k: b.result() for k, b in builds.items()}
        # t_from is session time; the replay's time starts at the first input frame.
        _WORK.update(src=src, ecus=ecus, t_from=t_from - src.t0_us / 1e6)
        try:
            with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("fork")) as pp:
                rmse = dict(zip(dirs, pp.map(_firmware_worker, dirs)))
        finally:
            _WORK.clear()
    return rmse


# --- report ------------------------------------------------------------------------


def _table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def _num(v: float, q: str) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v * 1000:.1f}" if q.startswith("pTyre") else f"{v:.2f}"


UNITS = {"pTyre": "mbar", "TTyreGas": "°C", "TLiner": "°C", "TDisc": "°C"}


def plot_residuals(before: Residuals, after: Residuals, quantity: str, t_split: float,
                   windows: list[tuple[float, float, str]], path: Path, overwrite: bool) -> None:
    names = [quantity + c for c in CORNERS if quantity + c in before.err]
    fig = Figure(figsize=(11, 2.2 * len(names) + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    k = 1000.0 if quantity == "pTyre" else 1.0
    braking = before.phase == "braking"
    for ax, name in zip(axes, names):
        lo, hi = np.nanmin(before.err[name] * k), np.nanmax(before.err[name] * k)
        ax.fill_between(before.time, lo, hi, where=braking, color="tab:red", alpha=0.10, lw=0,
                        label="braking")
        ax.fill_between(before.time, lo, hi, where=before.phase == "standstill", color="tab:gray",
                        alpha=0.15, lw=0, label="standstill")
        ax.plot(before.time, before.err[name] * k, lw=0.8, color="tab:orange", label="before")
        ax.plot(after.time, after.err[name] * k, lw=0.8, color="tab:blue", label="after")
        ax.axvline(t_split, color="black", ls="--", lw=1)
        for a, _, n in windows:
            if n == name:
                ax.axvspan(a, a + 60.0, color="tab:purple", alpha=0.12, lw=0, label="largest gap")
        ax.axhline(0, color="black", lw=0.5)
        ax.set_ylabel(f"{name}\n[{UNITS[quantity]}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=7, ncol=5)
    axes[-1].set_xlabel("time [s]  (dashed: start of the held-out part)")
    fig.suptitle(f"{quantity}: prediction - measurement, calibrated start vs diagnosed model")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    write_atomic(path, buf.getvalue(), overwrite)


def plot_phases(loc_before: dict, loc_after: dict, path: Path, overwrite: bool) -> None:
    quantities = list(next(iter(loc_before["phase"].values())).keys())
    fig = Figure(figsize=(11, 3.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(quantities), squeeze=False)[0]
    x = np.arange(len(PHASES))
    for ax, q in zip(axes, quantities):
        k = 1000.0 if q == "pTyre" else 1.0
        b = [loc_before["phase"][p][q] * k for p in PHASES]
        a = [loc_after["phase"][p][q] * k for p in PHASES]
        ax.bar(x - 0.2, b, 0.4, color="tab:orange", label="before")
        ax.bar(x + 0.2, a, 0.4, color="tab:blue", label="after")
        ax.set_xticks(x, PHASES, rotation=30, fontsize=8)
        ax.set_title(f"{q} RMSE [{UNITS[q]}]", fontsize=9)
    axes[0].legend(fontsize=7)
    fig.suptitle("held-out residual RMSE by driving phase")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    write_atomic(path, buf.getvalue(), overwrite)


def write_report(report_dir: Path, session: Session, problem: Problem, d: Diagnosis,
                 args: argparse.Namespace, firmware: dict[str, dict[str, float]] | None,
                 overwrite: bool) -> Path:
    res_b = residuals_of(session, d.baseline.phys)
    res_a = residuals_of(session, d.final.phys)
    held = session.time >= problem.t_split
    loc_b, loc_a = localise(res_b, held), localise(res_a, held)
    scales = {ch.name: ch.scale for ch in problem.channels}
    windows = sorted(worst_windows(res_b, scales), key=lambda w: -w[1])
    quantities = list(dict.fromkeys(ch.quantity for ch in problem.channels))
    for q in quantities:
        plot_residuals(res_b, res_a, q, problem.t_split, windows, report_dir / f"residuals_{q}.png",
                       overwrite)
    plot_phases(loc_b, loc_a, report_dir / "phases.png", overwrite)

    md = [f"# wheeltherm diagnose: {args.session}", "",
          f"Car `{args.car}`, parameters `{args.params or 'defaults'}`"
          + (f", started without {', '.join(args.without)}" if args.without else "") + ".",
          f"Fitted on t < {problem.t_split:.0f} s, scored on the rest (held out).", ""]
    md += ["## Result", "",
           ("Named, in order: **" + "**, **".join(d.named) + "**.") if d.named
           else "No effect cleared the threshold: the model's physics covers this session.", ""]
    rows = [[s.effect, f"{s.score:.3f}", s.coefficient or "-",
             "-" if s.value is None else f"{s.value:.4g}"] for s in d.steps]
    if rows:
        md += [_table(["effect", "score", "coefficient", "fitted"], rows), ""]
    md += ["Calibrated knobs: " + ", ".join(f"`{k}` = {v:.4g}" for k, v in d.final.knobs.items()), ""]
    md += ["## Held-out RMSE per channel", "",
           "start = the given parameters; before = start calibrated (base knobs); after = "
           "diagnosed model; firmware = the fixed build with start / new parameters replayed "
           "on stdio.", ""]
    rows = []
    for ch in problem.channels:
        q = ch.quantity
        row = [ch.name, UNITS[q], _num(d.default_rmse[ch.name], q),
               _num(d.baseline.evaluation.rmse_test[ch.name], q),
               _num(d.final.evaluation.rmse_test[ch.name], q)]
        if firmware:
            row += [_num(firmware["before"].get(ch.name, math.nan), q),
                    _num(firmware["after"].get(ch.name, math.nan), q)]
        rows.append(row)
    header = ["channel", "unit", "start", "before", "after"]
    if firmware:
        header += ["firmware start", "firmware after"]
    md += [_table(header, rows), ""]
    md += ["## Candidates per round", "",
           f"score = sum over quantities of ln(held-out error before / after); named when "
           f">= {SCORE_THRESHOLD} and >= {SCORE_MARGIN} above the runner-up.", ""]
    for i, r in enumerate(d.rounds, 1):
        md.append(f"- round {i}: " + ", ".join(f"{e} {s:+.3f}" for e, s in r))
    md.append("")
    md += ["## Where the gap is (held-out part, before -> after)", ""]
    for view in ("phase", "speed", "axle", "corner"):
        rows = []
        for bucket, vals in loc_b[view].items():
            rows.append([bucket] + [f"{_num(vals.get(q, math.nan), q)} -> "
                                    f"{_num(loc_a[view][bucket].get(q, math.nan), q)}"
                                    for q in quantities])
        md += [f"### by {view}", "", _table([view] + [f"{q} [{UNITS[q]}]" for q in quantities], rows), ""]
    md += ["### over time: the minute with the largest gap per channel (before)", ""]
    md += [_table(["channel", "from [s]", "RMSE / scale"],
                  [[n, f"{a:.0f}", f"{v:.2f}"] for a, v, n in windows]), ""]
    md += ["![phases](phases.png)", ""] + [f"![{q}](residuals_{q}.png)" for q in quantities] + [""]
    path = report_dir / "report.md"
    write_atomic(path, "\n".join(md).encode(), overwrite)
    return path


# --- CLI ------------------------------------------------------------------------------


def _prepare_outputs(args: argparse.Namespace) -> Path:
    out_params = args.params_out or args.report / "params.toml"
    for p in (args.json, out_params):
        check_new(p, args.force)
    if args.report.exists() and any(args.report.iterdir()) and not args.force:
        raise WheelthermError(args.report, None, None, "not empty; not overwritten (use --force)")
    return out_params


def cmd_diagnose(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    check_effects(args.without)
    out_params = _prepare_outputs(args)
    start = Phys()
    apply_toml(start, args.car, required=True)
    set_by_params = apply_toml(start, args.params) if args.params else set()
    for name in args.without:
        start[f"effects.{name}"] = False
    start.compile()
    session = load_session(args.session)
    check_car(session, start, args.car, args.session)
    problem = Problem(session, fit_fraction=args.fit_fraction)
    if not problem.channels:
        raise WheelthermError(args.session, None, None,
                              "no measured channel: diagnose needs pTyre.., TTyreGas.., TLiner.. or "
                              "TDisc.. with valid values that change, in the fit and held-out parts")
    d = diagnose(problem, start, workers=args.jobs)
    t_diag = time.perf_counter() - t_start

    args.report.mkdir(parents=True, exist_ok=True)
    header = [f"Written by wheeltherm diagnose from {args.session}",
              f"(car {args.car}, parameters {args.params or 'defaults'}).",
              "Named effects: " + (", ".join(d.named) or "none") + ".",
              "Calibrated: " + ", ".join(f"{k} = {v:.4g}" for k, v in d.final.knobs.items()) + "."]
    toml_text = params_toml(d.final.phys, set_by_params, changed_fields(start, d.final.phys), header)
    write_atomic(out_params, toml_text.encode(), args.force)
    firmware = None
    if args.firmware:
        start_params = args.report / "start_params.toml"
        write_atomic(start_params, params_toml(start, set_by_params, set(), [
            f"The starting parameter set of the diagnose of {args.session}."]).encode(), args.force)
        firmware = run_firmware(session, args.session, args.car, start_params, out_params,
                                problem.t_split)
    t_fw = time.perf_counter()
    write_report(args.report, session, problem, d, args, firmware, args.force)
    result = result_json(problem, d)
    result["seconds"] = {"diagnose": round(t_diag, 2), "firmware": round(t_fw - t_start - t_diag, 2),
                         "report": round(time.perf_counter() - t_fw, 2),
                         "total": round(time.perf_counter() - t_start, 2)}
    if firmware:
        result["firmware_rmse"] = firmware
    write_atomic(args.json, (json.dumps(result, indent=2) + "\n").encode(), args.force)

    print(f"named: {', '.join(d.named) or 'none'}  (held-out RMSE from {problem.t_split:.0f} s: "
          "start = the given parameters, calibr. = start calibrated, diagn. = diagnosed; "
          "fw- = through the firmware)")
    width = max(len(n) for n in problem.names)
    cols = "  start  calibr.  diagn." + ("  fw-start  fw-diagn." if firmware else "")
    print(f"{'channel':<{width}}  {cols}")
    for ch in problem.channels:
        q = ch.quantity
        line = (f"{ch.name:<{width}}  {_num(d.default_rmse[ch.name], q):>7}  "
                f"{_num(d.baseline.evaluation.rmse_test[ch.name], q):>7}  "
                f"{_num(d.final.evaluation.rmse_test[ch.name], q):>6}")
        if firmware:
            line += (f"  {_num(firmware['before'].get(ch.name, math.nan), q):>8}"
                     f"  {_num(firmware['after'].get(ch.name, math.nan), q):>9}")
        print(line + ("  mbar" if q == "pTyre" else "  degC"))
    print(f"wrote {out_params}, {args.json}, {args.report / 'report.md'}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("diagnose", help="name the effect the model misses, add it, show the gap shrink",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("session", type=Path, help="session CSV or CAN log")
    p.add_argument("--car", type=Path, required=True)
    p.add_argument("--params", type=Path, help="parameter TOML (default: the schema defaults)")
    p.add_argument("--without", action="append", default=[], metavar="EFFECT",
                   help="start from the model minus this effect (repeatable)")
    p.add_argument("--report", type=Path, required=True, metavar="DIR")
    p.add_argument("--json", type=Path, required=True, metavar="OUT.json")
    p.add_argument("--params-out", type=Path, help="new parameter TOML (default: DIR/params.toml)")
    p.add_argument("--fit-fraction", type=float, default=0.6)
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--no-firmware", dest="firmware", action="store_false",
                   help="skip building and replaying the firmware (step 5)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=cmd_diagnose)
