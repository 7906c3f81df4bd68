"""Executors: where the per-take stage walks run.  One small interface, :class:`Executor`.

An executor maps a picklable ``task(item) -> TakeResult`` (:func:`beat2g1.pipeline.stages.run_take` or
:func:`~beat2g1.pipeline.stages.run_motion` with the job bound) over the takes and yields the results in completion
order, or an :class:`~beat2g1.pool.Unfinished` for an item that ran past the time limit (its worker stopped) or
whose worker died; the build quarantines those and goes on.  All state is in the content-addressed cache, so none
keeps anything a killed run would lose.  Each keeps at most one item in flight per worker, so the driver's memory
does not grow with the number of takes.  Executors are made by name from :data:`EXECUTORS` with the same three
options (``workers``, ``address``, ``time_limit_s``); each uses what applies to it.  A third executor is one class
with a ``map`` method and one line in :data:`EXECUTORS`.

An executor runs at most one task at a time in each process: the stages keep one retargeter (its MuJoCo data and
IK warm start), collision model and dynamics model per process and are not thread-safe.  Measured: a thread-pool
executor (2 threads) kept 3 of the 9 clips of two sample takes where the process pool kept all 9.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Protocol, TypeVar

from threadpoolctl import threadpool_limits

from beat2g1.errors import ConfigurationError
from beat2g1.pool import Unfinished, WorkerPool

T = TypeVar("T")
R = TypeVar("R")

#: Seconds one take may run (``beat2g1 build --time-limit``): far above a real take's time (BEAT2 takes are about
#: a minute of motion, seconds to retarget), far below "the run is stuck".
DEFAULT_TIME_LIMIT_S = 1800.0


class Executor(Protocol):
    """Runs ``task`` on every item, one at a time per process (module docstring); yields the results (or
    :class:`Unfinished`) in completion order."""

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R | Unfinished[T]]: ...


@dataclass(frozen=True)
class LocalPool:
    """``workers`` processes on this machine (:class:`beat2g1.pool.WorkerPool`: a time limit per item, workers
    that die with the driver, one native thread each); one worker and no time limit: in this process, no pool, with
    its native thread pools limited to one thread too while the takes run.  The thread count changes BLAS's sums,
    so without that limit an in-process build wrote other bytes (measured: its norm statistics differed from a pool
    build's in the 11th digit, and so its manifest, shards and statistics)."""

    workers: int
    time_limit_s: float | None = None

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R | Unfinished[T]]:
        if self.workers <= 1 and self.time_limit_s is None:
            with threadpool_limits(limits=1):
                for item in items:
                    yield task(item)
            return
        yield from WorkerPool(max(self.workers, 1), self.time_limit_s).map(task, items)


#: Times Ray reruns a take whose worker or node was lost (Ray's ``max_retries``), set here rather than left to Ray's
#: default (3, which the ``RAY_TASK_MAX_RETRIES`` variable of whichever shell started the driver changes).  A rerun
#: is safe: a take's stages publish content-addressed entries atomically (first writer wins), so it finds what the
#: lost try published and computes the rest, and the bytes are the same.  Two: a take survives losing its worker
#: twice (a node lost, then another); a take that kills its own worker every time (a crash in a C extension, the
#: kernel's out-of-memory killer) costs three tries, not four, before it is quarantined as ``WorkerDied``.  (A kill
#: by Ray's own memory monitor is retried on a count of its own, Ray's ``task_oom_retries``, unlimited by default:
#: the time limit bounds it.)  An exception our code raises is never retried (``retry_exceptions=False``): it is a
#: bug and stops the run.
RAY_MAX_RETRIES = 2


@dataclass(frozen=True)
class RayCluster:
    """A Ray cluster at ``address`` (None: the one already initialised, else a new local instance); as many tasks
    in flight as the cluster has CPUs, re-read at each submission (a node that dies or joins changes it); a task past
    ``time_limit_s`` (counted from its first submission, which with at most one task per CPU is about its start; its
    reruns count in it) is cancelled with its worker (``ray.cancel(force=True)``).

    A task whose worker or node is lost is rerun by Ray elsewhere (:data:`RAY_MAX_RETRIES`); one that is lost on
    every try is yielded as :class:`Unfinished` (``WorkerDied``), as the local pool yields a take whose worker died.
    An exception the task raises (our code's: bad input is quarantined inside the task) propagates, as in the pool,
    and the tasks still running are cancelled."""

    address: str | None = None
    time_limit_s: float | None = None

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R | Unfinished[T]]:
        try:
            import ray
        except ImportError as error:
            raise ConfigurationError("the Ray executor needs Ray: pip install 'beat2g1[ray]'") from error
        if not ray.is_initialized():
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
        remote = ray.remote(max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(_apply)
        todo, running = deque(items), {}  # ref -> (item, submitted)

        def submit() -> None:
            slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
            while todo and len(running) < slots:
                item = todo.popleft()
                running[remote.remote(task, item)] = (item, time.monotonic())

        try:
            submit()
            while running:
                timeout = None
                if self.time_limit_s is not None:
                    timeout = max(0.0, min(t for _, t in running.values()) + self.time_limit_s - time.monotonic())
                done, _ = ray.wait(list(running), num_returns=1, timeout=timeout)
                if done:
                    item, _ = running.pop(done[0])
                    yield ray_result(ray, done[0], item)
                else:
                    now = time.monotonic()
                    for ref, (item, submitted) in list(running.items()):
                        if now - submitted >= self.time_limit_s:
                            ray.cancel(ref, force=True)
                            running.pop(ref)
                            yield Unfinished(item, "TimeLimitExceeded",
                                             f"ran for more than the time limit of {self.time_limit_s:g} s; its Ray "
                                             "task was cancelled (force) and the run went on")
                submit()
        finally:  # a bug raised, or the caller stopped: the other takes' tasks stop too
            for ref in running:
                ray.cancel(ref, force=True)


def lost_errors(ray: ModuleType) -> tuple[type[BaseException], ...]:
    """The errors ``ray.get`` raises for a task whose worker or node was lost on its last try: the worker crashed
    or was killed (by a signal, the kernel's or Ray's out-of-memory killer), its node died, or its result was lost
    with the node that held it.  Everything else propagates: ``RayTaskError`` (the task raised: a bug, since bad
    input is quarantined inside it) and Ray's own configuration and system errors, which no take causes and which
    would fail every take alike."""
    errors = ray.exceptions
    return errors.WorkerCrashedError, errors.NodeDiedError, errors.ObjectLostError, errors.OutOfMemoryError


def ray_result(ray: ModuleType, ref: object, item: T) -> R | Unfinished[T]:
    """The result of the finished task ``ref`` (of ``item``), or :class:`Unfinished` (``WorkerDied``) when Ray lost
    it on every try (:func:`lost_errors`); any other error ``ray.get`` raises propagates."""
    try:
        return ray.get(ref)
    except lost_errors(ray) as error:
        lines = str(error).strip().splitlines()
        reason = lines[0] if lines else "no message"
        return Unfinished(item, "WorkerDied", f"got no result from Ray: its worker or node was lost on its last try "
                                              f"(of up to {RAY_MAX_RETRIES + 1}; {type(error).__name__}: {reason}); "
                                              "the run went on")


def _apply(task: Callable[[T], R], item: T) -> R:
    """``task(item)``: a plain function for ``ray.remote`` (which refuses a ``functools.partial``)."""
    return task(item)


#: ``name -> factory(workers, address, time_limit_s)`` of every executor (``beat2g1 build --executor NAME``).
EXECUTORS: dict[str, Callable[[int, str | None, float | None], Executor]] = {
    "local": lambda workers, address, time_limit_s: LocalPool(workers, time_limit_s),
    "ray": lambda workers, address, time_limit_s: RayCluster(address, time_limit_s),
}


def make_executor(name: str, workers: int, address: str | None = None,
                  time_limit_s: float | None = None) -> Executor:
    """The executor called ``name`` with these options.

    Raises:
        ConfigurationError: no executor has that name (lists the known ones).
    """
    try:
        factory = EXECUTORS[name]
    except KeyError:
        raise ConfigurationError(f"executor {name!r}: expected one of {', '.join(EXECUTORS)}") from None
    return factory(workers, address, time_limit_s)
