import json
import math
import tomllib

import pytest

from filters import (
    DEFAULT_CONFIG_PATH,
    ConfigError,
    all_rules,
    config_from_dict,
    default_config,
    defaults_toml,
    filter_names,
    load_config,
    registered,
)
from filters.registry import BUILTIN


def defaults() -> dict:
    with open(DEFAULT_CONFIG_PATH, "rb") as handle:
        return tomllib.load(handle)


def write(tmp_path, data: dict, name: str = "filters.toml"):
    def value(v):
        return "inf" if v == math.inf else json.dumps(v)
    lines = [f"version = {data['version']}"] if "version" in data else []
    for section, table in data.items():
        if section == "version":
            continue
        lines.append(f"[{section}]")
        lines += [f"{key} = {value(v)}" for key, v in table.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_defaults_load_and_every_threshold_has_exactly_one_rule(config):
    assert config.version == 1 and config.filter_names == filter_names() == BUILTIN
    assert list(config.thresholds()) == [rule.name for rule in all_rules()]
    assert all(rule.column == rule.name == f"{rule.filter}.{rule.key}" for rule in all_rules())
    assert config.self_collision.collision_fraction == math.inf
    assert config.high_frequency.cutoff_hz == 6.0
    # The speed check moved from joint_continuity (max_jump_rad 0.5 -> 1.25, max_speed_rad_s 15 -> inf) to the
    # torque filter's per-motor velocity_peak_ratio rule (1.0), whose over_limit_share rule went (implied by the two
    # peaks).  The configuration's sha256 (outputs of builds record it) is written into defaults.toml by the command
    # that writes the file, so a change to it shows in that file's diff (and the test below keeps the file current).
    assert config.joint_continuity.max_speed_rad_s == math.inf and config.torque.velocity_peak_ratio == 1.0
    assert f"sha256 (recorded with every statistics table and dataset): {config.sha256}\n" in \
        DEFAULT_CONFIG_PATH.read_text()


def test_defaults_toml_is_generated_from_the_declarations():
    """filters/defaults.toml is derived: regenerate it with `python -m filters defaults --write`."""
    assert DEFAULT_CONFIG_PATH.read_text() == defaults_toml()
    assert load_config(DEFAULT_CONFIG_PATH) == default_config()
    assert all(item.why for f in registered() for item in f.items)   # every default is justified


def test_every_default_key_is_commented_with_its_unit():
    lines = DEFAULT_CONFIG_PATH.read_text().splitlines()
    for i, line in enumerate(lines):
        if "=" in line and not line.startswith("#") and not line.startswith("version"):
            start = i
            while lines[start - 1].startswith("#"):                  # the comment block above the key
                start -= 1
            comment = " ".join(lines[start:i])
            assert comment.startswith(("# statistic", "# threshold")), line
            assert len(comment) > 40, line


def test_round_trip_through_json_and_hash(config):
    again = config_from_dict(json.loads(json.dumps(config.to_dict())), "json")
    assert again == config and again.sha256 == config.sha256
    changed = config.with_thresholds({"self_collision.max_depth_m": 0.05})
    assert changed.self_collision.max_depth_m == 0.05 and changed.sha256 != config.sha256


def test_user_file_with_ints_for_floats(tmp_path):
    data = defaults()
    data["duration"]["frame_difference"] = 2
    config = load_config(write(tmp_path, data))
    assert config.duration.frame_difference == 2.0 and isinstance(config.duration.frame_difference, float)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["smoothness"].update(jerk_median=1.0), r"unknown key smoothness\.jerk_median"),
    (lambda d: d["high_frequency"].update(cutoff_hz="6 Hz"), r"high_frequency\.cutoff_hz: expected a number"),
    (lambda d: d["foot_contact"].update(min_contact_frames=2.5), r"foot_contact\.min_contact_frames: expected an int"),
    (lambda d: d["self_collision"].update(geometry="spheres"), r"self_collision\.geometry: expected one of"),
    (lambda d: d["joint_limits"].update(max_violation_rad=-1.0), r"joint_limits\.max_violation_rad: expected a value"),
    (lambda d: d.update(hands={"x": 1}), r"unknown table or key 'hands'"),
    (lambda d: d.update(version=2), r"key 'version': expected 1"),
])
def test_bad_files_name_the_file_and_key(tmp_path, edit, message):
    data = defaults()
    edit(data)
    path = write(tmp_path, data)
    with pytest.raises(ConfigError, match=message) as error:
        load_config(path)
    assert str(path) in str(error.value)


def test_a_file_overrides_only_what_it_names(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("version = 1\n[smoothness]\njerk_p99_m_s3 = 600\n")
    config = load_config(path)
    assert config.smoothness.jerk_p99_m_s3 == 600.0
    assert config.with_thresholds({"smoothness.jerk_p99_m_s3": 800.0}) == default_config()
    path.write_text("version = 1\n[smoothness]\njerk_p99 = 600\n")
    with pytest.raises(ConfigError, match=r"unknown key smoothness\.jerk_p99; \[smoothness\] has: jerk_mean") as error:
        load_config(path)
    assert str(path) in str(error.value)
    with pytest.raises(ConfigError, match=r"mine: 'duration' must be a table"):
        config_from_dict({"version": 1, "duration": 3}, "mine")


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("version = = 1\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(tmp_path / "bad.toml")


def test_with_thresholds_refuses_statistic_parameters(config):
    with pytest.raises(ConfigError, match="statistic parameter"):
        config.with_thresholds({"high_frequency.cutoff_hz": 8.0})
    with pytest.raises(ConfigError, match="not a threshold"):
        config.with_thresholds({"smoothness.jerk": 8.0})
