"""Motion-capture artefacts of the sample corpus: smoothed jitter on every body joint and one glitch frame.

Optical mocap fitted with MoSh++ (BEAT2) is not exact: marker noise becomes a small, temporally
correlated wobble of every fitted joint angle, and now and then one frame is fitted badly.  Both are
added to the clean motion here, in SMPL-X parameter space:

* **jitter**: per joint ``j`` of the body (0-21, toe bases included) and axis, white Gaussian noise low-passed
  by a Gaussian kernel of ``smoothing_frames`` frames (standard deviation; 3 frames = 0.1 s at 30 fps, so
  its power at 6 Hz is ``exp(-(2 pi 6 Hz 3 / 30)^2) = 7e-7`` of its low-frequency power, and its velocity
  energy share above 6 Hz is about 1e-4) and rescaled to the standard deviation ``angle_rad``
  (``0.6 angle_rad`` on the legs, :data:`LEG_JOINTS`, ``0.3 angle_rad`` on the global orientation), composed
  with the clean local rotation, ``R_j' = R_j exp([n_tj]x)``; the root translation gets the same kind of
  noise with ``trans_m`` per axis.  Joint positions then wobble by 1-3 mm (RMS over the body joints), a
  planted foot by about 1 cm/s;
* **glitch**: on one frame the whole body (``trans`` y) drops by ``depth_m`` (2-3 cm), as a badly fitted
  frame does -- the frame a floor taken from a single minimum latches onto.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from beat2g1.sample.script import Script

#: Joints that get angle noise: the 22 body joints, toe bases included (SMPL-X indices 0-21).
NOISY_JOINTS = tuple(range(22))
#: Hips, knees, ankles, toe bases: a mocap fit pins them with the foot markers, so they wobble less.
LEG_JOINTS = (1, 2, 4, 5, 7, 8, 10, 11)
_ROOT_SHARE = 0.3
#: A take's utterances: words separated by less than this (s) belong to one (the segmentation pause).
_UTTERANCE_PAUSE = 0.5


@dataclass(frozen=True)
class MocapNoise:
    """Jitter settings: per-axis standard deviations after smoothing (rad, m) and the kernel width (frames)."""

    angle_rad: float
    trans_m: float
    smoothing_frames: float = 3.0
    leg_share: float = 0.6  # hips, knees, ankles and toes get this share of ``angle_rad``


@dataclass(frozen=True)
class Glitch:
    """One badly fitted frame: the whole body ``depth_m`` lower on frame ``frame``."""

    frame: int
    depth_m: float


def _smoothed(rng: np.random.Generator, shape: tuple[int, ...], sigma: float, std: float) -> np.ndarray:
    """Gaussian-smoothed white noise along axis 0, rescaled to standard deviation ``std``."""
    white = rng.normal(0.0, 1.0, shape)
    smooth = gaussian_filter1d(white, sigma, axis=0, mode="reflect")
    return smooth * (std / smooth.std(axis=0, keepdims=True))


def add_jitter(poses: np.ndarray, trans: np.ndarray, noise: MocapNoise, rng: np.random.Generator):
    """Return ``(poses, trans)`` with jitter (module docstring); inputs (T, 165) rad and (T, 3) m, float64."""
    frames = poses.shape[0]
    joints = list(NOISY_JOINTS)
    angles = _smoothed(rng, (frames, len(joints), 3), noise.smoothing_frames, noise.angle_rad)
    angles[:, 0] *= _ROOT_SHARE
    angles[:, list(LEG_JOINTS)] *= noise.leg_share
    rotvec = poses.reshape(frames, 55, 3).copy()
    clean = Rotation.from_rotvec(rotvec[:, joints].reshape(-1, 3))
    rotvec[:, joints] = (clean * Rotation.from_rotvec(angles.reshape(-1, 3))).as_rotvec().reshape(frames, -1, 3)
    return rotvec.reshape(frames, 165), trans + _smoothed(rng, (frames, 3), noise.smoothing_frames, noise.trans_m)


def add_glitch(trans: np.ndarray, glitch: Glitch) -> np.ndarray:
    """``trans`` with the whole body ``glitch.depth_m`` lower (Y-up) on ``glitch.frame``."""
    out = trans.copy()
    out[glitch.frame, 1] -= glitch.depth_m
    return out


def glitch_frame(script: Script, frames: int, rng: np.random.Generator, fps: float = 30.0) -> int:
    """A frame inside the longest utterance that stays one clip (under 18 s), in its middle half, so the
    glitch lands in a long clip (at least 8 s where the take has such an utterance)."""
    starts, ends = [], []
    for word in script.words:
        if starts and word.start - ends[-1] < _UTTERANCE_PAUSE:
            ends[-1] = word.end
        else:
            starts.append(word.start)
            ends.append(word.end)
    spans = [(e - s, s, e) for s, e in zip(starts, ends, strict=True) if e - s < 18.0 and e * fps < frames - 2]
    _, start, end = max(spans) if spans else (0.0, 0.25 * frames / fps, 0.75 * frames / fps)
    middle = float(rng.uniform(start + 0.25 * (end - start), end - 0.25 * (end - start)))
    return int(np.clip(round(middle * fps), 1, frames - 2))
