"""The metric parts of the result JSON Schema, generated from the metric declarations.

``leaderboard/schema/result.schema.json`` is checked in (the leaderboard reads it and never imports this
package).  Its metric parts are generated here from :data:`benchmark.scoring.METRIC_SET`; the rest (entry,
dataset, encoder, ...) is the hand-written result format and is kept as it is:

* ``properties.metrics``: every declared metric pinned to its label, group, direction and unit, with its
  definition (``description``), display precision (``x-decimals``), the benchmark version that introduced it
  (``x-since``), the columns it adds to the per-clip table (``x-columns``) and its per-clip panel (``x-plot``:
  title, prediction and reference columns, axis label; the leaderboard draws its panels from these); the
  version-1 metrics are required of every file, a later metric from its version on (``allOf``: one ``if
  benchmark_version >= v`` rule per later version), so version-1 result files still validate; any other key
  (an extension metric) is accepted in the generic metric shape;
* ``properties.benchmark_version``: at most the registry's version (:data:`benchmark.scoring.BENCHMARK_VERSION`);
* ``$defs.metric.properties.group``: the declared column groups, each with its ``title``;
* ``$defs.statistics``: the means every declared gap metric (and every weighted mean with a reference) is
  computed from, required by the same versions as their metrics.

Regenerate after changing a declaration: ``python -m benchmark.scoring.schema``; ``--check`` exits 1 when
the checked-in file is stale (the test suite runs the same check).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from benchmark.scoring.aggregation import recorded_statistic
from benchmark.scoring.declaration import KEY, MetricRegistry
from benchmark.scoring.metric_set import METRIC_SET

#: The checked-in schema (package data of ``leaderboard``), found beside this package in the source tree.
SCHEMA_PATH = Path(__file__).resolve().parents[2] / "leaderboard" / "schema" / "result.schema.json"
_NUMBER_OR_NULL = {"type": ["number", "null"]}


def metrics_schema(registry: MetricRegistry = METRIC_SET) -> dict[str, Any]:
    """``properties.metrics``: one pinned entry per declared metric, extension metrics in the generic shape."""
    properties = {}
    for m in registry:
        pinned = {"label": {"const": m.label}, "group": {"const": m.group}, "direction": {"const": m.direction},
                  "unit": {"const": m.unit}}
        properties[m.key] = {"title": m.label, "description": m.description, "x-decimals": m.decimals,
                             "x-since": m.since, "x-columns": list(m.columns),
                             "allOf": [{"$ref": "#/$defs/metric"}, {"properties": pinned}]}
        if m.plot is not None:
            properties[m.key]["x-plot"] = m.plot.to_schema(m)
    return {"type": "object",
            "description": "One object per metric, in table order. The declared metrics are pinned to their "
                           "label, group, direction and unit (x-decimals: places shown) and required from the "
                           "benchmark version that introduced them (x-since); any other key is an extension "
                           "metric in the generic shape.",
            "required": [m.key for m in registry if m.since == 1], "properties": properties,
            "propertyNames": {"pattern": f"^{KEY.pattern}$"},
            "additionalProperties": {"$ref": "#/$defs/metric"}}


def _statistics(registry: MetricRegistry, since: int | None = None) -> list[str]:
    return [recorded_statistic(m.aggregate) for m in registry
            if recorded_statistic(m.aggregate) is not None and (since is None or m.since == since)]


def statistics_schema(registry: MetricRegistry = METRIC_SET) -> dict[str, Any]:
    """``$defs.statistics``: the dataset means the declared gap (and referenced mean) metrics come from; those of
    version-1 metrics required."""
    titles = {recorded_statistic(m.aggregate): m.label.removeprefix("Δ") + (f" ({m.unit})" if m.unit else "")
              for m in registry if recorded_statistic(m.aggregate) is not None}
    return {"type": "object", "required": _statistics(registry, 1),
            "properties": {name: {**_NUMBER_OR_NULL, "title": title} for name, title in titles.items()},
            "propertyNames": {"pattern": f"^{KEY.pattern}$"}, "additionalProperties": dict(_NUMBER_OR_NULL)}


def version_rules(registry: MetricRegistry = METRIC_SET) -> list[dict[str, Any]]:
    """One rule per benchmark version after 1 that introduced metrics: a file of that version or later has
    them, and their statistics on both sides."""
    rules = []
    for version in sorted({m.since for m in registry if m.since > 1}):
        keys = [m.key for m in registry if m.since == version]
        sides = {"required": _statistics(registry, version)}
        rules.append({
            "if": {"required": ["benchmark_version"], "properties": {"benchmark_version": {"minimum": version}}},
            "then": {"properties": {"metrics": {"required": keys},
                                    "statistics": {"properties": {"prediction": sides, "reference": sides}}}},
            "description": f"benchmark version {version} added {', '.join(keys)}"})
    return rules


def result_schema(template: dict[str, Any], registry: MetricRegistry = METRIC_SET) -> dict[str, Any]:
    """``template`` (the result schema) with its metric parts generated from ``registry``."""
    schema = json.loads(json.dumps(template))
    schema["properties"]["metrics"] = metrics_schema(registry)
    schema["properties"]["benchmark_version"]["maximum"] = registry.version
    schema["$defs"]["statistics"] = statistics_schema(registry)
    rules = version_rules(registry)
    if rules:
        schema["allOf"] = rules
    else:
        schema.pop("allOf", None)
    schema["$defs"]["metric"]["properties"]["group"] = {"oneOf": [{"const": g.key, "title": g.title}
                                                                  for g in registry.groups]}
    schema["$defs"]["metric"]["properties"]["unit"] = {"type": "string", "maxLength": 32,
                                                       "description": "Unit of the value; empty when dimensionless."}
    return schema


def schema_text(schema: dict[str, Any]) -> str:
    """The file's text: 2-space JSON, UTF-8 characters kept, one trailing newline."""
    return json.dumps(schema, indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Regenerate the checked-in schema (or with ``--check`` only compare); 0 when it is (now) current."""
    parser = argparse.ArgumentParser(prog="python -m benchmark.scoring.schema", description=__doc__.split("\n")[0])
    parser.add_argument("--schema", type=Path, default=SCHEMA_PATH, help=f"schema file (default: {SCHEMA_PATH})")
    parser.add_argument("--check", action="store_true", help="do not write; exit 1 if the file is stale")
    args = parser.parse_args(argv)
    current = args.schema.read_text(encoding="utf-8")
    text = schema_text(result_schema(json.loads(current)))
    if text == current:
        print(f"{args.schema}: up to date")
        return 0
    if args.check:
        print(f"{args.schema}: stale; regenerate it with `python -m benchmark.scoring.schema`", file=sys.stderr)
        return 1
    args.schema.write_text(text, encoding="utf-8")
    print(f"wrote {args.schema}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
