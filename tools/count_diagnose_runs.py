#!/usr/bin/env python3
"""Count the model runs of one `wheeltherm diagnose` by purpose (issue 10 item 2).

Runs the verb on the bench session of ``tools/bench_diagnose.py`` (or SESSION)
with ``--jobs 1 --no-firmware`` (every model run in this process, so each can
be attributed), and prints per purpose -- the innermost fitting step that asked
for the run (a trf step ``fun``, a Jacobian ``_jacobian``, a screen's fresh
column ``column``, a screen's own step ``extend``, a whole-session
``evaluate``) and the search stage it ran for (``base`` calibration, a
candidate's screen ``_try_candidate``, its proper fit ``_fit_candidate``,
``_adopted_fit``, the report) -- how many runs the core made, how many of them
ran one axle's corners only, their ticks and their CPU (this thread's clock),
and how many run requests the run cache answered.  The decisions and outputs
are those of ``--jobs 2`` (the same doubles); only the CPU per run differs
with the machine's load.  A tool to measure a change to the search with, not a
benchmark: the labels come from the caller's frames.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))

from wheeltherm import calibrate, cli, core  # noqa: E402

STEPS = ("fun", "_jacobian", "jacobian_at", "column", "extend", "evaluate", "residuals_of")
STAGES = ("_adopted_fit", "_fit_candidate", "_try_candidate", "write_report", "_baseline_residuals",
          "normalise_by")


def _purpose() -> str:
    names = []
    frame = sys._getframe(2)
    while frame is not None:
        names.append(frame.f_code.co_name)
        frame = frame.f_back
    step = next((n for n in names if n in STEPS), "?")
    stage = [n for n in names if n in STAGES]
    return f"{stage[-1] if stage else 'base'}:{step}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("session", type=Path, nargs="?", default=REPO / "build" / "bench" / "diagnose_20min.csv")
    ap.add_argument("--without", default="road_conduction")
    args = ap.parse_args(argv)
    if not args.session.exists():
        print(f"{args.session}: not found (tools/bench_diagnose.py generates it)", file=sys.stderr)
        return 2
    # purpose -> [runs, of them one axle's corners, ticks, cpu s]; requests, cache hits
    runs: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0, 0, 0.0])
    requests: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])

    plain_run = calibrate.Problem.run

    def run(self: calibrate.Problem, phys, upto=None):  # type: ignore[no-untyped-def]
        try:
            compiled = bytes(core.Model(phys, "ref").compiled)
            hit = (compiled, upto) in self._runs or (compiled, None) in self._runs
        except Exception:  # noqa: BLE001 - not compiled: run() answers None
            hit = False
        r = requests[_purpose()]
        r[0] += 1
        r[1] += hit
        return plain_run(self, phys, upto)

    recorded = core.CoreLibrary.run_recorded

    def run_recorded(self, params, recording, every=1, upto=None, *more):  # type: ignore[no-untyped-def]
        t = time.thread_time()
        out = recorded(self, params, recording, every, upto, *more)
        s = runs[_purpose()]
        s[0] += 1
        s[1] += bool(more)
        s[2] += recording.n_ticks if upto is None else upto
        s[3] += time.thread_time() - t
        return out

    app_run = core.Model.run_raw

    def run_raw(self, raw, every=1, frames=True):  # type: ignore[no-untyped-def]
        t = time.thread_time()
        out = app_run(self, raw, every, frames)
        s = runs[_purpose() + " (app)"]
        s[0] += 1
        s[2] += len(raw)
        s[3] += time.thread_time() - t
        return out

    calibrate.Problem.run = run  # type: ignore[method-assign]
    core.CoreLibrary.run_recorded = run_recorded  # type: ignore[method-assign]
    core.Model.run_raw = run_raw  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.process_time()
        with contextlib.redirect_stdout(io.StringIO()):  # the verb's summary: not what is counted
            rc = cli.main(["diagnose", str(args.session), "--car", str(REPO / "data" / "car.toml"),
                           "--params", str(REPO / "data" / "params.toml"), "--without", args.without,
                           "--report", str(Path(tmp) / "report"), "--json", str(Path(tmp) / "d.json"),
                           "--jobs", "1", "--no-firmware"])
        cpu = time.process_time() - t0
    if rc != 0:
        return rc
    width = max(len(k) for k in runs)
    print(f"{'purpose':<{width}}  {'runs':>5}  {'axle':>5}  {'Mticks':>7}  {'CPU s':>6}")
    for k, (n, axle, ticks, t) in sorted(runs.items(), key=lambda kv: -kv[1][3]):
        print(f"{k:<{width}}  {n:>5}  {axle:>5}  {ticks / 1e6:>7.2f}  {t:>6.2f}")
    tot = [sum(v[i] for v in runs.values()) for i in range(4)]
    print(f"{'all':<{width}}  {tot[0]:>5}  {tot[1]:>5}  {tot[2] / 1e6:>7.2f}  {tot[3]:>6.2f}"
          f"   (the verb: {cpu:.1f} s CPU)")
    n_req, n_hit = (sum(v[i] for v in requests.values()) for i in range(2))
    print(f"run requests {n_req}, answered by the run cache {n_hit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
