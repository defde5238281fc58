#!/usr/bin/env python3
"""Time a full `wheeltherm diagnose` of a 20-minute session (issue 10 item 2:
<= 15 s on the 2-core machine, the firmware check included), print the
figures and write them as JSON for `tools/bench.py --section diagnose=FILE`.

The session (gen_session seed 21: the independent truth, road_conduction on
as in data/truth_params.toml) is generated once into build/bench/; the model
starts without road_conduction (``REMOVED_EFFECT``).  The premise holds on
the independent truth: calibrated in full, the model with road_conduction
beats the one without by a score of 0.73 on this session (threshold 0.3);
the search's quick candidate fit (a few Gauss-Newton steps from the
calibration without it) scores it -1.7 and names nothing, which
``named_right`` reports.  Figures: wall and CPU time of the whole
verb (reading the CSV, calibration, search, report, and unless --no-firmware
the two firmware builds and stdio replays, which run beside the search and
the report), wall and CPU per phase as the verb measures them, what it
named, and the CPU of one model run over the fit part as the calibration
runs it (the model alone on the app's recorded inputs) and with the app
(every run before).

With --fidelity (issue 7 item 5), on 20-minute sessions of the independent
truth (tools/truth, data/truth_params.toml; the model never sees its
parameters) for each of --seeds:
  held-out RMSE after calibration, RMS over the corners, per quantity
      [disc <= 20 degC, liner <= 2 degC, gas <= 1 degC, pressure <= 10 mbar]
  blind cases: the control (nothing hidden or removed), each catalogued
      effect the truth has removed from the model (--without), each effect the
      truth has and the model keeps off hidden (truth --hidden-effect)
      [named right >= 90 %, nothing named on a control, affected channels'
       held-out RMSE down >= 30 % when named]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))

from wheeltherm import cli  # noqa: E402

log = logging.getLogger("bench_diagnose")


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system

SESSION = REPO / "build" / "bench" / "diagnose_20min.csv"
TARGET_S = 15.0
REMOVED_EFFECT = "road_conduction"


TARGETS = {"TDisc": 20.0, "TLiner": 2.0, "TTyreGas": 1.0, "pTyre": 10.0}  # degC, mbar
# removed: on in the truth, the model started without it; hidden: on in the
# truth (--hidden-effect), off in the model's defaults
REMOVED = ("brake_radiation", "brake_conduction", "blanking_cooling", "rim_to_gas",
           "friction_power", "strain_energy_loss", "road_conduction")
HIDDEN = ("exhaust_heating", "sidewall_heating", "tpms_lag")
FIDELITY_S = 1200.0


def _fidelity_session(seed: int, hidden: tuple[str, ...]):
    import pickle

    sys.path.insert(0, str(REPO / "tools"))
    import gen_session

    path = REPO / "build" / "bench" / f"fidelity_{seed}_{'-'.join(hidden) or 'base'}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    session = gen_session.generate(FIDELITY_S, seed, [100.0, 67.0, 33.0, 0.0], list(hidden),
                                   REPO / "data" / "car.toml", REPO / "data" / "truth_params.toml")[0]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(session))
    return session


def _by_quantity(rmse: dict[str, float]) -> dict[str, float]:
    import math

    acc: dict[str, list[float]] = {}
    for name, v in rmse.items():
        acc.setdefault(name[:-2], []).append(v)
    return {q: round(math.sqrt(sum(x * x for x in v) / len(v)) * (1000.0 if q == "pTyre" else 1.0), 2)
            for q, v in acc.items()}


def fidelity(seeds: list[int], blind: bool) -> dict:
    from wheeltherm import effects as fx
    from wheeltherm.calibrate import Problem
    from wheeltherm.diagnose import AFFECTS, diagnose
    from wheeltherm.diagnose.search import fit_blanking_levels
    from wheeltherm.params import load_phys

    car, params = REPO / "data" / "car.toml", REPO / "data" / "params.toml"
    figures: dict[str, object] = {}
    worst: dict[str, float] = {}
    for seed in seeds:
        problem = Problem(_fidelity_session(seed, ()))
        start = load_phys(car, params)
        problem.normalise_by(start)
        fit = problem.fit(start, fx.calibration_knobs(start, fit_blanking_levels(problem)), max_nfev=40)
        held = _by_quantity(fit.evaluation.rmse_test)
        figures[f"seed{seed}_heldout"] = held
        figures[f"seed{seed}_undetermined"] = ",".join(fit.undetermined)
        log.info("held-out seed%d: %s (undetermined: %s)", seed, held, figures[f"seed{seed}_undetermined"])
        for q, v in held.items():
            worst[q] = max(worst.get(q, 0.0), v)
    for q, target in TARGETS.items():
        figures[f"heldout_{q}"] = worst.get(q)
        figures[f"heldout_{q}_target"] = target
        figures[f"heldout_{q}_met"] = worst.get(q, float("inf")) <= target
    if not blind:
        return figures
    cases = [("control", "")] + [("removed", e) for e in REMOVED] + [("hidden", e) for e in HIDDEN]
    right = controls_clean = n_controls = 0
    shrink_ok = shrink_n = 0
    rows = []
    for seed in seeds:
        for kind, effect in cases:
            session = _fidelity_session(seed, (effect,) if kind == "hidden" else ())
            start = load_phys(car, params, {f"effects.{effect}": False} if kind == "removed" else {})
            problem = Problem(session)
            d = diagnose(problem, start)
            expected = [] if kind == "control" else [effect]
            ok = d.named[:1] == expected[:1] and (kind != "control" or not d.named)
            right += ok
            if kind == "control":
                n_controls += 1
                controls_clean += not d.named
            ratio = None
            if ok and effect:
                chans = [ch for ch in problem.channels if ch.quantity in AFFECTS[effect]]
                b = sum((d.baseline.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in chans)
                a = sum((d.final.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in chans)
                ratio = round((a / b) ** 0.5, 3) if b > 0 else None
                shrink_n += 1
                shrink_ok += ratio is not None and ratio <= 0.7
            rows.append(f"seed{seed}:{kind}:{effect or '-'}->{','.join(d.named) or 'none'}"
                        + (f"(x{ratio})" if ratio is not None else ""))
            log.info("blind %s", rows[-1])
    n = len(rows)
    figures.update({
        "blind_cases": n,
        "blind_named_right": round(right / n, 3),
        "blind_named_right_target": 0.9,
        "blind_named_right_met": right / n >= 0.9,
        "blind_controls_clean": f"{controls_clean}/{n_controls}",
        "blind_controls_met": controls_clean == n_controls,
        "blind_rmse_down_30pct": f"{shrink_ok}/{shrink_n}",
        "blind_cases_detail": " ".join(rows),
    })
    return figures


def run_costs(n: int = 20) -> dict[str, float]:
    """CPU per model run over the session's fit part, as the calibration runs
    it: the model alone on the app's recorded inputs (``wt_hl_run_recorded``),
    and the app with it (``wt_hl_run_quiet``, what every run cost before)."""
    from wheeltherm.calibrate import Problem
    from wheeltherm.core import Model
    from wheeltherm.diagnose.checks import load_session
    from wheeltherm.params import load_phys

    problem = Problem(load_session(SESSION))
    model = Model(load_phys(REPO / "data" / "car.toml", REPO / "data" / "params.toml",
                            {f"effects.{REMOVED_EFFECT}": False}))
    recording = model.lib.record(model.params, problem.raw)
    raw = problem.raw[:problem.n_fit]
    t0 = time.process_time()
    for _ in range(n):
        model.lib.run_recorded(model.params, recording, problem.every, problem.n_fit)
    t1 = time.process_time()
    for _ in range(n):
        model.run_raw(raw, problem.every, frames=False)
    t2 = time.process_time()
    return {"run_recorded_cpu_ms": round(1000 * (t1 - t0) / n, 2), "run_app_cpu_ms": round(1000 * (t2 - t1) / n, 2)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", type=Path, default=REPO / "build" / "bench" / "diagnose.json")
    ap.add_argument("--no-firmware", dest="firmware", action="store_false")
    ap.add_argument("--fidelity", action="store_true",
                    help="held-out RMSE after calibration and blind cases on the independent truth")
    ap.add_argument("--no-blind", dest="blind", action="store_false", help="with --fidelity: RMSE only")
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 8])
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.fidelity:
        figures = fidelity(args.seeds, args.blind)
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps(figures, indent=2) + "\n")
        for k, v in figures.items():
            print(f"fidelity.{k:<28} {v}")
        print(f"written {args.output}")
        return 0
    if not SESSION.exists():
        SESSION.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(REPO / "tools" / "gen_session.py"), "--duration", "1200",
                        "--seed", "21", "--out", str(SESSION)], check=True)
    with tempfile.TemporaryDirectory() as tmp:
        out_json = Path(tmp) / "d.json"
        verb = ["diagnose", str(SESSION), "--car", str(REPO / "data" / "car.toml"),
                "--params", str(REPO / "data" / "params.toml"), "--without", REMOVED_EFFECT,
                "--report", str(Path(tmp) / "report"), "--json", str(out_json)]
        if not args.firmware:
            verb.append("--no-firmware")
        load_before = os.getloadavg()[0]
        t0, c0 = time.perf_counter(), _cpu_s()
        rc = cli.main(verb)
        wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
        load_after = os.getloadavg()[0]
        if rc != 0:
            return rc
        res = json.loads(out_json.read_text())
    figures = {
        "session_s": 1200,
        "wall_s": round(wall, 2),
        "wall_s_target": TARGET_S,
        "wall_s_met": wall <= TARGET_S,
        "cpu_s": round(cpu, 2),
        # other work on the machine: wall is comparable only near 0, CPU always
        "load_average_1min": f"{load_before:.1f} -> {load_after:.1f}",
        "firmware": args.firmware,
        "removed": REMOVED_EFFECT,
        "named": ",".join(res["named"]),
        "named_right": res["named"][:1] == [REMOVED_EFFECT],
    }
    figures.update(run_costs())
    for phase in ("diagnose", "report", "firmware"):
        figures[f"{phase}_wall_s"] = res["seconds"][phase]
        figures[f"{phase}_cpu_s"] = res["cpu_s"][phase]
    for part, t in res["seconds"].get("firmware_worker", {}).items():
        figures[f"firmware_{part}_wall_s"] = t["wall_s"]
        figures[f"firmware_{part}_cpu_s"] = t["cpu_s"]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(figures, indent=2) + "\n")
    for k, v in figures.items():
        if k.endswith("_target"):
            continue  # printed beside its figure
        target = figures.get(f"{k}_target")
        print(f"diagnose.{k:<26} {v!s:>10}" + (f"  <= {target}" if target is not None else ""))
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
