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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", type=Path, default=REPO / "build" / "bench" / "fidelity.json")
    ap.add_argument("--duration", type=float, default=1200.0)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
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
