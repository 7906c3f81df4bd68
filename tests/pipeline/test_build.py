"""beat2g1 build: caching per stage, code fingerprints in the keys, quarantine, copied takes, determinism,
kill-and-resume, the executors, one retarget stage for ``beat2g1 retarget`` and the build."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from beat2g1.dataset import open_dataset, verify
from beat2g1.errors import ConfigurationError
from beat2g1.fingerprint import module_closure
from beat2g1.pipeline import (
    EXECUTORS,
    Beat2Source,
    BuildConfig,
    LocalPool,
    SplitConfig,
    beat2_source,
    build,
    dry_run,
    make_executor,
    speaker_order,
    stages,
)
from beat2g1.sample import BODY_MODEL_FILE, break_files
from filters import load_config
from tests.pipeline.helpers import digests

TAKES = ("1_ada_0_1_1", "2_bram_0_73_73", "3_cleo_0_3_3")  # two clean takes and one with a broken WAV
CONFIG = BuildConfig(split=SplitConfig(held_out=("2_bram",)))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory, short_sample_corpus):
    """A small BEAT2 tree: three takes of the sample corpus of short takes, and the stand-in body model."""
    sample = short_sample_corpus[1]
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
    report = build(Beat2Source(root), out, str(body), CONFIG, workers=2, progress=False)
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
    # Per stage: entries computed, found cached, failed, and the seconds spent computing them (summed over workers).
    assert run["stages"]["segment"] | {"seconds": 0, "cpu_seconds": 0} == {"ran": 2, "cached": 0, "failed": 1,
                                                                           "seconds": 0, "cpu_seconds": 0}
    assert run["stages"]["retarget"]["ran"] == report.clips and run["stages"]["statistics"]["cpu_seconds"] > 0


def test_a_take_without_its_textgrid_and_the_other_broken_kinds_are_quarantined_with_their_reasons(
        corpus, reference, tmp_path):
    """The kinds of broken take a larger sample corpus adds, each made from a copy of a clean take: the take missing
    its TextGrid is quarantined at discovery (MissingPartnerError, on its npz, naming the missing file), the others
    at segment with the reader's typed error; the clean takes' clips are the same (cached)."""
    root, body = corpus
    tree = tmp_path / "corpus" / root.name
    shutil.copytree(root, tree)
    kinds = {"missing_textgrid": "1_ada_0_61_61", "nan_poses": "1_ada_0_62_62", "truncated_wav": "1_ada_0_63_63"}
    for kind, take in kinds.items():
        for folder, suffix in (("smplxflame_30", ".npz"), ("wave16k", ".wav"), ("textgrid", ".TextGrid")):
            shutil.copy(root / folder / f"1_ada_0_1_1{suffix}", tree / folder / f"{take}{suffix}")
        break_files(tree, take, kind)
    out = tmp_path / "out"
    shutil.copytree(reference[0] / "cache", out / "cache")
    report = build(Beat2Source(tree), out, str(body), CONFIG, workers=1, progress=False)
    assert report.ran == {} and report.kept == reference[1].kept and report.takes == len(TAKES) + 2
    got = {(q["stage"], q["item"], q["error_type"]) for q in report.quarantined}
    assert got == {("segment", "3_cleo_0_3_3", "AudioFileError"),
                   ("discover", str(tree / "smplxflame_30" / "1_ada_0_61_61.npz"), "MissingPartnerError"),
                   ("segment", "1_ada_0_62_62", "NonFiniteFramesError"),
                   ("segment", "1_ada_0_63_63", "AudioFileError")}
    run = json.loads((out / "run_report.json").read_text())
    reasons = {q["item"].split("/")[-1]: q["message"] for q in run["quarantined"]}
    assert "take 1_ada_0_61_61 has no textgrid/1_ada_0_61_61.TextGrid" in reasons["1_ada_0_61_61.npz"]
    assert "poses: NaN/inf values" in reasons["1_ada_0_62_62"] and "truncated" in reasons["1_ada_0_63_63"]
    assert verify(out) == []


def test_rebuild_is_cached_and_byte_identical(corpus, reference, tmp_path):
    root, body = corpus
    out, _ = reference
    before = digests(out)
    again = build(Beat2Source(root), out, str(body), CONFIG, workers=1, progress=False)
    assert again.ran == {} and digests(out) == before
    assert again.cached == {"segment": 2, "retarget": again.clips, "statistics": again.clips}
    elsewhere = tmp_path / "other"
    build(Beat2Source(root), elsewhere, str(body), CONFIG, workers=1, progress=False)
    assert digests(elsewhere) == before  # same inputs and config, same bytes


def test_a_build_in_the_drivers_process_writes_the_pools_bytes_whatever_its_blas_threads(corpus, reference, tmp_path):
    from threadpoolctl import threadpool_limits

    root, body = corpus
    out, _ = reference
    with threadpool_limits(limits=2):   # as a shell without OPENBLAS_NUM_THREADS=1 (the suite sets it) runs it
        build(Beat2Source(root), tmp_path, str(body), CONFIG, workers=1, progress=False, time_limit_s=None)
    assert digests(tmp_path) == digests(out)


def test_changing_a_stage_config_reruns_it_and_later_stages_only(corpus, reference, tmp_path):
    root, body = corpus
    out, report = reference
    work = tmp_path / "work"
    shutil.copytree(out, work)
    toml = Path(__file__).resolve().parents[2] / "filters" / "defaults.toml"
    changed = tmp_path / "filters.toml"
    changed.write_text(toml.read_text().replace("cutoff_hz = 6.0", "cutoff_hz = 7.0"))
    config = BuildConfig(split=CONFIG.split, filters_config=str(changed))
    plan = dry_run(Beat2Source(root), work, str(body), config)
    assert plan[-1].startswith("summary:") and f"statistics run {report.clips}" in plan[-1]
    # Failures are not cached: the quarantined take is tried again, the two good ones are reused.
    assert "retarget cached" in plan[-1] and "segment cached 2, segment run 1" in plan[-1]
    rerun = build(Beat2Source(root), work, str(body), config, workers=1, progress=False)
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
    resumed = build(Beat2Source(root), out, str(body), CONFIG, workers=1, progress=False)
    assert 0 < resumed.ran.get("retarget", 0) < resumed.clips  # cached stages were not redone
    assert digests(out) == digests(reference[0])


def test_a_hanging_take_is_stopped_at_the_time_limit_and_quarantined_while_the_build_goes_on(
        corpus, reference, tmp_path, monkeypatch):
    root, body = corpus
    segment = Beat2Source.segment

    def hang_on_one_take(self, take, *args):  # an infinite loop in one take's first stage (workers are forked)
        while take.id == "3_cleo_0_3_3":
            pass
        return segment(self, take, *args)

    monkeypatch.setattr(Beat2Source, "segment", hang_on_one_take)
    shutil.copytree(reference[0] / "cache", tmp_path / "cache")
    report = build(Beat2Source(root), tmp_path, str(body), CONFIG, workers=2, progress=False, time_limit_s=2.0)
    assert [q for q in report.quarantined if q["item"] == "3_cleo_0_3_3"] == [{
        "stage": "executor", "item": "3_cleo_0_3_3", "error_type": "TimeLimitExceeded",
        "message": "take '3_cleo_0_3_3' ran for more than the time limit of 2 s; its worker was stopped (SIGKILL) "
                   "and the run went on"}]
    assert json.loads((tmp_path / "run_report.json").read_text())["time_limit_s"] == 2.0
    assert digests(tmp_path) == digests(reference[0])  # the other takes' clips, as without the hang


def test_ray_executor_gives_the_same_shards(corpus, reference, tmp_path):
    ray = pytest.importorskip("ray", reason="the Ray executor needs the `ray` extra")
    root, body = corpus
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        build(Beat2Source(root), tmp_path, str(body), CONFIG, executor="ray", progress=False)
    finally:
        ray.shutdown()
    assert digests(tmp_path) == digests(reference[0])


def test_split_rules(sample_corpus):
    from beat2g1.beat2 import discover

    root = sample_corpus[1]
    corpus, source = discover(root), Beat2Source(root)
    takes = source.discover().takes
    splits, info = SplitConfig().assign(takes, source)
    assert info["val_speakers"] == ["4_dario", "5_eun", "6_farid"]  # the three highest speaker ids
    assert {splits[str(t.take_id)] for t in corpus.takes if t.take_id.speaker == "1_ada"} == {"train"}
    csv, info = SplitConfig(method="csv").assign(takes, source)
    assert info == {"method": "csv"} and {csv[str(t.take_id)] for t in corpus.takes} == {"train", "val", "test"}
    assert all(csv[str(t.take_id)] == t.split for t in corpus.takes)
    with pytest.raises(ConfigurationError, match="speaker '9_nobody' is not a speaker of the source"):
        SplitConfig(held_out=("9_nobody",)).assign(takes, source)
    with pytest.raises(ConfigurationError, match="split.method"):
        SplitConfig(method="random").assign(takes, source)
    # Natural order (runs of digits as numbers), and never every speaker: a source of three holds out two.
    few = [t for t in takes if t.speaker in ("1_ada", "2_bram", "3_cleo")]
    assert SplitConfig().assign(few, source)[1]["val_speakers"] == ["2_bram", "3_cleo"]
    assert speaker_order(["10_kieks", "2_scott", "subject10", "subject2"]) == ["2_scott", "10_kieks", "subject2",
                                                                              "subject10"]


def test_shards_are_plain_parquet_for_duckdb(reference):
    duckdb = pytest.importorskip("duckdb")
    out, report = reference
    query = f"select split, count(*) from '{out}/shard-*.parquet' group by split order by split"
    assert duckdb.sql(query).fetchall() == [("train", sum(1 for c in open_dataset(out) if c.split == "train")),
                                            ("val", sum(1 for c in open_dataset(out) if c.split == "val"))]


def test_each_stage_fingerprints_its_own_code_and_never_a_later_stage(corpus):
    source = Beat2Source(corpus[0])
    segment, retarget = module_closure(*source.code), module_closure("beat2g1.pipeline.retargeting")
    assert "beat2g1.segment" in segment and "beat2g1.beat2.textgrid" in segment
    assert not any(m.startswith(("beat2g1.retarget", "filters", "beat2g1.pipeline.stages")) for m in segment)
    assert "beat2g1.retarget.solver" in retarget and "beat2g1.smplx.kinematics" in retarget
    assert not any(m.startswith("filters") for m in retarget)
    job = stages.make_job("cache", source, CONFIG.segment, stages.RetargetConfig(), load_config(), str(corpus[1]),
                          "body", {"g1.xml": "robot"})
    codes = {name: identity["code"] for name, identity in job.identities.items()}
    assert len(set(codes.values())) == 3 and all(len(code) == 64 for code in codes.values())


def test_a_new_statistic_reruns_only_the_statistics_stage(corpus, reference, tmp_path):
    from filters.registry import Filter, register, unregister

    root, body = corpus
    out, report = reference
    shutil.copytree(out / "cache", tmp_path / "cache")
    register(Filter(name="toy_statistic", statistics=toy_statistics))
    try:
        plan = dry_run(Beat2Source(root), tmp_path, str(body), CONFIG)[-1]
        assert f"statistics run {report.clips}" in plan and "retarget run" not in plan and "segment run 1" in plan
        rebuilt = build(Beat2Source(root), tmp_path, str(body), CONFIG, workers=1, progress=False)
    finally:
        unregister("toy_statistic")
    assert rebuilt.ran == {"statistics": report.clips}  # segment and retarget entries found in the cache
    assert rebuilt.cached == {"segment": 2, "retarget": report.clips, "statistics": 0}


def toy_statistics(clip, section) -> dict:
    """A statistic registered at run time: the clip's audio length in seconds."""
    return {"toy_statistic.audio_s": float(clip.audio_seconds)}


def test_a_copied_take_gets_its_own_clips_and_a_duplicate_id_is_quarantined(corpus, reference, tmp_path,
                                                                              monkeypatch):
    root, body = corpus
    copied = tmp_path / "corpus" / root.name  # take 1_ada_0_1_1 and a byte-identical copy named 1_ada_0_99_99
    for folder, suffix in (("smplxflame_30", ".npz"), ("wave16k", ".wav"), ("textgrid", ".TextGrid")):
        (copied / folder).mkdir(parents=True)
        for name in ("1_ada_0_1_1", "1_ada_0_99_99"):
            shutil.copy(root / folder / f"1_ada_0_1_1{suffix}", copied / folder / f"{name}{suffix}")
    out = tmp_path / "out"
    shutil.copytree(reference[0] / "cache", out / "cache")
    config = BuildConfig(split=SplitConfig(held_out=("1_ada",)))
    built = build(Beat2Source(copied), out, str(body), config, workers=1, progress=False)
    clips = [c.clip_id for c in open_dataset(out)]
    assert built.quarantined == () and built.ran["segment"] == 1  # the copy has its own entry, the original cached
    assert len(clips) == len(set(clips)) == built.kept and {c.split("-")[0] for c in clips} == {"1_ada_0_1_1",
                                                                                              "1_ada_0_99_99"}
    # The old key (file contents only) shared one entry: the copy's clips came back named after the original and the
    # build died in write_shards with "duplicate clip id".  A duplicate id is now quarantined; the build completes.
    monkeypatch.setattr(beat2_source, "segment_inputs", _contents_only)
    shared = build(Beat2Source(copied), tmp_path / "shared", str(body), config, workers=1, progress=False)
    assert shared.ran["segment"] == 1 and {q["error_type"] for q in shared.quarantined} == {"DuplicateClipId"}
    assert len(shared.quarantined) == built.clips // 2 and "1_ada_0_99_99" in shared.quarantined[0]["message"]
    assert verify(tmp_path / "shared") == []


def _contents_only(files) -> tuple[str, ...]:
    from beat2g1.hashing import file_sha256

    return tuple(file_sha256(path) for path in (files.motion, files.audio, files.textgrid))


def test_executors_share_one_interface_and_a_third_is_one_class(corpus, reference, tmp_path, monkeypatch):
    class Reversed:  # a third executor: runs the takes in this process, last first
        def __init__(self, workers, address, time_limit_s):
            pass

        def map(self, task, items):
            return (task(item) for item in reversed(items))

    root, body = corpus
    assert list(LocalPool(2).map(abs, [-1, -2])) in ([1, 2], [2, 1]) and list(LocalPool(1).map(abs, [-3])) == [3]
    with pytest.raises(ConfigurationError, match=f"executor 'spark': expected one of {', '.join(EXECUTORS)}$"):
        make_executor("spark", 1)
    monkeypatch.setitem(EXECUTORS, "reversed", Reversed)
    shutil.copytree(reference[0] / "cache", tmp_path / "cache")
    build(Beat2Source(root), tmp_path, str(body), CONFIG, executor="reversed", progress=False)
    assert digests(tmp_path) == digests(reference[0])


def test_build_and_beat2g1_retarget_write_the_same_record(corpus, reference, tmp_path):
    from beat2g1.retarget import preset
    from beat2g1.retarget.run import SegmentedClips, retarget_clips

    out, _ = reference
    clip = next(iter(open_dataset(out)))
    segment = out / "cache" / "segment" / clip.provenance["segment_key"][:2] / clip.provenance["segment_key"]
    entry = out / "cache" / "retarget" / clip.provenance["retarget_key"][:2] / clip.provenance["retarget_key"]
    for suffix in (".json", ".npz", ".wav"):
        shutil.copy(segment / f"{clip.clip_id}{suffix}", tmp_path / f"{clip.clip_id}{suffix}")
    cached = json.loads((entry / "report.json").read_text())
    assert cached["canonicalization"]["ground_method"] and cached["clip"]["clip_id"] == clip.clip_id
    rows = retarget_clips(SegmentedClips(tmp_path), tmp_path / "g1", corpus[1], preset("default"), progress=False)
    assert rows[0]["error"] is None
    assert json.loads((tmp_path / "g1" / "clips" / f"{clip.clip_id}.json").read_text()) == cached
    with np.load(tmp_path / "g1" / "clips" / f"{clip.clip_id}.npz") as folder, np.load(entry / "motion.npz") as cached:
        assert sorted(folder.files) == sorted(cached.files)
        for name in cached.files:
            np.testing.assert_array_equal(folder[name], cached[name])


def test_every_key_holds_the_code_the_libraries_and_the_asset_files_of_its_stage(corpus, reference, robot):
    """A stage's identity (in its key and the manifest): its code, the installed versions of the libraries it runs
    (mink, mujoco, qpsolvers, daqp, numpy, scipy for the IK; pinocchio, python-fcl, trimesh for the statistics) and
    the sha256 of every robot file it reads (the MJCF and its 35 meshes)."""
    from importlib.metadata import version

    out, _ = reference
    manifest = json.loads((out / "manifest.json").read_text())
    identities = manifest["stages"]
    assert set(identities) == {"segment", "retarget", "statistics"}
    retarget, statistics = identities["retarget"]["dependencies"], identities["statistics"]["dependencies"]
    assert {name: retarget[name] for name in ("mink", "mujoco", "qpsolvers", "daqp", "numpy", "scipy")} == {
        name: version(name) for name in ("mink", "mujoco", "qpsolvers", "daqp", "numpy", "scipy")}
    assert {"pin", "python-fcl", "trimesh", "scipy", "numpy", "mujoco"} <= set(statistics)
    assert "mink" not in identities["segment"]["dependencies"] and "python" in identities["segment"]["dependencies"]
    assert identities["retarget"]["assets"] == identities["statistics"]["assets"] == robot.asset.files()
    assert len(identities["retarget"]["assets"]) == 36 and identities["segment"]["assets"] == {}
    assert all(len(identity["code"]) == 64 for identity in identities.values())


def test_a_library_version_is_in_the_keys_of_the_stages_that_run_it(corpus, reference, monkeypatch):
    from beat2g1 import dependencies

    root, body = corpus
    out, report = reference
    assert f"retarget cached {report.clips}, segment cached 2" in dry_run(Beat2Source(root), out, str(body), CONFIG)[-1]
    installed = dependencies._distributions()
    mink = installed["mink"]

    class Upgraded:  # mink as a newer release would report itself
        metadata, requires, files, read_text = mink.metadata, mink.requires, mink.files, mink.read_text
        version = mink.version + ".post1"

    monkeypatch.setitem(installed, "mink", Upgraded)
    dependencies._versions.cache_clear()
    try:
        plan = dry_run(Beat2Source(root), out, str(body), CONFIG)[-1]
    finally:
        monkeypatch.undo()
        dependencies._versions.cache_clear()
    # The IK runs again (and the statistics, whose key holds the retarget key); segmentation does not use mink.
    assert f"retarget run {report.clips}" in plan and "segment cached 2" in plan and "retarget cached" not in plan


def test_comments_and_docstrings_never_rerun_a_stage_and_a_changed_constant_does():
    """One normal form for every stage's code (beat2g1.fingerprint): the syntax tree without docstrings."""
    from beat2g1.fingerprint import normalised_source

    module = '"""Stops when every target is close."""\nTOLERANCE = 0.005  # m\n\n\ndef done(error):\n' \
             '    """Whether the error (m) is within the tolerance."""\n    return error < TOLERANCE\n'
    reworded = module.replace("# m", "# metres, see the paper").replace("Whether the error", "True when the error")
    reformatted = module.replace("\n\n\ndef", "\n# spacing\n\n\n\ndef").replace("error < TOLERANCE",
                                                                       "(error < TOLERANCE)")
    assert normalised_source(reworded) == normalised_source(reformatted) == normalised_source(module)
    assert normalised_source(module.replace("0.005", "0.004")) != normalised_source(module)
    assert normalised_source(module.replace("<", "<=")) != normalised_source(module)
    solver = (Path(__file__).resolve().parents[2] / "beat2g1" / "retarget" / "solver.py").read_text()
    commented = "# a comment on top\n" + solver.replace('"""', '"""Reworded: ', 1)
    assert normalised_source(commented) == normalised_source(solver)
