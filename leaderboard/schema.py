"""The result file's JSON Schema (``schema/result.schema.json``, draft 2020-12) and validation against it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

SCHEMA_FILE = "result.schema.json"
_MAX_MESSAGE = 240


@dataclass(frozen=True)
class SchemaProblem:
    """One schema violation: the failing field as a dotted path (``$`` for the top level) and what is wrong."""

    field: str
    message: str

    def __str__(self) -> str:
        return f"field {self.field}: {self.message}"


@cache
def result_schema() -> dict[str, Any]:
    """The result JSON Schema shipped as package data."""
    return json.loads(resources.files("leaderboard").joinpath("schema", SCHEMA_FILE).read_text(encoding="utf-8"))


@cache
def _validator() -> jsonschema.Draft202012Validator:
    schema = result_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _field(path: Any) -> str:
    parts = [str(p) for p in path]
    return ".".join(parts) if parts else "$"


def _short(text: str) -> str:
    return text if len(text) <= _MAX_MESSAGE else text[: _MAX_MESSAGE - 1] + "…"


def validate(document: Any) -> list[SchemaProblem]:
    """Every schema problem of ``document``, deepest field first within the document order; empty when valid.

    For a ``required`` failure the field named is the missing property itself (``entry.id``), not its parent.
    """
    problems = []
    for error in sorted(_validator().iter_errors(document), key=lambda e: [str(p) for p in e.absolute_path]):
        path = list(error.absolute_path)
        if error.validator == "required" and isinstance(error.validator_value, list):
            missing = [k for k in error.validator_value if isinstance(error.instance, dict) and k not in error.instance]
            for key in missing:
                problems.append(SchemaProblem(_field([*path, key]), "required property is missing"))
            continue
        if error.validator == "additionalProperties" and isinstance(error.instance, dict):
            allowed = set(error.schema.get("properties", {}))
            for key in sorted(k for k in error.instance if k not in allowed):
                problems.append(SchemaProblem(_field([*path, key]), "unknown property"))
            continue
        problems.append(SchemaProblem(_field(path), _short(error.message)))
    return list(dict.fromkeys(problems))  # one error per missing property repeats the whole list
