import json

import cv2
import pytest

from beat2g1.cli import COMMANDS, build_parser, main
from beat2g1.robot import INSTALL_COMMAND


def test_demo_outputs(demo_run, robot):
    tmp_path, result = demo_run
    dataset = tmp_path / "dataset"
    assert (tmp_path / "sample" / "beat_english_v2.0.0" / "train_test_split.csv").is_file()
    assert result.problems == [] and result.build.kept > 50
    assert {"manifest.json", "statistics.parquet", "run_report.json"} <= {p.name for p in dataset.iterdir()}
    assert list(dataset.glob("shard-*.parquet"))
    assert {p.name for p in (dataset / "ablation").iterdir()} >= {"ablation.csv", "ablation.md", "ablation.png"}
    clip = cv2.imread(str(tmp_path / "g1_clip.png"))
    from beat2g1.render import choose_backend

    tile = 96 if choose_backend().backend else 2 * 260  # rendered tiles (tile_size), else front + side stick figures
    assert clip is not None and clip.shape[1] == 3 * tile
    (replay,) = (tmp_path / "export" / "replay").glob("*.mp4")
    assert replay.with_suffix(".jpg").is_file() and any("replayed in MuJoCo" in line and str(replay) in line
                                                        for line in result.exports)
    image = cv2.imread(str(tmp_path / "g1_poses.png"))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 1000
    assert image.std() > 10  # something was drawn
    meta = json.loads((tmp_path / "g1_poses.json").read_text())
    assert meta["robot_asset"]["sha256"] == robot.asset.sha256
    assert "standing (default)" in meta["poses"] and len(meta["joint_names"]) == 29


def test_robot_prints_hash_and_joints(robot, capsys):
    assert main(["robot"]) == 0
    out = capsys.readouterr().out
    assert robot.asset.sha256 in out and "right_wrist_yaw_joint" in out


def test_missing_asset_is_a_clean_error(tmp_path, capsys):
    assert main(["robot", "--mjcf", str(tmp_path / "missing.xml")]) == 2
    assert INSTALL_COMMAND in capsys.readouterr().err


@pytest.fixture(scope="module")
def segmented(tmp_path_factory):
    """``beat2g1 sample`` then ``beat2g1 segment`` into one folder, with what each printed."""
    import contextlib
    import io

    tmp_path, printed = tmp_path_factory.mktemp("cli"), []
    for command in (["sample", "--out", str(tmp_path / "sample")],
                    ["segment", "--beat2", str(tmp_path / "sample"), "--out", str(tmp_path / "seg"), "--quiet"]):
        with contextlib.redirect_stdout(io.StringIO()) as out:
            assert main(command) == 0
        printed.append(out.getvalue())
    return tmp_path, printed


def test_sample_then_segment(segmented):
    tmp_path, (sampled, out) = segmented
    assert "2_bram_0_2_2" in sampled
    assert "quarantined 1_ada_0_3_3: MotionFileError" in out and "segmentation" in out
    report = json.loads((tmp_path / "seg" / "segment_report.json").read_text())
    assert report["segment_config"]["max_clip_frames"] == 600
    clips = list((tmp_path / "seg" / "clips").glob("*.json"))
    assert len(clips) > 50
    assert sum(bool(t["error"]) for t in report["takes"]) == 3


def test_retarget_a_few_clips(segmented, tmp_path, capsys):
    import shutil

    cli, _ = segmented
    few = tmp_path / "few"
    few.mkdir()
    for path in sorted((cli / "seg" / "clips").glob("2_bram_0_1_1-*"))[:6]:
        shutil.copy(path, few)
    (few / "broken-000000.json").write_text("{}")
    capsys.readouterr()
    assert main(["retarget", "--clips", str(few), "--out", str(tmp_path / "g1"), "--body-model",
                 str(cli / "sample" / "standin_body_model.npz"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "retargeting (default)" in out and "quarantined broken-000000" in out
    report = json.loads((tmp_path / "g1" / "retarget_report.json").read_text())
    assert report["retarget_config"]["name"] == "default" and report["body_model_is_standin"]
    done = [r for r in report["clips"] if r["error"] is None]
    assert len(done) == 2 and all(r["penetration"] == 0 for r in done)
    clip = json.loads((tmp_path / "g1" / "clips" / f"{done[0]['clip_id']}.json").read_text())
    assert clip["robot_asset_sha256"] and clip["retarget_report"]["frames"] == done[0]["frames"]

    assert main(["filter", "--g1", str(tmp_path / "g1"), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    assert "quality filters" in capsys.readouterr().out
    assert len(list((tmp_path / "g1" / "clips").glob("*.decision.json"))) == 2
    grid = tmp_path / "grid.toml"
    grid.write_text('version = 1\n[sweep]\n"duration.frame_difference" = [1.0, 300.0]\n')
    stats = str(tmp_path / "q" / "statistics.parquet")
    assert main(["ablate", "--stats", stats, "--grid", str(grid), "--out", str(tmp_path / "abl")]) == 0
    assert (tmp_path / "abl" / "ablation.csv").is_file()
    grid.write_text('version = 1\n[sweep]\n"duration.no_such_key" = [1.0]\n')
    assert main(["ablate", "--stats", stats, "--grid", str(grid)]) == 2
    assert "no_such_key" in capsys.readouterr().err


def test_sample_body_model_only(tmp_path, capsys):
    assert main(["sample", "--body-model", str(tmp_path / "m.npz")]) == 0
    assert (tmp_path / "m.npz").is_file() and "NOT SMPL-X" in capsys.readouterr().out


@pytest.mark.parametrize("command", [[], *([command.name] for command in COMMANDS), ["sgdit", "train"],
                                     ["sgdit", "predict"], ["leaderboard", "build"]])
def test_help_on_every_subcommand(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([*command, "--help"])
    assert exit_.value.code == 0
    assert "usage: beat2g1" in capsys.readouterr().out


@pytest.mark.parametrize("package", ["beat2g1", "filters", "benchmark", "leaderboard"])
def test_every_package_runs_as_a_module(package):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", package, "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout


# Shared inputs (beat2g1.inputs): checked once before any work; a problem is exit 2 with one message naming the
# flag, the file and the fix, and nothing is written (no OUT, no cache).
@pytest.fixture(scope="module")
def sample(sample_corpus):
    """The sample corpus's language folder, its stand-in body model and one of its BEAT2 motion files."""
    from beat2g1.sample import BODY_MODEL_FILE

    root = sample_corpus[1]
    return root, root.parent / BODY_MODEL_FILE, sorted((root / "smplxflame_30").glob("*.npz"))[0]


def usage_error(argv: list[str], capsys, *expected: str) -> str:
    """Run the CLI; assert exit 2, no traceback and every ``expected`` piece in the one-line-per-problem stderr."""
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"beat2g1 {argv[0]}: ") and "Traceback" not in err
    for piece in expected:
        assert str(piece) in err, err
    return err


def test_missing_body_model_is_a_usage_error_before_any_work(sample, tmp_path, capsys):
    root, _, motion = sample
    missing, out = tmp_path / "SMPLX_NEUTRAL_2020.npz", tmp_path / "out"
    usage_error(["build", "--beat2", root, "--out", out, "--body-model", missing, "--quiet"], capsys,
                "--body-model", missing, "not found", "download SMPLX_NEUTRAL_2020.npz")
    usage_error(["build", "--beat2", root, "--out", out, "--body-model", missing, "--dry-run"], capsys, "--body-model")
    usage_error(["retarget", "--motions", motion, "--out", out, "--body-model", missing], capsys, "--body-model")
    assert not out.exists()


def test_a_beat2_motion_file_as_body_model_is_refused_once(sample, tmp_path, capsys):
    root, _, motion = sample
    out = tmp_path / "out"
    err = usage_error(["build", "--beat2", root, "--out", out, "--body-model", motion, "--quiet"], capsys,
                      "--body-model", motion, "missing key 'v_template'", "it is a motion file", "--motions")
    assert err.count("\n") == 1  # one message, not one per clip
    assert not out.exists()  # no cache: nothing was segmented
    usage_error(["retarget", "--motions", motion, "--out", out, "--body-model", motion], capsys, "motion file")
    usage_error(["score", tmp_path / "sub", "--dataset", tmp_path / "d", "--out", tmp_path / "r.json",
                 "--body-model", motion], capsys, "--body-model", "motion file")
    assert not out.exists()


def test_missing_beat2_root_is_a_usage_error(sample, tmp_path, capsys):
    _, body, _ = sample
    out = tmp_path / "out"
    usage_error(["build", "--beat2", tmp_path / "nope", "--out", out, "--body-model", body], capsys,
                "--beat2", tmp_path / "nope", "does not exist", "download BEAT2")
    usage_error(["segment", "--beat2", tmp_path / "nope", "--out", out], capsys, "--beat2", "download BEAT2")
    (tmp_path / "empty" / "smplxflame_30").mkdir(parents=True)
    usage_error(["build", "--beat2", tmp_path / "empty", "--out", out, "--body-model", body], capsys,
                "--beat2", "no takes found")
    assert not out.exists()


@pytest.mark.parametrize(("toml", "expected"), [("version = 1\n[nosuch]\nx = 1\n", "unknown table or key 'nosuch'"),
                                                ("version = [\n", "not valid TOML")])
def test_broken_filter_toml_is_a_usage_error(sample, tmp_path, capsys, toml, expected):
    root, body, _ = sample
    config, out = tmp_path / "filters.toml", tmp_path / "out"
    config.write_text(toml)
    usage_error(["build", "--beat2", root, "--out", out, "--body-model", body, "--filters", config], capsys,
                "--filters", config, expected)
    usage_error(["build", "--beat2", root, "--out", out, "--body-model", body, "--filters", tmp_path / "no.toml"],
                capsys, "--filters", "no.toml", "start from")
    g1 = tmp_path / "g1"
    (g1 / "clips").mkdir(parents=True)
    (g1 / "clips" / "a-000000.json").write_text("{}")
    usage_error(["filter", "--g1", g1, "--out", out, "--config", config], capsys, "--config", config, expected)
    assert not out.exists()


def test_unreadable_motions_or_clips_folder_is_a_usage_error(sample, tmp_path, capsys, monkeypatch):
    _, body, motion = sample
    out, empty = tmp_path / "out", tmp_path / "empty"
    empty.mkdir()
    build = ["build", "--out", out, "--body-model", body, "--motions"]
    usage_error([*build, tmp_path / "nope"], capsys, "--motions", tmp_path / "nope", "does not exist")
    usage_error([*build, motion], capsys, "--motions", "is not a folder")  # build takes folders only
    usage_error([*build, empty], capsys, "--motions", empty, "holds no .npy or .npz file")
    usage_error(["retarget", "--clips", empty, "--out", out, "--body-model", body], capsys,
                "--clips", empty, "holds no clip", "beat2g1 segment")
    usage_error(["filter", "--g1", empty, "--out", out], capsys, "--g1", empty / "clips", "beat2g1 retarget")
    (empty / "take.npz").write_bytes(motion.read_bytes())
    import beat2g1.inputs

    monkeypatch.setattr(beat2g1.inputs.os, "access", lambda path, mode: False)  # as root, chmod cannot deny
    usage_error([*build, empty], capsys, "--motions", empty, "cannot be read", "chmod")
    assert not out.exists()


def test_ray_executor_inputs_are_usage_errors(sample, tmp_path, capsys, monkeypatch):
    import sys

    root, body, _ = sample
    out = tmp_path / "out"
    build = ["build", "--beat2", root, "--out", out, "--body-model", body]
    usage_error([*build, "--executor", "ray", "--address", "head node:6379"], capsys, "--address", "HOST:PORT")
    usage_error([*build, "--address", "10.0.0.5:6379"], capsys, "--address", "only read by --executor ray")
    monkeypatch.setitem(sys.modules, "ray", None)  # Ray not importable
    usage_error([*build, "--executor", "ray"], capsys, "--executor ray", "pip install 'beat2g1[ray]'")
    assert not out.exists()


@pytest.mark.parametrize(("address", "ok"), [("auto", True), ("local", True), ("10.0.0.5:6379", True),
                                             ("ray://head:10001", True), ("[::1]:6379", True), ("head", False),
                                             ("head:0", False), ("head:70000", False), ("head:port", False),
                                             ("http://head:6379", False), ("ray://head", False), ("", False)])
def test_ray_address_form(address, ok):
    from beat2g1.inputs import InputError, check_ray_address

    if ok:
        check_ray_address(address)
    else:
        with pytest.raises(InputError, match="--address"):
            check_ray_address(address)


def test_missing_robot_asset_is_a_usage_error_before_any_work(sample, tmp_path, capsys, monkeypatch):
    root, body, _ = sample
    out = tmp_path / "out"
    monkeypatch.setenv("BEAT2G1_G1_MJCF", str(tmp_path / "g1.xml"))
    usage_error(["build", "--beat2", root, "--out", out, "--body-model", body], capsys,
                "$BEAT2G1_G1_MJCF", tmp_path / "g1.xml", INSTALL_COMMAND)
    assert not out.exists()


def test_valid_shared_inputs_pass(sample, tmp_path, capsys):
    root, body, _ = sample
    assert main(["build", "--beat2", str(root), "--out", str(tmp_path / "out"), "--body-model", str(body),
                 "--dry-run"]) == 0
    assert "summary: segment run" in capsys.readouterr().out


def test_help_texts_print_a_single_percent_sign(capsys):
    """argparse %-formats a command's help line but not its description: both print "95%", never "95%%"."""
    for argv in (["--help"], ["score", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        printed = capsys.readouterr().out
        assert "95%" in printed and "%%" not in printed, argv


def test_the_demo_ends_with_what_happened(demo_run, capsys):
    """The report is a line per part (the build's tables in a file) and ends with a summary: what was built and
    kept, where everything is, and every step's wall time."""
    from beat2g1.demo_cli import print_report

    out, result = demo_run
    steps = [stage.name for stage in result.times]
    assert steps[:4] == ["G1 poses", "sample corpus", "build the sample dataset", "verify the shards"]
    assert "threshold ablation" in steps and all(stage.seconds > 0 for stage in result.times)
    print_report(result, str(out), 123.0)
    printed = capsys.readouterr().out
    assert "dataset" in (out / "build_summary.txt").read_text() and f"{out}/build_summary.txt" in printed
    assert len(printed.splitlines()) < 60
    build = result.build
    assert f"{build.kept} of {build.clips} clips kept ({100 * build.kept / build.clips:.0f} %)" in printed
    assert "wall time per step: 123 s in all" in printed
    assert all(name in printed for name in steps) and f"{out}/dataset" in printed and f"{out}/export" in printed
