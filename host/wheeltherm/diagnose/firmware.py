"""diagnose, firmware check: the fixed firmware built from the starting and the
new parameters, the session replayed through each on stdio, the held-out
RMSE of the decoded predictions (method: the package docstring, step 8).

The check runs beside the search (``FirmwareCheck``): a worker process forked
before the search starts encodes the session's input frames once, builds the
firmware from the starting parameters and replays the session through it
while the search runs; when the new parameters are written, it builds from
them and replays again while the report is drawn.  Each build directory
starts from copies of the main build's generated CAN code and reference
library (modification times kept, so make still rebuilds them if they are out
of date): make then generates the parameter table and compiles the ECU, and
the second build compiles nothing when its table is the first one's.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

from ..core import REPO, library_path
from ..logio import DecodeStats, load_dbc
from ..logio import log as logio_log
from ..metrics import compare
from ..replay import NoPredictions, RunResult, Source, no_overlap, predictions, run_stdio
from ..session import Session

log = logging.getLogger(__name__)

ECU = Path("bin") / "wheeltherm-ecu"
TABLE = Path("gen") / "wt_params_table.c"
# What every build shares: generated from the DBC, and the library paramgen runs.
SHARED = (Path("gen") / "wheeltherm_can.c", Path("gen") / "wheeltherm_can.h", Path("gen") / "wt_can_scale.h")

# State of the forked worker: set before the pool forks it, then its own.
_WORK: dict[str, Any] = {}


def _make(build_dir: Path, car: Path, params: Path, target: Path) -> None:
    cmd = ["make", "-s", "-C", str(REPO), f"BUILD={build_dir}", f"CAR={car.resolve()}",
           f"PARAMS={params.resolve()}", str(build_dir / target)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"firmware build failed: {' '.join(cmd)}\n{proc.stderr[-2000:]}")


def seed_build_dir(build_dir: Path) -> None:
    """Copies (with their modification times) of what does not depend on the
    parameters, from the main build, where it has them."""
    pairs = [(REPO / "build" / rel, build_dir / rel) for rel in SHARED]
    pairs.append((library_path("ref"), build_dir / "lib" / "libwheeltherm_ref.so"))
    for src, dst in pairs:
        if src.is_file() and not dst.exists():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)


def build_firmware(build_dir: Path, car: Path, params: Path, same_as: Path | None = None) -> Path:
    """The ECU binary built with make into ``build_dir``.  With ``same_as`` (an
    earlier build directory): that build's binary if the parameter table comes
    out byte for byte the same."""
    seed_build_dir(build_dir)
    if same_as is not None:
        _make(build_dir, car, params, TABLE)
        if (build_dir / TABLE).read_bytes() == (same_as / TABLE).read_bytes():
            log.info("firmware: the new parameters compile to the starting table: one build")
            return same_as / ECU
    _make(build_dir, car, params, ECU)
    return build_dir / ECU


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


class _NotATerminal:
    """The worker's stderr: its replay progress bars stay off the terminal the
    search's bars are on (tqdm draws none when stderr is not a terminal)."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def isatty(self) -> bool:
        return False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _worker_init() -> None:
    sys.stderr = _NotATerminal(sys.stderr)  # type: ignore[assignment]


def _cpu_s() -> float:
    """This process's CPU time and that of its children waited for (make, the ECU)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _timed(fn: Any, *args: Any) -> tuple[Any, dict[str, float]]:
    w0, c0 = time.perf_counter(), _cpu_s()
    value = fn(*args)
    return value, {"wall_s": round(time.perf_counter() - w0, 2), "cpu_s": round(_cpu_s() - c0, 2)}


def _before() -> tuple[dict[str, float], dict[str, float]]:
    """In the worker: encode the frames while make builds from the starting
    parameters, then replay."""
    w = _WORK

    def work() -> dict[str, float]:
        with ThreadPoolExecutor(max_workers=1) as pool:
            build = pool.submit(build_firmware, w["dir"] / "before", w["car"], w["start_params"])
            src = Source.from_session(w["session"], w["session_path"], load_dbc())
            ecu = build.result()
        w["src"] = src
        # t_from is session time; the replay's time starts at the first input frame.
        w["t_from_replay"] = w["t_from"] - src.t0_us / 1e6
        return firmware_rmse(src, ecu, w["t_from_replay"])

    return _timed(work)


def _after(new_params: Path) -> tuple[dict[str, float], dict[str, float]]:
    w = _WORK

    def work() -> dict[str, float]:
        ecu = build_firmware(w["dir"] / "after", w["car"], new_params, same_as=w["dir"] / "before")
        return firmware_rmse(w["src"], ecu, w["t_from_replay"])

    return _timed(work)


class FirmwareCheck:
    """Step 8 beside the rest: :meth:`start` before the search, :meth:`after`
    once the new parameters are written, :meth:`result` (or :attr:`rmse`, a
    mapping that waits on first use) for ``{"before": {channel: RMSE},
    "after": ...}``; :attr:`seconds` the worker's wall and CPU per part."""

    def __init__(self, session: Session, session_path: Path, car: Path, start_params_toml: str,
                 t_from: float) -> None:
        self._tmp = Path(tempfile.mkdtemp(prefix="wt-diagnose-"))
        start_params = self._tmp / "start_params.toml"
        start_params.write_text(start_params_toml)
        self._work = {"session": session, "session_path": session_path, "car": car,
                      "start_params": start_params, "t_from": t_from, "dir": self._tmp}
        self._pool: ProcessPoolExecutor | None = None
        self._before: Future | None = None
        self._after: Future | None = None
        self.seconds: dict[str, dict[str, float]] = {}
        self.rmse = _Pending(self)

    def start(self) -> "FirmwareCheck":
        """Fork the worker (call while this process has no other threads) and start."""
        _WORK.clear()
        _WORK.update(self._work)
        try:
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"),
                                             initializer=_worker_init)
            self._before = self._pool.submit(_before)  # forks the worker, which keeps _WORK
        finally:
            _WORK.clear()
        return self

    def after(self, new_params: Path) -> None:
        assert self._pool is not None, "start() first"
        self._after = self._pool.submit(_after, new_params)

    def result(self) -> dict[str, dict[str, float]]:
        assert self._before is not None and self._after is not None
        before, self.seconds["before"] = self._before.result()
        after, self.seconds["after"] = self._after.result()
        return {"before": before, "after": after}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> "FirmwareCheck":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _Pending(Mapping[str, dict[str, float]]):
    """The check's result, waited for when first read: the report draws its
    plots before it reads the firmware's RMSE, while the worker still replays."""

    def __init__(self, check: FirmwareCheck) -> None:
        self._check = check
        self._value: dict[str, dict[str, float]] | None = None

    def _get(self) -> dict[str, dict[str, float]]:
        if self._value is None:
            self._value = self._check.result()
        return self._value

    def __getitem__(self, key: str) -> dict[str, float]:
        return self._get()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())


def run_firmware(session: Session, session_path: Path, car: Path, start_params: Path,
                 new_params: Path, t_from: float) -> dict[str, dict[str, float]]:
    """Both builds and replays in one call (``FirmwareCheck`` without the overlap)."""
    with FirmwareCheck(session, session_path, car, start_params.read_text(), t_from) as check:
        check.after(new_params)
        return check.result()
