"""Frozen configuration dataclasses back from their JSON form (``dataclasses.asdict`` then ``json``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any


def dataclass_from_dict(cls: type, data: Mapping[str, Any]) -> Any:
    """``cls(**data)`` with JSON lists back as tuples.

    Raises:
        ValueError: fields ``cls`` does not have (the dict was written by a newer version).
    """
    unknown = sorted(set(data) - {f.name for f in dataclasses.fields(cls)})
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown fields {unknown} (written by a newer version?)")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


__all__ = ["dataclass_from_dict"]
