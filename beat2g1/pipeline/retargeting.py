"""The retarget stage of ``beat2g1 build``: one segment clip -> one cache entry, by the same code as
``beat2g1 retarget`` (:func:`beat2g1.retarget.run.retarget_item` and :func:`~beat2g1.retarget.run.write_retargeted`).

An entry holds ``motion.npz`` (:meth:`RetargetedClip.arrays`: ``qpos``, ``frames39``, ``fps``, ``contacts``) and
``report.json`` (:meth:`RetargetedClip.document`: the clip record, the retarget report, the canonicalisation, the
configuration and the robot asset's and body model's sha256) -- the fields of a ``beat2g1 retarget`` clip.

Per-process cache.  Building a :class:`Retargeter` (body model, MuJoCo model, IK problem) takes ~0.1 s, so each
process keeps the last :data:`RETARGETERS_PER_PROCESS` it built (LRU; a build uses one).  Each process-pool or Ray
worker has its own; a worker runs one take at a time (no threads), so the retargeter's MuJoCo state is never shared
by two calls at once.  Do not call from several threads of one process.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

from beat2g1.quarantine import Quarantined
from beat2g1.retarget.clip import Retargeter
from beat2g1.retarget.config import RetargetConfig
from beat2g1.retarget.run import clip_loader, read_retargeted, retarget_item, retarget_meta, write_retargeted
from beat2g1.smplx.model import load_body_model

if TYPE_CHECKING:
    import numpy as np

    from beat2g1.motion import RobotMotion

#: Retargeters kept per process (distinct body model + configuration pairs).
RETARGETERS_PER_PROCESS = 2
MOTION_FILE, REPORT_FILE = "motion.npz", "report.json"


@functools.lru_cache(maxsize=RETARGETERS_PER_PROCESS)
def worker_retargeter(body_model: str, config: RetargetConfig) -> Retargeter:
    """The retargeter of ``body_model`` (a path) and ``config``, built once per process (module docstring)."""
    return Retargeter(load_body_model(body_model), config)


def retarget_entry(retargeter: Retargeter, segment_dir: Path, clip_id: str, folder: Path) -> Quarantined | None:
    """Retarget clip ``clip_id`` of a segment entry into cache entry ``folder``; a failure comes back quarantined
    (nothing is written then)."""
    done = retarget_item(retargeter, clip_id, clip_loader(segment_dir / f"{clip_id}.json"))
    if isinstance(done, Quarantined):
        return done
    write_retargeted(folder / MOTION_FILE, folder / REPORT_FILE, done, retarget_meta(retargeter))
    return None


def load_retargeted(folder: Path) -> tuple[RobotMotion, np.ndarray, np.ndarray]:
    """A retarget entry's canonical motion, 39-D frames and foot contacts (:func:`read_retargeted`)."""
    return read_retargeted(folder / MOTION_FILE)
