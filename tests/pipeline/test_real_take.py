"""The real BEAT2 take (tests/data/real/beat2, its own word alignment) built end to end with the stand-in body model
(:func:`beat2g1.demo.real_take_demo`): the filters keep what the paper keeps of BEAT2 (82 %), no clip is dropped for
sliding feet or self-collision, and each clip meets the retargeter's contact and smoothness figures beside the
``gmr`` preset's on the same clips."""

from __future__ import annotations

import pytest

from beat2g1.demo import REAL_TAKE, real_take_demo
from beat2g1.smplx import write_standin_body_model


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("real")
    return real_take_demo(tmp / "real_take", write_standin_body_model(tmp / "standin.npz"), REAL_TAKE, progress=False)


def test_real_take_keeps_at_least_80_percent_and_no_contact_or_collision_drop(real):
    built = real.build
    assert built.takes == 1 and built.clips == 6 and not built.quarantined
    assert built.kept >= 0.8 * built.clips, built.dropped
    assert not {name for names in built.dropped.values() for name in names} & {"foot_contact", "self_collision"}
    # The comparison retargets the same clips with the same preset: the same verdicts.
    assert real.presets["default"].kept == built.kept
    assert "kept by the default filters" in real.table.read_text()


def test_real_take_clips_hold_their_contacts_and_are_as_smooth_as_the_speaker(real):
    default, gmr = real.presets["default"].clips, real.presets["gmr"].clips
    for mine, theirs in zip(default, gmr, strict=True):
        report, contacts = mine.report, mine.report.contacts
        assert contacts["min_sole_height_m"] >= -0.002
        assert contacts["planted_sole_height_p50_m"] <= 0.003 and contacts["planted_sole_height_p90_m"] <= 0.010
        assert contacts["planted_sole_speed_p90_m_s"] <= 0.02
        assert contacts["c_slide_m_s"] <= min(contacts["subject_c_slide_m_s"],
                                              0.5 * theirs.report.contacts["c_slide_m_s"])
        assert contacts["joint_jerk_rad_s3"] <= min(contacts["subject_joint_jerk_rad_s3"],
                                                     theirs.report.contacts["joint_jerk_rad_s3"])
        assert contacts["body_jerk_p99_m_s3"] <= 2.0 * contacts["subject_body_jerk_p99_m_s3"]
        assert max(contacts["knee_high_frequency_excess"]) <= 0.005
        assert max(contacts["knee_at_stop_share"]) <= 0.05
        assert report.penetration_frames == 0
        # Balance (v4): the ZMP inside the planted feet on at least 95 % of the frames (the target), beyond
        # that only where the plan says why not (filters/balance.py); measured 0-0.022 there, 0.058-0.092 elsewhere.
        assert mine.statistics["balance.zmp_outside_share"] <= 0.10
        balance = report.balance
        assert balance["pelvis_deviation_m"][2] <= 0.10 and balance["infeasible_frames"] == 0
        if mine.statistics["balance.zmp_outside_share"] > 0.05:
            assert balance["left_frames"] > 0 and balance["fallbacks"]
        assert report.target_error_mean_reached_m <= 0.005 and report.target_error_p95_reached_m <= 0.010
