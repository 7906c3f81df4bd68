"""Foot contact on the ground plane z = 0 from sole points, and sliding during contact.

Shared by the foot-contact quality filter and the benchmark's contact-sliding metric (metrics.md §1,
C-Slide), so a dataset and the scores computed on it use the same detector.

Sole points ``s_tfk`` (m, world; foot ``f``, point ``k``).  Foot height ``h_tf = min_k z_tfk``;
horizontal foot speed ``v_tf = max_k |d(x, y)/dt|`` (central differences, m/s).  Foot ``f`` is in
contact at ``t`` when ``h_tf <= height_m`` and ``v_tf <= speed_m_s``; a contact interval is a run of at
least ``min_frames`` contact frames of one foot.  The sliding value of an interval is the largest foot
speed within it; C-Slide is their mean over all intervals of both feet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactDetector:
    """Contact thresholds (version 1): the speed bound only separates a swinging foot from a planted
    one; one near the sliding speeds to be measured would hide the sliding."""

    version: int = 1
    height_m: float = 0.02
    speed_m_s: float = 1.0
    min_frames: int = 3


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) indices of the runs of True in a 1-D boolean array."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask).view(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def foot_heights(sole_points: np.ndarray) -> np.ndarray:
    """``(T, 2)`` lowest sole-point height of each foot (m)."""
    return np.asarray(sole_points)[..., 2].min(axis=2)


def foot_speeds(sole_points: np.ndarray, fps: float) -> np.ndarray:
    """``(T, 2)`` fastest horizontal sole-point speed of each foot (m/s); zeros for a single frame."""
    soles = np.asarray(sole_points)
    if soles.shape[0] < 2:
        return np.zeros(soles.shape[:2])
    velocity = np.gradient(soles[..., :2], 1.0 / fps, axis=0)
    return np.sqrt(np.einsum("tfki,tfki->tfk", velocity, velocity)).max(axis=2)


def contact_intervals(sole_points: np.ndarray, fps: float, detector: ContactDetector = ContactDetector()
                      ) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """Foot speeds ``(T, 2)`` and, per foot, the (start, stop) indices of its detected contact intervals."""
    height, speed = foot_heights(sole_points), foot_speeds(sole_points, fps)
    contact = (height <= detector.height_m) & (speed <= detector.speed_m_s)
    intervals = []
    for foot in range(contact.shape[1]):
        start, stop = runs(contact[:, foot])
        long_enough = stop - start >= detector.min_frames
        intervals.append((start[long_enough], stop[long_enough]))
    return speed, intervals


def contact_mask(sole_points: np.ndarray, fps: float, detector: ContactDetector = ContactDetector()) -> np.ndarray:
    """``(T, 2)`` bool: frame ``t`` lies in a detected contact interval of foot ``f`` (module docstring)."""
    speed, intervals = contact_intervals(sole_points, fps, detector)
    mask = np.zeros(speed.shape, dtype=bool)
    for foot, (start, stop) in enumerate(intervals):
        edges = np.zeros(speed.shape[0] + 1, dtype=np.int64)
        np.add.at(edges, start, 1)
        np.add.at(edges, stop, -1)
        mask[:, foot] = np.cumsum(edges[:-1]) > 0
    return mask


def sliding_peaks(sole_points: np.ndarray, fps: float, detector: ContactDetector = ContactDetector(),
                  trim_frames: int = 0) -> np.ndarray:
    """Largest foot speed (m/s) of every detected contact interval of both feet (module docstring); with
    ``trim_frames``, of each interval without its first and last ``trim_frames`` frames (intervals left empty are
    skipped): the frames where a central difference straddles touch-down or lift-off."""
    speed, intervals = contact_intervals(sole_points, fps, detector)
    peaks = []
    for foot, (start, stop) in enumerate(intervals):
        start, stop = start + trim_frames, stop - trim_frames
        keep = stop > start
        start, stop = start[keep], stop[keep]
        if start.size:
            # Max of each interval: reduceat over [start_i, stop_i) with the boundaries interleaved.
            bounds = np.column_stack([start, stop]).ravel()
            peaks.append(np.maximum.reduceat(np.r_[speed[:, foot], 0.0], bounds)[::2])
    return np.concatenate(peaks) if peaks else np.zeros(0)
