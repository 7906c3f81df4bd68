"""Shared fixtures: the G1 model (loaded once) and reproducible random in-limit motions."""

from __future__ import annotations

import numpy as np
import pytest

from beat2g1.robot import G1, load_g1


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
    session; tests read it and never write into it."""
    from beat2g1.sample import write_sample_corpus

    out = tmp_path_factory.mktemp("sample")
    return out, write_sample_corpus(out)


@pytest.fixture(scope="session")
def short_sample_corpus(tmp_path_factory):
    """``(out, root)``: the sample corpus's first three speakers with 12-16 s takes instead of 30-60 s, written once
    per session, for the tests of the build's machinery (caching, kill and resume, executors, sources), whose builds
    then retarget a third of the frames; tests read it and never write into it."""
    from beat2g1.sample import CorpusSize, SampleConfig, write_sample_corpus

    out = tmp_path_factory.mktemp("short_sample")
    return out, write_sample_corpus(out, SampleConfig(min_take_seconds=12.0, max_take_seconds=16.0),
                                    size=CorpusSize(speakers=3))


def small_renders():
    """The demo's renders at test size: a few frames, tiny images (rendering is ~0.1 s per frame on a CPU)."""
    from beat2g1.demo import DemoRenders

    return DemoRenders(clip_frames=3, tile_size=(96, 108), replay_seconds=0.3, replay_size=(96, 64),
                       val_seconds=0.3, val_size=(128, 72), fps=10.0)


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """The demo's dataset part (sample -> segment -> retarget -> filter -> ablate), run once per test session."""
    from beat2g1.demo import run_demo

    out = tmp_path_factory.mktemp("demo")
    return out, run_demo(out, progress=False, benchmark=None, renders=small_renders(), real_take=False)


@pytest.fixture(scope="session")
def demo_benchmark(demo_run):
    """The demo's benchmark part at test size, on the demo dataset (into its own folder)."""
    from beat2g1.demo import BenchmarkDemoConfig, run_benchmark_demo

    out = demo_run[0] / "benchmark"
    # Test size: 2 SGDiT samples per input (MM needs 20; no test reads the SGDiT rows' MM, the reference rows keep it).
    from benchmark.scoring import PreviewConfig

    config = BenchmarkDemoConfig(fgd_epochs=2, sgdit_steps=20, sgdit_samples=2, previews=1,
                                 preview=PreviewConfig(seconds=0.3, fps=10.0, width=128, height=72),
                                 renders=small_renders())
    return out, run_benchmark_demo(out, demo_run[0] / "dataset", config, progress=False)
