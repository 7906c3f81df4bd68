"""The scene the G1 is rendered in: the robot asset's MJCF and meshes, a floor, lights and a sky.

The model is the asset's own (:mod:`beat2g1.robot.asset`: the same MJCF, the same qpos layout) with, added to its
world body, a checkered floor plane at z = 0 (1 m squares, so distances read off the video), a key light above and in
front and a fill light, and a gradient sky.  Its meshes may be *decimated* for speed: a CPU rasteriser's time per
frame grows with the triangles drawn (393,270 in the G1's 35 meshes), so each mesh keeps
:attr:`SceneConfig.mesh_detail` of its faces by quadric edge collapse (``fast_simplification``, the library trimesh
uses), which at video sizes looks the same as the full meshes and is drawn faster (``perf/render.py`` times each
detail beside the full meshes).  1.0 keeps the meshes as authored.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np


@dataclass(frozen=True, kw_only=True)
class SceneConfig:
    """What is drawn around the robot.

    Attributes:
        mesh_detail: share of each mesh's faces kept (0 < detail <= 1; 1: the asset's meshes as authored).
        shadows: whether the key light casts shadows (404 instead of 159 ms per 640x360 frame of the full meshes
            on a 2-core CPU rasteriser, measured when the renderer was chosen).
        floor_rgb: the two colours of the floor's 1 m checker squares (0-1).
        sky_rgb: the sky gradient, top and horizon (0-1).
    """

    mesh_detail: float = 0.1
    shadows: bool = False
    floor_rgb: tuple[tuple[float, float, float], tuple[float, float, float]] = ((0.86, 0.87, 0.88),
                                                                                (0.74, 0.76, 0.79))
    sky_rgb: tuple[tuple[float, float, float], tuple[float, float, float]] = ((0.55, 0.66, 0.80),
                                                                              (0.93, 0.95, 0.97))

    def __post_init__(self) -> None:
        if not 0.0 < float(self.mesh_detail) <= 1.0:
            from beat2g1.errors import ConfigurationError

            raise ConfigurationError(f"mesh_detail: expected a share of faces in (0, 1], got {self.mesh_detail}")


@functools.cache
def _decimated_meshes(mjcf: Path, detail: float) -> tuple[tuple[tuple[float, ...], tuple[int, ...]], ...]:
    """Every mesh of the MJCF at ``mjcf`` decimated to ``detail`` of its faces, as ``(uservert, userface)`` in the
    file's own frame; computed once per process (every video size shares it).

    The meshes are read from the compiled model (MuJoCo merges the STL's repeated vertices, which edge collapse needs)
    and put back in the file's own frame, ``v_file = R(mesh_quat) v + mesh_pos`` (the compiler moves each mesh to
    its inertial frame and will again), so geoms sit where they were.
    """
    import fast_simplification
    from scipy.spatial.transform import Rotation

    spec = mujoco.MjSpec.from_file(str(mjcf))
    model = spec.compile()
    meshes = []
    for index in range(len(spec.meshes)):
        first, count = model.mesh_vertadr[index], model.mesh_vertnum[index]
        face, faces = model.mesh_faceadr[index], model.mesh_facenum[index]
        vertices, kept = fast_simplification.simplify(model.mesh_vert[first:first + count],
                                                      model.mesh_face[face:face + faces].astype(np.int32),
                                                      target_reduction=1.0 - detail)
        rotation = Rotation.from_quat(model.mesh_quat[index], scalar_first=True).as_matrix()
        meshes.append((tuple((vertices.astype(np.float64) @ rotation.T + model.mesh_pos[index]).ravel().tolist()),
                       tuple(kept.ravel().tolist())))
    return tuple(meshes)


def _decimate(spec: mujoco.MjSpec, mjcf: Path, detail: float) -> None:
    """Replace every mesh of ``spec`` (read from ``mjcf``) by its quadric decimation keeping ``detail`` of its
    faces (:func:`_decimated_meshes`)."""
    for mesh, (vertices, faces) in zip(spec.meshes, _decimated_meshes(mjcf, detail), strict=True):
        mesh.file = ""
        mesh.scale = [1.0, 1.0, 1.0]  # the compiled vertices are scaled already
        mesh.uservert = list(vertices)
        mesh.userface = list(faces)


@functools.cache
def scene_model(mjcf: Path, config: SceneConfig, max_width: int, max_height: int) -> mujoco.MjModel:
    """The render model of the MJCF at ``mjcf`` (module docstring), with an offscreen buffer of at least
    ``max_width`` x ``max_height`` pixels; built once per process for each argument set."""
    spec = mujoco.MjSpec.from_file(str(mjcf))
    if config.mesh_detail < 1.0:
        _decimate(spec, mjcf, float(config.mesh_detail))
    (first, second), (top, horizon) = config.floor_rgb, config.sky_rgb
    spec.add_texture(name="beat2g1_floor", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=list(first), rgb2=list(second),
                     width=256, height=256)
    floor = spec.add_material(name="beat2g1_floor", texrepeat=[0.5, 0.5], texuniform=True, reflectance=0.0)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "beat2g1_floor"
    spec.add_texture(name="beat2g1_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=list(top), rgb2=list(horizon),
                     width=64, height=64)
    world = spec.worldbody
    world.add_geom(name="beat2g1_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
                   material="beat2g1_floor", rgba=[1.0, 1.0, 1.0, 1.0], contype=0, conaffinity=0)
    directional = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    world.add_light(name="beat2g1_key", type=directional, pos=[2.0, -1.5, 4.0], dir=[-0.45, 0.3, -1.0],
                    castshadow=config.shadows, diffuse=[0.65, 0.65, 0.65], specular=[0.25, 0.25, 0.25])
    world.add_light(name="beat2g1_fill", type=directional, pos=[-2.0, 2.0, 3.0], dir=[0.5, -0.5, -0.7],
                    castshadow=False, diffuse=[0.3, 0.3, 0.33], specular=[0.0, 0.0, 0.0])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), int(max_width))
    spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), int(max_height))
    return spec.compile()

