"""The dataset shards, manifest and readers: deterministic bytes, exact round trips, verification."""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from beat2g1 import dataset
from beat2g1.beat2 import Audio, Word
from beat2g1.dataset import (
    SCHEMA,
    DatasetClip,
    TorchDataset,
    build_manifest,
    clips_from_batch,
    encode_flac,
    load_manifest,
    open_dataset,
    to_record_batch,
    verify,
    write_manifest,
    write_shards,
)
from beat2g1.dataset.shards import layout_problems
from beat2g1.motion import encode

SPEAKERS = ("scott", "wayne", "solomon")


def make_clip(robot, index: int, speaker: str, split: str, frames: int) -> DatasetClip:
    """A G1 trajectory: standing pose plus small sinusoids, a slow walk and turn; a sine tone for audio."""
    t = np.arange(frames)[:, None] / 30.0
    phase = 0.3 * index + np.arange(robot.joint_lower.size)[None, :] * 0.1
    q = robot.standing_joint_positions + 0.05 * np.sin(2 * np.pi * 0.7 * t + phase)
    root_pos = robot.standing_root_position + np.concatenate([0.1 * t, 0.02 * np.sin(t), 0.0 * t], axis=1)
    yaw = 0.2 * t[:, 0] + 0.1 * index
    quat = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    qpos = np.concatenate([root_pos, quat, q], axis=1)
    samples = 0.3 * np.sin(2 * np.pi * (220 + 20 * index) * np.arange(frames * 16000 // 30) / 16000)
    words = (Word("hello", 0.1, 0.4), Word("robot", 0.5, 0.9 + 0.01 * index))
    take = f"{index % 3 + 1}_{speaker}_0_{index}_{index}"
    return DatasetClip(
        clip_id=f"{take}_{index:03d}", speaker=speaker, take=take, emotion="neutral", split=split,
        start_frame=10 * index, end_frame=10 * index + frames, transcript="hello robot", words=words,
        audio=Audio(samples.astype(np.float32), 16000), frames39=encode(root_pos, quat, q), qpos=qpos,
        filter_stats={"jerk": 1.5 + index, "foot_slide_m": 0.01 * index, "kept": True},
        provenance={"source": f"{take}.npz", "stages": {"retarget": 3}},
        # Labelled and unlabelled clips side by side (a null foot_contacts row).
        foot_contacts=(np.arange(frames)[:, None] + np.arange(4)) % 3 == 0 if index % 2 == 0 else None,
    )


@pytest.fixture(scope="module")
def clips(robot) -> list[DatasetClip]:
    made = [make_clip(robot, i, SPEAKERS[i % 3], "val" if i % 3 == 2 else "train", 40 + 7 * i) for i in range(7)]
    return made[::-1]  # not in clip-id order: write_shards sorts


def build(clips, out: Path, target_bytes: int = 2**30, row_group_rows: int = 16) -> list:
    shards = write_shards(clips, out, target_bytes, row_group_rows=row_group_rows)
    manifest = build_manifest(
        out, shards, dataset_version="test-1", code_version="0.1.0", robot_asset_sha256="a" * 64,
        body_model_sha256="b" * 64, stage_configs={"retarget": {"iterations": 3}, "filter": {"jerk_max": 9.0}},
        split={"kind": "speaker_held_out", "val_speakers": ["solomon"]},
    )
    write_manifest(out, manifest)
    return shards


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def built(clips, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ds")
    build(clips, out)
    return out


def test_flac_bytes_are_deterministic(clips):
    assert encode_flac(clips[0].audio) == encode_flac(clips[0].audio)
    assert encode_flac(clips[0].audio)[:4] == b"fLaC"


def test_record_batch_round_trip_is_exact(clips):
    batch = to_record_batch(clips)
    assert batch.schema.equals(SCHEMA)
    back = clips_from_batch(batch)
    assert all(a.same_as(b) for a, b in zip(clips, back, strict=True))
    assert back[0].frames39.dtype == np.float32 and back[0].qpos.dtype == np.float64
    sliced = clips_from_batch(batch.slice(3, 2))
    assert [c.clip_id for c in sliced] == [clips[3].clip_id, clips[4].clip_id] and sliced[1].same_as(clips[4])


def test_two_builds_give_identical_bytes(clips, tmp_path):
    build(clips, tmp_path / "a", target_bytes=20_000, row_group_rows=2)
    build(list(reversed(clips)), tmp_path / "b", target_bytes=20_000, row_group_rows=2)
    first, second = digests(tmp_path / "a"), digests(tmp_path / "b")
    assert first == second and "manifest.json" in first
    assert not [p for p in (tmp_path / "a").iterdir() if p.name.startswith(".")]  # no temporary files left


def test_small_target_splits_into_several_shards(clips, tmp_path):
    shards = build(clips, tmp_path, target_bytes=1, row_group_rows=2)
    assert [s.name for s in shards] == [f"shard-{i:05d}.parquet" for i in range(4)]
    assert [s.rows for s in shards] == [2, 2, 1, 2]  # 5 train clips, then the 2 val clips: a split starts a shard
    splits = [set(pq.read_table(tmp_path / s.name, columns=["split"]).column("split").to_pylist()) for s in shards]
    assert splits == [{"train"}, {"train"}, {"train"}, {"val"}]
    assert all(s.bytes == (tmp_path / s.name).stat().st_size for s in shards)
    assert [c.clip_id for c in open_dataset(tmp_path)] == sorted(c.clip_id for c in clips)
    # A smaller rebuild into the same directory removes the shards it no longer writes: one per split.
    build(clips, tmp_path, target_bytes=2**30)
    assert sorted(p.name for p in tmp_path.glob("shard-*")) == ["shard-00000.parquet", "shard-00001.parquet"]
    assert verify(tmp_path) == []


def test_read_back_equal_values(clips, built):
    ds = dataset.open(built)
    assert len(ds) == len(clips)
    by_id = {c.clip_id: c for c in clips}
    read = list(ds)
    assert [c.clip_id for c in read] == sorted(by_id)
    assert all(c.same_as(by_id[c.clip_id]) for c in read)
    clip = read[0]
    np.testing.assert_array_equal(clip.root_pos, by_id[clip.clip_id].qpos[:, :3])
    assert clip.words == by_id[clip.clip_id].words and clip.filter_stats["kept"] is True


def test_random_access_and_split_selection(clips, built):
    ds = open_dataset(built)
    some = clips[2]
    assert ds[some.clip_id].same_as(some)
    assert ds[clips[5].clip_id].same_as(clips[5]) and ds[some.clip_id].same_as(some)
    with pytest.raises(KeyError, match="no such clip"):
        ds["nope"]
    assert ds.splits == ("train", "val")
    train, val = ds.split("train"), ds.split("val")
    assert len(train) + len(val) == len(ds)
    assert {c.split for c in train} == {"train"} and {c.speaker for c in val} == {"solomon"}
    val_id = val.clip_ids[0]
    assert val_id in val and val_id not in train
    with pytest.raises(KeyError):
        train[val_id]
    with pytest.raises(ValueError, match="unknown split 'test'"):
        ds.split("test")
    again = pickle.loads(pickle.dumps(train))
    assert again.clip_ids == train.clip_ids and again[train.clip_ids[0]].same_as(train[train.clip_ids[0]])


def test_manifest_contents(clips, built):
    manifest = load_manifest(built)
    assert manifest.totals.clips == len(clips)
    frames = sum(c.num_frames for c in clips)
    assert manifest.totals.frames == frames
    assert manifest.totals.hours == pytest.approx(frames / 30 / 3600)
    assert set(manifest.totals.per_speaker) == set(SPEAKERS)
    assert manifest.totals.per_split["val"].clips == sum(c.split == "val" for c in clips)
    assert manifest.stage_configs["retarget"] == {"iterations": 3}
    assert manifest.split["val_speakers"] == ["solomon"]
    train = np.concatenate([c.frames39 for c in clips if c.split == "train"]).astype(np.float64)
    np.testing.assert_allclose(manifest.norm_stats.mean, train.mean(axis=0), rtol=1e-12, atol=1e-12)
    assert manifest.norm_stats.num_frames == train.shape[0]
    assert open_dataset(built).norm_stats.mean.tolist() == manifest.norm_stats.mean.tolist()
    assert (built / "manifest.json").read_text() == manifest.to_json()


def test_shards_are_plain_parquet(clips, built):
    table = pq.read_table(built / "shard-00000.parquet")
    train = sorted(c.clip_id for c in clips if c.split == "train")
    assert table.column("clip_id").to_pylist() == train  # the train split's shard, in clip-id order
    first = min((c for c in clips if c.split == "train"), key=lambda c: c.clip_id)
    row = table.slice(0, 1).to_pylist()[0]
    assert row["num_frames"] == first.num_frames and len(row["frames39"]) == first.num_frames
    assert np.array(row["qpos"]).shape == (first.num_frames, 36)
    assert pq.ParquetFile(built / "shard-00000.parquet").metadata.row_group(0).column(0).compression == "ZSTD"


def test_verify_reports_a_flipped_byte(clips, tmp_path):
    shards = build(clips, tmp_path, target_bytes=1, row_group_rows=3)
    assert verify(tmp_path) == []
    victim = tmp_path / shards[1].name
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0x01
    victim.write_bytes(bytes(data))
    problems = verify(tmp_path)
    assert len(problems) == 1 and shards[1].name in problems[0] and "sha256" in problems[0]
    with pytest.raises(ValueError, match="does not verify"):
        open_dataset(tmp_path, check=True)
    (tmp_path / shards[0].name).unlink()
    (tmp_path / "shard-00099.parquet").write_bytes(b"x")
    problems = verify(tmp_path)
    assert any(shards[0].name in p and "missing" in p for p in problems)
    assert any("shard-00099.parquet" in p and "not listed" in p for p in problems)


def test_verify_reports_a_row_count_mismatch_and_a_bad_manifest(clips, tmp_path):
    build(clips, tmp_path)
    text = (tmp_path / "manifest.json").read_text()
    train = sum(c.split == "train" for c in clips)  # the first shard holds the train split
    (tmp_path / "manifest.json").write_text(text.replace(f'"rows": {train}', '"rows": 99', 1))
    problems = verify(tmp_path)
    assert any("99" in p and "rows" in p for p in problems)
    (tmp_path / "manifest.json").write_text("{")
    assert "manifest" in verify(tmp_path)[0]


def test_torch_dataset_normalises_with_the_training_statistics(clips, built):
    torch = pytest.importorskip("torch")
    ds = open_dataset(built)
    train = TorchDataset(ds, "train")
    assert len(train) == sum(c.split == "train" for c in clips)
    items = [train[i] for i in range(len(train))]
    frames = torch.cat([item["frames39"] for item in items])
    assert frames.dtype == torch.float32 and frames.shape[1] == 39
    assert frames.double().mean(dim=0).abs().max().item() < 1e-5
    moving = ds.norm_stats.std > 1e-3
    assert np.allclose(frames.double().std(dim=0, unbiased=False).numpy()[moving], 1.0, atol=1e-4)
    item = items[0]
    assert item["audio"].dtype == torch.float32 and item["sample_rate"] == 16000
    assert item["words"][0] == ("hello", 0.1, 0.4) and tuple(item["word_times"].shape) == (2, 2)
    raw = TorchDataset(ds, "val", normalize=False)[0]
    assert torch.equal(raw["frames39"], torch.from_numpy(ds[raw["clip_id"]].frames39))


def test_clip_validation_names_the_field(clips, tmp_path):
    base = clips[0]
    fields = {n: getattr(base, n) for n in ("clip_id", "speaker", "take", "emotion", "split", "start_frame",
                                            "end_frame", "transcript", "words", "audio", "frames39", "qpos")}
    with pytest.raises(ValueError, match="field 'speaker'"):
        DatasetClip(**{**fields, "speaker": ""})
    with pytest.raises(ValueError, match="qpos"):
        DatasetClip(**{**fields, "qpos": base.qpos[:-1]})
    with pytest.raises(ValueError, match="16000 Hz"):
        DatasetClip(**{**fields, "audio": Audio(base.audio.samples, 8000)})
    with pytest.raises(ValueError, match="provenance"):
        DatasetClip(**fields, provenance={"bad": float("nan")})
    with pytest.raises(ValueError, match="foot_contacts"):
        DatasetClip(**fields, foot_contacts=np.zeros((base.num_frames, 3)))


def test_a_failed_write_leaves_no_shard(clips, tmp_path):
    ordered = sorted(clips, key=lambda c: c.clip_id)
    with pytest.raises(ValueError, match="duplicate clip id"):
        write_shards([ordered[0], ordered[1], ordered[1]], tmp_path, row_group_rows=1, presorted=True)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match=r"out of \(split, clip id\) order"):
        write_shards([ordered[1], ordered[0]], tmp_path, presorted=True)
    with pytest.raises(ValueError, match="duplicate clip id"):
        write_shards([ordered[0], ordered[0]], tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_row_groups_have_a_fixed_size(clips, tmp_path):
    build(clips, tmp_path, row_group_rows=3)
    metadata = pq.ParquetFile(tmp_path / "shard-00000.parquet").metadata
    assert [metadata.row_group(i).num_rows for i in range(metadata.num_row_groups)] == [3, 2]  # the 5 train clips
    assert metadata.created_by.startswith("parquet-cpp-arrow")


def test_verify_command(clips, tmp_path, capsys):
    from beat2g1.cli import main

    build(clips, tmp_path)
    assert main(["verify", str(tmp_path)]) == 0 and "OK" in capsys.readouterr().out
    shard = sorted(tmp_path.glob("shard-*.parquet"))[0]
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    assert main(["verify", str(tmp_path)]) == 1
    assert shard.name in capsys.readouterr().err


def test_the_shard_layout_is_checked_against_its_target(clips, tmp_path):
    shards = build(clips, tmp_path, target_bytes=1, row_group_rows=2)
    # 5 train clips (2, 2, 1), then the 2 val clips in a shard of their own: train's last shard may be short
    assert [s.rows for s in shards] == [2, 2, 1, 2] and layout_problems(tmp_path, shards, 1) == []
    too_small = layout_problems(tmp_path, shards, 10**9)  # the shards that a later shard of their split follows
    assert [p.split(":")[0] for p in too_small] == ["shard-00000.parquet", "shard-00001.parquet"]
    assert "below the shard target of 1000000000 bytes although a later shard of split 'train' follows" in too_small[0]
    pq.write_table(pq.read_table(tmp_path / shards[0].name), tmp_path / shards[0].name, row_group_size=1)
    assert layout_problems(tmp_path, shards) == [
        "shard-00001.parquet: row group 0 holds 2 rows where split 'train''s first holds 1 (only a split's last row "
        "group may hold fewer): rebuild it with write_shards"]


def test_only_a_splits_last_row_group_may_be_short_and_a_shard_holds_one_split(clips, tmp_path):
    shards = build(clips, tmp_path, target_bytes=1, row_group_rows=2)
    names = [s.name for s in shards]  # train: 2, 2, 1 rows; val: 2
    pq.write_table(pq.read_table(tmp_path / names[1]), tmp_path / names[1], row_group_size=1)
    problems = layout_problems(tmp_path, shards)
    assert [p.split(" rows")[0] for p in problems] == ["shard-00001.parquet: row group 0 holds 1",
                                                       "shard-00001.parquet: row group 1 holds 1"]
    shards = build(clips, tmp_path, target_bytes=1, row_group_rows=2)
    pq.write_table(pa.concat_tables([pq.read_table(tmp_path / name) for name in names[2:]]), tmp_path / names[2])
    problems = layout_problems(tmp_path, shards[:3])
    assert "shard-00002.parquet: holds rows of the splits train, val, a shard holds one split: rebuild it with " \
           "write_shards" in problems
