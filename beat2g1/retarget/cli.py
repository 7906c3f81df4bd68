"""``beat2g1 retarget``: segment clips or SMPL-X parameter files to G1 motion with mink IK, and its summary tables
(the contact table is the build's too)."""

from __future__ import annotations

import argparse

import numpy as np

from beat2g1.command import Command

# Preset names are checked against beat2g1.retarget.PRESETS before any work (beat2g1.inputs.check_preset), not
# listed here: the help stays fast.
PRESET_HELP = "retargeter configuration, a name in beat2g1.retarget.PRESETS (default: %(default)s)"


def add_motion_flags(parser: argparse.ArgumentParser) -> None:
    """``--up-axis`` and ``--fps``: how SMPL-X parameter files that do not say are read."""
    parser.add_argument("--up-axis", choices=["y", "z"], default=None,
                        help="up axis of files that do not fix it (smplx-package npz); PHUMA/BEAT2 are y, AMASS z")
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate of files that store none (replaces PHUMA's 30 fps); resampled to 30")


def motion_flags_only_with_motions(args: argparse.Namespace, source: str) -> None:
    """Refuse ``--up-axis``/``--fps`` with another input than ``--motions`` (they describe parameter files).

    Raises:
        InputError: naming the flags and the input given instead.
    """
    from beat2g1.inputs import InputError

    given = [flag for flag, value in (("--up-axis", args.up_axis), ("--fps", args.fps)) if value is not None]
    if given:
        raise InputError(" and ".join(given), f"describe SMPL-X parameter files: use them with --motions, not {source}")


def contact_table(summary: dict, clips: str = "clips"):
    """The retarget report's contact preservation, frame-weighted over clips, as a rich table."""
    from rich.table import Table

    table = Table("contact preservation", "value", title=f"retargeting, frame-weighted over the {clips} (sole "
                  "height and speed on the subject's planted frames)")
    for label, value in summary.items():
        table.add_row(label, "-" if value is None else f"{value:.3f}")
    return table


def _arguments(parser: argparse.ArgumentParser) -> None:
    inputs = parser.add_mutually_exclusive_group(required=True)
    inputs.add_argument("--clips", default=None, help="folder of clips (OUT/clips of `beat2g1 segment`)")
    inputs.add_argument("--motions", default=None, metavar="PATH",
                        help="an SMPL-X parameter file or a folder of them (.npy PHUMA, .npz AMASS / smplx / BEAT2)")
    add_motion_flags(parser)
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--body-model", required=True, metavar="PATH",
                        help="SMPL-X model file (your SMPLX_NEUTRAL_2020.npz, or the sample's stand-in)")
    parser.add_argument("--preset", default="default", help=PRESET_HELP)
    parser.add_argument("--quiet", action="store_true", help="no progress")


def _check_inputs(args: argparse.Namespace) -> None:
    from beat2g1.inputs import check_body_model, check_clips, check_motions, check_preset, check_robot

    if args.clips is not None:
        motion_flags_only_with_motions(args, "--clips")
        check_clips(args.clips)
    else:
        check_motions(args.motions, folder_only=False)
    check_body_model(args.body_model)
    check_preset(args.preset)
    check_robot()


def _run(args: argparse.Namespace) -> int:
    from beat2g1.retarget import preset
    from beat2g1.retarget.run import ParameterFiles, SegmentedClips, retarget_clips

    source = SegmentedClips(args.clips) if args.clips is not None else ParameterFiles(args.motions, args.up_axis,
                                                                                      args.fps)
    rows = retarget_clips(source, args.out, args.body_model, preset(args.preset), progress=not args.quiet)
    _print_summary(rows, args.preset, args.out)
    return 0


def _print_summary(rows: list[dict], name: str, out: str) -> None:
    from rich.console import Console
    from rich.table import Table

    done = [r for r in rows if r["error"] is None]
    table = Table("clips", "frames", "mean error (mm)", "solves/frame", "capped", "unreached", "hand penetration",
                  "mean jerk (m/s^3)", title=f"retargeting ({name})")
    frames = sum(r["frames"] for r in done) or 1
    table.add_row(str(len(done)), str(frames), f"{1000 * np.mean([r['mean_error'] for r in done] or [0]):.2f}",
                  f"{sum(r['iterations'] * r['frames'] for r in done) / frames:.2f}",
                  str(sum(r["capped"] for r in done)), str(sum(r["unreached"] for r in done)),
                  str(sum(r["penetration"] for r in done)), f"{np.mean([r['jerk'] for r in done] or [0]):.2f}")
    console = Console()
    console.print(table)
    if done:
        from beat2g1.retarget.report import contact_summary

        console.print(contact_table(contact_summary([r["contacts"] for r in done], [r["frames"] for r in done])))
    for r in rows:
        if r["error"]:
            console.print(f"[red]quarantined[/red] {r['clip_id']}: {r['error']}")
    console.print(f"G1 clips in {out}/clips, report {out}/retarget_report.json")


COMMAND = Command(
    name="retarget", help="retarget SMPL-X clips to the G1 with mink IK",
    description="Retarget every clip in CLIPS (from `beat2g1 segment`), or every SMPL-X parameter file in MOTIONS "
                "(one clip per file, no audio), to G1 qpos, with a per-clip report (errors, iterations, limits, hand "
                "clearance).",
    arguments=_arguments, run=_run, check_inputs=_check_inputs)
