"""The README's lists of declared things are checked against the declarations (commands, metrics, export formats,
extension recipes), so a new one that is not documented, or a documented one that is gone, fails here."""

import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"\n## {title}")
    end = README.find("\n## ", start + 4)
    return README[start:end if end > 0 else None]


def test_every_command_has_a_row_in_the_commands_table():
    from beat2g1.cli import COMMANDS

    table = _section("Commands")
    documented = set(re.findall(r"^\| `beat2g1 ([a-z-]+)", table, re.MULTILINE))
    assert documented == {command.name for command in COMMANDS}


def test_the_scoring_table_has_a_row_per_metric():
    from benchmark.scoring import METRIC_SET

    rows = re.findall(r"^\| ([^|]+) \| [↓↑] \|", _section("Scoring"), re.MULTILINE)
    labels = {label.strip() for row in rows for label in re.sub(r" \(.*\)", "", row).split(",")}
    assert labels == {metric.label for metric in METRIC_SET}


def test_the_export_list_has_an_item_per_format():
    from beat2g1.export import FORMATS

    items = dict(re.findall(r"^- \*\*`([a-z0-9]+)`\*\* \(([^)]*)\)", _section("Export"), re.MULTILINE))
    assert set(items) == set(FORMATS)
    for name, export in FORMATS.items():
        assert items[name].startswith(f"`{export.suffix}`, "), name
        rate = f"default {export.default_fps:g} fps" if export.default_fps else "native"
        assert rate in items[name], (name, items[name])


def test_the_extending_recipes_name_the_files_they_touch():
    """Each recipe lists the files a contributor touches; the ones that exist today must exist (the new file of
    each recipe is a pattern)."""
    recipes = _section("Extending beat2g1")
    named = set(re.findall(r"`((?:beat2g1|filters|benchmark|leaderboard|tests)/[A-Za-z0-9_./<>-]+)`", recipes))
    assert len(named) >= 10
    root = Path(__file__).resolve().parents[1]
    for name in named:
        if "<" not in name:
            assert (root / name).exists(), name
