#!/usr/bin/env python3
"""Time a full `wheeltherm diagnose` of a 20-minute session (issue 4: < 60 s on
the 2-core machine), print the figures and write them as JSON for
`tools/bench.py --section diagnose=FILE`.

The session (gen_session seed 21, road_conduction removed from the model) is
generated once into build/bench/.  Figures: wall time of the whole verb
(reading the CSV, calibration, search, report, and with --firmware the two
firmware builds and stdio replays), the diagnose part alone, and what it named.
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))

from wheeltherm import cli  # noqa: E402

log = logging.getLogger("bench_diagnose")
SESSION = REPO / "build" / "bench" / "diagnose_20min.csv"
TARGET_S = 60.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", type=Path, default=REPO / "build" / "bench" / "diagnose.json")
    ap.add_argument("--no-firmware", dest="firmware", action="store_false")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if not SESSION.exists():
        SESSION.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(REPO / "tools" / "gen_session.py"), "--duration", "1200",
                        "--seed", "21", "--out", str(SESSION)], check=True)
    with tempfile.TemporaryDirectory() as tmp:
        out_json = Path(tmp) / "d.json"
        verb = ["diagnose", str(SESSION), "--car", str(REPO / "data" / "car.toml"),
                "--params", str(REPO / "data" / "params.toml"), "--without", "road_conduction",
                "--report", str(Path(tmp) / "report"), "--json", str(out_json)]
        if not args.firmware:
            verb.append("--no-firmware")
        t0 = time.perf_counter()
        rc = cli.main(verb)
        wall = time.perf_counter() - t0
        if rc != 0:
            return rc
        res = json.loads(out_json.read_text())
    figures = {
        "session_s": 1200,
        "wall_s": round(wall, 2),
        "diagnose_s": res["seconds"]["diagnose"],
        "firmware": args.firmware,
        "target_s": TARGET_S,
        "met": wall < TARGET_S,
        "named": ",".join(res["named"]),
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(figures, indent=2) + "\n")
    for k, v in figures.items():
        print(f"diagnose.{k:<12} {v}")
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
