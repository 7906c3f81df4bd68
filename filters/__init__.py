"""Quality filters: per-clip statistics of retargeted motion, and threshold rules applied separately.

The paper (ECHO-G, "Datasets and Preprocessing") drops clips that violate criteria on foot contact,
self-collision, joint continuity and limits, smoothness and high-frequency artefacts, and keeps only
pairs whose audio and motion durations differ by at most one frame.  Here each criterion is a module
with two separate parts:

* a **statistic** computed once per clip (numbers with units, namespaced ``"<filter>.<name>"``) from a
  :class:`ClipKinematics` (the motion, its forward kinematics computed once, the audio length):
  :mod:`~filters.self_collision`, :mod:`~filters.joint_limits`, :mod:`~filters.joint_continuity`,
  :mod:`~filters.smoothness`, :mod:`~filters.high_frequency`, :mod:`~filters.foot_contact`,
  :mod:`~filters.duration`; :func:`clip_statistics` gathers them into one row, and
  :class:`StatisticsTable` stores many rows as Parquet with the configuration and robot hash;
* a **rule** per threshold (:class:`Rule`: drop when ``statistic > threshold``), applied by
  :func:`decide` (one clip, a JSON-serialisable :class:`Decision` with every :class:`Failure`) or
  :func:`decide_table` (a whole table, vectorised), so thresholds change without recomputing
  statistics; :mod:`~filters.ablate` sweeps threshold grids over stored statistics.

Parameters and thresholds live in a versioned TOML configuration (:func:`load_config`, defaults in
``filters/defaults.toml`` with units and justifications).  This package imports only the core of
beat2g1 (``beat2g1.robot``, ``beat2g1.motion``, ``beat2g1.arrays``, ``beat2g1.rotations``).
"""

from filters.ablate import AblationResult, Grid, Setting, apply_grid, load_grid, parse_grid, write_reports
from filters.clip import ClipKinematics
from filters.config import (
    CONFIG_VERSION,
    DEFAULT_CONFIG_PATH,
    FILTERS,
    ConfigError,
    FilterConfig,
    config_from_dict,
    load_config,
)
from filters.decide import ALL_RULES, RULES, Decision, Failure, decide, decide_table, rule_fail_masks
from filters.rules import Rule
from filters.self_collision import CollisionFrames, SelfCollisionChecker, link_meshes
from filters.statistics import (
    METADATA_COLUMNS,
    STATISTICS,
    STATISTICS_VERSION,
    StatisticsTable,
    clip_row,
    clip_statistics,
)

__all__ = [
    "ALL_RULES", "CONFIG_VERSION", "DEFAULT_CONFIG_PATH", "FILTERS", "METADATA_COLUMNS", "RULES", "STATISTICS",
    "STATISTICS_VERSION", "AblationResult", "ClipKinematics", "CollisionFrames", "ConfigError", "Decision",
    "Failure", "FilterConfig", "Grid", "Rule", "SelfCollisionChecker", "Setting", "StatisticsTable", "apply_grid",
    "clip_row", "clip_statistics", "config_from_dict", "decide", "decide_table", "link_meshes", "load_config",
    "load_grid", "parse_grid", "rule_fail_masks", "write_reports",
]
