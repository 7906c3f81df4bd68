"""The dataset card a build writes: a valid YAML header in the Hugging Face format whose data_files load each split
with ``datasets`` (the audio column as an Audio feature), and a Markdown body whose tables agree with the manifest
and the build's decisions."""

from __future__ import annotations

import io
import json
import re

import numpy as np
import soundfile
import yaml
from markdown_it import MarkdownIt

from beat2g1.dataset import load_manifest, open_dataset
from beat2g1.dataset.card import CARD_NAME, config_sha256, write_card
from tests.dataset.test_dataset import SPEAKERS, build, make_clip


def _card(dataset):
    text = (dataset / CARD_NAME).read_text(encoding="utf-8")
    assert text.startswith("---\n")
    header, body = text[4:].split("\n---\n", 1)
    return yaml.safe_load(header), body


def _table(body: str, heading: str) -> list[list[str]]:
    """The rows of the first table after ``heading``, cells as rendered text (CommonMark + tables)."""
    tokens = MarkdownIt("commonmark").enable("table").parse(body)
    start = next(i for i, t in enumerate(tokens) if t.type == "inline" and t.content == heading)
    rows, row, inside = [], None, False
    for token in tokens[start:]:
        if token.type == "tbody_open":
            inside = True
        elif token.type == "tbody_close":
            return rows
        elif inside and token.type == "tr_open":
            row = []
        elif inside and token.type == "tr_close":
            rows.append(row)
        elif inside and token.type == "inline":
            row.append(token.content)
    raise AssertionError(f"no table after {heading!r}")


def test_header_lists_each_split_and_the_licences(demo_run):
    dataset = demo_run[0] / "dataset"
    header, _ = _card(dataset)
    manifest = open_dataset(dataset).manifest
    (config,) = header["configs"]
    files = {entry["split"]: entry["path"] for entry in config["data_files"]}
    assert sorted(files) == sorted(manifest.totals.per_split)
    assert sorted(f for names in files.values() for f in names) == sorted(s.name for s in manifest.shards)
    assert header["license"] == "other" and "SMPL-X" in header["license_details"]
    assert "BSD-3-Clause" in header["license_details"] and "robotics" in header["task_categories"]


def test_datasets_loads_each_split_with_the_audio_feature(demo_run, tmp_path):
    import datasets

    dataset = demo_run[0] / "dataset"
    loaded = datasets.load_dataset(str(dataset), cache_dir=str(tmp_path / "cache"))  # not the user's cache
    ours = open_dataset(dataset)
    for split, part in loaded.items():
        assert part.num_rows == len(ours.split(split)) and set(part["split"]) == {split}
        assert part.features["audio"] == datasets.Audio(sampling_rate=16000)
    # datasets decodes Audio with torchcodec (and FFmpeg's libraries, both installed by `make`), as a user reads a
    # row; the stored bytes are FLAC that any decoder reads back to the clip's samples exactly.
    row = loaded["val"][0]
    assert row["audio"]["sampling_rate"] == 16000
    np.testing.assert_array_equal(row["audio"]["array"], ours[row["clip_id"]].audio.samples)
    stored = loaded["val"].data.column("audio")[0].as_py()
    samples, rate = soundfile.read(io.BytesIO(stored["bytes"]), dtype="float32")
    assert rate == 16000 and stored["path"] == f"{row['clip_id']}.flac"
    np.testing.assert_array_equal(samples, row["audio"]["array"])


def test_a_rebuild_into_a_folder_of_the_same_name_loads_its_own_rows(robot, tmp_path):
    """``datasets`` keys its cache of a local folder on the folder's name and the card's header, not on the files: a
    rebuild with other clips (same folder name, same shard names) must not load the earlier build's rows."""
    import datasets

    for build_name, count in (("first", 5), ("second", 3)):
        out = tmp_path / build_name / "dataset"
        build([make_clip(robot, i, SPEAKERS[i % 3], "val" if i % 3 == 2 else "train", 40) for i in range(count)], out)
        write_card(out, load_manifest(out))
        loaded = datasets.load_dataset(str(out), cache_dir=str(tmp_path / "cache"))
        ours = open_dataset(out)
        assert {split: part.num_rows for split, part in loaded.items()} == {
            split: len(ours.split(split)) for split in ("train", "val")}


def test_body_tables_agree_with_the_manifest_and_the_decisions(demo_run):
    dataset = demo_run[0] / "dataset"
    _, body = _card(dataset)
    manifest = open_dataset(dataset).manifest
    speakers = {row[0]: (int(row[1]), float(row[2])) for row in _table(body, "speaker")}
    assert speakers == {name: (g.clips, round(g.hours, 3)) for name, g in manifest.totals.per_speaker.items()}
    report = json.loads((dataset / "run_report.json").read_text())
    dropped = report["dropped_by_filters"]
    drops = {row[0]: (int(row[1]), int(row[3])) for row in _table(body, "filter")}
    for name, (clips, only) in drops.items():
        assert clips == sum(name in failed for failed in dropped.values())
        assert only == sum(failed == [name] for failed in dropped.values())
    assert sum(clips for clips, _ in drops.values()) >= len(dropped) > 0
    assert f"`{config_sha256(manifest.stage_configs['retarget'])}`" in body
    assert manifest.robot_asset_sha256 in body and "load_dataset(\"parquet\"" in body


def test_the_cards_pandas_load_runs_in_the_dataset_folder(demo_run, monkeypatch):
    """The folder holds statistics.parquet and the card beside the shards: the card's pandas load names the shards."""
    dataset = demo_run[0] / "dataset"
    _, body = _card(dataset)
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", body, re.S) if "import pandas" in b]
    monkeypatch.chdir(dataset)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert sorted(namespace["frame"]["clip_id"]) == sorted(open_dataset(dataset).clip_ids)
