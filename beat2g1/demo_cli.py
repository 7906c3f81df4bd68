"""``beat2g1 demo``: the main job end to end on the embedded sample corpus (:mod:`beat2g1.demo`), and what it
prints."""

from __future__ import annotations

import argparse

from beat2g1.command import Command


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    parser.add_argument("--sgdit-minutes", type=float, default=None, metavar="M",
                        help="wall minutes of SGDiT training, its step count fitted to them (default: "
                             "beat2g1.demo.BenchmarkDemoConfig.sgdit_minutes; 0: no SGDiT rows)")


def _run(args: argparse.Namespace) -> int:
    from beat2g1.demo import BenchmarkDemoConfig, run_demo
    from beat2g1.stages import StageLog

    stages = StageLog("demo")
    config = BenchmarkDemoConfig() if args.sgdit_minutes is None else BenchmarkDemoConfig(
        sgdit_minutes=args.sgdit_minutes)
    result = run_demo(args.out, benchmark=config, stages=stages)
    print_report(result, args.out, stages.elapsed)
    return 0 if not result.problems else 1


def print_report(result, out: str, wall_s: float) -> None:
    """What the demo wrote, one line per part (the long tables are in files: the build's in
    ``OUT/build_summary.txt``, the presets' in ``OUT/real_take/presets.txt``), then :func:`print_summary`."""
    from beat2g1.demo import BUILD_SUMMARY

    for path in result.written:
        print(f"wrote {path}")
    print(f"sample corpus in {out}/sample: {_sample_traits(f'{out}/sample/beat2g1_sample.json')}")
    build = result.build
    print(f"build: {build.kept} of {build.clips} clips kept from {build.takes} takes, {len(build.quarantined)} takes "
          f"quarantined (the sample corpus's deliberately broken files); its tables in {out}/{BUILD_SUMMARY}")
    print(f"verify: {'every shard matches the manifest' if not result.problems else result.problems}")
    if result.real_take is not None:
        real = result.real_take
        print(f"real BEAT2 take: {real.build.kept} of {real.build.clips} utterance clips kept in "
              f"{real.build.out} (dropped: {real.build.dropped or 'none'}); the presets side by side in {real.table}")
    for line in result.exports:
        print(line)
    print(f"ablation: {len(result.ablation.settings)} threshold settings in {result.ablation.seconds * 1e3:.1f} ms, "
          f"reports in {out}/dataset/ablation")
    if result.benchmark is not None:
        print(f"results in {out}/results; FGD encoder sha256 {result.benchmark.encoder_sha256}")
        for line in result.benchmark.renders:
            print(line)
    print_summary(result, out, wall_s)


def print_summary(result, out: str, wall_s: float) -> None:
    """The end of the demo: what was built and kept (the real take's share beside the sample's), the benchmark
    table, where the site, videos, dataset and export are, and the wall time of every step."""
    from rich.console import Console
    from rich.table import Table

    def share(report) -> str:
        return f"{report.kept} of {report.clips} clips kept ({100 * report.kept / max(report.clips, 1):.0f} %)"

    console = Console(width=max(200, Console().width))  # the table's method column holds the training budget
    console.rule("beat2g1 demo: what happened")
    console.print(f"built: the sample corpus, {result.build.takes} takes -> {share(result.build)}"
                  + ("" if result.real_take is None else f"; the real BEAT2 take: {share(result.real_take.build)}"),
                  highlight=False)
    if result.benchmark is not None:
        from benchmark.scoring import results_table

        console.print(results_table(result.benchmark.records))
        console.print(f"site:    {result.benchmark.site_index} (open it in a browser)", highlight=False)
        console.print(f"videos:  {out}/renders/*.mp4, {out}/export/replay/*.mp4, previews in "
                      f"{out}/results/*.previews/", highlight=False)
    console.print(f"dataset: {out}/dataset (manifest.json, shards, statistics.parquet, ablation/)", highlight=False)
    console.print(f"export:  {out}/export (mjlab, csv, gmr, with speech)", highlight=False)
    times = Table("step", "wall s", title=f"wall time per step: {wall_s:.0f} s in all", title_justify="left")
    for stage in result.times:
        times.add_row(stage.name, f"{stage.seconds:.1f}")
    console.print(times)


def _sample_traits(path: str) -> str:
    """One line on what the sample corpus's clean takes do (from its ``beat2g1_sample.json``)."""
    import json

    meta = json.loads(open(path).read())
    clean = [t for t in meta["takes"] if "defect" not in t and "broken" not in t]
    steps = [s for t in clean for s in t["motion"]["steps"]]
    floors = sorted({t["motion"]["floor_offset_m"] for t in clean} - {0.0})
    return (f"version {meta['sample_version']}, {len(meta['takes'])} takes; the {len(clean)} clean ones take "
            f"{len(steps)} steps (lift {min(s['height'] for s in steps) * 100:.0f}-"
            f"{max(s['height'] for s in steps) * 100:.0f} cm, {min(s['length_m'] for s in steps) * 100:.0f}-"
            f"{max(s['length_m'] for s in steps) * 100:.0f} cm long), dip "
            f"{min(t['motion']['dip']['depth'] for t in clean) * 100:.0f}-"
            f"{max(t['motion']['dip']['depth'] for t in clean) * 100:.0f} cm, one glitch frame each, floors at "
            + ", ".join(f"{f:+.2f} m" for f in floors) + " besides 0")


COMMAND = Command(
    name="demo", help="run the end-to-end demo on the embedded sample corpus",
    description="Load the G1 and write stick-figure previews of a few poses (with the robot asset's sha256), "
                "generate the sample corpus in BEAT2 format, segment it into utterance clips, retarget them to the "
                "G1, quality-filter them, render frames of a clip and run a threshold ablation; then train the FGD "
                "encoder, score the reference rows and the demo-size SGDiT trained for --sgdit-minutes of wall time "
                "(each with preview videos), render two val clips SGDiT beside the reference with their speech, and "
                "build the leaderboard site, all under OUT; a summary with every step's wall time at the end.",
    arguments=_arguments, run=_run)
