"""beat2g1 build: caching per stage, quarantine, determinism, kill-and-resume, the Ray executor."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from beat2g1.dataset import open_dataset, verify
from beat2g1.pipeline import BuildConfig, SplitConfig, build, dry_run
from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus
from tests.pipeline.helpers import digests

TAKES = ("1_ada_0_1_1", "2_bram_0_73_73", "3_cleo_0_3_3")  # two clean takes and one with a broken WAV
CONFIG = BuildConfig(split=SplitConfig(held_out=("2_bram",)))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """A small BEAT2 tree: three takes of the sample corpus, and the stand-in body model."""
    sample = write_sample_corpus(tmp_path_factory.mktemp("sample"))
    root = tmp_path_factory.mktemp("small") / "beat_english_v2.0.0"
    for folder, suffix in (("smplxflame_30", ".npz"), ("wave16k", ".wav"), ("textgrid", ".TextGrid")):
        (root / folder).mkdir(parents=True)
        for take in TAKES:
            shutil.copy(sample / folder / f"{take}{suffix}", root / folder)
    return root, sample.parent / BODY_MODEL_FILE


@pytest.fixture(scope="module")
def reference(corpus, tmp_path_factory):
    root, body = corpus
    out = tmp_path_factory.mktemp("reference")
    report = build(root, out, str(body), CONFIG, workers=2, progress=False)
    return out, report


def test_build_writes_a_verified_dataset_and_quarantines_the_broken_take(corpus, reference):
    out, report = reference
    assert report.ran == {"segment": 2, "retarget": report.clips, "statistics": report.clips}
    assert [q["item"] for q in report.quarantined] == ["3_cleo_0_3_3"]
    assert report.quarantined[0]["stage"] == "segment" and report.quarantined[0]["error_type"] == "AudioFileError"
    assert verify(out) == []
    dataset = open_dataset(out)
    assert len(dataset) == report.kept > 0 and set(dataset.splits) == {"train", "val"}
    assert {c.speaker for c in dataset.split("val")} == {"2_bram"}
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["split"]["val_speakers"] == ["2_bram"]
    assert manifest["stage_configs"]["retarget"]["name"] == "default"
    run = json.loads((out / "run_report.json").read_text())
    assert run["quarantined"][0]["message"].startswith(str(corpus[0] / "wave16k" / "3_cleo_0_3_3.wav"))


def test_rebuild_is_cached_and_byte_identical(corpus, reference, tmp_path):
    root, body = corpus
    out, _ = reference
    before = digests(out)
    again = build(root, out, str(body), CONFIG, workers=1, progress=False)
    assert again.ran == {} and digests(out) == before
    elsewhere = tmp_path / "other"
    build(root, elsewhere, str(body), CONFIG, workers=1, progress=False)
    assert digests(elsewhere) == before  # same inputs and config, same bytes


def test_changing_a_stage_config_reruns_it_and_later_stages_only(corpus, reference, tmp_path):
    root, body = corpus
    out, report = reference
    work = tmp_path / "work"
    shutil.copytree(out, work)
    toml = Path(__file__).resolve().parents[2] / "filters" / "defaults.toml"
    changed = tmp_path / "filters.toml"
    changed.write_text(toml.read_text().replace("cutoff_hz = 6.0", "cutoff_hz = 7.0"))
    config = BuildConfig(split=CONFIG.split, filters_config=str(changed))
    plan = dry_run(root, work, str(body), config)
    assert plan[-1].startswith("summary:") and f"statistics run {report.clips}" in plan[-1]
    # Failures are not cached: the quarantined take is tried again, the two good ones are reused.
    assert "retarget cached" in plan[-1] and "segment cached 2, segment run 1" in plan[-1]
    rerun = build(root, work, str(body), config, workers=1, progress=False)
    assert rerun.ran == {"statistics": report.clips}
    manifest = json.loads((work / "manifest.json").read_text())
    assert manifest["stage_configs"]["filters"]["high_frequency"]["cutoff_hz"] == 7.0


def test_killed_build_resumes_to_identical_shards(corpus, reference, tmp_path):
    root, body = corpus
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "beat2g1", "build", "--beat2", str(root), "--out", str(out), "--body-model",
               str(body), "--workers", "1", "--val-speakers", "2_bram", "--quiet"]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    def published() -> list:  # complete retarget entries (in-progress ones are hidden ".<key>.tmp" folders)
        return [p for p in (out / "cache" / "retarget").glob("*/*") if not p.name.startswith(".")]

    deadline = time.time() + 120
    while time.time() < deadline and not published():
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGKILL)  # mid-build: some clips retargeted, the rest not
    process.wait()
    assert not (out / "manifest.json").exists()
    resumed = build(root, out, str(body), CONFIG, workers=1, progress=False)
    assert 0 < resumed.ran.get("retarget", 0) < resumed.clips  # cached stages were not redone
    assert digests(out) == digests(reference[0])


def test_ray_executor_gives_the_same_shards(corpus, reference, tmp_path):
    ray = pytest.importorskip("ray", reason="the Ray executor needs the `ray` extra")
    root, body = corpus
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        build(root, tmp_path, str(body), CONFIG, executor="ray", progress=False)
    finally:
        ray.shutdown()
    assert digests(tmp_path) == digests(reference[0])


def test_split_rules(tmp_path):
    from beat2g1.beat2 import discover

    corpus = discover(write_sample_corpus(tmp_path))
    splits, info = SplitConfig().assign(corpus)
    assert info["val_speakers"] == ["4_dario", "5_eun", "6_farid"]  # the three highest speaker ids
    assert {splits[str(t.take_id)] for t in corpus.takes if t.take_id.speaker == "1_ada"} == {"train"}
    csv, info = SplitConfig(method="csv").assign(corpus)
    assert info == {"method": "csv"} and {csv[str(t.take_id)] for t in corpus.takes} == {"train", "val", "test"}
    assert all(csv[str(t.take_id)] == t.split for t in corpus.takes)
    with pytest.raises(ValueError, match="not in the corpus"):
        SplitConfig(held_out=("9_nobody",)).assign(corpus)
    with pytest.raises(ValueError, match="split.method"):
        SplitConfig(method="random").assign(corpus)


def test_shards_are_plain_parquet_for_duckdb(reference):
    duckdb = pytest.importorskip("duckdb")
    out, report = reference
    query = f"select split, count(*) from '{out}/shard-*.parquet' group by split order by split"
    assert duckdb.sql(query).fetchall() == [("train", sum(1 for c in open_dataset(out) if c.split == "train")),
                                            ("val", sum(1 for c in open_dataset(out) if c.split == "val"))]
