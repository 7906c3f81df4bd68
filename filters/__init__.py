"""Quality filters: per-clip statistics of retargeted motion, and threshold rules applied separately.

The paper (ECHO-G, "Datasets and Preprocessing") drops clips that violate criteria on foot contact,
self-collision, joint continuity and limits, smoothness and high-frequency artefacts, and keeps only
pairs whose audio and motion durations differ by at most one frame.  Here each criterion is **one
module** (:mod:`~filters.self_collision`, :mod:`~filters.joint_limits`, :mod:`~filters.joint_continuity`,
:mod:`~filters.smoothness`, :mod:`~filters.high_frequency`, :mod:`~filters.foot_contact`,
:mod:`~filters.duration`) declaring one :class:`Filter` (:mod:`filters.registry`, which lists them):

* a **statistic** computed once per clip (numbers with units, namespaced ``"<filter>.<name>"``) from a
  :class:`ClipKinematics` (the motion, its forward kinematics computed once, the audio length) under
  its **parameters** (:class:`Parameter`); :func:`clip_statistics` gathers every filter's into one row,
  and :class:`StatisticsTable` stores many rows as Parquet with the configuration and robot hash;
* its **rules** (:class:`Rule`: drop when ``statistic > threshold``), applied by :func:`decide` (one
  clip, a JSON-serialisable :class:`Decision` with every :class:`Failure`) or :func:`decide_table` (a
  whole table, vectorised), so thresholds change without recomputing statistics; :mod:`~filters.ablate`
  sweeps threshold grids over stored statistics;
* the **defaults** and justification of every parameter and threshold.

A configuration TOML overrides only what it names (:func:`load_config`; all defaults with units and
justifications in the generated ``filters/defaults.toml``).  :func:`register` adds a filter from
elsewhere.  :func:`statistics_code` is the code behind the statistics (fingerprinted in cache keys),
and :func:`filter_folder` (:mod:`filters.folder`) is ``beat2g1 filter``.  This package imports only the
core of beat2g1 (``beat2g1.robot``, ``beat2g1.motion``, ``beat2g1.arrays``, ``beat2g1.rotations``, ...).
"""

from filters.ablate import AblationResult, Grid, Setting, apply_grid, load_grid, parse_grid, write_reports
from filters.clip import ClipKinematics
from filters.config import (
    CONFIG_VERSION,
    DEFAULT_CONFIG_PATH,
    ConfigError,
    FilterConfig,
    Section,
    config_from_dict,
    default_config,
    defaults_toml,
    load_config,
)
from filters.decide import Decision, Failure, decide, decide_table, missing_rules, rule_fail_masks
from filters.folder import filter_folder
from filters.registry import (
    Filter,
    Parameter,
    all_rules,
    filter_names,
    register,
    registered,
    statistics_code,
    statistics_fingerprint,
    unregister,
)
from filters.rules import Rule
from filters.self_collision import CollisionFrames, SelfCollisionChecker, link_meshes
from filters.statistics import (
    METADATA_COLUMNS,
    STATISTICS_VERSION,
    StatisticsFileError,
    StatisticsTable,
    clip_row,
    clip_statistics,
    motion_statistics,
)

__all__ = [
    "CONFIG_VERSION", "DEFAULT_CONFIG_PATH", "METADATA_COLUMNS", "STATISTICS_VERSION", "AblationResult",
    "ClipKinematics", "CollisionFrames", "ConfigError", "Decision", "Failure", "Filter", "FilterConfig", "Grid",
    "Parameter", "Rule", "Section", "SelfCollisionChecker", "Setting", "StatisticsFileError", "StatisticsTable",
    "all_rules", "apply_grid", "clip_row", "clip_statistics", "config_from_dict", "decide", "decide_table",
    "default_config", "defaults_toml", "filter_folder", "filter_names", "link_meshes", "load_config", "load_grid",
    "missing_rules", "motion_statistics", "parse_grid", "register", "registered", "rule_fail_masks", "statistics_code",
    "statistics_fingerprint", "unregister", "write_reports",
]
