"""Retargeting a folder of utterance clips (written by ``beat2g1 segment``) to G1 motion files.

Per clip ``<clip_id>.npz`` holds ``qpos (T, 36)`` (root xyz, root quaternion wxyz, 29 joints in the
official order; canonical: Z-up, initial heading removed, lowest sole point on z = 0) and ``fps``;
``<clip_id>.json`` holds the clip record (with the clip's ``audio_seconds``), the retarget report, the
configuration and the hashes of the robot asset and body model.  A clip that fails is quarantined in
``retarget_report.json`` with its error; the run goes on.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from beat2g1.atomic import atomic_path
from beat2g1.clip_files import list_clips, read_clip
from beat2g1.retarget.clip import Retargeter, RetargetResult
from beat2g1.retarget.config import RetargetConfig
from beat2g1.smplx import load_body_model


def write_result(folder: Path, record_dict: dict, result: RetargetResult, meta: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    clip_id = record_dict["clip_id"]
    with atomic_path(folder / f"{clip_id}.npz") as tmp, open(tmp, "wb") as handle:
        np.savez(handle, qpos=result.motion.qpos, fps=np.float64(result.motion.fps))
    path = folder / f"{clip_id}.json"
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({
            "clip": record_dict, "retarget_report": result.report.to_dict(),
            "canonicalization": {"yaw": result.canonicalization.yaw,
                                 "origin": result.canonicalization.origin.tolist(),
                                 "ground_offset": result.canonicalization.ground_offset},
            **meta,
        }, indent=1) + "\n")
    return path


def retarget_folder(clips: str | os.PathLike[str], out: str | os.PathLike[str], body_model: str | os.PathLike[str],
                    config: RetargetConfig, progress: bool = True) -> list[dict]:
    """Retarget every clip in ``clips``; returns one summary row per clip (``error`` set if quarantined)."""
    from rich.progress import track

    model = load_body_model(body_model)
    retargeter = Retargeter(model, config)
    out = Path(out)
    meta = {"retarget_config": asdict(config), "robot_asset_sha256": retargeter.robot.asset.sha256,
            "body_model_sha256": model.sha256, "body_model_is_standin": model.is_standin}
    rows = []
    paths = list_clips(clips)
    for path in track(paths, description=f"retargeting ({config.name})") if progress else paths:
        try:
            record, motion, audio = read_clip(path)
            result = retargeter(motion)
        except (ValueError, OSError) as error:
            rows.append({"clip_id": path.stem, "error": f"{type(error).__name__}: {error}"})
            continue
        write_result(out / "clips", record.to_dict() | {"audio_seconds": audio.duration}, result, meta)
        report = result.report
        rows.append({"clip_id": record.clip_id, "speaker": record.speaker, "frames": report.frames,
                     "mean_error": report.mean_position_error, "iterations": report.iterations_mean,
                     "capped": report.capped_frames, "unreached": report.unreached_frames,
                     "penetration": report.hand_penetration_frames, "jerk": report.mean_jerk, "error": None})
    with atomic_path(out / "retarget_report.json") as tmp:
        tmp.write_text(json.dumps({**meta, "clips": rows}, indent=1) + "\n")
    return rows
