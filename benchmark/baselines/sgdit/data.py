"""SGDiT training examples: per-clip arrays, random crops of at most ``max_frames`` and padded batches with masks.

An :class:`Example` holds one clip (or a window of it) in model units: normalised motion, acoustic features
already at the motion frames, token embeddings and token-centre times ``m_n = (s_n + e_n) / 2`` (s, from the
utterance onset).  A window keeps the clip's frame offset so frame times stay ``u_tau = (offset + tau - 1) / f``
on the utterance clock, and keeps ALL the clip's tokens (the global path sees the whole transcript).
:func:`collate` pads frames and tokens (at least one token slot, masked when there is no token) and returns a
:class:`Batch` of tensors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import torch
from torch import Tensor


@dataclass(frozen=True, eq=False)
class Example:
    """One clip or a window of it.

    Attributes:
        clip_id: the clip.
        audio: ``(T, D_a)`` float32 acoustic features at the motion frames.
        text: ``(N, D_t)`` float32 token embeddings (N may be 0).
        token_centres: ``(N,)`` float64 token-centre times, seconds from the utterance onset.
        motion: ``(T, D)`` float32 normalised motion, or None at inference.
        offset: frames between the utterance onset and frame 0 of this window.
    """

    clip_id: str
    audio: np.ndarray
    text: np.ndarray
    token_centres: np.ndarray
    motion: np.ndarray | None = None
    offset: int = 0

    def __post_init__(self) -> None:
        frames = self.audio.shape[0]
        if self.audio.ndim != 2 or frames < 1:
            raise ValueError(f"{self.clip_id}: audio must be (T >= 1, D_a), got {self.audio.shape}")
        if self.motion is not None and (self.motion.ndim != 2 or self.motion.shape[0] != frames):
            raise ValueError(f"{self.clip_id}: motion must be (T, D) with T = {frames} (the audio frames), got "
                             f"{self.motion.shape}")
        if self.text.ndim != 2 or self.token_centres.shape != (self.text.shape[0],):
            raise ValueError(f"{self.clip_id}: text must be (N, D_t) with token_centres (N,), got {self.text.shape}"
                             f" and {self.token_centres.shape}")

    @property
    def num_frames(self) -> int:
        return int(self.audio.shape[0])

    def window(self, start: int, length: int) -> Example:
        """Frames ``[start, start + length)`` (clipped to the clip); the offset moves with the window."""
        if not 0 <= start < self.num_frames or length < 1:
            raise ValueError(f"{self.clip_id}: window start {start}, length {length} outside {self.num_frames} frames")
        end = min(start + length, self.num_frames)
        motion = None if self.motion is None else self.motion[start:end]
        return replace(self, audio=self.audio[start:end], motion=motion, offset=self.offset + start)

    def random_crop(self, max_frames: int, rng: np.random.Generator) -> Example:
        """The whole example if it has at most ``max_frames`` frames, else a window at a uniform random start."""
        if self.num_frames <= max_frames:
            return self
        return self.window(int(rng.integers(0, self.num_frames - max_frames + 1)), max_frames)


@dataclass(frozen=True, eq=False)
class Batch:
    """Padded tensors of a list of examples (B sequences, T frames, N tokens).

    Attributes:
        audio: ``(B, T, D_a)``; text: ``(B, N, D_t)``; frame_times: ``(B, T)`` s; token_centres: ``(B, N)`` s;
        frame_mask: ``(B, T)`` bool; token_mask: ``(B, N)`` bool; motion: ``(B, T, D)`` or None;
        clip_ids: the examples' clips.
    """

    audio: Tensor
    text: Tensor
    frame_times: Tensor
    token_centres: Tensor
    frame_mask: Tensor
    token_mask: Tensor
    motion: Tensor | None
    clip_ids: tuple[str, ...]

    def to(self, device: torch.device | str) -> Batch:
        move = {name: getattr(self, name).to(device) for name in ("audio", "text", "frame_times", "token_centres",
                                                                   "frame_mask", "token_mask")}
        return replace(self, motion=None if self.motion is None else self.motion.to(device), **move)

    def repeat(self, count: int) -> Batch:
        """Each sequence repeated ``count`` times (sample-major: all copies of sequence 0 first)."""
        def rep(x: Tensor) -> Tensor:
            return x.repeat_interleave(count, dim=0)
        return Batch(rep(self.audio), rep(self.text), rep(self.frame_times), rep(self.token_centres),
                     rep(self.frame_mask), rep(self.token_mask), None if self.motion is None else rep(self.motion),
                     tuple(c for c in self.clip_ids for _ in range(count)))


def collate(examples: Sequence[Example], fps: float) -> Batch:
    """Pad ``examples`` to the longest one (frames) and the most tokens (at least 1 slot) and build the masks.

    Raises:
        ValueError: an empty list, or examples whose feature widths differ.
    """
    if not examples:
        raise ValueError("collate: no examples")
    frames = max(e.num_frames for e in examples)
    tokens = max(1, max(e.text.shape[0] for e in examples))
    audio_dims = {e.audio.shape[1] for e in examples}
    text_dims = {e.text.shape[1] for e in examples}
    with_motion = {e.motion is not None for e in examples}
    if len(audio_dims) > 1 or len(text_dims) > 1 or len(with_motion) > 1:
        raise ValueError(f"collate: examples disagree on D_a {audio_dims}, D_t {text_dims} or having motion")
    batch = len(examples)
    audio = np.zeros((batch, frames, audio_dims.pop()), np.float32)
    text = np.zeros((batch, tokens, text_dims.pop()), np.float32)
    times = np.zeros((batch, frames), np.float32)
    centres = np.zeros((batch, tokens), np.float32)
    frame_mask = np.zeros((batch, frames), bool)
    token_mask = np.zeros((batch, tokens), bool)
    motion = None
    if with_motion.pop():
        motion = np.zeros((batch, frames, examples[0].motion.shape[1]), np.float32)  # type: ignore[union-attr]
    for i, e in enumerate(examples):
        t, n = e.num_frames, e.text.shape[0]
        audio[i, :t] = e.audio
        text[i, :n] = e.text
        times[i] = (e.offset + np.arange(frames)) / fps
        centres[i, :n] = e.token_centres
        frame_mask[i, :t] = True
        token_mask[i, :n] = True
        if motion is not None:
            motion[i, :t] = e.motion
    return Batch(torch.from_numpy(audio), torch.from_numpy(text), torch.from_numpy(times), torch.from_numpy(centres),
                 torch.from_numpy(frame_mask), torch.from_numpy(token_mask),
                 None if motion is None else torch.from_numpy(motion), tuple(e.clip_id for e in examples))


__all__ = ["Batch", "Example", "collate"]
