"""SGDiT checkpoints: safetensors weights with JSON metadata, plus a separate resumable training state.

``<name>.safetensors`` holds tensors ``ema.<param>`` (the EMA weights used for validation and inference) and,
in the resumable ``last`` checkpoint, ``model.<param>`` (the raw optimised weights).  Its safetensors metadata
has one key, ``"sgdit"``, a JSON object (:class:`CheckpointMeta`): model config, training recipe, conditioning
encoder names (and how to rebuild them), the sha256 of the dataset's ``manifest.json``, the training split's
normalisation statistics, the step, the losses and what the training cost (:class:`TrainingBudget`).
``<name>.state.pt`` (``torch.save``, read back with ``torch.load(weights_only=True)``) holds the optimizer and
scheduler states and the random-generator states.  Nothing is unpickled beyond plain containers and tensors.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, safe_open, save_file

from beat2g1.atomic import atomic_path
from beat2g1.errors import InputFileError
from beat2g1.motion import NormStats
from benchmark.baselines.sgdit.config import SGDiTConfig, TrainRecipe
from benchmark.baselines.sgdit.model import SGDiT


class CheckpointError(InputFileError):
    """An SGDiT checkpoint (or its training state) that is missing or cannot be used."""

CHECKPOINT_FORMAT = "beat2g1-sgdit"
CHECKPOINT_VERSION = 1
METADATA_KEY = "sgdit"
EMA_PREFIX = "ema."
MODEL_PREFIX = "model."


@dataclass(frozen=True)
class EncoderSpec:
    """How a frozen conditioning encoder was built: ``make_*_encoder(kind, path)`` and the ``name`` it reported."""

    kind: str
    name: str
    dim: int
    path: str | None = None
    max_tokens: int | None = None


@dataclass(frozen=True, kw_only=True)
class TrainingBudget:
    """What training to a checkpoint cost (the steps are :attr:`CheckpointMeta.step`).

    Attributes:
        seconds: wall time of the training loop (s), over every resumed run.
        device: the torch device trained on (``"cpu"``, ``"cuda"``, ...).
        time_box_s: the wall time (s) the recipe's step count was fitted to (:func:`~.train.fit_steps`); None when
            the step count was given.
    """

    seconds: float
    device: str
    time_box_s: float | None = None


@dataclass(frozen=True)
class CheckpointMeta:
    """The JSON metadata of a checkpoint (see the module docstring)."""

    config: SGDiTConfig
    recipe: TrainRecipe
    audio_encoder: EncoderSpec
    text_encoder: EncoderSpec
    dataset_manifest_sha256: str
    norm_stats: NormStats
    step: int
    losses: Mapping[str, float] = field(default_factory=dict)
    best_val_loss: float | None = None
    holdout_clip_ids: tuple[str, ...] = ()
    budget: TrainingBudget | None = None  # None: a checkpoint written before budgets were recorded
    format: str = CHECKPOINT_FORMAT
    version: int = CHECKPOINT_VERSION

    def to_json(self) -> str:
        data = {
            "format": self.format, "version": self.version, "config": self.config.to_dict(),
            "recipe": self.recipe.to_dict(), "audio_encoder": asdict(self.audio_encoder),
            "text_encoder": asdict(self.text_encoder), "dataset_manifest_sha256": self.dataset_manifest_sha256,
            "norm_stats": self.norm_stats.to_dict(), "step": self.step, "losses": dict(self.losses),
            "best_val_loss": self.best_val_loss, "holdout_clip_ids": list(self.holdout_clip_ids),
            "budget": None if self.budget is None else asdict(self.budget),
        }
        return json.dumps(data, sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str, source: str = "checkpoint") -> CheckpointMeta:
        try:
            data = json.loads(text)
            if data.get("format") != CHECKPOINT_FORMAT or data.get("version") != CHECKPOINT_VERSION:
                raise CheckpointError(f"format {data.get('format')!r} version {data.get('version')!r}, expected "
                                      f"{CHECKPOINT_FORMAT!r} version {CHECKPOINT_VERSION}")
            return cls(
                config=SGDiTConfig.from_dict(data["config"]), recipe=TrainRecipe.from_dict(data["recipe"]),
                audio_encoder=EncoderSpec(**data["audio_encoder"]), text_encoder=EncoderSpec(**data["text_encoder"]),
                dataset_manifest_sha256=str(data["dataset_manifest_sha256"]),
                norm_stats=NormStats.from_dict(data["norm_stats"], f"{source}: norm_stats"), step=int(data["step"]),
                losses={k: float(v) for k, v in data["losses"].items()}, best_val_loss=data["best_val_loss"],
                holdout_clip_ids=tuple(data.get("holdout_clip_ids", ())),
                budget=None if data.get("budget") is None else TrainingBudget(**data["budget"]),
            )
        except (json.JSONDecodeError, KeyError, TypeError, AttributeError, ValueError) as error:
            raise CheckpointError(f"{source}: malformed SGDiT checkpoint metadata ({error}); was it written by "
                                  "benchmark.baselines.sgdit.train?") from error


def _tensors(prefix: str, state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {prefix + name: value.detach().to("cpu").clone().contiguous() for name, value in state.items()}


def save_checkpoint(path: str | os.PathLike[str], meta: CheckpointMeta, ema: Mapping[str, torch.Tensor],
                    model: Mapping[str, torch.Tensor] | None = None) -> Path:
    """Write ``path`` (safetensors, atomically) with the EMA weights, optionally the raw weights, and ``meta``."""
    tensors = _tensors(EMA_PREFIX, ema)
    if model is not None:
        tensors.update(_tensors(MODEL_PREFIX, model))
    path = Path(path)
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp), metadata={METADATA_KEY: meta.to_json()})
    return path


def read_meta(path: str | os.PathLike[str]) -> CheckpointMeta:
    """The metadata of a checkpoint file, without reading its tensors.

    Raises:
        FileNotFoundError: no such file.
        ValueError: not a safetensors file or not an SGDiT checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such SGDiT checkpoint (expected a .safetensors file written by "
                              "'beat2g1 sgdit train', e.g. OUT/best.safetensors)")
    try:
        with safe_open(str(path), framework="pt") as handle:
            metadata = handle.metadata() or {}
    except (SafetensorError, OSError) as error:
        raise CheckpointError(f"{path}: not a safetensors file ({error})") from error
    if METADATA_KEY not in metadata:
        raise CheckpointError(f"{path}: safetensors file without {METADATA_KEY!r} metadata; not an SGDiT checkpoint")
    return CheckpointMeta.from_json(metadata[METADATA_KEY], str(path))


def read_weights(path: str | os.PathLike[str], which: str = "ema") -> dict[str, torch.Tensor]:
    """The ``"ema"`` or ``"model"`` state dict stored in a checkpoint.

    Raises:
        KeyError: the checkpoint has no such weights (only ``last`` checkpoints keep the raw ``model`` weights).
    """
    prefix = {"ema": EMA_PREFIX, "model": MODEL_PREFIX}[which]
    tensors = load_file(str(path))
    state = {name[len(prefix):]: value for name, value in tensors.items() if name.startswith(prefix)}
    if not state:
        raise CheckpointError(f"{path}: no {which!r} weights in this checkpoint")
    return state


def load_model(path: str | os.PathLike[str], which: str = "ema",
               device: str | torch.device = "cpu") -> tuple[SGDiT, CheckpointMeta]:
    """The model of a checkpoint with its ``which`` weights (EMA by default), in eval mode, and its metadata.

    ``path`` may be a training output folder: its ``best.safetensors`` (or else ``last.safetensors``) is used.
    """
    path = resolve_checkpoint(path)
    meta = read_meta(path)
    model = SGDiT(meta.config)
    missing, unexpected = model.load_state_dict(read_weights(path, which), strict=False)
    if missing or unexpected:
        raise CheckpointError(f"{path}: weights do not fit the stored config (missing {missing[:5]}, unexpected "
                              f"{unexpected[:5]})")
    return model.to(device).eval(), meta


def resolve_checkpoint(path: str | os.PathLike[str]) -> Path:
    """A checkpoint file, or the ``best`` (else ``last``) checkpoint of a training output folder."""
    path = Path(path)
    if path.is_dir():
        for name in ("best.safetensors", "last.safetensors"):
            if (path / name).is_file():
                return path / name
        raise CheckpointError(f"{path}: folder has neither best.safetensors nor last.safetensors; train first")
    return path


def state_path(checkpoint: str | os.PathLike[str]) -> Path:
    """Where the training state beside ``checkpoint`` lives: ``<stem>.state.pt``."""
    checkpoint = Path(checkpoint)
    return checkpoint.with_name(checkpoint.stem + ".state.pt")


def save_state(path: str | os.PathLike[str], state: Mapping[str, Any]) -> Path:
    """Write a training-state dict (tensors, numbers, strings, lists, dicts) with ``torch.save``, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        torch.save(dict(state), str(tmp))
    return path


def load_state(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a training state written by :func:`save_state` with ``torch.load(weights_only=True)``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: training state missing; cannot resume (start without --resume)")
    return torch.load(str(path), map_location="cpu", weights_only=True)


__all__ = [
    "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "CheckpointMeta", "EncoderSpec", "TrainingBudget", "load_model",
    "load_state", "read_meta", "read_weights", "resolve_checkpoint", "save_checkpoint", "save_state", "state_path",
]
