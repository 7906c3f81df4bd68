"""Keep/drop decisions: stored statistics compared with the configured thresholds, with every reason.

A clip is kept when it passes every rule of every filter (:mod:`filters.rules`: fail when
``not statistic <= threshold``).  :func:`decide` judges one statistics row and returns a
:class:`Decision` listing each failed rule with its statistic, value and threshold, plus all
thresholds and statistic parameters applied and the configuration's sha256: JSON-serialisable
(:meth:`Decision.to_json`), to be stored beside the clip.  :func:`decide_table` applies the same
rules to a whole :class:`~filters.statistics.StatisticsTable` at once (vectorised over clips), for
ablations.  Neither recomputes statistics; both refuse a configuration whose statistic parameters
differ from those the statistics were computed with.

A rule whose statistic column is absent (a row or table written before its filter existed) is *not
evaluated* (:mod:`filters.rules`): it neither keeps nor drops the clip, and :attr:`Decision.not_evaluated`
(and :func:`missing_rules` for a table) names it, so an ablation over an old table still measures every
other filter.  The rules applied are those of the configuration's filters (:attr:`FilterConfig.sections`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from filters import registry
from filters.config import FilterConfig, json_number
from filters.rules import Rule
from filters.statistics import StatisticsTable


@dataclass(frozen=True)
class Failure:
    """One failed rule: ``value`` of ``statistic`` exceeds ``threshold`` (or is NaN).

    Attributes:
        filter: filter name.
        rule: ``"<filter>.<threshold key>"``.
        statistic: the statistic column.
        value, threshold: in ``unit``.
        meaning: what the failure says about the clip.
    """

    filter: str
    rule: str
    statistic: str
    value: float
    threshold: float
    unit: str
    meaning: str

    def to_dict(self) -> dict:
        return {"filter": self.filter, "rule": self.rule, "statistic": self.statistic,
                "value": json_number(self.value), "threshold": json_number(self.threshold),
                "unit": self.unit, "meaning": self.meaning}

    @classmethod
    def from_dict(cls, data: Mapping) -> Failure:
        return cls(**{**data, "value": float(data["value"]), "threshold": float(data["threshold"])})


@dataclass(frozen=True)
class Decision:
    """Keep or drop one clip, and why.

    Attributes:
        clip_id: the row's ``clip_id`` (``""`` if the row has none).
        keep: no rule failed.
        failures: every failed rule, in filter and rule order.
        thresholds: every threshold applied, ``"<filter>.<key>" -> value``.
        parameters: the statistic parameters the statistics were computed with.
        config_version, config_sha256: the configuration (:attr:`FilterConfig.sha256`).
        not_evaluated: rules whose statistic the row lacks (written before the rule existed), in rule
            order; they neither keep nor drop the clip (serialised only when not empty).
    """

    clip_id: str
    keep: bool
    failures: tuple[Failure, ...]
    thresholds: dict[str, float] = field(default_factory=dict)
    parameters: dict[str, object] = field(default_factory=dict)
    config_version: int = 0
    config_sha256: str = ""
    not_evaluated: tuple[str, ...] = ()

    @property
    def failed_filters(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(f.filter for f in self.failures))

    def to_dict(self) -> dict:
        out = {"clip_id": self.clip_id, "keep": self.keep, "failures": [f.to_dict() for f in self.failures],
               "thresholds": {k: json_number(v) for k, v in self.thresholds.items()},
               "parameters": {k: json_number(v) for k, v in self.parameters.items()},
               "config_version": self.config_version, "config_sha256": self.config_sha256}
        if self.not_evaluated:
            out["not_evaluated"] = list(self.not_evaluated)
        return out

    def to_json(self) -> str:
        """Strict JSON (non-finite numbers as the strings ``"inf"``/``"nan"``)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    @classmethod
    def from_dict(cls, data: Mapping) -> Decision:
        return cls(clip_id=data["clip_id"], keep=bool(data["keep"]),
                   failures=tuple(Failure.from_dict(f) for f in data["failures"]),
                   thresholds={k: float(v) for k, v in data["thresholds"].items()},
                   parameters=dict(data["parameters"]), config_version=int(data["config_version"]),
                   config_sha256=data["config_sha256"], not_evaluated=tuple(data.get("not_evaluated", ())))

    @classmethod
    def from_json(cls, text: str) -> Decision:
        return cls.from_dict(json.loads(text))


def _same(a: object, b: object) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        return float(a) == float(b) or (math.isnan(float(a)) and math.isnan(float(b)))
    return a == b


def config_rules(config: FilterConfig) -> tuple[Rule, ...]:
    """The rules of ``config``'s filters, in filter then section order."""
    return tuple(rule for name in config.filter_names for rule in registry.get(name).rules)


def check_parameters(computed_with: Mapping[str, object], config: FilterConfig, where: str,
                     skip: tuple[str, ...] = ()) -> None:
    """Raise ``ValueError`` unless ``config``'s statistic parameters equal those the statistics used
    (parameters of the filters in ``skip``, whose rules are not evaluated, are not compared)."""
    for key, value in config.statistic_parameters().items():
        if key.split(".", 1)[0] in skip:
            continue
        if key not in computed_with:
            raise ValueError(f"{where}: statistic parameter {key!r} is not recorded; statistics must come "
                             "from filters.statistics.clip_statistics")
        if not _same(computed_with[key], value):
            raise ValueError(
                f"{where}: statistics were computed with {key} = {computed_with[key]!r}, but the configuration "
                f"({config.source or 'given'}) has {value!r}; recompute the statistics with this configuration "
                "or use the one they were computed with (only thresholds can change without recomputing)"
            )


def _unevaluated_filters(rules: tuple[Rule, ...], missing: set[str]) -> tuple[str, ...]:
    """Filters none of whose rules can be evaluated."""
    names = dict.fromkeys(rule.filter for rule in rules)
    return tuple(name for name in names if all(r.name in missing for r in rules if r.filter == name))


def decide(stats_row: Mapping[str, object], config: FilterConfig) -> Decision:
    """Judge one clip's statistics row (from :func:`filters.statistics.clip_statistics`/``clip_row``).

    Raises:
        ValueError: the row was computed with other statistic parameters than ``config``'s.
    """
    clip_id = str(stats_row.get("clip_id", ""))
    rules = config_rules(config)
    missing = tuple(rule.name for rule in rules if rule.column not in stats_row)
    check_parameters({k: stats_row[k] for k in config.statistic_parameters() if k in stats_row}, config,
                     f"clip {clip_id!r}" if clip_id else "statistics row",
                     skip=_unevaluated_filters(rules, set(missing)))
    thresholds = config.thresholds()
    failures = []
    for rule in rules:
        if rule.name in missing:
            continue
        value, threshold = float(stats_row[rule.column]), float(thresholds[rule.name])
        if rule.fails(value, threshold):
            failures.append(Failure(rule.filter, rule.name, rule.column, value, threshold, rule.unit, rule.meaning))
    return Decision(clip_id=clip_id, keep=not failures, failures=tuple(failures), thresholds=thresholds,
                    parameters=config.statistic_parameters(), config_version=config.version,
                    config_sha256=config.sha256, not_evaluated=missing)


def missing_rules(table: StatisticsTable, config: FilterConfig) -> tuple[str, ...]:
    """Rules of ``config`` whose statistic column ``table`` lacks (not evaluated), in rule order."""
    return tuple(rule.name for rule in config_rules(config) if rule.column not in table.columns)


def rule_fail_masks(table: StatisticsTable, config: FilterConfig) -> dict[str, np.ndarray]:
    """``"<filter>.<key>" -> (N,) bool``: clips failing each rule under ``config``'s thresholds (all False for
    a rule that is not evaluated, :func:`missing_rules`)."""
    rules, missing = config_rules(config), set(missing_rules(table, config))
    check_parameters(table.config.statistic_parameters(), config, "statistics table",
                     skip=_unevaluated_filters(rules, missing))
    thresholds = config.thresholds()
    return {rule.name: np.zeros(len(table), dtype=bool) if rule.name in missing
            else rule.fails(table.column(rule.column).astype(np.float64, copy=False), thresholds[rule.name])
            for rule in rules}


def decide_table(table: StatisticsTable, config: FilterConfig) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Vectorised :func:`decide` over a table: ``(keep (N,), {filter: (N,) failed any of its rules})``."""
    masks = rule_fail_masks(table, config)
    rules = config_rules(config)
    failed = {name: np.logical_or.reduce([masks[rule.name] for rule in rules if rule.filter == name]
                                         + [np.zeros(len(table), dtype=bool)])
              for name in config.filter_names}
    keep = ~np.logical_or.reduce(list(failed.values()))
    return keep, failed
