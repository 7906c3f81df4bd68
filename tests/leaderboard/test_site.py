"""Rendering: groups, ordering, marks, ties, nulls, reference rows, paper rows, downloads, entry pages, CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from leaderboard import build_site
from leaderboard.__main__ import main
from leaderboard.columns import declared_columns
from leaderboard.model import GroupKey

from .conftest import CLIPS, ENCODER_A, ENCODER_B, MANIFEST, write_result
from .helpers import boards, marks

SLUG_A = GroupKey(1, ENCODER_A, MANIFEST, "val", CLIPS).slug
SLUG_B = GroupKey(1, ENCODER_B, MANIFEST, "val", CLIPS).slug
SLUG_V2 = GroupKey(2, ENCODER_A, MANIFEST, "val", CLIPS).slug


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """One leaderboard with three groups (encoder A, encoder B, benchmark v2), built once for this module."""
    root = tmp_path_factory.mktemp("lb")
    results = root / "results"
    write_result(results, "ground-truth", kind="reference", method="Ground truth",
                 values={"fgd": 0.0, "delta_div": 0.0, "mm": 9.0})
    write_result(results, "sgdit", method="SGDiT", preview=True, with_video=True,
                 values={"fgd": 2.278, "delta_div": 0.320, "mm": 1.786, "ms_per_frame": None})
    write_result(results, "emage", kind="baseline", method="EMAGE+GMR",
                 values={"fgd": 4.976, "delta_div": 0.749, "mm": 0.0, "ms_per_frame": 21.3})
    write_result(results, "lsm", kind="baseline", method="GestureLSM+GMR",
                 values={"fgd": 5.008, "delta_div": 0.320, "mm": 1.016, "ms_per_frame": 20.5})
    write_result(results, "tie", method="Tie", values={"fgd": 2.278, "delta_div": 0.561, "mm": None})
    write_result(results, "partial", method="Partial", complete=False, values={"fgd": 0.5})
    write_result(results / "enc-b", "other-encoder", method="Other encoder", encoder=ENCODER_B, values={"fgd": 0.1})
    write_result(results / "v2", "next-version", method="Next version", benchmark_version=2, values={"fgd": 0.2})
    out = root / "site"
    return build_site(results, out)


def test_one_table_per_group(site):
    tables = boards(site.index)
    assert list(tables) == [SLUG_V2, SLUG_A, SLUG_B]
    assert [e for e, *_ in tables[SLUG_B]] == ["other-encoder"]
    assert [e for e, *_ in tables[SLUG_V2]] == ["next-version"]
    html = site.index.read_text()
    assert "FGD encoder <span class=\"hash\" title=\"" + ENCODER_B + "\">" + ENCODER_B[:12] in html
    assert "Benchmark v2" in html and "split <b>val</b>" in html


def test_order_reference_first_then_ranked_then_partial(site):
    rows = boards(site.index)[SLUG_A]
    assert [e for e, *_ in rows] == ["ground-truth", "sgdit", "tie", "emage", "lsm", "partial"]
    assert [c for _, c, _ in rows] == ["reference", "ranked", "ranked", "ranked", "ranked", "unranked"]


def test_marks_ties_and_nulls(site):
    rows = boards(site.index)[SLUG_A]
    # FGD: sgdit and tie share the best value; the reference (0.0) and the partial row (0.5) are not ranked.
    assert marks(rows, "fgd") == {"ground-truth": None, "sgdit": "best", "tie": "best", "emage": "second",
                                  "lsm": None, "partial": None}
    # ΔDiv: a tie for best (0.320), then the next distinct value is second.
    assert marks(rows, "delta_div") == {"ground-truth": None, "sgdit": "best", "tie": "second", "emage": None,
                                        "lsm": "best", "partial": None}
    # MM is higher-is-better; the reference's 9.0 is not ranked; tie's null is never marked.
    assert marks(rows, "mm")["sgdit"] == "best" and marks(rows, "mm")["lsm"] == "second"
    assert marks(rows, "mm")["tie"] is None and marks(rows, "mm")["ground-truth"] is None
    # ms/frame: sgdit is null (never marked); lsm 20.5 best, emage 21.3 second, the 6.0 of "tie" best.
    assert marks(rows, "ms_per_frame") == {"ground-truth": None, "sgdit": None, "tie": "best", "emage": None,
                                           "lsm": "second", "partial": None}
    cells = dict((e, c) for e, _, c in rows)
    assert "null" in cells["sgdit"]["ms_per_frame"] and "null" in cells["tie"]["mm"]


def test_intervals_and_arrows(site):
    html = site.index.read_text()
    assert '<span class="ci">2.050–2.506</span>' in html
    assert "MM <span class=\"arrow\">↑</span>" in html and "FGD <span class=\"arrow\">↓</span>" in html
    assert "cluster bootstrap over takes, 1000 resamples, seed 0; N = 8" in html


def test_paper_rows_separate_and_marked(site):
    html = site.index.read_text()
    measured, paper = html.split('<section class="paper" id="paper">')
    paper = paper.split("</section>")[0]
    assert "Reported in the paper, not reproduced here" in paper
    assert "ECHO-G: Embodied Co-speech Humanoid mOtion Generation" in paper
    for method in ("EMAGE+GMR", "GestureLSM+GMR", "Human-Retargeted", "ECHO-G (SGDiT)", "Audio-only", "Text-only"):
        assert f'<td class="method">{method}<span class="badge paper">reported in the paper</span>' in paper
    assert "18714" in paper and "0.050" in paper and "21.3" in paper
    assert 'class="best' not in paper and 'class="second' not in paper
    assert "data-entry" not in paper and "18714" not in measured
    assert paper.count('<tr class="paper">') == 6


def test_downloads(site):
    out = site.out_dir
    with (out / "results.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["entry_id"] for r in rows] == ["next-version", "ground-truth", "sgdit", "tie", "emage", "lsm", "partial",
                                            "other-encoder"]
    by_id = {r["entry_id"]: r for r in rows}
    assert by_id["other-encoder"]["encoder_sha256"] == ENCODER_B and by_id["next-version"]["benchmark_version"] == "2"
    assert by_id["sgdit"]["fgd"] == "2.278" and by_id["sgdit"]["ms_per_frame"] == ""
    assert by_id["sgdit"]["fgd_mark"] == "best" and by_id["ground-truth"]["ranked"] == "False"
    assert by_id["emage"]["split"] == "val" and by_id["emage"]["group"] == SLUG_A
    document = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [r["entry_id"] for r in document["entries"]] == [r["entry_id"] for r in rows]
    assert document["entries"][2]["fgd_low"] == pytest.approx(2.278 * 0.9)
    paper = document["paper_reported_not_reproduced"]
    assert [t["id"] for t in paper["tables"]] == ["I", "II"]
    assert paper["tables"][0]["rows"][3] == {"method": "ECHO-G (SGDiT)", "fgd": 2.278, "delta_div": 0.32, "mm": 1.786,
                                             "delta_ba": 0.063, "delta_jerk": 9.039, "foot_error": 0.008,
                                             "contact_sliding": 0.052, "ms_per_frame": 5.96,
                                             "peak_ram_delta_mb": 18542.0}
    assert "ms_per_frame" not in paper["tables"][1]["rows"][0]


def test_entry_page(site):
    page = (site.out_dir / "entries" / "sgdit.html").read_text(encoding="utf-8")
    assert page.count("<svg") >= 5 and "<?xml" not in page and "<!DOCTYPE svg" not in page
    assert '<img src="sgdit/preview-0.webp"' in page
    assert (site.out_dir / "entries" / "sgdit" / "preview-0.webp").read_bytes()[8:12] == b"WEBP"
    assert 'preview-1.mp4"' in page and "<video controls" in page and "autoplay" not in page
    assert 'poster="sgdit/preview-1-poster.jpg"' in page and 'data-duration="1.2000"' in page
    assert (site.out_dir / "entries" / "sgdit" / "preview-1.mp4").read_bytes()[4:8] == b"ftyp"
    for text in ("c" * 64, "d" * 64, "a" * 64, "cluster bootstrap over takes", "&#34;fps&#34;: 30", "val (8 clips"):
        assert text in page
    assert 'href="../index.html"' in page


def test_relative_links_only(site):
    for path in site.written:
        if path.suffix == ".html":
            html = path.read_text(encoding="utf-8")
            assert "http://" not in html.replace("http://www.w3.org", "")
            for prefix in ('src="/', 'href="/', 'src="http', "@import", "url(http", "url(//"):
                assert prefix not in html, (path, prefix)


def test_cli(results_dir, tmp_path, capsys):
    write_result(results_dir, "one", method="One")
    (results_dir / "junk.json").write_text("{not json", encoding="utf-8")
    assert main(["build", str(results_dir), "--out", str(tmp_path / "site")]) == 0
    captured = capsys.readouterr()
    assert "1 entries in 1 comparability group(s); 1 result file(s) skipped" in captured.out
    assert "junk.json" in captured.err and "not valid JSON" in captured.err
    assert main(["build", str(results_dir), "--out", str(tmp_path / "site"), "--strict"]) == 1
    assert main(["build", str(tmp_path / "missing"), "--out", str(tmp_path / "site")]) == 2


def test_rebuild_removes_stale_entries(results_dir, tmp_path):
    write_result(results_dir, "one")
    write_result(results_dir, "two")
    build_site(results_dir, tmp_path / "site")
    (results_dir / "two.json").unlink()
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["one"] and not Path(tmp_path / "site" / "entries" / "two.html").exists()


def test_columns_come_from_the_schema_with_their_units(site):
    html = site.index.read_text()
    head = html.split('<table class="board" data-group="')[1].split("</thead>")[0]
    assert 'ΔDiv <span class="arrow">↓</span></button><span class="unit">m</span>' in head
    assert 'MM <span class="arrow">↑</span></button><span class="unit">m</span>' in head
    assert '<th colspan="4" class="sep" scope="colgroup">Co-speech characteristics</th>' in head


def test_an_extension_metric_in_a_result_file_gets_a_column_in_its_group(results_dir, tmp_path):
    """A metric the schema does not declare (registered by a scorer extension) is shown from the result file
    alone: after the last column of its group; rows without it show "not in this result file"."""
    from .conftest import metric, result_document

    doc = result_document("with-extra")
    doc["metrics"]["root_height"] = {**metric("foot_error", 0.75), "label": "Root z", "direction": "higher"}
    write_result(results_dir, "with-extra", document=doc)
    write_result(results_dir, "plain", values={"fgd": 3.0})
    report = build_site(results_dir, tmp_path / "site")
    assert not report.skipped
    html = report.index.read_text()
    head = html.split("</thead>")[0]
    keys = [k.split('"')[0] for k in head.split('data-key="')[1:]]
    declared = [column.key for column in declared_columns()]  # the schema's, in table order
    robot = [column.key for column in declared_columns() if column.group == "robot"]
    after = declared.index(robot[-1]) + 1
    assert keys == ["method", *declared[:after], "root_height", *declared[after:]]
    assert robot[:3] == ["delta_jerk", "foot_error", "contact_sliding"]  # the paper's robot columns
    assert f'<th colspan="{len(robot) + 1}" class="sep" scope="colgroup">Robot motion quality</th>' in head
    (rows,) = boards(report.index).values()
    assert marks(rows, "root_height") == {"with-extra": "best", "plain": None}
    assert 'data-key="root_height" title="not in this result file">—' in html
    with (tmp_path / "site" / "results.csv").open(encoding="utf-8") as handle:
        by_id = {r["entry_id"]: r for r in csv.DictReader(handle)}
    assert by_id["with-extra"]["root_height"] == "0.75" and by_id["plain"]["root_height"] == ""
    page = (tmp_path / "site" / "entries" / "with-extra.html").read_text(encoding="utf-8")
    assert "<b>Root z</b>" in page and "Root z" not in (tmp_path / "site" / "entries" / "plain.html").read_text()


def test_a_stored_version_1_result_loads_and_is_grouped_apart(tmp_path):
    """A result file written by benchmark v1 (no physical-feasibility metrics, BA v1) still validates and
    renders, in its own group after the v2 one; its cells of the v2 columns are empty, never zero."""
    import shutil

    from .conftest import STORED_V1

    results = tmp_path / "results"
    (results / "v1").mkdir(parents=True)
    for path in (STORED_V1, STORED_V1.with_name("mean-pose-v1.clips.parquet")):
        shutil.copyfile(path, results / "v1" / path.name)
    write_result(results, "sgdit", method="SGDiT", benchmark_version=2)
    report = build_site(results, tmp_path / "site")
    assert report.ok and not report.warnings, (report.skipped, report.warnings)
    stored = json.loads(STORED_V1.read_text())
    v1 = GroupKey(1, stored["encoder"]["sha256"], stored["dataset"]["manifest_sha256"], "val",
                  stored["dataset"]["clip_ids_sha256"]).slug
    assert list(boards(report.index)) == [SLUG_V2, v1]
    ((entry, _, cells),) = boards(report.index)[v1]
    assert entry == "mean-pose-v1" and "null" in cells["zmp_outside"] and "null" in cells["over_limit"]
    page = (tmp_path / "site" / "entries" / "mean-pose-v1.html").read_text()
    assert "benchmark v1" in page and "ZMP out" not in page and "ba-excluded" not in page
    new = (tmp_path / "site" / "entries" / "sgdit.html").read_text()
    assert "ZMP out" in new and "Over limit" in new


def test_entry_page_reports_the_frames_beat_alignment_leaves_out(tmp_path):
    from .conftest import result_document

    document = result_document("sgdit", benchmark_version=2)
    document["metrics"]["delta_ba"]["parameters"] = {
        "trim_s": 2.0, "trim_policy": "per clip", "min_frames": 135, "frames_scored": 1600, "frames_excluded": 1000,
        "share_excluded": 0.625, "clips_without_ba": 2, "clips_shorter_than_min": 2}
    write_result(tmp_path / "results", "sgdit", document=document)
    report = build_site(tmp_path / "results", tmp_path / "site")
    page = (tmp_path / "site" / "entries" / "sgdit.html").read_text()
    assert report.ok and "leaves out 1000 of 1600 scored val frames (62.5%)" in page
    assert "2 clips without a BA (2 shorter than 135 frames)" in page
