"""The real BEAT2 take (tests/data/real/beat2, its own word alignment) built end to end with the stand-in body model:
the filters keep what the paper keeps of BEAT2 (82 %), and no clip is dropped for sliding feet or self-collision."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beat2g1.pipeline import BuildConfig, SplitConfig, build
from beat2g1.smplx import write_standin_body_model

REAL_TAKE = Path(__file__).resolve().parents[1] / "data" / "real" / "beat2"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("real")
    body = write_standin_body_model(tmp / "standin.npz")
    return build(REAL_TAKE, tmp / "dataset", str(body), BuildConfig(split=SplitConfig(method="csv")),
                 workers=1, progress=False)


def test_real_take_keeps_at_least_80_percent_and_no_contact_or_collision_drop(built):
    assert built.takes == 1 and built.clips == 6 and not built.quarantined
    assert built.kept >= 0.8 * built.clips, built.dropped
    dropped_by = {name for names in built.dropped.values() for name in names}
    assert not dropped_by & {"foot_contact", "self_collision"}, built.dropped


def test_real_take_clips_hold_their_contacts_and_are_as_smooth_as_the_speaker(built):
    files = (built.out / "cache" / "retarget").rglob("report.json")
    reports = [json.loads(p.read_text())["retarget_report"] for p in files]
    assert len(reports) == built.clips
    for report in reports:
        contacts = report["contacts"]
        assert contacts["min_sole_height_m"] >= -0.002
        assert contacts["planted_sole_height_p50_m"] <= 0.003 and contacts["planted_sole_height_p90_m"] <= 0.010
        assert contacts["planted_sole_speed_p90_m_s"] <= 0.02
        assert contacts["c_slide_m_s"] <= contacts["subject_c_slide_m_s"]
        assert contacts["joint_jerk_rad_s3"] <= contacts["subject_joint_jerk_rad_s3"]
        assert contacts["body_jerk_p99_m_s3"] <= 2.0 * contacts["subject_body_jerk_p99_m_s3"]
        assert max(contacts["knee_high_frequency_excess"]) <= 0.005
        assert max(contacts["knee_at_stop_share"]) <= 0.05
        assert report["penetration_frames"] == 0
        assert report["target_error_mean_reached_m"] <= 0.005 and report["target_error_p95_reached_m"] <= 0.010
