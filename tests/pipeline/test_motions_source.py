"""``beat2g1 build --motions``: a folder of SMPL-X parameter files as a dataset source beside BEAT2."""

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from beat2g1.cli import main
from beat2g1.dataset import load_manifest, open_dataset, verify
from beat2g1.errors import ConfigurationError
from beat2g1.pipeline import SILENT_AUDIO, BuildConfig, MotionsConfig, MotionsSource, SplitConfig, build, dry_run
from beat2g1.pipeline.motions import plan_windows, take_id
from beat2g1.segment import SegmentConfig
from beat2g1.smplx import Y_UP_TO_Z_UP, load_body_model, rest_joints, write_standin_body_model
from tests.pipeline.helpers import digests

PHUMA = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"
CONFIG = BuildConfig(segment=SegmentConfig(max_clip_frames=100))  # PHUMA's 146 frames make two windows


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """subjA/kick.npy (146 frames), subjB/kick zup.npz (AMASS, Z-up, declared 60 fps: 73 frames at 30),
    subjB/short.npy (45 frames: one clip), subjB/tiny.npy (20 frames: too short), subjB/broken.npz."""
    root = tmp_path_factory.mktemp("motions")
    body = write_standin_body_model(tmp_path_factory.mktemp("body") / "standin.npz")
    (root / "subjA").mkdir()
    (root / "subjB").mkdir()
    shutil.copy(PHUMA, root / "subjA" / "kick.npy")
    raw = np.load(PHUMA)
    np.save(root / "subjB" / "short.npy", raw[:45])
    np.save(root / "subjB" / "tiny.npy", raw[:20])
    (root / "subjB" / "broken.npz").write_bytes(b"not a zip")
    pelvis = rest_joints(load_body_model(body), np.zeros(16))[0]
    poses = np.zeros((len(raw), 156))
    poses[:, :3] = (Rotation.from_matrix(Y_UP_TO_Z_UP) * Rotation.from_rotvec(raw[:, 3:6])).as_rotvec()
    poses[:, 3:66] = raw[:, 6:69]
    np.savez(root / "subjB" / "kick zup.npz", poses=poses, trans=(raw[:, :3] + pelvis) @ Y_UP_TO_Z_UP.T - pelvis,
             betas=np.zeros(16), mocap_framerate=np.array(60.0))
    return root, body


@pytest.fixture(scope="module")
def built(folder, tmp_path_factory):
    root, body = folder
    out = tmp_path_factory.mktemp("dataset")
    return out, build(MotionsSource(root), out, str(body), CONFIG, workers=1, progress=False)


def test_windows_and_take_ids():
    assert plan_windows(146, 100) == [(0, 73), (73, 146)]
    assert plan_windows(600, 600) == [(0, 600)] and plan_windows(601, 600) == [(0, 300), (300, 601)]
    assert plan_windows(1801, 600) == [(0, 450), (450, 900), (900, 1351), (1351, 1801)]
    assert take_id("ACCAD/Male 1/B3 - walk.npz") == "ACCAD_Male_1_B3_-_walk"


def test_build_from_parameter_files(folder, built):
    root, _ = folder
    out, report = built
    assert report.takes == 5 and report.clips == 4
    assert report.ran == {"segment": 3, "retarget": 4, "statistics": 4}
    quarantined = {q["item"]: q for q in report.quarantined}
    assert set(quarantined) == {"subjB_tiny", "subjB_broken"}
    assert quarantined["subjB_tiny"]["error_type"] == "ClipTooShortError"
    assert "has 20 frames" in quarantined["subjB_tiny"]["message"]
    assert quarantined["subjB_broken"]["error_type"] == "ParamsFileError"
    assert verify(out) == []
    manifest = load_manifest(out)
    assert manifest.stage_configs["source"] == {"kind": "smplx-params", "version": 1, "up_axis": None, "fps": None,
                                                "min_frames": 32, "audio": SILENT_AUDIO}
    assert manifest.split == {"method": "speakers", "val_speakers": ["subjB"], "train_speakers": ["subjA"]}
    run = json.loads((out / "run_report.json").read_text())
    assert sorted(q["item"] for q in run["quarantined"]) == ["subjB_broken", "subjB_tiny"]
    expected = {"subjA_kick-000000": (0, 73), "subjA_kick-000073": (73, 146), "subjB_kick_zup-000000": (0, 73),
                "subjB_short-000000": (0, 45)}
    paths = {"subjA_kick": "subjA/kick.npy", "subjB_kick_zup": "subjB/kick zup.npz", "subjB_short": "subjB/short.npy"}
    clips = {c.clip_id: c for c in open_dataset(out)}
    assert set(clips) | set(report.dropped) == set(expected) and clips  # the filters drop some (a vigorous kick)
    for clip_id, clip in clips.items():
        assert (clip.start_frame, clip.end_frame) == expected[clip_id] and clip.num_frames == np.diff(expected[clip_id])
        assert clip.emotion == "unknown" and clip.transcript == "" and clip.words == ()
        assert not clip.audio.samples.any() and clip.audio.duration == pytest.approx(clip.duration, abs=1e-4)
        assert clip.provenance["audio"] == SILENT_AUDIO and clip.provenance["source"]["path"] == paths[clip.take]
        assert clip.split == ("val" if clip.speaker == "subjB" else "train")
    # Every clip's JSON in the segment cache (kept or dropped) carries its source record.
    cached = {p.stem: json.loads(p.read_text()) for p in (out / "cache" / "segment").glob("*/*/*-0000*.json")}
    assert set(cached) == set(expected)
    assert cached["subjB_kick_zup-000000"]["source"] | {"sha256": ""} == {
        "path": "subjB/kick zup.npz", "sha256": "", "format": "amass-npz", "up_axis": "z",
        "up_axis_from": "file format", "source_fps": 60.0, "fps_from": "file", "joint_layout": "smplh-52",
        "zeroed": ["jaw", "eyes"], "betas_from": "file", "num_betas": 16, "source_frames": 146, "frames": 73,
        "fps": 30, "version": 1}
    assert cached["subjA_kick-000073"]["source"]["sha256"] == hashlib.sha256(PHUMA.read_bytes()).hexdigest()


def test_rebuild_is_cached_and_byte_identical(folder, built, tmp_path):
    root, body = folder
    out, _ = built
    before = digests(out)
    again = build(MotionsSource(root), out, str(body), CONFIG, workers=1, progress=False)
    assert again.ran == {} and digests(out) == before
    moved = tmp_path / "copy"  # the same files elsewhere: relative paths only, so the same cache keys and bytes
    shutil.copytree(root, moved)
    shutil.copytree(out / "cache", tmp_path / "out" / "cache")
    elsewhere = build(MotionsSource(moved), tmp_path / "out", str(body), CONFIG, workers=1, progress=False)
    assert elsewhere.ran == {} and digests(tmp_path / "out") == before


def test_loader_flags_and_window_config_are_in_the_cache_key(folder, built):
    root, body = folder
    out, _ = built
    same = dry_run(MotionsSource(root), out, str(body), CONFIG)[-1]
    assert "segment cached 3, segment run 2" in same and "retarget cached 4" in same  # failures are not cached
    flagged = dry_run(MotionsSource(root, MotionsConfig(fps=30.0)), out, str(body), CONFIG)[-1]
    assert "segment run 5" in flagged and "segment cached" not in flagged
    windows = dry_run(MotionsSource(root), out, str(body), BuildConfig(segment=SegmentConfig(max_clip_frames=120)))[-1]
    assert "segment run 5" in windows


def test_split_rules_for_parameter_files(folder, tmp_path):
    root, _ = folder
    source = MotionsSource(root)
    takes = source.discover().takes
    splits, info = SplitConfig(held_out=("subjA",)).assign(takes, source)
    assert info["val_speakers"] == ["subjA"] and splits["subjA_kick"] == "val" and splits["subjB_short"] == "train"
    with pytest.raises(ConfigurationError, match="speaker 'nobody' is not a speaker of the source"):
        SplitConfig(held_out=("nobody",)).assign(takes, source)
    flat = tmp_path / "flat"
    flat.mkdir()
    shutil.copy(PHUMA, flat / "a.npy")
    shutil.copy(PHUMA, flat / "b.npy")
    splits, info = SplitConfig().assign(*_takes(flat))
    assert splits == {"a": "train", "b": "train"} and info["val_speakers"] == [] and "nothing is held out" in info[
        "note"]
    from beat2g1.beat2 import SplitFileError

    with pytest.raises(SplitFileError, match=r"train_test_split\.csv: file: does not exist"):
        SplitConfig(method="csv").assign(*_takes(flat))
    (flat / "train_test_split.csv").write_text("id,type\na,val\n")
    splits, info = SplitConfig(method="csv").assign(*_takes(flat))
    assert splits == {"a": "val", "b": "unlisted"} and info == {"method": "csv"}
    (flat / "train_test_split.csv").write_text("id,type\na,holdout\n")
    with pytest.raises(SplitFileError, match="line 2: type: 'holdout'"):
        SplitConfig(method="csv").assign(*_takes(flat))


def _takes(folder):
    source = MotionsSource(folder)
    return source.discover().takes, source


def test_build_cli_takes_motions(folder, built, capsys):
    root, body = folder
    out, _ = built
    assert main(["build", "--motions", str(root), "--out", str(out), "--body-model", str(body), "--dry-run"]) == 0
    assert "summary: " in capsys.readouterr().out
    assert main(["build", "--beat2", str(root), "--fps", "60", "--out", str(out), "--body-model", str(body)]) == 2
    assert "--fps: describe SMPL-X parameter files: use them with --motions, not --beat2" in capsys.readouterr().err
