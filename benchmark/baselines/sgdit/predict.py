"""Sampling SGDiT into a benchmark submission (paper Sec. "Inference and Tracking").

For each clip of the split: the output length is the clip's duration at 30 fps, ``T = num_frames`` capped at the
model's ``max_frames`` (600; the paper generates at most 600 frames, so longer clips are scored on that prefix);
the transcript keeps at most ``max_tokens`` (256) tokens (the text encoder's limit).  Noise ``X^(0) ~ N(0, I)``
is integrated from flow time 0 to 1 with K uniform Euler steps (default 8) of the classifier-free-guided velocity
(scale 1.0 = the conditional velocity alone), denormalised with the training split's statistics stored in the
checkpoint, joint angles clipped to the G1 limits, and written as ``frames39`` with
:func:`benchmark.submission.write_submission`.

``smooth_sigma > 0`` adds a step the paper does not have: a Gaussian low-pass along time (standard deviation in
frames) of every 39-D feature before the clipping, e.g. for sending references to a real tracker.  It removes the
frame-to-frame residual noise a briefly trained model leaves (see :func:`smooth_frames`), is named in the
submission's method and runtime notes, and is off by default.

Reproducibility: sample ``k`` of a clip starts from noise drawn by a generator seeded with
``sha256("<seed + k>:<clip_id>")`` -- the same seed gives identical files, for any subset or order of clips.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from beat2g1.dataset import DatasetClip, open_dataset
from beat2g1.errors import ConfigurationError
from beat2g1.motion import FPS, NormStats
from beat2g1.motion.frame39 import JOINTS
from beat2g1.pool import Unfinished, WorkerPool
from beat2g1.progress import track
from beat2g1.robot import G1, JOINT_NAMES, ROBOT_NAME, load_g1
from benchmark.baselines.sgdit.checkpoint import CheckpointMeta, load_model
from benchmark.baselines.sgdit.config import size_name
from benchmark.baselines.sgdit.data import Batch, collate
from benchmark.baselines.sgdit.flow import euler_sample, guided
from benchmark.baselines.sgdit.model import SGDiT
from benchmark.baselines.sgdit.train import Encoders, clip_example, condition_source, make_encoders
from benchmark.submission import Runtime, SubmissionInfo, write_samples, write_submission


def sample_seed(seed: int, clip_id: str) -> int:
    """The 63-bit generator seed of one sample: ``sha256("<seed>:<clip_id>")``, first 15 hex digits."""
    return int(hashlib.sha256(f"{seed}:{clip_id}".encode()).hexdigest()[:15], 16)


def sample_noise(frames: int, width: int, seed: int) -> torch.Tensor:
    """``(frames, width)`` standard Gaussian noise from a CPU generator seeded with ``seed``."""
    return torch.randn((frames, width), generator=torch.Generator().manual_seed(seed))


def encoders_from_meta(meta: CheckpointMeta, audio_path: str | None = None, text_path: str | None = None) -> Encoders:
    """Rebuild the training encoders from the checkpoint (paths may be overridden) and check their names.

    Raises:
        ValueError: custom encoders (pass them to :func:`predict`), or a rebuilt encoder whose name differs.
    """
    audio, text = meta.audio_encoder, meta.text_encoder
    if "custom" in (audio.kind, text.kind):
        raise ConfigurationError(f"the checkpoint was trained with custom encoder objects ({audio.name}, {text.name}); "
                                 "pass the same encoders to predict(encoders=...)")
    built = make_encoders(audio.kind, audio_path or audio.path, text.kind, text_path or text.path,
                          text.max_tokens or 256)
    check_encoders(meta, built)
    return built


def check_encoders(meta: CheckpointMeta, encoders: Encoders) -> None:
    """Raise ValueError when ``encoders`` are not the ones the checkpoint was trained with (by name)."""
    for stored, now in ((meta.audio_encoder, encoders.audio_spec), (meta.text_encoder, encoders.text_spec)):
        if stored.name != now.name:
            raise ConfigurationError(f"encoder mismatch: the checkpoint was trained with {stored.name!r}, got "
                                     f"{now.name!r}; point --audio-encoder-path / --text-encoder-path at the "
                                     "training encoder")


def smooth_frames(frames: np.ndarray, sigma: float) -> np.ndarray:
    """``frames (..., T, D)`` convolved along T with a unit-sum Gaussian of standard deviation ``sigma`` frames
    (truncated at 4 sigma, edges continued with the end values); ``sigma == 0`` returns them unchanged.

    Raises:
        ValueError: a negative ``sigma``.
    """
    if sigma < 0:
        raise ValueError(f"smooth_frames: sigma must be >= 0 frames, got {sigma}")
    if sigma == 0:
        return frames
    from scipy.ndimage import gaussian_filter1d

    return gaussian_filter1d(frames, sigma, axis=-2, mode="nearest")


@torch.no_grad()
def sample_batch(model: SGDiT, batch: Batch, noise: torch.Tensor, steps: int = 8, cfg_scale: float = 1.0
                 ) -> torch.Tensor:
    """Normalised motion ``(B, T, D)`` from ``noise`` with ``steps`` Euler steps of the guided velocity."""
    args = (batch.audio, batch.text, batch.frame_times, batch.token_centres, batch.frame_mask, batch.token_mask)
    size = noise.shape[0]
    keep = torch.ones(size, dtype=torch.bool, device=noise.device)

    def conditional(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return model(x, t, *args, keep)

    def unconditional(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return model(x, t, *args, ~keep)

    return euler_sample(guided(conditional, None if cfg_scale == 1.0 else unconditional, cfg_scale), noise, steps)


def sample_clip(model: SGDiT, clip: DatasetClip, conditions: Any, seeds: Sequence[int], steps: int,
                cfg_scale: float, norm_stats: NormStats, smooth_sigma: float, batch_size: int, device: str,
                robot: G1) -> list[np.ndarray]:
    """The ``frames39`` samples of one clip (float32, ``(T, 39)`` each, ``T`` = the clip's length capped at the
    model's ``max_frames``), one per seed: the noise of :func:`sample_seed` ``(seed, clip_id)``, :func:`sample_batch`
    in batches of ``batch_size``, denormalised, low-passed (``smooth_sigma``) and joint angles clipped to the limits.
    """
    config = model.config
    frames = min(clip.num_frames, config.max_frames)
    batch = collate([clip_example(clip, conditions, None, num_frames=frames)], config.fps)
    arrays: list[np.ndarray] = []
    for first in range(0, len(seeds), batch_size):
        chunk = seeds[first:first + batch_size]
        noise = torch.stack([sample_noise(frames, config.motion_dim, sample_seed(s, clip.clip_id)) for s in chunk])
        x = sample_batch(model, batch.repeat(len(chunk)).to(device), noise.to(device), steps, cfg_scale)
        raw = smooth_frames(norm_stats.denormalize(x.cpu().double().numpy()), smooth_sigma)
        raw[..., JOINTS] = np.clip(raw[..., JOINTS], robot.joint_lower, robot.joint_upper)
        arrays.extend(raw.astype(np.float32))
    return arrays


def training_budget(meta: CheckpointMeta) -> str:
    """What a checkpoint is and cost, for its method name: size, steps, wall minutes, device and recipe, e.g.
    ``demo-size: 900 steps, 2.8 min CPU (time box 3 min), recipe demo`` (the box when the step count was fitted to
    one; the checkpoint's own step and minutes: ``best`` may come before the box's end)."""
    budget = meta.budget
    box = "" if budget is None or budget.time_box_s is None else f" (time box {budget.time_box_s / 60:g} min)"
    cost = "" if budget is None else f", {budget.seconds / 60:.1f} min {budget.device.split(':')[0].upper()}{box}"
    return f"{size_name(meta.config)}-size: {meta.step} steps{cost}, recipe {meta.recipe.name}"


def submission_info(meta: CheckpointMeta, manifest_sha: str, seeds: Sequence[int], steps: int, cfg_scale: float,
                    smooth_sigma: float, batch_size: int, device: str, ms_per_frame: float, method: str,
                    authors: Sequence[str]) -> SubmissionInfo:
    """The ``submission.json`` of a prediction: method (named smoothed when ``smooth_sigma``), training data (the
    checkpoint's dataset and step), hardware and the self-reported generation time per frame."""
    trained_on = meta.dataset_manifest_sha256
    note = "" if trained_on == manifest_sha else f" (NOTE: scored dataset manifest sha256 {manifest_sha[:12]}...)"
    smoothing = f"Gaussian smoothing of the output, sigma {smooth_sigma:g} frames" if smooth_sigma else ""
    method = f"{method}, {training_budget(meta)}"
    return SubmissionInfo(
        method=f"{method}, smoothed (sigma {smooth_sigma:g} frames)" if smoothing else method,
        authors=tuple(authors), robot=ROBOT_NAME, joint_order=tuple(JOINT_NAMES), fps=int(FPS),
        representation="frames39", samples_per_input=len(seeds), seeds=tuple(seeds),
        training_data=(f"beat2g1 dataset train split (manifest sha256 {trained_on}), "
                       f"{len(meta.holdout_clip_ids)} train clips held out for checkpoint selection; step "
                       f"{meta.step}, {meta.config.num_blocks}x{meta.config.dim}{note}"),
        hardware=f"{platform.machine()} {platform.processor() or ''} torch {torch.__version__} {device}".strip(),
        runtime=Runtime(ms_per_frame=ms_per_frame,
                        notes=f"motion generation only ({steps} Euler steps, cfg {cfg_scale}, batches of up to "
                              f"{batch_size} samples{'; ' + smoothing if smoothing else ''}); feature encoding "
                              "excluded"),
    )


@dataclass(frozen=True)
class _Job:
    """What every clip of one :func:`predict` call shares, sent once to each worker process."""

    checkpoint: str
    dataset_dir: str
    split: str
    out: str
    seeds: tuple[int, ...]
    steps: int
    cfg_scale: float
    smooth_sigma: float
    batch_size: int
    device: str
    cache_dir: str | None
    audio_encoder_path: str | None
    text_encoder_path: str | None
    encoders: Encoders | None
    torch_threads: int | None


#: ``(job, state)`` of this process: the model, its metadata, the split, the condition source and the robot, loaded
#: for the first clip of a job and kept for the next (one worker handles many clips).
_LOADED: list = [None, None]


def _state(job: _Job) -> tuple:
    if _LOADED[0] is not job:
        if job.torch_threads is not None:
            torch.set_num_threads(job.torch_threads)
        model, meta = load_model(job.checkpoint, device=job.device)
        encoders = job.encoders or encoders_from_meta(meta, job.audio_encoder_path, job.text_encoder_path)
        _LOADED[:] = [job, (model, meta, open_dataset(job.dataset_dir).split(job.split),
                            condition_source(encoders, job.cache_dir), load_g1())]
    return _LOADED[1]


def _predict_clip(job: _Job, clip_id: str) -> tuple[float, int]:
    """Sample one clip and write its files; ``(generation seconds, frames generated)``."""
    model, meta, split, source, robot = _state(job)
    clip = split[clip_id]
    conditions = source(clip)
    started = time.perf_counter()
    arrays = sample_clip(model, clip, conditions, job.seeds, job.steps, job.cfg_scale, meta.norm_stats,
                         job.smooth_sigma, job.batch_size, job.device, robot)
    seconds = time.perf_counter() - started
    write_samples(job.out, "frames39", clip_id, arrays, len(job.seeds))
    return seconds, min(clip.num_frames, model.config.max_frames) * len(job.seeds)


def predict(checkpoint: str | os.PathLike[str], dataset_dir: str | os.PathLike[str], split: str = "val",
            samples: int = 20, out: str | os.PathLike[str] = "submission", steps: int = 8, cfg_scale: float = 1.0,
            seed: int = 0, *, smooth_sigma: float = 0.0, encoders: Encoders | None = None,
            audio_encoder_path: str | None = None, text_encoder_path: str | None = None,
            cache_dir: str | os.PathLike[str] | None = None,
            batch_size: int = 20, clip_ids: Sequence[str] | None = None, device: str = "cpu",
            workers: int = 1, progress: bool = True, method: str = "SGDiT (beat2g1 reference)",
            authors: Sequence[str] = ("beat2g1 reference baseline",)) -> Path:
    """Generate ``samples`` motions per clip of ``split`` and write a ``frames39`` submission folder ``out``.

    Steps: check the arguments, load the model, the split and the encoders; :func:`sample_clip` for every clip,
    its files written as soon as it is done (one clip in memory per process); :func:`submission_info` and
    ``submission.json`` (:func:`benchmark.submission.write_submission`).  With ``workers > 1`` the clips are shared
    among that many processes (:class:`beat2g1.pool.WorkerPool`), one torch thread each; a clip's samples depend
    on its seeds only, so they are the same whichever process draws them, up to float32 round-off when the torch
    thread count differs from a one-process run's.

    Args:
        checkpoint: a ``.safetensors`` checkpoint or a training output folder (its ``best`` or ``last``).
        dataset_dir: the dataset folder.
        split: the split to generate for (the benchmark scores ``val``).
        samples: K samples per clip (the paper's MM uses 20).
        out: the submission folder.
        steps: Euler steps.
        cfg_scale: classifier-free guidance scale (1.0: conditional only).
        seed: base seed; sample k of a clip uses :func:`sample_seed` ``(seed + k, clip_id)``.
        smooth_sigma: Gaussian low-pass of the output along time, in frames (0: none, the paper's output).
        encoders: the conditioning encoders (default: rebuilt from the checkpoint's metadata).
        audio_encoder_path, text_encoder_path: override the stored encoder model folders.
        cache_dir: a feature cache folder (None: compute features in memory).
        batch_size: samples of one clip generated together.
        clip_ids: only these clips (default: the whole split).
        device: torch device.
        workers: processes sampling clips at once (1: this process).
        progress: show progress (a bar on a terminal, a line now and then in a log).
        method, authors: written to ``submission.json``.

    Returns:
        The submission folder.

    Raises:
        ConfigurationError: bad arguments, an unknown clip, or encoders that differ from the training ones.
        DatasetError: an unknown split.
    """
    if samples < 1 or steps < 1 or batch_size < 1 or workers < 1:
        raise ConfigurationError(f"predict: samples, steps, batch_size and workers must be >= 1, got {samples}, "
                                 f"{steps}, {batch_size}, {workers}")
    if smooth_sigma < 0:
        raise ConfigurationError(f"predict: smooth_sigma must be >= 0 frames, got {smooth_sigma}")
    model, meta = load_model(checkpoint, device=device)
    dataset = open_dataset(dataset_dir)
    chosen = dataset.split(split)
    ids = chosen.clip_ids if clip_ids is None else tuple(clip_ids)
    unknown = [i for i in ids if i not in chosen]
    if unknown:
        raise ConfigurationError(f"predict: clips {unknown[:5]} are not in split {split!r} of {dataset_dir}")
    if encoders is None:
        encoders_from_meta(meta, audio_encoder_path, text_encoder_path)   # fails here, before any work, if they differ
    else:
        check_encoders(meta, encoders)
    seeds = tuple(seed + k for k in range(samples))
    job = _Job(str(checkpoint), str(dataset_dir), split, str(out), seeds, steps, cfg_scale, smooth_sigma, batch_size,
               device, None if cache_dir is None else str(cache_dir), audio_encoder_path, text_encoder_path,
               encoders, None if workers == 1 else 1)
    task = functools.partial(_predict_clip, job)
    generation_seconds, frames_out = 0.0, 0
    try:
        done = map(task, ids) if workers == 1 else WorkerPool(workers, start_method="spawn").map(task, ids)
        for result in track(done, f"SGDiT predict {split}", total=len(ids), enabled=progress):
            if isinstance(result, Unfinished):   # a worker died under one of our clips: not the input's fault
                raise RuntimeError(f"predict: clip {result.item}: {result.error_type}: {result.message}")
            generation_seconds += result[0]
            frames_out += result[1]
    finally:
        _LOADED[:] = [None, None]   # this process's model and dataset are not kept after the call
    info = submission_info(meta, dataset.manifest_sha256, seeds, steps, cfg_scale, smooth_sigma, batch_size, device,
                           1000.0 * generation_seconds / max(frames_out, 1), method, authors)
    return write_submission(out, info, {})


__all__ = ["check_encoders", "encoders_from_meta", "predict", "sample_batch", "sample_clip", "sample_noise",
           "sample_seed", "smooth_frames", "submission_info", "training_budget"]
