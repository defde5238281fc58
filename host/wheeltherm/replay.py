"""Verb ``replay``: play a log through the firmware, record, compare, report.

The parts, one module each:

* the source, :mod:`wheeltherm.source`: the input frames of a CAN log or
  session CSV, and the measurement to compare with;
* the back ends, :mod:`wheeltherm.backends`: ``wheeltherm-ecu --stdio`` with
  pipes, or the ECU on a CAN bus (real time, or ``--fast`` paced by a Sync
  per tick);
* the golden comparison, :mod:`wheeltherm.golden`: output frames decoded to
  predictions (CRC and alive counter checked), held against the
  measurement and against ``--expect``;
* this verb: output paths checked before any work, the run, the record,
  ``.pred.csv``, plots and the summary.

Checks: every output frame's CRC and alive counter; predictions against the
measured channels (RMSE, max error, bias); with ``--expect`` against golden
predictions within ``--tol``. Exit status: 0 all good, 1 a check failed or the
firmware stopped, 2 bad input (from the CLI), after writing what was replayed.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
from cantools.database.can import Database

from .atomic import check_outputs, make_dir
from .backends import (  # noqa: F401 - the replay API in one place
    ECU_PATH, RCVBUF_BYTES, ROOT, RT_TAIL_S, SYNC_ID, TICK_TIMEOUT_S, BusIds, Ecu, FirmwareStopped,
    Output, Outputs, RunResult, Timing, candump_line, progress, run_bus_fast, run_bus_realtime,
    run_stdio,
)
from .codec import DBC_NAME, DecodeStats, Frames, load_dbc
from .errors import WheelthermError
from .golden import (  # noqa: F401
    PRED_PREFIXES, Deviation, NoPredictions, check_expected, default_tol, format_deviations,
    no_overlap, parse_tol, predictions, with_inputs,
)
from .logio import check_log_suffix, write_log
from .metrics import compare, format_table
from .forked import SessionJob
from .parallel import default_workers
from .plots import import_matplotlib, plot_corners
from .session import CORNERS, MAX_GAP_S, Session, read_session, write_session
from .source import TICK_US, Source, last_tick, load_source, to_us  # noqa: F401

log = logging.getLogger(__name__)

EXIT_OK, EXIT_FAIL = 0, 1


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
    pngs = [] if args.no_plots else [out_dir / f"{stem}_{c}.png" for c in CORNERS]
    check_log_suffix(record)
    check_outputs([record, pred_csv, *pngs], hint="choose another --out", create_dirs=True)
    return out_dir, record, pred_csv, pngs


def replay(args: argparse.Namespace, emit: Callable[[str], None] | None = None) -> Report:
    """Run a replay as the CLI does; ``emit`` receives the lines of the summary."""
    dbc = load_dbc()
    out_dir, record_path, pred_csv, pngs = _out_paths(args)
    tol = default_tol(dbc)
    tol.update(parse_tol(args.tol or []))
    expected = read_session(args.expect) if args.expect is not None else None
    src = load_source(args.log, dbc, allow_partial=args.allow_partial, max_gap_s=args.max_gap)
    # Made before the run: a directory that cannot be made fails now, not after it.
    make_dir(out_dir)
    make_dir(record_path.parent)
    # Forked now, while this process is small: the plots and the prediction CSV
    # are made there while the record is written here.
    plots = None if args.no_plots else SessionJob(src.measured, plot_job, prepare=import_matplotlib)
    csv = SessionJob(src.measured, write_pred_csv)
    jobs = (plots, csv)
    try:
        return _run_and_report(args, src, dbc, jobs, out_dir, record_path, pred_csv, tol, expected, emit)
    finally:
        for job in jobs:
            if job is not None:
                job.close()


def plot_job(pred: Session, measured: Session, out_dir: Path, stem: str) -> list[Path]:
    """The corners' plots, drawn two processes at a time where there are two cores."""
    return plot_corners(pred, measured, out_dir, stem, workers=default_workers())


def write_pred_csv(pred: Session, measured: Session | None, path: Path) -> Path:
    """The predictions with the log's channels beside them (see golden.with_inputs)."""
    write_session(path, with_inputs(pred, measured))
    return path


def _run_and_report(args: argparse.Namespace, src: Source, dbc: Database,
                    jobs: tuple[SessionJob | None, SessionJob],
                    out_dir: Path, record_path: Path, pred_csv: Path, tol: dict[str, float],
                    expected: Session | None, emit: Callable[[str], None] | None) -> Report:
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
                run = RunResult(Outputs.of([]), Frames.empty(), 0, 0, 0.0, str(exc))
            finally:
                if ecu is not None and ecu.alive():
                    ecu.proc.kill()
                    ecu.proc.wait()

    files = [record_path]
    e2e = DecodeStats()
    fails: list[str] = []
    pred: Session | None
    try:
        pred = predictions(src, run, dbc, e2e)
    except NoPredictions as exc:
        pred = None
        fails.append(f"no predictions came out: {exc}")
    plots, csv = jobs
    if pred is not None:
        csv.submit(pred, pred_csv)
        if plots is not None and src.measured is not None:
            plots.submit(pred, out_dir, args.log.stem)
    write_log(run.record, record_path)
    out(f"replay {src.path} ({mode}): {run.sent} of {len(src.inputs)} input frames, "
        f"{len(run.outputs)} output frames, {run.ticks} ticks, {run.wall_s:.2f} s "
        f"({run.sent / run.wall_s if run.wall_s > 0 else math.nan:.0f} frames/s)")
    out(f"recorded {len(run.record)} frames to {record_path}")
    if run.cpu_ecu_s is not None:
        log.info("wheeltherm-ecu: %.3f s CPU", run.cpu_ecu_s)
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
        files.append(csv.result())
        if src.measured is not None:
            rows = compare(pred, src.measured)
            if rows:
                out("")
                out(format_table(rows))
            why = no_overlap(rows, pred, src.measured)
            if why:
                fails.append(why)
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
    if plots is not None and pred is not None and src.measured is not None:
        files += plots.result()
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
    p.add_argument("--max-gap", type=float, default=MAX_GAP_S, metavar="S",
                   help=f"longest gap between frames (or CSV rows) accepted, in s (default {MAX_GAP_S:g})")
    p.add_argument("--no-plots", action="store_true",
                   help="skip the per-corner PNGs (a day of logs in a batch; the record, "
                        "predictions and checks are the same)")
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


