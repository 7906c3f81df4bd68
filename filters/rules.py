"""A rule: one stored statistic compared with one configured threshold.

Every rule has the same form, so that one clip (:func:`filters.decide.decide`) and a whole table
(:func:`filters.decide.decide_table`) are judged by the same declarations:

    the clip fails the rule  <=>  not (statistic <= threshold)

i.e. the statistic is an upper-bounded quantity (a depth, a speed, an energy share, a frame count);
a NaN statistic fails, even under a threshold of ``inf`` (which otherwise disables the rule): a
statistic that could not be computed is never taken as passing.  A rule bounds the statistic of its
own name: rule ``"<filter>.<key>"`` reads column ``"<filter>.<key>"``.  Each filter module declares its
rules in its :class:`~filters.registry.Filter`; the threshold's key in the configuration section is
:attr:`Rule.key`.

A statistic that is *absent* (a table or cached row written before the filter or rule existed) is a
different case from a NaN one: the rule is **not evaluated** (:attr:`filters.decide.Decision.not_evaluated`
lists it) and neither keeps nor drops the clip.  That is what an ablation over an old table needs: the
other filters' effects stay measurable, and every report names the rules it could not apply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class Rule:
    """``statistic <= threshold`` or the clip is dropped.

    Attributes:
        key: the threshold's key in the filter's section; the rule bounds the statistic of the same key.
        default: the default threshold (``math.inf`` disables the rule).
        unit: unit shared by the statistic and the threshold.
        meaning: one line saying what a failure means.
        why: the justification of the default threshold (written into ``filters/defaults.toml``).
        filter: the filter's name (filled in by :class:`~filters.registry.Filter`).
    """

    key: str
    default: float
    unit: str
    meaning: str
    why: str = ""
    filter: str = ""

    role = "threshold"
    kind = float
    choices = None
    minimum = 0.0

    @property
    def name(self) -> str:
        """``"<filter>.<key>"``: how grids, configurations and decisions name the rule."""
        return f"{self.filter}.{self.key}"

    @property
    def column(self) -> str:
        """The statistics column the rule bounds: :attr:`name`."""
        return self.name

    def fails(self, value: float | np.ndarray, threshold: float) -> bool | np.ndarray:
        """True where ``value`` exceeds ``threshold`` (or is NaN); vectorised over arrays of values."""
        result = ~(np.asarray(value, dtype=np.float64) <= threshold)
        return bool(result) if result.ndim == 0 else result
