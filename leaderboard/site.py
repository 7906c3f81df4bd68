"""Build the static site: index (one table per comparability group + the paper's figures), entry pages, downloads."""

from __future__ import annotations

import base64
import hashlib
import shutil
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from markupsafe import Markup

from leaderboard.columns import Column, column_groups, statistic_titles, table_columns
from leaderboard.downloads import table_rows, write_csv, write_json
from leaderboard.load import ENTRY_ID, Skipped, load_results
from leaderboard.model import Result
from leaderboard.paper import load_paper
from leaderboard.plots import plots_for
from leaderboard.render import render
from leaderboard.table import Group, Row, build_groups


@dataclass
class BuildReport:
    """What :func:`build_site` did: pages written, entries shown, files skipped (with reasons) and warnings."""

    out_dir: Path
    index: Path
    entries: list[str] = field(default_factory=list)
    groups: list[str] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when no result file was skipped."""
        return not self.skipped


@dataclass(frozen=True)
class _PreviewLink:
    clip_id: str
    caption: str
    src: str
    poster: str | None = None
    duration_s: float | None = None

    @property
    def is_video(self) -> bool:
        return self.src.endswith(".mp4")


def _script() -> tuple[Markup, str]:
    """The sorting script (our own static file, not result data) and its CSP hash source."""
    text = resources.files("leaderboard").joinpath("templates", "sort.js").read_text(encoding="utf-8")
    digest = base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii")
    return Markup(text), f"'sha256-{digest}'"


def _board_data(groups: list[Group]) -> dict[str, object]:
    """Numbers (and method names) the sorting script reads; embedded as an escaped JSON script block."""
    return {"groups": {g.key.slug: {r.id: {"method": r.method.casefold(), **{c.key: c.value for c in r.cells}}
                                    for r in g.rows} for g in groups}}


def _entry_page(result: Result, row: Row, group: Group, columns: tuple[Column, ...], out: Path) -> list[Path]:
    if not ENTRY_ID.fullmatch(result.id):  # checked on load; checked again before it becomes a file name
        raise ValueError(f"unsafe entry id {result.id!r}")
    written, previews = [], []
    if result.previews:
        folder = out / "entries" / result.id
        folder.mkdir(parents=True, exist_ok=True)
        for k, preview in enumerate(result.previews):
            target = folder / f"preview-{k}{preview.path.suffix}"
            shutil.copyfile(preview.path, target)
            written.append(target)
            poster = None
            if preview.poster is not None:
                poster = folder / f"preview-{k}-poster{preview.poster.suffix}"
                shutil.copyfile(preview.poster, poster)
                written.append(poster)
            duration = None if preview.frames is None or preview.fps is None else preview.frames / preview.fps
            previews.append(_PreviewLink(preview.clip_id, preview.caption, f"{result.id}/{target.name}",
                                         None if poster is None else f"{result.id}/{poster.name}", duration))
    plots = []
    if result.per_clip is not None:
        plots = [(p, Markup(p.svg)) for p in plots_for(result.per_clip, result.raw["per_clip"]["sha256"])]
    page = out / "entries" / f"{result.id}.html"
    page.write_text(render("entry.html", result=result, group=group.key, status=row.status,
                           columns=[c for c in columns if c.key in result.metrics],
                           cells={c.key: c for c in row.cells}, warnings=list(result.warnings),
                           plots=[{"title": p.title, "clips": p.clips, "svg": svg} for p, svg in plots],
                           previews=previews, statistic_labels=statistic_titles(), script_hash="'none'"),
                    encoding="utf-8")
    return [page, *written]


def build_site(results_dir: str | Path, out_dir: str | Path) -> BuildReport:
    """Read every result file under ``results_dir`` and write the static leaderboard into ``out_dir``.

    Writes ``index.html``, ``entries/<id>.html`` (+ ``entries/<id>/preview-<k>.mp4|.webp`` and posters),
    ``results.json`` and ``results.csv``. Files that fail the schema or the safety checks are skipped (listed in
    the report and on the index page); nothing of them is rendered. Pages use relative links only, so the site works
    from ``file://``.
    """
    out = Path(out_dir)
    loaded = load_results(results_dir)
    columns = table_columns(r.raw["metrics"] for r in loaded.results)
    groups = build_groups(loaded.results, columns)
    by_id = {r.id: r for r in loaded.results}
    if (out / "entries").is_dir():
        shutil.rmtree(out / "entries")
    (out / "entries").mkdir(parents=True, exist_ok=True)
    report = BuildReport(out, out / "index.html", [r.id for g in groups for r in g.rows], [g.key.slug for g in groups],
                         list(loaded.skipped), list(loaded.warnings))
    paper = load_paper()
    script, script_hash = _script()
    report.index.write_text(render("index.html", groups=groups, columns=columns, column_groups=column_groups(columns),
                                   entries=len(by_id), skipped=loaded.skipped, paper=paper,
                                   paper_tables=paper.tables, board_data=_board_data(groups), script=script,
                                   script_hash=script_hash), encoding="utf-8")
    report.written.append(report.index)
    for group in groups:
        for row in group.rows:
            report.written.extend(_entry_page(by_id[row.id], row, group, columns, out))
    records = table_rows(groups, by_id, columns)
    report.written.append(write_json(out / "results.json", records, paper))
    report.written.append(write_csv(out / "results.csv", records))
    return report
