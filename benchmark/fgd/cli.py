"""``beat2g1 fgd-train``: train the FGD encoder on a dataset's training split and write its file."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

from benchmark.fgd import ENCODER_FILE


def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``--dataset DIR [--out PATH] [--epochs N] [--split NAME] [--quiet]`` and set ``run`` as the handler."""
    parser.description = __doc__.splitlines()[0]
    parser.add_argument("--dataset", required=True, metavar="DIR", help="dataset folder (with manifest.json)")
    parser.add_argument("--out", default=None, metavar="PATH", help=f"encoder file (default: DIR/{ENCODER_FILE})")
    parser.add_argument("--epochs", type=int, default=None, metavar="N", help="training epochs (default: recipe)")
    parser.add_argument("--split", default="train", help="split to train on (default: %(default)s)")
    parser.add_argument("--quiet", action="store_true", help="no per-epoch progress")
    parser.set_defaults(run=run)
    return parser


def default_recipe():
    """The recipe ``fgd-train`` starts from (:class:`benchmark.fgd.TrainingRecipe` defaults)."""
    from benchmark.fgd.encoder import TrainingRecipe

    return TrainingRecipe()


def run(args: argparse.Namespace) -> int:
    """Train from parsed arguments; print path, sha256, losses and seconds; 0 on success, 2 on a bad input."""
    from benchmark.fgd.encoder import train_encoder

    recipe = default_recipe()
    if args.epochs is not None:
        if args.epochs < 1:
            print(f"fgd-train: --epochs must be >= 1, got {args.epochs}", file=sys.stderr)
            return 2
        recipe = replace(recipe, epochs=args.epochs)
    out = Path(args.out) if args.out else Path(args.dataset) / ENCODER_FILE
    started = time.perf_counter()
    try:
        encoder = train_encoder(args.dataset, out, recipe=recipe, split=args.split, progress=not args.quiet)
    except (FileNotFoundError, ValueError) as error:
        print(f"fgd-train: {error}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - started
    initial, final = encoder.losses["initial"], encoder.losses["final"]
    print(f"wrote {encoder.path} (sidecar {encoder.path.with_suffix('.json')})")
    print(f"sha256 {encoder.sha256}")
    print(f"loss {initial['loss']:.4f} -> {final['loss']:.4f} (reconstruction L1 {final['reconstruction_l1']:.4f}, "
          f"frame-difference L1 {final['difference_l1']:.4f}) on {encoder.losses['windows']} windows")
    print(f"{seconds:.1f} s")
    return 0
