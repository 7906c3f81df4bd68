"""The lock: constraints.txt pins every package at an exact version, `make` installs with it, and every library a
build stage runs is pinned there at the version installed (so a fresh machine gets the same cache keys and bytes)."""

import re
from importlib.metadata import version
from pathlib import Path

from beat2g1.pipeline import Beat2Source, make_job
from beat2g1.retarget import RetargetConfig
from beat2g1.robot import resolve_g1_asset
from beat2g1.segment import SegmentConfig
from filters import load_config

ROOT = Path(__file__).resolve().parents[1]


def _lock() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, separator, pinned = line.partition("==")
            assert separator and re.fullmatch(r"[A-Za-z0-9._-]+", name) and pinned, line  # exact pins only
            pins[re.sub(r"[-_.]+", "-", name).lower()] = pinned
    return pins


def test_make_installs_everything_with_the_lock():
    makefile = (ROOT / "Makefile").read_text()
    recipe = makefile[makefile.index("$(STAMP):"):makefile.index("\ndemo:")]
    assert "$(CONSTRAINTS)" in recipe.splitlines()[0]  # a changed lock reinstalls
    installs = [line for line in recipe.splitlines() if re.search(r"\bpip\b|\buv\b|\$\((PIP|UV)\)", line)
                and not line.strip().startswith("#")]
    assert installs and all(line.strip().startswith(("$(PIP) ", "$(UV) ")) for line in installs), installs
    for installer in ("PIP", "UV"):
        assert re.search(rf"^{installer} := .*--constraint \$\(CONSTRAINTS\)", makefile, re.MULTILINE), installer
    assert "uv" in _lock()  # the installer itself is pinned
    assert "--target $(G1_ASSETS)" in recipe  # the G1 asset outside the environment: no dependency conflicts


def test_every_library_a_stage_runs_is_pinned_at_its_installed_version():
    lock = _lock()
    job = make_job("cache", Beat2Source("corpus"), SegmentConfig(), RetargetConfig(), load_config(), "body", "sha",
                   resolve_g1_asset().files())
    libraries = {name for identity in job.identities.values() for name in identity["dependencies"]} - {"python"}
    assert {"mink", "mujoco", "daqp", "numpy", "scipy", "pin", "python-fcl", "trimesh"} <= libraries
    assert {name: lock.get(name) for name in libraries} == {name: version(name) for name in libraries}
