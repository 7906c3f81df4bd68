"""Input safety: hostile strings rendered inert, schema failures skipped with messages, ids, paths, duplicates."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest

from leaderboard import build_site
from leaderboard.schema import result_schema

from .conftest import metric, result_document, webp, write_result

SCRIPT = "<script>alert(1)</script>"
IMG = '"><img src=x onerror=alert(2)>'
HOSTILE = f"{SCRIPT}{IMG}</textarea></pre><!-- --> &amp; ' $x$"


def hostile_document() -> dict:
    doc = result_document("hostile")
    entry = doc["entry"]
    entry.update(method=HOSTILE, authors=[HOSTILE, "B"], hardware=HOSTILE, training_data=HOSTILE,
                 url="javascript:alert(3)")
    doc["encoder"]["recipe"] = {HOSTILE: HOSTILE}
    doc["dataset"]["split"] = HOSTILE[:64]
    doc["code"]["platform"] = HOSTILE
    for entry in doc["metrics"].values():
        entry["parameters"] = {"x": HOSTILE, HOSTILE: [HOSTILE]}
        entry["interval_method"] = HOSTILE
    doc["metrics"]["mm"].update(value=None, interval=None, note=HOSTILE)
    return doc


def test_hostile_strings_are_inert(results_dir, tmp_path):
    doc = hostile_document()
    path = write_result(results_dir, "hostile", document=doc, preview=True)
    doc = json.loads(path.read_text())
    doc["previews"][0]["caption"] = HOSTILE
    doc["previews"][0]["clip_id"] = HOSTILE
    path.write_text(json.dumps(doc), encoding="utf-8")
    write_result(results_dir, "plain")
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["hostile", "plain"] and not report.skipped
    files = [p for p in (tmp_path / "site").rglob("*") if p.is_file() and p.suffix != ".webp"]
    assert {p.suffix for p in files} == {".html", ".json", ".csv"}
    for file in files:
        if file.suffix == ".csv":
            continue  # CSV is plain data, checked below
        text = file.read_text(encoding="utf-8")
        for raw in ("<script>alert", "<img src=x", "onerror=alert(2)>", "</textarea>", 'href="javascript'):
            assert raw not in text, (file, raw)
        if file.suffix == ".html":
            scripts = ['<script type="application/json" id="board-data">', "<script>"]
            assert text.count("<script") == (2 if file.name == "index.html" else 0), file
            assert all(tag in text for tag in scripts) or file.name != "index.html"
    page = (tmp_path / "site" / "entries" / "hostile.html").read_text(encoding="utf-8")
    assert "&lt;script&gt;alert(1)&lt;/script&gt;&#34;&gt;&lt;img src=x onerror=alert(2)&gt;" in page
    assert "javascript:alert(3) <span class=\"muted\">(not an http(s) link)</span>" in page
    index = (tmp_path / "site" / "index.html").read_text(encoding="utf-8")
    assert "\\u003cscript\\u003ealert(1)\\u003c/script\\u003e" in index  # the JSON data block
    data = json.loads((tmp_path / "site" / "results.json").read_text(encoding="utf-8"))
    assert data["entries"][0]["method"] == HOSTILE  # lossless: JSON escapes only
    with (tmp_path / "site" / "results.csv").open(encoding="utf-8") as handle:
        assert next(csv.DictReader(handle))["method"] == HOSTILE  # CSV is data (text/csv), kept exact


def test_csv_formula_neutralised(results_dir, tmp_path):
    write_result(results_dir, "formula", method="=HYPERLINK(\"x\")")
    build_site(results_dir, tmp_path / "site")
    with (tmp_path / "site" / "results.csv").open(encoding="utf-8") as handle:
        assert next(csv.DictReader(handle))["method"] == "'=HYPERLINK(\"x\")"


def _set(doc: dict, dotted: str, value) -> dict:
    *head, last = dotted.split(".")
    node = doc
    for key in head:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return doc


@pytest.mark.parametrize(("field", "value", "expect"), [
    ("entry.id", KeyError, "field entry.id: required property is missing"),
    ("benchmark_version", "1", "field benchmark_version:"),
    ("entry.kind", "oracle", "field entry.kind:"),
    ("entry.id", "../evil", "field entry.id:"),
    ("entry.id", "Upper", "field entry.id:"),
    ("entry.id", "-dash", "field entry.id:"),
    ("metrics.fgd.label", "FID", "field metrics.fgd.label:"),
    ("metrics.fgd.interval", [3.0, 1.0], "field metrics.fgd.interval: low 3.0 is above high 1.0"),
    ("metrics.extra", {}, "field metrics.extra.label: required property is missing"),
    ("metrics.=cmd", metric("fgd", 1.0), "field metrics: '=cmd' does not match"),
    ("metrics.fgd", KeyError, "field metrics.fgd: required property is missing"),
    ("metrics.delta_div.unit", "", "field metrics.delta_div.unit:"),
    ("metrics.mm.group", "robot", "field metrics.mm.group:"),
    ("statistics.prediction.div", "0.4", "field statistics.prediction.div:"),
    ("encoder.sha256", "abc", "field encoder.sha256:"),
    ("per_clip.file", "../x.parquet", "field per_clip.file:"),
    ("previews", [{"clip_id": "c", "file": "../outside.webp", "caption": ""}], "field previews.0.file:"),
    ("previews", [{"clip_id": "c", "file": "/etc/passwd.webp", "caption": ""}], "field previews.0.file:"),
    ("previews", [{"clip_id": "c", "file": "a/../../b.webp", "caption": ""}], "field previews.0.file:"),
])
def test_schema_failures_are_skipped(results_dir, tmp_path, field, value, expect):
    write_result(results_dir, "good")
    path = write_result(results_dir, "bad")
    path.write_text(json.dumps(_set(json.loads(path.read_text()), field, value)), encoding="utf-8")
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["good"]
    assert [s.file for s in report.skipped] == ["bad.json"]
    assert expect in report.skipped[0].reason, report.skipped[0].reason
    assert not (tmp_path / "site" / "entries" / "bad.html").exists()
    assert "Method bad" not in (tmp_path / "site" / "index.html").read_text()


@pytest.mark.parametrize(("content", "expect"), [
    ("{", "not valid JSON"), ('{"result_format_version": NaN}', "NaN is not a JSON number"),
    ("[]", "field $:"), (b"\xff\xfe", "not UTF-8")])
def test_unreadable_files_are_skipped(results_dir, tmp_path, content, expect):
    (results_dir / "x.json").write_bytes(content if isinstance(content, bytes) else content.encode())
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == [] and report.skipped[0].file == "x.json" and expect in report.skipped[0].reason
    assert "x.json" in (tmp_path / "site" / "index.html").read_text()


def test_duplicate_id_second_skipped(results_dir, tmp_path):
    write_result(results_dir, "same", name="a-first", method="First")
    write_result(results_dir, "same", name="b-second", method="Second")
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["same"]
    assert report.skipped[0].file == "b-second.json" and "duplicate id 'same'" in report.skipped[0].reason
    assert "First" in (tmp_path / "site" / "entries" / "same.html").read_text()


def test_symlinked_preview_outside_is_refused(results_dir, tmp_path):
    secret = webp(tmp_path / "outside" / "secret.webp")
    path = write_result(results_dir, "linked")
    (results_dir / "linked.previews").mkdir()
    os.symlink(secret, results_dir / "linked.previews" / "c.webp")
    (results_dir / "linked.previews" / "fake.webp").write_text("<svg onload=alert(1)>")
    doc = json.loads(path.read_text())
    doc["previews"] = [{"clip_id": "c", "file": "linked.previews/c.webp", "caption": ""},
                       {"clip_id": "f", "file": "linked.previews/fake.webp", "caption": ""},
                       {"clip_id": "m", "file": "linked.previews/missing.webp", "caption": ""},
                       {"clip_id": "v", "file": "linked.previews/fake.mp4", "caption": ""},
                       {"clip_id": "p", "file": "linked.previews/real.mp4", "poster": "linked.previews/p.jpg",
                        "caption": ""}]
    (results_dir / "linked.previews" / "fake.mp4").write_text("<script>alert(1)</script>")
    (results_dir / "linked.previews" / "real.mp4").write_bytes(b"\0\0\0\x18ftypisom" + bytes(16))
    os.symlink(webp(tmp_path / "outside" / "p.webp"), results_dir / "linked.previews" / "p.jpg")
    path.write_text(json.dumps(doc))
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["linked"]
    assert any("previews.0.file leaves the result folder; preview refused" in w for w in report.warnings)
    assert any("previews.1.file is not a WebP file" in w for w in report.warnings)
    assert any("previews.3.file is not an MP4 file" in w for w in report.warnings)
    assert any("previews.4.poster is outside the folder, missing or not an image" in w for w in report.warnings)
    assert any("previews.2.file" in w and "missing" in w for w in report.warnings)
    copied = sorted(p.name for p in (tmp_path / "site" / "entries" / "linked").iterdir())
    assert copied == ["preview-0.mp4"]  # only the real video, without the poster from outside
    page = (tmp_path / "site" / "entries" / "linked.html").read_text()
    assert "<img" not in page and "poster=" not in page and page.count("<video") == 1


def test_per_clip_hash_mismatch_warns(results_dir, tmp_path):
    path = write_result(results_dir, "tampered")
    Path(path.with_name("tampered.clips.parquet")).write_bytes(b"PAR1")
    report = build_site(results_dir, tmp_path / "site")
    assert report.entries == ["tampered"]
    assert report.warnings == ["tampered.json: per-clip file does not match per_clip.sha256; no per-clip plots"]
    assert "<svg" not in (tmp_path / "site" / "entries" / "tampered.html").read_text()


def test_schema_is_draft_2020_12_and_fixture_valid():
    import jsonschema

    schema = result_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator(schema).validate(result_document("x"))
