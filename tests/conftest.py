"""Shared fixtures: the G1 model (loaded once) and reproducible random in-limit motions."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # `make test` runs one worker per core: BLAS and OpenMP (torch) thread pools beside it would oversubscribe the
    # cores. Set before numpy or torch is first imported.
    for _threads in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_threads, "1")
    # A numba cache of its own per worker: two workers compiling librosa's guvectorized functions into librosa's
    # __pycache__ at once left an index that segfaulted every later process (seen on a fresh clone).
    import tempfile

    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(
        tempfile.gettempdir(), f"beat2g1-numba-{os.environ.get('PYTEST_XDIST_TESTRUNUID', 'run')}-"
        f"{os.environ['PYTEST_XDIST_WORKER']}"))

import numpy as np  # noqa: E402
import pytest

from beat2g1.robot import G1, load_g1

#: Session fixtures too costly to build twice. ``make test`` runs ``pytest -n auto --dist loadgroup``: the tests
#: that use one of these form one group that runs in one worker (xdist hands out the largest groups first, so the
#: two groups start at once in different workers), and ``demo_run`` itself is built once per run for all workers
#: (:func:`_once_per_run`). The most specific fixture comes first.
SHARED_FIXTURES = ("demo_benchmark", "demo_run")


def pytest_collection_modifyitems(config, items):
    for item in items:
        group = next((name for name in SHARED_FIXTURES if name in item.fixturenames), None)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))


def _once_per_run(tmp_path_factory, name: str, make):
    """``(folder, make(folder))``, made once per test run: under pytest-xdist the first worker to ask makes it in the
    run's shared temporary folder while any other waits on a lock, then reads the pickled result."""
    import pickle
    import shutil

    from filelock import FileLock

    if "PYTEST_XDIST_WORKER" not in os.environ:
        out = tmp_path_factory.mktemp(name)
        return out, make(out)
    root = tmp_path_factory.getbasetemp().parent
    out, done = root / name, root / f"{name}.pickle"
    with FileLock(root / f"{name}.lock"):
        if not done.exists():
            shutil.rmtree(out, ignore_errors=True)  # what a worker that failed left
            out.mkdir()
            done.write_bytes(pickle.dumps(make(out)))
    return out, pickle.loads(done.read_bytes())


@pytest.fixture(scope="session")
def robot() -> G1:
    return load_g1()


def random_motion(robot: G1, frames: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """In-limit joint angles and a floating base that moves and turns (random walk, random quats)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.joint_lower, robot.joint_upper, (frames, robot.joint_lower.size))
    root_pos = robot.standing_root_position + np.cumsum(rng.normal(0.0, 0.05, (frames, 3)), axis=0)
    quat = rng.normal(size=(frames, 4))
    return root_pos, quat / np.linalg.norm(quat, axis=1, keepdims=True), q


@pytest.fixture(scope="session")
def sample_corpus(tmp_path_factory):
    """``(out, root)``: the sample corpus (``write_sample_corpus``) and its BEAT2 language folder, written once per
    run (for all workers); tests read it and never write into it."""
    from beat2g1.sample import write_sample_corpus

    return _once_per_run(tmp_path_factory, "sample", write_sample_corpus)


@pytest.fixture(scope="session")
def short_sample_corpus(tmp_path_factory):
    """``(out, root)``: the sample corpus's first three speakers with 12-16 s takes instead of 30-60 s, written once
    per run, for the tests of the build's machinery (caching, kill and resume, executors, sources), whose builds
    then retarget a third of the frames; tests read it and never write into it."""
    from beat2g1.sample import CorpusSize, SampleConfig, write_sample_corpus

    config, size = SampleConfig(min_take_seconds=12.0, max_take_seconds=16.0), CorpusSize(speakers=3)
    return _once_per_run(tmp_path_factory, "short_sample", lambda out: write_sample_corpus(out, config, size=size))


def small_renders():
    """The demo's renders at test size: a few frames, tiny images (rendering is ~0.1 s per frame on a CPU)."""
    from beat2g1.demo import DemoRenders

    return DemoRenders(clip_frames=3, tile_size=(96, 108), replay_seconds=0.3, replay_size=(96, 64),
                       val_seconds=0.3, val_size=(128, 72), fps=10.0)


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """The demo's dataset part (sample -> segment -> retarget -> filter -> ablate), run once per test run; tests
    read it and never write into it."""
    from beat2g1.demo import run_demo

    return _once_per_run(tmp_path_factory, "demo", lambda out: run_demo(out, progress=False, benchmark=None,
                                                                           renders=small_renders(), real_take=False))


@pytest.fixture(scope="session")
def demo_benchmark(demo_run, tmp_path_factory):
    """The demo's benchmark part at test size, on a copy of the demo dataset (``out / "dataset"``: the benchmark
    writes its encoder there, while other tests read the demo's) into a folder of its own."""
    import shutil

    from beat2g1.demo import BenchmarkDemoConfig, run_benchmark_demo

    out = tmp_path_factory.mktemp("demo_benchmark")
    shutil.copytree(demo_run[0] / "dataset", out / "dataset", ignore=shutil.ignore_patterns("cache"))
    # Test size: a narrow FGD encoder (tests/benchmark/test_fgd.py's SMALL), 1 SGDiT sample per input (MM needs 20;
    # no test reads the SGDiT rows' MM, the reference rows keep it).
    from benchmark.scoring import PreviewConfig

    config = BenchmarkDemoConfig(fgd_epochs=2, fgd_channels=(4, 8, 8), sgdit_steps=20, sgdit_samples=1, previews=1,
                                 preview=PreviewConfig(seconds=0.3, fps=10.0, width=128, height=72),
                                 renders=small_renders())
    return out, run_benchmark_demo(out, out / "dataset", config, progress=False)
