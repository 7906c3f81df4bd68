"""``beat2g1 robot``: the resolved G1 model (asset, hash, joints, limits, standing pose, sole points)."""

from __future__ import annotations

import argparse

from beat2g1.command import Command


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mjcf", default=None, help="G1 MJCF to load (default: $BEAT2G1_G1_MJCF or mjlab's)")


def _run(args: argparse.Namespace) -> int:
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


COMMAND = Command(
    name="robot", help="show the G1 model: asset, hash, joints, limits",
    description="Print the resolved G1 MJCF, its sha256, joint order and limits, the standing pose and the sole "
                "points.",
    arguments=_arguments, run=_run)
