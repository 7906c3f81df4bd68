"""Scoring: intervals in closed form, ground truth at every zero point, representation invariance, determinism."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from beat2g1.motion import encode
from beat2g1.robot import JOINT_NAMES, ROBOT_NAME
from benchmark.baselines.simple import (
    REFERENCE_ROWS,
    loop_to_length,
    speech_energy,
    write_ground_truth,
    write_mean_pose,
    write_random_clip,
)
from benchmark.metrics import fixed_base_positions
from benchmark.scoring import (
    BENCHMARK_VERSION,
    METRIC_SET,
    PreviewConfig,
    ScoreConfig,
    ScoreError,
    cluster_bootstrap,
    cluster_weights,
    entry_slug,
    percentile_interval,
    prepare_reference,
    score_submission,
    score_to_file,
    subset_interval,
)
from benchmark.submission import SubmissionInfo, write_submission


class WindowStatistics:
    """A stand-in FGD encoder for these tests: per-window mean and spread of the fixed-base body positions."""

    window, hop = 32, 16

    def record(self) -> dict:
        return {"sha256": "f" * 64, "version": 1, "window_frames": self.window, "hop_frames": self.hop,
                "latent_dim": 12, "trained_on": {"manifest_sha256": "0" * 64, "split": "train"}, "recipe": {}}

    def features(self, motions, robot=None, positions=None) -> np.ndarray:
        rows = []
        for number, motion in enumerate(motions):
            fixed = fixed_base_positions(motion, robot) if positions is None else positions[number]
            x = fixed[:, [13, 20, 27]].reshape(motion.num_frames, -1)  # torso, wrists
            for start in range(0, motion.num_frames - self.window + 1, self.hop):
                part = x[start:start + self.window]
                rows.append(np.concatenate([part.mean(axis=0)[:6], part.std(axis=0)[:6]]))
        return np.asarray(rows).reshape(-1, 12)

    def stream(self, robot=None):
        return WindowStatisticsStream(self, robot)


class WindowStatisticsStream:
    """:meth:`benchmark.fgd.FGDEncoder.stream`'s interface for the stand-in: its features, one motion at a time."""

    def __init__(self, encoder, robot):
        self.encoder, self.robot, self.parts, self.windows = encoder, robot, [], []

    def add(self, motion, positions=None, name="motion"):
        self.parts.append(self.encoder.features([motion], self.robot, None if positions is None else [positions]))
        self.windows.append(len(self.parts[-1]))

    def finish(self):
        return np.concatenate(self.parts) if self.parts else np.empty((0, 12))


FAST = ScoreConfig(bootstrap_resamples=200, fgd_subset_repeats=20)


# --- intervals ---------------------------------------------------------------------------------------------

def test_cluster_weights_draw_whole_clusters():
    clusters = np.array(["a", "a", "b", "c", "c", "c"])
    weights = cluster_weights(clusters, resamples=500, seed=1)
    assert weights.shape == (500, 6)
    # clips of one take always share a weight, and each resample draws 3 takes
    assert np.all(weights[:, 0] == weights[:, 1]) and np.all(weights[:, 3] == weights[:, 5])
    draws = weights[:, [0, 2, 3]]
    assert np.all(draws.sum(axis=1) == 3)


def test_bootstrap_of_a_constant_is_that_constant_and_ratio_interval_brackets_the_mean():
    clusters = np.repeat(np.arange(8), 3)
    frames = np.arange(1, 25, dtype=float)
    constant = cluster_bootstrap(clusters, {"num": 2.5 * frames, "den": frames}, lambda s: s["num"] / s["den"])
    assert constant == pytest.approx((2.5, 2.5))
    values = np.random.default_rng(0).normal(1.0, 0.1, 24)
    low, high = cluster_bootstrap(clusters, {"num": values * frames, "den": frames}, lambda s: s["num"] / s["den"])
    mean = (values * frames).sum() / frames.sum()
    assert low < mean < high and high - low < 0.2


def test_percentile_and_subset_intervals():
    assert percentile_interval(np.array([np.nan, np.nan])) is None
    assert percentile_interval(np.arange(101.0)) == pytest.approx((2.5, 97.5))
    assert subset_interval(5, lambda idx: float(len(idx)), size=3, repeats=10) == (3.0, 3.0)
    assert subset_interval(5, lambda idx: 0.0, size=6) is None


def test_entry_slug():
    assert entry_slug("SGDiT (demo size)") == "sgdit-demo-size"
    assert entry_slug("<script>") == "script"
    assert entry_slug("***") == "entry"


# --- scoring ------------------------------------------------------------------------------------------------

def test_ground_truth_has_every_gap_at_zero(tmp_path, dataset, reference):
    write_ground_truth(dataset, tmp_path / "gt")
    result = score_submission(tmp_path / "gt", reference, WindowStatistics(), FAST, kind="reference")
    metrics = result.record["metrics"]
    assert list(metrics) == list(METRIC_SET.keys())
    for key in ("delta_div", "delta_ba", "delta_jerk"):
        assert metrics[key]["value"] == pytest.approx(0.0, abs=1e-12), key
    assert metrics["fgd"]["value"] == pytest.approx(0.0, abs=1e-6)
    assert metrics["mm"]["value"] is None and "20 samples" in metrics["mm"]["note"]
    assert metrics["ms_per_frame"]["value"] is None and "timed-run" in metrics["ms_per_frame"]["note"]
    stats = result.record["statistics"]
    assert stats["prediction"] == stats["reference"]
    assert result.record["coverage"]["complete"] and result.record["coverage"]["fraction"] == 1.0
    assert 0.0 <= metrics["foot_error"]["value"] < 0.01  # the dataset is canonicalised onto the ground


def test_qpos_and_frames39_submissions_score_the_same(tmp_path, dataset, reference):
    """The same motion, once as qpos and once as its 39-D frames, gives the same numbers."""
    clips = list(dataset.split("val"))
    common = dict(method="same motion", authors=("t",), robot=ROBOT_NAME, joint_order=JOINT_NAMES, fps=30,
                  samples_per_input=1, seeds=(0,), training_data="test")
    moved = {}
    for clip in clips:  # a motion that is not the reference: the arms shifted, the base kept
        qpos = clip.qpos.copy()
        qpos[:, 7 + 15] += 0.2 * np.sin(np.arange(len(qpos)) / 7.0)
        moved[clip.clip_id] = qpos
    write_submission(tmp_path / "qpos", SubmissionInfo(representation="qpos", **common),
                     {c: [q] for c, q in moved.items()})
    write_submission(tmp_path / "f39", SubmissionInfo(representation="frames39", **common),
                     {c: [encode(q[:, :3], q[:, 3:7], q[:, 7:])] for c, q in moved.items()})
    a = score_submission(tmp_path / "qpos", reference, WindowStatistics(), FAST).record["metrics"]
    b = score_submission(tmp_path / "f39", reference, WindowStatistics(), FAST).record["metrics"]
    for key in ("fgd", "delta_div", "delta_ba", "delta_jerk", "foot_error", "contact_sliding"):
        assert a[key]["value"] == pytest.approx(b[key]["value"], rel=1e-6, abs=1e-9), key
    assert a["delta_div"]["value"] > 1e-3  # the shifted arm is seen


def test_baselines_rank_sensibly_and_mm_needs_twenty_samples(tmp_path, dataset, reference):
    write_mean_pose(dataset, tmp_path / "mean")
    write_random_clip(dataset, tmp_path / "random")
    mean = score_submission(tmp_path / "mean", reference, WindowStatistics(), FAST).record
    rand = score_submission(tmp_path / "random", reference, WindowStatistics(), FAST).record
    assert mean["metrics"]["mm"]["value"] == 0.0  # 20 identical samples
    assert rand["metrics"]["mm"]["value"] > 0.1
    assert mean["statistics"]["prediction"]["div"] == pytest.approx(0.0, abs=1e-9)  # a still pose
    assert mean["metrics"]["delta_div"]["value"] > rand["metrics"]["delta_div"]["value"]
    assert mean["metrics"]["fgd"]["value"] > rand["metrics"]["fgd"]["value"]
    low, high = rand["metrics"]["delta_div"]["interval"]
    assert low <= high and "cluster bootstrap over takes" in rand["metrics"]["delta_div"]["interval_method"]


def test_partial_coverage_scores_the_submitted_clips_against_the_same_references(tmp_path, dataset, reference):
    write_ground_truth(dataset, tmp_path / "gt")
    clip_ids = sorted(p.name for p in (tmp_path / "gt" / "motions").iterdir())
    for clip_id in clip_ids[len(clip_ids) // 2:]:
        shutil.rmtree(tmp_path / "gt" / "motions" / clip_id)
    record = score_submission(tmp_path / "gt", reference, WindowStatistics(), FAST).record
    assert record["coverage"]["clips_scored"] == len(clip_ids) // 2 and not record["coverage"]["complete"]
    assert record["metrics"]["delta_div"]["value"] == pytest.approx(0.0, abs=1e-12)


def test_invalid_submission_is_refused_with_every_error(tmp_path, dataset, reference):
    write_mean_pose(dataset, tmp_path / "bad")
    first = sorted((tmp_path / "bad" / "motions").iterdir())[0]
    np.save(first / "0.npy", np.full((10, 39), np.nan))
    (tmp_path / "bad" / "motions" / "not_a_clip").mkdir()
    with pytest.raises(ScoreError) as error:
        score_submission(tmp_path / "bad", reference, WindowStatistics(), FAST)
    assert "E_NONFINITE" in str(error.value) and "E_UNKNOWN_CLIP" in str(error.value)


def test_result_files_are_reproducible_byte_for_byte(tmp_path, dataset, reference):
    write_random_clip(dataset, tmp_path / "random")
    paths = []
    for run in ("a", "b"):
        out = tmp_path / run / "random-clip.json"
        score_to_file(tmp_path / "random", reference, WindowStatistics(), out, FAST, previews=1, entry_id="random-clip",
                      preview_config=PreviewConfig(seconds=0.3, fps=10.0, width=128, height=72))
        paths.append(out)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    record = json.loads(paths[0].read_text())
    table = pq.read_table(paths[0].parent / record["per_clip"]["file"])
    assert table.num_rows == record["coverage"]["clips_scored"]
    assert {"clip_id", "take", "div", "ref_div", "ba", "ref_ba", "jerk", "ref_jerk", "mm"} <= set(table.column_names)
    from leaderboard.schema import validate as check_result_schema

    assert check_result_schema(record) == []  # what the leaderboard accepts
    (preview,) = record["previews"]
    assert (paths[0].parent / preview["file"]).read_bytes()[4:8] == b"ftyp"  # an mp4, with its poster and length
    assert (paths[0].parent / preview["poster"]).read_bytes()[:3] == b"\xff\xd8\xff" and preview["frames"] == 3


def test_reference_rows_are_valid_submissions(tmp_path, dataset):
    from benchmark.submission import validate

    for name, (writer, _) in REFERENCE_ROWS.items():
        writer(dataset, tmp_path / name)
        report = validate(tmp_path / name, dataset)
        assert report.ok, (name, report.to_text())


def test_baseline_helpers():
    frames = np.arange(5.0)[:, None]
    assert loop_to_length(frames, 7, 3)[:, 0].tolist() == [3, 4, 0, 1, 2, 3, 4]


def test_speech_energy_follows_loudness(dataset):
    clip = next(iter(dataset.split("val")))
    energy = speech_energy(clip)
    assert energy.shape == (clip.num_frames,) and energy.min() >= 0.0 and energy.max() <= 1.0
    assert energy.max() == 1.0 and energy.std() > 0.05


def test_smplx_submission_is_retargeted_and_scored_with_its_config_recorded(tmp_path, demo_run, dataset, reference):
    """Human-motion predictions in BEAT2's npz layout enter through the toolkit's own retargeter."""
    from beat2g1.beat2 import Beat2Motion, save_motion
    from beat2g1.retarget import Retargeter, preset
    from beat2g1.sample import BODY_MODEL_FILE
    from beat2g1.smplx import load_body_model

    info = SubmissionInfo(method="EMAGE-like + beat2g1 retargeting", authors=("t",), robot=ROBOT_NAME,
                          joint_order=JOINT_NAMES, fps=30, representation="smplx", samples_per_input=1, seeds=(0,),
                          training_data="test")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "submission.json").write_text(json.dumps(info.to_dict()))
    clips = list(dataset.split("val"))[:2]
    for clip in clips:
        frames = clip.num_frames
        poses = np.zeros((frames, 165), np.float32)
        poses[:, 16 * 3 + 2] = -1.2 + 0.3 * np.sin(np.arange(frames) / 5.0)  # left shoulder: arm down, waving
        poses[:, 17 * 3 + 2] = 1.2
        motion = Beat2Motion(poses=poses, trans=np.zeros((frames, 3)), betas=np.zeros(300, np.float32),
                             expressions=np.zeros((frames, 100)), mocap_frame_rate=30, model="smplx2020",
                             gender="neutral")
        save_motion(tmp_path / "sub" / "motions" / clip.clip_id / "0.npz", motion)
    with pytest.raises(ScoreError, match="body model"):
        score_submission(tmp_path / "sub", reference, WindowStatistics(), FAST)
    body_model = load_body_model(demo_run[0] / "sample" / BODY_MODEL_FILE)
    retargeter = Retargeter(body_model, preset("default"))
    record = score_submission(tmp_path / "sub", reference, WindowStatistics(), FAST, retargeter=retargeter).record
    assert record["coverage"]["clips_scored"] == 2
    retarget = record["entry"]["retarget"]
    assert retarget["preset"] == "default" and len(retarget["config_sha256"]) == 64
    assert record["metrics"]["delta_div"]["value"] is not None and record["metrics"]["foot_error"]["value"] < 0.05


# --- benchmark v2: physical feasibility, BA windows, bad input ----------------------------------------------

def test_ground_truth_scores_the_physical_metrics_as_its_reference(tmp_path, dataset, reference):
    """Both physical metrics are scored with their interval, the reference's share recorded beside them (for
    ground truth: the same number) and the dynamics configuration in their parameters."""
    from beat2g1.dynamics import DynamicsConfig

    write_ground_truth(dataset, tmp_path / "gt")
    result = score_submission(tmp_path / "gt", reference, WindowStatistics(), FAST, kind="reference")
    record, table = result.record, result.per_clip
    assert record["benchmark_version"] == BENCHMARK_VERSION >= 2
    for key, weight in (("zmp_outside", "zmp_frames"), ("over_limit", "limit_frames")):
        metric = record["metrics"][key]
        assert metric["group"] == "physical" and 0.0 <= metric["value"] <= 1.0, key
        assert record["statistics"]["reference"][key] == metric["value"] == record["statistics"]["prediction"][key]
        assert metric["interval"][0] <= metric["value"] <= metric["interval"][1]
        assert metric["parameters"]["friction_mu"] == DynamicsConfig().friction_mu
        shares = table.column(key).to_numpy()
        weights = table.column(weight).to_numpy()
        ok = np.isfinite(shares)
        assert metric["value"] == pytest.approx((shares[ok] * weights[ok]).sum() / weights[ok].sum())
        assert table.column(f"ref_{key}").to_pylist() == table.column(key).to_pylist()


def test_beat_alignment_reports_the_frames_it_leaves_out(tmp_path, dataset, reference):
    write_mean_pose(dataset, tmp_path / "mean")
    result = score_submission(tmp_path / "mean", reference, WindowStatistics(), FAST)
    ba, table = result.record["metrics"]["delta_ba"], result.per_clip
    frames = table.column("frames").to_numpy()
    valid = np.isfinite(table.column("ba").to_numpy()) & np.isfinite(table.column("ref_ba").to_numpy())
    used = np.where(valid, table.column("ba_frames").to_numpy(), 0).sum()
    p = ba["parameters"]
    assert (p["trim_policy"], p["min_frames"], p["version"]) == ("per clip", 135, 2)
    assert p["frames_scored"] == frames.sum() and p["frames_excluded"] == frames.sum() - used
    assert p["share_excluded"] == pytest.approx(p["frames_excluded"] / frames.sum(), abs=1e-6)
    assert p["clips_shorter_than_min"] == np.count_nonzero(frames < 135) and p["clips_without_ba"] >= \
        p["clips_shorter_than_min"]
    assert f"leaves out {p['frames_excluded']} of {p['frames_scored']} scored frames" in ba["note"]


def test_onsets_are_detected_on_each_clips_ba_window(dataset, reference):
    from benchmark.metrics import clip_onsets

    clip = max(dataset.split("val"), key=lambda c: c.num_frames)
    stored = reference.onsets[clip.clip_id]
    assert np.array_equal(stored, clip_onsets(clip.audio.samples, clip.audio.sample_rate, clip.num_frames, clip.fps))
    assert stored.size and stored.min() >= 2.0 and stored.max() < (clip.num_frames - 60) / clip.fps
    shorter = reference.onsets_for(clip.clip_id, clip.num_frames - 1)  # a prediction one frame short
    assert np.array_equal(shorter, clip_onsets(clip.audio.samples, clip.audio.sample_rate, clip.num_frames - 1,
                                               clip.fps))


def test_a_dataset_without_a_train_split_is_refused_by_name(tmp_path, dataset):
    """BA's speed normaliser is the train split's mean speed: a val-only dataset is a usage error, no traceback."""
    from beat2g1.dataset import build_manifest, load_manifest, write_manifest, write_shards

    out = tmp_path / "val-only"
    shards = write_shards(list(dataset.split("val")), out)
    manifest = load_manifest(dataset.root)
    write_manifest(out, build_manifest(out, shards, dataset_version=manifest.dataset_version,
                                       code_version=manifest.code_version,
                                       robot_asset_sha256=manifest.robot_asset_sha256,
                                       body_model_sha256=manifest.body_model_sha256,
                                       stage_configs=manifest.stage_configs, split=manifest.split))
    with pytest.raises(ScoreError, match=r"no 'train' split .*it has val"):
        prepare_reference(out, FAST)
    with pytest.raises(ScoreError, match=r"no 'test' split \(the evaluated split"):
        prepare_reference(dataset, ScoreConfig(split="test"))
