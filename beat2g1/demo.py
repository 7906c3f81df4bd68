"""The end-to-end demo on the embedded sample corpus: the main job, ``beat2g1 build``.

1. Load the G1 and draw it in a few poses (``g1_poses.png``, ``g1_poses.json``).
2. Generate the sample corpus in BEAT2's formats (``sample/``) with the stand-in body model.
3. Build the dataset from it (``dataset/``: segment -> retarget -> 39-D -> filter statistics, cached per
   stage in ``dataset/cache``; decisions, speaker-held-out split, Parquet shards, ``manifest.json``,
   ``statistics.parquet`` of every clip, ``run_report.json``; the build's tables in ``build_summary.txt``), then
   verify the shards.
   Beside it, the real BEAT2 take of the project's test data (:data:`REAL_TAKE`, one speaker, its own word
   alignment, BEAT2's csv split) is built with the same body model (``real_take/dataset/``), and both retarget
   presets are compared on its utterance clips under the default filters (``real_take/presets.txt``,
   :mod:`beat2g1.pipeline.presets`).
4. Render six frames of the first kept clip (``g1_clip.png``) and run the example threshold ablation on the
   stored statistics (``dataset/ablation/``); export three val clips in every export format with their speech
   (``export/<format>/``), replay the first mjlab file in MuJoCo and render it with its speech
   (``export/replay/<clip>.mp4``).
5. The benchmark (:func:`run_benchmark_demo`): train the FGD encoder on the training split
   (``dataset/fgd_encoder.safetensors``, named official in the dataset's ``manifest.json``: the demo's dataset is
   its release), write the reference rows (ground truth and the simple baselines, ``submissions/``), train the
   demo-size SGDiT for a few minutes of wall time (time-boxed: the step count is fitted to the box and recorded
   with the row), predict the val split with 20 samples per input
   under the efficiency harness (once as sampled, once low-passed: a step the paper does not have), score
   everything (``results/``, one table, each row with preview videos beside the reference), render two val clips
   SGDiT beside the reference with their speech (``renders/``) and build the leaderboard site (``site/index.html``).

Each step is a stage of a :class:`~beat2g1.stages.StageLog`: a line when it starts and when it ends, its wall time
kept in :attr:`DemoResult.times` for the summary ``beat2g1 demo`` prints at the end.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

import filters
from beat2g1 import __version__
from beat2g1.dataset import open_dataset, verify
from beat2g1.errors import ConfigurationError
from beat2g1.export import dataset_clips
from beat2g1.motion import canonicalize
from beat2g1.pipeline import Beat2Source, BuildConfig, BuildReport, SplitConfig, build
from beat2g1.pipeline.presets import PresetRun, compare_presets, format_comparison
from beat2g1.preview import contact_sheet, draw_pose
from beat2g1.robot import G1, ROBOT_NAME, fk, load_g1
from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus
from beat2g1.stages import StageLog, StageTime
from benchmark.scoring.previews import PreviewConfig
from filters import AblationResult, StatisticsTable, apply_grid, load_grid, write_reports

EXAMPLE_GRID = Path(filters.__file__).parent / "example_grid.toml"
#: The build's tables (stages, speakers, contact preservation, drops, quarantines), beside the demo's outputs.
BUILD_SUMMARY = "build_summary.txt"
#: One real BEAT2 take (2_scott_0_1_1, Apache-2.0, its README there), in a source checkout.
REAL_TAKE = Path(__file__).resolve().parents[1] / "tests" / "data" / "real" / "beat2"

#: Demo poses: joint angles (rad) set on top of a base pose, "standing" or "zero" (q = 0, the MJCF's
#: reference configuration: arms down, elbows bent 90 degrees).
DEMO_POSES: dict[str, tuple[str, dict[str, float]]] = {
    "standing (default)": ("standing", {}),
    "zero configuration": ("zero", {}),
    "arms out sideways": ("standing", {"left_shoulder_roll_joint": 1.5708, "right_shoulder_roll_joint": -1.5708,
                          "left_elbow_joint": 0.0, "right_elbow_joint": 0.0,
                          "left_shoulder_pitch_joint": 0.0, "right_shoulder_pitch_joint": 0.0}),
    "squat": ("standing", {"left_hip_pitch_joint": -1.1, "right_hip_pitch_joint": -1.1,
                           "left_knee_joint": 1.9, "right_knee_joint": 1.9,
                           "left_ankle_pitch_joint": -0.8, "right_ankle_pitch_joint": -0.8}),
    "right hand raised": ("standing", {"right_shoulder_pitch_joint": -2.6, "right_shoulder_roll_joint": -0.3,
                                       "right_elbow_joint": 0.3}),
    "waist twist, gesturing": ("standing", {"waist_yaw_joint": 0.6, "left_shoulder_pitch_joint": -0.9,
                                            "left_elbow_joint": 0.6, "right_shoulder_pitch_joint": -0.4,
                                            "right_shoulder_roll_joint": -0.6, "right_elbow_joint": 0.9}),
}


def demo_joint_positions(robot: G1) -> dict[str, np.ndarray]:
    """``{pose name: (29,) q}`` for :data:`DEMO_POSES`, clipped to the joint limits."""
    poses = {}
    for name, (base, values) in DEMO_POSES.items():
        start = robot.standing_joint_positions if base == "standing" else None
        poses[name] = np.clip(robot.joint_vector(values, base=start), robot.joint_lower, robot.joint_upper)
    return poses


def write_pose_sheet(out_dir: str | os.PathLike[str], robot: G1 | None = None) -> list[Path]:
    """Write ``g1_poses.png`` (front and side view of each demo pose, soles grounded) and
    ``g1_poses.json`` (the poses, the robot asset and its sha256) into ``out_dir``."""
    robot = robot or load_g1()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    poses = demo_joint_positions(robot)
    q = np.stack(list(poses.values()))
    root = np.tile(robot.standing_root_position, (len(q), 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1))
    grounded = [canonicalize(root[k:k + 1], quat[k:k + 1], q[k:k + 1], robot=robot)[0] for k in range(len(q))]
    root = np.concatenate([g.root_pos for g in grounded])
    body_poses = fk(root, quat, q, robot)
    tiles = [draw_pose(robot, body_poses, k, name) for k, name in enumerate(poses)]
    sheet = contact_sheet(tiles, columns=3,
                          footer=f"beat2g1 {__version__} | {ROBOT_NAME} | g1.xml sha256 {robot.asset.sha256}")
    png, meta = out / "g1_poses.png", out / "g1_poses.json"
    if not cv2.imwrite(str(png), sheet):
        raise OSError(f"could not write {png}")
    meta.write_text(json.dumps({
        "beat2g1_version": __version__,
        "robot": ROBOT_NAME,
        "robot_asset": {"mjcf": str(robot.asset.mjcf_path), "sha256": robot.asset.sha256,
                        "source": robot.asset.source},
        "poses": {name: {"root_pos": root[k].tolist(), "q": q[k].tolist()} for k, name in enumerate(poses)},
        "joint_names": list(robot.joint_names),
    }, indent=1) + "\n")
    return [png, meta]


@dataclass(frozen=True, kw_only=True)
class DemoRenders:
    """What the demo renders (version 1): frames of ``g1_clip.png`` and each tile's size (pixels), the replay
    video's first seconds and size, and the two val clips rendered with ``beat2g1 render``'s code, SGDiT beside the
    reference (their first seconds, whole-frame size, rate)."""

    version: int = 1
    clip_frames: int = 6
    tile_size: tuple[int, int] = (320, 360)
    replay_seconds: float = 2.0
    replay_size: tuple[int, int] = (480, 270)
    val_clips: int = 2
    val_seconds: float = 3.0
    val_size: tuple[int, int] = (640, 360)
    fps: float = 30.0


def draw_clip(qpos: np.ndarray, clip_id: str, png: Path, robot: G1, renders: DemoRenders = DemoRenders()) -> Path:
    """``renders.clip_frames`` evenly spaced frames of a clip's ``qpos (T, 36)``: the G1's meshes (the follow camera
    of :mod:`beat2g1.render`) when OpenGL works, else front and side views of the stick figure."""
    from beat2g1.render import choose_backend, look_at_points, open_renderer
    from beat2g1.render.captions import draw_label

    picks = np.linspace(0, len(qpos) - 1, renders.clip_frames).round().astype(int)
    width, height = renders.tile_size
    opened = open_renderer(robot, width, height)
    if opened.fallback is None:
        look = look_at_points(qpos[:, :3], 30.0)
        tiles = [draw_label(opened.renderer.frame(qpos[t], look[t]), f"t = {t / 30:.1f} s")[:, :, ::-1]
                 for t in picks]
        drawn = f"rendered with MuJoCo ({choose_backend().backend})"
    else:
        poses = fk(qpos[picks, :3], qpos[picks, 3:7], qpos[picks, 7:], robot)
        tiles = [draw_pose(robot, poses, k, f"t = {t / 30:.1f} s") for k, t in enumerate(picks)]
        drawn = "stick figure"
    footer = f"clip {clip_id} retargeted to the G1, {drawn} | g1.xml sha256 {robot.asset.sha256}"
    if not cv2.imwrite(str(png), contact_sheet(tiles, columns=3, footer=footer)):
        raise OSError(f"could not write {png}")
    return png


@dataclass(frozen=True)
class BenchmarkDemoConfig:
    """Sizes of the demo's benchmark step (version 4): FGD encoder epochs and channels, the demo SGDiT's training
    budget (``sgdit_minutes`` of wall time, its step count fitted to them; or ``sgdit_steps`` steps, no time box;
    ``sgdit_minutes=0`` with no ``sgdit_steps``: no SGDiT), samples per input, the standard deviation (frames) of the
    low-pass for a second, smoothed SGDiT row (0: no such row; the smoothing is not part of the paper's method),
    preview videos per row and their layout, and the val clips rendered SGDiT beside the reference
    (:class:`DemoRenders`)."""

    version: int = 4
    fgd_epochs: int | None = None  # None: the encoder recipe's default
    fgd_channels: tuple[int, ...] | None = None  # None: the encoder's default (benchmark.fgd.EncoderConfig)
    sgdit_minutes: float = 3.0
    sgdit_steps: int | None = None
    sgdit_samples: int = 20
    sgdit_smooth_sigma: float = 1.0
    previews: int = 1  # per row: 6 rows share one clip, so its reference panel is rendered once
    preview: PreviewConfig = field(default_factory=PreviewConfig)
    renders: DemoRenders = field(default_factory=DemoRenders)

    def __post_init__(self) -> None:
        if not self.sgdit_minutes >= 0:
            raise ConfigurationError(f"--sgdit-minutes: expected minutes >= 0 (0: no SGDiT), got {self.sgdit_minutes}")
        if self.sgdit_steps is not None and self.sgdit_steps < 1:
            raise ConfigurationError(f"sgdit_steps: expected a positive step count, got {self.sgdit_steps}")

    @property
    def sgdit(self) -> bool:
        """Whether the demo trains and scores SGDiT."""
        return self.sgdit_steps is not None or self.sgdit_minutes > 0


@dataclass(frozen=True)
class BenchmarkDemoResult:
    records: list[dict]  # result records, in table order
    encoder_sha256: str
    site_index: Path
    renders: tuple[str, ...] = ()  # one line per rendered val clip: what was written where


@dataclass(frozen=True)
class DemoResult:
    written: list[Path]
    build: BuildReport
    problems: list[str]  # from verify(); empty when the shards match the manifest
    ablation: AblationResult
    benchmark: BenchmarkDemoResult | None = None
    exports: tuple[str, ...] = ()  # one line per export format and the replay: what was written where
    real_take: RealTakeDemo | None = None
    times: tuple[StageTime, ...] = ()  # every stage's wall time, in order


@dataclass(frozen=True)
class RealTakeDemo:
    """The real take built (:func:`real_take_demo`), and the retarget presets compared on its clips."""

    build: BuildReport
    presets: dict[str, PresetRun]
    table: Path  # the comparison as text


def real_take_demo(out_dir: str | os.PathLike[str], body_model: str | os.PathLike[str], beat2: Path = REAL_TAKE,
                   progress: bool = True) -> RealTakeDemo:
    """Build the BEAT2 tree ``beat2`` (default: the real take) into ``out_dir/dataset`` with its csv split and
    ``body_model``, then compare the ``default`` and ``gmr`` presets on its utterance clips (one round each)
    into ``out_dir/presets.txt``."""
    from beat2g1.clip_files import list_clips, read_clip
    from beat2g1.retarget import Retargeter, preset
    from beat2g1.segment import segment_corpus
    from beat2g1.smplx import load_body_model

    out = Path(out_dir)
    report = build(Beat2Source(beat2), out / "dataset", str(body_model), BuildConfig(split=SplitConfig(method="csv")),
                   workers=1, progress=progress)
    segment_corpus(beat2, out / "segments", progress=False)
    clips = [(path.stem, clip[1], clip[2].duration) for path in list_clips(out / "segments" / "clips")
             for clip in [read_clip(path)]]
    body = load_body_model(body_model)
    runs = compare_presets({name: Retargeter(body, preset(name)) for name in ("default", "gmr")}, clips)
    table = out / "presets.txt"
    table.write_text(format_comparison(f"real BEAT2 take {beat2}", runs) + "\n")
    return RealTakeDemo(report, runs, table)


def run_benchmark_demo(out_dir: str | os.PathLike[str], dataset: str | os.PathLike[str],
                       config: BenchmarkDemoConfig = BenchmarkDemoConfig(), progress: bool = True,
                       stages: StageLog | None = None) -> BenchmarkDemoResult:
    """Step 5 of the module docstring, on a built ``dataset``; everything is written under ``out_dir``, each step a
    stage of ``stages`` (default: a silent log)."""
    import leaderboard
    from benchmark.fgd import ENCODER_FILE, EncoderConfig, TrainingRecipe, name_official_encoder, train_encoder
    from benchmark.scoring import ScoreConfig, prepare_reference, read_result
    from benchmark.scoring.run import score_to_file, write_and_score_reference_rows

    stages = stages or StageLog(enabled=False)
    out, dataset = Path(out_dir), Path(dataset)
    encoder_path = dataset / ENCODER_FILE
    recipe = TrainingRecipe() if config.fgd_epochs is None else TrainingRecipe(epochs=config.fgd_epochs)
    architecture = EncoderConfig() if config.fgd_channels is None else EncoderConfig(channels=config.fgd_channels)
    with stages.stage("FGD encoder"):
        encoder = train_encoder(dataset, encoder_path, architecture, recipe, progress=progress)
        name_official_encoder(dataset, encoder.sha256)  # the demo's dataset is its release: scored from here on
    with stages.stage("reference rows: write and score"):
        reference = prepare_reference(dataset, ScoreConfig())
        records = write_and_score_reference_rows(dataset, out / "submissions", out / "results", "val", encoder,
                                                 config.previews, reference, config.preview)
    if config.sgdit:
        with stages.stage("SGDiT: train"):
            checkpoints = _train_sgdit_demo(out, dataset, config, progress)
        rows = [("sgdit-demo", 0.0)] + ([("sgdit-demo-smoothed", config.sgdit_smooth_sigma)]
                                        if config.sgdit_smooth_sigma > 0 else [])
        for entry_id, sigma in rows:
            with stages.stage(f"{entry_id}: predict and score"):
                submission, efficiency = _predict_sgdit_demo(out / "submissions" / entry_id, checkpoints, dataset,
                                                             config, sigma)
                result = out / "results" / f"{entry_id}.json"
                score_to_file(submission, reference, encoder, result, previews=config.previews,
                              preview_config=config.preview, entry_id=entry_id, kind="baseline",
                              efficiency=efficiency)
                records.append(read_result(result))
    shown = out / "submissions" / ("sgdit-demo" if config.sgdit else "ground-truth")
    with stages.stage("render val clips beside the reference"):
        renders = render_val_clips(shown, dataset, out / "renders", config.renders, progress)
    with stages.stage("leaderboard site"):
        report = leaderboard.build_site(out / "results", out / "site")
    return BenchmarkDemoResult(records, encoder.sha256, report.index, renders)


def render_val_clips(submission: Path, dataset: Path, out: Path, renders: DemoRenders,
                     progress: bool = True) -> tuple[str, ...]:
    """Render the first ``renders.val_clips`` val clips of ``submission`` beside the dataset's reference, as
    ``beat2g1 render SUBMISSION --dataset DATASET --compare DATASET`` does; one line per video and where."""
    from beat2g1.render import RenderConfig
    from beat2g1.render.clips import render_clips
    from benchmark.export_source import SUBMISSION

    data = open_dataset(dataset)
    ids = list(data.split("val").clip_ids[:renders.val_clips])
    clips, record = SUBMISSION.open(submission, dataset=str(dataset), split="val", clip_ids=ids, samples=1)

    def reference(clip_id: str):
        return next(dataset_clips(data, [clip_id]))

    width, height = renders.val_size
    lines: list[str] = []
    render_clips(clips, out, robot=load_g1(), config=RenderConfig(width=width, height=height, fps=renders.fps),
                 reference=reference, what=record["method"], max_seconds=renders.val_seconds,
                 source={**record, "compare": str(dataset)}, progress=progress, say=lines.append)
    return tuple(lines)


def run_demo(out_dir: str | os.PathLike[str], progress: bool = True, workers: int | None = None,
             benchmark: BenchmarkDemoConfig | None = BenchmarkDemoConfig(),
             renders: DemoRenders = DemoRenders(), real_take: bool = True, stages: StageLog | None = None
             ) -> DemoResult:
    """Steps 1-4 of the module docstring (the real take too, with ``real_take`` and where the checkout has it),
    then step 5 unless ``benchmark`` is None; each step a stage of ``stages`` (default: a silent log)."""
    stages = stages or StageLog(enabled=False)
    out = Path(out_dir)
    body_model = out / "sample" / BODY_MODEL_FILE
    dataset = out / "dataset"
    with stages.stage("G1 poses"):
        robot = load_g1()
        written = write_pose_sheet(out, robot)
    with stages.stage("sample corpus"):
        root = write_sample_corpus(out / "sample")
    with stages.stage("build the sample dataset"):
        report = build(Beat2Source(root), dataset, str(body_model), workers=workers, progress=progress)
        written.append(write_build_summary(report, out / BUILD_SUMMARY))
    with stages.stage("verify the shards"):
        problems = verify(dataset)
    real = None
    if real_take and REAL_TAKE.is_dir():
        with stages.stage("real BEAT2 take: build and compare presets"):
            real = real_take_demo(out / "real_take", body_model, progress=progress)
    with stages.stage("clip frames (g1_clip.png)"):
        first = next(iter(open_dataset(dataset)))
        written.append(draw_clip(first.qpos, first.clip_id, out / "g1_clip.png", robot, renders))
    with stages.stage("export, replay and render the replay"):
        exports = export_demo(out / "export", dataset, robot, renders=renders)
    with stages.stage("threshold ablation"):
        table = StatisticsTable.read_parquet(dataset / "statistics.parquet")
        grid = load_grid(EXAMPLE_GRID, table.config)
        ablation = apply_grid(table, grid)
        written += list(write_reports(ablation, dataset / "ablation", table, grid,
                                      str(dataset / "statistics.parquet")).values())
    scored = None if benchmark is None else run_benchmark_demo(out, dataset, benchmark, progress, stages)
    return DemoResult(written, report, problems, ablation, scored, exports, real, tuple(stages.times))


def write_build_summary(report: BuildReport, path: Path) -> Path:
    """The build's tables (:func:`beat2g1.pipeline.cli.print_build_summary`) as text at ``path``."""
    from rich.console import Console

    from beat2g1.pipeline.cli import print_build_summary

    with path.open("w") as file:
        print_build_summary(report, Console(file=file, width=120))
        file.write("(the quarantined takes are the sample corpus's deliberately broken files)\n")
    return path


def export_demo(out: Path, dataset: Path, robot: G1, clips: int = 3,
                renders: DemoRenders = DemoRenders()) -> tuple[str, ...]:
    """Export the first ``clips`` val clips in every format (``out/<format>/``), then replay the first mjlab file
    kinematically in MuJoCo and render the replayed file with its exported speech into ``out/replay.mp4``; returns
    one line per step saying where."""
    from beat2g1.export import FORMATS, ExportConfig, dataset_source_record, export_clips
    from beat2g1.export.folder_source import EXPORT_FOLDER
    from beat2g1.export.replay import replay_mjlab
    from beat2g1.render import RenderConfig
    from beat2g1.render.clips import render_clips

    data = open_dataset(dataset)
    ids = data.split("val").clip_ids[:clips]
    lines = []
    for name in FORMATS:
        report = export_clips(dataset_clips(data, ids), out / name, ExportConfig(name), robot,
                              dataset_source_record(data), overwrite=True)
        lines.append(f"export {name}: {len(report.clips)} clips with speech in {report.out} ({FORMATS[name].reader})")
    replay = replay_mjlab(out / "mjlab" / f"{ids[0]}.npz", robot)
    exported, _ = EXPORT_FOLDER.open(out / "mjlab", dataset=None, split=None, clip_ids=[ids[0]], samples=1)
    width, height = renders.replay_size
    said: list[str] = []
    (video,) = render_clips(exported, out / "replay", robot=robot, max_seconds=renders.replay_seconds,
                            config=RenderConfig(width=width, height=height, fps=renders.fps),
                            source={"kind": "export", "path": str(out / "mjlab")}, progress=False, say=said.append)
    lines.append(f"replay: {ids[0]} ({len(replay.poses.positions)} frames at {replay.fps:g} fps) replayed in MuJoCo, "
                 f"bodies within {replay.max_deviation_m * 1e3:.4f} mm of the file's body_pos_w; rendered from the "
                 f"exported file with its speech: {out / 'replay' / video['path']} ({video['renderer']})")
    return tuple(lines)


def _train_sgdit_demo(out: Path, dataset: Path, config: BenchmarkDemoConfig, progress: bool) -> Path:
    """Train the demo SGDiT (size and recipe ``demo``) into ``out/sgdit``, time-boxed to ``config.sgdit_minutes``
    unless ``config.sgdit_steps`` is given; returns that checkpoint folder."""
    from benchmark.baselines.sgdit.config import recipe_preset
    from benchmark.baselines.sgdit.train import train

    steps = config.sgdit_steps
    recipe = recipe_preset("demo") if steps is None else recipe_preset("demo", steps=steps)
    return train(dataset, out / "sgdit", "demo", recipe, progress=progress,
                 time_box_s=60.0 * config.sgdit_minutes if steps is None else None).out_dir


def _predict_sgdit_demo(submission: Path, checkpoints: Path, dataset: Path, config: BenchmarkDemoConfig,
                        smooth_sigma: float) -> tuple[Path, dict]:
    """Predict the val split as a separate process under the efficiency harness (so its ms/frame and peak RAM
    increase are measured end to end): ``(submission, timed-run record)``."""
    import sys

    from benchmark.efficiency import timed_run

    command = [sys.executable, "-m", "benchmark.baselines.sgdit.cli", "predict", "--checkpoint", str(checkpoints),
               "--dataset", str(dataset), "--split", "val", "--samples", str(config.sgdit_samples),
               "--smooth-sigma", f"{smooth_sigma:g}", "--out", str(submission), "--quiet"]
    run = timed_run(command, submission)
    if run.returncode != 0:
        raise RuntimeError(f"SGDiT prediction failed (exit {run.returncode}): {' '.join(command)}")
    return submission, run.to_dict()
