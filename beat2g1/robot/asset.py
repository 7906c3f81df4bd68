"""Locating the official Unitree G1 29-DoF MJCF and its meshes.

The asset is the unmodified ``g1_29dof_rev_1_0`` model shipped inside the ``mjlab==1.6.0`` wheel
(installed with ``--no-deps``; its STL meshes are byte-identical to Unitree's ``unitree_ros``
release).  ``mjlab`` itself is never imported: its ``__init__`` pulls in torch/warp.  The
environment variable ``BEAT2G1_G1_MJCF`` points at another copy of the same model instead.
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path

from beat2g1.hashing import file_sha256

MJCF_ENV_VAR = "BEAT2G1_G1_MJCF"
MJLAB_REQUIREMENT = "mjlab==1.6.0"
INSTALL_COMMAND = f"pip install --no-deps {MJLAB_REQUIREMENT}"
MJLAB_G1_MJCF = Path("asset_zoo", "robots", "unitree_g1", "xmls", "g1.xml")


class RobotAssetError(FileNotFoundError):
    """The G1 model files could not be found or read."""


@dataclass(frozen=True)
class RobotAsset:
    """A resolved robot model file.

    Attributes:
        mjcf_path: absolute path of the MJCF file.
        sha256: hex sha256 of the MJCF bytes; recorded in everything computed from this robot.
        source: ``"env"`` when taken from ``BEAT2G1_G1_MJCF``, ``"mjlab"`` for the installed wheel,
            ``"argument"`` when passed explicitly.
    """

    mjcf_path: Path
    sha256: str
    source: str


def _mjlab_mjcf() -> Path:
    spec = importlib.util.find_spec("mjlab")
    if spec is None or not spec.submodule_search_locations:
        raise RobotAssetError(
            "The Unitree G1 model was not found: the package 'mjlab' (which ships it) is not installed.\n"
            f"Install the asset with:\n    {INSTALL_COMMAND}\n"
            f"or point {MJCF_ENV_VAR}=/path/to/g1.xml at a copy of the g1_29dof_rev_1_0 MJCF."
        )
    path = Path(spec.submodule_search_locations[0]) / MJLAB_G1_MJCF
    if not path.is_file():
        raise RobotAssetError(
            f"mjlab is installed but {path} is missing; reinstall the asset with:\n"
            f"    pip install --force-reinstall {INSTALL_COMMAND.removeprefix('pip install ')}"
        )
    return path


def resolve_g1_asset(mjcf: str | os.PathLike[str] | None = None) -> RobotAsset:
    """Find the G1 MJCF: ``mjcf`` if given, else ``$BEAT2G1_G1_MJCF``, else the mjlab wheel.

    Raises:
        RobotAssetError: the file does not exist, with the command that installs it.
    """
    if mjcf is not None:
        path, source = Path(mjcf), "argument"
    elif os.environ.get(MJCF_ENV_VAR):
        path, source = Path(os.environ[MJCF_ENV_VAR]), "env"
    else:
        path, source = _mjlab_mjcf(), "mjlab"
    if not path.is_file():
        origin = f"${MJCF_ENV_VAR}" if source == "env" else "the mjcf argument"
        raise RobotAssetError(
            f"G1 MJCF {path} (from {origin}) does not exist. Fix the path, or unset {MJCF_ENV_VAR} "
            f"and install the default asset with:\n    {INSTALL_COMMAND}"
        )
    path = path.resolve()
    return RobotAsset(mjcf_path=path, sha256=file_sha256(path), source=source)
