"""The FGD encoder (``benchmark.fgd``): a skeleton-aware motion autoencoder whose latents feed the FGD.

Representation (:func:`node_features`): one node per G1 body (30, pelvis first), 6 channels per node and frame.
Bodies 1..29: fixed-base position (m; FK with the pelvis at the origin, unrotated) and its velocity (m/s,
``np.gradient`` times fps).  Pelvis: the world up axis in the pelvis frame (roll/pitch) and the base linear
velocity in the heading (yaw-only) frame (m/s).

Windows: ``EncoderConfig.window_frames`` = 32 frames (1.07 s at 30 fps), one every ``hop_frames`` = 16 frames
(``floor((T - 32) / 16) + 1`` per clip, none for a clip under 32 frames); each window is normalised per node and
channel with the training split's mean/std and gives one 64-d feature, i.e. one FGD sample.

Architecture (:class:`SkeletonAutoencoder`, after EMAGE's ``VAESKConv``): skeleton convolutions -- temporal
convolutions, kernel 4 / stride 2, whose weights are masked so that a node sees only nodes within tree distance
2 -- take the window 32 -> 16 -> 8 -> 4 frames (8, 16, 16 channels per node); a skeleton pooling (mean over
trunk, each leg, each arm) and a linear map give the latent.  A mirrored decoder (linear, un-pooling, transposed
skeleton convolutions) reconstructs the window; training minimises L1 reconstruction + L1 of frame differences.

File format: one safetensors file (weights, normalisation statistics, skeleton) with a single JSON metadata entry
(format version, config, recipe, training manifest sha256 and split, losses) plus a ``.json`` sidecar with the
file's sha256; see :mod:`benchmark.fgd.encoder`.  Train with ``beat2g1 fgd-train --dataset DIR``.

Comparability rests on the encoder file, not on the recipe: training is byte-reproducible on one machine but
not across CPUs, so a dataset release names its official encoder's sha256 in ``manifest.json`` and
``beat2g1 score`` warns when it scores with another file (:mod:`benchmark.fgd.official`).
"""

import importlib

#: The encoder's file name inside a dataset folder: where ``fgd-train`` writes it and ``score`` looks for it.
ENCODER_FILE = "fgd_encoder.safetensors"

# Names are imported on first use, so that importing the package (e.g. for the CLI's argument parser) does
# not import torch.
_EXPORTS = {
    "benchmark.fgd.encoder": ("FORMAT_VERSION", "GROUP_NAMES", "EncoderConfig", "FGDEncoder", "TrainingRecipe",
                              "load_encoder", "pooling_groups", "train_encoder", "training_windows"),
    "benchmark.fgd.features": ("NODE_CHANNELS", "node_features", "num_windows", "windows"),
    "benchmark.fgd.model": ("SkeletonAutoencoder", "SkeletonConv", "neighbourhood_mask", "tree_distances"),
    "benchmark.fgd.official": ("OFFICIAL_ENCODER_KEY", "encoder_warning", "name_official_encoder",
                               "official_encoder_sha256"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted([*_MODULE_OF, "ENCODER_FILE"])


def __getattr__(name: str):
    if name not in _MODULE_OF:
        raise AttributeError(f"module 'benchmark.fgd' has no attribute {name!r}")
    return getattr(importlib.import_module(_MODULE_OF[name]), name)


def __dir__() -> list[str]:
    return __all__
