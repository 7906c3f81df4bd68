"""The filter registry: one :class:`Filter` declaration per filter module, listed here once.

A filter is one module that declares, at module level, by keyword (the declarations take no positional
arguments), ::

    FILTER = Filter(
        name="smoothness",
        statistics=statistics,            # (ClipKinematics, Section) -> {"<name>.<statistic>": value}
        parameters=(Parameter(...), ...),  # what is measured (recorded in every statistics row)
        rules=(Rule(...), ...),            # upper bounds on its statistics, applied later by `decide`
    )

with each parameter's and rule's default, unit and justification.  Everything else derives from the
declarations: the configuration sections and their defaults (:mod:`filters.config`,
``filters/defaults.toml`` is generated from them), the statistics row (:mod:`filters.statistics`), the
rules that :mod:`filters.decide` and :mod:`filters.ablate` apply, and the code of the statistics
(:func:`statistics_code`, fingerprinted in the build's cache keys).

Built-in filters are the modules of :data:`BUILTIN`, registered in that order on first use (the order
of the statistics columns and of every report).  :func:`register` adds another one (appended after the
built-ins); :func:`unregister` removes it again.  Registration is per process: a filter registered at
run time must be registered in every worker process too (import its module there), or its
statistics are not computed.
"""

from __future__ import annotations

import ast
import functools
import importlib
import importlib.util
import inspect
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import ModuleType

from beat2g1.fingerprint import Code, code_of, imported_modules, module_closure, module_code
from filters.rules import Rule

#: Built-in filter modules (``filters.<name>``, each with a ``FILTER``), in report and column order.
BUILTIN: tuple[str, ...] = ("self_collision", "joint_limits", "joint_continuity", "smoothness", "high_frequency",
                            "foot_contact", "duration", "balance", "torque")


@dataclass(frozen=True, kw_only=True)
class Parameter:
    """A statistic parameter: it changes what is measured, so statistics record it and decisions check it.

    Attributes:
        key: the key in the filter's configuration section (and, prefixed, the statistics column).
        default: the default value; its type (``str``, ``int`` or ``float``) is the parameter's type.
        unit: unit of the value (``""`` for a choice).
        why: the justification of the default (written into ``filters/defaults.toml``).
        choices: the allowed strings of a ``str`` parameter.
        minimum: lower bound of a number (``0 < minimum < 1`` reads as "> 0").
    """

    key: str
    default: str | int | float
    unit: str
    why: str
    choices: tuple[str, ...] | None = None
    minimum: float = 0.0

    role = "statistic"

    @property
    def kind(self) -> type:
        return type(self.default)


@dataclass(frozen=True, eq=False, kw_only=True)
class Filter:
    """One filter: its per-clip statistic, the parameters it is computed with, and the rules on it.

    Attributes:
        name: section and column prefix, a Python identifier (e.g. ``"foot_contact"``).
        statistics: ``(clip, section) -> {"<name>.<statistic>": value}`` with ``section`` this filter's
            :class:`~filters.config.Section` (attribute access to its parameters); the parameters
            themselves are added to the row by :func:`filters.statistics.clip_statistics`.
        parameters: the statistic parameters, in section order.
        rules: the thresholds, in section order after the parameters.
    """

    name: str
    statistics: Callable[..., dict]
    parameters: tuple[Parameter, ...] = ()
    rules: tuple[Rule, ...] = ()
    module: str = field(default="")

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"Filter.name: expected a Python identifier, got {self.name!r}")
        keys = [item.key for item in (*self.parameters, *self.rules)]
        duplicate = next((key for key in keys if keys.count(key) > 1), None)
        if duplicate:
            raise ValueError(f"filter {self.name!r}: key {duplicate!r} is declared twice")
        for parameter in self.parameters:
            if parameter.kind not in (str, int, float):
                raise ValueError(f"filter {self.name!r}: parameter {parameter.key!r} default must be a str, int or "
                                 f"float, got {type(parameter.default).__name__}")
        object.__setattr__(self, "rules", tuple(replace(rule, filter=self.name) for rule in self.rules))
        object.__setattr__(self, "module", self.module or self.statistics.__module__)

    @property
    def items(self) -> tuple[Parameter | Rule, ...]:
        """Parameters then rules: the keys of the configuration section, in order."""
        return (*self.parameters, *self.rules)


_LOCK = threading.RLock()
_REGISTRY: dict[str, Filter] = {}
_LOADED = False


def _load_builtin() -> None:
    global _LOADED
    with _LOCK:
        if _LOADED:
            return
        builtin = {}
        for name in BUILTIN:
            declared = importlib.import_module(f"filters.{name}").FILTER
            if declared.name != name:
                raise ValueError(f"filters/{name}.py: FILTER.name is {declared.name!r}; expected {name!r}")
            builtin[name] = declared
        _REGISTRY.update(builtin | _REGISTRY)  # built-ins first, in BUILTIN order
        _LOADED = True


def registered() -> tuple[Filter, ...]:
    """Every registered filter, built-ins first (:data:`BUILTIN` order), then in registration order."""
    _load_builtin()
    return tuple(_REGISTRY.values())


def filter_names() -> tuple[str, ...]:
    """Names of the registered filters, in order (the configuration sections, statistics and reports)."""
    return tuple(f.name for f in registered())


def get(name: str) -> Filter:
    """The registered filter ``name``; ``KeyError`` listing the known ones."""
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown filter {name!r}; registered: {', '.join(_REGISTRY)}") from None


def all_rules() -> tuple[Rule, ...]:
    """Every rule of every registered filter, in filter then section order."""
    return tuple(rule for f in registered() for rule in f.rules)


def register(declared: Filter) -> Filter:
    """Add a filter to the registry (after the built-ins); returns it.

    Raises:
        ValueError: a filter of that name is registered already.
    """
    _load_builtin()
    with _LOCK:
        if declared.name in _REGISTRY:
            raise ValueError(f"filter {declared.name!r} is registered already "
                             f"(module {_REGISTRY[declared.name].module})")
        _REGISTRY[declared.name] = declared
    return declared


def unregister(name: str) -> Filter:
    """Remove a filter added by :func:`register` (built-ins cannot be removed)."""
    if name in BUILTIN:
        raise ValueError(f"filter {name!r} is built in (filters.registry.BUILTIN); it cannot be unregistered")
    with _LOCK:
        return _REGISTRY.pop(get(name).name)


# --------------------------------------------------------------------------------------------------
# Code fingerprint of the statistics
#: Modules whose code decides, but does not compute, statistics: left out of the fingerprint.
DECISION_MODULES = frozenset({"filters.registry", "filters.config", "filters.rules", "filters.decide",
                              "filters.ablate", "filters.folder"})
#: Code every filter's statistics go through: the clip's forward kinematics and the row assembly.
SHARED_MODULES = ("filters.clip", "filters.statistics")


def statistics_code() -> Code:
    """All the code that determines the statistics a clip gets, as one :class:`~beat2g1.fingerprint.Code`.

    It covers each registered filter's name, its parameters' keys and types, and the normal form of the module that
    computes its statistics with its ``Filter(...)`` declaration left out; then :data:`SHARED_MODULES`; then every
    module of this project those modules import, transitively (e.g. ``beat2g1.motion.contact``,
    ``beat2g1.robot``), except :data:`DECISION_MODULES`.  Sources are compared in the toolkit's one normal form
    (:func:`beat2g1.fingerprint.normalised_source`), so comments, docstrings and formatting do not count.
    Thresholds and rules live in the declarations, which are left out: changing them never changes it.  Computed
    once per state of the registry (cached).
    """
    return _code(registered())


def statistics_fingerprint() -> str:
    """Hex sha256 of :func:`statistics_code`: changes with the code of the statistics, never with a threshold."""
    return statistics_code().fingerprint


def fingerprinted_modules() -> tuple[str, ...]:
    """The modules :func:`statistics_fingerprint` covers besides the filter modules, in hashing order."""
    return _covered(registered())


@functools.lru_cache(maxsize=16)
def _covered(declared: tuple[Filter, ...]) -> tuple[str, ...]:
    filter_modules = {f.module for f in declared}
    roots = {name for f in declared for name in imported_modules(_module_source(f.module, f.statistics), f.module)}
    skip = frozenset(DECISION_MODULES | filter_modules)
    return tuple(sorted(module_closure(*(roots | set(SHARED_MODULES)) - skip, exclude=skip)))


@functools.lru_cache(maxsize=16)
def _code(declared: tuple[Filter, ...]) -> Code:
    code = Code({"filter order": ",".join(f.name for f in declared)})  # the statistics columns' order
    for f in declared:
        parameters = ",".join(f"{p.key}:{p.kind.__name__}" for p in f.parameters)
        code = code | module_code(f"filter {f.name} ({parameters})", _module_source(f.module, f.statistics),
                                  leave_out=_is_declaration)  # by filter name: moving the module changes nothing
    return code | code_of(*_covered(declared), closure=False)


def _module_source(name: str, member: object = None) -> str:
    spec = importlib.util.find_spec(name)
    if spec is not None and spec.origin and spec.origin.endswith(".py"):
        return Path(spec.origin).read_text()
    module = inspect.getmodule(member) if member is not None else None
    if isinstance(module, ModuleType):
        return inspect.getsource(module)
    raise ValueError(f"statistics_fingerprint: no Python source for module {name!r}")


def _is_declaration(node: ast.stmt) -> bool:
    value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
    if not isinstance(value, ast.Call):
        return False
    func = value.func
    return (isinstance(func, ast.Name) and func.id == "Filter") or (isinstance(func, ast.Attribute)
                                                                   and func.attr == "Filter")
