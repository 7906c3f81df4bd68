"""The word being spoken at each video frame, and drawing it (with a panel label) onto a frame.

Frame ``k`` of a video at ``fps`` shows time ``t_k = k / fps`` (seconds from the clip onset); its caption is the
word ``w`` with ``start_w <= t_k < end_w``, found for every frame at once by a binary search over the word starts
(words are sorted and do not overlap, as aligned transcripts are).  Between words the caption is empty.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

#: Caption text (white) on a translucent dark band; labels top left.
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def words_at_frames(words: Sequence[tuple[str, float, float]], num_frames: int, fps: float) -> list[str]:
    """The caption of each of ``num_frames`` frames at ``fps`` (module docstring); ``words`` are
    ``(text, start s, end s)``."""
    if not words:
        return [""] * num_frames
    order = sorted(words, key=lambda w: w[1])
    starts = np.array([w[1] for w in order])
    ends = np.array([w[2] for w in order])
    times = np.arange(num_frames) / float(fps)
    index = np.searchsorted(starts, times, side="right") - 1
    spoken = (index >= 0) & (times < ends[np.clip(index, 0, None)])
    return [order[i][0] if s else "" for i, s in zip(index, spoken, strict=True)]


def draw_caption(image: np.ndarray, text: str) -> np.ndarray:
    """``image (H, W, 3) uint8`` with ``text`` centred on a dark band near the bottom (in place; returned)."""
    if not text:
        return image
    height, width = image.shape[:2]
    scale = max(0.4, height / 520.0)
    thickness = max(1, int(round(scale * 2)))
    (text_w, text_h), baseline = cv2.getTextSize(text, _FONT, scale, thickness)
    x = max(4, (width - text_w) // 2)
    y = height - max(10, height // 14)
    top, bottom = y - text_h - 6, y + baseline + 4
    band = image[max(0, top):bottom, max(0, x - 8):min(width, x + text_w + 8)]
    band[:] = (band.astype(np.uint16) * 2 // 5).astype(np.uint8)
    cv2.putText(image, text, (x, y), _FONT, scale, (255, 255, 255), thickness, cv2.LINE_AA)
    return image


def draw_label(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` with ``text`` (a panel's name: clip id, prediction, reference) at the top left (in place)."""
    if not text:
        return image
    scale = max(0.35, image.shape[0] / 900.0)
    position = (8, 8 + int(22 * scale / 0.5))
    cv2.putText(image, text, position, _FONT, scale, (255, 255, 255), 3, cv2.LINE_AA)
    cv2.putText(image, text, position, _FONT, scale, (30, 30, 30), 1, cv2.LINE_AA)
    return image
