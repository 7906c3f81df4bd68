"""The inputs every stage of a command shares, checked once before any work starts.

A build reads the same body model, BEAT2 root (or ``--motions`` folder), filter TOML, robot asset and Ray address
in every take and clip; a problem with one of them would otherwise surface after minutes of work, once per clip
(a BEAT2 motion ``.npz`` given as ``--body-model`` is quarantined with the same ``BodyModelError`` on each of
~22,000 clips) or as a traceback.  Each ``check_*`` below reads its input the way the stages will (the same loader,
so the two cannot disagree about what is valid) and raises :class:`InputError` naming the flag, the file and the
fix; the command line prints it and exits 2.  Per-take and per-clip problems are not checked here: they stay
quarantined by the stages.

Pipeline level: imports the core, and ``filters`` only in :func:`check_filters` (the benchmark's commands check
their shared inputs here too).
"""

from __future__ import annotations

import importlib.util
import os
import zipfile
from pathlib import Path
from urllib.parse import urlsplit

from beat2g1.beat2 import Beat2Corpus, Beat2Error, discover
from beat2g1.clip_files import list_clips
from beat2g1.errors import ConfigurationError
from beat2g1.retarget import RetargetConfig, preset
from beat2g1.robot import G1, MJCF_ENV_VAR, RobotAssetError, load_g1
from beat2g1.smplx import (
    REQUIRED_KEYS,
    BodyModel,
    BodyModelError,
    ParamsFileError,
    find_params_files,
    load_body_model,
)

RAY_INSTALL = "pip install 'beat2g1[ray]'"
RAY_SPECIAL_ADDRESSES = ("auto", "local")  # ray.init's names for "the running cluster" and "start one here"
RAY_CLIENT_SCHEME = "ray"  # ray://host:port, Ray Client


class InputError(ConfigurationError):
    """A shared input is unusable; ``flag`` is the option (or environment variable) that gave it.

    The message reads ``"<flag> <value>: <what is wrong>; <the fix>"``.
    """

    def __init__(self, flag: str, message: str):
        self.flag = flag
        super().__init__(f"{flag}: {message}")


def _motion_file_hint(path: Path) -> str:
    """A hint when ``path`` is an SMPL-X *motion* file (keys ``poses`` and ``trans``) given as a body model."""
    try:
        with zipfile.ZipFile(path) as archive:
            keys = {Path(name).stem for name in archive.namelist()}
    except (OSError, zipfile.BadZipFile):
        return ""
    if {"poses", "trans"} <= keys and not set(REQUIRED_KEYS) <= keys:
        return (". It holds 'poses' and 'trans', so it is a motion file (a BEAT2 take or an SMPL-X parameter "
                "file): pass it as input (--beat2 folder or --motions) and the SMPL-X model file as --body-model")
    return ""


def check_body_model(path: str | os.PathLike[str], flag: str = "--body-model") -> BodyModel:
    """The SMPL-X body model every retarget reads, loaded and checked by :func:`beat2g1.smplx.load_body_model`.

    Raises:
        InputError: the file is missing, unreadable or not an SMPL-X model (a motion file is recognised as such).
    """
    try:
        return load_body_model(path)
    except BodyModelError as error:
        raise InputError(flag, f"{error}{_motion_file_hint(Path(path))}") from None


def check_beat2(root: str | os.PathLike[str], flag: str = "--beat2") -> Beat2Corpus:
    """The BEAT2 tree every take comes from: :func:`beat2g1.beat2.discover` finds it and at least one take.

    Single takes with missing or misnamed files are not errors here (the build quarantines them).

    Raises:
        InputError: the folder does not exist, is not a BEAT2 tree, its split file is malformed, or it holds no take.
    """
    try:
        corpus = discover(root)
    except Beat2Error as error:
        raise InputError(flag, str(error)) from None
    if not corpus.takes and not corpus.problems:
        raise InputError(flag, f"{root}: no takes found (no smplxflame_30/*.npz with partner wave16k/*.wav and "
                               "textgrid/*.TextGrid); pass the beat_english_v2.0.0 folder of the BEAT2 download")
    return corpus


def _readable_folder(folder: Path, flag: str, fix: str) -> None:
    if not folder.is_dir():
        raise InputError(flag, f"{folder}: does not exist or is not a folder; {fix}")
    if not os.access(folder, os.R_OK | os.X_OK):
        raise InputError(flag, f"{folder}: cannot be read (permissions); make it readable (chmod u+rx) or copy it")


def check_motions(path: str | os.PathLike[str], flag: str = "--motions", folder_only: bool = True) -> list[Path]:
    """The SMPL-X parameter files to read: a readable folder (or, unless ``folder_only``, one file) holding at
    least one ``.npy``/``.npz`` (found as :func:`beat2g1.smplx.find_params_files` finds them).

    Raises:
        InputError: no such folder (or file), unreadable, or no parameter file in it.
    """
    path = Path(path)
    fix = "pass a folder of SMPL-X parameter files (.npy PHUMA, .npz AMASS / smplx / BEAT2)"
    if folder_only or not path.is_file():
        _readable_folder(path, flag, fix + ("" if folder_only else ", or one such file"))
    try:
        files = find_params_files(path)
    except ParamsFileError as error:
        raise InputError(flag, str(error)) from None
    if not files:
        raise InputError(flag, f"{path}: holds no .npy or .npz file (searched recursively); {fix}")
    return files


def check_clips(folder: str | os.PathLike[str], flag: str = "--clips") -> list[Path]:
    """The segmented clips to retarget: a readable folder with at least one clip (``*.json``, as
    :func:`beat2g1.clip_files.list_clips` lists them).

    Raises:
        InputError: no such folder, unreadable, or no clip in it.
    """
    folder = Path(folder)
    fix = "pass the OUT/clips folder of `beat2g1 segment`"
    _readable_folder(folder, flag, fix)
    clips = list_clips(folder)
    if not clips:
        raise InputError(flag, f"{folder}: holds no clip (*.json); {fix}")
    return clips


def check_retargeted(folder: str | os.PathLike[str], flag: str = "--g1") -> Path:
    """The output folder of ``beat2g1 retarget`` to filter: it holds a readable ``clips/`` folder with ``*.json``.

    Returns the ``clips/`` folder.

    Raises:
        InputError: no such folder, or no retargeted clip in it.
    """
    clips = Path(folder) / "clips"
    fix = "pass the --out folder of `beat2g1 retarget` (it holds clips/*.json and *.npz)"
    _readable_folder(clips, flag, fix)
    if not any(clips.glob("*.json")):
        raise InputError(flag, f"{clips}: holds no retargeted clip (*.json); {fix}")
    return clips


def check_filters(path: str | os.PathLike[str] | None, flag: str = "--filters"):
    """The filter configuration every statistics row and decision reads (:func:`filters.load_config`; ``None``:
    the defaults).

    Raises:
        InputError: the TOML is missing, not valid TOML, or has an unknown or bad key (the message names it).
    """
    from filters import load_config  # the filters package only where a command has filters

    try:
        return load_config(path)
    except ConfigurationError as error:
        raise InputError(flag, str(error)) from None


def check_preset(name: str, flag: str = "--preset") -> RetargetConfig:
    """A named retarget configuration (:func:`beat2g1.retarget.preset`).

    Raises:
        InputError: no preset of that name (the message lists them).
    """
    try:
        return preset(name)
    except ConfigurationError as error:
        raise InputError(flag, str(error)) from None


def check_robot() -> G1:
    """The G1 every retarget and statistic uses (:func:`beat2g1.robot.load_g1`: ``$BEAT2G1_G1_MJCF`` or the
    mjlab wheel's MJCF), loaded once here so a missing asset stops the command before its first take.

    Raises:
        InputError: the asset is missing or does not load; the message has the install command.
    """
    try:
        return load_g1()
    except RobotAssetError as error:
        source = f"${MJCF_ENV_VAR}" if os.environ.get(MJCF_ENV_VAR) else "robot asset (the mjlab wheel's G1)"
        raise InputError(source, str(error)) from None


def _ray_address_problem(address: str) -> str | None:
    """What is wrong with the form of a Ray address, or None (see :func:`check_ray_address`)."""
    if address in RAY_SPECIAL_ADDRESSES:
        return None
    scheme, separator, rest = address.partition("://")
    if not separator:
        scheme, rest = "", address
    if scheme not in ("", RAY_CLIENT_SCHEME):
        return f"unknown scheme {scheme + separator!r}"
    if any(c.isspace() for c in address):
        return "it contains whitespace"
    try:
        parts = urlsplit(f"//{rest}")
        port = parts.port
    except ValueError as error:  # a port that is no integer, or out of range
        return str(error)
    if not parts.hostname or port is None or parts.path or parts.query or parts.fragment or parts.username:
        return "expected HOST:PORT"
    return "port 0 is not a port" if port == 0 else None


def check_ray_address(address: str) -> None:
    """A Ray address as ``ray.init`` takes it: ``auto``, ``local``, ``HOST:PORT`` or ``ray://HOST:PORT`` (port
    1-65535; IPv6 hosts in brackets).  Only the form is checked: nothing is contacted or started.

    Raises:
        InputError: any other form.
    """
    problem = _ray_address_problem(address)
    if problem is not None:
        special = " or ".join(RAY_SPECIAL_ADDRESSES)
        raise InputError("--address", f"{address!r}: {problem}; give a Ray address as {special}, "
                                      f"HOST:PORT (e.g. 10.0.0.5:6379) or {RAY_CLIENT_SCHEME}://HOST:PORT (e.g. "
                                      "ray://10.0.0.5:10001), or leave --address out to start a local instance")


def check_executor(executor: str, address: str | None) -> None:
    """The executor every take runs on: for ``ray``, Ray importable (found, not imported) and ``address``
    well-formed (:func:`check_ray_address`); ``address`` is only read by the Ray executor.

    Raises:
        InputError: no executor of that name, Ray is missing, the address is malformed, or an address is given for
            another executor.
    """
    from beat2g1.pipeline.executors import EXECUTORS

    if executor not in EXECUTORS:
        raise InputError("--executor", f"{executor!r} is not an executor; choose one of {', '.join(EXECUTORS)}")
    if executor != "ray":
        if address is not None:
            raise InputError("--address", f"{address!r} is only read by --executor ray (this run uses --executor "
                                          f"{executor}); add --executor ray or drop --address")
        return
    if importlib.util.find_spec("ray") is None:
        raise InputError("--executor ray", f"Ray is not installed; install it with {RAY_INSTALL}, or use "
                                           "--executor local")
    if address is not None:
        check_ray_address(address)
