"""``beat2g1 sample``: write the embedded sample corpus (BEAT2 format) and the stand-in body model."""

from __future__ import annotations

import argparse

from beat2g1.command import Command
from beat2g1.errors import ConfigurationError
from beat2g1.sample.corpus import CorpusSize


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default=None, help="folder to write beat_english_v2.0.0/ into")
    parser.add_argument("--body-model", default=None, metavar="PATH",
                        help="where to write the stand-in body model (default: OUT/standin_body_model.npz)")
    parser.add_argument("--speakers", type=int, default=CorpusSize.speakers, metavar="N",
                        help=f"speakers (default {CorpusSize.speakers}; up to 30, the extra ones clean and invented)")
    parser.add_argument("--takes-per-speaker", type=int, default=CorpusSize.takes_per_speaker, metavar="M",
                        help=f"clean or defect takes per speaker (default {CorpusSize.takes_per_speaker}; up to 60); "
                             "a larger corpus holds the smaller one's takes byte for byte")
    parser.add_argument("--hours", type=float, default=None, metavar="H",
                        help="about H hours of takes instead of --speakers and --takes-per-speaker "
                             "(CorpusSize.for_hours: more takes, then more speakers, as needed)")


def _run(args: argparse.Namespace) -> int:
    import json

    from rich.console import Console
    from rich.table import Table

    from beat2g1.sample import write_sample_corpus
    from beat2g1.smplx import write_standin_body_model

    console = Console()
    if args.out is None:
        if args.body_model is None:
            raise ConfigurationError("give --out DIR (corpus and stand-in body model) and/or --body-model PATH")
        console.print(f"wrote stand-in body model (NOT SMPL-X) {write_standin_body_model(args.body_model)}")
        return 0
    if args.hours is not None:
        if (args.speakers, args.takes_per_speaker) != (CorpusSize.speakers, CorpusSize.takes_per_speaker):
            raise ConfigurationError("--hours sets the speakers and takes itself: give it without --speakers and "
                                     "--takes-per-speaker")
        size = CorpusSize.for_hours(args.hours)
    else:
        size = CorpusSize(speakers=args.speakers, takes_per_speaker=args.takes_per_speaker)
    root = write_sample_corpus(args.out, body_model=args.body_model, size=size)
    meta = json.loads((root.parent / "beat2g1_sample.json").read_text())
    table = Table("take", "audio (s)", "frames", "words", "deliberately bad")
    for take in meta["takes"]:
        bad = take.get("defect", {}).get("kind") or take.get("broken", {}).get("what") or ""
        table.add_row(take["id"], f"{take['audio_seconds']:.1f}", str(take["frames"]), str(take["words"]), bad)
    console.print(table)
    console.print(f"wrote the sample corpus {root} and the stand-in body model (NOT SMPL-X) "
                  f"{root.parent / meta['body_model']}")
    return 0


COMMAND = Command(
    name="sample", help="generate the embedded sample corpus (BEAT2 format)",
    description="Write a deterministic, synthetic BEAT2-format tree (speech-like audio, MFA-style TextGrids, SMPL-X "
                "motion, a split CSV, deliberately bad takes and files) and the stand-in body model, which is NOT "
                "SMPL-X.",
    arguments=_arguments, run=_run)
