"""The ``wheeltherm`` console script: one argparse sub-command per verb module.

Each module in VERB_MODULES provides ``add_parser(subparsers)``, which adds
its sub-parser and sets ``func`` (``func(args) -> int``, the exit status).
An entry may name its verbs (``"module:verb1,verb2"``): such a module is
imported only when one of its verbs runs (or for ``--help`` and unknown
verbs), so that a verb does not pay for its neighbours' imports (diagnose's
SciPy, some 40 MB and a second). An entry without names is always imported.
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
    "wheeltherm.convert:csv2log,log2csv",
    "wheeltherm.replay:replay",
    "wheeltherm.diagnose:diagnose",
    "wheeltherm.blanking:blanking",
    "wheeltherm.display:display",
]

EXIT_BAD_INPUT = 2
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters
MMAP_THRESHOLD_BYTES = 16 << 20
TRIM_THRESHOLD_BYTES = 32 << 20

log = logging.getLogger("wheeltherm")


def _modules_for(verb: str | None) -> list[str]:
    """The modules to import for a run of ``verb`` (all of them when it is not known)."""
    entries = [entry.partition(":") for entry in VERB_MODULES]
    lazy = {v: name for name, sep, verbs in entries if sep for v in verbs.split(",")}
    if verb not in lazy:
        return [name for name, _, _ in entries]
    return [name for name, sep, _ in entries if not sep or name == lazy[verb]]


def _verb_of(argv: Sequence[str]) -> str | None:
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wheeltherm", description="Brake and tyre thermal model tools."
    )
    parser.add_argument("--version", action="version", version=f"wheeltherm {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name in _modules_for(verb):
        importlib.import_module(name).add_parser(sub)
    return parser


def _return_freed_memory() -> None:
    """Fixed glibc thresholds: blocks up to 16 MB from the heap, which keeps
    at most 32 MB free; bigger ones mapped and given back when freed.

    The replay and conversion verbs allocate and drop temporaries of some
    megabytes per chunk. Mapped each time, every page of them is faulted in
    again (800,000 faults, 3 s of system time for 1 M CSV rows); glibc's
    adaptive threshold would instead grow without bound, and the process
    would keep its peak for good."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    except (OSError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    _return_freed_memory()
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_verb_of(args_list))
    args = parser.parse_args(args_list)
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
