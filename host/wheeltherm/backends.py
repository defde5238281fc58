"""Back ends of a replay: the firmware on stdio, or on a CAN bus.

stdio  ``wheeltherm-ecu --stdio`` with pipes: no bus, any machine. The input
       frames go in as candump text formatted column-wise in chunks; the
       ECU's output is read by a forked child, beside the feeding, and
       parsed a megabyte at a time column-wise
       (:func:`wheeltherm.logio.parse_candump`), never line by line, so the
       host keeps up with the firmware. A last line cut short (the ECU died
       mid-write) is reported, not parsed.
bus    ``--can IF`` starts ``wheeltherm-ecu --can IF`` on SocketCAN;
       ``--interface I --channel C`` talks to an ECU already on any
       python-can bus. Real time: python-can's MessageSync plays the
       original timing against the ECU's own 100 Hz timer, a listener thread
       records into a receive queue made deep enough to ride out a stall of
       the Python process. ``--fast``: the ECU runs with ``--sync``; the
       frames due before tick k (the tick rule of docs/ARCHITECTURE.md) are
       sent, then a Sync, then the tick's Status frame is awaited before going
       on. Paced by the ECU's outputs no frame is dropped, and the outputs
       equal those of stdio frame for frame.
"""

from __future__ import annotations

import logging
import math
import os
import re
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import can
import numpy as np
from cantools.database.can import Database
from tqdm import tqdm

from .codec import Frames, is_e2e
from .errors import WheelthermError
from .logio import _NotSimple, candump_text, parse_candump
from .forked import ForkedCall
from .source import TICK_US, Source, last_tick, to_us

log = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
ECU_PATH = ROOT / "build" / "bin" / "wheeltherm-ecu"

SYNC_ID = 0x080
# Under TCG emulation a tick can take far longer than on hardware.
TICK_TIMEOUT_S = 5.0
RT_TAIL_S = 0.1  # real time: how long to listen after the last frame
RCVBUF_BYTES = 8 << 20
FEED_FRAMES = 1 << 15  # input frames formatted and written at once
READ_BYTES = 1 << 20  # ECU output read at once
PARSE_BYTES = 1 << 20  # ECU output parsed at once
STDIO_IFNAME = "wt0"


class FirmwareStopped(Exception):
    """The ECU process ended, or went silent, before the replay was done."""


@dataclass(frozen=True)
class BusIds:
    status: int
    outputs: frozenset[int]  # every output frame the ECU sends (its predictions and Status)
    sync_ack: int  # --sync: the ECU's "tick done" (its outputs follow their cycle times)

    @classmethod
    def of(cls, dbc: Database) -> BusIds:
        return cls(dbc.get_message_by_name("Status").frame_id,
                   frozenset(m.frame_id for m in dbc.messages if is_e2e(m)),
                   dbc.get_message_by_name("SyncAck").frame_id)


# --- results ------------------------------------------------------------------------


@dataclass
class Output:
    tick: int  # -1 where the ECU's own timer ran it (real time)
    frame: can.Message


class Outputs(Frames):
    """The ECU's output frames with the tick each belongs to (-1: its own timer).

    Iterates as :class:`Output`. ``every``: only every n-th frame of each
    output message was kept (its alive counter moves by ``every`` between two
    kept frames)."""

    __slots__ = ("tick", "every")

    def __init__(self, frames: Frames, tick: np.ndarray, every: int = 1) -> None:
        super().__init__(frames.t, frames.ids, frames.dlc, frames.data, frames.ext, frames.channel,
                         frames.channels)
        self.tick = np.asarray(tick, dtype=np.int64)
        self.every = every

    @classmethod
    def of(cls, outputs: Iterable[Output] | Outputs) -> Outputs:
        if isinstance(outputs, Outputs):
            return outputs
        outs = list(outputs)
        return cls(Frames.from_messages([o.frame for o in outs]), np.array([o.tick for o in outs], dtype=np.int64))

    def _copy_extra(self, out: Frames, key: Any) -> None:
        assert isinstance(out, Outputs)
        out.tick = self.tick[key]
        out.every = self.every

    def __iter__(self) -> Iterator[Output]:  # type: ignore[override]
        for i in range(len(self)):
            yield Output(int(self.tick[i]), self.message(i))

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, (int, np.integer)):
            i = int(key) if key >= 0 else len(self) + int(key)
            return Output(int(self.tick[i]), self.message(i))
        return self.take(key)


@dataclass
class Timing:
    periods_s: list[float] = field(default_factory=list)  # between Status frames (its 100 ms cycle)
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
    outputs: Outputs | list[Output]
    record: Frames | list[can.Message]  # every frame of the bus (stdio: inputs and outputs), in order
    sent: int  # input frames handed to the ECU
    ticks: int
    wall_s: float
    stopped: str | None = None  # why the firmware stopped early
    timing: Timing | None = None
    t0_bus: float | None = None  # bus time of the first input (real time)
    cpu_ecu_s: float | None = None  # CPU time of the firmware process (stdio)


def progress(total: int, desc: str, unit: str = "frame") -> tqdm:  # type: ignore[type-arg]
    # disable=None: no bar when stderr is not a terminal (CI logs, tests).
    return tqdm(total=total, desc=desc, unit=unit, unit_scale=True, disable=None, leave=False)


def _exit_text(rc: int | None) -> str:
    if rc is None:
        return "still running"
    if rc < 0:
        return f"killed by signal {-rc}"
    return f"exited with status {rc}"


# --- stdio back end -------------------------------------------------------------


def candump_line(frame: can.Message) -> str:
    t = to_us(frame.timestamp)
    return f"({t // 1_000_000}.{t % 1_000_000:06d}) {STDIO_IFNAME} {frame.arbitration_id:03X}#{frame.data.hex().upper()}\n"


def input_chunks(inputs: Frames) -> Iterator[tuple[bytes, int]]:
    """The input frames as the ECU's stdin text, in chunks, with the frame count of each."""
    for a in range(0, len(inputs), FEED_FRAMES):
        part = inputs.take(slice(a, a + FEED_FRAMES))
        yield candump_text(part, [STDIO_IFNAME] * len(part.channels), direction=None, us=part.us()), len(part)


_OUT_LINE = re.compile(rb"\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3})#((?:[0-9A-F]{2}){0,8})")


class OutputParser:
    """The ECU's stdout, block by block, into columns; only whole lines are parsed."""

    def __init__(self, t0_us: int, every: int = 1) -> None:
        self.t0_us = t0_us
        self.every = every
        self._seen: dict[int, int] = {}  # frames of each ID parsed so far (every > 1)
        self.pending = b""
        self.parts: list[tuple[Frames, np.ndarray]] = []
        self.bad_line: str | None = None
        self._blocks: list[bytes] = []
        self._unparsed = 0

    def feed(self, block: bytes) -> None:
        # A pipe hands over 64 kB at a time; parsed a megabyte at a time, the
        # fixed cost of each parse (some 2 ms) is paid a sixteenth as often.
        self._blocks.append(block)
        self._unparsed += len(block)
        if self._unparsed >= PARSE_BYTES:
            self._flush()

    def _flush(self) -> None:
        buf = self.pending + b"".join(self._blocks)
        self._blocks, self._unparsed = [], 0
        cut = buf.rfind(b"\n") + 1
        self.pending = buf[cut:]
        if cut:
            self._parse(buf[:cut])

    def _parse(self, text: bytes) -> None:
        try:
            frames, us = parse_candump(text)
        except _NotSimple:
            frames, us = self._parse_lines(text)
        tick = (us - self.t0_us) // TICK_US
        if self.every > 1:
            # Every n-th frame of each message, counted across blocks: the
            # messages go out on their own cycle times and phases (the DBC's
            # GenMsgCycleTime, staggered), so thinning by tick would keep
            # some messages and drop others whole.
            keep = np.zeros(len(frames), dtype=bool)
            for fid in np.unique(frames.ids).tolist():
                sel = np.flatnonzero(frames.ids == fid)
                seen = self._seen.get(fid, 0)
                keep[sel[(seen + np.arange(sel.size)) % self.every == 0]] = True
                self._seen[fid] = seen + sel.size
            frames, tick = frames.take(keep), tick[keep]
        self.parts.append((frames, tick))

    def _parse_lines(self, text: bytes) -> tuple[Frames, np.ndarray]:
        """Line by line, keeping the well-formed lines and the first that is not."""
        good = []
        for line in text.splitlines():
            m = _OUT_LINE.fullmatch(line)
            if m is None:
                if self.bad_line is None and line.strip():
                    self.bad_line = line[:80].decode("ascii", "replace")
                continue
            good.append(line)
        return parse_candump(b"\n".join(good) + b"\n") if good else (Frames.empty(), np.zeros(0, np.int64))

    def result(self) -> Outputs:
        """The frames of every whole line fed; what follows the last newline stays in ``pending``."""
        self._flush()
        if not self.parts:
            return Outputs(Frames.empty(), np.zeros(0, dtype=np.int64), self.every)
        frames = Frames.concat([f for f, _ in self.parts])
        return Outputs(frames, np.concatenate([t for _, t in self.parts]), self.every)


def read_outputs(stdout: BinaryIO, parser: OutputParser) -> tuple[Outputs, bytes, str | None]:
    """The ECU's stdout to its end: the output frames, what followed the last
    newline, and the first unreadable line."""
    while True:
        block = stdout.read(READ_BYTES)
        if not block:
            break
        parser.feed(block)
    return parser.result(), parser.pending, parser.bad_line


class ForkedOutputReader:
    """:func:`read_outputs` in a forked child, beside this process feeding the
    ECU's stdin: parsing the output is the larger half of a stdio replay's
    Python, and on its own core it no longer waits for the GIL behind the
    feeding. The child has the only copy of the stdout pipe; it sends back
    the frames' columns (a few bytes each a frame)."""

    def __init__(self, call: ForkedCall, every: int) -> None:
        self._call = call
        self._every = every

    @classmethod
    def start(cls, ecu: subprocess.Popen, t0_us: int, every: int) -> ForkedOutputReader | None:  # type: ignore[type-arg]
        """None where fork is not available: then the caller reads."""
        if not hasattr(os, "fork"):
            return None
        assert ecu.stdin and ecu.stdout and ecu.stderr
        # The child must not hold the ECU's stdin open (the ECU would never see
        # its end) nor its stderr.
        call = ForkedCall(_read_output_columns, ecu.stdout, t0_us, every,
                          close_fds=[ecu.stdin.fileno(), ecu.stderr.fileno()])
        ecu.stdout.close()
        return cls(call, every)

    def result(self) -> tuple[Outputs, bytes, str | None]:
        (t, ids, dlc, data, ext, channel, channels, tick), pending, bad_line = self._call.result()
        outputs = Outputs(Frames(t, ids, dlc, data, ext, channel, channels), tick, self._every)
        return outputs, pending, bad_line


def _read_output_columns(stdout: BinaryIO, t0_us: int, every: int) -> tuple[tuple[Any, ...], bytes, str | None]:
    outputs, pending, bad_line = read_outputs(stdout, OutputParser(t0_us, every))
    columns = (outputs.t, outputs.ids, outputs.dlc, outputs.data, outputs.ext, outputs.channel,
               list(outputs.channels), outputs.tick)
    return columns, pending, bad_line


def write_all(stream: BinaryIO, data: bytes) -> None:
    """All of ``data`` to an unbuffered pipe: a raw write may take only part
    of it (a signal arriving mid-write), and the rest would be lost."""
    view = memoryview(data)
    while view:
        n = stream.write(view)
        if n is None:  # a non-blocking pipe that is full
            raise BlockingIOError("pipe to the ECU is full")
        view = view[n:]


def run_stdio(src: Source, ecu: Path = ECU_PATH, every: int = 1,
              feed: Callable[[Frames], Iterator[tuple[bytes, int]]] | None = None) -> RunResult:
    """The firmware on its stdio back end over the input frames.  With
    every > 1 only every ``every``-th frame of each output message is kept,
    and the record holds only those."""
    if not ecu.is_file():
        raise WheelthermError(ecu, None, None, "firmware binary missing (run `make build`)")
    proc = subprocess.Popen(
        [str(ecu), "--stdio"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, bufsize=0,
    )
    assert proc.stdin and proc.stdout and proc.stderr
    bar = progress(len(src.inputs), "replay stdio")
    written = [0]
    stderr_text: list[bytes] = []
    inputs = Frames.from_messages(src.inputs)
    chunks = (feed or getattr(src.inputs, "stdin_chunks", None) or input_chunks)(inputs)

    failure: list[BaseException] = []

    def feeder() -> None:
        assert proc.stdin
        try:
            for text, n in chunks:
                write_all(proc.stdin, text)
                written[0] += n
                bar.update(n)
        except (BrokenPipeError, ValueError, OSError):
            pass  # the ECU went away; reported from its exit status
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            failure.append(exc)
        finally:
            # Closed whatever happened: an ECU left waiting on its stdin would never end its output.
            try:
                proc.stdin.close()
            except OSError:
                pass

    def drain_stderr() -> None:
        assert proc.stderr
        stderr_text.append(proc.stderr.read())

    start = time.perf_counter()
    # Forked before the threads start: a fork copies only the calling thread.
    reader = ForkedOutputReader.start(proc, src.t0_us, every)
    threads = [threading.Thread(target=feeder, daemon=True), threading.Thread(target=drain_stderr, daemon=True)]
    for t in threads:
        t.start()
    if reader is not None:
        outputs, pending, bad_line = reader.result()
    else:
        outputs, pending, bad_line = read_outputs(proc.stdout, OutputParser(src.t0_us, every))
    # Reaped here rather than by proc.wait() for the firmware's own CPU time.
    _, status, usage = os.wait4(proc.pid, 0)
    rc = proc.returncode = os.waitstatus_to_exitcode(status)
    cpu_ecu = usage.ru_utime + usage.ru_stime
    for t in threads:
        t.join()
    bar.close()
    if failure:
        raise failure[0]
    wall = time.perf_counter() - start
    stopped = None
    err = b"".join(stderr_text).decode("utf-8", "replace").strip()
    if rc != 0 or written[0] < len(src.inputs):
        stopped = f"wheeltherm-ecu --stdio {_exit_text(rc)} after {written[0]} of {len(src.inputs)} frames"
        if err:
            stopped += f": {err.splitlines()[-1]}"
    elif err:
        log.warning("wheeltherm-ecu: %s", err)
    if pending:
        what = f"its output ended mid-line: {pending[:60].decode('ascii', 'replace')!r}"
        stopped = f"{stopped}; {what}" if stopped else f"wheeltherm-ecu {what}"
    if bad_line is not None:
        what = f"unreadable output line {bad_line!r}"
        stopped = f"{stopped}; {what}" if stopped else f"wheeltherm-ecu wrote an {what}"
    record = stdio_record(src, written[0], outputs)
    ticks = _distinct(outputs.tick)
    return RunResult(outputs, record, written[0], ticks, wall, stopped, cpu_ecu_s=cpu_ecu)


def _distinct(values: np.ndarray) -> int:
    """How many different values; without a hash table or a sort where they are in order."""
    if values.size == 0:
        return 0
    steps = np.diff(values)
    if np.all(steps >= 0):
        return 1 + int(np.count_nonzero(steps))
    return int(np.unique(values).size)


def stdio_record(src: Source, sent: int, outputs: Outputs) -> Frames:
    """The stdio record interleaves as the ECU saw it: tick k's outputs, then the frames due before k+1."""
    inputs = src.inputs.take(slice(0, sent))
    in_tick = (inputs.us() - src.t0_us) // TICK_US
    out_tick = outputs.tick
    if np.any(np.diff(in_tick) < 0) or np.any(np.diff(out_tick) < 0):
        tick = np.concatenate([in_tick, out_tick])
        kind = np.concatenate([np.ones(len(inputs), dtype=np.int8), np.zeros(len(outputs), dtype=np.int8)])
        idx = np.concatenate([np.arange(len(inputs)), np.arange(len(outputs))])
        order = np.lexsort((idx, kind, tick))
        return Frames.concat([inputs, Frames(outputs.t, outputs.ids, outputs.dlc, outputs.data, outputs.ext,
                                             outputs.channel, outputs.channels)]).take(order)
    # Both in tick order: merge by position instead of sorting a concatenation.
    pos_in = np.arange(len(inputs)) + np.searchsorted(out_tick, in_tick, side="right")
    pos_out = np.arange(len(outputs)) + np.searchsorted(in_tick, out_tick, side="left")
    n = len(inputs) + len(outputs)
    names = list(inputs.channels)
    out_chan = np.array([names.index(c) if c in names else names.append(c) or len(names) - 1
                         for c in outputs.channels], dtype=np.uint8)
    rec = Frames(np.empty(n), np.empty(n, np.uint32), np.empty(n, np.uint8), np.empty(n, "<u8"),
                 np.empty(n, bool), np.empty(n, np.uint8), names)
    for col in ("t", "ids", "dlc", "data", "ext"):
        getattr(rec, col)[pos_in] = getattr(inputs, col)
        getattr(rec, col)[pos_out] = getattr(outputs, col)
    rec.channel[pos_in] = inputs.channel
    rec.channel[pos_out] = out_chan[outputs.channel] if len(outputs) else outputs.channel
    return rec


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


def _deep_receive_queue(bus: can.BusABC) -> int | None:
    """A listener that falls behind (slow host, emulated CPU) must not lose frames.

    SO_RCVBUF is capped by net.core.rmem_max (some 200 kB: a few hundred CAN
    frames, a tenth of a second of this bus); as root SO_RCVBUFFORCE is not.
    Returns the size the kernel granted."""
    sock = getattr(bus, "socket", None)
    if sock is None:
        return None
    try:
        sock.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33), RCVBUF_BYTES)
    except OSError:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
    granted = int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
    if granted < RCVBUF_BYTES:
        log.warning("receive queue %d bytes (asked for %d): frames may be lost under load", granted, RCVBUF_BYTES)
    return granted


def run_bus_fast(src: Source, bus: can.BusABC, ecu: Ecu | None, ids: BusIds) -> RunResult:
    _deep_receive_queue(bus)
    by_tick: dict[int, list[can.Message]] = {}
    for f in src.inputs:
        by_tick.setdefault(last_tick(to_us(f.timestamp), src.t0_us) + 1, []).append(f)
    end = last_tick(to_us(src.inputs[-1].timestamp), src.t0_us)
    record: list[can.Message] = []
    outputs: list[Output] = []
    sent = 0
    stopped: str | None = None
    sync = can.Message(arbitration_id=SYNC_ID, data=b"", is_extended_id=False)
    ticks = 0
    bar = progress(len(src.inputs), "replay --fast")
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
        acked = False
        for msg in _bus_frames(bus, time.monotonic() + TICK_TIMEOUT_S):
            if msg.arbitration_id == ids.sync_ack:  # the tick is done (not recorded: not the car's bus)
                acked = True
                ticks += 1
                break
            record.append(msg)
            if msg.arbitration_id in ids.outputs:
                outputs.append(Output(k, msg))
        if not acked:
            if ecu is not None and not ecu.alive():
                stopped = ecu.stop()
            else:
                stopped = f"no SyncAck frame for tick {k} within {TICK_TIMEOUT_S:g} s"
            break
    bar.close()
    wall = time.perf_counter() - start
    # Collect the echo of the last frames sent.
    record.extend(m for m in _bus_frames(bus, time.monotonic() + 0.05) if m.arbitration_id != ids.sync_ack)
    if ecu is not None and stopped is None:
        stopped = ecu.stop()
    return RunResult(Outputs.of(outputs), Frames.from_messages(record), sent, ticks, wall, stopped)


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
            return RunResult(Outputs.of([]), Frames.from_messages(record), 0, 0, 0.0,
                             why or f"no Status frame within {TICK_TIMEOUT_S:g} s")
        time.sleep(0.005)
    bar = progress(len(src.inputs), "replay")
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
    return RunResult(Outputs.of(outputs), Frames.from_messages(record), sent,
                     len([o for o in outputs if o.frame.arbitration_id == ids.status]),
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


