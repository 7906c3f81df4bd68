"""``beat2g1 fgd-train``: train the FGD encoder on a dataset's training split and write its file."""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from beat2g1.command import Command
from beat2g1.errors import ConfigurationError
from benchmark.fgd import ENCODER_FILE


def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``--dataset DIR [--out PATH] [--epochs N] [--split NAME] [--quiet]``."""
    parser.add_argument("--dataset", required=True, metavar="DIR", help="dataset folder (with manifest.json)")
    parser.add_argument("--out", default=None, metavar="PATH", help=f"encoder file (default: DIR/{ENCODER_FILE})")
    parser.add_argument("--epochs", type=int, default=None, metavar="N", help="training epochs (default: recipe)")
    parser.add_argument("--split", default="train", help="split to train on (default: %(default)s)")
    parser.add_argument("--quiet", action="store_true", help="no per-epoch progress")
    return parser


def default_recipe():
    """The recipe ``fgd-train`` starts from (:class:`benchmark.fgd.TrainingRecipe` defaults)."""
    from benchmark.fgd.encoder import TrainingRecipe

    return TrainingRecipe()


def run(args: argparse.Namespace) -> int:
    """Train from parsed arguments; print path, sha256, losses and seconds (a bad input raises a
    :class:`~beat2g1.errors.Beat2g1Error`: exit 2)."""
    from benchmark.fgd.encoder import train_encoder

    recipe = default_recipe()
    if args.epochs is not None:
        if args.epochs < 1:
            raise ConfigurationError(f"--epochs must be >= 1, got {args.epochs}")
        recipe = replace(recipe, epochs=args.epochs)
    out = Path(args.out) if args.out else Path(args.dataset) / ENCODER_FILE
    started = time.perf_counter()
    encoder = train_encoder(args.dataset, out, recipe=recipe, split=args.split, progress=not args.quiet)
    seconds = time.perf_counter() - started
    initial, final = encoder.losses["initial"], encoder.losses["final"]
    print(f"wrote {encoder.path} (sidecar {encoder.path.with_suffix('.json')})")
    print(f"sha256 {encoder.sha256}")
    print(f"loss {initial['loss']:.4f} -> {final['loss']:.4f} (reconstruction L1 {final['reconstruction_l1']:.4f}, "
          f"frame-difference L1 {final['difference_l1']:.4f}) on {encoder.losses['windows']} windows")
    print(f"{seconds:.1f} s")
    return 0


FGD_TRAIN = Command(name="fgd-train", help="train the FGD encoder on a dataset's training split (safetensors + sha256)",
                    description=__doc__.splitlines()[0], arguments=configure_parser, run=run)
