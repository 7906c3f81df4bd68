"""Jinja2 rendering (autoescape on for every template; result data is never marked safe)."""

from __future__ import annotations

import json
from functools import cache
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined


def http_url(value: Any) -> str | None:
    """``value`` when it is an http(s) URL (so it can be a link), otherwise None (shown as text, never linked)."""
    if isinstance(value, str) and value.lower().startswith(("https://", "http://")) and len(value) <= 2000:
        return value
    return None


def pretty_json(value: Any) -> str:
    """JSON text for a ``<pre>`` block (escaped by autoescape like any other string)."""
    return json.dumps(value, indent=1, ensure_ascii=False, sort_keys=False)


def short(value: str, length: int = 12) -> str:
    """The first ``length`` characters of a hash."""
    return value[:length]


@cache
def environment() -> Environment:
    """The site's Jinja2 environment: templates from ``leaderboard/templates``, autoescape always on."""
    env = Environment(loader=PackageLoader("leaderboard", "templates"), autoescape=True, undefined=StrictUndefined,
                      trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters.update(http_url=http_url, pretty_json=pretty_json, short=short)
    return env


def render(template: str, **context: Any) -> str:
    """Render one template of ``leaderboard/templates`` with ``context``."""
    return environment().get_template(template).render(**context)
