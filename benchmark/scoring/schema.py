"""The metric parts of the result JSON Schema, generated from the metric declarations.

``leaderboard/schema/result.schema.json`` is checked in (the leaderboard reads it and never imports this
package).  Its metric parts are generated here from :data:`benchmark.scoring.METRIC_SET`; the rest (entry,
dataset, encoder, ...) is the hand-written result format and is kept as it is:

* ``properties.metrics``: every declared metric required, each pinned to its label, group, direction and
  unit, with its definition (``description``) and display precision (``x-decimals``); any other key (an
  extension metric) is accepted in the generic metric shape;
* ``$defs.metric.properties.group``: the declared column groups, each with its ``title``;
* ``$defs.statistics``: the means every declared gap metric is computed from.

Regenerate after changing a declaration: ``python -m benchmark.scoring.schema``; ``--check`` exits 1 when
the checked-in file is stale (the test suite runs the same check).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from benchmark.scoring.aggregation import Gap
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
                             "allOf": [{"$ref": "#/$defs/metric"}, {"properties": pinned}]}
    return {"type": "object",
            "description": "One object per metric, in table order. The declared metrics are required and pinned "
                           "to their label, group, direction and unit (x-decimals: places shown); any other "
                           "key is an extension metric in the generic shape.",
            "required": list(registry.keys()), "properties": properties,
            "propertyNames": {"pattern": f"^{KEY.pattern}$"},
            "additionalProperties": {"$ref": "#/$defs/metric"}}


def statistics_schema(registry: MetricRegistry = METRIC_SET) -> dict[str, Any]:
    """``$defs.statistics``: the dataset means every declared gap metric is the difference of."""
    names = [m.aggregate.statistic for m in registry if isinstance(m.aggregate, Gap)]
    return {"type": "object", "required": names, "properties": {name: dict(_NUMBER_OR_NULL) for name in names},
            "propertyNames": {"pattern": f"^{KEY.pattern}$"}, "additionalProperties": dict(_NUMBER_OR_NULL)}


def result_schema(template: dict[str, Any], registry: MetricRegistry = METRIC_SET) -> dict[str, Any]:
    """``template`` (the result schema) with its metric parts generated from ``registry``."""
    schema = json.loads(json.dumps(template))
    schema["properties"]["metrics"] = metrics_schema(registry)
    schema["$defs"]["statistics"] = statistics_schema(registry)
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
