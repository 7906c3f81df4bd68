"""Drawing one frame of the G1: its meshes through MuJoCo's offscreen renderer, or the stick figure without GL.

Both renderers take the MuJoCo configuration ``qpos (36,)`` (pelvis xyz m, quaternion wxyz, 29 joints rad) and the
camera's look-at point (m) and return an ``(H, W, 3)`` uint8 RGB image.  :func:`open_renderer` gives the mesh
renderer when an OpenGL backend works (:mod:`beat2g1.render.gl`) and otherwise the stick figure of
:mod:`beat2g1.preview` (front and side view, scaled to the frame), with the one-line reason.
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from beat2g1.preview import PreviewStyle, draw_pose
from beat2g1.render.camera import CameraConfig
from beat2g1.render.gl import GLChoice, choose_backend, gl_context
from beat2g1.render.scene import SceneConfig, scene_model
from beat2g1.robot import G1, fk


class MeshRenderer:
    """The G1's meshes in the scene of :mod:`beat2g1.render.scene`, seen by the follow camera; one GL context."""

    def __init__(self, mjcf: Path, width: int, height: int, backend: str, scene: SceneConfig,
                 camera: CameraConfig) -> None:
        self.width, self.height, self.backend = int(width), int(height), backend
        self.model = scene_model(mjcf, scene, self.width, self.height)
        self.data = mujoco.MjData(self.model)
        self._gl = gl_context(backend, self.width, self.height)
        self._context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(self.model, maxgeom=max(1000, 4 * self.model.ngeom))
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance, self._camera.azimuth = camera.distance_m, camera.azimuth_deg
        self._camera.elevation = camera.elevation_deg
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), np.uint8)

    @property
    def name(self) -> str:
        return f"MuJoCo meshes ({self.backend})"

    def frame(self, qpos: np.ndarray, look_at: np.ndarray) -> np.ndarray:
        self._gl.make_current()  # several renderers (one per size) may live in a process
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)  # the robot's light tracks its centre of mass ...
        mujoco.mj_camlight(self.model, self.data)  # ... and every light's pose is set here, not in mj_kinematics
        self._camera.lookat[:] = look_at
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return self._pixels[::-1].copy()  # OpenGL's rows run bottom to top

    def close(self) -> None:
        """Free the render context, then the GL context.  MuJoCo frees its GL objects (by id) in whatever context is
        current, and ids repeat across contexts: freed while another renderer's context is current, it would
        delete that renderer's buffers.  So its own context is made current first."""
        if self._context is None:
            return
        self._gl.make_current()
        self._context.free()
        self._gl.free()
        self._context = None

    def __del__(self) -> None:
        if not sys.is_finalizing():  # at exit the GL libraries are torn down before us, and the process frees all
            self.close()


class StickRenderer:
    """The stick figure of :func:`beat2g1.preview.draw_pose` (front and side views, soles grounded) at the frame
    size; needs no OpenGL."""

    name = "stick figure (no OpenGL)"

    def __init__(self, robot: G1, width: int, height: int) -> None:
        self.robot, self.width, self.height = robot, int(width), int(height)
        self._style = PreviewStyle(panel_width=max(8, self.width // 2), panel_height=self.height)

    def frame(self, qpos: np.ndarray, look_at: np.ndarray) -> np.ndarray:
        qpos = np.asarray(qpos, dtype=np.float64)[None]
        poses = fk(qpos[:, :3], qpos[:, 3:7], qpos[:, 7:], self.robot)
        image = draw_pose(self.robot, poses, 0, "", self._style)
        if image.shape[1] != self.width:
            image = cv2.resize(image, (self.width, self.height), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(image[:, :, ::-1])  # BGR -> RGB


@dataclass(frozen=True, kw_only=True)
class OpenedRenderer:
    """A renderer and how it was chosen: ``fallback`` is the one-line reason when it is the stick figure."""

    renderer: MeshRenderer | StickRenderer
    gl: GLChoice

    @property
    def fallback(self) -> str | None:
        return None if isinstance(self.renderer, MeshRenderer) else self.gl.reason


@functools.lru_cache(maxsize=4)
def _mesh_renderer(mjcf: Path, width: int, height: int, backend: str, scene: SceneConfig,
                   camera: CameraConfig) -> MeshRenderer:
    # Kept for the process: its GL context and the meshes uploaded to it serve every video of that size (a score
    # run renders one preview per clip and row); the backend frees them at exit.
    return MeshRenderer(mjcf, width, height, backend, scene, camera)


def open_renderer(robot: G1, width: int, height: int, scene: SceneConfig = SceneConfig(),
                  camera: CameraConfig = CameraConfig(), gl: GLChoice | None = None) -> OpenedRenderer:
    """The mesh renderer on the first working GL backend (one per size and configuration in a process), else the
    stick figure (module docstring)."""
    gl = choose_backend() if gl is None else gl
    if gl.backend is None:
        return OpenedRenderer(renderer=StickRenderer(robot, width, height), gl=gl)
    renderer = _mesh_renderer(robot.asset.mjcf_path, int(width), int(height), gl.backend, scene, camera)
    return OpenedRenderer(renderer=renderer, gl=gl)
