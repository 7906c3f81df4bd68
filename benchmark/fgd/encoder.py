"""Training, saving and loading the FGD encoder; feature extraction for the Fréchet Gesture Distance.

File format (``format_version`` 1): one safetensors file holding the model weights (``model.*``), the
normalisation statistics ``norm.mean`` / ``norm.std`` (``(30, 6)`` float32, per node and channel, in the node
features' units), the skeleton ``skeleton.parents`` / ``skeleton.groups`` (``(30,)`` int64), and exactly one
metadata entry, ``"beat2g1.fgd"``: a JSON object (sorted keys) with ``format``, ``format_version``,
``config`` (:class:`EncoderConfig`), ``recipe`` (:class:`TrainingRecipe`), ``trained_on`` (dataset manifest
sha256 and split) and ``losses``.  One entry only because safetensors writes several metadata entries in a
random order, which would break byte-reproducibility.  A JSON sidecar (``.json`` beside the file) repeats the
metadata with the file's sha256.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Collection, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from beat2g1.atomic import atomic_path
from beat2g1.dataset import manifest_sha256, open_dataset
from beat2g1.errors import ConfigurationError, InputFileError
from beat2g1.hashing import file_sha256
from beat2g1.motion import RobotMotion
from beat2g1.progress import Progress
from beat2g1.robot import G1, load_g1
from benchmark.config_io import dataclass_from_dict
from benchmark.fgd.features import NODE_CHANNELS, node_features, num_windows, windows
from benchmark.fgd.model import SkeletonAutoencoder

FORMAT_NAME = "beat2g1-fgd-encoder"
FORMAT_VERSION = 1
METADATA_KEY = "beat2g1.fgd"
RETRAIN_HINT = "retrain with beat2g1 fgd-train --dataset DIR"

#: Pooling groups (skeleton pooling): trunk (pelvis, waist, torso), left leg, right leg, left arm, right arm.
GROUP_NAMES: tuple[str, ...] = ("trunk", "left_leg", "right_leg", "left_arm", "right_arm")
_LEG_PARTS = ("hip", "knee", "ankle")
_ARM_PARTS = ("shoulder", "elbow", "wrist")


@dataclass(frozen=True)
class EncoderConfig:
    """What defines the feature space (two encoders with different configs give incomparable FGDs).

    Attributes:
        version: config version.
        window_frames: frames per window ``W`` (a multiple of ``2 ** len(channels)``); 32 frames = 1.07 s at 30 fps.
        hop_frames: window start spacing when extracting features (one FGD sample per window).
        latent_dim: feature size per window.
        channels: channels per node after each stride-2 skeleton convolution (32 -> 16 -> 8 -> 4 frames).
        max_distance: skeleton-conv neighbourhood radius in tree edges.
        std_floor: lower bound of the normalisation std (m, m/s or unit-vector units).
        fps: frame rate the windows are defined at; motion at another rate is refused.
    """

    version: int = 1
    window_frames: int = 32
    hop_frames: int = 16
    latent_dim: int = 64
    channels: tuple[int, ...] = (8, 16, 16)
    max_distance: int = 2
    std_floor: float = 0.01
    fps: float = 30.0

    @classmethod
    def from_dict(cls, data: dict) -> EncoderConfig:
        return dataclass_from_dict(cls, data)


@dataclass(frozen=True)
class TrainingRecipe:
    """How the encoder is trained: AdamW on ``L1(x_hat - x) + difference_weight * L1(diff_t x_hat - diff_t x)``.

    Attributes:
        epochs: passes over the training windows.
        batch_size: windows per step.
        max_windows: the most training windows (None: all).  A split with more windows on the ``hop_frames``
            grid trains on this many drawn uniformly without replacement (seeded by ``seed``), so memory
            (``max_windows`` x 23 KB) and time (``epochs * ceil(max_windows / batch_size)`` optimizer steps: 1,536
            at the defaults) stay the same whatever the dataset's size; a split with fewer trains on all of them,
            as before the bound.  8,192 windows cover 262,144 frames (2.4 hours of motion).
        lr, weight_decay, betas: AdamW settings.
        hop_frames: window spacing of the training windows (overlapping, for more data).
        seed: seeds torch (initialisation) and the numpy generator that shuffles.
        difference_weight: weight of the frame-difference (velocity) L1 term.
        torch_threads: intra-op threads during training (results are reproducible for a fixed count).
        loss: name of the loss, for the record.
    """

    epochs: int = 12
    batch_size: int = 64
    max_windows: int | None = 8192
    lr: float = 2e-3
    weight_decay: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    hop_frames: int = 4
    seed: int = 0
    difference_weight: float = 1.0
    torch_threads: int = 2
    loss: str = "l1_reconstruction+l1_frame_difference"

    @classmethod
    def from_dict(cls, data: dict) -> TrainingRecipe:
        return dataclass_from_dict(cls, data)


def pooling_groups(robot: G1) -> np.ndarray:
    """``(30,)`` index into :data:`GROUP_NAMES` of each body, from its name (``left_knee_link`` -> left leg)."""
    groups = np.empty(robot.num_bodies, dtype=np.int64)
    for index, name in enumerate(robot.body_names):
        side = "left" if name.startswith("left_") else "right" if name.startswith("right_") else None
        if side is None:
            groups[index] = GROUP_NAMES.index("trunk")
        elif any(part in name for part in _LEG_PARTS):
            groups[index] = GROUP_NAMES.index(f"{side}_leg")
        elif any(part in name for part in _ARM_PARTS):
            groups[index] = GROUP_NAMES.index(f"{side}_arm")
        else:
            raise ValueError(f"pooling_groups: cannot place body {name!r} in a limb group")
    return groups


def _build_model(parents: np.ndarray, groups: np.ndarray, config: EncoderConfig) -> SkeletonAutoencoder:
    return SkeletonAutoencoder(parents, groups, window=config.window_frames, node_channels=NODE_CHANNELS,
                               channels=config.channels, latent_dim=config.latent_dim,
                               max_distance=config.max_distance)


class EncoderFileError(InputFileError):
    """An FGD encoder file that cannot be used (missing, not an encoder file, another format version, or trained for
    another robot)."""


def _bad_file(path: Path, why: str) -> EncoderFileError:
    return EncoderFileError(f"{path}: {why}; {RETRAIN_HINT}")


@dataclass(frozen=True, eq=False)
class FGDEncoder:
    """A trained FGD encoder as read from its file (:func:`load_encoder`).

    Attributes:
        path: the safetensors file.
        sha256: hex sha256 of the file's bytes.
        config, recipe: the feature space and the training recipe.
        trained_on: ``{"manifest_sha256": ..., "split": ...}`` of the training data.
        losses: training losses (``initial``/``final`` on all training windows, ``epochs`` per-epoch means).
        mean, std: ``(30, 6)`` float32 normalisation of node features.
        parents, groups: ``(30,)`` skeleton the model was built for.
        model: the autoencoder, in ``eval()`` mode.
    """

    path: Path
    sha256: str
    config: EncoderConfig
    recipe: TrainingRecipe
    trained_on: dict
    losses: dict
    mean: np.ndarray
    std: np.ndarray
    parents: np.ndarray
    groups: np.ndarray
    model: SkeletonAutoencoder = field(repr=False)

    def record(self) -> dict:
        """JSON-able identity of the feature space, for result files.

        ``{"sha256", "version", "window_frames", "hop_frames", "latent_dim", "trained_on", "recipe"}``,
        ``version`` being :attr:`EncoderConfig.version`.
        """
        return {"sha256": self.sha256, "version": self.config.version,
                "window_frames": self.config.window_frames, "hop_frames": self.config.hop_frames,
                "latent_dim": self.config.latent_dim, "trained_on": dict(self.trained_on),
                "recipe": json.loads(json.dumps(asdict(self.recipe)))}

    def features(self, motions: Sequence[RobotMotion], robot: G1 | None = None, batch_size: int = 256,
                 positions: Sequence[np.ndarray] | None = None) -> np.ndarray:
        """``(N, latent_dim)`` float64 latents of every window of every motion, in input order.

        Windows are ``config.window_frames`` long every ``config.hop_frames`` frames (``floor((T - W)/hop) + 1``
        per motion, 0 for a shorter one) of :func:`~benchmark.fgd.features.node_features`.  ``positions``: the
        motions' fixed-base body positions, when the caller already has them.

        ``batch_size`` windows go through the model per pass (see ``_encode``: the result of a window does not
        depend on the other windows; different ``batch_size`` values agree to float32 round-off, ~1e-7 relative).

        Raises:
            ValueError: a motion's fps is not ``config.fps``, or ``robot`` is not the skeleton of the file.
        """
        stream = self.stream(robot, batch_size)
        for number, motion in enumerate(motions):
            stream.add(motion, None if positions is None else positions[number], name=f"motions[{number}]")
        return stream.finish()

    def features_from_nodes(self, node_features_list: Sequence[np.ndarray], batch_size: int = 256) -> np.ndarray:
        """Like :meth:`features`, from precomputed ``(T, 30, 6)`` node features (at ``config.fps``)."""
        stream = FeatureStream(self, None, batch_size)
        for number, nodes in enumerate(node_features_list):
            stream.add_nodes(nodes, name=f"node_features_list[{number}]")
        return stream.finish()

    def stream(self, robot: G1 | None = None, batch_size: int = 256) -> FeatureStream:
        """A :class:`FeatureStream`: the latents of :meth:`features` from motions given one at a time."""
        robot = robot or load_g1()
        if not np.array_equal(np.asarray(robot.body_parents), self.parents):
            raise EncoderFileError(f"{self.path}: the encoder was trained for another body tree than this robot's; "
                                   f"{RETRAIN_HINT}")
        return FeatureStream(self, robot, batch_size)


class FeatureStream:
    """The latents of :meth:`FGDEncoder.features` over motions handed over one at a time (:meth:`add`), bit for bit:
    their normalised windows queue up and go through the model in passes of exactly ``batch_size`` windows at the
    same places as in one call over all of them (``_encode``), so a scorer holds one pass of windows and the
    latents, not every motion.  :attr:`windows` counts each motion's windows."""

    def __init__(self, encoder: FGDEncoder, robot: G1 | None, batch_size: int = 256) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size: expected >= 1 windows per pass, got {batch_size}")
        self.encoder, self.robot, self.batch_size = encoder, robot, batch_size
        self.windows: list[int] = []
        self._pending: list[np.ndarray] = []
        self._latents: list[np.ndarray] = []

    def add(self, motion: RobotMotion, positions: np.ndarray | None = None, name: str = "motion") -> None:
        """Queue ``motion``'s windows (``positions``: its fixed-base body positions, if known)."""
        if motion.fps != self.encoder.config.fps:
            raise ValueError(f"{name}: {motion.fps} fps, the encoder windows are defined at "
                             f"{self.encoder.config.fps} fps; resample the motion first")
        self.add_nodes(node_features(motion, self.robot, positions), name)

    def add_nodes(self, nodes: np.ndarray, name: str = "node features") -> None:
        """Queue the windows of ``(T, 30, 6)`` node features (at the encoder's fps)."""
        encoder, config = self.encoder, self.encoder.config
        part = windows(np.asarray(nodes, dtype=np.float32), config.window_frames, config.hop_frames)
        shape = (config.window_frames, *encoder.mean.shape)
        if part.shape[1:] != shape:
            raise ValueError(f"{name}: expected (T, {shape[1]}, {shape[2]}) node features, got windows of shape "
                             f"{part.shape[1:]}")
        self.windows.append(part.shape[0])
        self._pending.append(((part - encoder.mean) / encoder.std).astype(np.float32))
        self._encode(final=False)

    def _encode(self, final: bool) -> None:
        queued = sum(p.shape[0] for p in self._pending)
        ready = queued if final else queued - queued % self.batch_size
        if ready == 0:
            return
        data = np.concatenate(self._pending)
        self._latents.append(_encode(self.encoder.model, data[:ready], self.batch_size))
        self._pending = [data[ready:]] if ready < queued else []

    def finish(self) -> np.ndarray:
        """``(N, latent_dim)`` float64 latents of every window queued, in order."""
        self._encode(final=True)
        if not self._latents:
            return np.empty((0, self.encoder.config.latent_dim), dtype=np.float64)
        return np.concatenate(self._latents).astype(np.float64)


def _encode(model: SkeletonAutoencoder, data: np.ndarray, batch_size: int) -> np.ndarray:
    """Latents of ``data (N, W, J, C)`` in passes of exactly ``batch_size`` windows (the last one zero-padded).

    Every pass has the same shape, so the kernels chosen are the same and a window's latent does not depend on
    which other windows it is extracted with (bit-identical); other batch sizes agree to float32 round-off.
    """
    if batch_size < 1:
        raise ValueError(f"batch_size: expected >= 1 windows per pass, got {batch_size}")
    model.eval()
    out = np.empty((data.shape[0], model.to_latent.out_features), dtype=np.float32)
    with torch.inference_mode():
        for start in range(0, data.shape[0], batch_size):
            chunk = data[start:start + batch_size]
            count = chunk.shape[0]
            if count < batch_size:
                chunk = np.concatenate([chunk, np.zeros((batch_size - count, *chunk.shape[1:]), chunk.dtype)])
            out[start:start + count] = model.encode(torch.from_numpy(chunk)).numpy()[:count]
    return out


def _loss(model: SkeletonAutoencoder, batch: torch.Tensor, difference_weight: float) -> tuple[torch.Tensor, ...]:
    recon = model(batch)
    reconstruction = (recon - batch).abs().mean()
    difference = (torch.diff(recon, dim=1) - torch.diff(batch, dim=1)).abs().mean()
    return reconstruction + difference_weight * difference, reconstruction, difference


def _evaluate(model: SkeletonAutoencoder, data: torch.Tensor, recipe: TrainingRecipe) -> dict:
    model.eval()
    sums = np.zeros(3)
    with torch.inference_mode():
        for start in range(0, data.shape[0], 512):
            batch = data[start:start + 512]
            sums += np.array([float(v) for v in _loss(model, batch, recipe.difference_weight)]) * batch.shape[0]
    total, reconstruction, difference = sums / data.shape[0]
    return {"loss": total, "reconstruction_l1": reconstruction, "difference_l1": difference}


def training_windows(dataset_dir: str | os.PathLike[str], split: str, window: int, hop: int, robot: G1, *,
                     max_windows: int | None = None, seed: int = 0,
                     clip_ids: Collection[str] | None = None) -> tuple[np.ndarray, int]:
    """``(windows, available)``: ``(N, window, 30, 6)`` float32 node-feature windows of the clips of ``split``
    (only those of ``clip_ids`` when given), every ``hop`` frames, in clip-id and time order, and how many the
    clips have.

    With more than ``max_windows`` available, ``N = max_windows`` of them are drawn uniformly without replacement
    (``numpy.random.default_rng([seed, 1])``), chosen from the clips' lengths before any motion is read, and only
    the clips holding a drawn window are read: memory is ``N`` windows whatever the split's size.
    """
    dataset = open_dataset(dataset_dir).split(split)
    ids, frames = dataset.clip_ids, dataset.num_frames
    if clip_ids is not None:
        wanted = set(clip_ids)
        unknown = sorted(wanted - set(ids))
        if unknown:
            raise ConfigurationError(f"{dataset_dir}: {len(unknown)} clip id(s) not in split {split!r}, e.g. "
                                     f"{unknown[0]!r}; list clips of that split")
        keep = [number for number, clip_id in enumerate(ids) if clip_id in wanted]
        ids, frames = tuple(ids[n] for n in keep), tuple(frames[n] for n in keep)
    counts = np.array([num_windows(f, window, hop) for f in frames], dtype=np.int64)
    available = int(counts.sum())
    if available == 0:
        raise ConfigurationError(f"{dataset_dir}: split {split!r} has no clip of at least {window} frames to train "
                                 "on; choose another --split")
    if max_windows is not None and max_windows < 1:
        raise ConfigurationError(f"max_windows: expected >= 1 or None, got {max_windows}")
    if max_windows is None or available <= max_windows:
        chosen = np.arange(available)
    else:
        chosen = np.sort(np.random.default_rng([seed, 1]).choice(available, max_windows, replace=False))
    offsets = np.concatenate([[0], np.cumsum(counts)])
    owner = np.searchsorted(offsets, chosen, side="right") - 1   # clip of each chosen window
    out = np.empty((chosen.size, window, robot.num_bodies, NODE_CHANNELS), dtype=np.float32)
    bounds = np.searchsorted(owner, np.arange(len(ids) + 1))     # chosen[bounds[c]:bounds[c+1]] are clip c's
    for number in np.flatnonzero(np.diff(bounds)):
        first, last = bounds[number], bounds[number + 1]
        clip = dataset[ids[number]]
        nodes = node_features(RobotMotion.from_qpos(clip.qpos, clip.fps), robot)
        out[first:last] = windows(nodes, window, hop)[chosen[first:last] - offsets[number]]
    return out, available


def _window_statistics(data: np.ndarray, std_floor: float, chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Per node and channel ``mean`` and ``std`` (floored at ``std_floor``) of ``data (N, W, J, C)`` over its
    ``N * W`` frames, float32 results of float64 sums taken ``chunk`` windows at a time (two passes: the mean,
    then the squared deviations), so no float64 copy of ``data`` is made."""
    frames = data.shape[0] * data.shape[1]
    total = sum(part.sum(axis=(0, 1), dtype=np.float64) for part in _chunks(data, chunk))
    mean = total / frames
    squares = sum(((part - mean) ** 2).sum(axis=(0, 1)) for part in _chunks(data, chunk))
    return mean.astype(np.float32), np.maximum(np.sqrt(squares / frames), std_floor).astype(np.float32)


def _chunks(data: np.ndarray, size: int) -> Iterator[np.ndarray]:
    for start in range(0, data.shape[0], size):
        yield data[start:start + size]


def train_encoder(dataset_dir: str | os.PathLike[str], out_path: str | os.PathLike[str],
                  config: EncoderConfig = EncoderConfig(), recipe: TrainingRecipe = TrainingRecipe(),  # noqa: B008
                  split: str = "train", progress: bool = True,
                  clip_ids: Collection[str] | None = None) -> FGDEncoder:
    """Train the autoencoder on the windows of ``split`` (:func:`training_windows`: at most
    ``recipe.max_windows`` of them; only the clips of ``clip_ids`` when given, recorded in ``trained_on`` as their
    count and the sha256 of their sorted, newline-joined ids) and write ``out_path`` (+ ``.json`` sidecar).

    Normalisation: per node and channel, ``mean`` and ``std`` (floored at ``config.std_floor``) over all frames
    of the training windows (hop ``recipe.hop_frames``).  Training is deterministic for a given dataset, config
    and recipe (seeded torch and numpy, deterministic algorithms, fixed thread count; the global torch settings
    are restored afterwards), so the file is byte-identical across runs.  Returns :func:`load_encoder` of it.
    """
    dataset_dir, out_path = Path(dataset_dir), Path(out_path)
    trained_on_sha256 = manifest_sha256(dataset_dir)
    robot = load_g1()
    data, available = training_windows(dataset_dir, split, config.window_frames, recipe.hop_frames, robot,
                                       max_windows=recipe.max_windows, seed=recipe.seed, clip_ids=clip_ids)
    mean, std = _window_statistics(data, config.std_floor)
    data -= mean
    data /= std   # in place: the windows are the largest array here
    normalised = torch.from_numpy(data)
    parents = np.asarray(robot.body_parents, dtype=np.int64)
    groups = pooling_groups(robot)

    threads, deterministic = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(recipe.torch_threads)
    torch.use_deterministic_algorithms(True)
    try:
        torch.manual_seed(recipe.seed)
        model = _build_model(parents, groups, config)
        optimiser = torch.optim.AdamW(model.parameters(), lr=recipe.lr, betas=recipe.betas,
                                      weight_decay=recipe.weight_decay)
        rng = np.random.default_rng(recipe.seed)
        initial = _evaluate(model, normalised, recipe)
        epoch_losses = []
        with Progress("fgd-train", recipe.epochs, unit="epochs", enabled=progress) as bar:
            for _ in range(recipe.epochs):
                model.train()
                order = torch.from_numpy(rng.permutation(normalised.shape[0]))
                total, count = 0.0, 0
                for start in range(0, order.numel(), recipe.batch_size):
                    batch = normalised[order[start:start + recipe.batch_size]]
                    loss = _loss(model, batch, recipe.difference_weight)[0]
                    optimiser.zero_grad(set_to_none=True)
                    loss.backward()
                    optimiser.step()
                    total += float(loss.detach()) * batch.shape[0]
                    count += batch.shape[0]
                epoch_losses.append(total / count)
                bar.advance(loss=f"{epoch_losses[-1]:.4f}")
        final = _evaluate(model, normalised, recipe)
        state = {f"model.{k}": v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    finally:
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(deterministic)

    losses = {"initial": initial, "final": final, "epochs": epoch_losses, "windows": int(normalised.shape[0]),
              "windows_available": available}
    trained_on = {"manifest_sha256": trained_on_sha256, "split": split}
    if clip_ids is not None:
        listed = sorted(set(clip_ids))
        trained_on["clips"] = {"count": len(listed),
                               "sha256": hashlib.sha256("\n".join(listed).encode()).hexdigest()}
    info = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "config": asdict(config),
            "recipe": asdict(recipe), "trained_on": trained_on, "losses": losses}
    tensors = {**state, "norm.mean": torch.from_numpy(mean), "norm.std": torch.from_numpy(std),
               "skeleton.parents": torch.from_numpy(parents), "skeleton.groups": torch.from_numpy(groups)}
    from safetensors.torch import save_file

    with atomic_path(out_path) as tmp:
        save_file(tensors, str(tmp), metadata={METADATA_KEY: json.dumps(info, sort_keys=True)})
    sidecar = {"sha256": file_sha256(out_path), "file": out_path.name, "config": info["config"],
               "recipe": info["recipe"], "trained_on": trained_on, "losses": losses}
    with atomic_path(out_path.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return load_encoder(out_path)


def _read_metadata(data: bytes) -> dict:
    length = int.from_bytes(data[:8], "little") if len(data) >= 8 else 0
    if length <= 0 or 8 + length > len(data):
        raise ValueError("not a safetensors file (bad header length)")
    header = json.loads(data[8:8 + length])
    metadata = header.get("__metadata__") or {} if isinstance(header, dict) else {}
    if METADATA_KEY not in metadata:
        raise ValueError(f"no {METADATA_KEY!r} metadata entry (not an FGD encoder file)")
    return json.loads(metadata[METADATA_KEY])


def load_encoder(path: str | os.PathLike[str]) -> FGDEncoder:
    """Read an encoder written by :func:`train_encoder`; the model is in ``eval()`` mode.

    Raises:
        ValueError: the file is missing, unreadable, not an FGD encoder, of another format version, or its
            tensors do not fit its config; the message names the file and says to retrain.
    """
    path = Path(path)
    if not path.is_file():
        raise _bad_file(path, "no such FGD encoder file")
    data = path.read_bytes()
    sha256 = hashlib.sha256(data).hexdigest()
    try:
        info = _read_metadata(data)
    except (ValueError, UnicodeDecodeError, TypeError) as error:
        raise _bad_file(path, f"not a readable FGD encoder file ({error})") from error
    if not isinstance(info, dict) or info.get("format") != FORMAT_NAME:
        raise _bad_file(path, f"not an FGD encoder file (format {info.get('format')!r})")
    if info.get("format_version") != FORMAT_VERSION:
        raise _bad_file(path, f"FGD encoder format version {info.get('format_version')!r}, this code reads "
                              f"version {FORMAT_VERSION}")
    from safetensors import SafetensorError
    from safetensors.torch import load

    try:
        config = EncoderConfig.from_dict(info["config"])
        recipe = TrainingRecipe.from_dict(info["recipe"])
        tensors = load(data)
        parents = tensors.pop("skeleton.parents").numpy().astype(np.int64)
        groups = tensors.pop("skeleton.groups").numpy().astype(np.int64)
        mean = tensors.pop("norm.mean").numpy().astype(np.float32)
        std = tensors.pop("norm.std").numpy().astype(np.float32)
        model = _build_model(parents, groups, config)
        model.load_state_dict({k.removeprefix("model."): v for k, v in tensors.items()}, strict=True)
        if mean.shape != (parents.size, NODE_CHANNELS) or std.shape != mean.shape or np.any(std <= 0):
            raise ValueError(f"bad normalisation statistics of shape {mean.shape} / {std.shape}")
    except (KeyError, TypeError, ValueError, RuntimeError, SafetensorError) as error:
        raise _bad_file(path, f"inconsistent FGD encoder file ({type(error).__name__}: {error})") from error
    model.eval()
    for parameter in model.parameters():
        parameter.requires_grad_(False)
    return FGDEncoder(path=path, sha256=sha256, config=config, recipe=recipe, trained_on=dict(info["trained_on"]),
                      losses=info["losses"], mean=mean, std=std, parents=parents, groups=groups, model=model)
