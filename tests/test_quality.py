"""The quality filters on the sample corpus: every deliberately bad take is dropped for its reason, the kinematically
clean but physically infeasible one (a sustained lean) by its filter alone, and the one the retargeter makes feasible
(too-fast wrists, slowed to the motor table's speeds) is kept."""

from collections import defaultdict

from beat2g1.dataset import open_dataset
from beat2g1.sample import MOTION_DEFECTS, PHYSICAL_DEFECTS
from filters import StatisticsTable, decide


def test_bad_takes_dropped_for_the_right_reason_and_clean_takes_kept(demo_run):
    out, result = demo_run
    table = StatisticsTable.read_parquet(out / "dataset" / "statistics.parquet")
    by_take = defaultdict(list)
    for i in range(len(table)):
        decision = decide(table.row(i), table.config)
        by_take[decision.clip_id.split("-")[0]].append(decision)
    assert set(result.build.dropped) == {d.clip_id for ds in by_take.values() for d in ds if not d.keep}
    for take, decisions in by_take.items():
        if take not in MOTION_DEFECTS:
            assert all(d.keep for d in decisions), (take, [d.failed_filters for d in decisions if not d.keep])
            continue
        kind, expected, _ = MOTION_DEFECTS[take]
        if expected is None:  # made feasible by the retargeter (its joint speed limits)
            assert all(d.keep for d in decisions), (take, kind, [d.failed_filters for d in decisions])
        elif kind == "length_mismatch":  # only the clip that straddles the motion's early end
            dropped = [d for d in decisions if not d.keep]
            assert len(dropped) == 1 and dropped[0].failed_filters == ("duration",)
        elif kind in PHYSICAL_DEFECTS:  # kinematically clean: no other filter may see anything
            assert all(d.failed_filters == (expected,) for d in decisions), (take, kind)
        else:
            assert all(not d.keep and expected in d.failed_filters for d in decisions), (take, kind)
    kept = {clip.clip_id for clip in open_dataset(out / "dataset")}
    assert kept == {d.clip_id for ds in by_take.values() for d in ds if d.keep}


def test_every_failure_names_statistic_and_threshold(demo_run):
    out, _ = demo_run
    table = StatisticsTable.read_parquet(out / "dataset" / "statistics.parquet")
    failures = [f for i in range(len(table)) for f in decide(table.row(i), table.config).failures]
    assert failures and all(f.value > f.threshold for f in failures)
    assert {f.filter for f in failures} >= {"self_collision", "foot_contact", "high_frequency", "duration"}


def test_kept_clips_keep_their_feet_on_the_ground(demo_run):
    # Contact preservation of the sample corpus's kept clips (issue 14's figures; the run report keeps them).
    out, result = demo_run
    for clip in open_dataset(out / "dataset"):  # the subject's contacts are stored with every clip
        assert clip.foot_contacts.shape == (clip.num_frames, 4) and clip.foot_contacts.any()
    contacts = result.build.contacts
    assert contacts["sole h p50 (mm)"] <= 3.0 and contacts["sole h p90 (mm)"] <= 10.0
    assert contacts["sole v p90 (cm/s)"] <= 2.0 and contacts["C-Slide (m/s)"] <= 0.03
    assert contacts["knee stop L (%)"] <= 5.0 and contacts["knee stop R (%)"] <= 5.0
