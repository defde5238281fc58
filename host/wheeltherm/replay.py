"""Verb ``replay``: play a log through the firmware, record, compare, report.

Sources
    A CAN log (``.log`` candump, ``.asc``, ``.blf``, ``.trc``, read by
    :func:`wheeltherm.logio.read_log`) or a session CSV (encoded through the
    DBC by :func:`wheeltherm.logio.session_to_frames`). Only the frames of
    input messages go to the firmware: the log's own prediction frames would
    collide with the ones under test, and the validation sensors (IR liner,
    disc thermocouple) are compared, not fed. The measured channels come from
    the whole log.

Back ends
    stdio  ``wheeltherm-ecu --stdio`` with pipes: no bus, any machine.
    bus    ``--can IF`` starts ``wheeltherm-ecu --can IF`` on SocketCAN;
           ``--interface I --channel C`` talks to an ECU already on any
           python-can bus. Real time: python-can's MessageSync plays the
           original timing against the ECU's own 100 Hz timer. ``--fast``: the
           ECU runs with ``--sync``; the frames due before tick k (the tick
           rule of docs/ARCHITECTURE.md) are sent, then a Sync, then the tick's
           Status frame is awaited before going on. Paced by the ECU's outputs
           no frame is dropped, and the outputs equal those of stdio frame for
           frame.

Timestamps are handled as integer microseconds, as the firmware parses them,
so that both back ends put every frame before the same tick.

Checks: every output frame's CRC and alive counter; predictions against the
measured channels (RMSE, max error, bias); with ``--expect`` against golden
predictions within ``--tol``. Exit status: 0 all good, 1 a check failed or the
firmware stopped, 2 bad input (from the CLI), after writing what was replayed.
"""

from __future__ import annotations

import argparse
import io
import logging
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np
from cantools.database.can import Database
from tqdm import tqdm

from .errors import WheelthermError
from .logio import DBC_NAME, DecodeStats, check_log_suffix, frames_to_session, input_frames, is_e2e
from .logio import load_dbc, read_log, session_to_frames, write_log
from .metrics import ErrorRow, compare, format_table
from .plots import plot_corners
from .session import CHANNELS, CORNERS, Kind, Session, check_new, hold, read_session
from .session import write_session

log = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
ECU_PATH = ROOT / "build" / "bin" / "wheeltherm-ecu"

TICK_US = 10_000
SYNC_ID = 0x080
EXIT_OK, EXIT_FAIL = 0, 1
# Under TCG emulation a tick can take far longer than on hardware.
TICK_TIMEOUT_S = 5.0
RT_TAIL_S = 0.1  # real time: how long to listen after the last frame
RCVBUF_BYTES = 8 << 20

PRED_PREFIXES: tuple[str, ...] = tuple(
    dict.fromkeys(n[:-2] for n, c in CHANNELS.items() if c.kind is Kind.PREDICTION)
)


class FirmwareStopped(Exception):
    """The ECU process ended, or went silent, before the replay was done."""


class NoPredictions(Exception):
    """No prediction could be decoded from the ECU's output frames."""


@dataclass(frozen=True)
class BusIds:
    status: int
    outputs: frozenset[int]  # every frame the ECU sends

    @classmethod
    def of(cls, dbc: Database) -> BusIds:
        return cls(dbc.get_message_by_name("Status").frame_id,
                   frozenset(m.frame_id for m in dbc.messages if is_e2e(m)))


# --- the source -------------------------------------------------------------------


@dataclass
class Source:
    path: Path
    inputs: list[can.Message]  # sorted by time, only input messages of the DBC
    measured: Session | None  # session time = time since the first input frame, as predictions()
    t0_us: int  # frame time of the first input frame
    broken: WheelthermError | None = None  # the log broke here; inputs hold what came before

    @classmethod
    def from_session(cls, session: Session, path: Path, dbc: Database) -> Source:
        """The session's input frames (frame time = session time) and the session
        itself as the measurement, moved to start where the first input frame is."""
        inputs = input_frames(session_to_frames(session, dbc, predictions=False), dbc)
        if not inputs:
            raise WheelthermError(path, None, None, f"no input frames for {DBC_NAME}")
        t0_us = to_us(inputs[0].timestamp)
        measured = Session(session.time - t0_us / 1e6, session.channels, source=session.source)
        return cls(path, inputs, measured, t0_us)


def to_us(ts: float) -> int:
    return int(round(ts * 1e6))


def last_tick(t_us: int, t0_us: int) -> int:
    """The last tick run at or before t: tick k runs at t0 + 10 ms * k, a frame
    at t goes before tick last_tick(t) + 1, and an output stamped at tick k's
    time belongs to tick k."""
    return (t_us - t0_us) // TICK_US


def _read_prefix(path: Path, err: WheelthermError, dbc: Database) -> list[can.Message]:
    """The frames of a text log before the line ``err`` names (read_log fails as a whole)."""
    assert err.line is not None
    with open(path, encoding="utf-8", errors="replace") as fh:
        head = [line for _, line in zip(range(err.line - 1), fh)]
    fd, tmp = tempfile.mkstemp(suffix=path.suffix)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.writelines(head)
        return read_log(tmp, dbc, require_inputs=False).frames
    except WheelthermError:
        return []
    finally:
        os.unlink(tmp)


def load_source(path: Path, dbc: Database, *, allow_partial: bool = False) -> Source:
    broken: WheelthermError | None = None
    if path.suffix.lower() == ".csv":
        return Source.from_session(read_session(path), path, dbc)
    try:
        result = read_log(path, dbc)
        frames = result.frames
        if result.partial and not allow_partial:
            broken = WheelthermError(path, None, None, f"{result.partial_reason} "
                                     "(--allow-partial accepts what was read)")
    except WheelthermError as exc:
        if exc.line is None:
            raise
        frames = _read_prefix(path, exc, dbc)
        broken = exc
    frames = sorted(frames, key=lambda f: f.timestamp)
    inputs = input_frames(frames, dbc)
    if not inputs:
        if broken is not None:
            raise broken
        raise WheelthermError(path, None, None, f"no input frames for {DBC_NAME}")
    t0 = inputs[0].timestamp
    measured: Session | None
    try:
        measured = frames_to_session(frames, dbc, source=str(path), t0=t0, require_inputs=False)
    except WheelthermError as exc:
        log.warning("%s: no measured channels to compare with (%s)", path, exc.message)
        measured = None
    return Source(path, inputs, measured, to_us(t0), broken)


# --- results ------------------------------------------------------------------------


@dataclass
class Output:
    tick: int  # -1 where the ECU's own timer ran it (real time)
    frame: can.Message


@dataclass
class Timing:
    periods_s: list[float] = field(default_factory=list)  # between Status frames
    latencies_s: list[float] = field(default_factory=list)  # input frame -> next output

    def summary(self) -> dict[str, float]:
        p = np.asarray(self.periods_s)
        lat = np.asarray(self.latencies_s)
        jit = np.abs(p - TICK_US / 1e6) if p.size else p
        nan = math.nan
        return {
            "period_mean_ms": float(p.mean() * 1e3) if p.size else nan,
            "jitter_mean_ms": float(jit.mean() * 1e3) if p.size else nan,
            "jitter_max_ms": float(jit.max() * 1e3) if p.size else nan,
            "latency_mean_ms": float(lat.mean() * 1e3) if lat.size else nan,
            "latency_max_ms": float(lat.max() * 1e3) if lat.size else nan,
        }


@dataclass
class RunResult:
    outputs: list[Output]
    record: list[can.Message]  # every frame of the bus (stdio: inputs and outputs), in order
    sent: int  # input frames handed to the ECU
    ticks: int
    wall_s: float
    stopped: str | None = None  # why the firmware stopped early
    timing: Timing | None = None
    t0_bus: float | None = None  # bus time of the first input (real time)


def _progress(total: int, desc: str) -> tqdm:  # type: ignore[type-arg]
    # disable=None: no bar when stderr is not a terminal (CI logs, tests).
    return tqdm(total=total, desc=desc, unit="frame", disable=None, leave=False)


# --- stdio back end -------------------------------------------------------------


def candump_line(frame: can.Message) -> str:
    t = to_us(frame.timestamp)
    return f"({t // 1_000_000}.{t % 1_000_000:06d}) wt0 {frame.arbitration_id:03X}#{frame.data.hex().upper()}\n"


def _line_tick(line: str, t0_us: int) -> int | None:
    """Tick of a candump -L output line, read off its timestamp text."""
    close = line.find(")")
    if not line.startswith("(") or close < 0:
        return None
    sec, _, usec = line[1:close].partition(".")
    return last_tick(int(sec) * 1_000_000 + int(usec), t0_us)


def run_stdio(src: Source, ecu: Path = ECU_PATH, every: int = 1) -> RunResult:
    """The firmware on its stdio back end over the input frames.  With
    every > 1 only every ``every``-th tick's output frames are parsed (picked
    by their timestamp text: parsing a million lines is most of the time of a
    long replay), and the record holds only those."""
    if not ecu.is_file():
        raise WheelthermError(ecu, None, None, "firmware binary missing (run `make build`)")
    proc = subprocess.Popen(
        [str(ecu), "--stdio"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, bufsize=1 << 16,
    )
    assert proc.stdin and proc.stdout and proc.stderr
    bar = _progress(len(src.inputs), "replay stdio")
    written = [0]
    stderr_text: list[str] = []

    def feed() -> None:
        assert proc.stdin
        try:
            for f in src.inputs:
                proc.stdin.write(candump_line(f))
                written[0] += 1
                bar.update()
            proc.stdin.close()
        except (BrokenPipeError, ValueError):
            pass  # the ECU went away; reported from its exit status

    def drain_stderr() -> None:
        assert proc.stderr
        stderr_text.append(proc.stderr.read())

    start = time.perf_counter()
    threads = [threading.Thread(target=feed, daemon=True), threading.Thread(target=drain_stderr, daemon=True)]
    for t in threads:
        t.start()
    outputs: list[Output] = []
    lines: Iterable[str] = proc.stdout
    if every > 1:
        lines = io.StringIO("".join(line for line in proc.stdout
                                    if (k := _line_tick(line, src.t0_us)) is not None and k % every == 0))
    for msg in can.CanutilsLogReader(lines):
        outputs.append(Output(last_tick(to_us(msg.timestamp), src.t0_us), msg))
    rc = proc.wait()
    for t in threads:
        t.join()
    bar.close()
    wall = time.perf_counter() - start
    stopped = None
    err = "".join(stderr_text).strip()
    if rc != 0 or written[0] < len(src.inputs):
        stopped = f"wheeltherm-ecu --stdio {_exit_text(rc)} after {written[0]} of {len(src.inputs)} frames"
        if err:
            stopped += f": {err.splitlines()[-1]}"
    elif err:
        log.warning("wheeltherm-ecu: %s", err)
    # The stdio record interleaves as the ECU saw it: tick k's outputs, then the frames due before k+1.
    keyed = [((last_tick(to_us(f.timestamp), src.t0_us), 1, i), f) for i, f in enumerate(src.inputs[: written[0]])]
    keyed += [((o.tick, 0, i), o.frame) for i, o in enumerate(outputs)]
    record = [f for _, f in sorted(keyed, key=lambda x: x[0])]
    ticks = len({o.tick for o in outputs})
    return RunResult(outputs, record, written[0], ticks, wall, stopped)


def _exit_text(rc: int | None) -> str:
    if rc is None:
        return "still running"
    if rc < 0:
        return f"killed by signal {-rc}"
    return f"exited with status {rc}"


# --- bus back end -----------------------------------------------------------------


def _receivers(ifname: str) -> int | None:
    """CAN_RAW receivers on ifname (from procfs), to see when the ECU has bound."""
    try:
        text = Path("/proc/net/can/rcvlist_all").read_text()
    except OSError:
        return None
    return sum(1 for line in text.splitlines() if line.split()[:1] == [ifname])


class Ecu:
    """wheeltherm-ecu on a SocketCAN interface, as a child process."""

    def __init__(self, ifname: str, sync: bool, ecu: Path = ECU_PATH) -> None:
        if not ecu.is_file():
            raise WheelthermError(ecu, None, None, "firmware binary missing (run `make build`)")
        before = _receivers(ifname)
        self.proc = subprocess.Popen(
            [str(ecu), "--can", ifname] + (["--sync"] if sync else []),
            stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )
        self._wait_bound(ifname, before)

    def _wait_bound(self, ifname: str, before: int | None) -> None:
        deadline = time.monotonic() + TICK_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise FirmwareStopped(f"wheeltherm-ecu --can {ifname} {_exit_text(self.proc.returncode)} "
                                      f"at start: {self.stderr()}")
            now = _receivers(ifname)
            if before is not None and now is not None and now > before:
                return
            if before is None and now is None:
                # No procfs view of CAN sockets: give it the time a slow start takes.
                time.sleep(0.5)
                return
            time.sleep(0.01)
        raise FirmwareStopped(f"wheeltherm-ecu did not open {ifname} within {TICK_TIMEOUT_S:g} s")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stderr(self) -> str:
        if self.proc.poll() is None or self.proc.stderr is None:
            return ""
        return self.proc.stderr.read().strip()

    def stop(self) -> str | None:
        """Stop it; None if it ran to the end and exits cleanly, else what happened."""
        if self.proc.poll() is not None:
            return f"wheeltherm-ecu {_exit_text(self.proc.returncode)} during the replay: {self.stderr()}".rstrip(": ")
        self.proc.terminate()
        try:
            rc = self.proc.wait(timeout=TICK_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        err = self.stderr()
        if err:
            log.warning("wheeltherm-ecu: %s", err)
        return None if rc == 0 else f"wheeltherm-ecu {_exit_text(rc)} on SIGTERM: {err}".rstrip(": ")


def _bus_frames(bus: can.BusABC, deadline: float) -> Iterator[can.Message]:
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        msg = bus.recv(min(left, 0.1))
        if msg is not None and not msg.is_error_frame:
            yield msg


def _wire(f: can.Message) -> can.Message:
    return can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False,
                       timestamp=f.timestamp)


def _deep_receive_queue(bus: can.BusABC) -> None:
    """A listener that falls behind (slow host, emulated CPU) must not lose frames."""
    sock = getattr(bus, "socket", None)
    if sock is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)


def run_bus_fast(src: Source, bus: can.BusABC, ecu: Ecu | None, ids: BusIds) -> RunResult:
    by_tick: dict[int, list[can.Message]] = {}
    for f in src.inputs:
        by_tick.setdefault(last_tick(to_us(f.timestamp), src.t0_us) + 1, []).append(f)
    end = last_tick(to_us(src.inputs[-1].timestamp), src.t0_us)
    record: list[can.Message] = []
    outputs: list[Output] = []
    sent = 0
    stopped: str | None = None
    sync = can.Message(arbitration_id=SYNC_ID, data=b"", is_extended_id=False)
    bar = _progress(len(src.inputs), "replay --fast")
    start = time.perf_counter()
    k = 0
    for k in range(end + 2):
        for f in by_tick.get(k, ()):
            bus.send(_wire(f))
            sent += 1
        bar.update(len(by_tick.get(k, ())))
        if k > end:
            break  # the frames after the last tick: applied, as stdio does, but no tick follows
        bus.send(sync)
        got_status = False
        for msg in _bus_frames(bus, time.monotonic() + TICK_TIMEOUT_S):
            record.append(msg)
            if msg.arbitration_id in ids.outputs:
                outputs.append(Output(k, msg))
            if msg.arbitration_id == ids.status:
                got_status = True
                break
        if not got_status:
            if ecu is not None and not ecu.alive():
                stopped = ecu.stop()
            else:
                stopped = f"no Status frame for tick {k} within {TICK_TIMEOUT_S:g} s"
            break
    bar.close()
    wall = time.perf_counter() - start
    # Collect the echo of the last frames sent.
    record.extend(_bus_frames(bus, time.monotonic() + 0.05))
    if ecu is not None and stopped is None:
        stopped = ecu.stop()
    ticks = len({o.tick for o in outputs})
    return RunResult(outputs, record, sent, ticks, wall, stopped)


def run_bus_realtime(src: Source, bus: can.BusABC, ecu: Ecu | None, ids: BusIds) -> RunResult:
    _deep_receive_queue(bus)
    record: list[can.Message] = []
    done = threading.Event()
    failure: list[BaseException] = []

    def listen() -> None:
        try:
            while True:
                # After done, empty what the socket still holds, then stop.
                msg = bus.recv(0.0 if done.is_set() else 0.05)
                if msg is None and done.is_set():
                    return
                if msg is not None and not msg.is_error_frame:
                    record.append(msg)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            failure.append(exc)

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()
    # The ECU runs on its own timer: wait for its first Status, so that it sees every frame.
    deadline = time.monotonic() + TICK_TIMEOUT_S
    while not any(m.arbitration_id == ids.status for m in list(record)):
        if time.monotonic() > deadline or (ecu is not None and not ecu.alive()):
            done.set()
            listener.join()
            why = ecu.stop() if ecu is not None and not ecu.alive() else None
            return RunResult([], record, 0, 0, 0.0, why or f"no Status frame within {TICK_TIMEOUT_S:g} s")
        time.sleep(0.005)
    bar = _progress(len(src.inputs), "replay")
    sent = 0
    stopped: str | None = None
    start = time.perf_counter()
    for f in can.MessageSync(src.inputs, timestamps=True, skip=3600.0):
        bus.send(_wire(f))
        sent += 1
        bar.update()
        if sent % 100 == 0 and ecu is not None and not ecu.alive():
            stopped = ecu.stop()
            break
    bar.close()
    wall = time.perf_counter() - start
    time.sleep(RT_TAIL_S)
    done.set()
    listener.join()
    if failure:
        raise failure[0]
    if ecu is not None and stopped is None:
        stopped = ecu.stop()
    outputs = [Output(-1, m) for m in record if m.arbitration_id in ids.outputs]
    # Which frames are ours is told by the ID: SocketCAN marks every frame made
    # on this host (the ECU's too) as not received (MSG_DONTROUTE).
    own = [m for m in record if m.arbitration_id not in ids.outputs and m.arbitration_id != SYNC_ID]
    t0_bus = own[0].timestamp if own else None
    timing = _timing(record, ids, t0_bus)
    if stopped is None and t0_bus is not None:
        last_out = max((o.frame.timestamp for o in outputs), default=0.0)
        if last_out < own[-1].timestamp:
            stopped = "the ECU sent nothing after the last input frame"
    return RunResult(outputs, record, sent, len([o for o in outputs if o.frame.arbitration_id == ids.status]),
                     wall, stopped, timing, t0_bus)


def _timing(record: Sequence[can.Message], ids: BusIds, t0_bus: float | None) -> Timing:
    timing = Timing()
    if t0_bus is None:
        return timing
    in_t = np.array([m.timestamp for m in record if m.arbitration_id not in ids.outputs])
    t_end = float(in_t.max())
    status = np.array([m.timestamp for m in record
                       if m.arbitration_id == ids.status and t0_bus <= m.timestamp <= t_end])
    timing.periods_s = np.diff(status).tolist()
    out_t = np.array(sorted(m.timestamp for m in record if m.arbitration_id in ids.outputs))
    idx = np.searchsorted(out_t, in_t, side="right")
    ok = idx < out_t.size
    timing.latencies_s = (out_t[idx[ok]] - in_t[ok]).tolist()
    return timing


# --- analysis -------------------------------------------------------------------------


def predictions(src: Source, run: RunResult, dbc: Database, stats: DecodeStats) -> Session:
    """Predictions on the time axis of ``src.measured`` (time since the first
    input frame); NoPredictions says why there are none."""
    if not run.outputs:
        raise NoPredictions("the ECU sent no output frames")
    if run.outputs[0].tick >= 0:
        t0 = src.t0_us / 1e6
        frames = [_wire(o.frame) for o in run.outputs]
        for f, o in zip(frames, run.outputs):
            f.timestamp = t0 + o.tick * TICK_US / 1e6
    else:
        if run.t0_bus is None:
            raise NoPredictions("no input frame of ours on the bus to start the time axis")
        t0 = run.t0_bus
        frames = [o.frame for o in run.outputs]
    try:
        return frames_to_session(frames, dbc, source="replay", t0=t0, require_inputs=False, stats=stats)
    except WheelthermError as exc:
        raise NoPredictions(exc.message) from None


def no_overlap(rows: list[ErrorRow], pred: Session, measured: Session) -> str | None:
    """Why nothing was compared although the measurement has values, or None."""
    rows = [r for r in rows if measured.has_values(r.measured)]
    if not rows or any(r.n > 0 for r in rows):
        return None
    return (f"no prediction overlaps a measured value: predictions {pred.time[0]:.2f}..{pred.time[-1]:.2f} s, "
            f"measurement {measured.time[0]:.2f}..{measured.time[-1]:.2f} s")


def with_inputs(pred: Session, measured: Session | None) -> Session:
    """The predictions with the log's channels beside them: a session CSV that
    reads back (read_session wants the inputs) and serves as ``--expect``."""
    chans = dict(pred.channels)
    if measured is not None:
        for name, values in measured.channels.items():
            chans.setdefault(name, hold(measured.time, values, pred.time))
    return Session(pred.time, chans, source=pred.source)


def parse_tol(specs: Sequence[str]) -> dict[str, float]:
    """``VALUE`` for every prediction, or ``PREFIX=VALUE`` (TLinerPred=0.5) for one kind."""
    tol: dict[str, float] = {}
    for spec in specs:
        name, sep, value = spec.rpartition("=")
        try:
            v = float(value)
        except ValueError:
            raise WheelthermError(None, None, "--tol", f"not a number: {value!r}") from None
        if not math.isfinite(v) or v < 0:
            raise WheelthermError(None, None, "--tol", f"must be >= 0: {spec!r}")
        if not sep:
            tol.update(dict.fromkeys(PRED_PREFIXES, v))
        elif name in PRED_PREFIXES:
            tol[name] = v
        else:
            raise WheelthermError(None, None, "--tol", f"{name!r} is none of {', '.join(PRED_PREFIXES)}")
    return tol


def default_tol(dbc: Database) -> dict[str, float]:
    """One DBC step of each prediction signal: the firmware is deterministic."""
    out: dict[str, float] = {}
    for msg in dbc.messages:
        for s in msg.signals:
            if s.name[:-2] in PRED_PREFIXES:
                out[s.name[:-2]] = float(s.scale)
    return out


@dataclass(frozen=True)
class Deviation:
    channel: str
    n: int
    max_abs: float
    tol: float

    @property
    def ok(self) -> bool:
        return self.n > 0 and self.max_abs <= self.tol * (1 + 1e-9) + 1e-12


def check_expected(pred: Session, expected: Session, tol: dict[str, float]) -> tuple[list[Deviation], list[str]]:
    """Max |pred - expected| per prediction channel; problems that are not deviations."""
    problems: list[str] = []
    rows: list[Deviation] = []
    span = float(pred.time[-1]) if len(pred) else -math.inf
    if len(expected) and span < float(expected.time[-1]) - TICK_US / 1e6:
        problems.append(f"predictions end at {span:.2f} s, the expected ones at {float(expected.time[-1]):.2f} s")
    for name in expected.names[1:]:
        prefix = name[:-2]
        if prefix not in PRED_PREFIXES or not expected.has_values(name):
            continue
        if name not in pred:
            problems.append(f"{name}: expected, not predicted")
            continue
        inside = expected.time <= span + 1e-6
        ours = hold(pred.time, pred[name], expected.time)
        mask = inside & np.isfinite(expected[name]) & np.isfinite(ours)
        diff = np.abs(ours[mask] - expected[name][mask])
        rows.append(Deviation(name, int(diff.size), float(diff.max()) if diff.size else math.nan, tol[prefix]))
    return rows, problems


def format_deviations(rows: list[Deviation]) -> str:
    lines = [f"{'channel':<14} {'n':>7} {'max|diff|':>10} {'tol':>8}  result"]
    for r in rows:
        lines.append(f"{r.channel:<14} {r.n:>7} {r.max_abs:>10.4g} {r.tol:>8.4g}  {'ok' if r.ok else 'EXCEEDED'}")
    return "\n".join(lines)


# --- the verb ---------------------------------------------------------------------


@dataclass
class Report:
    """What a replay found; ``status`` is the verb's exit status."""

    status: int
    run: RunResult
    pred: Session | None
    e2e: DecodeStats
    files: list[Path]
    lines: list[str]


def _out_paths(args: argparse.Namespace) -> tuple[Path, Path, Path, list[Path]]:
    stem = args.log.stem
    out_dir = args.out if args.out is not None else Path(f"replay_{stem}")
    record = args.record if args.record is not None else out_dir / f"{stem}.replay.log"
    pred_csv = out_dir / f"{stem}.pred.csv"
    pngs = [out_dir / f"{stem}_{c}.png" for c in CORNERS]
    check_log_suffix(record)
    for p in [record, pred_csv, *pngs]:
        check_new(p, hint="choose another --out")
    return out_dir, record, pred_csv, pngs


def replay(args: argparse.Namespace, emit: Callable[[str], None] | None = None) -> Report:
    """Run a replay as the CLI does; ``emit`` receives the lines of the summary."""
    dbc = load_dbc()
    out_dir, record_path, pred_csv, pngs = _out_paths(args)
    tol = default_tol(dbc)
    tol.update(parse_tol(args.tol or []))
    expected = read_session(args.expect) if args.expect is not None else None
    src = load_source(args.log, dbc, allow_partial=args.allow_partial)
    lines: list[str] = []
    say = emit or (lambda s: None)

    def out(s: str = "") -> None:
        lines.append(s)
        say(s)

    ids = BusIds.of(dbc)
    if args.can is None and args.interface is None:
        run = run_stdio(src, args.ecu)
        mode = "stdio"
    else:
        interface = args.interface or "socketcan"
        channel = args.channel if args.interface is not None else args.can
        if channel is None:
            raise WheelthermError(None, None, "--channel", f"needed with --interface {interface}")
        mode = f"{interface}:{channel}{' --fast' if args.fast else ''}"
        with can.Bus(interface=interface, channel=channel, receive_own_messages=True) as bus:
            ecu: Ecu | None = None
            try:
                if args.can is not None and not args.no_ecu:
                    ecu = Ecu(channel, sync=args.fast, ecu=args.ecu)
                run = (run_bus_fast if args.fast else run_bus_realtime)(src, bus, ecu, ids)
            except FirmwareStopped as exc:
                run = RunResult([], [], 0, 0, 0.0, str(exc))
            finally:
                if ecu is not None and ecu.alive():
                    ecu.proc.kill()
                    ecu.proc.wait()

    out_dir.mkdir(parents=True, exist_ok=True)
    files = [record_path]
    write_log(run.record, record_path)
    e2e = DecodeStats()
    fails: list[str] = []
    pred: Session | None
    try:
        pred = predictions(src, run, dbc, e2e)
    except NoPredictions as exc:
        pred = None
        fails.append(f"no predictions came out: {exc}")
    out(f"replay {src.path} ({mode}): {run.sent} of {len(src.inputs)} input frames, "
        f"{len(run.outputs)} output frames, {run.ticks} ticks, {run.wall_s:.2f} s "
        f"({run.sent / run.wall_s if run.wall_s > 0 else math.nan:.0f} frames/s)")
    out(f"recorded {len(run.record)} frames to {record_path}")
    if run.stopped:
        fails.append(f"firmware stopped: {run.stopped}")
    if run.timing is not None:
        t = run.timing.summary()
        out("real time: period {period_mean_ms:.3f} ms, jitter mean {jitter_mean_ms:.3f} / max {jitter_max_ms:.3f} ms, "
            "latency mean {latency_mean_ms:.3f} / max {latency_max_ms:.3f} ms".format(**t))
    out(f"output frames: {e2e.crc_errors} CRC errors, {e2e.counter_errors} alive-counter jumps")
    if e2e.crc_errors or e2e.counter_errors:
        fails.append(f"{e2e.crc_errors} CRC errors and {e2e.counter_errors} alive-counter jumps in output frames")
    if pred is not None:
        write_session(pred_csv, with_inputs(pred, src.measured))
        files.append(pred_csv)
        if src.measured is not None:
            rows = compare(pred, src.measured)
            if rows:
                out("")
                out(format_table(rows))
            why = no_overlap(rows, pred, src.measured)
            if why:
                fails.append(why)
            files += plot_corners(pred, src.measured, out_dir, args.log.stem)
        if expected is not None:
            devs, problems = check_expected(pred, expected, tol)
            out("")
            out(f"against {args.expect}:")
            out(format_deviations(devs))
            fails += problems
            bad = [d.channel for d in devs if not d.ok]
            if bad:
                fails.append(f"tolerance exceeded: {', '.join(bad)}")
            if not devs:
                fails.append(f"{args.expect}: no prediction channels to compare")
    for f in fails:
        out(f"FAIL: {f}")
        log.error("%s", f)
    if src.broken is not None:
        log.error("%s; %d frames before it replayed, results kept in %s", src.broken, run.sent, out_dir)
        raise src.broken
    return Report(EXIT_FAIL if fails else EXIT_OK, run, pred, e2e, files, lines)


def cmd_replay(args: argparse.Namespace) -> int:
    return replay(args, emit=lambda s: print(s, file=sys.stdout)).status


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "replay", help="play a log through the firmware, record, compare, report",
        description="Play a CAN log or session CSV through wheeltherm-ecu (stdio, or on a bus), "
                    "record every frame, and report predictions against the measured channels. "
                    "Exit 1 when a check fails or the firmware stops, 2 on bad input.",
    )
    p.add_argument("log", type=Path, help="CAN log (.log .asc .blf .trc) or session CSV")
    bus = p.add_mutually_exclusive_group()
    bus.add_argument("--can", metavar="IF", help="SocketCAN interface; starts the firmware on it")
    bus.add_argument("--interface", metavar="I", help="python-can interface of a bus with the ECU on it")
    p.add_argument("--channel", metavar="C", help="channel of --interface")
    p.add_argument("--no-ecu", action="store_true", help="with --can: the ECU is already on the bus")
    p.add_argument("--fast", action="store_true",
                   help="as fast as the ECU keeps up: one Sync per tick (ECU in --sync mode)")
    p.add_argument("--expect", type=Path, metavar="FILE",
                   help="golden predictions (a .pred.csv of an earlier replay)")
    p.add_argument("--tol", action="append", metavar="[PRED=]VALUE",
                   help="tolerance against --expect, for all predictions or one (TLinerPred=0.5); "
                        "default one DBC step")
    p.add_argument("--out", type=Path, metavar="DIR", help="output directory (default replay_<stem>)")
    p.add_argument("--record", type=Path, metavar="FILE",
                   help="the recording (default DIR/<stem>.replay.log; suffix picks the format)")
    p.add_argument("--allow-partial", action="store_true", help="accept a truncated log")
    p.add_argument("--ecu", type=Path, default=ECU_PATH, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_replay)


# --- benchmark ---------------------------------------------------------------------


def bench_replay(session_csv: Path = ROOT / "data" / "sample_session.csv", seconds: float = 20.0,
                 ifname: str = "vcan0") -> dict[str, float]:
    """Frames/s through vcan with --fast, and real-time jitter and latency.

    Needs ifname up (run under tools/vcan-run). Uses the first ``seconds`` of the session.
    """
    dbc = load_dbc()
    full = read_session(session_csv)
    n = int(np.searchsorted(full.time, full.time[0] + seconds))
    session = Session(full.time[:n], {k: v[:n] for k, v in full.channels.items()}, source=str(session_csv))
    src = Source.from_session(session, session_csv, dbc)
    ids = BusIds.of(dbc)
    result: dict[str, float] = {"bench_seconds_of_log": seconds, "input_frames": float(len(src.inputs))}
    for fast in (True, False):
        with can.Bus(interface="socketcan", channel=ifname, receive_own_messages=True) as bus:
            ecu = Ecu(ifname, sync=fast)
            run = (run_bus_fast if fast else run_bus_realtime)(src, bus, ecu, ids)
        if run.stopped:
            raise RuntimeError(run.stopped)
        if fast:
            result["fast_input_frames_per_s"] = run.sent / run.wall_s
            result["fast_bus_frames_per_s"] = len(run.record) / run.wall_s
            result["fast_ticks_per_s"] = run.ticks / run.wall_s
        else:
            assert run.timing is not None
            result.update({f"realtime_{k}": v for k, v in run.timing.summary().items()})
    return result


