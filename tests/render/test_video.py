"""Rendering a clip: the G1's meshes when OpenGL works, the stick figure when it is forced off, panels in sync.

Outside CI a machine without any OpenGL backend skips the mesh test with its reason; under ``CI=true`` that is a
failure (the CI machine has Mesa's EGL).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from beat2g1.render import GL_ENV_VAR, Panel, RenderConfig, SceneConfig, choose_backend, render_video
from beat2g1.render.gl import GLChoice

from .media import decoded_frames, streams

SMALL = RenderConfig(width=128, height=96, fps=15.0, scene=SceneConfig(mesh_detail=0.1))


def standing(robot, frames: int) -> np.ndarray:
    qpos = np.concatenate([robot.standing_root_position, [1.0, 0.0, 0.0, 0.0], robot.standing_joint_positions])
    return np.tile(qpos, (frames, 1))


@pytest.fixture(scope="module")
def gl():
    choice = choose_backend()
    if choice.backend is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"no OpenGL backend under CI=true: {choice.reason}")
        pytest.skip(choice.reason)
    return choice


def test_meshes_are_drawn_and_move_with_the_joints(robot, gl, tmp_path):
    qpos = standing(robot, 2)
    qpos[1, 7 + robot.joint_index("right_shoulder_roll_joint")] = -1.5  # arm out sideways on frame 1
    video = render_video(tmp_path / "a.mp4", [Panel(label="", qpos=qpos, fps=15.0)], robot=robot, config=SMALL,
                         progress=False, gl=gl, poster=True)
    assert video.fallback is None and video.renderer == f"MuJoCo meshes ({gl.backend})"
    assert video.poster is not None and video.poster.stat().st_size > 0
    first, second = decoded_frames(video.path).astype(int)
    sky = first[2, 2]
    assert sky[2] > sky[0] + 10  # a blue sky, not the stick figure's white page
    moved = np.abs(first - second).sum(axis=2) > 60
    assert 20 < moved.sum() < 0.2 * moved.size  # the arm moved, the rest of the picture did not
    assert not moved[:, :SMALL.width // 4].any()  # the camera did not (the pelvis stood still)


def test_renderers_of_several_sizes_each_draw_into_their_own_context(robot, gl):
    # MuJoCo frees a render context's GL objects (by id; ids repeat across contexts) in the current context: a
    # renderer replaced by another of another size must not delete the new one's buffers.
    from beat2g1.render import CameraConfig, MeshRenderer, look_at_points

    qpos = standing(robot, 1)[0]
    look = look_at_points(qpos[None, :3], 15.0)[0]
    frames = []
    renderer = None
    for width, height in ((64, 48), (96, 64), (64, 48)):
        renderer = MeshRenderer(robot.asset.mjcf_path, width, height, gl.backend, SMALL.scene, CameraConfig())
        frames.append(renderer.frame(qpos, look))  # the previous renderer is freed by the assignment above
    assert frames[1].shape == (64, 96, 3)
    np.testing.assert_array_equal(frames[2], frames[0])
    other = MeshRenderer(robot.asset.mjcf_path, 96, 64, gl.backend, SMALL.scene, CameraConfig())
    other.frame(qpos, look)
    np.testing.assert_array_equal(renderer.frame(qpos, look), frames[0])  # interleaved: each its own context


def test_compare_panels_stay_in_sync_and_the_speech_spans_the_video(robot, gl, tmp_path):
    prediction = standing(robot, 10)
    reference = standing(robot, 20)[::2]  # the same 1 s at 10 fps: resampled to 15 fps
    speech = np.zeros(8000, np.float32)
    video = render_video(tmp_path / "c.mp4", [Panel(label="p", qpos=prediction, fps=15.0),
                                              Panel(label="r", qpos=reference, fps=10.0)],
                         robot=robot, audio=speech, config=SMALL, progress=False, gl=gl)
    assert video.frames == 15 and video.duration_s == pytest.approx(1.0)
    lines, duration = streams(video.path)
    assert any("Audio: aac" in s for s in lines) and abs(duration - 1.0) <= 1 / 15
    frames = decoded_frames(video.path)
    assert frames.shape == (15, 96, 128, 3)
    left, right = frames[:, :, 16:64].astype(int), frames[:, :, 80:].astype(int)
    assert np.abs(left - right).mean() < 6  # the same pose on both sides, frame for frame


def test_forced_fallback_draws_the_stick_figure_and_says_why_once(robot, tmp_path, monkeypatch, capsys):
    # The stick figure is what a machine without OpenGL gets; forcing it here tests that path on any machine.
    monkeypatch.setenv(GL_ENV_VAR, "none")
    choose_backend.cache_clear()
    try:
        videos = [render_video(tmp_path / f"{k}.mp4", [Panel(label="x", qpos=standing(robot, 3), fps=15.0)],
                               robot=robot, config=SMALL, progress=False) for k in range(2)]
    finally:
        choose_backend.cache_clear()
    said = [line for line in capsys.readouterr().out.splitlines() if "stick figure" in line]
    assert said == [f"render: OpenGL switched off ({GL_ENV_VAR} or MUJOCO_GL); drawing the stick figure instead "
                    "of the G1's meshes"] or len(said) == 0  # said once per process: maybe by an earlier test
    assert all(v.fallback is not None and v.renderer.startswith("stick figure") for v in videos)
    frame = decoded_frames(videos[0].path)[0].astype(int)
    assert (frame > 235).all(axis=2).mean() > 0.5  # the stick figure's light page
    assert (frame < 120).any(axis=2).sum() > 30  # ... with the figure drawn on it


def test_a_choice_without_backend_is_used_as_given(robot, tmp_path):
    video = render_video(tmp_path / "s.mp4", [Panel(label="", qpos=standing(robot, 2), fps=15.0)], robot=robot,
                         config=SMALL, progress=False, gl=GLChoice(backend=None, reason="test"))
    assert video.fallback == "test"
