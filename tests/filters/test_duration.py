import pytest

from filters import decide
from filters.duration import statistics
from filters.statistics import clip_statistics
from tests.filters.conftest import clip_of, standing_with


@pytest.mark.parametrize(("frames", "audio", "difference"), [
    (300, 10.0, 0.0), (300, 301 / 30, 1.0), (300, 299 / 30, 1.0), (300, 10.1, 3.0), (90, 2.5, 15.0),
])
def test_known_lengths(robot, config, frames, audio, difference):
    stats = statistics(clip_of(standing_with(robot, frames), robot, audio), config.duration)
    assert stats["duration.motion_frames"] == frames
    assert stats["duration.frame_difference"] == pytest.approx(difference, abs=1e-9)


def test_one_frame_apart_is_kept_and_two_are_not(robot, config):
    row = clip_statistics(clip_of(standing_with(robot, 30), robot, 31 / 30), config)
    assert row["duration.frame_difference"] == 1.0 and decide(row, config).keep
    row = clip_statistics(clip_of(standing_with(robot, 30), robot, 32 / 30), config)
    assert [f.rule for f in decide(row, config).failures] == ["duration.frame_difference"]
