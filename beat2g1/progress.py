"""Progress of long loops: a live bar on a terminal, a line now and then anywhere else.

Every long loop of the toolkit (segmenting, retargeting, filtering, the build's stages, training and sampling
SGDiT, training the FGD encoder) reports through :class:`Progress` or :class:`StageProgress`, written to standard
error.  On a terminal that is a rich progress bar, redrawn in place.  Written to a file or a pipe (CI, ``| tee``,
``nohup``) a redrawn bar would repeat thousands of times, so there it is one plain line at the start, one at the
end, and between them a line only once both :data:`LINE_FRACTION` more of the work is done and :data:`LINE_SECONDS`
have passed since the last line (whichever is rarer; a loop of unknown total: every :data:`LINE_SECONDS`): at most
12 lines per loop, one per 30 s.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import IO, TypeVar

T = TypeVar("T")

#: Off a terminal: a line once this share more of the total is done ...
LINE_FRACTION = 0.1
#: ... and this many seconds have passed since the last line (when the total is unknown, only this).
LINE_SECONDS = 30.0


def _stream(stream: IO[str] | None) -> IO[str]:
    return sys.stderr if stream is None else stream


def on_terminal(stream: IO[str] | None = None) -> bool:
    """Whether ``stream`` (default: standard error) is an interactive terminal."""
    stream = _stream(stream)
    return bool(getattr(stream, "isatty", lambda: False)())


def _fields(fields: Mapping[str, object]) -> str:
    return " ".join(f"{name} {value}" for name, value in fields.items())


class _Lines:
    """The plain-line reporter: decides when the next line is due (module docstring)."""

    def __init__(self, stream: IO[str]):
        self.stream = stream
        self.start = self.last_time = time.monotonic()
        self.last_fraction = -1.0

    def due(self, fraction: float | None, final: bool = False) -> bool:
        now = time.monotonic()
        if final or now - self.last_time >= LINE_SECONDS and (
                fraction is None or fraction - self.last_fraction >= LINE_FRACTION - 1e-12):
            self.last_time, self.last_fraction = now, fraction if fraction is not None else self.last_fraction
            return True
        return False

    def write(self, text: str) -> None:
        self.stream.write(f"{text} ({time.monotonic() - self.start:.0f} s)\n")
        self.stream.flush()


class _Display:
    """What :class:`Progress` and :class:`StageProgress` share: a context manager that starts a rich display on a
    terminal (:meth:`_start_bar`) and plain lines anywhere else (:meth:`_line`, once at the start and at the end)."""

    def __init__(self, enabled: bool, stream: IO[str] | None):
        self.enabled, self.stream = enabled, _stream(stream)
        self._bar = self._lines = None

    def __enter__(self):
        if not self.enabled:
            return self
        if on_terminal(self.stream):
            from rich.console import Console

            self._bar = self._start_bar(Console(file=self.stream))
            self._bar.start()
        else:
            self._lines = _Lines(self.stream)
            self._line(force=True)
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()
        elif self._lines is not None:
            self._line(force=True)

    def _start_bar(self, console):
        raise NotImplementedError

    def _line(self, force: bool = False) -> None:
        raise NotImplementedError


class Progress(_Display):
    """Progress of one loop of ``total`` steps (None: unknown); a context manager.

    ``advance(n, **fields)`` counts steps and shows ``fields`` (e.g. losses) beside the count; ``write(message)``
    prints a line above a bar (or into the log).  ``enabled=False`` shows nothing at all.
    """

    def __init__(self, description: str, total: int | None = None, *, initial: int = 0, unit: str = "",
                 enabled: bool = True, stream: IO[str] | None = None):
        super().__init__(enabled, stream)
        self.description, self.total, self.done, self.unit = description, total, initial, unit
        self.fields: dict[str, object] = {}
        self._task = None

    def _start_bar(self, console):
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
        from rich.progress import Progress as RichProgress

        bar = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                           TimeRemainingColumn(), TextColumn("{task.fields[info]}"), console=console)
        self._task = bar.add_task(self.description, total=self.total, completed=self.done, info="")
        return bar

    def _fraction(self) -> float | None:
        return self.done / self.total if self.total else None

    def _line(self, force: bool = False) -> None:
        if self._lines is not None and self._lines.due(self._fraction(), final=force):
            count = f"{self.done}/{self.total}" if self.total is not None else f"{self.done}"
            share = f" ({100 * self._fraction():.0f}%)" if self.total else ""
            extra = f"; {_fields(self.fields)}" if self.fields else ""
            self._lines.write(f"{self.description}: {count}{f' {self.unit}' if self.unit else ''}{share}{extra}")

    def advance(self, steps: int = 1, **fields: object) -> None:
        """``steps`` more done; ``fields`` replace the values shown beside the count."""
        self.done += steps
        self.fields.update(fields)
        if self._bar is not None:
            self._bar.update(self._task, advance=steps, info=_fields(self.fields))
        else:
            self._line()

    def set_total(self, total: int | None) -> None:
        """The loop's total changed (e.g. a time box's step count fitted again)."""
        self.total = total
        if self._bar is not None:
            self._bar.update(self._task, total=total)

    def note(self, message: str) -> None:
        """A passing message (e.g. a validation loss): above the bar on a terminal; off a terminal nothing, so a
        log keeps to the lines of the module docstring (the next line's fields carry the numbers)."""
        if self._bar is not None:
            self.write(message)

    def write(self, message: str) -> None:
        """One line of text (above the bar on a terminal)."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.console.print(message, markup=False, highlight=False)
        else:
            self.stream.write(message + "\n")
            self.stream.flush()


def track(items: Iterable[T], description: str, *, total: int | None = None, enabled: bool = True,
          stream: IO[str] | None = None) -> Iterator[T]:
    """``items``, reporting one step per item (:class:`Progress`; ``total`` defaults to ``len(items)``)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with Progress(description, total, enabled=enabled, stream=stream) as bar:
        for item in items:
            yield item
            bar.advance()


class StageProgress(_Display):
    """Progress of several named counters that advance together (the build's stages); a context manager.

    ``advance(name, n, grow=True)`` adds ``n`` to a counter whose total is only known as work is found (a take's
    clips); off a terminal one line shows every counter.
    """

    def __init__(self, names: Sequence[str], totals: Mapping[str, int], *, enabled: bool = True,
                 stream: IO[str] | None = None):
        super().__init__(enabled, stream)
        self.names = tuple(names)
        self.done = dict.fromkeys(self.names, 0)
        self.totals = {name: int(totals.get(name, 0)) for name in self.names}
        self._tasks: dict[str, object] = {}

    def _start_bar(self, console):
        from rich.progress import Progress as RichProgress

        bar = RichProgress(console=console)
        self._tasks = {name: bar.add_task(name, total=self.totals[name]) for name in self.names}
        return bar

    def _line(self, force: bool = False) -> None:
        first = self.names[0]
        fraction = self.done[first] / self.totals[first] if self.totals[first] else None
        if self._lines is not None and self._lines.due(fraction, final=force):
            self._lines.write(", ".join(f"{name} {self.done[name]}/{self.totals[name]}" for name in self.names))

    def advance(self, name: str, steps: int = 1, grow: bool = False) -> None:
        """``steps`` more done of counter ``name``; ``grow``: its total grows by as much (work found as it goes)."""
        self.done[name] += steps
        if grow:
            self.totals[name] += steps
        if self._bar is not None:
            self._bar.update(self._tasks[name], total=self.totals[name], advance=steps)
        else:
            self._line()
