"""Simple reference methods, written as ordinary submissions so ``beat2g1 score`` treats them like any other.

* **ground truth**: the reference clips themselves (``qpos``); scored with the same code, it gives every gap
  its zero point and shows the floor of the robot-quality metrics.
* **mean pose**: the training split's mean 39-D frame (no yaw change, no base velocity, the mean joint
  angles) held for the clip's duration: no gesture at all.
* **random clip**: for each input and sample, a training clip chosen at random, started at a random frame and
  looped (or trimmed) to the input's length: real motion unrelated to the speech.
* **audio energy arms**: the mean pose with both arms raised and opened in proportion to the speech's
  short-time RMS energy (smoothed, normalised per clip): motion that follows loudness only.

Deterministic methods write their one motion ``samples_per_input`` times, so MM is 0 for them (the
paper's convention for deterministic methods).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beat2g1.dataset import Dataset, DatasetClip, open_dataset
from beat2g1.motion import FEATURE_NAMES, FPS
from beat2g1.motion.frame39 import JOINTS, VELOCITY, YAW_INCREMENT
from beat2g1.robot import JOINT_NAMES, ROBOT_NAME, load_g1
from benchmark.submission import SubmissionInfo, write_submission

#: Joint offsets (rad) per unit of normalised speech energy for the audio-energy baseline.
ARM_GAINS: dict[str, float] = {
    "left_shoulder_pitch_joint": -0.7, "right_shoulder_pitch_joint": -0.7,
    "left_shoulder_roll_joint": 0.3, "right_shoulder_roll_joint": -0.3,
    "left_elbow_joint": -0.5, "right_elbow_joint": -0.5,
}


@dataclass(frozen=True)
class BaselineConfig:
    """Baseline settings (version 1), recorded in each baseline's ``submission.json`` training_data field."""

    version: int = 1
    samples_per_input: int = 20
    seed: int = 0
    energy_window_s: float = 0.1  # RMS window centred on each motion frame
    energy_smoothing_frames: int = 9  # moving average of the envelope
    energy_percentile: float = 95.0  # envelope normaliser (per clip)


def _info(method: str, representation: str, config: BaselineConfig, training_data: str,
          samples: int | None = None) -> SubmissionInfo:
    k = config.samples_per_input if samples is None else samples
    return SubmissionInfo(method=method, authors=("beat2g1",), robot=ROBOT_NAME, joint_order=JOINT_NAMES, fps=int(FPS),
                          representation=representation, samples_per_input=k, seeds=(config.seed,),
                          training_data=training_data)


def _split(dataset: Dataset | str | os.PathLike[str], split: str) -> tuple[Dataset, Dataset]:
    whole = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    return whole, whole.split(split)


def _clip_seed(seed: int, clip_id: str, k: int) -> int:
    digest = hashlib.sha256(f"{seed}/{clip_id}/{k}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def mean_frame(dataset: Dataset) -> np.ndarray:
    """``(39,)`` mean 39-D frame of the training split with zero yaw increment and base velocity."""
    if dataset.norm_stats is None:
        raise ValueError(f"{dataset.root}: manifest has no norm_stats (no training clips); the mean-pose and "
                         "audio-energy baselines need the training split's mean frame")
    frame = dataset.norm_stats.mean.copy()
    frame[YAW_INCREMENT] = 0.0  # yaw increment and yaw-local velocity: the mean of a still base
    frame[VELOCITY] = 0.0
    return frame


def loop_to_length(frames: np.ndarray, length: int, start: int) -> np.ndarray:
    """Rows ``start, start+1, ...`` of ``frames`` wrapped around until ``length`` rows are taken."""
    return frames[(start + np.arange(length)) % len(frames)]


def speech_energy(clip: DatasetClip, config: BaselineConfig = BaselineConfig()) -> np.ndarray:
    """``(T,)`` speech energy in [0, 1] at the clip's motion frames.

    RMS of the audio in a window of ``energy_window_s`` centred on each frame time ``t / fps``, smoothed by a
    moving average of ``energy_smoothing_frames`` frames and divided by its ``energy_percentile`` percentile.
    """
    samples, rate = clip.audio.samples.astype(np.float64), clip.audio.sample_rate
    squared = np.concatenate([[0.0], np.cumsum(samples**2)])
    centres = np.arange(clip.num_frames) / clip.fps * rate
    half = 0.5 * config.energy_window_s * rate
    lo = np.clip(np.round(centres - half).astype(int), 0, len(samples))
    hi = np.clip(np.round(centres + half).astype(int), 0, len(samples))
    rms = np.sqrt((squared[hi] - squared[lo]) / np.maximum(hi - lo, 1))
    kernel = np.ones(config.energy_smoothing_frames) / config.energy_smoothing_frames
    smooth = np.convolve(np.pad(rms, config.energy_smoothing_frames // 2, mode="edge"), kernel, mode="valid")
    scale = np.percentile(smooth, config.energy_percentile)
    return np.clip(smooth / scale, 0.0, 1.0) if scale > 0 else np.zeros_like(smooth)


def _write(out: str | os.PathLike[str], info: SubmissionInfo, split: Dataset,
           make: Callable[[DatasetClip], list[np.ndarray]]) -> Path:
    return write_submission(out, info, ((clip.clip_id, make(clip)) for clip in split))   # one clip in memory


def write_ground_truth(dataset: Dataset | str | os.PathLike[str], out: str | os.PathLike[str], split: str = "val",
                       config: BaselineConfig = BaselineConfig()) -> Path:
    """The reference clips of ``split`` as a ``qpos`` submission with one sample per input."""
    _, chosen = _split(dataset, split)
    info = _info("Ground truth (retargeted human motion)", "qpos", config, f"the {split} split itself", samples=1)
    return _write(out, info, chosen, lambda clip: [clip.qpos])


def write_mean_pose(dataset: Dataset | str | os.PathLike[str], out: str | os.PathLike[str], split: str = "val",
                    config: BaselineConfig = BaselineConfig()) -> Path:
    """The training split's mean frame held still for each input's duration (``frames39``)."""
    whole, chosen = _split(dataset, split)
    frame = mean_frame(whole)
    info = _info("Mean pose", "frames39", config, f"train split mean frame (baseline v{config.version})")
    return _write(out, info, chosen, lambda clip: [np.tile(frame, (clip.num_frames, 1))] * config.samples_per_input)


def write_random_clip(dataset: Dataset | str | os.PathLike[str], out: str | os.PathLike[str], split: str = "val",
                      config: BaselineConfig = BaselineConfig()) -> Path:
    """For each input and sample ``k``, a random training clip from a random start, looped to length.

    The choice is seeded by ``(config.seed, clip_id, k)``, so it does not depend on which clips are written.
    """
    whole, chosen = _split(dataset, split)
    training = [clip.frames39 for clip in whole.split("train")]
    if not training:
        raise ValueError(f"{whole.root}: no training clips; the random-clip baseline draws from the train split")

    def make(clip: DatasetClip) -> list[np.ndarray]:
        samples = []
        for k in range(config.samples_per_input):
            rng = np.random.default_rng(_clip_seed(config.seed, clip.clip_id, k))
            source = training[rng.integers(len(training))]
            samples.append(loop_to_length(source, clip.num_frames, int(rng.integers(len(source)))))
        return samples

    info = _info("Random training clip", "frames39", config, f"train split clips (baseline v{config.version})")
    return _write(out, info, chosen, make)


def write_audio_energy_arms(dataset: Dataset | str | os.PathLike[str], out: str | os.PathLike[str],
                            split: str = "val", config: BaselineConfig = BaselineConfig()) -> Path:
    """The mean pose with the arms driven by :func:`speech_energy` through :data:`ARM_GAINS` (``frames39``)."""
    whole, chosen = _split(dataset, split)
    frame = mean_frame(whole)
    columns = np.array([FEATURE_NAMES.index(name) for name in ARM_GAINS])
    gains = np.array(list(ARM_GAINS.values()))
    robot = load_g1()

    def make(clip: DatasetClip) -> list[np.ndarray]:
        frames = np.tile(frame, (clip.num_frames, 1))
        frames[:, columns] += speech_energy(clip, config)[:, None] * gains
        frames[:, JOINTS] = np.clip(frames[:, JOINTS], robot.joint_lower, robot.joint_upper)
        return [frames] * config.samples_per_input

    info = _info("Audio-energy arms", "frames39", config, f"train split mean frame + speech RMS "
                 f"(baseline v{config.version})")
    return _write(out, info, chosen, make)


#: Reference rows: entry id -> (writer, entry kind).
REFERENCE_ROWS: dict[str, tuple[Callable[..., Path], str]] = {
    "ground-truth": (write_ground_truth, "reference"),
    "mean-pose": (write_mean_pose, "baseline"),
    "random-clip": (write_random_clip, "baseline"),
    "audio-energy-arms": (write_audio_energy_arms, "baseline"),
}
