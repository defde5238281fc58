#!/usr/bin/env python3
"""`make bench`: measure, print a table, write bench.json.

Figures (targets from issue 2 in brackets; reported met or not):
  core ns per 4-corner tick on this host, fixed build
  core instructions per 4-corner tick under callgrind     [< 2000]
  RAM of the model state (sizeof wt_model_t, fixed build)
  fixed vs double, one-hour session: max |dT_liner|, |dp|  [0.05 degC, 0.5 mbar]
  replay through vcan: frames/s with --fast, real-time jitter and latency
    (wheeltherm.replay.bench_replay, inside tools/vcan-run)
  diagnose of a 20-minute session, firmware check included: wall and CPU,
    per phase                                                [<= 15 s wall]
    (tools/bench_diagnose.py)
  Cortex-M4 under QEMU: instructions per tick, whole and core, cycles
    estimated from the instruction mix, image size/RAM/stack  [1500, 1000]
    (tools/arm/arm_bench.py; beside core.instructions_per_tick, the host's)
  blanking planner: 21 x 21 (front, rear) pairs on a 20-lap plan, and the
    verb's own sweep (wheeltherm.blanking.bench_blanking)
  mutation score per directory, from the last `make mutate`   [>= 90 % firmware/]
    (read from build/mutation/results.json, not run here: it takes tens of minutes;
    without one, the run recorded in tests/mutation/baseline.json, labelled so,
    with its commit and whether the mutated sources changed since)
  display: CPU use at the firmware's 100 Hz output, refresh rate, resident memory
    after the warm-up, its peak and growth over 10 minutes (--display-seconds, or
    WHEELTHERM_DISPLAY_SECONDS=3600 make bench for the hour: RSS at 1, 10, 30, 60 min and
    the slope of the last 30), the backlog of frames not yet taken
    (wheeltherm.display.bench, headless textual app on python-can's virtual bus)
  fidelity on the independent truth: held-out RMSE after calibration and the
    blind-case naming score (tools/bench_fidelity.py --blind)
  host: `wheeltherm replay` of the bundled session: wall, CPU, peak RSS and
    the firmware's share of the CPU [<= 5 s, <= 300 MB]; 1 M rows through
    `csv2log` [<= 10 s] (host_figures)
  CAN bus load from the DBC: the ECU's output frames at their GenMsgCycleTime
    (worst-case stuffed length x rate / bit rate, at 500 kbit/s and 1 Mbit/s),
    beside what every output at 10 ms cost, and the whole DBC's
    (wheeltherm.busload)
Further sections can be merged with --section NAME=JSONFILE.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))

from wheeltherm.atomic import write_atomic  # noqa: E402
from wheeltherm.core import CORNERS, Model, library  # noqa: E402
from wheeltherm.inputs import raw_input_matrix  # noqa: E402
from wheeltherm.params import load_phys  # noqa: E402
from wheeltherm.session import read_session  # noqa: E402

log = logging.getLogger("bench")
BENCH_CORE = REPO / "build" / "bench" / "bench_core"
HOUR_SESSION = REPO / "build" / "bench" / "hour_session.csv"
MILLION_ROWS = REPO / "build" / "bench" / "million_rows.csv"


def core_cost(session_path: Path) -> dict:
    session = read_session(session_path)
    rows = raw_input_matrix(session, library("fix").in_names)
    with tempfile.TemporaryDirectory() as tmp:
        rows_path = Path(tmp) / "rows.bin"
        rows[:100000].astype(np.int32).tofile(rows_path)
        out = subprocess.run([str(BENCH_CORE), str(rows_path), "5"], check=True,
                             capture_output=True, text=True).stdout
        ns = float(re.search(r"ns_per_tick ([\d.]+)", out).group(1))
        model_bytes = int(re.search(r"model_bytes (\d+)", out).group(1))
        cg_ticks = 20000
        rows[:cg_ticks].astype(np.int32).tofile(rows_path)
        cg_out = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=bench_model_ticks",
                        f"--callgrind-out-file={cg_out}", str(BENCH_CORE), str(rows_path), "1"],
                       check=True, capture_output=True, text=True)
        totals = re.search(r"^(?:totals|summary): (\d+)", cg_out.read_text(), re.M)
        instructions = int(totals.group(1)) / cg_ticks
    return {
        "ns_per_tick_host": round(ns, 1),
        "instructions_per_tick": round(instructions, 1),
        "instructions_target": 2000,
        "instructions_met": instructions < 2000,
        "model_state_bytes": model_bytes,
    }


def fixed_vs_double(car: Path, params: Path) -> dict:
    if not HOUR_SESSION.exists():
        HOUR_SESSION.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(REPO / "tools" / "gen_session.py"), "--duration", "3600",
                        "--seed", "11", "--out", str(HOUR_SESSION)], check=True)
    session = read_session(HOUR_SESSION)
    phys = load_phys(car, params)
    t0 = time.perf_counter()
    ref = Model(phys, "ref").run(session)
    t_ref = time.perf_counter() - t0
    fix = Model(phys, "fix").run(session)
    result: dict = {"session_s": float(session["time"][-1] - session["time"][0]),
                    "ref_run_s": round(t_ref, 3)}
    for channel, scale, unit in (("TLinerPred", 1.0, "degC"), ("pTyrePred", 1000.0, "mbar"),
                                 ("TGasPred", 1.0, "degC"), ("TDiscPred", 1.0, "degC")):
        dev = max(float(np.nanmax(np.abs(fix[channel + c] - ref[channel + c]))) for c in CORNERS)
        result[f"max_dev_{channel}_{unit}"] = round(dev * scale, 6)
    result["saturations_fix"] = int(fix["satCount"][-1])   # counted by the fixed build (wt_num.h hook)
    result["bounded_ticks_fix"] = int(np.count_nonzero(fix["Bounded"]))
    result["liner_met"] = result["max_dev_TLinerPred_degC"] <= 0.05
    result["pressure_met"] = result["max_dev_pTyrePred_mbar"] <= 0.5
    return result


def replay_bench() -> dict:
    """bench_replay() where vcan0 exists: on the host or in the micro-VM."""
    with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
        out = Path(tmp) / "replay.json"
        code = ("import json; from wheeltherm.replay import bench_replay; "
                f"json.dump(bench_replay(), open({str(out)!r}, 'w'))")
        subprocess.run([str(REPO / "tools" / "vcan-run"), sys.executable, "-c", code], check=True, cwd=REPO)
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in json.loads(out.read_text()).items()}


def diagnose_bench() -> dict:
    with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
        out = Path(tmp) / "diagnose.json"
        subprocess.run([sys.executable, str(REPO / "tools" / "bench_diagnose.py"), "-o", str(out)],
                       check=True, cwd=REPO)
        return json.loads(out.read_text())


def cortex_m4_bench() -> dict:
    sys.path.insert(0, str(REPO / "tools" / "arm"))
    import arm_bench
    return arm_bench.measure()


MUTATION_RESULTS = REPO / "build" / "mutation" / "results.json"
MUTATION_RECORDED = REPO / "tests" / "mutation" / "baseline.json"


def mutation_score() -> dict:
    """The last `make mutate` (tools/mutate.py) when build/mutation/results.json
    exists, else the run recorded in tests/mutation/baseline.json, labelled as
    recorded.  Either way with the commit it measured and whether the mutated
    sources changed since (their sha256 against the run's): mutation runs take
    tens of minutes, so the bench reads their results instead of running them."""
    sys.path.insert(0, str(REPO / "tools"))
    import mutate
    if MUTATION_RESULTS.exists():
        path, origin = MUTATION_RESULTS, "fresh (build/mutation/results.json)"
    elif MUTATION_RECORDED.exists():
        path, origin = MUTATION_RECORDED, "recorded (tests/mutation/baseline.json; no make mutate here)"
    else:
        return {"note": "no build/mutation/results.json nor a recorded run: run `make mutate`"}
    r = json.loads(path.read_text())
    dirs = r["directories"]
    figures: dict = {"source": origin}
    figures.update({f"{d}.score": v["score"] for d, v in dirs.items()})
    figures.update({f"{d}.score_non_equivalent": v.get("score_non_equivalent") for d, v in dirs.items()})
    figures.update({f"{d}.killed_of_valid": f"{v['killed']}/{v['killed'] + v['survived']}"
                    for d, v in dirs.items()})
    killed = sum(v["killed"] for v in dirs.values())
    non_equivalent = sum(v["killed"] + v["survived"] - v.get("survived_equivalent", 0) for v in dirs.values())
    if non_equivalent:
        figures["firmware.score_non_equivalent"] = round(killed / non_equivalent, 4)
        figures["firmware.killed_of_non_equivalent"] = f"{killed}/{non_equivalent}"
    if "host" in r and "score" in r["host"]:
        figures[f"{r['host']['file']}.score"] = r["host"]["score"]
    figures["sampling_per_file"] = r["sampling"]["per_file"]
    measured = r.get("measured")
    if measured:
        changed = mutate.changed_sources(measured)
        figures["measured_on_commit"] = measured["commit"]
        figures["measured_date"] = measured["date"]
        figures["firmware_changed_since"] = bool(changed)
        figures["changed_sources"] = " ".join(changed) if changed else "none"
    else:
        figures["measured_on_commit"] = "unknown (no 'measured' stamp in the run)"
        figures["firmware_changed_since"] = "unknown"
    if "rechecked_with_tests_of" in r:
        figures["rechecked_with_tests_of"] = r["rechecked_with_tests_of"]
    if path == MUTATION_RESULTS:
        figures["age_h"] = round((time.time() - path.stat().st_mtime) / 3600.0, 1)
    return figures


def display_bench(seconds: float = 660.0) -> dict:
    """In its own process, so that its CPU time is the display's alone."""
    with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
        out = Path(tmp) / "display.json"
        subprocess.run([sys.executable, "-m", "wheeltherm.display.bench", "--seconds", str(seconds),
                        "-o", str(out)], check=True, cwd=REPO, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def fuzz_bench(seconds: int = 10) -> dict:
    """libFuzzer executions per second of each harness (tests/fuzz), from its corpus."""
    names = ("app", "candump", "stdio")
    subprocess.run(["make", "-s"] + [f"build/fuzz/fuzz_{n}" for n in names], check=True, cwd=REPO)
    result: dict = {}
    for name in names:
        with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
            out = subprocess.run([str(REPO / "build" / "fuzz" / f"fuzz_{name}"), f"-max_total_time={seconds}",
                                  "-print_final_stats=1", f"-artifact_prefix={tmp}/", tmp,
                                  str(REPO / "tests" / "fuzz" / "corpus" / name)],
                                 capture_output=True, text=True, check=True).stderr
        result[f"{name}_execs_per_s"] = int(re.search(r"stat::average_exec_per_sec:\s+(\d+)", out).group(1))
        result[f"{name}_execs"] = int(re.search(r"stat::number_of_executed_units:\s+(\d+)", out).group(1))
    return result


def fidelity_bench(blind: bool) -> dict:
    with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
        out = Path(tmp) / "fidelity.json"
        cmd = [sys.executable, str(REPO / "tools" / "bench_fidelity.py"), "--blind", "-o", str(out)]
        subprocess.run(cmd + ([] if blind else ["--cases", "heldout"]), check=True, cwd=REPO)
        figures = json.loads(out.read_text())
    cases = figures.pop("cases")
    for r in cases:
        if r["kind"] == "heldout":
            figures[f"seed{r['seed']}_heldout"] = r["heldout"]
    figures["cases_detail"] = " ".join(
        f"seed{r['seed']}:{r['kind']}:{r['effect'] or '-'}->{','.join(r['named']) or 'none'}"
        f"({'right' if r['right'] else 'wrong'})" for r in cases if r["kind"] != "heldout")
    return figures


def _timed(cmd: list[str]) -> tuple[float, float, float, str]:
    """Wall s, CPU s (user + system, children included) and peak RSS MB of a command; its stderr."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read() if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}: {err[-500:]}")
    # ru_maxrss of the children is the largest of them, in kB
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, err


def million_rows_csv() -> Path:
    """1 M rows at 100 Hz: the bundled session repeated (a throughput figure, not a drive)."""
    from wheeltherm.session import Session, write_session

    if not MILLION_ROWS.exists():
        s = read_session(REPO / "data" / "sample_session.csv")
        n = 1_000_000
        reps = -(-n // len(s))
        chans = {k: np.tile(v, reps)[:n] for k, v in s.channels.items()}
        MILLION_ROWS.parent.mkdir(parents=True, exist_ok=True)
        write_session(MILLION_ROWS, Session(np.arange(n) * 0.01, chans))
    return MILLION_ROWS


def host_figures() -> dict:
    """Issue 10's host targets, each beside its figure."""
    wt = str(REPO / ".venv" / "bin" / "wheeltherm")
    out: dict = {"load_average_1min_before": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(dir=REPO / "build") as tmp:
        wall, cpu, rss, err = _timed([wt, "-v", "replay", str(REPO / "data" / "sample_session.csv"),
                                      "--out", str(Path(tmp) / "replay")])
        m = re.search(r"wheeltherm-ecu: ([\d.]+) s CPU", err)
        ecu_cpu = float(m.group(1)) if m else float("nan")
        out.update({
            "replay_sample_wall_s": round(wall, 2), "replay_sample_wall_s_target": 5.0,
            "replay_sample_cpu_s": round(cpu, 2),
            "replay_sample_peak_mb": round(rss, 1), "replay_sample_peak_mb_target": 300,
            "replay_firmware_cpu_s": round(ecu_cpu, 3),
            "replay_firmware_cpu_share": round(ecu_cpu / cpu, 3) if cpu > 0 else float("nan"),
        })
        csv = million_rows_csv()
        wall, cpu, rss, _ = _timed([wt, "csv2log", str(csv), str(Path(tmp) / "million.log")])
        out.update({
            "csv2log_1M_rows_wall_s": round(wall, 2), "csv2log_1M_rows_wall_s_target": 10.0,
            "csv2log_1M_rows_cpu_s": round(cpu, 2), "csv2log_1M_rows_peak_mb": round(rss, 1),
        })
    out["load_average_1min_after"] = os.getloadavg()[0]
    out["replay_met"] = out["replay_sample_wall_s"] <= 5.0 and out["replay_sample_peak_mb"] <= 300
    out["csv2log_met"] = out["csv2log_1M_rows_wall_s"] <= 10.0
    return out


def bus_load() -> dict:
    """The bus load of the DBC's cycle times (computed, not measured)."""
    from wheeltherm import busload
    from wheeltherm.logio import is_e2e, load_dbc
    db = load_dbc()
    out = busload.report(db)
    # what the ECU sent before its frames had their own cycle times: all nine every 10 ms tick
    every_tick = sum(100.0 * busload.worst_case_bits(m.length) for m in db.messages if is_e2e(m))
    for rate in busload.BIT_RATES:
        out[f"ecu_load_pct_{rate // 1000}k_all_at_10ms"] = round(100.0 * every_tick / rate, 2)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="wheeltherm benchmark")
    ap.add_argument("--session", type=Path, default=REPO / "data" / "sample_session.csv")
    ap.add_argument("--car", type=Path, default=REPO / "data" / "car.toml")
    ap.add_argument("--params", type=Path, default=REPO / "data" / "params.toml")
    ap.add_argument("--section", action="append", default=[], metavar="NAME=JSON",
                    help="merge a JSON file of figures measured elsewhere")
    ap.add_argument("--no-replay", action="store_true", help="skip the vcan replay figures")
    ap.add_argument("--no-blind", action="store_true",
                    help="fidelity: held-out RMSE only, not the blind cases (24 diagnoses, 2 at a time)")
    ap.add_argument("--display-seconds", type=float,
                    default=float(os.environ.get("WHEELTHERM_DISPLAY_SECONDS", 660.0)),
                    help="length of the display's 100 Hz run (memory after a warm-up; default 11 min, "
                         "or $WHEELTHERM_DISPLAY_SECONDS: 3600 for the hour that shows the memory flat)")
    ap.add_argument("-o", "--output", type=Path, default=REPO / "bench.json")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    results: dict = {"can_bus_load": bus_load(),
                     "host": host_figures(),
                     "core": core_cost(args.session),
                     "fixed_vs_double_1h": fixed_vs_double(args.car, args.params)}
    if not args.no_replay:
        results["replay_vcan"] = replay_bench()
    from wheeltherm.blanking import bench_blanking
    results["blanking_21x21_20laps"] = bench_blanking()
    results["diagnose_20min"] = diagnose_bench()
    results["cortex_m4"] = cortex_m4_bench()
    results["mutation"] = mutation_score()
    results["display_100hz"] = display_bench(args.display_seconds)
    results["fuzz"] = fuzz_bench()
    results["fidelity"] = fidelity_bench(not args.no_blind)
    for spec in args.section:
        name, _, path = spec.partition("=")
        results[name] = json.loads(Path(path).read_text())
    write_atomic(args.output, (json.dumps(results, indent=2) + "\n").encode(), overwrite=True)

    width = max(len(f"{s}.{k}") for s, d in results.items() for k in d)
    print(f"{'figure':<{width}}  {'value':>10}  target")
    for section, figures in results.items():
        for key, value in figures.items():
            if key.endswith("_target"):
                continue  # printed beside its figure
            target = figures.get(f"{key}_target")
            beside = f"  <= {target}" if target is not None else ""
            print(f"{section + '.' + key:<{width}}  {value!s:>10}{beside}")
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
