"""``beat2g1 download``: BEAT2 from the Hugging Face hub, only what a build reads, checked
(:mod:`beat2g1.beat2.download`), and the ``beat2g1 build`` command that follows."""

from __future__ import annotations

import argparse

from beat2g1.beat2.download import HUB_REPO, LANGUAGES, PARTS, RECORD_NAME
from beat2g1.command import Command


def _names(text: str) -> tuple[str, ...]:
    return tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="folder to download into (run again to resume)")
    parser.add_argument("--languages", type=_names, default=("english",), metavar="L,L",
                        help=f"of {', '.join(LANGUAGES)} (default english)")
    parser.add_argument("--parts", type=_names, default=tuple(PARTS), metavar="P,P",
                        help="of " + ", ".join(f"{p} ({folder})" for p, (folder, _) in PARTS.items())
                             + " (default all three: what a build reads)")
    parser.add_argument("--revision", default="main", help="branch, tag or commit of the hub dataset (default main)")
    parser.add_argument("--repo", default=HUB_REPO, help=f"the hub dataset (default {HUB_REPO})")


def _run(args: argparse.Namespace) -> int:
    from beat2g1.beat2.download import DownloadConfig, download

    config = DownloadConfig(repo=args.repo, languages=args.languages, parts=args.parts, revision=args.revision)
    report = download(args.out, config)
    print(f"{args.repo} at {args.revision} = commit {report.commit}: {report.expected_files} files, "
          f"{report.expected_bytes / 1e9:.2f} GB listed for {', '.join(report.patterns)}")
    for check in report.checks:
        folders = ", ".join(f"{f.folder} {f.files} files ({f.bytes / 1e9:.2f} GB)" for f in check.folders)
        print(f"{check.language}: {folders}; {check.paired} takes with every part; split table "
              f"{'present' if check.split_table else 'MISSING'}")
        for folder in check.folders:
            if folder.wrong_size:
                print(f"  {folder.folder}: {len(folder.wrong_size)} file(s) of the wrong size (interrupted? run the "
                      f"same command again): {', '.join(folder.wrong_size[:5])}")
        for folder, stems in check.unpaired.items():
            print(f"  {folder}: {len(stems)} stem(s) without all parts, not built: {', '.join(stems[:5])}"
                  f"{' ...' if len(stems) > 5 else ''}")
    print(f"recorded in {report.out / RECORD_NAME}")
    if report.ok and set(config.parts) == set(PARTS):
        for check in report.checks:
            print(f"next: beat2g1 build --beat2 {check.root} --body-model PATH/TO/SMPLX_NEUTRAL_2020.npz "
                  f"--out {check.language}-dataset")
    return 0 if report.ok else 1


COMMAND = Command(
    name="download", help="download BEAT2 from the Hugging Face hub (only what a build reads) and check it",
    description="Fetch the BEAT2 folders a build reads (motion smplxflame_30, audio wave16k, text textgrid and "
                "train_test_split.csv of each language) from the Hugging Face hub with huggingface_hub, at one "
                f"resolved commit recorded in OUT/{RECORD_NAME}; running it again resumes. Then count the files per "
                "folder, pair the stems, compare sizes with the hub's listing and print the beat2g1 build command "
                "that follows. Exit 1 when something is missing.",
    arguments=_arguments, run=_run)
