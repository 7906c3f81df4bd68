"""Stick-figure previews of G1 poses drawn with OpenCV from forward-kinematics body positions.

Two orthographic views per pose: *front* (camera on +x looking back at the robot, so the robot's
left side appears on the image's right) and *side* (camera on -y, robot facing right).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from beat2g1.robot import G1, BodyPoses

LEFT, RIGHT, CENTRE = (200, 110, 30), (40, 40, 210), (70, 70, 70)  # BGR


@dataclass(frozen=True)
class PreviewStyle:
    """Image layout (version 1): panel size in pixels, metres shown per panel height."""

    version: int = 1
    panel_width: int = 260
    panel_height: int = 420
    metres_per_panel: float = 1.75
    background: tuple[int, int, int] = (250, 250, 250)


def _side_colour(name: str) -> tuple[int, int, int]:
    return LEFT if name.startswith("left") else RIGHT if name.startswith("right") else CENTRE


def _extra_points(robot: G1) -> list[tuple[int, np.ndarray, str]]:
    """Model points beyond body origins worth drawing: palm sites and the head sphere."""
    model = robot.model
    points = []
    for s in range(model.nsite):
        if model.site(s).name.endswith("_palm"):
            points.append((int(model.site_bodyid[s]) - 1, model.site_pos[s].copy(), model.site(s).name))
    for g in range(model.ngeom):
        if model.geom(g).name == "head_collision" and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            points.append((int(model.geom_bodyid[g]) - 1, model.geom_pos[g].copy(), "head"))
    return points


def draw_pose(robot: G1, poses: BodyPoses, frame: int, title: str, style: PreviewStyle = PreviewStyle()) -> np.ndarray:
    """One pose as a ``(H, 2W, 3)`` uint8 BGR image: front and side view, ground line at z = 0."""
    positions, rotations = poses.positions[frame], poses.rotations[frame]
    scale = style.panel_height / style.metres_per_panel
    centre = positions[0]
    panels = []
    for view in ("front", "side"):
        image = np.full((style.panel_height, style.panel_width, 3), style.background, np.uint8)
        horizontal = (lambda p: p[..., 1] - centre[1]) if view == "front" else (lambda p: p[..., 0] - centre[0])

        def pixel(p, horizontal=horizontal):
            u = style.panel_width / 2 + scale * horizontal(p)
            v = style.panel_height - 30 - scale * p[..., 2]
            return np.stack([u, v], axis=-1).round().astype(int)

        ground = style.panel_height - 30
        cv2.line(image, (0, ground), (style.panel_width, ground), (160, 160, 160), 1, cv2.LINE_AA)
        uv = pixel(positions)
        for b, parent in enumerate(robot.body_parents):
            if parent >= 0:
                colour = _side_colour(robot.body_names[b])
                cv2.line(image, tuple(uv[parent]), tuple(uv[b]), colour, 3, cv2.LINE_AA)
        for body, offset, name in _extra_points(robot):
            point = pixel(positions[body] + rotations[body] @ offset)
            if name == "head":
                cv2.line(image, tuple(uv[body]), tuple(point), CENTRE, 3, cv2.LINE_AA)
                cv2.circle(image, tuple(point), int(0.07 * scale), CENTRE, 2, cv2.LINE_AA)
            else:
                cv2.line(image, tuple(uv[body]), tuple(point), _side_colour(name), 3, cv2.LINE_AA)
        for b in range(robot.num_bodies):
            cv2.circle(image, tuple(uv[b]), 3, (20, 20, 20), -1, cv2.LINE_AA)
        if poses.sole_points is not None:
            for foot, colour in ((0, LEFT), (1, RIGHT)):
                for point in pixel(poses.sole_points[frame, foot]):
                    cv2.circle(image, tuple(point), 1, colour, -1)
        cv2.putText(image, f"{title} ({view})", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        panels.append(image)
    return np.concatenate(panels, axis=1)


def contact_sheet(tiles: list[np.ndarray], columns: int, footer: str) -> np.ndarray:
    """Tile equally sized images row by row, with a footer line of text (e.g. the asset hash)."""
    height, width = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    sheet = np.full((rows * height + 28, columns * width, 3), 255, np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet[r * height:(r + 1) * height, c * width:(c + 1) * width] = tile
    cv2.putText(sheet, footer, (8, sheet.shape[0] - 9), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    return sheet
