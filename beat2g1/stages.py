"""Named stages of a long run (the demo's steps): a line when each starts and one when it ends, with its wall time.

The lines go to standard error beside the progress of the loops inside a stage (:mod:`beat2g1.progress`), the same
on a terminal and in a log file, so a log shows every stage's start and end; :attr:`StageLog.times` keeps the wall
times for a summary at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO


@dataclass(frozen=True, kw_only=True)
class StageTime:
    """One finished stage: its name and wall time (s)."""

    name: str
    seconds: float


class StageLog:
    """``with log.stage("build the sample dataset"): ...`` writes ``[prefix] NAME ...`` and ``[prefix] NAME: 37.2 s``
    (or ``NAME: failed after 3.1 s``) and records the time; ``enabled=False`` writes nothing but still records."""

    def __init__(self, prefix: str = "", *, enabled: bool = True, stream: IO[str] | None = None):
        self.prefix, self.enabled, self.stream = prefix, enabled, stream
        self.times: list[StageTime] = []
        self.start = time.perf_counter()

    def _write(self, text: str) -> None:
        if self.enabled:
            stream = sys.stderr if self.stream is None else self.stream
            stream.write(f"[{self.prefix}] {text}\n" if self.prefix else f"{text}\n")
            stream.flush()

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the block as stage ``name`` (module docstring)."""
        self._write(f"{name} ...")
        start = time.perf_counter()
        try:
            yield
        except BaseException:
            self._write(f"{name}: failed after {time.perf_counter() - start:.1f} s")
            raise
        seconds = time.perf_counter() - start
        self.times.append(StageTime(name=name, seconds=seconds))
        self._write(f"{name}: {seconds:.1f} s")

    @property
    def elapsed(self) -> float:
        """Seconds since the log was made."""
        return time.perf_counter() - self.start
