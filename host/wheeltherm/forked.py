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
import os
import pickle
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from .parallel import frozen_heap
from .session import Session

Job = Callable[..., Any]  # job(pred, meas, *args) -> result


class ForkedCall:
    """``fn(*args)`` in a child made by ``os.fork``, beside the caller, and
    :meth:`result` its value or its error raised here. Unlike a
    multiprocessing process it may be started from a daemonic one (the plots
    are drawn in SessionJob's child). ``close_fds``: descriptors the child must
    not hold (a pipe whose end another process waits for)."""

    def __init__(self, fn: Callable[..., Any], *args: Any, close_fds: Sequence[int] = ()) -> None:
        self._what = getattr(fn, "__name__", "a job")
        read_end, write_end = os.pipe()
        # The child answers and leaves inside frozen_heap: the heap stays out
        # of its collector's walks for good.
        with frozen_heap():
            pid = os.fork()
            if pid == 0:
                _answer_and_exit(fn, args, [read_end, *close_fds], write_end)
        os.close(write_end)
        self._pid, self._read_end = pid, read_end

    def result(self) -> Any:
        with os.fdopen(self._read_end, "rb") as fh:
            answer = fh.read()
        _, status = os.waitpid(self._pid, 0)
        if not answer:
            raise RuntimeError(f"the process running {self._what} {_status_text(status)} without an answer")
        kind, value = pickle.loads(answer)
        if kind == "error":
            raise value
        return value


def _answer_and_exit(fn: Callable[..., Any], args: tuple[Any, ...], close_fds: Sequence[int],
                     write_end: int) -> None:
    """The forked child: ``fn(*args)``, its value or error pickled down the
    pipe, and out without the caller's exit handlers."""
    status = 1
    try:
        for fd in close_fds:
            os.close(fd)
        try:
            answer, status = pickle.dumps(("ok", fn(*args))), 0
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            try:
                answer = pickle.dumps(("error", exc))
            except Exception:  # noqa: BLE001 - an exception that does not pickle
                answer = pickle.dumps(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
        with os.fdopen(write_end, "wb") as fh:
            fh.write(answer)
    finally:
        os._exit(status)


def _status_text(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"was killed by signal {os.WTERMSIG(status)}"
    return f"exited with status {os.waitstatus_to_exitcode(status)}"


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
