"""A rule: one stored statistic compared with one configured threshold.

Every rule has the same form, so that one clip (:func:`filters.decide.decide`) and a whole table
(:func:`filters.decide.decide_table`) are judged by the same declarations:

    the clip fails the rule  <=>  not (statistic <= threshold)

i.e. the statistic is an upper-bounded quantity (a depth, a speed, an energy share, a frame count);
a NaN statistic fails, even under a threshold of ``inf`` (which otherwise disables the rule): a
statistic that could not be computed is never taken as passing.  Each filter module lists its rules
in ``RULES``; the threshold's key in the configuration section is :attr:`Rule.key`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Rule:
    """``statistic <= threshold`` or the clip is dropped.

    Attributes:
        filter: filter (configuration section) name, e.g. ``"self_collision"``.
        key: threshold key in that section, e.g. ``"max_depth_m"``.
        column: statistic column it bounds, e.g. ``"self_collision.max_depth_m"``.
        unit: unit shared by the statistic and the threshold.
        meaning: one line saying what a failure means.
    """

    filter: str
    key: str
    column: str
    unit: str
    meaning: str

    @property
    def name(self) -> str:
        """``"<filter>.<key>"``: how grids and decisions name the rule."""
        return f"{self.filter}.{self.key}"

    def fails(self, value: float | np.ndarray, threshold: float) -> bool | np.ndarray:
        """True where ``value`` exceeds ``threshold`` (or is NaN); vectorised over arrays of values."""
        result = ~(np.asarray(value, dtype=np.float64) <= threshold)
        return bool(result) if result.ndim == 0 else result
