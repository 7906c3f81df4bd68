"""``beat2g1 filter``'s driver: the build's per-clip statistics function, the shared quarantine record."""

import json

import numpy as np

from filters import StatisticsTable, filter_folder, motion_statistics
from filters.synthetic import gesture_motion


def test_filter_folder_uses_the_statistics_stage_and_quarantines_like_the_build(tmp_path, robot, config):
    clips = tmp_path / "g1" / "clips"
    clips.mkdir(parents=True)
    motions = {f"c-{i}": gesture_motion(40, seed=i, robot=robot) for i in range(2)}
    for clip_id, motion in motions.items():
        np.savez(clips / f"{clip_id}.npz", qpos=motion.qpos, fps=np.float64(motion.fps))
        record = {"clip_id": clip_id, "speaker": "1", "split": None, "audio_seconds": motion.duration}
        (clips / f"{clip_id}.json").write_text(json.dumps({"clip": record}))
    (clips / "broken.json").write_text("{}")
    table, decisions, quarantined = filter_folder(tmp_path / "g1", tmp_path / "out", config, progress=False)
    [broken] = quarantined
    assert (broken.stage, broken.item, broken.error_type) == ("statistics", "broken", "ClipFileError")
    assert broken.message.startswith(f"{clips / 'broken.json'}: retargeted clip: cannot be read (KeyError: 'clip')")
    assert "Fix: re-run `beat2g1 retarget`" in broken.message
    assert [d.clip_id for d in decisions] == list(motions) and (clips / "c-0.decision.json").is_file()
    stored = StatisticsTable.read_parquet(tmp_path / "out" / "statistics.parquet")
    for i, (clip_id, motion) in enumerate(motions.items()):
        expected = motion_statistics(motion, motion.duration, config, robot)
        row = stored.row(i)
        assert row["clip_id"] == clip_id and row["split"] == ""
        assert {k: row[k] for k in expected} == expected
    assert len(table) == 2
