"""Best / second marks: direction, ties at the displayed precision, null values."""

import pytest

from leaderboard.ranking import Mark, rank_marks

B, S = Mark.BEST, Mark.SECOND


def test_lower_is_better():
    assert rank_marks([3.0, 1.0, 2.0, 4.0], "lower", 3) == [None, B, S, None]


def test_higher_is_better():
    assert rank_marks([3.0, 1.0, 2.0], "higher", 3) == [B, None, S]


def test_ties_share_the_mark():
    assert rank_marks([1.0, 1.0, 2.0, 2.0, 3.0], "lower", 3) == [B, B, S, S, None]


def test_ties_at_displayed_precision():
    assert rank_marks([0.3201, 0.3199, 0.5], "lower", 3) == [B, B, S]


def test_null_never_marked():
    assert rank_marks([None, 2.0, None, 1.0], "lower", 3) == [None, S, None, B]
    assert rank_marks([None, None], "lower", 3) == [None, None]
    assert rank_marks([5.0, None], "lower", 3) == [B, None]


def test_bad_direction():
    with pytest.raises(ValueError):
        rank_marks([1.0], "sideways", 3)
