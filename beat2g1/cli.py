"""The ``beat2g1`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from beat2g1 import __version__


def _cmd_demo(args: argparse.Namespace) -> int:
    from beat2g1.demo import run_demo

    for path in run_demo(args.out):
        print(f"wrote {path}")
    return 0


def _cmd_robot(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from beat2g1.robot import ROBOT_NAME, load_g1

    robot = load_g1(args.mjcf)
    console = Console()
    console.print(f"[bold]{ROBOT_NAME}[/bold]  {robot.asset.mjcf_path}  (source: {robot.asset.source})")
    console.print(f"sha256 {robot.asset.sha256}")
    table = Table("#", "joint", "lower (rad)", "upper (rad)", "standing (rad)")
    for k, name in enumerate(robot.joint_names):
        table.add_row(str(k), name, f"{robot.joint_lower[k]:+.4f}", f"{robot.joint_upper[k]:+.4f}",
                      f"{robot.standing_qpos[7 + k]:+.3f}")
    console.print(table)
    console.print(f"{robot.num_bodies} bodies; standing pelvis height {robot.standing_qpos[2]:.4f} m; "
                  f"{robot.sole_points.shape[1]} sole points per foot at z = "
                  f"{robot.sole_points[..., 2].min():+.3f} m in the foot frame")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="beat2g1",
        description="Rebuild the ECHO-G robot co-speech dataset from BEAT2 and score Unitree G1 motion.",
    )
    parser.add_argument("--version", action="version", version=f"beat2g1 {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = commands.add_parser("demo", help="run the end-to-end demo (writes pose previews)",
                               description="Load the G1 and write front/side stick-figure previews of a few "
                                           "poses, with the robot asset's sha256, to OUT.")
    demo.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    demo.set_defaults(run=_cmd_demo)

    robot = commands.add_parser("robot", help="show the G1 model: asset, hash, joints, limits",
                                description="Print the resolved G1 MJCF, its sha256, joint order and limits, "
                                            "the standing pose and the sole points.")
    robot.add_argument("--mjcf", default=None, help="G1 MJCF to load (default: $BEAT2G1_G1_MJCF or mjlab's)")
    robot.set_defaults(run=_cmd_robot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from beat2g1.robot import RobotAssetError

    try:
        return args.run(args)
    except RobotAssetError as error:
        print(f"beat2g1 {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
