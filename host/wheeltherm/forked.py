"""Work on a session in a process forked early, while the caller is still small.

The replay verb draws its plots and writes its prediction CSV while it
writes the recording itself: each such job runs in a child forked right
after the source is loaded, so that the child shares the measurement with
the caller instead of copying it, and the caller's later growth (the
firmware's output frames) is not duplicated. The predictions travel to the
child array by array as raw bytes, never as one pickled copy.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from .parallel import frozen_heap
from .session import Session

Job = Callable[..., Any]  # job(pred, meas, *args) -> result


class SessionJob:
    """``job(pred, meas, *args)`` in a forked child: started with the
    measurement, handed the predictions with :meth:`submit`, and waited for
    with :meth:`result` (which re-raises an error of the job). In-process
    where fork is not available."""

    def __init__(self, meas: Session | None, job: Job, prepare: Callable[[], None] | None = None) -> None:
        self.meas = meas
        self.job = job
        self.prepare = prepare  # run in the child at once, while the caller still works (imports)
        self._local: tuple[Session, tuple[Any, ...]] | None = None
        self._proc: multiprocessing.process.BaseProcess | None = None
        self._conn: Connection | None = None
        if "fork" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("fork")
            parent, child = ctx.Pipe()
            self._proc = ctx.Process(target=self._serve, args=(child, parent), daemon=True)
            with frozen_heap():  # the child's collections leave the shared pages alone
                self._proc.start()
            child.close()
            self._conn = parent

    def _serve(self, conn: Connection, other_end: Connection) -> None:
        other_end.close()  # so that the caller's end closing (or dying) is seen here as EOF
        if self.prepare is not None:
            self.prepare()
        try:
            head = conn.recv()
        except EOFError:
            return
        if head is None:
            return
        source, names, args = head
        arrays = [np.frombuffer(conn.recv_bytes(), dtype=np.float64) for _ in range(len(names) + 1)]
        pred = Session(arrays[0], dict(zip(names, arrays[1:])), source=source)
        try:
            conn.send(("ok", self.job(pred, self.meas, *args)))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            conn.send(("error", exc))

    def submit(self, pred: Session, *args: Any) -> None:
        if self._conn is None:
            self._local = (pred, args)
            return
        names = list(pred.channels)
        self._conn.send((pred.source, names, args))
        for arr in [pred.time, *(pred.channels[n] for n in names)]:
            self._conn.send_bytes(np.ascontiguousarray(arr, dtype=np.float64))

    def result(self) -> Any:
        if self._conn is None:
            assert self._local is not None
            pred, args = self._local
            return self.job(pred, self.meas, *args)
        try:
            kind, value = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the process running {getattr(self.job, '__name__', 'a job')} "
                               "ended without an answer") from None
        finally:
            self.close()
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        if self._conn is not None:
            try:
                self._conn.send(None)
            except (OSError, ValueError):
                pass
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            self._proc.join(timeout=30)
            if self._proc.is_alive():
                self._proc.kill()
            self._proc = None
