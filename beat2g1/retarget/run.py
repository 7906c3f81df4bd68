"""Retargeting a folder of utterance clips (written by ``beat2g1 segment``), or SMPL-X parameter files, to G1
motion files.

Per clip ``<clip_id>.npz`` holds ``qpos (T, 36)`` (root xyz, root quaternion wxyz, 29 joints in the
official order; canonical: Z-up, initial heading removed, soles grounded), ``fps`` and the subject's foot
contacts ``contacts (T, 4)`` uint8 (left heel, left toe, right heel, right toe; :mod:`beat2g1.retarget.contacts`);
``<clip_id>.json`` holds the clip record (with the clip's ``audio_seconds``), the retarget report, the
configuration and the hashes of the robot asset and body model.  A clip that fails is quarantined in
``retarget_report.json`` with its error; the run goes on.

:func:`retarget_motions` takes SMPL-X parameter files instead (:mod:`beat2g1.smplx.params`: PHUMA ``.npy``,
AMASS / smplx-package / BEAT2 ``.npz``), each file one clip with clip id = file stem and no audio.  Its clip JSON
holds the same fields, with ``clip.source`` (the :class:`~beat2g1.smplx.MotionSource` record: format, up axis,
frame rate and how each was known, joint layout, betas, frames before and after resampling) and
``clip.audio = "none"``; ``clip.audio_seconds`` is the motion's length so that ``beat2g1 filter`` reads it
(its duration filter then passes trivially).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import mink
import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.beat2 import Beat2Motion
from beat2g1.clip_files import ClipRecord, list_clips, read_clip
from beat2g1.retarget.clip import Retargeter, RetargetResult
from beat2g1.retarget.config import RetargetConfig
from beat2g1.smplx import BodyModel, find_params_files, load_body_model, load_params, speaker_of

#: ``clip.audio`` of a clip made from a motion-only file.
NO_AUDIO = "none"
#: ``clip.emotion`` of a clip made from a motion-only file.
UNKNOWN_EMOTION = "unknown"


def write_result(folder: Path, record_dict: dict, result: RetargetResult, meta: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    clip_id = record_dict["clip_id"]
    with atomic_path(folder / f"{clip_id}.npz") as tmp, open(tmp, "wb") as handle:
        np.savez(handle, qpos=result.motion.qpos, fps=np.float64(result.motion.fps), **result.contacts.to_arrays())
    path = folder / f"{clip_id}.json"
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({
            "clip": record_dict, "retarget_report": result.report.to_dict(),
            "canonicalization": result.canonicalization.to_dict(),
            **meta,
        }, indent=1) + "\n")
    return path


def _summary(record: dict, result: RetargetResult) -> dict:
    report = result.report
    return {"clip_id": record["clip_id"], "speaker": record["speaker"], "frames": report.frames,
            "mean_error": report.mean_position_error, "iterations": report.iterations_mean,
            "capped": report.capped_frames, "unreached": report.unreached_frames,
            "penetration": report.hand_penetration_frames, "jerk": report.mean_jerk, "error": None,
            "contacts": report.contacts}


def _meta(retargeter: Retargeter, model: BodyModel, config: RetargetConfig) -> dict:
    return {"retarget_config": asdict(config), "robot_asset_sha256": retargeter.robot.asset.sha256,
            "body_model_sha256": model.sha256, "body_model_is_standin": model.is_standin}


def _write_report(out: Path, meta: dict, rows: list[dict]) -> None:
    with atomic_path(out / "retarget_report.json") as tmp:
        tmp.write_text(json.dumps({**meta, "clips": rows}, indent=1) + "\n")


def _retarget_each(items: list[tuple[str, dict, Callable[[], tuple[dict, Beat2Motion]]]], out: Path,
                   retargeter: Retargeter, meta: dict, progress: bool) -> list[dict]:
    """Retarget ``(clip id, extra summary fields, load)`` items, where ``load()`` gives the clip's record and
    motion; a load or retarget that fails is quarantined in its row and the run goes on."""
    from rich.progress import track

    rows = []
    for clip_id, extra, load in track(items, description=f"retargeting ({retargeter.config.name})") \
            if progress else items:
        try:
            record_dict, motion = load()
            result = retargeter(motion)
        except (ValueError, OSError, mink.NoSolutionFound) as error:
            rows.append({"clip_id": clip_id, **extra, "error": f"{type(error).__name__}: {error}"})
            continue
        write_result(out / "clips", record_dict, result, meta)
        rows.append(_summary(record_dict, result) | extra)
    _write_report(out, meta, rows)
    return rows


def retarget_folder(clips: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str | os.PathLike[str],
                    config: RetargetConfig, progress: bool = True) -> list[dict]:
    """Retarget every clip in ``clips``; returns one summary row per clip (``error`` set if quarantined)."""
    model = load_body_model(body_model)
    retargeter = Retargeter(model, config)

    def loader(path: Path) -> Callable[[], tuple[dict, Beat2Motion]]:
        def load() -> tuple[dict, Beat2Motion]:
            record, motion, audio = read_clip(path)
            return record.to_dict() | {"audio_seconds": audio.duration}, motion
        return load

    items = [(path.stem, {}, loader(path)) for path in list_clips(clips)]
    return _retarget_each(items, Path(out), retargeter, _meta(retargeter, model, config), progress)


def retarget_motions(motions: str | os.PathLike[str], out: str | os.PathLike[str],
                     body_model: str | os.PathLike[str], config: RetargetConfig, up_axis: str | None = None,
                     fps: float | None = None, progress: bool = True) -> list[dict]:
    """Retarget SMPL-X parameter files: ``motions`` is one file or a folder searched recursively for
    ``.npy``/``.npz``; each file is one clip (clip id = file stem, speaker = its folder below ``motions`` or
    ``"motions"``).  ``up_axis`` and ``fps`` are the loader's flags (:func:`beat2g1.smplx.load_params`).

    Returns one summary row per file (``error`` set if quarantined: unreadable file, unknown convention, a clip
    id already taken by an earlier file, or a failed retarget); ``retarget_report.json`` also records the flags.

    Raises:
        ParamsFileError: ``motions`` does not exist.
    """
    model = load_body_model(body_model)
    retargeter = Retargeter(model, config)
    meta = _meta(retargeter, model, config) | {"motions": {"path": str(motions), "up_axis": up_axis, "fps": fps}}
    seen: dict[str, Path] = {}

    def loader(path: Path) -> Callable[[], tuple[dict, Beat2Motion]]:
        def load() -> tuple[dict, Beat2Motion]:
            if path.stem in seen:
                raise ValueError(f"{path}: clip id {path.stem!r} is already taken by {seen[path.stem]}; rename one "
                                 "of the files (clip ids are file stems)")
            seen[path.stem] = path
            motion, source = load_params(path, up_axis=up_axis, fps=fps, body_model=model)
            record = ClipRecord(clip_id=path.stem, take=path.stem, speaker=speaker_of(path, motions),
                                emotion=UNKNOWN_EMOTION, split=None, start_frame=0, end_frame=motion.num_frames,
                                words=(), reasons=())
            return record.to_dict() | {"audio_seconds": motion.duration, "audio": NO_AUDIO,
                                       "source": source.to_dict()}, motion
        return load

    items = [(path.stem, {"file": str(path)}, loader(path)) for path in find_params_files(motions)]
    return _retarget_each(items, Path(out), retargeter, meta, progress)
