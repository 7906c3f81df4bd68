"""The submission validator: runs every check and reports every problem at once, never unpickling anything.

Checks (codes are stable, for CI and tests):

- ``submission.json``: present, plain file, JSON, every field per the schema (``E_INFO_*``, one per field).
- ``motions/``: present and a real folder; every entry a plain ``<clip_id>`` directory holding plain
  ``<k>.npy`` (``.npz`` for smplx) files, ``k`` a canonical integer in ``0..K-1`` (``E_PATH``, ``E_NAME``);
  symbolic links are reported and never followed.
- clip ids: unknown ids (not in the split) are errors (``E_UNKNOWN_CLIP``); missing ids give the warning
  ``partial coverage: N of M clips`` (``W_PARTIAL_COVERAGE``); no clip at all is an error (``E_NO_CLIPS``).
- samples: every ``k`` in ``0..K-1`` present for each submitted clip (``E_MISSING_SAMPLE``); ``K < 20`` warns
  that MM cannot be computed (``W_TOO_FEW_FOR_MM``).
- per file: readable without pickle (``E_READ``), float32/float64 (``E_DTYPE``), shape ``(T, 39)`` or
  ``(T, 36)`` with ``T >= 1`` (``E_SHAPE``), finite (``E_NONFINITE``, first bad frame), unit quaternions for
  qpos and non-degenerate 6-D rotations for frames39 (``E_QUATERNION``, ``E_ROTATION``), joint angles within
  the G1 limits plus :data:`JOINT_LIMIT_TOLERANCE` (``E_JOINT_LIMIT``, joint and first frame named).

Length rule: any ``T >= 1`` is accepted and scored on the common prefix ``min(T, T_ref)`` of prediction and
reference (the paper's rule); when ``|T - T_ref| > 1`` a warning ``W_LENGTH`` says so.  Files declaring more
than :data:`MAX_FRAMES_FACTOR` times the reference length are refused (``E_SHAPE``) so a header cannot make
the validator allocate without bound.

``smplx`` files are checked with :func:`beat2g1.beat2.load_motion` (keys, shapes, fps, NaN/inf); retargeting
happens at scoring time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from beat2g1.arrays import UNIT_QUATERNION_TOLERANCE
from beat2g1.beat2 import load_motion
from beat2g1.beat2.errors import Beat2Error
from beat2g1.dataset import Dataset, open_dataset
from beat2g1.robot import JOINT_NAMES, load_g1
from benchmark.submission.format import (
    CLIP_DIR_PATTERN,
    MOTIONS_DIR,
    REPRESENTATIONS,
    SAMPLE_PATTERN,
    SUFFIXES,
    WIDTHS,
    Issue,
    check_entry_name,
    check_info_fields,
    motion_from_array,
    read_info_json,
)

#: rad; joint values beyond a limit by more than this are errors.
JOINT_LIMIT_TOLERANCE = 1e-3
#: Samples per input the MM metric needs.
MIN_SAMPLES_FOR_MM = 20
#: Frames of difference to the reference length tolerated without a warning.
LENGTH_TOLERANCE = 1
#: Files longer than this many times the reference (plus a second) are refused.
MAX_FRAMES_FACTOR = 4
_MISSING_LISTED = 5


@dataclass(frozen=True)
class ValidationReport:
    """Everything :func:`validate` found.

    Attributes:
        errors: problems that make the submission unscorable (exit status 1).
        warnings: problems that still allow scoring (partial coverage, no MM, length mismatch).
        checked_files: number of sample files opened.
    """

    errors: list[Issue] = field(default_factory=list)
    warnings: list[Issue] = field(default_factory=list)
    checked_files: int = 0

    @property
    def ok(self) -> bool:
        """True when there is no error (warnings allowed)."""
        return not self.errors

    @property
    def exit_code(self) -> int:
        """0 when :attr:`ok`, else 1."""
        return 0 if self.ok else 1

    def summary(self) -> str:
        """One line: verdict, error and warning counts."""
        verdict = "OK" if self.ok else "INVALID"
        return (f"{verdict}: {len(self.errors)} error(s), {len(self.warnings)} warning(s), "
                f"{self.checked_files} sample file(s) checked")

    def to_text(self) -> str:
        """Every error then every warning, one per line with file, field and reason, then the summary."""
        lines = [f"error   {issue.code or 'E'}: {issue}" for issue in self.errors]
        lines += [f"warning {issue.code or 'W'}: {issue}" for issue in self.warnings]
        return "\n".join([*lines, self.summary()])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report (``validation_report.json``)."""
        def rows(issues: list[Issue], severity: str) -> list[dict[str, str]]:
            return [{"severity": severity, "code": i.code, "path": i.path, "field": i.field, "message": i.message}
                    for i in issues]
        return {"ok": self.ok, "checked_files": self.checked_files,
                "issues": rows(self.errors, "error") + rows(self.warnings, "warning")}


class _Collector:
    def __init__(self) -> None:
        self.errors: list[Issue] = []
        self.warnings: list[Issue] = []

    def error(self, path: Path | str, fld: str, message: str, code: str) -> None:
        self.errors.append(Issue(str(path), fld, message, code))

    def warn(self, path: Path | str, fld: str, message: str, code: str) -> None:
        self.warnings.append(Issue(str(path), fld, message, code))


def _read_header(path: Path) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a ``.npy`` header, without reading the data (raises ValueError/OSError)."""
    with open(path, "rb") as handle:
        version = np.lib.format.read_magic(handle)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
    return tuple(shape), dtype


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _check_joints(out: _Collector, path: Path, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    below = q < lower - JOINT_LIMIT_TOLERANCE
    above = q > upper + JOINT_LIMIT_TOLERANCE
    parts = []
    for j in np.flatnonzero((below | above).any(axis=0)):
        bad = below[:, j] | above[:, j]
        t = _first_bad(bad)
        limit, side = (lower[j], "lower") if below[t, j] else (upper[j], "upper")
        parts.append(f"{JOINT_NAMES[j]} at frame {t} is {q[t, j]:.4f} rad, {side} limit {limit:.4f} "
                     f"(past it by {abs(q[t, j] - limit):.4f}; {int(bad.sum())} frames)")
    if parts:
        out.error(path, "q", f"joint values outside the G1 limits by more than {JOINT_LIMIT_TOLERANCE} rad: "
                  + "; ".join(parts) + "; clip to beat2g1.robot.load_g1().joint_lower/joint_upper", "E_JOINT_LIMIT")


def _check_length(out: _Collector, path: Path, frames: int, reference: int) -> bool:
    if frames < 1:
        out.error(path, "shape", "has no frames (T = 0); write at least one frame", "E_SHAPE")
        return False
    if frames > MAX_FRAMES_FACTOR * reference + 30:
        out.error(path, "shape", f"T = {frames} frames, more than {MAX_FRAMES_FACTOR} x the reference's "
                  f"{reference}; trim it to the reference length", "E_SHAPE")
        return False
    if abs(frames - reference) > LENGTH_TOLERANCE:
        out.warn(path, "shape", f"T = {frames} frames but the reference has {reference}; scored on the common "
                 f"prefix of {min(frames, reference)} frames", "W_LENGTH")
    return True


def _check_array_file(out: _Collector, path: Path, representation: str, clip: Any, robot: Any) -> None:
    width = WIDTHS[representation]
    try:
        shape, dtype = _read_header(path)
    except (ValueError, OSError, EOFError) as error:
        out.error(path, "file", f"cannot be read as a .npy array ({type(error).__name__}: {error}); save it with "
                  "np.save(path, float_array)", "E_READ")
        return
    if dtype.hasobject:
        out.error(path, "dtype", f"holds Python objects ({dtype}), which would need unpickling; never accepted: "
                  "save a float32/float64 array", "E_READ")
        return
    problems = False
    if dtype.kind != "f" or dtype.itemsize < 4:
        out.error(path, "dtype", f"expected float32 or float64, got {dtype}", "E_DTYPE")
        problems = True
    if len(shape) != 2 or shape[1] != width:
        out.error(path, "shape", f"expected (T, {width}) for {representation}, got {shape}", "E_SHAPE")
        return
    if not _check_length(out, path, shape[0], clip.num_frames) or problems:
        return
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        out.error(path, "file", f"cannot be read without pickle ({type(error).__name__}: {error})", "E_READ")
        return
    array = np.asarray(array, dtype=np.float64)
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        out.error(path, "values", f"NaN/inf in {int((~finite).sum())} frame(s) (first at frame {_first_bad(~finite)});"
                  " the model output diverged: fix or regenerate the sample", "E_NONFINITE")
        return
    if representation == "qpos":
        norm = np.linalg.norm(array[:, 3:7], axis=1)
        off = np.abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE
        if off.any():
            t = _first_bad(off)
            out.error(path, "root_quat_wxyz", f"columns 3:7 must be unit quaternions (w, x, y, z) to "
                      f"{UNIT_QUATERNION_TOLERANCE}; {int(off.sum())} frames off, first at frame {t} (norm "
                      f"{norm[t]:.6g}); normalise them", "E_QUATERNION")
            return
        q = array[:, 7:]
    else:
        x, y = array[:, 0:3], array[:, 3:6]
        degenerate = (np.linalg.norm(x, axis=1) < 1e-6) | (np.linalg.norm(np.cross(x, y), axis=1) < 1e-6)
        if degenerate.any():
            out.error(path, "rho", f"columns 0:6 must be two non-parallel, non-zero axes (6-D rotation); degenerate "
                      f"in {int(degenerate.sum())} frames, first at frame {_first_bad(degenerate)}", "E_ROTATION")
            return
        q = array[:, 10:]
    _check_joints(out, path, q, robot.joint_lower, robot.joint_upper)
    try:
        motion_from_array(array, representation, clip, path)
    except ValueError as error:  # anything the explicit checks above missed
        out.error(path, "values", f"cannot be converted to robot motion: {error}", "E_CONVERT")


def _check_smplx_file(out: _Collector, path: Path, clip: Any) -> None:
    try:
        motion = load_motion(path)
    except Beat2Error as error:
        out.error(path, error.field, f"{error.problem}. Fix: {error.fix}", "E_SMPLX")
        return
    _check_length(out, path, motion.num_frames, clip.num_frames)


def _scan_motions(out: _Collector, folder: Path, split: Dataset, whole: Dataset, suffix: str | None,
                  samples: int | None) -> dict[str, list[tuple[int, Path]]]:
    """Name and path checks on ``motions/``; returns the well-named sample files of known clips."""
    motions = folder / MOTIONS_DIR
    found: dict[str, list[tuple[int, Path]]] = {}
    if motions.is_symlink():
        out.error(motions, "folder", "is a symbolic link; submissions must contain plain folders and files only",
                  "E_PATH")
        return found
    if not motions.is_dir():
        out.error(motions, "folder", "missing; put samples in motions/<clip_id>/<k>.npy", "E_NO_CLIPS")
        return found
    for entry in sorted(os.scandir(motions), key=lambda e: e.name):
        path = Path(entry.path)
        unsafe = check_entry_name(entry.name)
        if entry.is_symlink():
            out.error(path, "name", "is a symbolic link; never followed: copy the files instead", "E_PATH")
            continue
        if unsafe:
            out.error(path, "name", f"{unsafe}; entries of motions/ must be <clip_id> folders", "E_PATH")
            continue
        if not entry.is_dir(follow_symlinks=False):
            out.error(path, "name", "is not a folder; motions/ must contain only <clip_id> folders", "E_NAME")
            continue
        if not CLIP_DIR_PATTERN.fullmatch(entry.name):
            out.error(path, "name", "is not a clip id (letters, digits, '_' and '-')", "E_NAME")
            continue
        if entry.name not in split:
            where = f"it belongs to split {whole[entry.name].split!r}" if entry.name in whole else "no such clip"
            out.error(path, "clip_id", f"unknown clip id: not in the evaluated split ({where}); remove the folder",
                      "E_UNKNOWN_CLIP")
            continue
        files: list[tuple[int, Path]] = []
        for sub in sorted(os.scandir(path), key=lambda e: e.name):
            sub_path = Path(sub.path)
            bad_name = check_entry_name(sub.name)
            match = SAMPLE_PATTERN.fullmatch(sub.name)
            if sub.is_symlink():
                out.error(sub_path, "name", "is a symbolic link; never followed: copy the file instead", "E_PATH")
            elif bad_name:
                out.error(sub_path, "name", f"{bad_name}; sample files are named <k>{suffix or '.npy'}", "E_PATH")
            elif not sub.is_file(follow_symlinks=False):
                out.error(sub_path, "name", "is not a plain file; clip folders hold only sample files", "E_NAME")
            elif match is None or (suffix is not None and match.group(2) != suffix):
                out.error(sub_path, "name", f"is not a sample file name: expected <k>{suffix or '.npy'} with k a "
                          "non-negative integer without leading zeros", "E_NAME")
            elif samples is not None and int(match.group(1)) >= samples:
                out.error(sub_path, "name", f"sample index {match.group(1)} is outside 0..{samples - 1} "
                          f"(samples_per_input = {samples}); raise samples_per_input or remove the file",
                          "E_SAMPLE_INDEX")
            else:
                files.append((int(match.group(1)), sub_path))
        found[entry.name] = files
    return found


def validate(folder: str | os.PathLike[str], dataset: Dataset | str | os.PathLike[str], split: str = "val",
             min_samples_for_mm: int = MIN_SAMPLES_FOR_MM) -> ValidationReport:
    """Check a submission folder against ``split`` of ``dataset``; every problem is reported, none stops it.

    Args:
        folder: the submission folder (``submission.json`` + ``motions/``).
        dataset: an opened :class:`~beat2g1.dataset.Dataset` or its directory.
        split: the evaluated split.
        min_samples_for_mm: samples per input the MM metric needs (20 in the paper).

    Returns:
        A :class:`ValidationReport`; ``report.ok`` is False when any error was found.
    """
    out = _Collector()
    folder = Path(folder)
    if not folder.is_dir():
        out.error(folder, "folder", "does not exist or is not a folder", "E_PATH")
        return ValidationReport(out.errors, out.warnings)
    whole = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    try:
        chosen = whole.split(split)
    except ValueError as error:
        out.error(whole.root, "split", str(error), "E_SPLIT")
        return ValidationReport(out.errors, out.warnings)

    data, read_issues = read_info_json(folder)
    out.errors.extend(read_issues)
    info_path = str(folder / "submission.json")
    if data is not None:
        out.errors.extend(check_info_fields(data, info_path))
    fields = data if isinstance(data, dict) else {}
    representation = fields.get("representation") if fields.get("representation") in REPRESENTATIONS else None
    k_raw = fields.get("samples_per_input")
    samples = k_raw if isinstance(k_raw, int) and not isinstance(k_raw, bool) and k_raw >= 1 else None
    suffix = SUFFIXES[representation] if representation else None
    if samples is not None and samples < min_samples_for_mm:
        out.warn(info_path, "samples_per_input", f"{samples} samples per input: MM cannot be computed (it needs "
                 f"{min_samples_for_mm}); the other metrics are scored", "W_TOO_FEW_FOR_MM")

    found = _scan_motions(out, folder, chosen, whole, suffix, samples)
    if samples is not None:
        for clip_id, files in found.items():
            missing = sorted(set(range(samples)) - {k for k, _ in files})
            if missing:
                shown = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
                out.error(folder / MOTIONS_DIR / clip_id, "samples", f"{len(missing)} of {samples} samples missing "
                          f"(k = {shown}); write every k in 0..{samples - 1} or lower samples_per_input",
                          "E_MISSING_SAMPLE")
    submitted = [c for c in chosen.clip_ids if c in found]
    if not submitted:
        out.error(folder / MOTIONS_DIR, "clip_id", f"no clip of split {split!r} submitted (0 of {len(chosen)})",
                  "E_NO_CLIPS")
    elif len(submitted) < len(chosen):
        missing_ids = [c for c in chosen.clip_ids if c not in found]
        shown = ", ".join(missing_ids[:_MISSING_LISTED]) + (", ..." if len(missing_ids) > _MISSING_LISTED else "")
        out.warn(folder / MOTIONS_DIR, "clip_id", f"partial coverage: {len(submitted)} of {len(chosen)} clips "
                 f"(missing: {shown}); scores cover only the submitted clips", "W_PARTIAL_COVERAGE")

    checked = 0
    if representation is not None:
        robot = load_g1() if representation != "smplx" else None
        for clip_id in submitted:
            clip = chosen[clip_id]
            for _, path in found[clip_id]:
                checked += 1
                if representation == "smplx":
                    _check_smplx_file(out, path, clip)
                else:
                    _check_array_file(out, path, representation, clip, robot)
    return ValidationReport(out.errors, out.warnings, checked)
