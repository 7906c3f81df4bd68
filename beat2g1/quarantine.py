"""Quarantine: the one record of a take or clip that failed a stage, and the errors that put it there.

Every driver (``beat2g1 retarget``, ``beat2g1 filter``, ``beat2g1 build``) catches :data:`ITEM_ERRORS` per item,
records a :class:`Quarantined` and goes on; anything else is a bug and propagates.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mink

#: Per-item failures a long run survives: bad or unreadable input (``ValueError`` and its subclasses, the
#: loaders' typed errors), a file that vanished (``OSError``), a record missing a field (``KeyError``), an
#: infeasible IK problem (``mink.NoSolutionFound``).
ITEM_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, KeyError, mink.NoSolutionFound)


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
