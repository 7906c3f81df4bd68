"""The dataset card: ``README.md`` in a dataset folder, in the Hugging Face dataset-card format.

A YAML header (between ``---`` lines) that the hub reads: ``configs`` with the ``data_files`` of each split (a shard
holds one split, :mod:`beat2g1.dataset.shards`); ``dataset_info`` with each split's clips and uncompressed bytes (the
column data's size in the Parquet metadata) and the shards' total bytes (``datasets`` checks the clips it reads
against them, and it keys its cache of a local folder on the folder's name and this header, not on the files: without
them a rebuild into a folder of the same name with the same shard names loads the earlier build's rows from that
cache); the licence fields and tags (the features, the audio column's ``Audio`` among them, are in the shards' schema
metadata, where ``datasets`` reads them).  Then Markdown: what each column holds and its units, the split and the
clips and hours per speaker (from the manifest's totals), what each quality filter dropped, the retarget and filter
configurations with their sha256 (of their canonical JSON), the robot asset and body-model hashes, the licences of the
sources (BEAT2's, SMPL-X's, the G1 model's) and how to load it (``datasets``, pandas, the toolkit).  Everything in it
comes from the manifest and the build's decisions, so the same build writes the same card.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq
import yaml

from beat2g1.dataset.manifest import Manifest
from beat2g1.dataset.schema import HF_FEATURES
from beat2g1.dataset.shards import shard_splits

CARD_NAME = "README.md"

#: What each column holds, with its units (one line each; the table of :mod:`beat2g1.dataset.schema`).
COLUMNS: dict[str, str] = {
    "clip_id": "`<take>-<onset frame>`, unique",
    "speaker": "BEAT2 speaker (`<id>_<name>`)",
    "take": "the BEAT2 take the clip was cut from",
    "emotion": "BEAT2 emotion label of the take",
    "split": "dataset split",
    "start_frame, end_frame": "the clip's frames `[start, end)` in its take, 30 fps",
    "fps": "frames per second of the motion columns (30)",
    "num_frames": "T, the clip's motion frames",
    "transcript": "the clip's words joined by spaces",
    "words": "aligned words: `text`, `start`, `end` in seconds from the clip onset",
    "audio": "the speech: 16 kHz mono FLAC (`bytes`, `path`), a `datasets` `Audio` feature",
    "frames39": "(T, 39) float32 motion frames of the ECHO-G paper's eq. (2): 6-D base orientation, heading "
                "increment (rad/frame), base velocity in the heading frame (m/s), 29 joint angles (rad)",
    "root_pos": "(T, 3) pelvis position, metres, Z up, initial heading removed, soles grounded at z = 0",
    "root_quat_wxyz": "(T, 4) pelvis orientation, unit quaternion (w, x, y, z)",
    "qpos": "(T, 36) MuJoCo configuration of the G1: `root_pos`, `root_quat_wxyz`, 29 joint angles (rad) in the "
            "official joint order",
    "foot_contacts": "(T, 4) the subject's foot contacts, 1 = planted: left heel, left toe, right heel, right toe "
                     "(null: unknown)",
    "filter_stats": "JSON: every quality filter's statistics of the clip",
    "provenance": "JSON: the clip's stage cache keys and code version",
}

LICENCES = (
    ("BEAT2 (motion capture, audio, transcripts)", "the terms of the BEAT2 dataset (its Hugging Face card states "
     "Apache-2.0); cite BEAT/EMAGE", "https://huggingface.co/datasets/H-Liu1997/BEAT2"),
    ("SMPL-X body model (used to compute the motion)", "MPI's non-commercial research licence: the retargeted "
     "motion was computed with it; check that your use is allowed", "https://smpl-x.is.tue.mpg.de/modellicense.html"),
    ("Unitree G1 model (g1_29dof_rev_1_0 MJCF and meshes, via mjlab)", "BSD-3-Clause, (c) HangZhou YuShu Technology "
     "Co., Ltd. (Unitree Robotics)", "https://github.com/unitreerobotics/unitree_ros"),
)


@dataclass(frozen=True, kw_only=True)
class FilterDrops:
    """What one quality filter dropped: clips whose statistics fail one of its rules, their hours, and the clips it
    alone dropped (no other filter fails them)."""

    filter: str
    clips: int
    hours: float
    only: int


def filter_drops(dropped: Mapping[str, list[str]], seconds: Mapping[str, float],
                 filters: list[str]) -> list[FilterDrops]:
    """Per filter (in ``filters`` order), from ``dropped`` (clip id -> failed filters) and each clip's seconds."""
    rows = []
    for name in filters:
        failing = [c for c, failed in dropped.items() if name in failed]
        rows.append(FilterDrops(filter=name, clips=len(failing), hours=sum(seconds[c] for c in failing) / 3600,
                                only=sum(1 for c in failing if len(dropped[c]) == 1)))
    return rows


def config_sha256(config: Mapping) -> str:
    """sha256 of a configuration's canonical JSON (sorted keys, compact): names it in the card."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def shards_by_split(root: Path, manifest: Manifest) -> dict[str, list[str]]:
    """The shard files of each split (each shard holds one split)."""
    splits: dict[str, list[str]] = {}
    for shard in manifest.shards:
        splits.setdefault(shard_splits(root / shard.name)[0], []).append(shard.name)
    return splits


def _uncompressed_bytes(path: Path) -> int:
    """The uncompressed size of a Parquet file's column data in bytes, from its metadata: a split's ``num_bytes``
    in the card (close to, not equal to, the Arrow size that ``datasets`` records)."""
    metadata = pq.ParquetFile(path).metadata
    return sum(metadata.row_group(k).total_byte_size for k in range(metadata.num_row_groups))


def _size_category(clips: int) -> str:
    for limit, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K")):
        if clips < limit:
            return name
    return "100K<n<1M"


@dataclass(frozen=True, kw_only=True)
class CardInputs:
    """What the card says beyond the manifest: the build's filter outcome and the clips it considered."""

    drops: list[FilterDrops] = field(default_factory=list)
    clips_considered: int = 0
    pretty_name: str = "BEAT2 retargeted to the Unitree G1 (beat2g1)"


def dataset_card(root: Path, manifest: Manifest, inputs: CardInputs = CardInputs()) -> str:
    """The card's text (module docstring) for the dataset in ``root`` with ``manifest``."""
    splits = shards_by_split(root, manifest)
    totals = manifest.totals
    header = {
        "pretty_name": inputs.pretty_name,
        "license": "other",
        "license_name": "beat2g1-derived-data",
        "license_details": "Derived data; the terms of its sources apply: " + "; ".join(
            f"{what}: {terms}" for what, terms, _ in LICENCES),
        "tags": ["robotics", "co-speech-gesture", "motion-retargeting", "unitree-g1", "beat2", "audio"],
        "task_categories": ["robotics"],
        "size_categories": [_size_category(totals.clips)],
        "configs": [{"config_name": "default",
                     "data_files": [{"split": s, "path": files} for s, files in sorted(splits.items())]}],
        "dataset_info": {"config_name": "default",
                         "splits": [{"name": s, "num_examples": g.clips,
                                     "num_bytes": sum(_uncompressed_bytes(root / f) for f in splits.get(s, []))}
                                    for s, g in sorted(totals.per_split.items())],
                         "download_size": sum(shard.bytes for shard in manifest.shards)},
    }
    configs = manifest.stage_configs
    lines = ["---", yaml.safe_dump(header, sort_keys=False, allow_unicode=True, width=1000).rstrip(), "---", "",
             f"# {inputs.pretty_name}", "",
             f"Co-speech motion of the Unitree G1 (29 DoF) with its speech: {totals.clips} clips, "
             f"{totals.hours:.2f} hours, {len(totals.per_speaker)} speakers, retargeted from BEAT2 and quality-"
             f"filtered by beat2g1 {manifest.code_version} (dataset version "
             f"{manifest.dataset_version}, schema version {manifest.schema_version}).", "",
             "## Columns", "", "| column | content (units) |", "|---|---|"]
    lines += [f"| `{name}` | {text} |" for name, text in COLUMNS.items()]
    lines += ["", "## Split", "", f"Method: {manifest.split.get('method', 'unknown')}; "
              + "; ".join(f"{key.replace('_', ' ')}: {', '.join(map(str, value)) if isinstance(value, list) else value}"
                          for key, value in manifest.split.items() if key != "method") + ".", "",
              "| split | clips | hours | files |", "|---|---|---|---|"]
    lines += [f"| {s} | {g.clips} | {g.hours:.3f} | {', '.join(splits.get(s, []))} |"
              for s, g in sorted(totals.per_split.items())]
    lines += ["", "| speaker | clips | hours |", "|---|---|---|"]
    lines += [f"| {s} | {g.clips} | {g.hours:.3f} |" for s, g in sorted(totals.per_speaker.items())]
    lines += ["", "## Quality filters", "",
              f"{inputs.clips_considered} clips were cut and retargeted; {totals.clips} passed every filter. A clip "
              "is dropped when any rule of any filter fails; `only` counts the clips no other filter drops.", "",
              "| filter | clips dropped | hours | only this filter |", "|---|---|---|---|"]
    lines += [f"| {d.filter} | {d.clips} | {d.hours:.3f} | {d.only} |" for d in inputs.drops]
    lines += ["", "## Configurations", "", "| what | sha256 |", "|---|---|"]
    for name in ("segment", "retarget", "filters", "build", "source"):
        if name in configs:
            lines.append(f"| `{name}` configuration | `{config_sha256(configs[name])}` |")
    lines += [f"| robot asset (g1.xml) | `{manifest.robot_asset_sha256}` |",
              f"| body model | `{manifest.body_model_sha256}` |"]
    lines += [f"| `{stage}` stage code | `{identity['code']}` |" for stage, identity in sorted(manifest.stages.items())
              if "code" in identity]
    for name in ("retarget", "filters"):
        if name in configs:
            lines += ["", f"<details><summary>{name} configuration</summary>", "", "```json",
                      json.dumps(configs[name], indent=1, sort_keys=True), "```", "", "</details>"]
    lines += ["", "## Licences", "", "| source | terms | link |", "|---|---|---|"]
    lines += [f"| {what} | {terms} | {link} |" for what, terms, link in LICENCES]
    first = sorted(splits)[0] if splits else "train"
    lines += ["", "## Loading", "", "```python", "import datasets", "",
              'ds = datasets.load_dataset("parquet", data_files={' + ", ".join(
                  f'"{s}": [{", ".join(repr(f) for f in files)}]' for s, files in sorted(splits.items())) + "})",
              f'ds["{first}"].features["audio"]  # Audio(sampling_rate={HF_FEATURES["audio"]["sampling_rate"]})',
              "```", "", "```python",
              "import pandas as pd", "", "frame = pd.read_parquet([" + ", ".join(
                  repr(f) for files in sorted(splits.values()) for f in files) + "], columns=[\"clip_id\", "
              "\"speaker\", \"split\", \"num_frames\", \"transcript\"])", "```", "", "```python",
              "import beat2g1.dataset", "", "ds = beat2g1.dataset.open_dataset(\".\")  # clips by id, splits, "
              "TorchDataset", f'clip = ds.split("{first}")[ds.split("{first}").clip_ids[0]]', "```", "",
              "`beat2g1 verify .` checks every shard against `manifest.json`; `beat2g1 render . --split "
              f"{first} --out videos` shows the clips with their speech.", ""]
    return "\n".join(lines)


def write_card(root: Path, manifest: Manifest, inputs: CardInputs = CardInputs()) -> Path:
    """Write :func:`dataset_card` to ``root/README.md``."""
    path = Path(root) / CARD_NAME
    path.write_text(dataset_card(Path(root), manifest, inputs), encoding="utf-8")
    return path
