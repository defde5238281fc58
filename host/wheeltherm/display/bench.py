"""CPU use and memory of the display at the firmware's 100 Hz output (``make bench``).

The app runs headless (textual's pilot: layout and compositing as on a
terminal, the output thrown away) with its real 10 Hz refresh, on python-can's
virtual bus; a sender thread puts out what the ECU does every 10 ms (its
prediction frames and Status at their DBC cycle times, staggered as the
firmware sends them: about 1.3 a tick, DBC-encoded with their CRC and each
message's own alive counter) and the four TPMS frames once a second, on an
absolute schedule.  Reported: the display's CPU
(process CPU time less the sender thread's, as a share of one core), the frames
it took against those sent, the refresh rate it kept, and its resident memory,
sampled every second: at the end of the warm-up (the first half of the run, at
least a minute), at 1, 10, 30 and 60 minutes, the peak, and the growth after the
warm-up (least-squares slope, over the last quarter and, in a run of 45 minutes
or more, over the last 30 minutes); the frames left queued on the bus (the lag);
the Python heap's allocated blocks at the end of the warm-up and at the end
(whether live objects grew or only the allocator's footprint did).

What fills, measured with ``--census`` (live objects by type and the fill of
every functools and textual cache, minute by minute): rich's ``cached_cell_len``
(4096, full within 2 minutes), textual's ANSI-to-truecolor style cache (1024,
full in 3), rich's ``Style._add`` (1024, about half full after 10 minutes,
creeping); all bounded LRU caches.  The one that was ours: while the app looked
its banner and plots up on every refresh, the screen's ``query_one`` cache (1024)
took five entries more each time the alarm banner showed or hid (a DOM change),
about 45 a minute here; the app holds its widgets now.  ``--tracemalloc`` traces the heap by
allocating traceback (slow: on a loaded machine the display then falls behind,
and the frames queued on the virtual bus are left out of its report).

    python -m wheeltherm.display.bench [--seconds 660] [-o out.json] [--census FILE] [--tracemalloc FILE]
"""

from __future__ import annotations

import argparse
import asyncio
import functools
import gc
import json
import math
import os
import sys
import threading
import time
import tracemalloc
from array import array
from collections import Counter
from pathlib import Path
from typing import Any

import can
from cantools.autosar.end_to_end import compute_profile2_crc

from ..logio import is_e2e, load_dbc
from ..session import CORNERS
from .app import DisplayApp
from .config import DisplayConfig
from .feed import BusFeed
from .state import DisplayState


# The ECU's send order (firmware/app/wt_app.h): message i goes out in the
# ticks k = i (mod its DBC cycle time in ticks).
SEND_ORDER = ["Status"] + [f"PredB{c}" for c in CORNERS] + [f"PredA{c}" for c in CORNERS]


def _period_ticks(name: str) -> int:
    return int(load_dbc().get_message_by_name(name).cycle_time) // 10


def schedule_cycle_ticks() -> int:
    """Ticks after which the ECU's schedule repeats: its longest period."""
    return max(_period_ticks(n) for n in SEND_ORDER)


def _frames(k: int) -> list[can.Message]:
    """Tick k of ECU output (values that move), and TPMS once a second."""
    dbc = load_dbc()
    out = []
    names = [n for i, n in enumerate(SEND_ORDER) if k % _period_ticks(n) == i % _period_ticks(n)]
    if k % 100 == 0:
        names += [f"Tpms{c}" for c in CORNERS]
    for name in names:
        msg = dbc.get_message_by_name(name)
        values: dict[str, Any] = {}
        for s in msg.signals:
            lo = s.minimum if s.minimum is not None else 0.0
            hi = s.maximum if s.maximum is not None else 1.0
            values[s.name] = lo + (hi - lo) * (0.3 + 0.2 * ((k % 1000) / 1000.0))
        if name == "Status":
            values = {s.name: 0 for s in msg.signals} | {"ModelState": 1}
        if is_e2e(msg):  # the message's own frame count
            values["Crc"], values["AliveCounter"] = 0, (k // _period_ticks(name)) % 16
        data = bytearray(msg.encode(values, padding=False))
        if is_e2e(msg):
            data[0] = compute_profile2_crc(bytes(data), msg.frame_id & 0xFF) or 0
        out.append(can.Message(arbitration_id=msg.frame_id, data=bytes(data), is_extended_id=False))
    return out


def _rss_kb() -> int:
    with open(f"/proc/{os.getpid()}/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def _slope_kb_per_min(samples: list[tuple[float, int, int]]) -> float:
    """Least-squares slope of RSS over time [kB/min]."""
    n = len(samples)
    if n < 2:
        return math.nan
    mt = sum(t for t, _, _ in samples) / n
    mr = sum(r for _, r, _ in samples) / n
    den = sum((t - mt) ** 2 for t, _, _ in samples)
    return 60.0 * sum((t - mt) * (r - mr) for t, r, _ in samples) / den if den else math.nan


def memory_figures(samples: list[tuple[float, int, int]], seconds: float) -> dict[str, Any]:
    """RSS figures from (t [s], rss [kB], python heap blocks) sampled through a run."""
    warm_s = max(60.0, seconds / 2)
    after = [x for x in samples if x[0] >= warm_s]
    last = [x for x in samples if x[0] >= seconds * 3 / 4]
    if not after or not last:
        return {"rss_kb_peak": float(max(r for _, r, _ in samples))}
    every_min: dict[int, int] = {}
    for t, r, _ in samples:
        every_min.setdefault(int(t // 60), r)
    at_minutes = {f"rss_kb_at_{m}_min": float([r for t, r, _ in samples if t <= m * 60 + 0.5][-1])
                  for m in (1, 10, 30, 60) if samples[-1][0] >= m * 60 - 5}
    if seconds >= 45 * 60:  # a long run: the slope once everything that fills has filled
        late = [x for x in samples if x[0] >= seconds - 30 * 60]
        at_minutes["rss_growth_kb_per_min_last_30_min"] = round(_slope_kb_per_min(late), 1)
    return {
        "warmup_s": warm_s,
        "rss_kb_after_warmup": float(after[0][1]),
        "rss_kb_peak": float(max(r for _, r, _ in samples)),
        "rss_kb_end": float(samples[-1][1]),
        **at_minutes,
        "rss_growth_kb_per_min_after_warmup": round(_slope_kb_per_min(after), 1),
        "rss_growth_kb_last_quarter": float(last[-1][1] - last[0][1]),
        "rss_growth_kb_per_min_last_quarter": round(_slope_kb_per_min(last), 1),
        "python_heap_blocks_after_warmup": float(after[0][2]),
        "python_heap_blocks_end": float(samples[-1][2]),
        "rss_kb_each_minute": " ".join(str(every_min[k]) for k in sorted(every_min)),
    }


def _census() -> Counter[str]:
    """Live objects by type, and the fill of every cache (functools LRU, textual's LRU and FIFO)."""
    from textual.cache import FIFOCache, LRUCache

    out: Counter[str] = Counter()
    for obj in gc.get_objects():
        out[f"{type(obj).__module__}.{type(obj).__qualname__}"] += 1
        if isinstance(obj, (LRUCache, FIFOCache)):
            size = getattr(obj, "maxsize", getattr(obj, "_maxsize", "?"))
            out[f"cache textual {type(obj).__name__}(maxsize={size}) #{id(obj):x}"] = len(obj)
        elif isinstance(obj, functools._lru_cache_wrapper):
            info = obj.cache_info()
            out[f"cache lru {obj.__module__}.{obj.__qualname__}(maxsize={info.maxsize})"] = info.currsize
    return out


def _census_report(first: Counter[str], now: Counter[str], minute: int, top: int = 25) -> str:
    grew = sorted(((now[k] - first.get(k, 0), k) for k in now), reverse=True)
    lines = [f"--- minute {minute}: {sum(v for k, v in now.items() if not k.startswith('cache'))} objects"]
    lines += [f"{d:+8d}  now {now[k]:8d}  {k}" for d, k in grew[:top] if d > 0]
    lines += [f"  fill {v:6d}  {k}" for k, v in sorted(now.items()) if k.startswith("cache") and v > 16]
    return "\n".join(lines) + "\n"


def bench_display(seconds: float = 660.0, trace: Path | None = None,
                  census: Path | None = None) -> dict[str, Any]:
    channel = f"display-bench-{os.getpid()}"
    state = DisplayState(load_dbc(), DisplayConfig())
    open_bus = lambda: can.Bus(interface="virtual", channel=channel)  # noqa: E731
    feed = BusFeed(state, open_bus, f"virtual:{channel}", bus=open_bus())
    app = DisplayApp(state, feed)
    ticks = int(seconds * 100)
    # About 10 s of distinct frames (values and counters move), sent round and round:
    # a whole number of every message's alive-counter periods (16 frames of
    # the slowest), so that the counters run on across the seam.
    cycle = [_frames(k) for k in range(6 * 16 * schedule_cycle_ticks())]
    sent = [0]
    sender_cpu = [0.0]
    # Preallocated: samples appended to lists grew the process by ~10 kB/min themselves.
    n_samples = int(seconds) + 120
    sample_t, sample_rss = array("d", bytes(8 * n_samples)), array("q", bytes(8 * n_samples))
    sample_blocks, backlog = array("q", bytes(8 * n_samples)), array("q", bytes(8 * n_samples))
    taken = [0]
    done = threading.Event()

    def send() -> None:
        bus = can.Bus(interface="virtual", channel=channel)
        t_cpu = time.thread_time()
        start = time.perf_counter()
        for k in range(ticks):
            due = start + k * 0.01
            while (left := due - time.perf_counter()) > 0:
                time.sleep(left)
            for f in cycle[k % len(cycle)]:
                bus.send(f)
                sent[0] += 1
        sender_cpu[0] = time.thread_time() - t_cpu
        bus.shutdown()

    traced_kb: list[int] = []

    def sample() -> None:
        start = time.perf_counter()
        k = 0
        first: tracemalloc.Snapshot | None = None
        first_census: Counter[str] | None = None
        while not done.wait(max(0.0, start + k - time.perf_counter())):
            i = taken[0]
            if i >= n_samples:
                break
            queue = getattr(feed.bus, "queue", None)  # frames sent, not yet taken off the bus
            sample_t[i], sample_rss[i] = time.perf_counter() - start, _rss_kb()
            sample_blocks[i], backlog[i] = sys.getallocatedblocks(), queue.qsize() if queue is not None else 0
            taken[0] = i + 1
            if trace is not None and k % 60 == 0 and k > 0:
                traced_kb.append(tracemalloc.get_traced_memory()[0] // 1024)
                snap = tracemalloc.take_snapshot()
                if first is None:
                    first = snap
                else:
                    with open(trace, "a") as fh:
                        fh.write(_trace_report(first, snap, k // 60))
            if census is not None and k % 60 == 0 and k > 0:
                now = _census()
                if first_census is None:
                    first_census = now
                else:
                    with open(census, "a") as fh:
                        fh.write(_census_report(first_census, now, k // 60))
            k += 1

    async def main() -> dict[str, Any]:
        if census is not None:
            census.write_text("")
        if trace is not None:
            trace.write_text("")
            tracemalloc.start(10)
        async with app.run_test(size=(130, 44)) as pilot:
            sender = threading.Thread(target=send)
            sampler = threading.Thread(target=sample, daemon=True)
            wall0, cpu0, r0 = time.perf_counter(), time.process_time(), app.refreshes
            sender.start()
            sampler.start()
            while sender.is_alive():
                await pilot.pause(0.05)
            await pilot.pause(0.2)
            done.set()
            wall = time.perf_counter() - wall0
            n = taken[0]
            samples = list(zip(sample_t[:n], sample_rss[:n], sample_blocks[:n]))
            lag = backlog[:n]
            cpu = time.process_time() - cpu0 - sender_cpu[0]
            return {
                "seconds": round(wall, 2),
                "input_frames_per_s": round(sent[0] / wall, 1),
                "display_cpu_percent_of_one_core": round(100.0 * cpu / wall, 1),
                "frames_sent": float(sent[0]),
                "frames_taken": float(state.counts.frames),
                "kept_up": float(state.counts.frames == sent[0]),
                "refresh_hz": round((app.refreshes - r0) / wall, 1),
                **memory_figures(samples, seconds),
                "crc_errors": float(sum(state.counts.crc_errors.values())),
                "counter_jumps": float(sum(state.counts.counter_jumps.values())),
                "backlog_frames_max": float(max(lag, default=0)),
                "backlog_frames_each_minute_max": " ".join(str(max(lag[i:i + 60])) for i in range(0, n, 60)),
                **({"tracemalloc_kb_each_minute": " ".join(map(str, traced_kb))} if traced_kb else {}),
            }

    return asyncio.run(main())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=660.0,
                    help="length of the run (default 11 min; the second half is after the warm-up)")
    ap.add_argument("-o", "--output", type=Path)
    ap.add_argument("--tracemalloc", type=Path, metavar="FILE",
                    help="trace the Python heap (slower) and write, every minute, what grew since minute 1")
    ap.add_argument("--census", type=Path, metavar="FILE",
                    help="every minute, write which object types and caches grew since minute 1")
    args = ap.parse_args()
    result = bench_display(args.seconds, args.tracemalloc, args.census)
    text = json.dumps(result, indent=2)
    if args.output:
        args.output.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
