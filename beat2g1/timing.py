"""Helpers for the ``perf/`` scripts: one-core pinning and best-of-N wall time."""

from __future__ import annotations

import os
import time
from collections.abc import Callable


def pin_to_one_core() -> None:
    """Run this process on its first allowed CPU only (where the OS supports affinity).

    BLAS thread counts must be set before numpy is imported, so each script sets
    ``OPENBLAS_NUM_THREADS=1`` itself at its top.
    """
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def best_of(repeats: int, run: Callable[[], object]) -> float:
    """Smallest wall time in seconds of ``repeats`` calls of ``run``."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best
