import dataclasses
import json

import numpy as np
import pytest

from filters import (
    Decision,
    StatisticsTable,
    all_rules,
    clip_row,
    config_from_dict,
    decide,
    decide_table,
    rule_fail_masks,
)
from filters.synthetic import HAND_IN_TORSO, gesture_motion, standing_motion, with_joints
from tests.filters.conftest import clip_of


@pytest.fixture(scope="module")
def rows(robot, config):
    """Statistics of four clips (computed once): clean, hand in torso, 7-frame audio mismatch, jittery."""
    clean = gesture_motion(120, seed=1, robot=robot)
    torso = with_joints(standing_motion(60, robot), HAND_IN_TORSO, robot=robot)
    q = clean.q.copy()
    q[:, robot.joint_index("right_elbow_joint")] += 0.08 * np.sin(2 * np.pi * 11.0 * np.arange(120) / 30.0)
    jitter = dataclasses.replace(clean, q=q)
    clips = [("clean", clean, clean.duration), ("torso", torso, torso.duration),
             ("short_audio", clean, clean.duration - 7 / 30), ("jitter", jitter, jitter.duration)]
    return [clip_row(name, "1", "train", clip_of(motion, robot, audio), config) for name, motion, audio in clips]


def test_decisions_name_every_failed_rule(rows, config):
    decisions = {row["clip_id"]: decide(row, config) for row in rows}
    assert decisions["clean"].keep and decisions["clean"].failures == ()
    assert decisions["torso"].failed_filters == ("self_collision",)
    failure = decisions["torso"].failures[0]
    assert failure.rule == "self_collision.max_depth_m" and failure.statistic == "self_collision.max_depth_m"
    assert failure.value > failure.threshold == config.self_collision.max_depth_m and failure.unit == "m"
    assert [f.rule for f in decisions["short_audio"].failures] == ["duration.frame_difference"]
    assert decisions["short_audio"].failures[0].value == pytest.approx(7.0)
    assert "high_frequency" in decisions["jitter"].failed_filters
    assert decisions["clean"].config_sha256 == config.sha256
    assert decisions["clean"].parameters["high_frequency.cutoff_hz"] == 6.0


def test_changing_a_threshold_changes_decisions_without_recomputing(rows, config, robot):
    torso = rows[1]
    loose = config.with_thresholds({"self_collision.max_depth_m": 0.1})
    assert not decide(torso, config).keep and decide(torso, loose).keep
    strict = config.with_thresholds({"duration.frame_difference": 0.0})
    assert decide(rows[0], config).keep == (rows[0]["duration.frame_difference"] <= 1.0)
    assert decide(rows[0], strict).keep == (rows[0]["duration.frame_difference"] == 0.0)
    table = StatisticsTable.from_rows(rows, config, robot.asset.sha256)
    for cfg in (config, loose, strict):
        keep, failed = decide_table(table, cfg)
        assert keep.tolist() == [decide(row, cfg).keep for row in rows]
        for name, mask in failed.items():
            assert mask.tolist() == [name in decide(row, cfg).failed_filters for row in rows]
    masks = rule_fail_masks(table, loose)
    assert not masks["self_collision.max_depth_m"][1]


def test_decision_json_round_trip(rows, config):
    decision = decide(rows[1], config)
    text = decision.to_json()
    data = json.loads(text)                                         # strict JSON: inf thresholds as strings
    assert data["thresholds"]["self_collision.collision_fraction"] == "inf"
    assert data["failures"][0]["rule"] == "self_collision.max_depth_m"
    assert Decision.from_json(text) == decision


def test_refuses_statistics_computed_with_other_parameters(rows, config, robot):
    other = config_from_dict({"version": 1, "high_frequency": {"cutoff_hz": 8.0}}, "other")
    with pytest.raises(ValueError, match=r"computed with high_frequency\.cutoff_hz = 6\.0.*has 8\.0"):
        decide(rows[0], other)
    table = StatisticsTable.from_rows(rows, config, robot.asset.sha256)
    with pytest.raises(ValueError, match="recompute the statistics"):
        decide_table(table, other)
    partial = {k: v for k, v in rows[0].items() if k != "foot_contact.contact_speed_m_s"}
    with pytest.raises(ValueError, match="not recorded"):
        decide(partial, config)


def test_a_missing_statistic_is_not_evaluated_and_said_so(rows, config):
    """A row cached before a rule existed: the rule neither keeps nor drops the clip, the decision names it."""
    missing = {k: v for k, v in rows[0].items() if k != "smoothness.jerk_p99_m_s3"}
    strict = config.with_thresholds({"smoothness.jerk_p99_m_s3": 0.0})
    decision = decide(missing, strict)
    assert decision.not_evaluated == ("smoothness.jerk_p99_m_s3",) and "smoothness" not in decision.failed_filters
    assert json.loads(decision.to_json())["not_evaluated"] == ["smoothness.jerk_p99_m_s3"]
    assert Decision.from_json(decision.to_json()) == decision
    assert "not_evaluated" not in json.loads(decide(rows[0], config).to_json())  # unchanged for complete rows
    # A whole filter absent (its parameters too): its parameters are not asked for.
    without = {k: v for k, v in rows[0].items() if not k.startswith("foot_contact.")}
    assert decide(without, config).not_evaluated == tuple(r.name for r in all_rules() if r.filter == "foot_contact")


def test_nan_statistic_fails(rows, config):
    row = dict(rows[0], **{"smoothness.jerk_mean_m_s3": float("nan")})
    decision = decide(row, config)
    assert [f.rule for f in decision.failures] == ["smoothness.jerk_mean_m_s3"]
    assert json.loads(decision.to_json())["failures"][0]["value"] == "nan"
