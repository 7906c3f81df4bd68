"""Dependencies point one way: the core imports no other package of ours; leaderboard reads files only.

Command modules (``cli.py``, ``*_cli.py``: a command's parser beside its code, :mod:`beat2g1.command`) are the command
line, the one place allowed to join packages (``beat2g1 export`` reads datasets and submissions); every other module
keeps to its layer.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ["beat2g1/robot", "beat2g1/motion", "beat2g1/smplx", "beat2g1/beat2", "beat2g1/segment.py", "beat2g1/retarget",
        "beat2g1/clip_files.py", "beat2g1/rotations.py", "beat2g1/arrays.py", "beat2g1/atomic.py",
        "beat2g1/hashing.py", "beat2g1/quarantine.py", "beat2g1/fingerprint.py", "beat2g1/dynamics",
        "beat2g1/errors.py", "beat2g1/progress.py", "beat2g1/dependencies.py", "beat2g1/command.py"]
FORBIDDEN = {
    "core": ({"filters", "benchmark", "leaderboard", "beat2g1.cli", "beat2g1.demo"}, CORE),
    "filters": ({"benchmark", "leaderboard", "beat2g1.cli"}, ["filters"]),
    "pipeline": ({"benchmark", "leaderboard", "beat2g1.cli"}, ["beat2g1/dataset",
                                                               "beat2g1/pipeline", "beat2g1/inputs.py"]),
    "benchmark": ({"leaderboard", "beat2g1.cli", "filters", "beat2g1.pipeline", "beat2g1.demo"},
                  ["benchmark"]),
    "leaderboard": ({"beat2g1", "filters", "benchmark"}, ["leaderboard"]),
    # export: core + the dataset reader; a submission is adapted on the benchmark side (benchmark/export_source.py)
    "export": ({"filters", "benchmark", "leaderboard", "beat2g1.cli", "beat2g1.demo", "beat2g1.pipeline"},
               ["beat2g1/export"]),
    # render: core + the export's resampling; it shows motion, whoever reads it (the command reads every source)
    "render": ({"filters", "benchmark", "leaderboard", "beat2g1.cli", "beat2g1.demo", "beat2g1.pipeline",
                "beat2g1.dataset"}, ["beat2g1/render"]),
}


def is_command_module(path: Path) -> bool:
    return path.name == "cli.py" or path.name.endswith("_cli.py")


def imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("layer", FORBIDDEN)
def test_layer_imports(layer):
    forbidden, places = FORBIDDEN[layer]
    files = [p for place in places for p in ((ROOT / place).rglob("*.py") if (ROOT / place).is_dir()
                                              else [ROOT / place])
             if not is_command_module(p) or layer == "leaderboard"]
    assert files
    for path in files:
        for name in imports(path):
            assert not any(name == f or name.startswith(f + ".") for f in forbidden), f"{path}: imports {name}"


def test_errors_and_commands_are_the_core_of_every_package():
    """Every package's errors derive from beat2g1.errors and its commands from beat2g1.command, so the core modules
    those live in import nothing but the standard library and each other."""
    for name in ("errors.py", "command.py", "progress.py"):
        ours = {n for n in imports(ROOT / "beat2g1" / name) if n.split(".")[0] in ("beat2g1", "filters", "benchmark")}
        assert ours <= {"beat2g1.errors"}, (name, ours)
