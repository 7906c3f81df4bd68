"""One source interface: a third source (tests/pipeline/toy_source.py, one module) builds like BEAT2 and the SMPL-X
parameter folders, through the same build, split, stages and manifest; a job's paths are absolute."""

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from beat2g1.dataset import load_manifest, open_dataset, verify
from beat2g1.errors import Beat2g1Error, NonFiniteError
from beat2g1.pipeline import Beat2Source, BuildConfig, MotionsSource, SplitConfig, build, dry_run, make_job, walk
from beat2g1.pipeline.build import _job
from beat2g1.pipeline.source import Source
from beat2g1.quarantine import NUMERIC_FAILURES, QUARANTINED
from beat2g1.retarget import RetargetConfig
from beat2g1.sample import BODY_MODEL_FILE
from beat2g1.segment import SegmentConfig
from beat2g1.smplx import ParamsFileError
from filters import load_config
from tests.pipeline.helpers import digests
from tests.pipeline.toy_source import ToySource

WINDOW = 180  # frames: 6 s clips


@pytest.fixture(scope="module")
def toy(tmp_path_factory, short_sample_corpus):
    """Three toy takes (two speakers) from sample motions (12-16 s: two windows of :data:`WINDOW` each), a misnamed
    file, and the stand-in body model."""
    sample = short_sample_corpus[1]
    root = tmp_path_factory.mktemp("toy")
    for take, name in (("1_ada_0_1_1", "ada__one"), ("1_ada_0_2_2", "ada__two"), ("2_bram_0_73_73", "bram__one")):
        motion = sample / "smplxflame_30" / f"{take}.npz"
        shutil.copy(motion, root / f"{name}.npz")
    shutil.copy(sample / "smplxflame_30" / "1_ada_0_1_1.npz", root / "nameless.npz")
    (root / "splits.txt").write_text("ada__one train\nada__two val\n")
    return root, sample.parent / BODY_MODEL_FILE


def test_a_third_source_is_one_module_and_builds_like_the_others(toy, tmp_path):
    root, body = toy
    source = ToySource(root, window=WINDOW)
    assert isinstance(source, Source)  # the interface's members, nothing else
    out = tmp_path / "out"
    config = BuildConfig(split=SplitConfig(held_out=("bram",)))
    report = build(source, out, str(body), config, workers=1, progress=False)
    assert report.takes == 3 and report.ran["segment"] == 3 and report.clips > 3
    assert [q["stage"] for q in report.quarantined] == ["discover"]
    assert report.quarantined[0]["error_type"] == "ToyFileError" and "nameless.npz" in report.quarantined[0]["item"]
    assert verify(out) == []
    manifest = load_manifest(out)
    assert manifest.stage_configs["source"] == {"kind": "toy-windows", "window": WINDOW}
    assert manifest.split["val_speakers"] == ["bram"]
    assert set(manifest.stages) == {"segment", "retarget", "statistics"}
    clips = list(open_dataset(out))
    assert clips and all(c.num_frames == WINDOW and not c.audio.samples.any() for c in clips)
    assert {c.split for c in clips if c.speaker == "bram"} == {"val"}
    assert all(set(c.provenance) >= {"segment_key", "retarget_key", "statistics_key"} for c in clips)
    # The same cache: nothing re-runs, the same bytes; another window re-runs only the toy's first stage onwards.
    before = digests(out)
    assert build(source, out, str(body), config, workers=1, progress=False).ran == {} and digests(out) == before
    plan = dry_run(ToySource(root, window=WINDOW + 20), out, str(body), config)[-1]
    assert "segment run 3" in plan and "segment cached" not in plan


def test_the_split_file_of_a_source_is_read_by_the_one_split(toy):
    root, _ = toy
    source = ToySource(root)
    takes = source.discover().takes
    splits, info = SplitConfig(method="csv").assign(takes, source)
    assert splits == {"ada__one": "train", "ada__two": "val", "bram__one": "unlisted"} and info == {"method": "csv"}
    splits, info = SplitConfig().assign(takes, source)  # two speakers: the last one in natural order is held out
    assert info["val_speakers"] == ["bram"] and splits["ada__one"] == "train"


@dataclass(frozen=True)
class Faulty(ToySource):
    """The toy source whose first stage raises ``failure`` on take ``ada__two`` (an injected fault)."""

    failure: type[BaseException] = KeyError

    def segment(self, take, segment, folder, body_model):
        if take.id == "ada__two":
            raise self.failure("injected")
        return super().segment(take, segment, folder, body_model)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_bug_stops_the_build_with_its_traceback_and_the_item(toy, tmp_path, workers):
    """A KeyError (once quarantined as "a record missing a field") in the toolkit's own code stops the build, in this
    process or from a worker process, with a note naming the stage and the take it was computing."""
    root, body = toy
    with pytest.raises(KeyError, match="injected") as caught:
        build(Faulty(root, window=WINDOW), tmp_path / "out", str(body), workers=workers, progress=False)
    notes = getattr(caught.value, "__notes__", [])
    assert any("stage 'segment' on 'ada__two'" in note and "bug" in note for note in notes), notes
    assert not (tmp_path / "out" / "manifest.json").exists()


@pytest.mark.parametrize("failure", [np.linalg.LinAlgError, NonFiniteError, ParamsFileError])
def test_the_family_and_the_named_numeric_failures_are_quarantined(toy, tmp_path, failure):
    """A bad recording (an error of the family, naming the file) or a numeric failure of one take is quarantined with
    its stage and type; the walk goes on (nothing of the take's is cached)."""
    root, body = toy
    assert issubclass(failure, QUARANTINED) and (failure in NUMERIC_FAILURES or issubclass(failure, Beat2g1Error))
    fault = (lambda message: failure(root, "file", message, "fix it")) if failure is ParamsFileError else failure
    source = Faulty(root, window=WINDOW, failure=fault)
    job = make_job(str(tmp_path / "cache"), source, SegmentConfig(), RetargetConfig(), load_config(), str(body),
                   "body", {})
    [take] = [take for take in source.discover().takes if take.id == "ada__two"]
    result = walk(job, take)
    assert [(q.stage, q.item, q.error_type) for q in result.quarantined] == [("segment", "ada__two",
                                                                              failure.__name__)]
    assert result.tallies["segment"].failed == 1 and result.clips == ()
    assert not list((tmp_path / "cache").glob("segment/*/*"))  # no entry (a hidden temporary one is removed)


def test_a_jobs_paths_are_absolute_for_workers_that_run_in_another_folder(tmp_path, monkeypatch):
    """A Ray worker runs in the folder its node was started from: a relative cache or source path would be read and
    written there, not where the driver assembles the dataset."""
    monkeypatch.chdir(tmp_path)
    Path("body.npz").write_bytes(b"a stand-in")
    job, _ = _job(Beat2Source("beat2"), BuildConfig(), Path("out") / "cache", "body.npz")
    assert job.cache_root == str(tmp_path / "out" / "cache") and job.source.root == tmp_path / "beat2"
    assert MotionsSource("motions").root == tmp_path / "motions"
