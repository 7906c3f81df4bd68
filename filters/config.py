"""The filter configuration: statistic parameters and rule thresholds, versioned, read from TOML.

A configuration file has ``version = 1`` and one table per filter (:data:`FILTERS`).  Every key of a
table is either

* a **statistic parameter** (role ``"statistic"``): it changes what is measured (cutoff frequency,
  contact-detector thresholds, collision geometry and pair policy).  Statistics record the values
  they were computed with, and decisions refuse a configuration whose parameters differ; or
* a **threshold** (role ``"threshold"``): the upper bound of the statistic of the same name (see
  :mod:`filters.rules`); changing it changes decisions, never statistics.  ``inf`` disables a rule.

Every key is required (copy ``filters/defaults.toml``, whose comments give each unit and
justification), unknown keys are errors, and integers are accepted where a float is expected.
"""

import hashlib
import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

CONFIG_VERSION = 1
DEFAULT_CONFIG_PATH = Path(__file__).with_name("defaults.toml")


class ConfigError(ValueError):
    """A configuration or grid file is malformed: the message names the file, the key and the fix."""


def _param(unit: str, choices: tuple[str, ...] | None = None, minimum: float = 0.0):
    return field(metadata={"role": "statistic", "unit": unit, "choices": choices, "minimum": minimum})


def _threshold(unit: str):
    return field(metadata={"role": "threshold", "unit": unit, "choices": None, "minimum": 0.0})


@dataclass(frozen=True)
class SelfCollisionConfig:
    """``[self_collision]``: see :mod:`filters.self_collision`."""

    geometry: str = _param("", ("convex_hull", "mesh"))
    pairs: str = _param("", ("exclude_parent_child_and_standing_contacts", "exclude_parent_child"))
    max_depth_m: float = _threshold("m")
    collision_fraction: float = _threshold("1")


@dataclass(frozen=True)
class JointLimitsConfig:
    """``[joint_limits]``: see :mod:`filters.joint_limits`."""

    margin_rad: float = _param("rad")
    max_violation_rad: float = _threshold("rad")
    near_limit_fraction: float = _threshold("1")


@dataclass(frozen=True)
class JointContinuityConfig:
    """``[joint_continuity]``: see :mod:`filters.joint_continuity`."""

    max_jump_rad: float = _threshold("rad/frame")
    max_speed_rad_s: float = _threshold("rad/s")
    root_max_jump_m: float = _threshold("m/frame")
    root_max_turn_rad: float = _threshold("rad/frame")


@dataclass(frozen=True)
class SmoothnessConfig:
    """``[smoothness]``: see :mod:`filters.smoothness`."""

    jerk_mean_m_s3: float = _threshold("m/s^3")
    jerk_p99_m_s3: float = _threshold("m/s^3")


@dataclass(frozen=True)
class HighFrequencyConfig:
    """``[high_frequency]``: see :mod:`filters.high_frequency`."""

    cutoff_hz: float = _param("Hz", minimum=1e-9)
    signal: str = _param("", ("velocity", "position"))
    window: str = _param("", ("hann", "none"))
    energy_share: float = _threshold("1")


@dataclass(frozen=True)
class FootContactConfig:
    """``[foot_contact]``: see :mod:`filters.foot_contact`."""

    contact_height_m: float = _param("m")
    contact_speed_m_s: float = _param("m/s")
    min_contact_frames: int = _param("frames", minimum=1)
    penetration_m: float = _threshold("m")
    longest_float_s: float = _threshold("s")
    slide_mean_m_s: float = _threshold("m/s")


@dataclass(frozen=True)
class DurationConfig:
    """``[duration]``: see :mod:`filters.duration`."""

    frame_difference: float = _threshold("frames")


SECTIONS: dict[str, type] = {
    "self_collision": SelfCollisionConfig,
    "joint_limits": JointLimitsConfig,
    "joint_continuity": JointContinuityConfig,
    "smoothness": SmoothnessConfig,
    "high_frequency": HighFrequencyConfig,
    "foot_contact": FootContactConfig,
    "duration": DurationConfig,
}
#: Filter names, in the order statistics and reports list them.
FILTERS: tuple[str, ...] = tuple(SECTIONS)


@dataclass(frozen=True)
class FilterConfig:
    """All filters' parameters and thresholds (one attribute per :data:`FILTERS` section).

    Attributes:
        version: configuration format version (:data:`CONFIG_VERSION`).
        source: where it was read from (not part of equality or of :attr:`sha256`).
    """

    version: int
    self_collision: SelfCollisionConfig
    joint_limits: JointLimitsConfig
    joint_continuity: JointContinuityConfig
    smoothness: SmoothnessConfig
    high_frequency: HighFrequencyConfig
    foot_contact: FootContactConfig
    duration: DurationConfig
    source: str = field(default="", compare=False)

    def section(self, name: str):
        if name not in SECTIONS:
            raise KeyError(f"unknown filter {name!r}; known: {', '.join(FILTERS)}")
        return getattr(self, name)

    def to_dict(self) -> dict:
        """``{"version": 1, "<filter>": {key: value}}``, JSON-ready (non-finite floats as ``"inf"`` strings)."""
        out: dict = {"version": self.version}
        for name in FILTERS:
            out[name] = {f.name: json_number(getattr(self.section(name), f.name)) for f in fields(SECTIONS[name])}
        return out

    @property
    def sha256(self) -> str:
        """Hex sha256 of the canonical JSON of :meth:`to_dict`: identifies the configuration in outputs."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def values(self, role: str) -> dict[str, object]:
        """``{"<filter>.<key>": value}`` of every key with ``role`` ``"statistic"`` or ``"threshold"``."""
        return {f"{name}.{f.name}": getattr(self.section(name), f.name)
                for name in FILTERS for f in fields(SECTIONS[name]) if f.metadata["role"] == role}

    def thresholds(self) -> dict[str, float]:
        return self.values("threshold")  # type: ignore[return-value]

    def statistic_parameters(self) -> dict[str, object]:
        return self.values("statistic")

    def with_thresholds(self, overrides: Mapping[str, float], source: str = "overrides") -> "FilterConfig":
        """A copy with some thresholds replaced, keyed ``"<filter>.<key>"``.

        Raises:
            ConfigError: a key is not a threshold (statistic parameters cannot change without
                recomputing the statistics), or a value is not a number >= 0.
        """
        known = self.thresholds()
        changed: dict[str, dict[str, float]] = {}
        for key, value in overrides.items():
            if key not in known:
                raise ConfigError(f"{source}: {key!r} is not a threshold; {_threshold_hint(key, self)}")
            name, item = key.split(".", 1)
            changed.setdefault(name, {})[item] = _check_value(
                SECTIONS[name], _field(SECTIONS[name], item), value, f"{source}: {key}")
        sections = {name: replace(self.section(name), **items) for name, items in changed.items()}
        return replace(self, **sections, source=f"{self.source} + {source}")


def _threshold_hint(key: str, config: FilterConfig) -> str:
    if key in config.statistic_parameters():
        return "it is a statistic parameter: recompute the statistics with a new configuration instead"
    return "thresholds are: " + ", ".join(config.thresholds())


def _field(cls: type, name: str):
    return next(f for f in fields(cls) if f.name == name)


def json_number(value: object) -> object:
    """Floats that JSON cannot hold (inf, nan) as the strings ``"inf"``, ``"-inf"``, ``"nan"``."""
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def _check_value(cls: type, f, value: object, where: str) -> object:
    meta = f.metadata
    if f.type is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {type(value).__name__} {value!r}")
        if meta["choices"] and value not in meta["choices"]:
            raise ConfigError(f"{where}: expected one of {', '.join(map(repr, meta['choices']))}, got {value!r}")
        return value
    if f.type is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer ({meta['unit']}), got {type(value).__name__} {value!r}")
    else:
        if isinstance(value, str) and value in ("inf", "Infinity"):  # JSON round trip of to_dict()
            value = math.inf
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number in {meta['unit'] or 'units of 1'}, "
                              f"got {type(value).__name__} {value!r}")
        value = float(value)
    if math.isnan(value) or value < meta["minimum"]:
        bound = "> 0" if meta["minimum"] > 0 and meta["minimum"] < 1 else f">= {meta['minimum']:g}"
        raise ConfigError(f"{where}: expected a value {bound} ({meta['unit'] or 'units of 1'}), got {value!r}")
    return value


def config_from_dict(data: Mapping, source: str = "<dict>") -> FilterConfig:
    """Build and validate a :class:`FilterConfig` from parsed TOML/JSON (see :meth:`FilterConfig.to_dict`).

    Raises:
        ConfigError: wrong version, unknown or missing table or key, or a value of the wrong type/range.
    """
    version = data.get("version")
    if version != CONFIG_VERSION:
        raise ConfigError(f"{source}: key 'version': expected {CONFIG_VERSION}, got {version!r}; "
                          f"start from {DEFAULT_CONFIG_PATH}")
    unknown = sorted(set(data) - set(SECTIONS) - {"version"})
    if unknown:
        raise ConfigError(f"{source}: unknown table or key {unknown[0]!r}; filters are: {', '.join(FILTERS)}")
    sections = {}
    for name, cls in SECTIONS.items():
        table = data.get(name)
        if not isinstance(table, Mapping):
            raise ConfigError(f"{source}: missing table [{name}]; copy it from {DEFAULT_CONFIG_PATH}")
        expected = {f.name: f for f in fields(cls)}
        extra = sorted(set(table) - set(expected))
        if extra:
            raise ConfigError(f"{source}: unknown key {name}.{extra[0]}; [{name}] has: {', '.join(expected)}")
        missing = [key for key in expected if key not in table]
        if missing:
            raise ConfigError(f"{source}: missing key {name}.{missing[0]} "
                              f"({expected[missing[0]].metadata['role']}); see {DEFAULT_CONFIG_PATH}")
        sections[name] = cls(**{key: _check_value(cls, f, table[key], f"{source}: {name}.{key}")
                                for key, f in expected.items()})
    return FilterConfig(version=CONFIG_VERSION, source=source, **sections)


def load_config(path: str | os.PathLike[str] | None = None) -> FilterConfig:
    """Read a configuration TOML (default: ``filters/defaults.toml``).

    Raises:
        ConfigError: the file is missing, is not valid TOML, or fails :func:`config_from_dict`.
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    data = read_toml(path, f"filter configuration file not found; start from {DEFAULT_CONFIG_PATH}")
    return config_from_dict(data, source=str(path))


def read_toml(path: str | os.PathLike[str], missing: str) -> dict:
    """Parse a TOML file; ``ConfigError`` naming the file if it is missing (with ``missing`` as the fix) or
    not valid TOML."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: {missing}") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
