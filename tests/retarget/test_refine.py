"""The whole-clip refinement: the filters' invariants hold exactly on real motion, it smooths the per-frame pass,
long clips go in overlapping windows, and a window it cannot satisfy keeps its per-frame result with the reason."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import beat2g1.retarget.clip as clip
from beat2g1.motion.jerk import jerk_magnitudes
from beat2g1.retarget import Retargeter, default_config
from beat2g1.retarget.clip import EXACT_TOLERANCE
from beat2g1.retarget.refine import RefineSpec, acceleration_weights, integrate, tangent_difference
from beat2g1.retarget.se3 import frame_error
from beat2g1.robot import fk
from beat2g1.robot.collision import HullDistances
from beat2g1.rotations import matrix_to_quat_wxyz
from beat2g1.smplx import load_params

KICK = Path(__file__).resolve().parents[1] / "data" / "real" / "phuma_kick.npy"


class Recorder:
    """Keeps the clip problem, the per-frame pass, the refined result and the final (exact) configurations, in the
    solve's frame, of the last retargeted clip."""

    def __init__(self, retargeter: Retargeter, monkeypatch):
        self.seen = {}
        frame_pass, refiner, exact = retargeter.frame_pass.__call__, retargeter.refiner.__call__, retargeter._exact

        def passed(problem, start):
            self.seen["problem"], self.seen["pass"] = problem, frame_pass(problem, start)
            return self.seen["pass"]

        def refined(problem, qpos, *args):
            self.seen["refined"] = refiner(problem, qpos, *args)
            return self.seen["refined"]

        def exactly(*args):
            out = exact(*args)
            self.seen["final"] = out[0]
            return out

        monkeypatch.setattr(retargeter, "frame_pass", _Calling(retargeter.frame_pass, passed))
        monkeypatch.setattr(retargeter, "refiner", _Calling(retargeter.refiner, refined))
        monkeypatch.setattr(retargeter, "_exact", exactly)


class _Calling:
    """``obj`` with its call replaced (attributes pass through)."""

    def __init__(self, obj, call):
        self._obj, self._call = obj, call

    def __call__(self, *args):
        return self._call(*args)

    def __getattr__(self, name):
        return getattr(self._obj, name)


@pytest.fixture(scope="module")
def kick(body):
    return load_params(KICK, body_model=body)[0]


def test_the_filters_invariants_hold_exactly_on_the_real_kick(retargeter, kick, monkeypatch):
    recorder = Recorder(retargeter, monkeypatch)
    result = retargeter(kick)
    problem, qpos = recorder.seen["problem"], recorder.seen["final"]
    poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], retargeter.robot)
    bodies = retargeter.bodies
    rotation = poses.rotations[:, bodies]
    error = frame_error(matrix_to_quat_wxyz(rotation), poses.positions[:, bodies], problem.target_quat,
                        problem.target_pos, rotation)
    assert np.abs(error[problem.held]).max() < 10 * EXACT_TOLERANCE            # held feet: exact
    assert (poses.sole_points[..., 2] - problem.floor[:, :, None]).min() > -10 * EXACT_TOLERANCE
    q = qpos[:, 7:]
    assert np.all(q >= retargeter.robot.joint_lower - 1e-9) and np.all(q <= retargeter.robot.joint_upper + 1e-9)
    # Clearance on the self-collision filter's hulls, every protected pair, every frame.
    hulls = HullDistances(retargeter.robot)
    pairs = retargeter.clearance.pairs
    frame, pair = np.divmod(np.arange(len(q) * len(pairs.margins)), len(pairs.margins))
    distance, _ = hulls.signed(poses.positions[frame], poses.rotations[frame], pairs.mesh_pairs[pair])
    inside = pairs.margins[pair] - distance
    assert inside.max() <= retargeter.config.clearance.tolerance_m + 1e-6 and distance.min() > 0.0
    assert result.report.refinement["fallback_windows"] == ()


def test_the_refinement_smooths_the_per_frame_pass(retargeter, kick, monkeypatch):
    recorder = Recorder(retargeter, monkeypatch)
    retargeter(kick)
    passed, (refined, _) = recorder.seen["pass"].qpos, recorder.seen["refined"]
    weights = acceleration_weights(retargeter.robot, retargeter.config.refine)
    roughness = [float(np.sum((np.diff(tangent_difference(x), axis=0) * weights) ** 2)) for x in (passed, refined)]
    assert roughness[1] < 0.5 * roughness[0]
    jerk = [np.percentile(jerk_magnitudes(fk(x[:, :3], x[:, 3:7], x[:, 7:], retargeter.robot).positions, 30.0), 99)
            for x in (passed, refined)]
    assert jerk[1] < jerk[0]


def test_long_clips_go_in_overlapping_windows_without_a_seam(body, kick, monkeypatch):
    spec = dataclasses.replace(RefineSpec(), window_frames=60, overlap_frames=20)
    retargeter = Retargeter(body, dataclasses.replace(default_config(), refine=spec))
    recorder = Recorder(retargeter, monkeypatch)
    result = retargeter(kick)
    refined, report = recorder.seen["refined"]
    # 146 frames in windows [0, 60), [48, 110), [98, 146), each starting 2 frames before the last one's kept part
    # ended (overlap / 2 before its end) and iterating at least once.
    assert report.iterations >= 3
    steps = np.abs(np.diff(refined[:, 7:], 2, axis=0)).max(axis=1)
    seams = [50, 100]
    assert all(steps[s - 3:s + 3].max() < 3 * np.percentile(steps, 95) for s in seams)
    assert result.report.refinement["fallback_windows"] == ()


def test_a_held_foot_out_of_reach_keeps_the_per_frame_result_with_the_reason(retargeter, kick, monkeypatch):
    original = clip.segment_targets
    foot = next(k for k, t in enumerate(retargeter.config.tasks) if t.body == "right_ankle_roll_link")

    def out_of_reach(*args, **kwargs):
        targets = original(*args, **kwargs)
        positions = targets.positions.copy()
        positions[100:120, foot, 1] -= 0.6      # the planted right foot 60 cm further out, held there
        assert targets.held[100:120, foot].all()
        return dataclasses.replace(targets, positions=positions)

    monkeypatch.setattr(clip, "segment_targets", out_of_reach)
    result = retargeter(kick)
    windows = result.report.refinement["fallback_windows"]
    assert len(windows) == 1 and "out of reach" in windows[0] and windows[0].startswith("frames 0-146")
    assert result.report.contacts["lock_fallback_frames"] > 0       # the pass held it as a heavy task instead
    assert np.isfinite(result.motion.qpos).all()


def test_integrate_inverts_the_tangent_difference(robot):
    rng = np.random.default_rng(3)
    qpos = np.tile(robot.standing_qpos, (5, 1))
    quat = rng.normal(size=(5, 4))
    qpos[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    delta = rng.normal(0.0, 0.1, (4, 35))
    moved = integrate(qpos[:-1], delta)
    both = np.stack([qpos[:-1], moved], axis=1).reshape(-1, 36)
    np.testing.assert_allclose(tangent_difference(both)[::2], delta, atol=1e-12)


def test_a_refinement_of_some_coordinates_solves_the_cut_system_and_leaves_the_rest(retargeter, kick, monkeypatch):
    """The balance refinement's unknowns are the base, legs and waist (``ClipProblem.columns``): its step equals the
    full system's with the other coordinates pinned by a stiff spring, and those keep their values exactly."""
    recorder = Recorder(retargeter, monkeypatch)
    retargeter(kick)
    problem, (qpos, _) = recorder.seen["problem"], recorder.seen["refined"]
    refiner, columns = retargeter.refiner, retargeter.carriers
    assert 0 < columns.sum() < columns.size and columns[:6].all()
    model = refiner._model(problem, qpos, None)
    cut, _, _ = refiner._solve(model.restricted(columns), refiner.weights[columns], 0, 1.0)
    pinned = dataclasses.replace(model, blocks=model.blocks + np.diag(np.where(columns, 0.0, 1e10)))
    full, _, _ = refiner._solve(pinned, refiner.weights, 0, 1.0)
    assert np.abs(full[:, ~columns]).max() < 1e-7
    assert np.abs(full[:, columns] - cut).max() < 1e-6 * max(np.abs(cut).max(), 1e-3)
    moved, _ = refiner(dataclasses.replace(problem, columns=columns), qpos)
    assert np.array_equal(moved[:, 7:][:, ~columns[6:]], qpos[:, 7:][:, ~columns[6:]])
    assert not np.array_equal(moved[:, :7], qpos[:, :7])
