"""Verbs ``csv2log`` and ``log2csv``: session CSV <-> CAN log through the DBC.

They print one summary line (frame counts, clamps, skipped frames, CRC and
counter violations) on stdout; bad input is a WheelthermError (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from .atomic import check_outputs
from .codec import DecodeStats, EncodeStats, encode_session, frames_to_session, load_dbc
from .errors import WheelthermError
from .logio import check_log_suffix, read_log, write_log
from .session import MAX_GAP_S, read_session, write_session


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("csv2log", help="encode a session CSV as a CAN log (.log .asc .blf .trc)")
    p.add_argument("session", type=Path, help="session CSV")
    p.add_argument("out", type=Path, help="output log; the suffix picks the format")
    p.add_argument("--epoch", type=float, default=0.0,
                   help="seconds added to session time for frame timestamps (e.g. a Unix time)")
    p.add_argument("--no-predictions", action="store_true",
                   help="leave out the prediction frames even if the CSV has them")
    p.add_argument("-f", "--force", action="store_true", help="overwrite OUT")
    p.add_argument("--max-gap", type=float, default=MAX_GAP_S, metavar="S",
                   help=f"longest gap between CSV rows accepted, in s (default {MAX_GAP_S:g})")
    p.set_defaults(func=csv2log)

    q = sub.add_parser("log2csv", help="decode a CAN log into a 100 Hz session CSV")
    q.add_argument("log", type=Path, help="CAN log (.log candump -l, .asc, .blf, .trc)")
    q.add_argument("out", type=Path, help="output session CSV")
    q.add_argument("--allow-partial", action="store_true",
                   help="write what a truncated log holds instead of failing")
    q.add_argument("-f", "--force", action="store_true", help="overwrite OUT")
    q.add_argument("--max-gap", type=float, default=MAX_GAP_S, metavar="S",
                   help=f"longest gap between frames accepted, in s (default {MAX_GAP_S:g})")
    q.set_defaults(func=log2csv)


def _bar(total: int, desc: str, unit: str) -> tqdm:  # type: ignore[type-arg]
    # disable=None: no bar when stderr is not a terminal (CI logs, tests).
    return tqdm(total=total, desc=desc, unit=unit, unit_scale=True, disable=None, leave=False)


def csv2log(args: argparse.Namespace) -> int:
    check_log_suffix(args.out)
    check_outputs([args.out], args.force)
    session = read_session(args.session)
    stats = EncodeStats()
    frames = encode_session(session, load_dbc(), epoch=args.epoch, predictions=not args.no_predictions,
                            stats=stats, max_gap_s=args.max_gap)
    del session
    with _bar(len(frames), f"write {args.out.name}", "frame") as bar:
        write_log(frames, args.out, overwrite=args.force, progress=bar.update)
    print(f"{args.out}: {len(frames)} frames, {sum(stats.clamped.values())} values clamped")
    return 0


def log2csv(args: argparse.Namespace) -> int:
    check_outputs([args.out], args.force)
    dbc = load_dbc()
    result = read_log(args.log, dbc)
    if result.partial and not args.allow_partial:
        raise WheelthermError(args.log, None, None,
                              f"{result.partial_reason} (--allow-partial writes what was read)")
    stats = DecodeStats()
    session = frames_to_session(result.frames, dbc, source=str(args.log), stats=stats, max_gap_s=args.max_gap)
    with _bar(len(session), f"write {args.out.name}", "row") as bar:
        write_session(args.out, session, overwrite=args.force, progress=bar.update)
    print(f"{args.log}: {result.stats.summary()}; {stats.summary()}; {args.out}: {len(session)} rows")
    return 0
