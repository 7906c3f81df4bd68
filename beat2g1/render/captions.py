"""The word being spoken at each video frame, and drawing it (with a panel label) onto a frame.

Frame ``k`` of a video at ``fps`` shows time ``t_k = k / fps`` (seconds from the clip onset); its caption is the
word ``w`` with ``start_w <= t_k < end_w``, found for every frame at once by a binary search over the word starts
(words are sorted and do not overlap, as aligned transcripts are).  Between words the caption is empty.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import cv2
import numpy as np

#: Caption and label text (white) on a translucent dark band; labels top left.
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


def _darken(band: np.ndarray) -> None:
    """The translucent dark band under captions and labels: ``band`` at 40 % of its brightness (in place)."""
    band[:] = (band.astype(np.uint16) * 2 // 5).astype(np.uint8)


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
    _darken(image[max(0, top):bottom, max(0, x - 8):min(width, x + text_w + 8)])
    cv2.putText(image, text, (x, y), _FONT, scale, (255, 255, 255), thickness, cv2.LINE_AA)
    return image


#: A panel label's margin to its panel's edges and its padding inside the band (pixels).
LABEL_MARGIN = 4
#: The smallest text scale a label is shrunk to (Hershey simplex at 0.3: ~6 px per character, 9 px capitals).
LABEL_MIN_SCALE = 0.3
#: Lines a label is wrapped onto at most (the last one ends in "..." when the text does not fit).
LABEL_MAX_LINES = 3


def _text_width(text: str, scale: float) -> int:
    return cv2.getTextSize(text, _FONT, scale, 1)[0][0]


def _wrap(words: list[str], width: int, scale: float) -> list[str]:
    """``words`` greedily onto lines no wider than ``width`` px at ``scale`` (a single longer word is a line)."""
    lines: list[str] = []
    for word in words:
        if lines and _text_width(f"{lines[-1]} {word}", scale) <= width:
            lines[-1] = f"{lines[-1]} {word}"
        else:
            lines.append(word)
    return lines


def _wrap_phrases(text: str, width: int, scale: float) -> list[str]:
    """``text`` onto lines no wider than ``width`` px at ``scale``, broken after a comma or colon where the phrase
    up to the next one fits on a line, else between words (:func:`_wrap`)."""
    phrases = re.split(r"(?<=[,:])\s+", text.strip())
    return _wrap([unit for phrase in phrases
                  for unit in ([phrase] if _text_width(phrase, scale) <= width else phrase.split())], width, scale)


def _ellipsize(text: str, width: int, scale: float) -> str:
    """``text`` cut from the end, with "...", to fit ``width`` px at ``scale``."""
    while text and _text_width(text + "...", scale) > width:
        text = text[:-1]
    return text + "..."


def fit_label(text: str, width: int, height: int) -> tuple[list[str], float]:
    """The lines and text scale that fit ``text`` into a ``width`` x ``height`` px panel: each ``\n``-separated
    part (e.g. method, clip id) on its own lines, at the panel's natural scale (``height / 900``, at least 0.35) or
    smaller down to :data:`LABEL_MIN_SCALE`, wrapped (:func:`_wrap_phrases`) to at most :data:`LABEL_MAX_LINES`
    lines, the last cut with "..." when even that does not fit."""
    room = width - 2 * LABEL_MARGIN - 2 * LABEL_MARGIN
    scale = max(0.35, height / 900.0)
    parts = [part for part in text.split("\n") if part.strip()]
    while True:
        lines = [line for part in parts for line in _wrap_phrases(part, room, scale)]
        if (len(lines) <= LABEL_MAX_LINES and all(_text_width(line, scale) <= room for line in lines)) \
                or scale <= LABEL_MIN_SCALE:
            break
        scale = max(LABEL_MIN_SCALE, scale * 0.9)
    if len(lines) > LABEL_MAX_LINES:
        lines = lines[:LABEL_MAX_LINES - 1] + [" ".join(lines[LABEL_MAX_LINES - 1:])]
    return [line if _text_width(line, scale) <= room else _ellipsize(line, room, scale) for line in lines], scale


def draw_label(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` (one panel) with ``text`` (its name: method, clip id, prediction, reference; ``\n`` between parts)
    in white on a dark band at the top left, fitted inside the panel (:func:`fit_label`; in place)."""
    if not text.strip():
        return image
    height, width = image.shape[:2]
    lines, scale = fit_label(text, width, height)
    (_, text_h), baseline = cv2.getTextSize("Ag", _FONT, scale, 1)
    step = text_h + baseline + 2
    right = LABEL_MARGIN + 2 * LABEL_MARGIN + max(_text_width(line, scale) for line in lines)
    bottom = LABEL_MARGIN + LABEL_MARGIN + step * len(lines)
    _darken(image[LABEL_MARGIN:bottom, LABEL_MARGIN:min(width - LABEL_MARGIN, right)])
    for k, line in enumerate(lines):
        y = 2 * LABEL_MARGIN + text_h + k * step
        cv2.putText(image, line, (2 * LABEL_MARGIN, y), _FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return image
