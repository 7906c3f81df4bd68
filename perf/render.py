"""Rendering speed: ms per frame of the G1's meshes at 640x360 (decimated as the toolkit draws them, beside the
asset's full meshes and the stick figure, in the same run), H.264/AAC encoding time, file size per minute of video,
the video's duration against the clip's, and what ``make demo``'s renders cost.

    python perf/render.py [DATASET_DIR] [--frames N] [--demo]

DATASET_DIR is a built dataset (default: the sample corpus's, built in a temporary folder first, not timed).
``--demo`` also times the demo's renders on it (``g1_clip.png``, the export replay, two val clips beside the
reference, and the preview videos of 6 scored rows x the demo's previews per row) in one process, as the demo runs
them.
Mesa's CPU rasteriser uses every core; ``LP_NUM_THREADS=1 python perf/render.py`` gives the per-core figure.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _clip(dataset: str):
    from beat2g1.dataset import open_dataset

    data = open_dataset(dataset)
    val = data.split("val")
    return data, val[max(val.clip_ids, key=lambda c: val[c].num_frames)]


def time_renderer(make, qpos: np.ndarray, frames: int) -> tuple[float, np.ndarray]:
    """Mean ms per frame over ``frames`` frames (after two warm-up frames), and the frames drawn."""
    from beat2g1.render import look_at_points

    renderer = make()
    look = look_at_points(qpos[:, :3], 30.0)
    for t in range(2):
        renderer.frame(qpos[t], look[t])
    start = time.perf_counter()
    images = [renderer.frame(qpos[t], look[t]) for t in range(frames)]
    return (time.perf_counter() - start) / frames * 1e3, np.stack(images)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", nargs="?")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--demo", action="store_true")
    parser.add_argument("--details", default="0.1,0.25,1", help="mesh details to time (share of faces kept)")
    args = parser.parse_args()
    tmp = tempfile.TemporaryDirectory()
    dataset = args.dataset or sample_dataset(Path(tmp.name))
    from beat2g1.render import MeshRenderer, SceneConfig, StickRenderer, choose_backend
    from beat2g1.render.encode import VideoEncoder
    from beat2g1.robot import load_g1

    robot = load_g1()
    data, clip = _clip(dataset)
    qpos = clip.qpos
    frames = min(args.frames, len(qpos) - 2)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; LP_NUM_THREADS="
          f"{os.environ.get('LP_NUM_THREADS', 'all cores')}; clip {clip.clip_id} ({len(qpos)} frames)")
    start = time.perf_counter()
    gl = choose_backend()
    print(f"GL backend: {gl.reason} (probe {time.perf_counter() - start:.2f} s)")
    if gl.backend is None:
        sys.exit("no OpenGL backend: nothing to measure but the stick figure")
    rows, kept = {}, None
    default = SceneConfig().mesh_detail
    for detail in sorted({float(d) for d in args.details.split(",")} | {default, 1.0}):
        start = time.perf_counter()
        scene = SceneConfig(mesh_detail=detail)
        renderer = MeshRenderer(robot.asset.mjcf_path, 640, 360, gl.backend, scene, _camera())
        setup = time.perf_counter() - start
        rows[detail], images = time_renderer(lambda r=renderer: r, qpos, frames)
        faces = int(renderer.model.mesh_facenum.sum())
        print(f"meshes at detail {detail:g} ({faces} faces): {rows[detail]:.1f} ms/frame at 640x360 = "
              f"{1e3 / rows[detail]:.1f} frames/s (setup {setup:.2f} s)")
        kept = images if detail == default else kept
    stick, _ = time_renderer(lambda: StickRenderer(robot, 640, 360), qpos, frames)
    print(f"stick figure (the fallback): {stick:.1f} ms/frame; full meshes / the default detail {default:g} = "
          f"{rows[1.0] / rows[default]:.2f} x")
    with tempfile.TemporaryDirectory() as out:
        path = Path(out) / "v.mp4"
        audio = clip.audio.samples
        start = time.perf_counter()
        with VideoEncoder(path, width=640, height=360, fps=30.0, num_frames=len(kept), audio=audio,
                          sample_rate=16000) as video:
            for image in kept:
                video.write(image)
        encode = time.perf_counter() - start
        size = path.stat().st_size
        duration = _duration(path)
    seconds = len(kept) / 30.0
    print(f"encode {len(kept)} frames + speech: {encode:.2f} s = {encode / len(kept) * 1e3:.1f} ms/frame; "
          f"{size / 1e6 * 60 / seconds:.1f} MB per minute of 640x360 video; container duration {duration:.3f} s for "
          f"{len(kept)} frames at 30 fps ({seconds:.3f} s, difference {abs(duration - seconds) * 1e3:.0f} ms)")
    if args.demo:
        demo_renders(dataset)


def _camera():
    from beat2g1.render import CameraConfig

    return CameraConfig()


def _duration(path: Path) -> float:
    import re

    import imageio_ffmpeg

    text = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)], capture_output=True,
                          text=True, check=False).stderr
    h, m, s = re.search(r"Duration: (\d+):(\d+):([\d.]+)", text).groups()
    return int(h) * 3600 + int(m) * 60 + float(s)


DEMO = """
import json, sys, time
start = time.perf_counter()
from pathlib import Path
from beat2g1 import demo
from beat2g1.dataset import open_dataset
from beat2g1.motion import RobotMotion
from beat2g1.robot import load_g1
from benchmark.baselines.simple import write_ground_truth
from benchmark.scoring.previews import pick_preview_clips, render_preview
dataset, out = Path(sys.argv[1]), Path(sys.argv[2])
robot, config = load_g1(), demo.BenchmarkDemoConfig()
renders, times = config.renders, {"imports": time.perf_counter() - start}
data = open_dataset(dataset)
write_ground_truth(data, out / "gt", "val")
start = time.perf_counter()
first = next(iter(data))
demo.draw_clip(first.qpos, first.clip_id, out / "g1_clip.png", robot, renders)
times["g1_clip"] = time.perf_counter() - start
start = time.perf_counter()
demo.export_demo(out / "export", dataset, robot, renders=renders)
times["replay"] = time.perf_counter() - start
start = time.perf_counter()
demo.render_val_clips(out / "gt", dataset, out / "renders", renders, progress=False)
times["val_clips"] = time.perf_counter() - start
start = time.perf_counter()
val = data.split("val")
for clip_id in pick_preview_clips(list(val.clip_ids), config.previews):
    clip = val[clip_id]
    reference = RobotMotion.from_qpos(clip.qpos, clip.fps)
    for row in range(6):  # the demo's 4 reference rows and 2 SGDiT rows: one prediction panel each
        render_preview(reference, reference, out / f"{row}-{clip_id}.mp4", robot, config.preview,
                       audio=clip.audio.samples, words=[(w.text, w.start, w.end) for w in clip.words])
times["previews"] = time.perf_counter() - start
print(json.dumps(times))
"""


def demo_renders(dataset: str) -> None:
    """The demo's render steps in one process, in the demo's order, as it runs them (decimation and GL set-up once
    per process, in the first step; the imports apart)."""
    import json

    from beat2g1.demo import BenchmarkDemoConfig

    with tempfile.TemporaryDirectory() as out:
        times = json.loads(subprocess.run([sys.executable, "-c", DEMO, dataset, out], check=True,
                                          capture_output=True, text=True).stdout.splitlines()[-1])
    config = BenchmarkDemoConfig()
    for step, seconds in times.items():
        print(f"demo {step}: {seconds:.1f} s")
    preview = config.preview
    print(f"(previews: 6 rows x {config.previews} clip, {preview.seconds:g} s at {preview.width}x{preview.height}, "
          f"{preview.fps:g} fps; the replay step includes the exports it renders from)")
    print(f"demo renders in all: {sum(v for k, v in times.items() if k != 'imports'):.1f} s after the imports; "
          f"load average {os.getloadavg()[0]:.1f}")


def sample_dataset(root: Path) -> str:
    """The sample corpus's dataset, built under ``root`` (the demo's inputs)."""
    from beat2g1.pipeline import Beat2Source, build
    from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus

    corpus = write_sample_corpus(root / "sample")
    build(Beat2Source(corpus), root / "dataset", str(root / "sample" / BODY_MODEL_FILE), progress=False)
    return str(root / "dataset")


if __name__ == "__main__":
    main()
