"""The README's "Submitting to the leaderboard", followed end to end as written: a new submitter's folder on the demo's
release, validate -> score -> check (the contributor), check -> verify -> build (the maintainer), and the new row on
the site beside the demo's rows."""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

from beat2g1.cli import main
from tests.leaderboard.helpers import boards

README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")


def submission_commands() -> list[list[str]]:
    """The ``sh`` blocks of the README's section, command by command, in order (``beat2g1`` dropped)."""
    start = README.index("\n## Submitting to the leaderboard")
    section = README[start:README.index("\n## ", start + 4)]
    lines = [line.split("#")[0].strip() for block in re.findall(r"```sh\n(.*?)```", section, re.S)
             for line in block.splitlines()]
    commands = [shlex.split(line) for line in lines if line]
    assert commands and all(command[0] == "beat2g1" for command in commands), commands
    return [command[1:] for command in commands]


def test_the_readme_submission_path_end_to_end(demo_benchmark, tmp_path, monkeypatch, capsys):
    out, result = demo_benchmark
    commands = submission_commands()
    assert [c[:2] if c[0] == "leaderboard" else c[:1] for c in commands] == [
        ["validate"], ["score"], ["leaderboard", "check"],  # the contributor
        ["leaderboard", "check"], ["score"], ["leaderboard", "build"]]  # the maintainer
    assert "--verify" in commands[4]
    # The submitter's folder: a method of their own (the demo's random-clip motion under a new name); the release is
    # the demo's dataset, and results/ the demo's rows as the leaderboard's repository holds them.
    (tmp_path / "release").symlink_to(out / "dataset")
    shutil.copytree(out / "submissions" / "random-clip", tmp_path / "my-method")
    info = json.loads((tmp_path / "my-method" / "submission.json").read_text())
    info.update(method="My method", authors=["A. Submitter"])
    (tmp_path / "my-method" / "submission.json").write_text(json.dumps(info, indent=1))
    shutil.copytree(out / "results", tmp_path / "results")
    monkeypatch.chdir(tmp_path)
    for command in commands:
        assert main(command) == 0, (command, capsys.readouterr())
        printed = capsys.readouterr().out
        if command[:2] == ["leaderboard", "check"]:
            assert f"{len(result.records) + 1} result file(s), no problem; 1 comparability group(s)" in printed
        if "--verify" in command:
            assert "results/my-method.json: identical" in printed and "the result's own file" in printed
    record = json.loads((tmp_path / "results" / "my-method.json").read_text())
    assert record["entry"]["id"] == "my-method" and record["encoder"]["sha256"] == result.encoder_sha256
    (board,) = boards(tmp_path / "site" / "index.html").values()
    assert {entry for entry, _, _ in board} == {r["entry"]["id"] for r in result.records} | {"my-method"}
    assert (tmp_path / "site" / "entries" / "my-method.html").is_file()
