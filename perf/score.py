"""Scoring speed on one hour of motion (108,000 frames at 30 fps): frames/s per metric and end to end.

Builds a scoring dataset by repeating the sample dataset's val clips (as new takes) until it holds
``--hours`` of motion, writes a random-training-clip submission with 20 samples per input, and times

* every metric on its own (frames/s over the prediction frames; FK included where the metric needs it), the
  physical-feasibility metrics as the physical series of the predictions (inverse dynamics, ZMP, the contact
  QP and the torques; the references' series are computed once per reference and shared by every entry),
* ``score_submission`` end to end without MM (target: <= 20 s for one hour) and MM alone (<= 60 s),
* the one-off parts outside a score (loading the references and their onsets, validation).

Usage: ``python perf/score.py [--dataset DIR] [--hours 1] [--work DIR]`` (default: builds the sample dataset).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from beat2g1.dataset import build_manifest, load_manifest, open_dataset, write_manifest, write_shards
from beat2g1.dynamics import physical_series
from beat2g1.robot import load_g1
from benchmark.baselines.simple import BaselineConfig, write_random_clip
from benchmark.metrics import (
    beat_alignment,
    contact_sliding,
    diversity,
    fixed_base_positions,
    foot_ground_error,
    mean_jerk,
    world_poses,
)
from benchmark.scoring import ScoreConfig, prepare_reference, score_submission
from benchmark.scoring.clip_scores import clip_multimodality
from benchmark.scoring.score import load_prediction
from benchmark.submission import open_submission, validate


def sample_dataset(work: Path) -> Path:
    from beat2g1.pipeline import Beat2Source, build
    from beat2g1.sample import BODY_MODEL_FILE, write_sample_corpus

    root = write_sample_corpus(work / "sample")
    build(Beat2Source(root), work / "dataset", str(work / "sample" / BODY_MODEL_FILE), progress=False)
    return work / "dataset"


def hour_dataset(source: Path, out: Path, frames: int) -> Path:
    """``source``'s train split plus its val clips repeated (new clip ids and takes) up to ``frames`` frames."""
    dataset = open_dataset(source)
    val = list(dataset.split("val"))
    clips, total, copy = list(dataset.split("train")), 0, 0
    while total < frames:
        for clip in val:
            clips.append(dataclasses.replace(clip, clip_id=f"{clip.clip_id}r{copy}", take=f"{clip.take}r{copy}"))
            total += clip.num_frames
        copy += 1
    shards = write_shards(clips, out)
    manifest = load_manifest(source)
    write_manifest(out, build_manifest(out, shards, dataset_version=manifest.dataset_version,
                                       code_version=manifest.code_version,
                                       robot_asset_sha256=manifest.robot_asset_sha256,
                                       body_model_sha256=manifest.body_model_sha256,
                                       stage_configs=manifest.stage_configs, split=manifest.split))
    return out


def timed(label: str, frames: int | None, function, results: dict):
    start = time.perf_counter()
    value = function()
    seconds = time.perf_counter() - start
    results[label] = seconds
    rate = f"  {frames / seconds / 1e3:9.1f} k frames/s" if frames else ""
    print(f"  {label:<38} {seconds:7.2f} s{rate}")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default=None, help="a built dataset (default: build the sample dataset)")
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--work", default=None, help="scratch folder (default: a temporary one)")
    args = parser.parse_args()
    from benchmark.fgd import ENCODER_FILE, TrainingRecipe, train_encoder

    work = Path(args.work or tempfile.mkdtemp(prefix="beat2g1-perf-score-"))
    source = Path(args.dataset) if args.dataset else sample_dataset(work)
    frames_target = int(round(args.hours * 3600 * 30))
    data = hour_dataset(source, work / "hour", frames_target)
    encoder_path = work / ENCODER_FILE
    encoder = train_encoder(data, encoder_path, recipe=TrainingRecipe(epochs=1), progress=False)
    robot = load_g1()
    config = ScoreConfig()
    write_random_clip(data, work / "submission", config=BaselineConfig(samples_per_input=20))
    results: dict[str, float] = {}

    print(f"one-off parts ({work}):")
    reference = timed("references + onsets (prepare_reference)", None, lambda: prepare_reference(data, config, robot),
                      results)
    frames = sum(m.num_frames for m in reference.motions.values())
    print(f"scoring dataset: {len(reference.motions)} val clips, {frames} frames ({frames / 108000:.2f} h)")
    timed("validate (20 samples per input)", frames * 20, lambda: validate(work / "submission", data), results)

    submission = open_submission(work / "submission")
    ids = list(reference.motions)
    print("per metric (sample 0 of each input):")
    preds = timed("load + decode frames39", frames, lambda: [load_prediction(submission, reference, c, 0) for c in ids],
                  results)
    refs = [reference.motions[c] for c in ids]
    fixed = timed("fixed-base FK", frames, lambda: [fixed_base_positions(m, robot) for m in preds], results)
    timed("Div", frames, lambda: [diversity(x) for x in fixed], results)
    timed("BA (beats + matching, onsets given)", frames,
          lambda: [beat_alignment(reference.onsets[c], x[:, reference.upper_body], 30.0, reference.mean_speed)
                   for c, x in zip(ids, fixed, strict=True)], results)
    world = timed("world FK with sole points", frames, lambda: [world_poses(m, robot) for m in preds], results)
    timed("jerk", frames, lambda: [mean_jerk(w.positions, 30.0) for w in world], results)
    timed("foot-ground error", frames, lambda: [foot_ground_error(w.sole_points) for w in world], results)
    timed("contact sliding", frames, lambda: [contact_sliding(w.sole_points, 30.0) for w in world], results)
    timed("physical series (ZMP, QP, torques)", frames,
          lambda: [physical_series(m, config.dynamics, robot) for m in preds], results)
    timed("FGD features (prediction + reference)", 2 * frames,
          lambda: (encoder.features(preds, robot), encoder.features(refs, robot)), results)

    print("end to end:")
    no_mm = dataclasses.replace(config, mm_samples=10**6)
    timed("score_submission without MM", frames,
          lambda: score_submission(submission, reference, encoder, no_mm, robot=robot, check=False), results)
    timed("MM (20 samples: load, FK, 190 pairs)", frames * 20,
          lambda: [clip_multimodality([load_prediction(submission, reference, c, k) for k in range(20)], robot)
                   for c in ids], results)
    scale = 108000 / frames
    print(f"one hour: score without MM {results['score_submission without MM'] * scale:.1f} s (target <= 20 s "
          f"without the physical metrics; their prediction series alone "
          f"{results['physical series (ZMP, QP, torques)'] * scale:.1f} s, the references' as much once per "
          f"reference), MM {results['MM (20 samples: load, FK, 190 pairs)'] * scale:.1f} s (target <= 60 s)")


if __name__ == "__main__":
    main()
