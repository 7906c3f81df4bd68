"""Code fingerprints: the sha256 of the source of some modules and of every first-party module they import.

A build stage's cache key holds the fingerprint of the code that computes it (:mod:`beat2g1.pipeline.stages`;
the statistics' own, :func:`filters.statistics_fingerprint`, walks imports with :func:`module_closure` too), so an
edit to that code changes the key and the stage re-runs: there is no version to forget to bump.

The import closure is read statically (:mod:`ast`, nothing is executed): from each root module, every
``import X`` / ``from X import Y`` whose top-level package is first-party (:data:`FIRST_PARTY`) is followed:
``from X import Y`` follows ``X.Y`` when that is a module and ``X`` when some ``Y`` is not a module (a function,
a class, a constant defined in or re-exported by ``X``).  Imports under ``if TYPE_CHECKING:`` are followed too
(a harmless over-approximation).  A package's ``__init__`` is part of the closure only when a name is taken from
it, not when only its submodules are imported (``from X.sub import Y``, ``from X import sub``), although Python
runs it then too: package ``__init__`` files here only re-export.  The
digest covers each module's dotted name and its source bytes, sorted by name, so it is the same in every checkout
and every process.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
from pathlib import Path

#: Top-level packages whose sources are fingerprinted (third-party code is pinned by the environment instead).
FIRST_PARTY = ("beat2g1", "filters")


def _module_file(name: str) -> Path | None:
    """The source file of first-party module ``name`` (a package's ``__init__.py``), or None if there is none."""
    if name.split(".")[0] not in FIRST_PARTY:
        return None
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):  # a parent is not a package, or not importable
        return None
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin)


def imported_modules(source: str | bytes, module: str, is_package: bool = False) -> set[str]:
    """First-party module names imported by ``source`` (the code of module ``module``, a package's ``__init__``
    if ``is_package``), resolved to absolute names (module docstring)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package, up ``level - 1`` more
                parts = module.split(".") if is_package else module.split(".")[:-1]
                parts = parts[:len(parts) - (node.level - 1)]
                base = ".".join([*parts, node.module] if node.module else parts)
            else:
                base = node.module or ""
            submodules = {f"{base}.{alias.name}" for alias in node.names} if base.split(".")[0] in FIRST_PARTY \
                else set()
            submodules = {name for name in submodules if _module_file(name) is not None}
            found.update(submodules)
            if len(submodules) < len(node.names):  # something other than a submodule comes from ``base`` itself
                found.add(base)
    return {name for name in found if name.split(".")[0] in FIRST_PARTY}


def module_closure(*modules: str, exclude: frozenset[str] = frozenset()) -> dict[str, Path]:
    """``module name -> source file`` of ``modules`` and every first-party module they import, transitively;
    modules in ``exclude`` are neither included nor followed.

    Raises:
        ValueError: a root module is not a first-party module with a source file (names it).
    """
    closure: dict[str, Path] = {}
    pending = list(modules)
    for root in modules:
        if _module_file(root) is None:
            raise ValueError(f"code fingerprint: {root!r} is not a first-party module ({', '.join(FIRST_PARTY)}) "
                             "with a .py source; name the module that computes the stage")
    while pending:
        name = pending.pop()
        if name in closure or name in exclude:
            continue
        path = _module_file(name)
        if path is None:  # ``from X import function``: X.function is not a module
            continue
        closure[name] = path
        pending.extend(imported_modules(path.read_bytes(), name, path.name == "__init__.py") - closure.keys())
    return closure


@functools.cache
def code_fingerprint(*modules: str, closure: bool = True) -> str:
    """Hex sha256 over ``(module name, source bytes)`` of :func:`module_closure` of ``modules`` (``closure=False``:
    of ``modules`` alone), sorted by name (cached per process: sources do not change while it runs)."""
    files = module_closure(*modules) if closure else {name: module_closure(name)[name] for name in modules}
    digest = hashlib.sha256()
    for name, path in sorted(files.items()):
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()
