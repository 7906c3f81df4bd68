"""The submission format: ``submission.json`` plus ``motions/<clip_id>/<k>.npy`` (or ``.npz`` for ``smplx``).

Layout (format version 1; the JSON Schema is ``benchmark/schema/submission.schema.json``)::

    SUBMISSION/
        submission.json              method, authors, robot, joint order, fps, representation, K, seeds, ...
        motions/<clip_id>/<k>.npy    k = 0..K-1; frames39: (T, 39), qpos: (T, 36); float32 or float64
        motions/<clip_id>/<k>.npz    representation smplx: one BEAT2-layout motion npz per sample

Representations, and how a sample becomes a :class:`~beat2g1.motion.RobotMotion` exactly:

- ``frames39``: the paper's 39-D frames (eq. (2), :data:`beat2g1.motion.FEATURE_NAMES` order, denormalised),
  decoded with :func:`beat2g1.motion.decode`; the representation stores no absolute position, so the pelvis
  starts at the reference clip's first position (``reference.qpos[0, :3]``, m) and positions compare.
- ``qpos``: MuJoCo-layout ``(T, 36)`` configuration (pelvis xyz in m, Z-up; quaternion wxyz; 29 joint angles
  in rad, official order), taken as is.
- ``smplx``: a BEAT2 motion npz (as EMAGE and GestureLSM write them) read with
  :func:`beat2g1.beat2.load_motion` and retargeted with a given :class:`~beat2g1.retarget.Retargeter`;
  :func:`retarget_record` gives the configuration to store beside the scores.

Nothing is ever unpickled: every array is read with ``np.load(..., allow_pickle=False)``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.beat2 import load_motion
from beat2g1.errors import SubmissionError
from beat2g1.motion import FPS, NUM_FEATURES, RobotMotion, decode
from beat2g1.robot import JOINT_NAMES, NUM_JOINTS, ROBOT_NAME

FORMAT_VERSION = 1
SUBMISSION_FILE = "submission.json"
MOTIONS_DIR = "motions"
REPRESENTATIONS: tuple[str, ...] = ("frames39", "qpos", "smplx")
#: Array width per ``.npy`` representation.
WIDTHS: Mapping[str, int] = {"frames39": NUM_FEATURES, "qpos": 7 + NUM_JOINTS}
#: Sample file suffix per representation.
SUFFIXES: Mapping[str, str] = {"frames39": ".npy", "qpos": ".npy", "smplx": ".npz"}
SUBMISSION_FPS = int(FPS)
SCHEMA_PATH = Path(__file__).resolve().parent.parent / "schema" / "submission.schema.json"

REQUIRED_FIELDS: tuple[str, ...] = (
    "format_version", "method", "authors", "robot", "joint_order", "fps", "representation", "samples_per_input",
    "seeds", "training_data",
)
OPTIONAL_FIELDS: tuple[str, ...] = ("url", "hardware", "runtime")
RUNTIME_FIELDS: tuple[str, ...] = ("ms_per_frame", "peak_ram_mib", "notes")

#: A clip-id directory name: letters, digits, ``_`` and ``-``, not starting with ``-`` (dataset ids qualify).
CLIP_DIR_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
#: A sample file name: a canonical non-negative integer (no leading zeros) and the suffix.
SAMPLE_PATTERN = re.compile(r"(0|[1-9][0-9]*)(\.npy|\.npz)")


@dataclass(frozen=True)
class Issue:
    """One problem found in a submission.

    Attributes:
        path: the file or folder concerned (as given, relative to nothing: printed as is).
        field: which part is wrong: a ``submission.json`` key, ``"name"``, ``"shape"``, ``"dtype"``, ...
        message: what is wrong and how to fix it.
        code: a stable machine-readable code, e.g. ``"E_SHAPE"`` or ``"W_PARTIAL_COVERAGE"``.
    """

    path: str
    field: str
    message: str
    code: str = ""

    def __str__(self) -> str:
        return f"{self.path}: {self.field}: {self.message}"


class SubmissionFormatError(SubmissionError):
    """``submission.json`` or a sample file cannot be used; ``issues`` lists every problem found."""

    def __init__(self, issues: list[Issue]):
        self.issues = list(issues)
        super().__init__("; ".join(str(issue) for issue in self.issues))

    def __reduce__(self):
        return type(self), (self.issues,)


class SampleError(SubmissionError):
    """One sample of a submission cannot be used: missing, wrong dtype or shape, NaN/inf, non-unit quaternions."""


@dataclass(frozen=True)
class Runtime:
    """Self-reported runtime (optional): end-to-end ms per output frame, peak RAM increase in MiB, notes."""

    ms_per_frame: float | None = None
    peak_ram_mib: float | None = None
    notes: str | None = None


@dataclass(frozen=True)
class SubmissionInfo:
    """The contents of ``submission.json`` (format version 1), checked.

    Attributes:
        method: method name.
        authors: author names (at least one).
        robot: always :data:`beat2g1.robot.ROBOT_NAME`.
        joint_order: the 29 joint names, equal to :data:`beat2g1.robot.JOINT_NAMES`.
        fps: frames per second, always 30.
        representation: ``"frames39"``, ``"qpos"`` or ``"smplx"``.
        samples_per_input: K, the number of samples per clip (files ``0..K-1``).
        seeds: random seeds used to generate the samples.
        training_data: declaration of the training data.
        url: paper or code URL, or None.
        hardware: self-reported hardware, or None.
        runtime: self-reported runtime, or None.
        format_version: always :data:`FORMAT_VERSION`.
    """

    method: str
    authors: tuple[str, ...]
    robot: str
    joint_order: tuple[str, ...]
    fps: int
    representation: str
    samples_per_input: int
    seeds: tuple[int, ...]
    training_data: str
    url: str | None = None
    hardware: str | None = None
    runtime: Runtime | None = None
    format_version: int = FORMAT_VERSION

    @property
    def suffix(self) -> str:
        """File suffix of the sample files: ``.npy`` or ``.npz``."""
        return SUFFIXES[self.representation]

    def to_dict(self) -> dict[str, Any]:
        """The JSON object this info was read from (optional fields only when set)."""
        data: dict[str, Any] = {
            "format_version": self.format_version, "method": self.method, "authors": list(self.authors),
            "robot": self.robot, "joint_order": list(self.joint_order), "fps": self.fps,
            "representation": self.representation, "samples_per_input": self.samples_per_input,
            "seeds": list(self.seeds), "training_data": self.training_data,
        }
        if self.url is not None:
            data["url"] = self.url
        if self.hardware is not None:
            data["hardware"] = self.hardware
        if self.runtime is not None:
            data["runtime"] = {k: v for k, v in asdict(self.runtime).items() if v is not None}
        return data


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and bool(np.isfinite(value))


def _nonempty_string(value: object) -> bool:
    return isinstance(value, str) and len(value) > 0


def check_info_fields(data: object, path: str = SUBMISSION_FILE) -> list[Issue]:
    """Every way ``data`` (parsed ``submission.json``) breaks the schema, one :class:`Issue` per field.

    This is the Python implementation of ``benchmark/schema/submission.schema.json``; it never stops early.
    """
    if not isinstance(data, dict):
        return [Issue(path, "(top level)", f"expected a JSON object, got {type(data).__name__}; write "
                      "{\"format_version\": 1, \"method\": ..., ...}", "E_INFO_FIELD")]
    issues: list[Issue] = []

    def bad(name: str, message: str) -> None:
        issues.append(Issue(path, name, message, "E_INFO_FIELD"))

    for name in REQUIRED_FIELDS:
        if name not in data:
            bad(name, "required field missing; see benchmark/schema/submission.schema.json")
    for name in sorted(set(data) - set(REQUIRED_FIELDS) - set(OPTIONAL_FIELDS)):
        bad(name, f"unknown field (allowed: {', '.join(REQUIRED_FIELDS + OPTIONAL_FIELDS)}); remove it or fix its "
            "spelling")
    if "format_version" in data and not (_is_int(data["format_version"]) and data["format_version"] == FORMAT_VERSION):
        bad("format_version", f"expected {FORMAT_VERSION}, got {data['format_version']!r}; this validator reads "
            f"format version {FORMAT_VERSION} only")
    if "method" in data and not _nonempty_string(data["method"]):
        bad("method", f"expected a non-empty string (the method name), got {data['method']!r}")
    if "authors" in data:
        authors = data["authors"]
        if not isinstance(authors, list) or not authors or not all(_nonempty_string(a) for a in authors):
            bad("authors", f"expected a non-empty list of non-empty strings, got {authors!r}")
    if "url" in data and not (isinstance(data["url"], str) and re.match(r"https?://", data["url"])):
        bad("url", f"expected an http:// or https:// URL, got {data['url']!r}; or leave the field out")
    if "robot" in data and data["robot"] != ROBOT_NAME:
        bad("robot", f"expected {ROBOT_NAME!r}, got {data['robot']!r}; only the 29-DoF Unitree G1 is benchmarked")
    if "joint_order" in data:
        order = data["joint_order"]
        if not isinstance(order, list) or not all(isinstance(n, str) for n in order):
            bad("joint_order", f"expected a list of {NUM_JOINTS} joint names, got {type(order).__name__}")
        elif order != list(JOINT_NAMES):
            if len(order) != NUM_JOINTS:
                detail = f"got {len(order)} names"
            else:
                first = next(i for i, (a, b) in enumerate(zip(order, JOINT_NAMES, strict=True)) if a != b)
                detail = f"position {first} is {order[first]!r}, expected {JOINT_NAMES[first]!r}"
            bad("joint_order", f"must equal the official G1 order (beat2g1.robot.JOINT_NAMES, qpos[7:]); {detail}; "
                "reorder your joint columns (IsaacLab's order differs) and list the official names")
    if "fps" in data and not (_is_number(data["fps"]) and data["fps"] == SUBMISSION_FPS):
        bad("fps", f"expected {SUBMISSION_FPS}, got {data['fps']!r}; resample the motion to 30 fps")
    if "representation" in data and data["representation"] not in REPRESENTATIONS:
        bad("representation", f"expected one of {', '.join(REPRESENTATIONS)}, got {data['representation']!r}")
    if "samples_per_input" in data:
        k = data["samples_per_input"]
        if not (_is_int(k) and k >= 1):
            bad("samples_per_input", f"expected an integer >= 1, got {k!r}")
    if "seeds" in data:
        seeds = data["seeds"]
        if not isinstance(seeds, list) or not all(_is_int(s) for s in seeds):
            bad("seeds", f"expected a list of integers, got {seeds!r}")
    if "training_data" in data and not _nonempty_string(data["training_data"]):
        bad("training_data", f"expected a non-empty string declaring the training data, got {data['training_data']!r}")
    if "hardware" in data and not isinstance(data["hardware"], str):
        bad("hardware", f"expected a string, got {data['hardware']!r}; or leave the field out")
    if "runtime" in data:
        runtime = data["runtime"]
        if not isinstance(runtime, dict):
            bad("runtime", f"expected an object with {', '.join(RUNTIME_FIELDS)}, got {runtime!r}")
        else:
            for name in sorted(set(runtime) - set(RUNTIME_FIELDS)):
                bad(f"runtime.{name}", f"unknown field (allowed: {', '.join(RUNTIME_FIELDS)})")
            for name in ("ms_per_frame", "peak_ram_mib"):
                if name in runtime and not (_is_number(runtime[name]) and runtime[name] >= 0):
                    bad(f"runtime.{name}", f"expected a number >= 0, got {runtime[name]!r}")
            if "notes" in runtime and not isinstance(runtime["notes"], str):
                bad("runtime.notes", f"expected a string, got {runtime['notes']!r}")
    return issues


def info_from_dict(data: Mapping[str, Any], path: str = SUBMISSION_FILE) -> SubmissionInfo:
    """Build a :class:`SubmissionInfo` from parsed JSON.

    Raises:
        SubmissionFormatError: listing every field that breaks the schema.
    """
    issues = check_info_fields(data, path)
    if issues:
        raise SubmissionFormatError(issues)
    runtime = data.get("runtime")
    return SubmissionInfo(
        method=data["method"], authors=tuple(data["authors"]), robot=data["robot"],
        joint_order=tuple(data["joint_order"]), fps=int(data["fps"]), representation=data["representation"],
        samples_per_input=int(data["samples_per_input"]), seeds=tuple(int(s) for s in data["seeds"]),
        training_data=data["training_data"], url=data.get("url"), hardware=data.get("hardware"),
        runtime=None if runtime is None else Runtime(**runtime), format_version=int(data["format_version"]),
    )


def read_info_json(folder: str | os.PathLike[str]) -> tuple[object | None, list[Issue]]:
    """Parse ``folder/submission.json`` without checking fields: ``(data or None, read problems)``.

    A symbolic link, a missing file, unreadable bytes or invalid JSON each give one issue and ``None``.
    """
    path = Path(folder) / SUBMISSION_FILE
    if path.is_symlink():
        return None, [Issue(str(path), "file", "is a symbolic link; submissions must contain plain files only",
                            "E_PATH")]
    if not path.is_file():
        return None, [Issue(str(path), "file", "missing; write submission.json (see "
                            "benchmark/schema/submission.schema.json)", "E_INFO_MISSING")]
    try:
        return json.loads(path.read_text(encoding="utf-8")), []
    except UnicodeDecodeError as error:
        return None, [Issue(str(path), "file", f"is not UTF-8 text ({error})", "E_INFO_JSON")]
    except json.JSONDecodeError as error:
        return None, [Issue(str(path), "file", f"is not valid JSON: {error.msg} at line {error.lineno} column "
                            f"{error.colno}", "E_INFO_JSON")]
    except OSError as error:
        return None, [Issue(str(path), "file", f"cannot be read ({error})", "E_INFO_JSON")]


def load_submission_info(folder: str | os.PathLike[str]) -> SubmissionInfo:
    """Read and check ``folder/submission.json``.

    Raises:
        SubmissionFormatError: the file is missing, a symlink or not JSON, or any field breaks the schema
            (every such field is listed).
    """
    data, issues = read_info_json(folder)
    if issues:
        raise SubmissionFormatError(issues)
    return info_from_dict(data, str(Path(folder) / SUBMISSION_FILE))  # type: ignore[arg-type]


def check_entry_name(name: str) -> str | None:
    """Why ``name`` is unsafe as a single path component (``..``, absolute, separators, hidden), or None."""
    if not name:
        return "is empty"
    if "\x00" in name:
        return "contains a NUL byte"
    if os.path.isabs(name) or name.startswith(("/", "\\")):
        return "is an absolute path"
    if "/" in name or "\\" in name:
        return "contains a path separator"
    if ".." in name:
        return "contains '..'"
    if name.startswith("."):
        return "is hidden (starts with '.')"
    return None


def read_npy(path: str | os.PathLike[str]) -> np.ndarray:
    """Read one ``.npy`` array with ``allow_pickle=False``.

    Raises:
        SubmissionFormatError: the file cannot be read, holds pickled (object) data, or is not a single array.
    """
    path = Path(path)
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise SubmissionFormatError([Issue(str(path), "file", f"cannot be read as a .npy array without pickle "
                                           f"({type(error).__name__}: {error}); save it with np.save(path, "
                                           "float_array)", "E_READ")]) from error
    if not isinstance(array, np.ndarray):
        if hasattr(array, "close"):
            array.close()
        raise SubmissionFormatError([Issue(str(path), "file", "is an npz archive, not a single .npy array; save it "
                                           "with np.save", "E_READ")])
    return array


def retarget_record(retargeter: Any) -> dict[str, Any]:
    """What to store beside scores of an ``smplx`` submission: the retarget config, its sha256, the robot asset."""
    config = asdict(retargeter.config)
    digest = hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()
    robot = getattr(retargeter, "robot", None)
    asset = getattr(robot, "asset", None)
    return {"preset": retargeter.config.name, "version": retargeter.config.version, "config": config,
            "config_sha256": digest, "robot_asset_sha256": getattr(asset, "sha256", None)}


@dataclass(frozen=True, eq=False)
class Submission:
    """A submission folder: its info and its sample files.

    Attributes:
        folder: the submission folder.
        info: the checked ``submission.json``.
        samples: ``clip_id -> {k: path}`` for every well-named, plain (non-symlink) sample file found under
            ``motions/``; anything else is ignored here and reported by :func:`benchmark.submission.validate`.
    """

    folder: Path
    info: SubmissionInfo
    samples: Mapping[str, Mapping[int, Path]] = field(default_factory=dict)

    @property
    def clip_ids(self) -> tuple[str, ...]:
        """Clip ids with at least one sample, sorted."""
        return tuple(sorted(self.samples))

    def sample_path(self, clip_id: str, k: int) -> Path:
        """Path of sample ``k`` of ``clip_id``.

        Raises:
            SampleError: no such file in the submission.
        """
        try:
            return self.samples[clip_id][k]
        except KeyError:
            raise SampleError(f"{self.folder}: no sample {k} for clip {clip_id!r} "
                              f"(expected {MOTIONS_DIR}/{clip_id}/{k}{self.info.suffix})") from None

    def load_array(self, clip_id: str, k: int) -> np.ndarray:
        """The raw ``.npy`` array of sample ``k`` (``frames39`` or ``qpos``), read without pickle."""
        if self.info.representation == "smplx":
            raise SampleError(f"{self.folder}: representation smplx stores npz motions; use load_sample")
        return read_npy(self.sample_path(clip_id, k))

    def load_sample(self, clip_id: str, k: int, reference: Any = None, retargeter: Any = None) -> RobotMotion:
        """Sample ``k`` of ``clip_id`` as a :class:`~beat2g1.motion.RobotMotion` (30 fps).

        Args:
            clip_id: the clip.
            k: sample index in ``0..samples_per_input-1``.
            reference: the reference :class:`~beat2g1.dataset.DatasetClip`; for ``frames39`` its first pelvis
                position (m) starts the integration (without it, :func:`~beat2g1.motion.decode`'s default).
            retargeter: a :class:`~beat2g1.retarget.Retargeter`, required for ``smplx``.

        Raises:
            SampleError: no such sample file; wrong dtype or shape, NaN/inf or non-unit quaternions.
            SubmissionFormatError: the file cannot be read without pickle.
            Beat2Error: a bad BEAT2 file (smplx).
        """
        path = self.sample_path(clip_id, k)
        return load_sample_file(path, self.info.representation, reference, retargeter)


def load_sample_file(path: str | os.PathLike[str], representation: str, reference: Any = None,
                     retargeter: Any = None) -> RobotMotion:
    """One sample file as a :class:`~beat2g1.motion.RobotMotion` (see :meth:`Submission.load_sample`)."""
    path = Path(path)
    if representation == "smplx":
        if retargeter is None:
            raise SampleError(f"{path}: representation smplx needs a Retargeter (e.g. "
                              "Retargeter(body_model, preset('default'))) to become robot motion")
        return retargeter(load_motion(path)).motion
    return motion_from_array(read_npy(path), representation, reference, path)


def motion_from_array(array: np.ndarray, representation: str, reference: Any = None,
                      source: str | os.PathLike[str] = "sample") -> RobotMotion:
    """A ``frames39`` or ``qpos`` sample array as robot motion (``reference`` as in :meth:`Submission.load_sample`);
    errors name ``source``."""
    if array.dtype.kind != "f":
        raise SampleError(f"{source}: dtype: expected float32 or float64, got {array.dtype}")
    if representation not in ("frames39", "qpos"):
        raise SampleError(f"{source}: unknown representation {representation!r}; expected one of "
                          f"{', '.join(REPRESENTATIONS)}")
    try:  # the array is the submission's: a shape, NaN or quaternion problem is the submission's problem
        if representation == "frames39":
            root_pos0 = None if reference is None else np.asarray(reference.qpos, dtype=np.float64)[0, :3]
            return decode(array.astype(np.float64), SUBMISSION_FPS, root_pos0)
        return RobotMotion.from_qpos(array.astype(np.float64), SUBMISSION_FPS)
    except ValueError as error:
        raise SampleError(f"{source}: {error}") from error


def scan_samples(folder: str | os.PathLike[str], suffix: str) -> dict[str, dict[int, Path]]:
    """The well-named plain sample files ``motions/<clip_id>/<k><suffix>`` (symlinks and odd names skipped)."""
    motions = Path(folder) / MOTIONS_DIR
    found: dict[str, dict[int, Path]] = {}
    if motions.is_symlink() or not motions.is_dir():
        return found
    for clip_dir in sorted(motions.iterdir()):
        if clip_dir.is_symlink() or not clip_dir.is_dir() or not CLIP_DIR_PATTERN.fullmatch(clip_dir.name):
            continue
        for file in sorted(clip_dir.iterdir()):
            match = SAMPLE_PATTERN.fullmatch(file.name)
            if match and match.group(2) == suffix and not file.is_symlink() and file.is_file():
                found.setdefault(clip_dir.name, {})[int(match.group(1))] = file
    return found


def open_submission(folder: str | os.PathLike[str]) -> Submission:
    """Read ``folder/submission.json`` and list the sample files (no array is read yet).

    Raises:
        SubmissionFormatError: ``submission.json`` is missing, unreadable or breaks the schema.
    """
    folder = Path(folder)
    info = load_submission_info(folder)
    return Submission(folder, info, scan_samples(folder, info.suffix))


def write_samples(folder: str | os.PathLike[str], representation: str, clip_id: str,
                  arrays: Sequence[np.ndarray], count: int) -> None:
    """Write the ``count`` samples of one clip, ``motions/<clip_id>/<k>.npy`` under ``folder``, atomically (for a
    writer that streams clips, e.g. several processes each writing its own; :func:`write_submission` writes
    ``submission.json``).  float32 and float64 arrays are stored as they are, anything else as float32.

    Raises:
        ValueError: a bad clip id, a wrong sample count, array width or a non-finite value.
    """
    width = WIDTHS[representation]
    if not CLIP_DIR_PATTERN.fullmatch(clip_id):
        raise ValueError(f"write_submission: clip id {clip_id!r} is not a valid folder name")
    if len(arrays) != count:
        raise ValueError(f"write_submission: clip {clip_id}: {len(arrays)} samples, info says {count}")
    directory = Path(folder) / MOTIONS_DIR / clip_id
    directory.mkdir(parents=True, exist_ok=True)
    for k, array in enumerate(arrays):
        array = np.asarray(array)
        array = array if array.dtype in (np.float32, np.float64) else array.astype(np.float32)
        if array.ndim != 2 or array.shape[1] != width or not np.all(np.isfinite(array)):
            raise ValueError(f"write_submission: clip {clip_id} sample {k}: expected finite (T, {width}), "
                             f"got {array.shape}")
        with atomic_path(directory / f"{k}.npy") as tmp, open(tmp, "wb") as handle:
            np.save(handle, array, allow_pickle=False)


def write_submission(folder: str | os.PathLike[str], info: SubmissionInfo,
                     samples: Mapping[str, Sequence[np.ndarray]] | Iterable[tuple[str, Sequence[np.ndarray]]]
                     ) -> Path:
    """Write a submission folder: ``submission.json`` and ``motions/<clip_id>/<k>.npy`` (:func:`write_samples`).

    ``samples`` maps each clip id to its ``info.samples_per_input`` arrays in ``info.representation``
    (``frames39`` ``(T, 39)`` or ``qpos`` ``(T, 36)``), or yields ``(clip id, arrays)`` pairs (then one clip is in
    memory at a time).  Files are written atomically; an existing ``submission.json`` is replaced, existing sample
    files of other clips are left alone.

    Raises:
        ValueError: smplx representation (write BEAT2 npz files instead), a bad clip id, a wrong sample count
            or array width.
    """
    if info.representation not in WIDTHS:
        raise ValueError(f"write_submission: representation {info.representation!r} is not an .npy representation")
    check = check_info_fields(info.to_dict())
    if check:
        raise SubmissionFormatError(check)
    folder = Path(folder)
    for clip_id, arrays in samples.items() if isinstance(samples, Mapping) else samples:
        write_samples(folder, info.representation, clip_id, arrays, info.samples_per_input)
    with atomic_path(folder / SUBMISSION_FILE) as tmp:
        Path(tmp).write_text(json.dumps(info.to_dict(), indent=1) + "\n", encoding="utf-8")
    return folder
