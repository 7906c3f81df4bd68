"""Command line of the SGDiT baseline: ``train`` and ``predict`` subcommands (wired in as ``beat2g1 sgdit``).

``configure_parser(parser)`` adds the subcommands to an :class:`argparse.ArgumentParser`; ``run(args)`` executes
the parsed arguments and returns the exit status.  Runnable alone: ``python -m benchmark.baselines.sgdit.cli``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from beat2g1.command import Command, run_command_line
from benchmark.baselines.sgdit.config import MODEL_PRESETS, RECIPE_PRESETS


def configure_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``train`` and ``predict`` subcommands to ``parser`` (returns it)."""
    commands = parser.add_subparsers(dest="sgdit_command", metavar="{train,predict}")
    commands.required = True
    train = commands.add_parser("train", help="train SGDiT with rectified flow matching on the train split",
                                description="Train SGDiT on the train split of a beat2g1 dataset (every 10th "
                                "training clip is held out for checkpoint selection). Writes OUT/last.safetensors, "
                                "OUT/last.state.pt, OUT/best.safetensors, OUT/history.jsonl and OUT/feature_cache.")
    train.add_argument("--dataset", required=True, type=Path, help="dataset folder (manifest.json + shards)")
    train.add_argument("--out", required=True, type=Path, help="output folder for checkpoints and logs")
    train.add_argument("--preset", default="demo", choices=sorted(MODEL_PRESETS), help="model size (default demo)")
    train.add_argument("--recipe", default=None, choices=sorted(RECIPE_PRESETS),
                       help="training recipe (default: the one named like --preset)")
    train.add_argument("--steps", type=int, default=None, help="optimizer steps (default: the recipe's)")
    train.add_argument("--batch-size", type=int, default=None, help="clips per step (default: the recipe's)")
    train.add_argument("--minutes", type=float, default=None,
                       help="stop after this many minutes of training (checkpointed; --resume continues)")
    train.add_argument("--time-box", type=float, default=None, metavar="MINUTES",
                       help="fit the step count to this many minutes of training, so the schedule ends in them "
                            "(timed on a few steps first; the fitted count is recorded in the checkpoint)")
    modality = train.add_mutually_exclusive_group()
    modality.add_argument("--audio-only", action="store_true", help="no transcript tokens (ablation)")
    modality.add_argument("--text-only", action="store_true", help="acoustic features zeroed (ablation)")
    train.add_argument("--audio-encoder", default="offline", choices=("offline", "wav2vec2"))
    train.add_argument("--audio-encoder-path", default=None, help="local wav2vec 2.0 folder (for wav2vec2)")
    train.add_argument("--text-encoder", default="minilm", choices=("minilm", "qwen", "hf"))
    train.add_argument("--text-encoder-path", default=None, help="local Hugging Face model folder (qwen / hf)")
    train.add_argument("--cache", type=Path, default=None, help="feature cache folder (default OUT/feature_cache)")
    train.add_argument("--device", default="cpu", help="torch device (cpu, cuda)")
    train.add_argument("--resume", action="store_true", help="continue from OUT/last.safetensors")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(command_name="sgdit train")

    predict = commands.add_parser("predict", help="sample SGDiT into a frames39 benchmark submission",
                                  description="Generate motions for every clip of a split with K Euler steps and "
                                  "write a submission folder that 'beat2g1 score' reads.")
    predict.add_argument("--checkpoint", required=True, type=Path,
                         help="a .safetensors checkpoint or a training output folder (uses best, else last)")
    predict.add_argument("--dataset", required=True, type=Path, help="dataset folder")
    predict.add_argument("--split", default="val", help="split to generate for (default val)")
    predict.add_argument("--samples", type=int, default=20, help="samples per clip (default 20)")
    predict.add_argument("--steps", type=int, default=8, help="Euler steps (default 8)")
    predict.add_argument("--cfg-scale", type=float, default=1.0, help="classifier-free guidance scale (default 1)")
    predict.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    predict.add_argument("--smooth-sigma", type=float, default=0.0, metavar="FRAMES",
                         help="Gaussian low-pass of the output along time, standard deviation in frames (default 0: "
                              "none, the paper's sampler output; named in the submission when used)")
    predict.add_argument("--out", required=True, type=Path, help="submission folder to write")
    predict.add_argument("--batch-size", type=int, default=20, help="samples of one clip generated together")
    predict.add_argument("--audio-encoder-path", default=None, help="override the stored wav2vec 2.0 folder")
    predict.add_argument("--text-encoder-path", default=None, help="override the stored text model folder")
    predict.add_argument("--cache", type=Path, default=None, help="feature cache folder (default: none)")
    predict.add_argument("--device", default="cpu", help="torch device (cpu, cuda)")
    predict.add_argument("--workers", type=int, default=1,
                         help="processes sampling clips at once, one torch thread each (default 1: this process)")
    predict.add_argument("--quiet", action="store_true", help="no progress bar")
    predict.set_defaults(command_name="sgdit predict")
    return parser


def run(args: argparse.Namespace) -> int:
    """Execute parsed ``train`` / ``predict`` arguments; returns the exit status (a bad input raises a
    :class:`~beat2g1.errors.Beat2g1Error`, which the command line prints with exit 2)."""
    return {"train": _train, "predict": _predict}[args.sgdit_command](args)


def _train(args: argparse.Namespace) -> int:
    from benchmark.baselines.sgdit.config import model_preset, recipe_preset
    from benchmark.baselines.sgdit.train import make_encoders, train

    modality = "audio" if args.audio_only else "text" if args.text_only else "audio_text"
    config = model_preset(args.preset, modality=modality)
    recipe = recipe_preset(args.recipe or args.preset)
    overrides = {k: v for k, v in (("steps", args.steps), ("batch_size", args.batch_size)) if v is not None}
    recipe = dataclasses.replace(recipe, **overrides)
    encoders = make_encoders(args.audio_encoder, args.audio_encoder_path, args.text_encoder, args.text_encoder_path)
    result = train(args.dataset, args.out, config, recipe, encoders=encoders,
                   cache_dir=args.cache or args.out / "feature_cache", resume=args.resume, progress=not args.quiet,
                   device=args.device, time_limit_s=None if args.minutes is None else 60.0 * args.minutes,
                   time_box_s=None if args.time_box is None else 60.0 * args.time_box, log=print)
    best = f"{result.best} (EMA val loss {result.best_val_loss:.4f})" if result.best else "none (no validation)"
    print(f"trained to step {result.step} in {result.seconds:.0f} s; last {result.last}; best {best}")
    return 0


def _predict(args: argparse.Namespace) -> int:
    from benchmark.baselines.sgdit.predict import predict

    folder = predict(args.checkpoint, args.dataset, split=args.split, samples=args.samples, out=args.out,
                     steps=args.steps, cfg_scale=args.cfg_scale, seed=args.seed, smooth_sigma=args.smooth_sigma,
                     batch_size=args.batch_size,
                     audio_encoder_path=args.audio_encoder_path, text_encoder_path=args.text_encoder_path,
                     cache_dir=args.cache, device=args.device, workers=args.workers, progress=not args.quiet)
    print(f"wrote {folder} ({args.samples} samples per clip of split {args.split}); score it with "
          f"'beat2g1 score {folder}'")
    return 0


SGDIT = Command(name="sgdit", help="the reference SGDiT baseline: train, predict into a submission",
                description="Train the paper's SGDiT with rectified flow matching on a dataset's train split, and "
                            "sample it into a benchmark submission.",
                arguments=configure_parser, run=run)


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmark.baselines.sgdit.cli train|predict ...``."""
    parser = configure_parser(argparse.ArgumentParser(prog="python -m benchmark.baselines.sgdit.cli",
                                                      description=SGDIT.description))
    parser.set_defaults(run=run)
    return run_command_line(parser, argv)


if __name__ == "__main__":
    sys.exit(main())
