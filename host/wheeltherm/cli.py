"""The ``wheeltherm`` console script: one argparse sub-command per verb module.

Each module in VERB_MODULES provides ``add_parser(subparsers)``, which adds
its sub-parser and sets ``func`` (``func(args) -> int``, the exit status).
A listed module that fails to import stops the program with its traceback:
a verb silently missing from ``--help`` would be worse.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import importlib
import logging
import sys
from collections.abc import Sequence

from . import __version__
from .errors import WheelthermError

VERB_MODULES: list[str] = [
    "wheeltherm.convert",
    "wheeltherm.replay",
    "wheeltherm.diagnose",
]

EXIT_BAD_INPUT = 2
M_MMAP_THRESHOLD = -3  # glibc mallopt parameter
MMAP_THRESHOLD_BYTES = 128 << 10

log = logging.getLogger("wheeltherm")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wheeltherm", description="Brake and tyre thermal model tools."
    )
    parser.add_argument("--version", action="version", version=f"wheeltherm {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name in VERB_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def _return_freed_memory() -> None:
    """Have glibc give big freed blocks back at once rather than keep them.

    The replay and conversion verbs allocate and drop temporaries of some
    megabytes per chunk; glibc's adaptive threshold would serve them from a
    heap it rarely returns, so the process would keep its peak for good."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
    except (OSError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    _return_freed_memory()
    parser = build_parser()
    args = parser.parse_args(argv)
    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        status: int = args.func(args)
    except WheelthermError as exc:
        print(f"wheeltherm: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return status


if __name__ == "__main__":
    sys.exit(main())
