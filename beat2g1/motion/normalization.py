"""Feature normalisation of eq. (3): ``x_t = (r_t - mu) / sigma``, statistics of the training split."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beat2g1.arrays import as_frames
from beat2g1.atomic import atomic_path
from beat2g1.motion.frame39 import FEATURE_NAMES

NORM_STATS_VERSION = 1
#: sigma is clamped from below so a constant feature (e.g. a joint that never moves) maps to 0,
#: not to inf; the clamp is stored with the statistics.
DEFAULT_STD_FLOOR = 1e-6


@dataclass(frozen=True)
class NormStats:
    """Per-feature mean and population standard deviation over every frame of a set of clips.

    Attributes:
        mean, std: ``(D,)`` float64; ``std`` is the raw (unclamped) population std (ddof 0).
        feature_names: the ``D`` feature names, checked against the frames' layout on load.
        num_frames: frames the statistics were computed from.
        std_floor: lower clamp of ``std`` used by :meth:`normalize` / :meth:`denormalize`.
    """

    mean: np.ndarray
    std: np.ndarray
    feature_names: tuple[str, ...] = FEATURE_NAMES
    num_frames: int = 0
    std_floor: float = DEFAULT_STD_FLOOR

    def __post_init__(self) -> None:
        width = len(self.feature_names)
        for name in ("mean", "std"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (width,) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name}: expected {width} finite values (one per feature), got shape {value.shape}")
            object.__setattr__(self, name, value)
        if np.any(self.std < 0):
            raise ValueError("std: standard deviations must be >= 0")
        object.__setattr__(self, "feature_names", tuple(self.feature_names))

    @classmethod
    def from_clips(
        cls,
        clips: Iterable[np.ndarray],
        feature_names: tuple[str, ...] = FEATURE_NAMES,
        std_floor: float = DEFAULT_STD_FLOOR,
    ) -> NormStats:
        """Statistics over all frames of ``clips`` (each ``(T_i, D)``), merged exactly per clip.

        Uses Chan et al.'s pairwise update of (count, mean, M2), so the result equals the statistics
        of the concatenated frames without holding them in memory, and without the cancellation of
        a sum-of-squares formula.
        """
        count, mean, m2 = 0, np.zeros(len(feature_names)), np.zeros(len(feature_names))
        for index, clip in enumerate(clips):
            frames = as_frames(f"clips[{index}]", clip, len(feature_names))
            n_b, mean_b = frames.shape[0], frames.mean(axis=0)
            m2_b = ((frames - mean_b) ** 2).sum(axis=0)
            total = count + n_b
            delta = mean_b - mean
            mean = mean + delta * (n_b / total)
            m2 = m2 + m2_b + delta**2 * (count * n_b / total)
            count = total
        if count == 0:
            raise ValueError("clips: expected at least one clip with at least one frame")
        return cls(mean=mean, std=np.sqrt(m2 / count), feature_names=feature_names, num_frames=count,
                   std_floor=std_floor)

    @property
    def scale(self) -> np.ndarray:
        """``(D,)`` the divisor actually used: ``max(std, std_floor)``."""
        return np.maximum(self.std, self.std_floor)

    def normalize(self, frames: np.ndarray) -> np.ndarray:
        """``(..., D)`` raw features -> normalised features."""
        return (np.asarray(frames, dtype=np.float64) - self.mean) / self.scale

    def denormalize(self, normalized: np.ndarray) -> np.ndarray:
        """``(..., D)`` normalised features -> raw features."""
        return np.asarray(normalized, dtype=np.float64) * self.scale + self.mean

    def to_dict(self) -> dict:
        # Python floats serialise with repr, which round-trips float64 exactly.
        return {
            "version": NORM_STATS_VERSION,
            "num_frames": self.num_frames,
            "std_floor": self.std_floor,
            "features": [
                {"name": n, "mean": float(m), "std": float(s)}
                for n, m, s in zip(self.feature_names, self.mean, self.std, strict=True)
            ],
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "norm stats") -> NormStats:
        if data.get("version") != NORM_STATS_VERSION:
            raise ValueError(f"{source}: field 'version' is {data.get('version')!r}; this toolkit reads "
                             f"version {NORM_STATS_VERSION}")
        try:
            features = data["features"]
            return cls(
                mean=np.array([f["mean"] for f in features]), std=np.array([f["std"] for f in features]),
                feature_names=tuple(f["name"] for f in features), num_frames=int(data["num_frames"]),
                std_floor=float(data["std_floor"]),
            )
        except (KeyError, TypeError) as error:
            raise ValueError(f"{source}: missing or malformed field {error}; expected 'features' "
                             "[{name, mean, std}], 'num_frames' and 'std_floor'") from error

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write JSON (atomically: a temporary file renamed into place)."""
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike[str], feature_names: tuple[str, ...] | None = FEATURE_NAMES) -> NormStats:
        """Read JSON written by :meth:`save`; check the features are ``feature_names`` (None: any)."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"{path}: cannot read normalisation statistics: {error}") from error
        stats = cls.from_dict(data, source=str(path))
        if feature_names is not None and stats.feature_names != tuple(feature_names):
            raise ValueError(f"{path}: field 'features' lists {len(stats.feature_names)} features that do not "
                             f"match the expected {len(feature_names)}-feature layout (e.g. the 39-D frame)")
        return stats
