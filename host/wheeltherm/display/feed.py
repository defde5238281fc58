"""Where the display's frames come from: a live python-can bus, or a log.

BusFeed
    A thread reads the bus (``bus.recv``, not a Notifier: its listener
    exceptions are easy to lose) and hands every frame to the state with the
    time it arrived, and to the recorder.  When the bus fails (the interface
    goes down, the adapter is pulled) the state is told, the bus is closed and
    reopened once a second until it opens again.

ReplayFeed
    The frames of a log at the log's pace (``speed`` times faster).  A log that
    holds only the car's inputs runs through ``wheeltherm-ecu --stdio``
    underneath (:func:`firmware_frames`): the inputs go in, the ECU's outputs are
    read as they come, so a long log does not sit in memory as outputs.
    :meth:`ReplayFeed.feed_until` feeds without a clock (tests, screenshots).
"""

from __future__ import annotations

import heapq
import logging
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import can
from cantools.database.can import Database

from ..errors import WheelthermError
from ..logio import input_frames, is_e2e, read_log
from ..replay import ECU_PATH, candump_line, last_tick, load_source, to_us
from .state import DisplayState

log = logging.getLogger(__name__)

REOPEN_S = 1.0
RECV_S = 0.1
BATCH = 64  # frames taken under one lock


class Recorder:
    """Every frame to a log file in any python-can format (by suffix); never overwrites."""

    def __init__(self, path: Path) -> None:
        if path.exists():
            raise WheelthermError(path, None, "--record", "exists; choose another file")
        try:
            self._writer = can.Logger(str(path))
        except (ValueError, OSError, ImportError, NotImplementedError) as exc:
            # NotImplementedError: a format whose optional package is missing (.mf4: asammdf)
            raise WheelthermError(path, None, "--record", str(exc)) from None
        self.path = path
        self.frames = 0
        self._lock = threading.Lock()

    def __call__(self, frame: can.Message) -> None:
        with self._lock:
            self._writer.on_message_received(frame)
            self.frames += 1

    def close(self) -> None:
        with self._lock:
            self._writer.stop()


class BusFeed:
    def __init__(self, state: DisplayState, open_bus: Callable[[], can.BusABC], describe: str,
                 clock: Callable[[], float] = time.time, recorder: Recorder | None = None,
                 bus: can.BusABC | None = None) -> None:
        """``bus``: already opened (the CLI opens it first, to fail before the UI starts)."""
        self.state = state
        self.open_bus = open_bus
        self.describe = describe
        self.clock = clock
        self.recorder = recorder
        self.bus = bus
        self.reopened = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="display-bus", daemon=True)
        state.set_link(True, f"bus {describe}", clock())

    def now(self) -> float:
        return self.clock()

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None
        if self.recorder is not None:
            self.recorder.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            if self.bus is None and not self._reopen():
                continue
            try:
                self._read()
            except (can.CanError, OSError, ValueError) as exc:
                log.warning("bus %s: %s", self.describe, exc)
                self.state.set_link(False, f"{self.describe}: {exc}; reconnecting", self.clock())
                self._close()

    def _read(self) -> None:
        assert self.bus is not None
        batch: list[tuple[can.Message, float]] = []
        while not self._stop.is_set():
            msg = self.bus.recv(RECV_S if not batch else 0.0)
            if msg is not None:
                batch.append((msg, self.clock()))
                if self.recorder is not None:
                    self.recorder(msg)
            if batch and (msg is None or len(batch) >= BATCH):
                self.state.ingest_many(batch)
                batch = []

    def _close(self) -> None:
        if self.bus is not None:
            try:
                self.bus.shutdown()
            except (can.CanError, OSError):
                pass
            self.bus = None

    def _reopen(self) -> bool:
        if self._stop.wait(REOPEN_S):
            return False
        try:
            self.bus = self.open_bus()
        except (can.CanError, OSError, ValueError) as exc:
            self.state.set_link(False, f"{self.describe}: {exc}; reconnecting", self.clock())
            return False
        self.reopened += 1
        self.state.set_link(True, f"bus {self.describe} (reconnected {self.reopened}x)", self.clock())
        return True


# --- replay -------------------------------------------------------------------------


def firmware_frames(inputs: list[can.Message], t0_us: int, ecu: Path = ECU_PATH,
                    status: list[str] | None = None) -> Iterator[can.Message]:
    """The inputs interleaved with the outputs of ``wheeltherm-ecu --stdio``, as the
    ECU saw them: tick k's outputs (stamped with tick k's time), then the inputs
    due before tick k + 1.  Reads the ECU's output as it is consumed.  Why the
    ECU stopped, if it did, is appended to ``status``."""
    if not ecu.is_file():
        raise WheelthermError(ecu, None, None, "firmware binary missing (run `make build`)")
    proc = subprocess.Popen([str(ecu), "--stdio"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, bufsize=1 << 16)
    assert proc.stdin and proc.stdout and proc.stderr

    def feed() -> None:
        assert proc.stdin
        try:
            for f in inputs:
                proc.stdin.write(candump_line(f))
            proc.stdin.close()
        except (BrokenPipeError, ValueError):
            pass

    writer = threading.Thread(target=feed, name="display-ecu-stdin", daemon=True)
    writer.start()
    outputs = ((last_tick(to_us(m.timestamp), t0_us), 0, i, m)
               for i, m in enumerate(can.CanutilsLogReader(proc.stdout)))
    ins = ((last_tick(to_us(f.timestamp), t0_us), 1, i, f) for i, f in enumerate(inputs))
    try:
        for *_, m in heapq.merge(outputs, ins, key=lambda x: x[:3]):
            yield m
    finally:
        if proc.poll() is None:
            proc.kill()
        rc = proc.wait()
        err = proc.stderr.read().strip()
        if rc not in (0, -9) and status is not None:
            status.append(f"wheeltherm-ecu --stdio exited with status {rc}: {err.splitlines()[-1] if err else ''}")


class ReplayFeed:
    """A log's frames at its own pace; now() is log time."""

    def __init__(self, state: DisplayState, path: Path, dbc: Database, speed: float = 1.0,
                 ecu: Path = ECU_PATH, recorder: Recorder | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.state = state
        self.path = path
        self.speed = speed
        self.recorder = recorder
        self.clock = clock
        self.ecu_status: list[str] = []
        self.frames, self.t_start, self.with_firmware = self._open(path, dbc, ecu)
        self._log_now = self.t_start
        self._wall0: float | None = None
        self._pending: can.Message | None = None
        self._done = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="display-replay", daemon=True)
        state.set_link(True, self.describe, self.t_start)

    def _open(self, path: Path, dbc: Database, ecu: Path) -> tuple[Iterator[can.Message], float, bool]:
        if path.suffix.lower() != ".csv":
            frames = sorted(read_log(path, dbc, require_inputs=False).frames, key=lambda f: f.timestamp)
            output_ids = {m.frame_id for m in dbc.messages if is_e2e(m)}
            if any(f.arbitration_id in output_ids for f in frames):
                return iter(frames), frames[0].timestamp, False
            if not input_frames(frames, dbc):
                raise WheelthermError(path, None, None, "neither input nor output frames of the DBC")
        src = load_source(path, dbc)
        return firmware_frames(src.inputs, src.t0_us, ecu, self.ecu_status), src.t0_us / 1e6, True

    @property
    def describe(self) -> str:
        how = " through wheeltherm-ecu --stdio" if self.with_firmware else ""
        return f"replay {self.path}{how} x{self.speed:g}"

    def now(self) -> float:
        """Log time: where the wall clock is in the log (or where feed_until left it)."""
        if self._wall0 is None:
            return self._log_now
        return self.t_start + (self.clock() - self._wall0) * self.speed

    @property
    def done(self) -> bool:
        return self._done

    def feed_until(self, t_log: float) -> int:
        """Every frame stamped at or before t_log, with no clock; returns how many."""
        batch: list[tuple[can.Message, float]] = []
        n = 0
        while True:
            m = self._pending if self._pending is not None else next(self.frames, None)
            self._pending = None
            if m is None:
                self._done = True
                break
            if m.timestamp > t_log:
                self._pending = m
                break
            batch.append((m, m.timestamp))
            if self.recorder is not None:
                self.recorder(m)
            if len(batch) >= BATCH:
                self.state.ingest_many(batch)
                n += len(batch)
                batch = []
        self.state.ingest_many(batch)
        self._log_now = max(self._log_now, t_log)
        return n + len(batch)

    def start(self) -> None:
        self._wall0 = self.clock() - (self._log_now - self.t_start) / self.speed
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        close = getattr(self.frames, "close", None)
        if close is not None:
            close()
        if self.recorder is not None:
            self.recorder.close()

    def _run(self) -> None:
        while not self._stop.is_set() and not self._done:
            self.feed_until(self.now())
            self._stop.wait(0.01)
        if self._done and not self._stop.is_set():
            why = "; ".join(self.ecu_status)
            self.state.set_link(True, f"{self.describe}: end of log{' - ' + why if why else ''}", self.now())
