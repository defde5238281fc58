"""diagnose, firmware check: the fixed firmware built from the starting and the
new parameters, the session replayed through each on stdio, the held-out
RMSE of the decoded predictions (method: the package docstring, step 8)."""

from __future__ import annotations

import logging
import multiprocessing
import subprocess
import tempfile
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

from ..core import REPO
from ..logio import DecodeStats, load_dbc
from ..logio import log as logio_log
from ..metrics import compare
from ..replay import NoPredictions, RunResult, Source, no_overlap, predictions, run_stdio
from ..session import Session

# Worker state for the forked replays: set before the pool starts.
_WORK: dict[str, object] = {}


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
