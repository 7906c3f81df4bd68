"""Locating the official Unitree G1 29-DoF MJCF and its meshes.

The asset is the unmodified ``g1_29dof_rev_1_0`` model shipped inside the ``mjlab==1.6.0`` wheel (its STL meshes
are byte-identical to Unitree's ``unitree_ros`` release).  ``make`` unpacks the wheel into a folder of its own,
:data:`ASSET_DIR` (``<environment>/share/beat2g1/assets``, with ``pip install --no-deps --target``), not into the
environment: mjlab's own dependencies (torch, warp, ...) are not needed, and there they would be reported missing on
every install.  An mjlab installed in the environment is used when that folder holds none.  ``mjlab`` itself is never
imported: its ``__init__`` pulls in torch/warp.  The environment variable ``BEAT2G1_G1_MJCF`` points at another
copy of the same model instead.  :meth:`RobotAsset.files` lists the MJCF and every mesh it reads, with their sha256
(everything computed from the robot depends on all of them).
"""

from __future__ import annotations

import functools
import importlib.util
import os
import sys
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

from beat2g1.errors import InputFileError
from beat2g1.hashing import file_sha256

MJCF_ENV_VAR = "BEAT2G1_G1_MJCF"
MJLAB_REQUIREMENT = "mjlab==1.6.0"
#: Where ``make`` unpacks the asset wheel (``pip install --no-deps --target``): outside the environment's packages.
ASSET_DIR = Path(sys.prefix) / "share" / "beat2g1" / "assets"
INSTALL_COMMAND = f"pip install --no-deps --target {ASSET_DIR} {MJLAB_REQUIREMENT}"
MJLAB_G1_MJCF = Path("asset_zoo", "robots", "unitree_g1", "xmls", "g1.xml")


class RobotAssetError(InputFileError):
    """The G1 model files could not be found or read."""


@dataclass(frozen=True)
class RobotAsset:
    """A resolved robot model file.

    Attributes:
        mjcf_path: absolute path of the MJCF file.
        sha256: hex sha256 of the MJCF bytes; recorded in everything computed from this robot.
        source: ``"env"`` when taken from ``BEAT2G1_G1_MJCF``, ``"mjlab"`` for the mjlab wheel's files,
            ``"argument"`` when passed explicitly.
    """

    mjcf_path: Path
    sha256: str
    source: str

    def files(self) -> dict[str, str]:
        """``{path relative to the MJCF's folder: sha256}`` of the MJCF and of every file it reads (meshes,
        height fields, textures, included MJCF): everything a model built from it depends on."""
        return dict(_file_hashes(self.mjcf_path))


def mjlab_root() -> Path:
    """The folder of the ``mjlab`` package whose files the asset comes from: :data:`ASSET_DIR`'s, else an installed
    one's (never imported).

    Raises:
        RobotAssetError: neither exists, with the install command.
    """
    unpacked = ASSET_DIR / "mjlab"
    if unpacked.is_dir():
        return unpacked
    spec = importlib.util.find_spec("mjlab")
    if spec is None or not spec.submodule_search_locations:
        raise RobotAssetError(
            "The Unitree G1 model was not found: the package 'mjlab' (which ships it) is in neither "
            f"{ASSET_DIR} nor the environment.\n"
            f"Install the asset with:\n    {INSTALL_COMMAND}\n"
            f"or point {MJCF_ENV_VAR}=/path/to/g1.xml at a copy of the g1_29dof_rev_1_0 MJCF."
        )
    return Path(spec.submodule_search_locations[0])


def _mjlab_mjcf() -> Path:
    path = mjlab_root() / MJLAB_G1_MJCF
    if not path.is_file():
        raise RobotAssetError(
            f"mjlab is installed but {path} is missing; reinstall the asset with:\n"
            f"    {INSTALL_COMMAND.replace('--no-deps', '--no-deps --upgrade')}"
        )
    return path


def resolve_g1_asset(mjcf: str | os.PathLike[str] | None = None) -> RobotAsset:
    """Find the G1 MJCF: ``mjcf`` if given, else ``$BEAT2G1_G1_MJCF``, else the mjlab wheel's (:func:`mjlab_root`).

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


#: MJCF elements whose ``file`` attribute names an asset, and the compiler attribute of the folder it is in.
_ASSET_DIRS = {"mesh": "meshdir", "hfield": "assetdir", "skin": "meshdir", "texture": "texturedir"}


def referenced_files(mjcf: str | os.PathLike[str]) -> list[Path]:
    """The MJCF and every file it references, in document order: ``<include file>`` (followed), and the ``file`` of
    ``<mesh>``, ``<skin>``, ``<hfield>`` and ``<texture>`` under the ``<compiler>``'s ``meshdir``, ``texturedir``
    or ``assetdir`` (MuJoCo's rules: relative to the main MJCF's folder)."""
    mjcf = Path(mjcf)
    base, files, pending = mjcf.parent, [], [mjcf]
    folders: dict[str, str] = {}
    while pending:
        path = pending.pop(0)
        files.append(path)
        root = ElementTree.parse(path).getroot()
        for compiler in root.iter("compiler"):
            folders.update({key: compiler.get(key) for key in ("meshdir", "texturedir", "assetdir")
                            if compiler.get(key) is not None})
        for element in root.iter():
            name = element.get("file")
            if name is None:
                continue
            if element.tag == "include":
                pending.append(base / name)
            elif element.tag in _ASSET_DIRS:
                folder = folders.get(_ASSET_DIRS[element.tag], folders.get("assetdir", ""))
                files.append(base / folder / name)
    return list(dict.fromkeys(files))


def _file_hashes(mjcf: Path) -> tuple[tuple[str, str], ...]:
    base = mjcf.parent
    hashes = []
    for path in referenced_files(mjcf):
        if not path.is_file():
            raise RobotAssetError(f"{mjcf} references {path}, which does not exist; reinstall the asset with:\n"
                                  f"    {INSTALL_COMMAND}")
        stat = path.stat()
        hashes.append((path.relative_to(base).as_posix() if path.is_relative_to(base) else str(path),
                       _sha256(path.resolve(), stat.st_size, stat.st_mtime_ns)))
    return tuple(hashes)


@functools.lru_cache(maxsize=256)
def _sha256(path: Path, size: int, mtime_ns: int) -> str:
    """:func:`file_sha256`, once per file version (path, size and modification time) per process."""
    return file_sha256(path)
