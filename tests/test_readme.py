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
    from benchmark.scoring import BENCHMARK_VERSION, METRIC_SET

    assert f"## Scoring (`beat2g1 score`, `benchmark.scoring`, benchmark version {BENCHMARK_VERSION})" in README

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


def _command_row(command: str) -> str:
    rows = [line for line in _section("Commands").splitlines() if line.startswith(f"| `beat2g1 {command} ")]
    assert len(rows) == 1, command
    return rows[0]


def test_the_commands_table_lists_every_declared_choice():
    """Where a row lists a flag's choices (``--preset default\\|gmr``), they are the registry's names, so a new preset,
    executor, export format or model size that is not documented fails here."""
    from beat2g1.export import FORMATS
    from beat2g1.pipeline import EXECUTORS
    from beat2g1.pipeline.cli import SOURCES
    from beat2g1.retarget import PRESETS
    from benchmark.baselines.sgdit.config import MODEL_PRESETS

    registries = {("retarget", "--preset"): PRESETS, ("build", "--executor"): EXECUTORS,
                  ("export", "--format"): FORMATS, ("sgdit train", "--preset"): MODEL_PRESETS}
    for (command, flag), declared in registries.items():
        listed = re.search(rf"{flag} ([a-z0-9_]+(?:\\\|[a-z0-9_]+)+)", _command_row(command))
        assert listed and set(listed.group(1).split("\\|")) == set(declared), (command, flag)
    assert all(f"{source.flag} DIR" in _command_row("build") for source in SOURCES)


def test_the_reference_rows_and_the_filters_are_each_named():
    from benchmark.baselines.simple import REFERENCE_ROWS
    from filters.registry import BUILTIN

    start = README.index("**Reference rows**")
    assert set(re.findall(r"`([a-z0-9-]+)`", README[start:README.index("**SGDiT**", start)])) == set(REFERENCE_ROWS)
    assert set(BUILTIN) <= set(re.findall(r"`([a-z_]+)`", _section("Quality filters")))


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
