"""``beat2g1 retarget``: the clips of one :class:`ClipSource` -- utterance clips written by ``beat2g1 segment``
(:class:`SegmentedClips`) or SMPL-X parameter files (:class:`ParameterFiles`) -- to G1 motion files, by one
function, :func:`retarget_clips`.

Per clip ``<clip_id>.npz`` holds ``qpos (T, 36)`` (root xyz, root quaternion wxyz, 29 joints in the
official order; canonical: Z-up, initial heading removed, soles grounded), ``frames39 (T, 39)`` (the benchmark
encoding), ``fps`` and the subject's foot contacts ``contacts (T, 4)`` uint8 (left heel, left toe, right heel, right
toe; :mod:`beat2g1.retarget.contacts`); ``<clip_id>.json`` holds the clip record (with the clip's
``audio_seconds``), the retarget report, the canonicalisation, the configuration and the hashes of the robot asset
and body model.  This is the retarget stage of ``beat2g1 build`` too (:func:`retarget_item`, :class:`RetargetedClip`,
:func:`write_retargeted`: the build's cache entry holds the same two files under other names).  A clip that fails
with one of :data:`~beat2g1.quarantine.QUARANTINED` is quarantined (a :class:`~beat2g1.quarantine.Quarantined`
record in ``retarget_report.json``'s ``quarantined``, its row's ``error``); the run goes on.

From SMPL-X parameter files (:mod:`beat2g1.smplx.params`: PHUMA ``.npy``, AMASS / smplx-package / BEAT2 ``.npz``)
each file is one clip with clip id = file stem and no audio.  Its clip JSON holds the same fields, with
``clip.source`` (the :class:`~beat2g1.smplx.MotionSource` record: format, up axis,
frame rate and how each was known, joint layout, betas, frames before and after resampling) and
``clip.audio = "none"``; ``clip.audio_seconds`` is the motion's length so that ``beat2g1 filter`` reads it
(its duration filter then passes trivially).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.beat2 import Beat2Motion
from beat2g1.clip_files import NO_AUDIO, UNKNOWN_EMOTION, ClipRecord, list_clips, read_clip
from beat2g1.motion import RobotMotion, encode
from beat2g1.progress import track
from beat2g1.quarantine import QUARANTINED, Quarantined
from beat2g1.retarget.clip import Retargeter, RetargetResult
from beat2g1.retarget.config import RetargetConfig
from beat2g1.smplx import BodyModel, ParamsFileError, find_params_files, load_body_model, load_params, speaker_of

#: Stage name in the quarantine records of this stage (``beat2g1 retarget`` and ``beat2g1 build`` alike).
STAGE = "retarget"


@dataclass(frozen=True)
class RetargetedClip:
    """The retarget stage's output for one clip, written by :func:`write_retargeted` both as a ``beat2g1 retarget``
    clip (``clips/<clip_id>.npz/.json``) and as a ``beat2g1 build`` cache entry (``motion.npz``, ``report.json``).

    Attributes:
        clip: the clip record (:meth:`ClipRecord.to_dict` with ``audio_seconds``; for a parameter file also
            ``audio`` and ``source``).
        result: the retargeted canonical motion, its report, canonicalisation and the subject's foot contacts.
    """

    clip: dict
    result: RetargetResult

    def arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` arrays: ``qpos (T, 36)``, ``frames39 (T, 39)`` (:func:`beat2g1.motion.encode`), ``fps`` and
        the contacts (``contacts (T, 4)`` uint8, :meth:`SubjectContacts.to_arrays`)."""
        robot = self.result.motion
        return {"qpos": robot.qpos, "frames39": encode(robot.root_pos, robot.root_quat_wxyz, robot.q, robot.fps),
                "fps": np.float64(robot.fps), **self.result.contacts.to_arrays()}

    def document(self, meta: dict) -> dict:
        """The ``.json``: the clip record, the retarget report, the canonicalisation and ``meta``
        (:func:`retarget_meta`)."""
        return {"clip": self.clip, "retarget_report": self.result.report.to_dict(),
                "canonicalization": self.result.canonicalization.to_dict(), **meta}


def retarget_meta(retargeter: Retargeter) -> dict:
    """What every clip of one retargeter records: its configuration, the robot asset's and body model's sha256."""
    model = retargeter.body_model
    return {"retarget_config": asdict(retargeter.config), "robot_asset_sha256": retargeter.robot.asset.sha256,
            "body_model_sha256": model.sha256, "body_model_is_standin": model.is_standin}


def write_retargeted(npz: Path, document: Path, clip: RetargetedClip, meta: dict) -> None:
    """Write ``clip`` as ``npz`` (:meth:`RetargetedClip.arrays`) and ``document`` (JSON, written last), each
    atomically."""
    npz.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(npz) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **clip.arrays())
    with atomic_path(document) as tmp:
        tmp.write_text(json.dumps(clip.document(meta), indent=1) + "\n")


def read_retargeted(npz: Path) -> tuple[RobotMotion, np.ndarray, np.ndarray]:
    """The canonical motion, its 39-D frames and the subject's foot contacts ``(T, 4)`` bool of a ``.npz`` written
    by :func:`write_retargeted`."""
    with np.load(npz) as data:
        return (RobotMotion.from_qpos(data["qpos"], float(data["fps"])), data["frames39"].copy(),
                data["contacts"].astype(bool))


def retarget_item(retargeter: Retargeter, clip_id: str,
                  load: Callable[[], tuple[dict, Beat2Motion]]) -> RetargetedClip | Quarantined:
    """The retarget stage for one clip: ``load()`` gives its record and SMPL-X motion, the retargeter solves it.
    A failure in :data:`~beat2g1.quarantine.QUARANTINED` comes back as a :class:`Quarantined`; anything else is a
    bug and propagates."""
    try:
        record, motion = load()
        return RetargetedClip(record, retargeter(motion))
    except QUARANTINED as error:
        return Quarantined.of(STAGE, clip_id, error)


def clip_loader(path: Path) -> Callable[[], tuple[dict, Beat2Motion]]:
    """``load()`` of a clip written by ``beat2g1 segment`` (or a segment cache entry): its record with
    ``audio_seconds`` and its motion."""
    def load() -> tuple[dict, Beat2Motion]:
        record, motion, audio = read_clip(path)
        return record.to_dict() | {"audio_seconds": audio.duration}, motion
    return load


def _summary(record: dict, result: RetargetResult) -> dict:
    report = result.report
    return {"clip_id": record["clip_id"], "speaker": record["speaker"], "frames": report.frames,
            "mean_error": report.mean_position_error, "iterations": report.iterations_mean,
            "capped": report.capped_frames, "unreached": report.unreached_frames,
            "penetration": report.penetration_frames, "jerk": report.mean_jerk, "error": None,
            "contacts": report.contacts}


@dataclass(frozen=True)
class ClipItem:
    """One clip a :class:`ClipSource` offers: its id, ``load()`` giving its record (with ``audio_seconds``) and SMPL-X
    motion, and ``extra`` fields of its summary row (e.g. the file it came from)."""

    clip_id: str
    load: Callable[[], tuple[dict, Beat2Motion]]
    extra: Mapping[str, object] = field(default_factory=dict)


class ClipSource(Protocol):
    """Where ``beat2g1 retarget`` reads its clips: :meth:`items` (given the body model the retargeter uses) and
    :meth:`meta` (what ``retarget_report.json`` records of the source besides the retargeter's :func:`retarget_meta`).
    """

    def items(self, body_model: BodyModel) -> list[ClipItem]: ...

    def meta(self) -> dict: ...


@dataclass(frozen=True)
class SegmentedClips:
    """The clips written by ``beat2g1 segment`` (``OUT/clips``, or a segment cache entry): ``<clip_id>.json`` with
    its ``.npz`` and ``.wav``; a clip whose files are unreadable is quarantined."""

    folder: str | os.PathLike[str]

    def items(self, body_model: BodyModel) -> list[ClipItem]:
        return [ClipItem(path.stem, clip_loader(path)) for path in list_clips(self.folder)]

    def meta(self) -> dict:
        return {}


@dataclass(frozen=True)
class ParameterFiles:
    """SMPL-X parameter files (:func:`beat2g1.smplx.load_params`: PHUMA ``.npy``, AMASS / smplx-package / BEAT2
    ``.npz``): ``path`` is one file or a folder searched recursively; each file is one clip (clip id = file stem,
    speaker = its folder below ``path`` or ``"motions"``, no audio: ``clip.audio = "none"`` and ``clip.source`` the
    loader's record); ``up_axis`` and ``fps`` are the loader's flags.  A file that cannot be read, is of an unknown
    convention or whose stem is an earlier file's clip id is quarantined.

    Raises (from :meth:`items`):
        ParamsFileError: ``path`` does not exist.
    """

    path: str | os.PathLike[str]
    up_axis: str | None = None
    fps: float | None = None

    def items(self, body_model: BodyModel) -> list[ClipItem]:
        seen: dict[str, Path] = {}

        def loader(path: Path) -> Callable[[], tuple[dict, Beat2Motion]]:
            def load() -> tuple[dict, Beat2Motion]:
                if path.stem in seen:
                    raise ParamsFileError(path, "file name", f"its clip id {path.stem!r} is already taken by "
                                          f"{seen[path.stem]}", "rename one of the files (clip ids are file stems)")
                seen[path.stem] = path
                motion, source = load_params(path, up_axis=self.up_axis, fps=self.fps, body_model=body_model)
                record = ClipRecord(clip_id=path.stem, take=path.stem, speaker=speaker_of(path, self.path),
                                    emotion=UNKNOWN_EMOTION, split=None, start_frame=0, end_frame=motion.num_frames,
                                    words=(), reasons=())
                return record.to_dict() | {"audio_seconds": motion.duration, "audio": NO_AUDIO,
                                           "source": source.to_dict()}, motion
            return load

        return [ClipItem(path.stem, loader(path), {"file": str(path)}) for path in find_params_files(self.path)]

    def meta(self) -> dict:
        return {"motions": {"path": str(self.path), "up_axis": self.up_axis, "fps": self.fps}}


def retarget_clips(source: ClipSource, out: str | os.PathLike[str], body_model: str | os.PathLike[str],
                   config: RetargetConfig, progress: bool = True) -> list[dict]:
    """Retarget every clip of ``source`` into ``out/clips`` (module docstring) and write ``out/retarget_report.json``.

    Returns one summary row per clip; a quarantined clip's row has ``error = "<type>: <message>"`` and its
    :class:`Quarantined` record is listed in the report's ``quarantined``.
    """
    retargeter = Retargeter(load_body_model(body_model), config)
    out = Path(out)
    meta = retarget_meta(retargeter) | source.meta()
    rows, quarantined = [], []
    for item in track(source.items(retargeter.body_model), f"retargeting ({config.name})", enabled=progress):
        done = retarget_item(retargeter, item.clip_id, item.load)
        if isinstance(done, Quarantined):
            quarantined.append(done.to_dict())
            rows.append({"clip_id": item.clip_id, **item.extra, "error": f"{done.error_type}: {done.message}"})
            continue
        clip_id = done.clip["clip_id"]
        write_retargeted(out / "clips" / f"{clip_id}.npz", out / "clips" / f"{clip_id}.json", done, meta)
        rows.append(_summary(done.clip, done.result) | dict(item.extra))
    with atomic_path(out / "retarget_report.json") as tmp:
        tmp.write_text(json.dumps({**meta, "clips": rows, "quarantined": quarantined}, indent=1) + "\n")
    return rows
