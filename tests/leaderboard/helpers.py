"""Small readers for the built HTML (regular expressions over our own, regular markup)."""

from __future__ import annotations

import re
from pathlib import Path

TABLE = re.compile(r'<table class="board" data-group="([^"]+)">(.*?)</table>', re.S)
ROW = re.compile(r'<tr class="([^"]*)" data-entry="([^"]+)">(.*?)</tr>', re.S)
CELL = re.compile(r'<td class="([^"]*)" data-key="([^"]+)"', re.S)


def boards(index: Path) -> dict[str, list[tuple[str, str, dict[str, set[str]]]]]:
    """group slug -> [(entry id, row class, {metric key: cell classes})] in page order."""
    html = index.read_text(encoding="utf-8")
    out = {}
    for slug, body in TABLE.findall(html):
        out[slug] = [(entry, cls, {key: set(c.split()) for c, key in CELL.findall(cells)})
                     for cls, entry, cells in ROW.findall(body)]
    return out


def marks(rows: list[tuple[str, str, dict[str, set[str]]]], key: str) -> dict[str, str | None]:
    """entry id -> 'best' / 'second' / None for one column."""
    result = {}
    for entry, _, cells in rows:
        classes = cells[key]
        result[entry] = "best" if "best" in classes else "second" if "second" in classes else None
    return result
