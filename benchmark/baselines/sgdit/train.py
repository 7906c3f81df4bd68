"""Training SGDiT with rectified flow matching (paper Sec. "Training Objective" and Implementation Details).

Each step draws ``batch_size`` training clips (uniformly, with replacement), crops each to at most
``max_frames`` frames at a random start, samples a flow time ``t ~ U(0, 1)`` and Gaussian noise per sequence,
drops all conditions of a sequence (acoustic features, transcript features and the time-distance inputs) with
probability ``cond_dropout``, and minimises ``L_flow + lambda_temp L_temp`` on the valid frames
(:func:`~benchmark.baselines.sgdit.flow.flow_loss`).  AdamW with a cosine-decayed learning rate (no warm-up),
global-norm gradient clipping, and an EMA of the weights.

Checkpoint selection: the benchmark scores the dataset's ``val`` split, so validation here uses a held-out
slice of the TRAIN split -- every ``holdout_every``-th training clip in clip-id order (clips 0, k, 2k, ...),
which is not trained on.  Its loss is the EMA model's L_gen with a fixed noise/time seed (deterministic).
``OUT/best.safetensors`` keeps the lowest EMA validation loss, ``OUT/last.safetensors`` + ``last.state.pt``
the latest state for ``resume``; ``OUT/history.jsonl`` logs the losses.  Every checkpoint records what its training
cost (:class:`~.checkpoint.TrainingBudget`: wall time, device, and the time box its step count was fitted to).

Time-boxed training (``time_box_s``, the demo's ``--sgdit-minutes``): :func:`fit_steps` times a few steps of a
throwaway model and sets the recipe's step count so that training, validations included, ends within the box, with
the cosine schedule reaching 0 at its last step; at every validation the count is fitted again to the speed since
the last one (a shared machine's speed changes), the schedule continuing to the new count.  The checkpoint records
the count (the recipe's ``steps``), the steps reached and the box.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from beat2g1.dataset import Dataset, DatasetClip, DatasetError, open_dataset
from beat2g1.errors import ConfigurationError
from beat2g1.motion import NormStats
from beat2g1.progress import Progress
from benchmark.baselines.sgdit.checkpoint import (
    CheckpointMeta,
    EncoderSpec,
    TrainingBudget,
    load_state,
    read_meta,
    read_weights,
    save_checkpoint,
    save_state,
    state_path,
)
from benchmark.baselines.sgdit.config import SGDiTConfig, TrainRecipe, model_preset, recipe_preset
from benchmark.baselines.sgdit.data import Example, collate
from benchmark.baselines.sgdit.flow import flow_loss, interpolate
from benchmark.baselines.sgdit.model import SGDiT, count_parameters

LAST = "last.safetensors"
BEST = "best.safetensors"
HISTORY = "history.jsonl"
#: Added to the recipe seed for the fixed validation noise.
VALIDATION_SEED_OFFSET = 1_000_003


@dataclass(frozen=True)
class Encoders:
    """The frozen conditioning encoders and how to rebuild them (see :mod:`.conditioning`)."""

    audio: Any
    text: Any
    audio_spec: EncoderSpec
    text_spec: EncoderSpec


def make_encoders(audio_kind: str = "offline", audio_path: str | None = None, text_kind: str = "minilm",
                  text_path: str | None = None, max_tokens: int = 256) -> Encoders:
    """Build the encoders with :func:`~.conditioning.make_audio_encoder` / :func:`~.conditioning.make_text_encoder`."""
    from benchmark.baselines.sgdit.conditioning import make_audio_encoder, make_text_encoder

    audio = make_audio_encoder(audio_kind, audio_path)
    text = make_text_encoder(text_kind, text_path, max_tokens=max_tokens)
    return Encoders(audio, text, EncoderSpec(audio_kind, audio.name, int(audio.dim), audio_path),
                    EncoderSpec(text_kind, text.name, int(text.dim), text_path, int(text.max_tokens)))


def custom_encoders(audio: Any, text: Any) -> Encoders:
    """Wrap already built encoder objects (e.g. test fakes); predict then needs the same objects passed in."""
    return Encoders(audio, text, EncoderSpec("custom", audio.name, int(audio.dim)),
                    EncoderSpec("custom", text.name, int(text.dim), None, int(text.max_tokens)))


def condition_source(encoders: Encoders, cache_dir: str | os.PathLike[str] | None) -> Callable[[DatasetClip], Any]:
    """``clip -> (AudioFeatures, TextTokens)``: through a :class:`~.feature_cache.FeatureCache` at ``cache_dir``,
    or computed directly when ``cache_dir`` is None."""
    if cache_dir is not None:
        from benchmark.baselines.sgdit.feature_cache import FeatureCache

        cache = FeatureCache(cache_dir, encoders.audio, encoders.text)
        return cache.get

    def direct(clip: DatasetClip) -> Any:
        return (encoders.audio.encode(clip.audio.samples, clip.audio.sample_rate),
                encoders.text.encode(clip.transcript, clip.words))

    return direct


def clip_example(clip: DatasetClip, conditions: Any, norm_stats: NormStats | None, num_frames: int | None = None
                 ) -> Example:
    """The :class:`Example` of a clip: frame-level audio features (:func:`~.conditioning.frame_features`),
    token embeddings and centres, and (with ``norm_stats``) the normalised motion; ``num_frames`` defaults to the
    clip's."""
    from benchmark.baselines.sgdit.conditioning import frame_features

    audio, tokens = conditions
    frames = clip.num_frames if num_frames is None else num_frames
    motion = None if norm_stats is None else norm_stats.normalize(clip.frames39).astype(np.float32)
    return Example(clip.clip_id, frame_features(audio, frames, clip.fps).astype(np.float32),
                   np.asarray(tokens.embeddings, np.float32), tokens.centers, motion)


def holdout_split(clip_ids: Sequence[str], every: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(training ids, held-out ids)``: every ``every``-th id (0, k, 2k, ...) is held out; ``every == 0``: none.

    Raises:
        ValueError: fewer than two clips to split.
    """
    ids = tuple(sorted(clip_ids))
    if every == 0:
        return ids, ()
    held = ids[::every]
    kept = tuple(i for n, i in enumerate(ids) if n % every)
    if not kept or not held:
        raise ConfigurationError(f"holdout_every={every} leaves no training or no held-out clip among {len(ids)} "
                                 "clips; use holdout_every=0 to train on all clips without validation")
    return kept, held


def cosine_factor(step: int, total: int) -> float:
    """Learning-rate factor after ``step`` of ``total`` steps: ``(1 + cos(pi step / total)) / 2`` (no warm-up)."""
    return 0.5 * (1.0 + math.cos(math.pi * min(step, total) / total))


@torch.no_grad()
def ema_update(ema: torch.nn.Module, model: torch.nn.Module, decay: float) -> None:
    """``ema <- decay * ema + (1 - decay) * model``, parameter by parameter."""
    for e, p in zip(ema.parameters(), model.parameters(), strict=True):
        e.lerp_(p.detach(), 1.0 - decay)


def batch_loss(model: SGDiT, examples: Sequence[Example], generator: torch.Generator, lambda_temp: float,
               cond_dropout: float, device: torch.device) -> Any:
    """L_gen of one batch of examples with freshly drawn times, noise and condition dropout."""
    batch = collate(examples, model.config.fps).to(device)
    assert batch.motion is not None
    size = batch.motion.shape[0]
    t = torch.rand(size, generator=generator).to(device)
    noise = torch.randn(batch.motion.shape, generator=generator).to(device)
    keep = (torch.rand(size, generator=generator) >= cond_dropout).to(device)
    x_t, target = interpolate(batch.motion, noise, t)
    velocity = model(x_t, t, batch.audio, batch.text, batch.frame_times, batch.token_centres, batch.frame_mask,
                     batch.token_mask, keep)
    return flow_loss(velocity, target, batch.frame_mask, lambda_temp)


@torch.no_grad()
def validation_loss(model: SGDiT, examples: Sequence[Example], recipe: TrainRecipe, device: torch.device,
                    batch_size: int | None = None) -> float:
    """Frame-weighted mean L_gen of ``model`` on the first ``max_frames`` frames of each example, all conditions
    kept, over ``val_repeats`` fixed draws of noise and time (seeded: the same model gives the same number)."""
    generator = torch.Generator().manual_seed(recipe.seed + VALIDATION_SEED_OFFSET)
    windows = [e.window(0, recipe.max_frames) for e in examples]
    size = batch_size or recipe.batch_size
    total, weight = 0.0, 0.0
    was_training = model.training
    model.eval()
    for _ in range(recipe.val_repeats):
        for start in range(0, len(windows), size):
            chunk = windows[start:start + size]
            frames = sum(w.num_frames for w in chunk)
            total += float(batch_loss(model, chunk, generator, recipe.lambda_temp, 0.0, device).total) * frames
            weight += frames
    model.train(was_training)
    return total / weight


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` produced: the output folder, its checkpoints, the final step and the loss history."""

    out_dir: Path
    last: Path
    best: Path | None
    step: int
    best_val_loss: float | None
    history: tuple[dict, ...]
    seconds: float


def _read_history(path: Path, up_to: int) -> list[dict]:
    if not path.is_file():
        return []
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [row for row in rows if row["step"] <= up_to]


def _write_history(path: Path, rows: Sequence[dict]) -> None:
    path.write_text("".join(json.dumps(row, sort_keys=True) + "\n" for row in rows))


def _check_resume(meta: CheckpointMeta, config: SGDiTConfig, recipe: TrainRecipe, manifest_sha: str,
                  encoders: Encoders, where: Path) -> None:
    if meta.config != config:
        raise ConfigurationError(f"{where}: cannot resume: the checkpoint's model config {meta.config} differs from "
                                 f"the requested {config}; use the same --preset and flags, or a new --out folder")
    if replace(meta.recipe, steps=recipe.steps) != recipe:
        raise ConfigurationError(f"{where}: cannot resume: the checkpoint's recipe {meta.recipe} differs from the "
                                 f"requested {recipe} (only steps may change)")
    if meta.dataset_manifest_sha256 != manifest_sha:
        raise ConfigurationError(f"{where}: cannot resume: trained on a dataset with manifest sha256 "
                                 f"{meta.dataset_manifest_sha256[:12]}..., this one has {manifest_sha[:12]}...")
    for stored, now in ((meta.audio_encoder, encoders.audio_spec), (meta.text_encoder, encoders.text_spec)):
        if stored.name != now.name:
            raise ConfigurationError(f"{where}: cannot resume: trained with encoder {stored.name!r}, now {now.name!r}")


@dataclass(frozen=True)
class TrainingData:
    """What training reads, prepared once (:func:`prepare_training`): the dataset, the resolved model config and
    recipe, the encoders, and the examples of the training clips and of the held-out ones."""

    dataset: Dataset
    config: SGDiTConfig
    recipe: TrainRecipe
    encoders: Encoders
    train: tuple[Example, ...]
    held: tuple[Example, ...]
    held_ids: tuple[str, ...]


def prepare_training(dataset_dir: str | os.PathLike[str], config: SGDiTConfig | str, recipe: TrainRecipe | str,
                     encoders: Encoders | None, cache_dir: str | os.PathLike[str] | None,
                     say: Callable[[str], None]) -> TrainingData:
    """Step 1 of :func:`train`: open the dataset, resolve the presets (``audio_dim`` / ``text_dim`` from the
    encoders), hold out every ``holdout_every``-th training clip and compute every clip's conditions.

    Raises:
        DatasetError: no norm stats in the manifest (no training split).
        ConfigurationError: the recipe's crops are longer than the model's positional embedding.
    """
    dataset: Dataset = open_dataset(dataset_dir)
    if dataset.norm_stats is None:
        raise DatasetError(f"{dataset_dir}: manifest has no norm_stats (no training split); cannot normalise motion")
    recipe = recipe_preset(recipe) if isinstance(recipe, str) else recipe
    encoders = encoders if encoders is not None else make_encoders()
    config = model_preset(config) if isinstance(config, str) else config
    config = replace(config, audio_dim=encoders.audio_spec.dim, text_dim=encoders.text_spec.dim)
    if recipe.max_frames > config.max_frames:
        raise ConfigurationError(f"recipe max_frames {recipe.max_frames} exceeds the model's positional embedding "
                                 f"({config.max_frames} frames)")
    train_split = dataset.split("train")
    kept_ids, held_ids = holdout_split(train_split.clip_ids, recipe.holdout_every)
    source = condition_source(encoders, cache_dir)
    say(f"SGDiT: preparing conditions for {len(train_split)} training clips ({len(held_ids)} held out for "
        f"validation) with {encoders.audio_spec.name} + {encoders.text_spec.name}")
    examples = {clip.clip_id: clip_example(clip, source(clip), dataset.norm_stats) for clip in train_split}
    return TrainingData(dataset, config, recipe, encoders, tuple(examples[i] for i in kept_ids),
                        tuple(examples[i] for i in held_ids), held_ids)


@dataclass
class TrainingState:
    """Everything that changes while training (:func:`new_state`, :func:`resume_state`, :func:`save_state_files`):
    the model and its EMA, the optimiser and schedule, both random generators, the step, the best EMA validation
    loss and the loss history."""

    model: SGDiT
    ema: SGDiT
    optimizer: torch.optim.Optimizer
    scheduler: Any
    rng: np.random.Generator
    generator: torch.Generator
    step: int = 0
    best_val: float | None = None
    history: list[dict] = field(default_factory=list)
    budget: TrainingBudget | None = None  # set by new_state: what the training has cost so far


def cosine_schedule(optimizer: torch.optim.Optimizer, steps: int, done: int) -> Any:
    """The learning-rate schedule :func:`cosine_factor` to ``steps`` steps, ``done`` steps into it (0: a new one;
    more: a time box's re-fitted step count, on the optimiser of the first schedule)."""
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: cosine_factor(s, steps), last_epoch=done - 1)


def new_state(data: TrainingData, device: torch.device) -> TrainingState:
    """Step 2 of :func:`train`: the seeded model (``torch.manual_seed(seed)`` first), its EMA copy, AdamW with the
    cosine schedule, the numpy and torch generators of the recipe's seed, and a budget of nothing spent yet."""
    recipe = data.recipe
    torch.manual_seed(recipe.seed)
    model = SGDiT(data.config).to(device)
    ema = copy.deepcopy(model).requires_grad_(False)
    optimizer = torch.optim.AdamW(model.parameters(), lr=recipe.lr, betas=recipe.betas,
                                  weight_decay=recipe.weight_decay)
    scheduler = cosine_schedule(optimizer, recipe.steps, 0)
    return TrainingState(model, ema, optimizer, scheduler, np.random.default_rng(recipe.seed),
                         torch.Generator().manual_seed(recipe.seed), budget=TrainingBudget(seconds=0.0,
                                                                                         device=str(device)))


def resume_state(state: TrainingState, data: TrainingData, last_path: Path) -> None:
    """Load ``last_path`` and its training state into ``state`` (checked to match ``data`` but for ``steps``)."""
    meta = read_meta(last_path)
    _check_resume(meta, data.config, data.recipe, data.dataset.manifest_sha256, data.encoders, last_path)
    state.model.load_state_dict(read_weights(last_path, "model"))
    state.ema.load_state_dict(read_weights(last_path, "ema"))
    stored = load_state(state_path(last_path))
    state.optimizer.load_state_dict(stored["optimizer"])
    state.scheduler.load_state_dict(stored["scheduler"])
    state.rng.bit_generator.state = json.loads(stored["numpy_rng"])
    state.generator.set_state(stored["torch_rng"])
    state.step, state.best_val = meta.step, meta.best_val_loss
    if meta.budget is not None:
        state.budget = replace(state.budget, seconds=meta.budget.seconds)


def save_state_files(state: TrainingState, data: TrainingData, out: Path, losses: dict[str, float]) -> None:
    """Write ``last`` (EMA and raw weights, with its training state), ``best`` when ``losses["val_loss"]`` improved
    on the best, and the history."""
    val = losses.get("val_loss")
    improved = val is not None and (state.best_val is None or val < state.best_val)
    if improved:
        state.best_val = val
    meta = CheckpointMeta(data.config, data.recipe, data.encoders.audio_spec, data.encoders.text_spec,
                          data.dataset.manifest_sha256, data.dataset.norm_stats, state.step, losses, state.best_val,
                          data.held_ids, state.budget)
    if improved:
        save_checkpoint(out / BEST, meta, state.ema.state_dict())
    save_checkpoint(out / LAST, meta, state.ema.state_dict(), state.model.state_dict())
    save_state(state_path(out / LAST), {
        "optimizer": state.optimizer.state_dict(), "scheduler": state.scheduler.state_dict(),
        "numpy_rng": json.dumps(state.rng.bit_generator.state), "torch_rng": state.generator.get_state(),
        "step": state.step})
    _write_history(out / HISTORY, state.history)


def train_step(state: TrainingState, data: TrainingData, device: torch.device) -> tuple[dict[str, float], float]:
    """One optimiser step on a fresh batch of random crops (module docstring); returns the losses and the gradient
    norm before clipping."""
    recipe = data.recipe
    picks = state.rng.integers(0, len(data.train), size=recipe.batch_size)
    crops = [data.train[i].random_crop(recipe.max_frames, state.rng) for i in picks]
    loss = batch_loss(state.model, crops, state.generator, recipe.lambda_temp, recipe.cond_dropout, device)
    state.optimizer.zero_grad(set_to_none=True)
    loss.total.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(state.model.parameters(), recipe.grad_clip)
    state.optimizer.step()
    state.scheduler.step()
    ema_update(state.ema, state.model, recipe.ema_decay)
    state.step += 1
    return {"loss": loss.total.item(), "flow": loss.flow.item(), "temp": loss.temp.item()}, float(grad_norm)


def fit_steps(data: TrainingData, device: torch.device, seconds: float, *, probe_steps: int = 8) -> int:
    """The step count whose training fits ``seconds`` of wall time (at least 1): one warm-up step, then
    ``probe_steps`` timed steps and one timed validation on a throwaway state; the time they took is spent, and the
    rest holds ``n`` steps and the ``ceil(n / val_every)`` validations they bring."""
    start = time.perf_counter()
    probe = new_state(data, device)
    train_step(probe, data, device)
    timed = time.perf_counter()
    for _ in range(probe_steps):
        train_step(probe, data, device)
    per_step = (time.perf_counter() - timed) / probe_steps
    timed = time.perf_counter()
    if data.held:
        validation_loss(probe.ema, data.held, data.recipe, device)
    per_validation = time.perf_counter() - timed
    left = seconds - (time.perf_counter() - start)
    return max(1, int(left / (per_step + per_validation / data.recipe.val_every)))


def train(dataset_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str],
          config: SGDiTConfig | str = "demo", recipe: TrainRecipe | str = "demo", *,
          encoders: Encoders | None = None, cache_dir: str | os.PathLike[str] | None = None,
          resume: bool = False, progress: bool = True, device: str = "cpu", stop_at_step: int | None = None,
          time_limit_s: float | None = None, time_box_s: float | None = None,
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Train SGDiT on the ``train`` split of a beat2g1 dataset and write checkpoints to ``out_dir``.

    Steps: :func:`prepare_training`, :func:`new_state` (or :func:`resume_state`), then :func:`train_step` until the
    recipe's ``steps``, every ``val_every`` steps the EMA validation loss and :func:`save_state_files`.

    Args:
        dataset_dir: the dataset folder (``manifest.json`` + shards).
        out_dir: where ``last.safetensors``, ``last.state.pt``, ``best.safetensors`` and ``history.jsonl`` go.
        config: an :class:`SGDiTConfig` or a preset name; ``audio_dim`` / ``text_dim`` are set from the encoders.
        recipe: a :class:`TrainRecipe` or a recipe name (``"paper"``, ``"demo"``).
        encoders: the conditioning encoders (default: :func:`make_encoders` with the offline audio features and
            MiniLM).
        cache_dir: a :class:`~.feature_cache.FeatureCache` folder (the CLI uses ``OUT/feature_cache``): features
            are computed once per clip and encoder; None computes them in memory for this run only.
        resume: continue from ``out_dir/last.safetensors`` (weights, EMA, optimizer, scheduler, RNG, step); the
            config and recipe must match the stored ones except ``steps``.
        progress: show progress with the losses (:class:`beat2g1.progress.Progress`: a bar on a terminal, a line
            now and then in a log).
        device: torch device (``"cpu"`` or ``"cuda"``).
        stop_at_step: end this call (validating and checkpointing) once this step is reached, without changing
            the schedule: ``resume`` later continues exactly as an uninterrupted run would.
        time_limit_s: likewise, end after this many seconds of training (e.g. "train the demo for 3 minutes").
        time_box_s: fit the recipe's step count to this many seconds of training (:func:`fit_steps`; the schedule
            then ends within the box, and training stops at the box's end should the machine slow down); not with
            ``resume``.
        log: receives one-line messages (default: print unless ``progress`` is False).

    Raises:
        DatasetError: a dataset without a train split or norm stats.
        ConfigurationError: a resume that does not match.
        CheckpointError: ``resume`` without a previous checkpoint.
    """
    start_time = time.perf_counter()
    say = log if log is not None else (print if progress else (lambda _msg: None))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = prepare_training(dataset_dir, config, recipe, encoders, cache_dir, say)
    device_ = torch.device(device)
    loop_start = time.perf_counter()
    if time_box_s is not None:
        if resume:
            raise ConfigurationError("a time box fits a new run's step count; resume with a step count (--steps)")
        steps = fit_steps(data, device_, time_box_s)
        data = replace(data, recipe=replace(data.recipe, steps=steps))
        say(f"SGDiT: {steps} steps fit the time box of {time_box_s / 60:g} min on {device}")
        time_limit_s = time_box_s if time_limit_s is None else min(time_limit_s, time_box_s)
    config, recipe = data.config, data.recipe
    state = new_state(data, device_)
    state.budget = replace(state.budget, time_box_s=time_box_s)
    if resume:
        resume_state(state, data, out / LAST)
        say(f"SGDiT: resumed at step {state.step} from {out / LAST}")
    state.history = _read_history(out / HISTORY, state.step)
    say(f"SGDiT: {count_parameters(state.model):,} parameters ({config.num_blocks} blocks, d={config.dim}); "
        f"recipe {recipe.name}: {recipe.steps} steps x batch {recipe.batch_size}, lr {recipe.lr:g}")
    sums, count = dict.fromkeys(("loss", "flow", "temp"), 0.0), 0
    state.model.train()
    spent = state.budget.seconds
    window = (time.perf_counter(), state.step)  # a time box re-fits its step count to the speed since then
    with Progress("SGDiT train", recipe.steps, initial=state.step, unit="steps", enabled=progress) as bar:
        while state.step < recipe.steps:
            values, grad_norm = train_step(state, data, device_)
            count += 1
            for name, value in values.items():
                sums[name] += value
            bar.advance(**{name: f"{value:.4f}" for name, value in values.items()},
                        val="-" if state.best_val is None else f"{state.best_val:.4f}")
            stopping = (stop_at_step is not None and state.step >= stop_at_step) or (
                time_limit_s is not None and time.perf_counter() - loop_start >= time_limit_s)
            if state.step % recipe.val_every == 0 or state.step == recipe.steps or stopping:
                row: dict[str, Any] = {name: value / count for name, value in sums.items()}
                row.update(step=state.step, lr=state.optimizer.param_groups[0]["lr"], grad_norm=grad_norm,
                           seconds=time.perf_counter() - start_time, train_seconds=time.perf_counter() - loop_start)
                if data.held:
                    row["val_loss"] = validation_loss(state.ema, data.held, recipe, device_)
                state.history.append(row)
                state.budget = replace(state.budget, seconds=spent + time.perf_counter() - loop_start)
                save_state_files(state, data, out, {k: float(v) for k, v in row.items()
                                                    if k in ("loss", "flow", "temp", "val_loss")})
                val_text = f", EMA val {row['val_loss']:.4f}" if "val_loss" in row else ""
                message = (f"step {state.step}: loss {row['loss']:.4f} (flow {row['flow']:.4f}, temp "
                           f"{row['temp']:.4f}){val_text}")
                if progress:
                    bar.note(message)
                else:
                    say(message)
                sums, count = dict.fromkeys(sums, 0.0), 0
                if time_box_s is not None and not stopping and state.step < recipe.steps:
                    now = time.perf_counter()
                    per_step = (now - window[0]) / (state.step - window[1])
                    steps = state.step + max(1, int((time_box_s - (now - loop_start)) / per_step))
                    window = (now, state.step)
                    if steps != recipe.steps:
                        data = replace(data, recipe=replace(recipe, steps=steps))
                        recipe, state.scheduler = data.recipe, cosine_schedule(state.optimizer, steps, state.step)
                        bar.set_total(steps)
            if stopping:
                break
    if not (out / LAST).is_file():  # resumed at (or past) the final step: still leave a checkpoint
        save_state_files(state, data, out, {})
    best = out / BEST
    return TrainResult(out, out / LAST, best if best.is_file() else None, state.step, state.best_val,
                       tuple(state.history), time.perf_counter() - start_time)


__all__ = ["BEST", "HISTORY", "LAST", "Encoders", "TrainResult", "TrainingData", "TrainingState", "clip_example",
           "condition_source", "cosine_factor", "cosine_schedule", "custom_encoders", "ema_update", "fit_steps",
           "holdout_split", "make_encoders", "new_state", "prepare_training", "resume_state", "save_state_files",
           "train", "train_step", "validation_loss"]
