"""A process pool for long runs: one item per worker at a time, a time limit per item, and no orphans.

:class:`WorkerPool` maps ``task`` over items on ``workers`` processes and yields each result as it arrives.  Three
things a long run needs that :class:`concurrent.futures.ProcessPoolExecutor` does not give:

* **Bounded work in flight**: a worker is handed its next item only when it returns the last one, so the driver
  holds at most ``workers`` items in flight and never a queue of every pending result.
* **A time limit per item**: an item that runs longer than ``time_limit_s`` (an infinite loop, a solver that
  never returns, in Python or in C) has its worker killed (SIGKILL) and replaced; the item is yielded as
  :class:`Unfinished` with the reason, and the other items go on.  A worker that dies on its own (a crash in a
  C extension, the kernel's out-of-memory killer) gives :class:`Unfinished` too.
* **One native thread per worker** (``threads_per_worker``, default 1): each worker's OpenBLAS/OpenMP pools are
  limited with threadpoolctl, so ``workers`` processes use ``workers`` cores.  OpenBLAS otherwise starts a thread
  per core in every worker; more threads than cores make it spin (measured on the 3x corpus of ``perf/scale.py``,
  one worker on a loaded 2-core machine: the retarget stage took 28.8 CPU s with the default threads, 12.2 with
  one, the same bytes).
* **Workers die with the driver**: each worker asks the kernel to SIGKILL it when its parent dies
  (``prctl(PR_SET_PDEATHSIG)`` on Linux; elsewhere a thread polls ``os.getppid()`` once a second), so a driver
  killed by SIGKILL leaves no worker behind.  Workers ignore SIGINT: Ctrl-C stops the driver, which stops them.

An exception ``task`` raises in a worker is raised again in the driver (with the worker's traceback as its
cause): an error is the caller's to classify; this pool only survives items that hang or kill their process.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Generic, TypeVar

from threadpoolctl import threadpool_limits

T = TypeVar("T")
R = TypeVar("R")

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_NO_OUTCOME = object()  # a busy worker that has not answered yet


@dataclass(frozen=True)
class Unfinished(Generic[T]):
    """An item no result came back for: its worker was stopped at the time limit, or died.

    Attributes:
        item: the item.
        error_type: ``"TimeLimitExceeded"`` or ``"WorkerDied"``.
        message: what happened, with the limit or the worker's exit code.
    """

    item: T
    error_type: str
    message: str


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker (the ``__cause__`` of the one raised in the driver)."""

    def __str__(self) -> str:
        return "\n\n" + str(self.args[0])


def follow_parent(parent_pid: int) -> None:
    """Make this process die when ``parent_pid`` (its parent) dies: PR_SET_PDEATHSIG on Linux, a polling thread
    elsewhere; exits at once if the parent is already gone."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    else:
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True, name="follow-parent").start()
    if os.getppid() != parent_pid:  # the parent died before the request above was in place
        os._exit(1)


def _serve(connection: Connection, task: Callable, parent_pid: int, threads: int | None) -> None:
    """A worker: ``task(item)`` for each ``(index, item)`` received, until ``None`` or the pipe closes."""
    follow_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if threads is not None:
        threadpool_limits(limits=threads)
    while True:
        try:
            message = connection.recv()
        except EOFError:
            return
        if message is None:
            return
        index, item = message
        try:
            reply = (index, True, task(item), None)
        except BaseException as error:  # handed to the driver, which raises it
            reply = (index, False, error, "".join(traceback.format_exception(error)))
        try:
            connection.send(reply)
        except Exception as error:  # e.g. an exception that does not pickle: send its text instead
            connection.send((index, False, RuntimeError(f"{type(error).__name__}: {error}"), reply[3]))


@dataclass(frozen=True)
class WorkerPool:
    """``workers`` processes; ``time_limit_s`` seconds per item (None: no limit); ``threads_per_worker`` native
    threads in each (None: the libraries' defaults); ``start_method`` how they start (:mod:`multiprocessing`'s
    name; None: the platform's default, ``fork`` on Linux).  ``spawn`` starts each worker from a fresh
    interpreter: needed when the driver has already run torch or other OpenMP code, whose thread pools a forked
    child inherits locked (measured: two forked scoring workers hung in ``futex_wait`` after 1-2 CPU s)."""

    workers: int
    time_limit_s: float | None = None
    threads_per_worker: int | None = 1
    start_method: str | None = None

    def __post_init__(self) -> None:
        if self.workers < 1 or (self.time_limit_s is not None and not self.time_limit_s > 0):
            raise ValueError(f"WorkerPool: workers must be >= 1 and time_limit_s > 0 or None, got {self.workers}, "
                             f"{self.time_limit_s}")

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R | Unfinished[T]]:
        """Yield ``task(item)`` (or :class:`Unfinished`) for every item, in completion order."""
        context = multiprocessing.get_context(self.start_method)
        todo = deque(enumerate(items))
        workers: list[_Worker] = []
        try:
            for _ in range(min(self.workers, len(todo))):
                workers.append(_Worker.start(context, task, self.threads_per_worker))
                workers[-1].give(todo.popleft())
            while any(worker.busy for worker in workers):
                busy = [worker for worker in workers if worker.busy]
                timeout = None
                if self.time_limit_s is not None:
                    timeout = max(0.0, min(worker.started + self.time_limit_s for worker in busy) - time.monotonic())
                ready = set(wait([w.connection for w in busy] + [w.process.sentinel for w in busy], timeout))
                for slot, worker in enumerate(workers):
                    if not worker.busy:
                        continue
                    outcome = _NO_OUTCOME   # not None: a task may return None
                    if worker.connection in ready:
                        try:
                            outcome = worker.receive()
                        except EOFError:  # died while sending
                            outcome = worker.died()
                    elif worker.process.sentinel in ready:
                        outcome = worker.died()
                    elif self.time_limit_s is not None and time.monotonic() - worker.started >= self.time_limit_s:
                        outcome = worker.stop(f"ran for more than the time limit of {self.time_limit_s:g} s; its "
                                              "worker was stopped (SIGKILL) and the run went on")
                    if outcome is _NO_OUTCOME:
                        continue
                    if isinstance(outcome, Unfinished) and todo:  # its worker is gone: a new one takes the rest
                        workers[slot] = worker = _Worker.start(context, task, self.threads_per_worker)
                    yield outcome
                    if todo:
                        worker.give(todo.popleft())
        finally:
            for worker in workers:
                worker.close()


@dataclass
class _Worker:
    """One worker process, its end of the pipe and the item it is computing (if any)."""

    process: multiprocessing.process.BaseProcess
    connection: Connection
    item: tuple[int, object] | None = None
    started: float = 0.0

    @classmethod
    def start(cls, context, task: Callable, threads: int | None) -> _Worker:
        mine, theirs = context.Pipe()
        process = context.Process(target=_serve, args=(theirs, task, os.getpid(), threads), daemon=True,
                                  name="beat2g1-worker")
        process.start()
        theirs.close()
        return cls(process, mine)

    @property
    def busy(self) -> bool:
        return self.item is not None

    def give(self, item: tuple[int, object]) -> None:
        self.item, self.started = item, time.monotonic()
        self.connection.send(item)

    def receive(self):
        _, ok, value, remote = self.connection.recv()
        self.item = None
        if not ok:
            raise value from RemoteTraceback(remote)
        return value

    def died(self) -> Unfinished:
        self.process.join(5)
        return self._finish("WorkerDied", f"its worker died (exit code {self.process.exitcode}) before returning "
                                          "a result; the run went on")

    def stop(self, message: str) -> Unfinished:
        self.process.kill()
        self.process.join()
        return self._finish("TimeLimitExceeded", message)

    def _finish(self, error_type: str, message: str) -> Unfinished:
        (_, item), self.item = self.item, None
        self.connection.close()
        return Unfinished(item, error_type, message)

    def close(self) -> None:
        """Stop the worker: ask it to exit, kill it if it is busy or does not exit within a few seconds."""
        if self.process.is_alive():
            if self.busy:
                self.process.kill()
            else:
                try:
                    self.connection.send(None)
                except OSError:
                    pass
            self.process.join(5)
            if self.process.is_alive():
                self.process.kill()
                self.process.join()
        self.connection.close()
