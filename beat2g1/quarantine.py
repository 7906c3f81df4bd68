"""Quarantine: the one record of a take or clip that failed a stage, and the errors that put it there.

Every driver (``beat2g1 retarget``, ``beat2g1 filter``, ``beat2g1 build``) catches :data:`QUARANTINED` per item,
records a :class:`Quarantined` and goes on.  Those are

* the toolkit's error family, :class:`beat2g1.errors.Beat2g1Error`: the item's input is bad (an unreadable take, a
  malformed parameter file, a clip too short) or a configuration cannot be applied to it, each error naming the
  file and the fix; and
* :data:`NUMERIC_FAILURES`, the ways a computation on one item can fail numerically although the code is right.

Anything else raised while computing an item -- a ``KeyError``, a ``TypeError``, a ``ValueError`` of a broken
contract -- is a bug of ours: it propagates and stops the run, with :func:`note_item` naming the stage and the item
on its traceback.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mink
import numpy as np

from beat2g1.errors import Beat2g1Error, NonFiniteError

#: Numerical failures a long run survives, one item at a time:
#:
#: * ``numpy.linalg.LinAlgError``: a singular or non-convergent linear-algebra step (a degenerate pose);
#: * :class:`beat2g1.errors.NonFiniteError`: NaN/inf met or produced by a computation (e.g. a diverging solve);
#: * ``mink.NoSolutionFound``: an infeasible IK step (the QP solver returned no solution).
NUMERIC_FAILURES: tuple[type[BaseException], ...] = (np.linalg.LinAlgError, NonFiniteError, mink.NoSolutionFound)
#: Everything a driver quarantines per item (module docstring).
QUARANTINED: tuple[type[BaseException], ...] = (Beat2g1Error, *NUMERIC_FAILURES)


@dataclass(frozen=True)
class Quarantined:
    """A take or clip that failed ``stage``: its id (``item``), the error's type name and message."""

    stage: str
    item: str
    error_type: str
    message: str

    @classmethod
    def of(cls, stage: str, item: str, error: BaseException) -> Quarantined:
        return cls(stage, item, type(error).__name__, str(error))

    def to_dict(self) -> dict[str, str]:
        return asdict(self)

    def __str__(self) -> str:
        return f"{self.item}: {self.error_type} at {self.stage}: {self.message}"


def note_item(error: BaseException, stage: str, item: str) -> None:
    """Add to ``error`` (an unexpected exception: a bug, re-raised by the caller) a note naming the stage and item it
    was raised on; the note is printed with its traceback and survives pickling from a worker process."""
    error.add_note(f"beat2g1: raised by stage {stage!r} on {item!r}; this is a bug in the toolkit (not a problem "
                   "with the input, which would have been quarantined): please report it with this traceback")
