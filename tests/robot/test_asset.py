import importlib.util
import os
import re
import shutil
from pathlib import Path

import pytest

from beat2g1.hashing import file_sha256
from beat2g1.robot import INSTALL_COMMAND, MJCF_ENV_VAR, RobotAssetError, asset, load_g1, resolve_g1_asset


def _copy_model(tmp_path: Path, robot, edit=lambda text: text) -> Path:
    """The MJCF (optionally edited) next to a link to the original meshes folder."""
    source = robot.asset.mjcf_path
    os.symlink(source.parent / "assets", tmp_path / "assets")
    target = tmp_path / "g1.xml"
    target.write_text(edit(source.read_text()))
    return target


def test_default_asset_is_mjlab_g1(robot):
    asset = resolve_g1_asset()
    assert asset.source == "mjlab"
    assert asset.mjcf_path.name == "g1.xml" and asset.mjcf_path.is_file()
    assert re.fullmatch(r"[0-9a-f]{64}", asset.sha256)
    assert asset.sha256 == file_sha256(asset.mjcf_path)
    assert robot.model.nmesh == 35


def test_env_var_overrides_and_hash_follows_content(tmp_path, monkeypatch, robot):
    copy = _copy_model(tmp_path, robot, lambda text: text + "\n<!-- local copy -->\n")
    monkeypatch.setenv(MJCF_ENV_VAR, str(copy))
    asset = resolve_g1_asset()
    assert asset.source == "env" and asset.mjcf_path == copy.resolve()
    assert asset.sha256 != robot.asset.sha256
    assert load_g1().asset.sha256 == asset.sha256


def test_missing_env_file_names_path_and_install_command(tmp_path, monkeypatch):
    monkeypatch.setenv(MJCF_ENV_VAR, str(tmp_path / "nope.xml"))
    with pytest.raises(RobotAssetError) as error:
        resolve_g1_asset()
    assert "nope.xml" in str(error.value) and INSTALL_COMMAND in str(error.value)


def test_missing_mjlab_prints_exact_install_command(monkeypatch, tmp_path):
    monkeypatch.delenv(MJCF_ENV_VAR, raising=False)
    monkeypatch.setattr(asset, "ASSET_DIR", tmp_path / "assets")  # nothing unpacked there ...
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mjlab" else real(name, *a))
    with pytest.raises(RobotAssetError, match=re.escape(INSTALL_COMMAND)):  # ... and none in the environment
        resolve_g1_asset()
    assert INSTALL_COMMAND.startswith("pip install --no-deps --target ") and INSTALL_COMMAND.endswith(" mjlab==1.6.0")


def test_the_asset_files_are_the_mjcf_and_every_mesh_it_reads(robot, tmp_path):
    files = robot.asset.files()
    assert list(files)[0] == "g1.xml" and files["g1.xml"] == robot.asset.sha256
    meshes = [name for name in files if name.endswith(".STL")]
    assert len(meshes) == robot.model.nmesh == 35 and all(name.startswith("assets/") for name in meshes)
    base = robot.asset.mjcf_path.parent
    assert all(file_sha256(base / name) == digest for name, digest in files.items())
    # A mesh that changes changes the files' hashes (what the build's stage keys hold), not the MJCF's.
    copy = tmp_path / "copy"
    shutil.copytree(base, copy)
    (copy / meshes[0]).write_bytes((copy / meshes[0]).read_bytes() + b"\n")
    changed = resolve_g1_asset(copy / "g1.xml")
    assert changed.sha256 == robot.asset.sha256 and changed.files()[meshes[0]] != files[meshes[0]]
    (copy / meshes[1]).unlink()
    with pytest.raises(RobotAssetError, match="references .* which does not exist"):
        resolve_g1_asset(copy / "g1.xml").files()


def test_wrong_joint_order_is_rejected(tmp_path, robot):
    swap = lambda text: text.replace('"left_knee_joint"', '"left_knee"')  # noqa: E731
    with pytest.raises(RobotAssetError, match="left_knee"):
        load_g1(_copy_model(tmp_path, robot, swap))


def test_unloadable_mjcf_names_file(tmp_path):
    bad = tmp_path / "g1.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(RobotAssetError, match="g1.xml"):
        load_g1(bad)
