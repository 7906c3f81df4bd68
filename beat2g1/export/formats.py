"""The export formats, declared once: the CLI's ``--format`` choices, the writers and the README's table derive
from :data:`FORMATS`."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beat2g1.export.gmr import gmr_motion, write_gmr
from beat2g1.export.lafan_csv import write_csv
from beat2g1.export.resample import resample_qpos
from beat2g1.export.tracking import MJLAB_DEFAULT_FPS, mjlab_motion, write_mjlab
from beat2g1.robot import G1

#: ``writer(path, qpos (T, 36) at fps_in, fps_in, fps_out, robot) -> frames written``.
Writer = Callable[[Path, np.ndarray, float, float, G1], int]


@dataclass(frozen=True)
class ExportFormat:
    """One export format.

    Attributes:
        name: the ``--format`` value.
        suffix: the motion file's suffix.
        reader: which tool reads it (one line, for ``--help`` and the README).
        default_fps: the rate written without ``--fps`` (frames/s); None: the clip's native rate.
        resamples: whether ``--fps`` may differ from the native rate.
        write: the writer.
    """

    name: str
    suffix: str
    reader: str
    default_fps: float | None
    resamples: bool
    write: Writer


def _mjlab(path: Path, qpos: np.ndarray, fps_in: float, fps_out: float, robot: G1) -> int:
    motion = mjlab_motion(qpos, fps_in, fps_out, robot)
    write_mjlab(path, motion)
    return len(motion["joint_pos"])


def _csv(path: Path, qpos: np.ndarray, fps_in: float, fps_out: float, robot: G1) -> int:
    write_csv(path, qpos)
    return len(qpos)


def _gmr(path: Path, qpos: np.ndarray, fps_in: float, fps_out: float, robot: G1) -> int:
    motion = resample_qpos(qpos, fps_in, fps_out)
    write_gmr(path, gmr_motion(motion, fps_out, robot))
    return len(motion)


FORMATS: dict[str, ExportFormat] = {f.name: f for f in (
    ExportFormat("mjlab", ".npz", "mjlab's tracking task (`MotionCommandCfg.motion_file`, the `MotionLoader` of "
                 "mjlab/tasks/tracking/mdp/commands.py), as written by its scripts/csv_to_npz.py",
                 MJLAB_DEFAULT_FPS, True, _mjlab),
    ExportFormat("csv", ".csv", "mjlab's scripts/csv_to_npz.py (`--input-file`, 30 fps) and other readers of the "
                 "LAFAN1 G1 retargeting CSVs", None, False, _csv),
    ExportFormat("gmr", ".pkl", "GMR's scripts/vis_robot_motion.py (`--robot_motion_path`) and trackers that load "
                 "GMR's robot-motion pickles", None, True, _gmr),
)}


def output_fps(fmt: ExportFormat, requested: float | None, native: float) -> float:
    """The rate ``fmt`` writes a clip of ``native`` fps at, given ``--fps`` (None: the format's default).

    Raises:
        ValueError: a rate <= 0, or a rate other than the native one for a format that does not resample.
    """
    if requested is None:
        return float(native if fmt.default_fps is None else fmt.default_fps)
    rate = float(requested)
    if not np.isfinite(rate) or rate <= 0.0:
        raise ValueError(f"--fps: expected a positive frame rate, got {requested}")
    if not fmt.resamples and rate != float(native):
        raise ValueError(f"--fps: the {fmt.name} format is written at the clip's native {native:g} fps; "
                         f"drop --fps or pass --fps {native:g}")
    return rate


def format_named(name: str) -> ExportFormat:
    """The format called ``name``; ``ValueError`` lists the known ones."""
    try:
        return FORMATS[name]
    except KeyError:
        raise ValueError(f"--format: unknown export format {name!r}; expected one of {', '.join(FORMATS)}") from None


def motion_file(out: str | os.PathLike[str], name: str, fmt: ExportFormat) -> Path:
    return Path(out) / f"{name}{fmt.suffix}"
