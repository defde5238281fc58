"""Model evaluations side by side: a thread pool for the runs of the core, and
BLAS held to one thread while it is used.

A run of the reference build (``core.CoreLibrary.run``) spends its time in C
with the GIL released and keeps its state on its own stack, so threads of one
process run evaluations on every core without pickling the session for a
worker process.  The linear algebra between evaluations (QR and SVD of a
Jacobian of some 10^4 rows) is cheap on one thread; OpenBLAS's own threads
spin while they wait for work, and on a machine whose cores are all busy they
cost some 25 times the CPU of the single-threaded call, and take cores from the
evaluations.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

from threadpoolctl import threadpool_limits

T = TypeVar("T")


def default_workers() -> int:
    """The cores this process may use, at most 2 (the machines this runs on)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        n = os.cpu_count() or 1
    return max(1, min(2, n))


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    with threadpool_limits(limits=1, user_api="blas"):
        yield


M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters
REUSED_BYTES = 32 << 20  # glibc's own ceiling of its adaptive mmap threshold


def keep_freed_memory() -> None:
    """Have glibc keep freed blocks below 32 MB for reuse instead of handing
    them back to the kernel (the console script's own setting, 16 MB, is
    for the replay's bounded peak).  A model evaluation allocates and drops some 2 MB of
    outputs and residual vectors, the linear algebra between them vectors of
    the residual's length: each fresh mapping is zeroed page by page on first
    touch, which cost about 1.5 ms of system time per evaluation (a sixth of
    the run)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt(M_MMAP_THRESHOLD, REUSED_BYTES)
        libc.mallopt(M_TRIM_THRESHOLD, 2 * REUSED_BYTES)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def frozen_heap() -> Iterator[None]:
    """Fork inside this: the objects made so far are left out of the garbage
    collector's walks (``gc.freeze``), in this process and in the children
    forked meanwhile.  A child's collection would otherwise write to the
    header of every object it inherited, and so copy every page of the heap
    it shares with this one (some 70 ms of CPU per child here)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


class Evaluations:
    """A map over model evaluations on ``workers`` threads (in order, like the
    builtin ``map``); ``workers == 1`` maps in the calling thread."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = default_workers() if workers is None else max(1, workers)
        self._pool: ThreadPoolExecutor | None = None

    def __enter__(self) -> "Evaluations":
        if self.workers > 1:
            self._pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="wt-eval")
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def map(self, fn: Callable[[Any], T], items: Iterable[Any]) -> list[T]:
        if self._pool is None:
            return [fn(x) for x in items]
        return list(self._pool.map(fn, items))
