"""Per-clip motion statistics of the paper's metric set, with units.

Div, MM use fixed-base body positions flattened to ``(T, 90)`` (30 bodies x 3, metres); jerk and foot
error use world motion.  Aggregation over clips is frame-weighted (EMAGE's L1div convention): a dataset
value is ``sum_clips (value x frames) / sum_clips frames``; the reported ``Delta`` metrics are absolute
gaps between the prediction's and the reference's dataset values over the same evaluated frames.
"""

from __future__ import annotations

import itertools

import numpy as np

from beat2g1.motion.contact import ContactDetector, sliding_peaks
from beat2g1.motion.jerk import jerk_magnitudes


def diversity(positions: np.ndarray) -> float:
    """L1 diversity of one clip (m): ``(1/T) sum_t sum_d |x[t, d] - mean_t x[:, d]|``.

    ``positions`` is ``(T, B, 3)`` or ``(T, D)``.  A still pose gives 0.
    """
    x = np.asarray(positions, dtype=np.float64).reshape(len(positions), -1)
    return float(np.abs(x - x.mean(axis=0)).sum(axis=1).mean())


def multimodality(samples: list[np.ndarray]) -> float:
    """Mean pairwise L1 distance (m) among the samples generated for one input.

    For each pair the distance is ``(1/T) sum_t sum_d |a[t, d] - b[t, d]|`` over the common prefix ``T``;
    the result is the mean over all pairs (20 samples: 190 pairs).  Identical samples give 0; fewer than
    two samples raise ``ValueError`` (MM is undefined for a deterministic method's single output).
    """
    if len(samples) < 2:
        raise ValueError(f"multimodality: needs at least 2 samples per input, got {len(samples)}")
    flat = [np.asarray(s, dtype=np.float64).reshape(len(s), -1) for s in samples]
    frames = min(len(s) for s in flat)
    stacked = np.stack([s[:frames] for s in flat])
    pairs = list(itertools.combinations(range(len(flat)), 2))
    return float(np.mean([np.abs(stacked[i] - stacked[j]).sum(axis=1).mean() for i, j in pairs]))


def mean_jerk(world_positions: np.ndarray, fps: float) -> float:
    """Mean jerk magnitude (m/s^3) over all valid frame-body pairs; 0 for clips under 4 frames."""
    jerks = jerk_magnitudes(world_positions, fps)
    return float(jerks.mean()) if jerks.size else 0.0


def foot_ground_error(sole_points: np.ndarray, ground: float = 0.0) -> float:
    """Mean over frames of the vertical distance (m) of the lowest sole point from the ground plane.

    ``sole_points`` is ``(T, 2, N, 3)`` (both feet); floating and sinking both count (absolute value).
    """
    lowest = np.asarray(sole_points)[..., 2].reshape(len(sole_points), -1).min(axis=1)
    return float(np.abs(lowest - ground).mean())


def contact_sliding_and_intervals(sole_points: np.ndarray, fps: float,
                                  detector: ContactDetector | None = None) -> tuple[float, int]:
    """C-Slide of one clip (m/s) and the number of contact intervals it averages over.

    C-Slide is the largest horizontal sole-point speed of each detected contact interval of either foot,
    averaged over the intervals (:mod:`beat2g1.motion.contact`, the same detector as the dataset's
    foot-contact filter); NaN (with 0 intervals) when the clip has no contact interval.  The count is the
    weight of the clip in the dataset-level mean over all intervals.
    """
    peaks = sliding_peaks(sole_points, fps, detector or ContactDetector())
    return (float(peaks.mean()) if peaks.size else float("nan")), int(peaks.size)


def contact_sliding(sole_points: np.ndarray, fps: float, detector: ContactDetector | None = None) -> float:
    """C-Slide of one clip (m/s), NaN without a contact interval (:func:`contact_sliding_and_intervals`)."""
    return contact_sliding_and_intervals(sole_points, fps, detector)[0]
