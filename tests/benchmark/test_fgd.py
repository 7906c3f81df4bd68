"""The FGD encoder: skeleton mask, node features, windows, determinism, file format, training, FGD sanity."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json

import numpy as np
import pytest
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from beat2g1.command import build_parser, run_command_line
from beat2g1.dataset import MANIFEST_NAME, open_dataset
from beat2g1.errors import ConfigurationError
from beat2g1.hashing import file_sha256
from beat2g1.motion import RobotMotion
from benchmark.fgd import (
    OFFICIAL_ENCODER_KEY,
    EncoderConfig,
    SkeletonConv,
    TrainingRecipe,
    encoder_warning,
    load_encoder,
    neighbourhood_mask,
    node_features,
    num_windows,
    official_encoder_sha256,
    train_encoder,
    training_windows,
    tree_distances,
    windows,
)
from benchmark.fgd.encoder import _encode, _window_statistics
from benchmark.metrics import fixed_base_positions, frechet_distance, gaussian
from tests.conftest import random_motion

SMALL = EncoderConfig(channels=(4, 8, 8))  # the default feature space but fewer channels: fast to train
TINY = TrainingRecipe(epochs=2, batch_size=32, hop_frames=16, lr=5e-3)


@pytest.fixture(scope="module")
def dataset_dir(demo_run):
    out, _ = demo_run
    return out / "dataset"


@pytest.fixture(scope="module")
def trained(dataset_dir, tmp_path_factory):
    path = tmp_path_factory.mktemp("fgd") / "encoder.safetensors"
    return path, train_encoder(dataset_dir, path, SMALL, TINY, progress=False)


def motions_of(dataset_dir, split):
    return [RobotMotion.from_qpos(clip.qpos, clip.fps) for clip in open_dataset(dataset_dir).split(split)]


def yaw_quat(angle):
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


# --- skeleton ------------------------------------------------------------------------------------------------


def test_tree_distances_match_shortest_paths_of_the_parent_graph(robot):
    parents = np.asarray(robot.body_parents)
    children = np.flatnonzero(parents >= 0)
    graph = csr_matrix((np.ones(children.size), (children, parents[children])), shape=(parents.size,) * 2)
    expected = shortest_path(graph, directed=False, unweighted=True)
    np.testing.assert_array_equal(tree_distances(parents), expected.astype(np.int64))
    np.testing.assert_array_equal(neighbourhood_mask(parents), expected <= 2)
    assert neighbourhood_mask(parents)[robot.body_index("left_elbow_link"), robot.body_index("left_shoulder_roll_link")]
    assert not neighbourhood_mask(parents)[robot.body_index("left_elbow_link"), robot.body_index("torso_link")]


@pytest.mark.parametrize("transpose", [False, True])
def test_skeleton_conv_connects_exactly_the_masked_nodes(robot, transpose):
    mask = neighbourhood_mask(robot.body_parents)
    torch.manual_seed(0)
    layer = SkeletonConv(mask, 2, 3, transpose=transpose)
    nodes = mask.shape[0]
    base = torch.randn(1, nodes * 2, 8)
    with torch.no_grad():
        reference = layer(base).reshape(nodes, 3, -1)
        for source in range(nodes):
            bumped = base.clone()
            bumped[0, source * 2:(source + 1) * 2] += 1.0
            changed = (layer(bumped).reshape(nodes, 3, -1) - reference).abs().amax(dim=(1, 2)) > 0
            np.testing.assert_array_equal(changed.numpy(), mask[:, source])


# --- node features and windows -------------------------------------------------------------------------------


def test_still_pose_has_zero_velocities_and_upright_pelvis(robot):
    motion = RobotMotion.from_qpos(np.tile(robot.standing_qpos, (20, 1)))
    nodes = node_features(motion, robot)
    assert nodes.shape == (20, 30, 6) and nodes.dtype == np.float32
    np.testing.assert_array_equal(nodes[:, :, 3:], 0.0)
    np.testing.assert_allclose(nodes[:, 0, :3], np.tile([0.0, 0.0, 1.0], (20, 1)), atol=1e-7)
    np.testing.assert_allclose(nodes[:, 1:, :3], fixed_base_positions(motion, robot)[:, 1:], atol=1e-6)


def test_translating_pelvis_velocity_is_in_the_heading_frame(robot):
    frames, fps, psi, tilt = 25, 30.0, 0.7, 0.3
    velocity = np.array([0.4, -0.2, 0.05])  # m/s, world
    root_pos = robot.standing_root_position + np.arange(frames)[:, None] / fps * velocity
    # yaw psi about z, then a tilt about the (new) x axis: R = Rz(psi) Rx(tilt)
    qz, qx = yaw_quat(psi), np.array([np.cos(tilt / 2), np.sin(tilt / 2), 0.0, 0.0])
    w1, v1, w2, v2 = qz[0], qz[1:], qx[0], qx[1:]
    quat = np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
    motion = RobotMotion(root_pos, np.tile(quat, (frames, 1)), np.tile(robot.standing_joint_positions, (frames, 1)),
                         fps)
    nodes = node_features(motion, robot)
    c, s = np.cos(psi), np.sin(psi)
    expected = [c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1], velocity[2]]
    np.testing.assert_allclose(nodes[:, 0, 3:], np.tile(expected, (frames, 1)), atol=1e-5)
    np.testing.assert_allclose(nodes[:, 0, :3], np.tile([0.0, np.sin(tilt), np.cos(tilt)], (frames, 1)), atol=1e-6)
    np.testing.assert_allclose(nodes[:, 1:, 3:], 0.0, atol=1e-5)  # fixed base: the limbs do not move


@pytest.mark.parametrize("frames", [0, 1, 31, 32, 33, 47, 48, 49, 100])
@pytest.mark.parametrize("window, hop", [(32, 16), (32, 4), (8, 3)])
def test_window_count_and_content(frames, window, hop):
    features = np.arange(frames * 30 * 6, dtype=np.float32).reshape(frames, 30, 6)
    out = windows(features, window, hop)
    expected = (frames - window) // hop + 1 if frames >= window else 0
    assert num_windows(frames, window, hop) == expected
    assert out.shape == (expected, window, 30, 6) and out.dtype == np.float32
    for index in range(expected):
        np.testing.assert_array_equal(out[index], features[index * hop:index * hop + window])


# --- encoder: features, file, training -----------------------------------------------------------------------


def test_features_are_deterministic_and_independent_of_batch_size(trained, dataset_dir, robot):
    _, encoder = trained
    motions = motions_of(dataset_dir, "val")[:6]
    motions.insert(2, RobotMotion(*random_motion(robot, 20, 1)))  # shorter than a window: no features
    counts = [num_windows(m.num_frames, 32, 16) for m in motions]
    first = encoder.features(motions, robot)
    assert first.dtype == np.float64
    assert first.shape == (sum(counts), encoder.config.latent_dim)
    np.testing.assert_array_equal(encoder.features(motions, robot), first)
    scale = max(1.0, np.abs(first).max())
    for batch_size in (1, 3, 1000):
        np.testing.assert_allclose(encoder.features(motions, robot, batch_size=batch_size), first,
                                   atol=1e-6 * scale, rtol=0)
    nodes = [node_features(m, robot) for m in motions]
    np.testing.assert_array_equal(encoder.features_from_nodes(nodes), first)
    # input order: the windows of each motion in turn, the same whichever motions are extracted with it
    start = sum(counts[:3])
    np.testing.assert_array_equal(encoder.features(motions[3:4], robot), first[start:start + counts[3]])
    assert encoder.features([motions[2]], robot).shape == (0, encoder.config.latent_dim)


def test_a_feature_stream_gives_the_bits_of_one_call_over_every_motion(trained, dataset_dir, robot):
    _, encoder = trained
    motions = motions_of(dataset_dir, "val")[:6]
    for batch_size in (7, 256):   # pass boundaries inside clips, and every window in one pass
        stream = encoder.stream(robot, batch_size)
        for motion in motions:
            stream.add(motion)
        latents = stream.finish()
        every = np.concatenate([windows(node_features(m, robot), 32, 16) for m in motions])   # one array, one call
        expected = _encode(encoder.model, ((every - encoder.mean) / encoder.std).astype(np.float32), batch_size)
        np.testing.assert_array_equal(latents, expected.astype(np.float64))
        assert stream.windows == [num_windows(m.num_frames, 32, 16) for m in motions]
    assert encoder.stream(robot).finish().shape == (0, encoder.config.latent_dim)


def test_file_roundtrip_sha256_record_and_sidecar(trained, dataset_dir, robot):
    path, encoder = trained
    assert encoder.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    loaded = load_encoder(path)
    assert loaded.sha256 == encoder.sha256 and loaded.config == SMALL and loaded.recipe == TINY
    assert loaded.trained_on == {"manifest_sha256": file_sha256(dataset_dir / MANIFEST_NAME), "split": "train"}
    motions = [RobotMotion(*random_motion(robot, 90, 5))]
    np.testing.assert_array_equal(loaded.features(motions, robot), encoder.features(motions, robot))
    record = loaded.record()
    assert set(record) == {"sha256", "version", "window_frames", "hop_frames", "latent_dim", "trained_on", "recipe"}
    assert json.loads(json.dumps(record)) == record
    assert (record["window_frames"], record["hop_frames"], record["latent_dim"]) == (32, 16, 64)
    sidecar = json.loads(path.with_suffix(".json").read_text())
    assert sidecar["sha256"] == encoder.sha256 and sidecar["trained_on"] == record["trained_on"]
    assert sidecar["losses"]["final"]["loss"] == encoder.losses["final"]["loss"]


def test_training_is_byte_reproducible_and_reduces_the_loss(trained, dataset_dir, tmp_path):
    path, encoder = trained
    again = train_encoder(dataset_dir, tmp_path / "again.safetensors", SMALL, TINY, progress=False)
    assert (tmp_path / "again.safetensors").read_bytes() == path.read_bytes()
    assert again.sha256 == encoder.sha256
    assert len(encoder.losses["epochs"]) == TINY.epochs
    assert encoder.losses["final"]["loss"] < 0.9 * encoder.losses["initial"]["loss"]


def _all_windows(dataset_dir, robot, hop, clip_ids=None):
    clips = [c for c in open_dataset(dataset_dir).split("train") if clip_ids is None or c.clip_id in clip_ids]
    return np.concatenate([windows(node_features(RobotMotion.from_qpos(c.qpos, c.fps), robot), 32, hop)
                           for c in clips])


def test_training_windows_draw_a_uniform_subset_without_replacement_and_all_when_few(dataset_dir, robot):
    everything = _all_windows(dataset_dir, robot, hop=16)
    same, available = training_windows(dataset_dir, "train", 32, 16, robot, max_windows=everything.shape[0])
    assert available == everything.shape[0]
    np.testing.assert_array_equal(same, everything)   # fewer than the bound: all of them, in order
    drawn, _ = training_windows(dataset_dir, "train", 32, 16, robot, max_windows=50, seed=3)
    again, _ = training_windows(dataset_dir, "train", 32, 16, robot, max_windows=50, seed=3)
    np.testing.assert_array_equal(drawn, again)
    flat = everything.reshape(everything.shape[0], -1)
    rows = [int(np.flatnonzero((flat == window.ravel()).all(axis=1))[0]) for window in drawn]
    assert len(set(rows)) == 50 and rows == sorted(rows)   # distinct windows of the split, in clip and time order
    other, _ = training_windows(dataset_dir, "train", 32, 16, robot, max_windows=50, seed=4)
    assert not np.array_equal(other, drawn)


def test_training_on_a_clip_subset_reads_only_those_clips_and_records_them(dataset_dir, robot, tmp_path):
    ids = open_dataset(dataset_dir).split("train").clip_ids[::2]
    subset, available = training_windows(dataset_dir, "train", 32, 16, robot, clip_ids=ids)
    np.testing.assert_array_equal(subset, _all_windows(dataset_dir, robot, 16, set(ids)))
    assert available == subset.shape[0]
    encoder = train_encoder(dataset_dir, tmp_path / "half.safetensors", SMALL, dataclasses.replace(TINY, epochs=1),
                            progress=False, clip_ids=ids)
    assert encoder.trained_on["clips"] == {"count": len(ids), "sha256": hashlib.sha256(
        "\n".join(sorted(ids)).encode()).hexdigest()}
    with pytest.raises(ConfigurationError, match="not in split 'train'"):
        training_windows(dataset_dir, "train", 32, 16, robot, clip_ids=["no-such-clip"])


def test_a_bounded_recipe_trains_epochs_over_the_drawn_windows(dataset_dir, tmp_path):
    recipe = dataclasses.replace(TINY, max_windows=40)
    encoder = train_encoder(dataset_dir, tmp_path / "bounded.safetensors", SMALL, recipe, progress=False)
    assert encoder.losses["windows"] == 40 < encoder.losses["windows_available"]
    assert len(encoder.losses["epochs"]) == recipe.epochs and encoder.recipe.max_windows == 40


def test_window_statistics_match_numpy_over_every_frame():
    data = np.random.default_rng(0).normal(3.0, 2.0, (37, 32, 30, 6)).astype(np.float32)
    mean, std = _window_statistics(data, 0.01, chunk=5)
    stacked = data.reshape(-1, 30, 6).astype(np.float64)
    np.testing.assert_allclose(mean, stacked.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(std, stacked.std(axis=0), rtol=1e-6)


def test_fgd_of_val_against_itself_is_zero_and_against_noisy_motion_is_large(trained, dataset_dir, robot):
    _, encoder = trained
    val = motions_of(dataset_dir, "val")
    rng = np.random.default_rng(0)
    noisy = [RobotMotion(m.root_pos, m.root_quat_wxyz,
                         np.clip(m.q + rng.normal(0.0, 0.05, m.q.shape), robot.joint_lower, robot.joint_upper), m.fps)
             for m in val]
    reference = gaussian(encoder.features(val, robot))
    train = gaussian(encoder.features(motions_of(dataset_dir, "train"), robot))
    itself = frechet_distance(*reference, *reference)
    to_train = frechet_distance(*reference, *train)
    to_noise = frechet_distance(*reference, *gaussian(encoder.features(noisy, robot)))
    assert abs(itself) < 1e-3
    assert to_noise > 5.0 * to_train and to_noise > 1.0


def test_cli_trains_and_reports(dataset_dir, tmp_path, capsys, monkeypatch):
    import benchmark.fgd.cli as cli

    # The default recipe takes a minute; a hop of 128 frames keeps one window in eight of TINY's (hop 16).
    monkeypatch.setattr(cli, "default_recipe", lambda: dataclasses.replace(TINY, hop_frames=128))
    parser = build_parser("beat2g1", "", (cli.FGD_TRAIN,))
    assert run_command_line(parser, ["fgd-train", "--dataset", str(dataset_dir), "--out",
                                     str(tmp_path / "e.safetensors"), "--epochs", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "e.safetensors") in out and file_sha256(tmp_path / "e.safetensors") in out
    assert load_encoder(tmp_path / "e.safetensors").recipe.epochs == 1
    assert run_command_line(parser, ["fgd-train", "--dataset", str(tmp_path / "missing")]) == 2
    assert "beat2g1 fgd-train: " in capsys.readouterr().err
    assert run_command_line(parser, ["fgd-train", "--dataset", str(dataset_dir), "--epochs", "0"]) == 2
    assert "--epochs must be >= 1" in capsys.readouterr().err


# --- bad files -----------------------------------------------------------------------------------------------


def test_bad_files_raise_value_error_naming_the_file(trained, tmp_path):
    path, _ = trained
    data = path.read_bytes()
    header_length = int.from_bytes(data[:8], "little")
    header = json.loads(data[8:8 + header_length])
    info = json.loads(header["__metadata__"]["beat2g1.fgd"])
    info["format_version"] = 99
    header["__metadata__"]["beat2g1.fgd"] = json.dumps(info)
    encoded = json.dumps(header).encode()
    encoded += b" " * ((8 - len(encoded) % 8) % 8)
    cases = {
        "missing.safetensors": None,
        "garbage.safetensors": b"this is not a safetensors file at all",
        "truncated.safetensors": data[:len(data) // 2],
        "empty.safetensors": b"",
        "version.safetensors": len(encoded).to_bytes(8, "little") + encoded + data[8 + header_length:],
    }
    from safetensors.torch import save_file

    save_file({"x": torch.zeros(2)}, str(tmp_path / "plain.safetensors"))
    for name, content in cases.items():
        if content is not None:
            (tmp_path / name).write_bytes(content)
    for name in [*cases, "plain.safetensors"]:
        with pytest.raises(ValueError, match="fgd-train --dataset") as error:
            load_encoder(tmp_path / name)
        assert str(tmp_path / name) in str(error.value), name
    with pytest.raises(ValueError, match="format version 99"):
        load_encoder(tmp_path / "version.safetensors")


# --- the official encoder ------------------------------------------------------------------------------------


def _dataset_naming(tmp_path, dataset_dir, entry):
    manifest = json.loads((dataset_dir / MANIFEST_NAME).read_text())
    if entry is not None:
        manifest[OFFICIAL_ENCODER_KEY] = entry
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(manifest))
    return tmp_path


def test_official_encoder_is_read_from_the_manifest_and_a_bad_entry_is_refused(dataset_dir, tmp_path):
    assert official_encoder_sha256(_dataset_naming(tmp_path, dataset_dir, None)) is None
    assert official_encoder_sha256(_dataset_naming(tmp_path, dataset_dir, {"sha256": "ab" * 32})) == "ab" * 32
    for bad in ({"sha256": "AB" * 32}, {"sha256": "ab"}, "ab" * 32, {}):
        with pytest.raises(ValueError, match="field 'fgd_encoder'") as error:
            official_encoder_sha256(_dataset_naming(tmp_path, dataset_dir, bad))
        assert str(tmp_path / MANIFEST_NAME) in str(error.value)
    with pytest.raises(ValueError, match="cannot read the dataset manifest"):
        official_encoder_sha256(tmp_path / "missing")


def test_score_warns_when_the_encoder_is_not_the_official_one(trained, dataset_dir, tmp_path, capsys):
    from benchmark.scoring.cli import _encoder

    path, encoder = trained
    other = "0" * 64
    assert encoder_warning(_dataset_naming(tmp_path, dataset_dir, None), path, encoder.sha256) is None
    assert encoder_warning(_dataset_naming(tmp_path, dataset_dir, {"sha256": encoder.sha256}), path,
                           encoder.sha256) is None
    args = argparse.Namespace(encoder=str(path), dataset=str(tmp_path))
    assert _encoder(args).sha256 == encoder.sha256
    assert capsys.readouterr().err == ""  # the official file: no warning
    _dataset_naming(tmp_path, dataset_dir, {"sha256": other})
    assert _encoder(args).sha256 == encoder.sha256  # a warning, never a refusal
    err = capsys.readouterr().err
    assert err.startswith(f"warning: {path}:") and encoder.sha256[:12] in err and other[:12] in err
    assert "not the official one" in err and "--encoder PATH" in err
