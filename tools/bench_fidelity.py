#!/usr/bin/env python3
"""Baseline fidelity of the model against the independent truth (issue 7):
the truth's speed, and how far the model with its default parameters
(data/params.toml, no calibration) is from the truth on the fidelity suite.

For every session of tools/gen_session.py's FIDELITY_SUITE (20 minutes,
different days and blanking orders) the reference build of the core runs
over the whole session and is scored on the held-out second half: RMSE per
quantity (disc, liner, gas, pressure; RMS over the four corners) against the
sensors, and the estimator's wheel loads and brake power against the truth's
own.  Figures are printed and written as JSON for
`tools/bench.py --section fidelity=FILE`.  Calibration is not done here:
these are the numbers a calibration has to beat.

With --blind: the calibrated held-out RMSE (case ``heldout``) and the blind
cases of issue 7 item 5 (the control, each catalogued effect removed from
the model, each effect hidden in the truth), a whole diagnose each, on
--seeds, --jobs cases side by side; --cases picks some.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))

from wheeltherm.core import CORNERS, Model  # noqa: E402
from wheeltherm.params import load_phys  # noqa: E402

log = logging.getLogger("bench_fidelity")
TARGETS = {"TDisc": 20.0, "TLiner": 2.0, "TTyreGas": 1.0, "pTyre": 10.0}   # degC, mbar (issue 7)
PRED = {"TDisc": "TDiscPred", "TLiner": "TLinerPred", "TTyreGas": "TGasPred", "pTyre": "pTyrePred"}


def _generator():
    """tools/gen_session.py, beside this script."""
    sys.path.insert(0, str(REPO / "tools"))
    import gen_session

    return gen_session


def score(session, truth_out: np.ndarray, wtruth, phys) -> dict[str, float]:
    pred = Model(phys, "ref").run({k: session[k] for k in session.names})
    n = len(session)
    held = slice(n // 2, None)
    fig: dict[str, float] = {}
    for q, p in PRED.items():
        sq = []
        for c in CORNERS:
            err = pred[f"{p}{c}"][held] - session[f"{q}{c}"][held]
            sq.append(np.nanmean(err ** 2))
        rmse = float(np.sqrt(np.mean(sq)))
        fig[q] = round(rmse * 1000.0 if q == "pTyre" else rmse, 2)
    fz = [np.nanmean((pred[f"Fz{c}"] - truth_out[:, i, wtruth.OUT_FZ]) ** 2) for i, c in enumerate(CORNERS)]
    fig["Fz_rmse_n"] = round(float(np.sqrt(np.mean(fz))), 1)
    qb = [np.nanmean(pred[f"qBrake{c}"] - truth_out[:, i, wtruth.OUT_Q_BRAKE]) for i, c in enumerate(CORNERS)]
    fig["qBrake_bias_w"] = round(float(np.mean(qb)), 1)
    return fig


# -- calibrated held-out RMSE and the blind cases (issue 7 item 5) ----------------------------
# The same cases as ``tools/bench_diagnose.py --fidelity`` (its REMOVED, HIDDEN and sessions),
# each case a whole ``diagnose`` in its own process with one model thread, ``--jobs`` cases
# side by side, so the bench's wall time is bounded by the case count over the jobs.

def _diagnose_bench():
    sys.path.insert(0, str(REPO / "tools"))
    import bench_diagnose

    return bench_diagnose


# brake_conduction (the disc's conduction into the wheel: eq 9, and D3's links
# with hub_conduction) and hub_conduction (D3: the hub's heat capacity in that
# path) together: the model without the path or the hub, the truth's
# hub/upright conduction.  Either name is right (hub_conduction's candidate
# brings the path along, effects.WORKS_THROUGH).
REMOVED_PATHS = ("brake_conduction+hub_conduction",)


def blind_cases(names: list[str] | None) -> list[tuple[str, str]]:
    bd = _diagnose_bench()
    cases = ([("heldout", ""), ("control", "")] + [("removed", e) for e in bd.REMOVED]
             + [("removed", e) for e in REMOVED_PATHS] + [("hidden", e) for e in bd.HIDDEN])
    if names:
        keep = set(names)
        cases = [c for c in cases if (f"{c[0]}:{c[1]}" if c[1] else c[0]) in keep]
    return cases


def _session(seed: int, hidden: tuple[str, ...], duration: float):
    import pickle

    gen = _generator()
    path = REPO / "build" / "bench" / "blind" / f"s{seed}_{'-'.join(hidden) or 'base'}_{duration:.0f}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    session = gen.generate(duration, seed, [100.0, 67.0, 33.0, 0.0], list(hidden),
                           REPO / "data" / "car.toml", REPO / "data" / "truth_params.toml")[0]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(session))
    tmp.replace(path)
    return session


def _dump_round1(path: Path, problem, d) -> None:
    """Round 1's candidates (held-out predictions, scores, estimates) and the
    channels, to study a naming rule without running the model again."""
    import pickle

    def fit(f):
        return {"knobs": f.knobs, "pred": f.evaluation.pred, "rmse_test": f.evaluation.rmse_test,
                "cost_fit": f.evaluation.cost_fit, "estimates": f.estimates}
    data = {"n": problem.n, "n_fit": problem.n_fit,
            "channels": [(c.name, c.quantity, c.corner, c.idx, c.meas, c.fit, c.scale) for c in problem.channels],
            "start": fit(d.round_start[0]),
            "candidates": [{"effect": c.effect, "full": c.full, "score": c.score, "screen": c.screen,
                            "screen_fit": c.screen_fit, "fit": fit(c.fit)} for c in d.candidates[0]]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(data))


def run_case(seed: int, kind: str, effect: str, duration: float, dump: Path | None = None) -> dict:
    """One blind case (or the calibrated held-out figures: kind ``heldout``)."""
    from wheeltherm import effects as fx
    from wheeltherm.calibrate import Problem
    from wheeltherm.diagnose import AFFECTS, diagnose
    from wheeltherm.diagnose.search import ACTS_ON
    from wheeltherm.diagnose.search import BASE_NFEV, fit_blanking_levels
    from wheeltherm.parallel import single_threaded_blas

    bd = _diagnose_bench()
    car, params = REPO / "data" / "car.toml", REPO / "data" / "params.toml"
    t0, c0 = time.perf_counter(), time.process_time()
    session = _session(seed, (effect,) if kind == "hidden" else (), duration)
    removed = effect.split("+") if kind == "removed" else []
    start = load_phys(car, params, {f"effects.{e}": False for e in removed})
    problem = Problem(session, workers=1)
    row: dict[str, object] = {"seed": seed, "kind": kind, "effect": effect or None}
    with single_threaded_blas():
        if kind == "heldout":
            problem.normalise_by(start)
            fit = problem.fit(start, fx.calibration_knobs(start, fit_blanking_levels(problem)),
                              max_nfev=BASE_NFEV)
            row["heldout"] = bd._by_quantity(fit.evaluation.rmse_test)
            row["undetermined"] = fit.undetermined
        else:
            d = diagnose(problem, start, workers=1, max_rounds=1)  # only the first name is judged
            row["named"] = d.named
            row["ambiguous"] = d.ambiguous
            row["indistinguishable"] = {e: [k, round(c, 3)] for e, (k, c) in d.indistinguishable.items()}
            if kind == "control":
                row["right"] = not d.named and not d.ambiguous
            else:
                row["right"] = bool(d.named) and d.named[0] in effect.split("+")
            # honest, not right: the diagnose said it cannot tell the effect from
            # another (an ambiguous group holding it, or nothing named and its
            # coefficient trading off with a calibrated knob)
            row["outcome"] = "right" if row["right"] else "wrong"
            if kind != "control" and not row["right"] and not d.named:
                parts = effect.split("+")
                if any(e in d.ambiguous for e in parts) or any(e in d.indistinguishable for e in parts):
                    row["outcome"] = "ambiguous"
            row["round1"] = [(e, round(s, 3)) for e, s in (d.rounds[0] if d.rounds else [])]
            if dump is not None and d.candidates:
                _dump_round1(dump / f"s{seed}_{kind}_{effect or 'none'}.pkl", problem, d)
            if row["right"] and effect:
                affects = AFFECTS.get(d.named[0], tuple(TARGETS))
                chans = [ch for ch in problem.channels if ch.quantity in affects]

                def ratio(channels: list) -> float | None:
                    b = sum((d.baseline.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in channels)
                    a = sum((d.final.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in channels)
                    return round((a / b) ** 0.5, 3) if b > 0 else None

                row["affected_rmse_ratio"] = ratio(chans)
                # beside it, not instead: over the corners the effect's term reaches
                # (ACTS_ON: the exhaust jet heats the rear treads only, [002] eq 13),
                # the "affected channel"; the figure above also counts the
                # front corners, whose change is the other knobs' refit
                where = ACTS_ON.get(d.named[0])
                if where is not None:
                    row["affected_rmse_ratio_where_it_acts"] = ratio([ch for ch in chans if ch.corner in where])
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    row["cpu_s"] = round(time.process_time() - c0, 1)
    return row


def _run_case(args: tuple[int, str, str, float, Path | None]) -> dict:
    return run_case(*args)


def blind(seeds: list[int], names: list[str] | None, duration: float, jobs: int,
          dump: Path | None = None) -> dict:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    cases = blind_cases(names)
    for seed in seeds:  # sessions first, once each, so the workers only read them
        for kind, effect in cases:
            _session(seed, (effect,) if kind == "hidden" else (), duration)
    work = [(seed, kind, effect, duration, dump) for seed in seeds for kind, effect in cases]
    rows: list[dict] = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
        for fut in as_completed([pool.submit(_run_case, w) for w in work]):
            row = fut.result()
            rows.append(row)
            log.info("%s", json.dumps(row))
    rows.sort(key=lambda r: (r["seed"], str(r["kind"]), str(r["effect"])))
    figures: dict[str, object] = {"session_s": duration, "seeds": seeds, "jobs": jobs,
                                  "wall_s": round(time.perf_counter() - t0, 1),
                                  "cpu_s": round(sum(float(r["cpu_s"]) for r in rows), 1), "cases": rows}
    named = [r for r in rows if r["kind"] != "heldout"]
    if named:
        right = sum(bool(r["right"]) for r in named)
        ambiguous = sum(r.get("outcome") == "ambiguous" for r in named)
        controls = [r for r in named if r["kind"] == "control"]
        ratios = [r.get("affected_rmse_ratio") for r in named if r["right"] and r["effect"]]
        figures.update({
            "blind_named_right": f"{right}/{len(named)}",
            "blind_named_right_frac": round(right / len(named), 3),
            "blind_named_right_met": right / len(named) >= 0.9,
            # without the removed-path cases (two effects at once): one effect per case
            "blind_named_right_single": "{}/{}".format(
                sum(bool(r["right"]) for r in named if "+" not in str(r["effect"])),
                sum("+" not in str(r["effect"]) for r in named)),
            "blind_ambiguous": f"{ambiguous}/{len(named)}",
            "blind_wrong": f"{len(named) - right - ambiguous}/{len(named)}",
            "blind_controls_clean": f"{sum(not r['named'] for r in controls)}/{len(controls)}",
            "blind_rmse_down_30pct": f"{sum(x is not None and x <= 0.7 for x in ratios)}/{len(ratios)}",
            # the same, an effect that acts on some corners only judged on those (ACTS_ON)
            "blind_rmse_down_30pct_where_it_acts": "{}/{}".format(
                sum(x is not None and x <= 0.7 for x in (
                    r.get("affected_rmse_ratio_where_it_acts", r.get("affected_rmse_ratio"))
                    for r in named if r["right"] and r["effect"])), len(ratios)),
        })
    held = [r for r in rows if r["kind"] == "heldout"]
    if held:
        worst = {q: max(r["heldout"][q] for r in held) for q in TARGETS}
        figures["heldout_worst"] = worst
        figures["heldout_met"] = {q: worst[q] <= TARGETS[q] for q in TARGETS}
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", type=Path, default=REPO / "build" / "bench" / "fidelity.json")
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--blind", action="store_true",
                    help="calibrated held-out RMSE and the blind cases (a diagnose each) instead")
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 8], help="with --blind")
    ap.add_argument("--cases", nargs="+", metavar="KIND[:EFFECT]",
                    help="with --blind: only these, e.g. heldout control removed:rim_to_gas "
                         "hidden:tpms_lag (default: all)")
    ap.add_argument("--jobs", type=int, default=2, help="with --blind: cases side by side")
    ap.add_argument("--dump", type=Path, metavar="DIR",
                    help="with --blind: each case's round-1 candidates (pickles) into DIR")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.blind:
        figures = blind(args.seeds, args.cases, args.duration, args.jobs, args.dump)
        out = args.output.with_name("blind.json") if args.output == ap.get_default("output") else args.output
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(figures, indent=2) + "\n")
        for k, v in figures.items():
            if k != "cases":
                print(f"blind.{k:<26} {v}")
        for r in figures["cases"]:
            print(f"blind.case seed{r['seed']} {r['kind']}:{r['effect'] or '-'} "
                  + (f"held-out {r['heldout']}" if r["kind"] == "heldout" else
                     f"named {','.join(r['named']) or 'none'} {r.get('outcome', '').upper()} "
                     + (f"ambiguous {','.join(r['ambiguous'])} " if r.get("ambiguous") else "")
                     + (f"indistinguishable {r['indistinguishable']} " if r.get("indistinguishable") else "")
                     + 
                     f"round1 {r['round1'][:3]}") + f" ({r['wall_s']} s, {r['cpu_s']} s CPU)")
        print(f"written {out}")
        return 0
    gen = _generator()
    truth = gen.Truth()
    car, truth_params = REPO / "data" / "car.toml", REPO / "data" / "truth_params.toml"
    phys = load_phys(car, REPO / "data" / "params.toml")

    # the truth's own cost: one 20-minute session, four corners, 100 Hz
    par = truth.load_params(truth_params, car_sheet=car)
    spec = gen.FIDELITY_SUITE[0]
    rng = np.random.default_rng(spec["seed"])
    sc = gen.build_scenario(gen.car_from_truth(par), args.duration, spec["blanking"], rng)
    dyn = gen.driver(gen.car_from_truth(par), sc)
    t_air, t_track = gen.environment(sc["t"], rng, spec["air_c"], spec["track_above_air_c"])
    inputs = gen.truth_inputs(sc, dyn, t_air, t_track)
    start = np.array([[t_air[0] + 275.15, 160.0]] * 4)
    t0, c0 = time.perf_counter(), time.process_time()
    truth.run(par, start, inputs)
    truth_s, truth_cpu_s = time.perf_counter() - t0, time.process_time() - c0

    figures: dict[str, object] = {"truth_run_s": round(truth_s, 2), "truth_cpu_s": round(truth_cpu_s, 2),
                                  "session_s": args.duration,
                                  "calibrated": False, "targets": TARGETS, "sessions": {}}
    for spec in gen.FIDELITY_SUITE:
        session, out = gen.generate(args.duration, spec["seed"], spec["blanking"], [], car, truth_params,
                                    truth, spec["air_c"], spec["track_above_air_c"])
        fig = score(session, out, gen.wtruth, phys)
        figures["sessions"][spec["name"]] = fig
        log.info("%s: %s", spec["name"], fig)
    worst = {q: max(s[q] for s in figures["sessions"].values()) for q in TARGETS}
    figures["held_out_rmse_worst"] = worst
    figures["met"] = {q: worst[q] <= TARGETS[q] for q in TARGETS}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"fidelity.truth_run_s      {figures['truth_run_s']} wall, {figures['truth_cpu_s']} CPU "
          f"({args.duration:.0f} s session, 4 corners, 100 Hz)")
    for q, v in worst.items():
        unit = "mbar" if q == "pTyre" else "degC"
        print(f"fidelity.{q:<16} {v:>8} {unit} held-out RMSE, worst session, uncalibrated "
              f"(target {TARGETS[q]}: {'met' if figures['met'][q] else 'not met'})")
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
