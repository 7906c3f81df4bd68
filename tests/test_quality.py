"""The quality filters on the sample corpus: every deliberately bad take is dropped for its reason."""

from collections import defaultdict

from beat2g1.sample import MOTION_DEFECTS


def test_bad_takes_dropped_for_the_right_reason_and_clean_takes_kept(demo_run):
    _, result = demo_run
    by_take = defaultdict(list)
    for decision in result.decisions:
        by_take[decision.clip_id.split("-")[0]].append(decision)
    assert not result.quarantined
    for take, decisions in by_take.items():
        if take not in MOTION_DEFECTS:
            assert all(d.keep for d in decisions), (take, [d.failed_filters for d in decisions if not d.keep])
            continue
        kind, expected, _ = MOTION_DEFECTS[take]
        if kind == "length_mismatch":  # only the clip that straddles the motion's early end
            dropped = [d for d in decisions if not d.keep]
            assert len(dropped) == 1 and dropped[0].failed_filters == ("duration",)
        else:
            assert all(not d.keep and expected in d.failed_filters for d in decisions), (take, kind)


def test_every_failure_names_statistic_and_threshold(demo_run):
    _, result = demo_run
    failures = [f for d in result.decisions for f in d.failures]
    assert failures and all(f.value > f.threshold for f in failures)
    assert {f.filter for f in failures} >= {"self_collision", "foot_contact", "high_frequency", "duration"}
