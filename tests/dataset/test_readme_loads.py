"""The README's short loads of a dataset (pandas, duckdb, ``datasets`` with its audio decoded, a PyTorch DataLoader),
each run as written on the demo's dataset, and checked against ``beat2g1.dataset``'s own reader."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from beat2g1.dataset import open_dataset

README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
#: The dataset folder the README's loads name.
NAME = "english-dataset"


def _blocks() -> dict[str, str]:
    """The Python blocks of the README's dataset section, by the library each imports first."""
    start = README.index("\n## The dataset format")
    section = README[start:README.index("\n## ", start + 4)]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    return {re.search(r"^import (\w+)", block, re.M).group(1): block for block in blocks}


def _run(block: str, dataset: Path, monkeypatch) -> dict:
    """Run ``block`` beside ``dataset`` (named :data:`NAME`); its variables."""
    monkeypatch.chdir(dataset.parent)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    return namespace


@pytest.fixture
def release(demo_run, tmp_path):
    """The demo's dataset, under the name the README uses, in a folder of this test's own."""
    (tmp_path / NAME).symlink_to(demo_run[0] / "dataset")
    return tmp_path / NAME


def test_the_readme_has_the_four_loads():
    assert {"glob", "duckdb", "datasets", "torch"} <= set(_blocks())


def test_pandas_load(release, monkeypatch):
    clips = _run(_blocks()["glob"], release, monkeypatch)["clips"]
    ours = open_dataset(release)
    assert sorted(clips["clip_id"]) == sorted(ours.clip_ids)
    assert list(clips.columns) == ["clip_id", "speaker", "split", "num_frames", "transcript"]


def test_duckdb_load(release, monkeypatch):
    hours = _run(_blocks()["duckdb"], release, monkeypatch)["hours"]
    totals = open_dataset(release).manifest.totals
    assert int(hours["clips"].sum()) == totals.clips
    assert abs(float(hours["hours"].sum()) - totals.hours) < 1e-9


def test_datasets_load_decodes_the_audio_out_of_the_box(release, monkeypatch, tmp_path):
    """No ``Audio(decode=False)``: the row's audio is decoded by torchcodec, and equals the stored samples."""
    import datasets

    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", str(tmp_path / "hf-cache"))  # not the user's cache
    namespace = _run(_blocks()["datasets"], release, monkeypatch)
    first = open_dataset(release).split("val")[namespace["ds"]["val"][0]["clip_id"]]
    assert namespace["rate"] == 16000 and namespace["samples"].dtype == np.float32
    np.testing.assert_array_equal(namespace["samples"], first.audio.samples)


def test_torch_dataloader_load(release, monkeypatch):
    batch = _run(_blocks()["torch"], release, monkeypatch)["batch"]
    assert tuple(batch.shape) == (8, 60, 39) and str(batch.dtype) == "torch.float32"
    assert abs(float(batch.mean())) < 1.0  # normalised with the training split's statistics
