"""Executors: the same per-take stage function on a local process pool or on a Ray cluster.

Both only schedule :func:`beat2g1.pipeline.stages.run_take` calls (one per take; ``task=`` names another
per-item function, e.g. :func:`beat2g1.pipeline.motions.run_motion` for parameter files) and report
progress per stage as takes complete; all state is in the content-addressed cache, so neither keeps
anything a killed run would lose.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from beat2g1.beat2 import TakeFiles
from beat2g1.pipeline.stages import Job, TakeResult, run_take


def run_local(takes: Sequence[TakeFiles], job: Job, workers: int,
              task: Callable[[object, Job], TakeResult] = run_take) -> Iterator[TakeResult]:
    """Results of ``task(take, job)`` in completion order, from ``workers`` processes (1: in this process, no pool)."""
    if workers <= 1:
        for files in takes:
            yield task(files, job)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for future in as_completed([pool.submit(task, files, job) for files in takes]):
            yield future.result()


def run_ray(takes: Sequence[TakeFiles], job: Job, address: str | None,
            task: Callable[[object, Job], TakeResult] = run_take) -> Iterator[TakeResult]:
    """Results of ``task(take, job)`` in completion order from a Ray cluster at ``address`` (None: start a local
    instance)."""
    try:
        import ray
    except ImportError as error:
        raise RuntimeError("the Ray executor needs Ray: pip install 'beat2g1[ray]'") from error
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False, configure_logging=False)
    remote = ray.remote(task)
    pending = [remote.remote(files, job) for files in takes]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


EXECUTORS: dict[str, Callable] = {"local": run_local, "ray": run_ray}
