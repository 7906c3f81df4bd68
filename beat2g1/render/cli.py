"""``beat2g1 render``: clips of a dataset, a submission or an export folder as ``.mp4`` videos of the G1 with their
speech (:mod:`beat2g1.render`), optionally beside a reference (``--compare``).

SOURCE is read by the first export source that recognises it (``beat2g1 export``'s dataset and submission sources,
and :data:`beat2g1.export.folder_source.EXPORT_FOLDER`); so is REFERENCE, clip by clip.  Each motion becomes
``OUT/<name>.mp4`` (``<clip_id>``, or ``<clip_id>.<k>`` for sample ``k`` of several) with a poster frame
``OUT/<name>.jpg``; ``OUT/render_report.json`` lists them with frames, rate, duration, renderer and sha256.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from beat2g1.command import Command
from beat2g1.render.encode import RenderError


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels (e.g. 640x360), got {text!r}") from None
    return width, height


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="SOURCE", help="a dataset, a benchmark submission or an export folder")
    parser.add_argument("--out", required=True, help="output folder (created; videos of the same name replaced)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--clips", default=None, metavar="ID,ID", help="only these clip ids")
    which.add_argument("--split", default=None, help="only the clips of this split")
    parser.add_argument("--compare", default=None, metavar="REFERENCE",
                        help="render each clip beside the same clip of REFERENCE (a dataset, submission or export "
                             "folder): prediction left, reference right, in sync")
    parser.add_argument("--dataset", default=None, metavar="DIR",
                        help="the dataset a submission (SOURCE or REFERENCE) was made for: its speech")
    parser.add_argument("--samples", default="1", metavar="N|all",
                        help="samples per input of a submission, one video each (default 1: sample 0)")
    parser.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    parser.add_argument("--size", type=_size, default=(640, 360), metavar="WxH",
                        help="frame size in pixels, both even (default 640x360; --compare splits the width)")
    parser.add_argument("--seconds", type=float, default=None, help="only the first SECONDS of each clip")
    parser.add_argument("--mesh-detail", type=float, default=None,
                        help="share of the meshes' faces drawn (default 0.1; 1: the asset's meshes as authored)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _source(folder: Path, sources: tuple, flag: str):
    source = next((s for s in sources if s.matches(folder)), None)
    if source is None:
        raise RenderError(f"{flag}: {folder} is neither " + " nor ".join(s.kind for s in sources))
    return source


def _run(args: argparse.Namespace) -> int:
    from beat2g1.export.cli import export_sources
    from beat2g1.export.folder_source import EXPORT_FOLDER
    from beat2g1.render import RenderConfig, SceneConfig
    from beat2g1.render.clips import REPORT_NAME, render_clips
    from beat2g1.robot import load_g1

    samples = "all" if args.samples == "all" else int(args.samples) if args.samples.isdigit() else 0
    if samples == 0:
        raise RenderError(f"--samples: expected a positive number or 'all', got {args.samples!r}")
    width, height = args.size
    scene = SceneConfig() if args.mesh_detail is None else SceneConfig(mesh_detail=args.mesh_detail)
    config = RenderConfig(width=width, height=height, fps=args.fps, scene=scene)
    sources = (*export_sources(), EXPORT_FOLDER)
    folder = Path(args.source)
    source = _source(folder, sources, "SOURCE")
    reference = None
    if args.compare is not None:
        compare = Path(args.compare)
        compare_source = _source(compare, sources, "--compare")

        def reference(clip_id: str):
            (clip,), _ = compare_source.open(compare, dataset=args.dataset, split=None, clip_ids=[clip_id], samples=1)
            return clip

    clip_ids = [c for c in (args.clips or "").split(",") if c] or None
    clips, record = source.open(folder, dataset=args.dataset, split=args.split, clip_ids=clip_ids, samples=samples)
    videos = render_clips(clips, args.out, robot=load_g1(), config=config, reference=reference, what=_what(record),
                          max_seconds=args.seconds, source={**record, "compare": args.compare},
                          progress=not args.quiet)
    print(f"{len(videos)} video(s) in {args.out}; list in {Path(args.out) / REPORT_NAME}")
    return 0


def _what(record: dict) -> str:
    """The left panel's name: a submission's method, else the kind of source."""
    return record.get("method") or record.get("kind", "motion")


COMMAND = Command(
    name="render", help="render clips as .mp4 videos of the G1 with their speech (optionally beside a reference)",
    description="Render a dataset's clips, a submission's motions or an export folder's files as H.264/AAC .mp4 "
                "videos: the G1's meshes from the robot asset (MuJoCo offscreen: EGL, else OSMesa; the stick figure "
                "when neither can make a context, with the reason), a floor, lights, a camera following the pelvis, "
                "the spoken word as a caption and the clip's speech; --compare puts the same clip of a reference "
                "beside it, in sync.",
    arguments=_arguments, run=_run)
