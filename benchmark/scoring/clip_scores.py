"""One clip as the metrics see it: prediction and reference over their common temporal prefix.

Every per-clip metric (:attr:`benchmark.scoring.declaration.Metric.per_clip`) reads a :class:`ClipInput`
and returns its per-clip columns (a value and its weight); the body positions several metrics share
(fixed-base and world forward kinematics) are computed once per clip, on first use.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, MutableMapping
from functools import cached_property

import numpy as np

from beat2g1.dynamics import DynamicsConfig, PhysicalSeries, physical_series
from beat2g1.motion import RobotMotion
from beat2g1.motion.contact import ContactDetector
from beat2g1.robot import G1, BodyPoses
from benchmark.metrics import fixed_base_positions, multimodality, world_poses
from benchmark.metrics.beat_alignment import BeatAlignmentConfig, body_speeds


def prefix(motion: RobotMotion, frames: int) -> RobotMotion:
    """The first ``frames`` frames of ``motion``."""
    if frames == motion.num_frames:
        return motion
    return RobotMotion(motion.root_pos[:frames], motion.root_quat_wxyz[:frames], motion.q[:frames], motion.fps)


def mean_body_speeds(motions: Iterable[RobotMotion], bodies: np.ndarray, robot: G1) -> np.ndarray:
    """``(J,)`` mean speed (m/s) of fixed-base ``bodies`` over every frame of ``motions`` (BA's normaliser), read
    once, one motion at a time."""
    total, frames = np.zeros(len(bodies)), 0
    for motion in motions:
        speeds = body_speeds(fixed_base_positions(motion, robot)[:, bodies], motion.fps)
        total += speeds.sum(axis=0)
        frames += len(speeds)
    if frames == 0:
        raise ValueError("mean_body_speeds: no frames (the reference split is empty)")
    return total / frames


def clip_multimodality(samples: list[RobotMotion], robot: G1) -> float:
    """MM of one input (m): mean pairwise L1 distance of the samples' fixed-base body positions."""
    return multimodality([fixed_base_positions(sample, robot) for sample in samples])


class ClipInput:
    """One scored clip: the primary prediction sample and the reference on their common ``frames`` frames.

    Attributes:
        clip_id: the clip.
        frames: length of the common prefix (frames at ``fps``).
        prediction, reference: the two motions cut to ``frames``.
        onsets: speech onset times (s) of the clip's audio.
        mean_speed: ``(J,)`` BA speed normaliser (m/s) of the ``upper_body`` body indices.
        robot, beat, contact: the robot model and the BA and contact-detector parameters of the protocol.
        dynamics: the inverse-dynamics parameters of the physical-feasibility metrics.

    Shared quantities are cached properties (fixed-base positions ``(T, 30, 3)`` in metres, world poses,
    physical series; the reference's physical series is also kept in ``physical_cache`` across entries);
    :meth:`release` drops everything but the clip's id, length and frame rate, so a scoring run does not keep
    every clip's motion.
    """

    def __init__(self, clip_id: str, prediction: RobotMotion, reference: RobotMotion, onsets: np.ndarray,
                 mean_speed: np.ndarray, upper_body: np.ndarray, robot: G1, beat: BeatAlignmentConfig,
                 contact: ContactDetector, samples: Callable[[], list[RobotMotion] | None] = lambda: None,
                 dynamics: DynamicsConfig | None = None, physical_cache: MutableMapping | None = None):
        self.clip_id = clip_id
        self.frames = min(prediction.num_frames, reference.num_frames)
        self.prediction, self.reference = prefix(prediction, self.frames), prefix(reference, self.frames)
        self._fps = prediction.fps
        self.onsets, self.mean_speed, self.upper_body = onsets, mean_speed, upper_body
        self.robot, self.beat, self.contact = robot, beat, contact
        self.dynamics = dynamics if dynamics is not None else DynamicsConfig()
        self._physical_cache = {} if physical_cache is None else physical_cache
        self._samples = samples

    @property
    def fps(self) -> float:
        """Frame rate of the prediction (Hz)."""
        return self._fps

    @cached_property
    def fixed_prediction(self) -> np.ndarray:
        """``(T, 30, 3)`` fixed-base body positions (m) of the prediction."""
        return fixed_base_positions(self.prediction, self.robot)

    @cached_property
    def fixed_reference(self) -> np.ndarray:
        """``(T, 30, 3)`` fixed-base body positions (m) of the reference."""
        return fixed_base_positions(self.reference, self.robot)

    @cached_property
    def world_prediction(self) -> BodyPoses:
        """World body poses and sole points of the prediction."""
        return world_poses(self.prediction, self.robot)

    @cached_property
    def world_reference(self) -> BodyPoses:
        """World body poses and sole points of the reference."""
        return world_poses(self.reference, self.robot)

    @cached_property
    def physical_prediction(self) -> PhysicalSeries:
        """Per-frame ZMP margin and joint torque/speed ratios of the prediction (:mod:`beat2g1.dynamics`)."""
        return physical_series(self.prediction, self.dynamics, self.robot)

    @property
    def physical_reference(self) -> PhysicalSeries:
        """The same of the reference, computed once per ``(clip, frames, config)`` and kept in the shared cache."""
        key = (self.clip_id, self.frames, self.dynamics)
        if key not in self._physical_cache:
            self._physical_cache[key] = physical_series(self.reference, self.dynamics, self.robot)
        return self._physical_cache[key]

    def samples(self) -> list[RobotMotion] | None:
        """The first :attr:`ScoreConfig.mm_samples` samples of this input at full length, or None when the
        submission has fewer (read for multi-sample metrics only, once per call)."""
        return self._samples()

    def release(self) -> None:
        """Drop the motions and everything computed from them (kept: :attr:`clip_id`, :attr:`frames`,
        :attr:`fps`), once the per-clip metrics and the FGD latents are taken: a scoring run holds no clip's
        motion after its turn."""
        for name in ("fixed_prediction", "fixed_reference", "world_prediction", "world_reference",
                     "physical_prediction"):
            self.__dict__.pop(name, None)
        self.prediction = self.reference = None
        self._samples = lambda: None
