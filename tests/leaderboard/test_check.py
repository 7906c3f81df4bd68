"""``beat2g1 leaderboard check``: the demo's rows check clean against their release; each kind of mistake planted in
a contributed result file is named (one test per kind), and all of them at once in one run."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from beat2g1.cli import main
from benchmark.scoring.recheck import open_release, recheck_result
from leaderboard.check import CheckReport, check_results

#: The demo row each planted mistake is made in (its file is copied, then edited).
ROW = "random-clip"


def copy_row(results: Path, into: Path, row: str = ROW, name: str | None = None, entry_id: str | None = None) -> Path:
    """``results/row.json`` with its per-clip file and previews, copied into ``into`` as ``name.json`` (with the
    entry id ``entry_id``, default the row's)."""
    name = name or row
    into.mkdir(parents=True, exist_ok=True)
    record = json.loads((results / f"{row}.json").read_text())
    record["entry"]["id"] = entry_id or record["entry"]["id"]
    shutil.copyfile(results / f"{row}.clips.parquet", into / f"{name}.clips.parquet")
    if (results / f"{row}.previews").is_dir():
        shutil.copytree(results / f"{row}.previews", into / f"{name}.previews")
    record["per_clip"]["file"] = f"{name}.clips.parquet"
    record["previews"] = [{**p, **{k: p[k].replace(f"{row}.previews", f"{name}.previews")
                                   for k in ("file", "poster") if k in p}} for p in record["previews"]]
    path = into / f"{name}.json"
    path.write_text(json.dumps(record, indent=1, ensure_ascii=False))
    return path


def edit(path: Path, change: Callable[[dict], None]) -> None:
    record = json.loads(path.read_text())
    change(record)
    path.write_text(json.dumps(record, indent=1, ensure_ascii=False))


def check(folder: Path, dataset: Path | None) -> CheckReport:
    """What ``beat2g1 leaderboard check FOLDER --dataset DATASET`` checks."""
    release = open_release(dataset)
    return check_results(folder, verify=lambda raw, per_clip: recheck_result(raw, per_clip, release))


def _set(dotted: str, value) -> Callable[[dict], None]:
    def change(record: dict) -> None:
        *head, last = dotted.split(".")
        node = record
        for key in head:
            node = node[key]
        node[last] = value
    return change


def _scale(dotted: str, factor: float) -> Callable[[dict], None]:
    def change(record: dict) -> None:
        *head, last = dotted.split(".")
        node = record
        for key in head:
            node = node[key]
        node[last] = [v * factor for v in node[last]] if isinstance(node[last], list) else node[last] * factor
    return change


def _other_encoder(record: dict) -> None:
    record["encoder"]["sha256"] = record["metrics"]["fgd"]["parameters"]["encoder_sha256"] = "f" * 64


def _seed(record: dict) -> None:
    metric = record["metrics"]["foot_error"]
    metric["interval_method"] = metric["interval_method"].replace("seed 0", "seed 7")


def _unmarked_runtime(record: dict) -> None:
    record["metrics"]["ms_per_frame"].update(value=5.0, source="measured", parameters={}, note=None, n=1)


def _no_per_clip(path: Path) -> None:
    (path.parent / json.loads(path.read_text())["per_clip"]["file"]).unlink()


def _edited_per_clip(path: Path) -> None:
    per_clip = path.parent / json.loads(path.read_text())["per_clip"]["file"]
    table = pq.read_table(per_clip)
    pq.write_table(table.slice(1), per_clip)


#: name -> (how the file is edited, the kind named, the field named).
MISTAKES: dict[str, tuple[Callable, str, str]] = {
    "schema": (_set("entry.samples_per_input", "twenty"), "schema", "entry.samples_per_input"),
    "group": (_set("metrics.fgd.parameters.encoder_sha256", "e" * 64), "group",
              "metrics.fgd.parameters.encoder_sha256"),
    "encoder": (_other_encoder, "encoder", "encoder.sha256"),
    "manifest": (_set("dataset.manifest_sha256", "0" * 64), "dataset", "dataset.manifest_sha256"),
    "clip-list": (_set("dataset.clip_ids_sha256", "1" * 64), "dataset", "dataset.clip_ids_sha256"),
    "aggregate": (_scale("metrics.delta_div.value", 1.01), "aggregate", "metrics.delta_div.value"),
    "interval": (_scale("metrics.contact_sliding.interval", 0.9), "aggregate", "metrics.contact_sliding.interval"),
    "seed": (_seed, "aggregate", "metrics.foot_error.interval"),
    "statistics": (_scale("statistics.reference.jerk", 1.5), "aggregate", "statistics.reference.jerk"),
    "self-reported": (_unmarked_runtime, "self-reported", "metrics.ms_per_frame.source"),
    "hostile": (_set("entry.method", "Random clip<script>alert(1)</script>"), "hostile", "entry.method"),
    "per-clip missing": (_no_per_clip, "attachment", "per_clip.file"),
    "per-clip edited": (_edited_per_clip, "attachment", "per_clip.sha256"),
}


def plant(path: Path, mistake: str) -> None:
    change = MISTAKES[mistake][0]
    change(path) if change in (_no_per_clip, _edited_per_clip) else edit(path, change)


def test_the_demo_rows_check_clean_against_their_release(demo_benchmark):
    out, result = demo_benchmark
    report = check(out / "results", out / "dataset")
    assert report.problems == [] and len(report.files) == len(result.records)
    assert len(set(report.groups.values())) == 1


@pytest.mark.parametrize("mistake", sorted(MISTAKES))
def test_each_planted_mistake_is_named(demo_benchmark, tmp_path, mistake):
    out, _ = demo_benchmark
    path = copy_row(out / "results", tmp_path / "results")
    plant(path, mistake)
    _, kind, field = MISTAKES[mistake]
    report = check(tmp_path / "results", out / "dataset")
    assert (kind, field) in {(p.kind, p.field) for p in report.problems}, report.problems
    assert {p.kind for p in report.problems} == {kind}, report.problems  # nothing else is blamed


def test_clashing_entry_ids_are_named(demo_benchmark, tmp_path):
    out, _ = demo_benchmark
    copy_row(out / "results", tmp_path / "results")
    copy_row(out / "results", tmp_path / "results", name="again")  # the same entry id in a second file
    report = check(tmp_path / "results", out / "dataset")
    assert [(p.file, p.kind, p.field) for p in report.problems] == [(f"{ROW}.json", "clash", "entry.id")]


def printed_problems(text: str) -> dict[str, set[tuple[str, str]]]:
    """``file -> {(kind, field)}`` from what ``leaderboard check`` printed."""
    found, current = {}, None
    for line in text.splitlines():
        if line.startswith("  ") and current is not None:
            kind, _, rest = line.strip().partition(": field ")
            found[current].add((kind, rest.split(": ", 1)[0]))
        elif ".json: " in line:
            current = line.split(": ", 1)[0]
            found[current] = set()
    return found


def test_every_mistake_is_named_in_one_run(demo_benchmark, tmp_path, capsys):
    """One folder, one file per planted mistake plus a clash: one command lists all of them and exits 1."""
    out, _ = demo_benchmark
    folder = tmp_path / "results"
    names = {mistake: mistake.replace(" ", "-") for mistake in MISTAKES}
    for mistake, name in names.items():
        plant(copy_row(out / "results", folder, name=name, entry_id=name), mistake)
    copy_row(out / "results", folder, name="zz-clash", entry_id="aggregate")
    assert main(["leaderboard", "check", str(folder), "--dataset", str(out / "dataset")]) == 1
    printed = capsys.readouterr().out
    found = printed_problems(printed)
    for mistake, (_, kind, field) in MISTAKES.items():
        assert (kind, field) in found[f"{names[mistake]}.json"], (mistake, found[f"{names[mistake]}.json"])
    assert found["zz-clash.json"] == {("clash", "entry.id")}
    kinds = {kind for _, kind, _ in MISTAKES.values()} | {"clash"}
    assert len(kinds) >= 8 and all(f"{kind} " in printed.splitlines()[-1] for kind in kinds)


def test_without_a_release_the_files_are_still_checked(demo_benchmark, tmp_path, capsys):
    out, _ = demo_benchmark
    path = copy_row(out / "results", tmp_path / "results")
    plant(path, "aggregate")
    assert main(["leaderboard", "check", str(tmp_path / "results")]) == 1
    printed = capsys.readouterr().out
    assert "aggregate: field metrics.delta_div.value" in printed and "no release (pass --dataset DIR" in printed
    assert main(["leaderboard", "check", str(tmp_path / "missing")]) == 2
