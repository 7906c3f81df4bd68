"""Stages of a long run: a line at each start and end, the wall times kept; a failure says so and propagates."""

import io

import pytest

from beat2g1.stages import StageLog


def test_a_stage_is_a_line_at_its_start_and_end_and_a_recorded_time():
    log = io.StringIO()
    stages = StageLog("demo", stream=log)
    with stages.stage("build"):
        pass
    with pytest.raises(KeyError), stages.stage("score"):
        raise KeyError("missing")
    lines = log.getvalue().splitlines()
    assert lines[:2] == ["[demo] build ...", f"[demo] build: {stages.times[0].seconds:.1f} s"]
    assert lines[2] == "[demo] score ..." and lines[3].startswith("[demo] score: failed after ")
    assert [t.name for t in stages.times] == ["build"] and stages.elapsed >= stages.times[0].seconds
    quiet = io.StringIO()
    with StageLog(enabled=False, stream=quiet).stage("x"):
        pass
    assert quiet.getvalue() == ""
