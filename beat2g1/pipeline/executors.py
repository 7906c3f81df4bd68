"""Executors: where the per-take stage walks run.  One small interface, :class:`Executor`.

An executor maps a picklable ``task(item) -> TakeResult`` (:func:`beat2g1.pipeline.stages.run_take` or
:func:`~beat2g1.pipeline.stages.run_motion` with the job bound) over the takes and yields the results in completion
order.  All state is in the content-addressed cache, so none keeps anything a killed run would lose.  Executors are
made by name from :data:`EXECUTORS` with the same two options (``workers``, ``address``); each uses what applies to
it.  A third executor is one class with a ``map`` method and one line in :data:`EXECUTORS`.

An executor runs at most one task at a time in each process: the stages keep one retargeter (its MuJoCo data and
IK warm start), collision model and dynamics model per process and are not thread-safe.  Measured: a thread-pool
executor (2 threads) kept 3 of the 9 clips of two sample takes where the process pool kept all 9.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Protocol, TypeVar

from beat2g1.errors import ConfigurationError

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs ``task`` on every item, one at a time per process (module docstring); yields the results in completion
    order."""

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R]: ...


@dataclass(frozen=True)
class LocalPool:
    """``workers`` processes on this machine (1: in this process, no pool)."""

    workers: int

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        if self.workers <= 1:
            for item in items:
                yield task(item)
            return
        with ProcessPoolExecutor(max_workers=self.workers) as pool:
            for future in as_completed([pool.submit(task, item) for item in items]):
                yield future.result()


@dataclass(frozen=True)
class RayCluster:
    """A Ray cluster at ``address`` (None: the one already initialised, else a new local instance); Ray decides the
    parallelism."""

    address: str | None = None

    def map(self, task: Callable[[T], R], items: Sequence[T]) -> Iterator[R]:
        try:
            import ray
        except ImportError as error:
            raise ConfigurationError("the Ray executor needs Ray: pip install 'beat2g1[ray]'") from error
        if not ray.is_initialized():
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
        remote = ray.remote(_apply)
        pending = [remote.remote(task, item) for item in items]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])


def _apply(task: Callable[[T], R], item: T) -> R:
    """``task(item)``: a plain function for ``ray.remote`` (which refuses a ``functools.partial``)."""
    return task(item)


#: ``name -> factory(workers, address)`` of every executor (``beat2g1 build --executor NAME``).
EXECUTORS: dict[str, Callable[[int, str | None], Executor]] = {
    "local": lambda workers, address: LocalPool(workers),
    "ray": lambda workers, address: RayCluster(address),
}


def make_executor(name: str, workers: int, address: str | None = None) -> Executor:
    """The executor called ``name`` with these options.

    Raises:
        ConfigurationError: no executor has that name (lists the known ones).
    """
    try:
        factory = EXECUTORS[name]
    except KeyError:
        raise ConfigurationError(f"executor {name!r}: expected one of {', '.join(EXECUTORS)}") from None
    return factory(workers, address)
