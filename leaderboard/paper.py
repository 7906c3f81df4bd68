"""The paper's own figures (Table I and Table II), kept in ``paper_results.toml``; shown, never ranked."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources

from leaderboard.columns import declared_columns

PAPER_FILE = "paper_results.toml"


@dataclass(frozen=True)
class PaperRow:
    """One method's figures as printed in the paper (strings keep the printed precision; None = not reported)."""

    method: str
    figures: dict[str, str | None]

    def value(self, key: str) -> float | None:
        """The figure of column ``key`` as a number, or None."""
        text = self.figures.get(key)
        return None if text is None else float(text)


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables."""

    id: str
    caption: str
    columns: tuple[str, ...]
    rows: tuple[PaperRow, ...]


@dataclass(frozen=True)
class Paper:
    """The cited paper and its tables."""

    title: str
    authors: tuple[str, ...]
    source: str
    note: str
    tables: tuple[PaperTable, ...]

    @property
    def citation(self) -> str:
        """``First author et al., Title``."""
        lead = self.authors[0] + (" et al." if len(self.authors) > 1 else "")
        return f"{lead}, “{self.title}”"


def load_paper() -> Paper:
    """Read ``leaderboard/paper_results.toml``; check every column key and figure."""
    data = tomllib.loads(resources.files("leaderboard").joinpath(PAPER_FILE).read_text(encoding="utf-8"))
    known = [c.key for c in declared_columns()]
    tables = []
    for table in data["table"]:
        columns = tuple(table["columns"])
        if not set(columns) <= set(known):
            raise ValueError(f"{PAPER_FILE}: table {table['id']}: unknown columns {sorted(set(columns) - set(known))}"
                             " (the columns are the metrics declared in schema/result.schema.json)")
        rows = []
        for row in table["rows"]:
            figures = {key: None for key in known}
            for key in columns:
                figures[key] = str(row[key])
                float(figures[key])
            rows.append(PaperRow(row["method"], figures))
        tables.append(PaperTable(str(table["id"]), table["caption"], columns, tuple(rows)))
    meta = data["paper"]
    return Paper(meta["title"], tuple(meta["authors"]), meta["source"], meta["note"], tuple(tables))
