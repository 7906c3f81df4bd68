"""Code fingerprints: the normalised syntax trees of some modules and of every first-party module they import.

A build stage's cache key holds the fingerprint of the code that computes it (:mod:`beat2g1.pipeline.stages`;
the statistics' code is gathered by :func:`filters.registry.statistics_code`), so an edit to that code changes
the key and the stage re-runs: there is no version to forget to bump.  Every stage uses the same normal form,
:func:`normalised_source`: the module's syntax tree (:func:`ast.dump`, without line numbers) with every docstring
removed.  Comments, docstrings, blank lines and formatting therefore never re-run anything; a changed constant,
name or statement always does.

The import closure is read statically (:mod:`ast`, nothing is executed): from each root module, every
``import X`` / ``from X import Y`` whose top-level package is first-party (:data:`FIRST_PARTY`, and the root's own
package: a source or filter kept outside this repository is fingerprinted with its package) is followed:
``from X import Y`` follows ``X.Y`` when that is a module and ``X`` when some ``Y`` is not a module (a function,
a class, a constant defined in or re-exported by ``X``).  Imports under ``if TYPE_CHECKING:`` and inside functions
are followed too (a harmless over-approximation).  A package's ``__init__`` is part of the closure only when a name
is taken from it, not when only its submodules are imported (``from X.sub import Y``, ``from X import sub``),
although Python runs it then too: package ``__init__`` files here only re-export.  The digest covers each module's
dotted name and normal form, sorted by name, so it is the same in every checkout and every process.

Third-party code is not fingerprinted: :func:`third_party_imports` lists the top-level packages the code imports
(:attr:`Code.packages`), whose installed versions :mod:`beat2g1.dependencies` puts into the same keys.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

#: Top-level packages whose sources are fingerprinted (third-party code is pinned by its version instead).
FIRST_PARTY = ("beat2g1", "filters")


def _module_file(name: str, packages: tuple[str, ...] = FIRST_PARTY) -> Path | None:
    """The source file of module ``name`` of one of ``packages`` (a package's ``__init__.py``), or None if there is
    none."""
    if name.split(".")[0] not in packages:
        return None
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):  # a parent is not a package, or not importable
        return None
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin)


def _is_docstring(node: ast.stmt) -> bool:
    return isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)


def normalised_source(source: str | bytes, leave_out: Callable[[ast.stmt], bool] | None = None) -> str:
    """The normal form of a module's source: its syntax tree without docstrings, as :func:`ast.dump` text.

    ``leave_out(statement)`` drops top-level statements too (the filters leave out their ``Filter(...)``
    declarations, whose thresholds never change a statistic).
    """
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and body \
                and _is_docstring(body[0]):
            node.body = body[1:] or [ast.Pass()]
    if leave_out is not None:
        tree.body = [node for node in tree.body if not leave_out(node)]
    return ast.dump(tree, include_attributes=False)


def fingerprint(sources: Mapping[str, str]) -> str:
    """Hex sha256 over ``(name, normal form)`` pairs, sorted by name."""
    digest = hashlib.sha256()
    for name, text in sorted(sources.items()):
        digest.update(name.encode() + b"\0" + text.encode() + b"\0")
    return digest.hexdigest()


def imported_modules(source: str | bytes, module: str, is_package: bool = False,
                     packages: tuple[str, ...] = FIRST_PARTY) -> set[str]:
    """Module names of ``packages`` (default: first-party) imported by ``source`` (the code of module ``module``, a
    package's ``__init__`` if ``is_package``), resolved to absolute names (module docstring)."""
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
            submodules = {f"{base}.{alias.name}" for alias in node.names} if base.split(".")[0] in packages \
                else set()
            submodules = {name for name in submodules if _module_file(name, packages) is not None}
            found.update(submodules)
            if len(submodules) < len(node.names):  # something other than a submodule comes from ``base`` itself
                found.add(base)
    return {name for name in found if name.split(".")[0] in packages}


def third_party_imports(source: str | bytes) -> set[str]:
    """Top-level names of the packages ``source`` imports that are neither first-party nor the standard library
    (absolute imports only; relative ones are the module's own package)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return {n for n in names if n not in FIRST_PARTY and n not in sys.stdlib_module_names and n != "__future__"}


def _packages(modules: tuple[str, ...]) -> tuple[str, ...]:
    """The packages whose code is followed from ``modules``: the first-party ones and each root's own (a source or
    filter kept outside this repository is fingerprinted with its package)."""
    return tuple(dict.fromkeys((*FIRST_PARTY, *(name.split(".")[0] for name in modules))))


def _check_roots(modules: tuple[str, ...], packages: tuple[str, ...]) -> None:
    for root in modules:
        if _module_file(root, packages) is None:
            raise ValueError(f"code fingerprint: {root!r} is not an importable module with a .py source; name the "
                             "module that computes the stage")


def module_closure(*modules: str, exclude: frozenset[str] = frozenset()) -> dict[str, Path]:
    """``module name -> source file`` of ``modules`` and every module of the first-party packages (and of the roots'
    own packages) they import, transitively; modules in ``exclude`` are neither included nor followed.

    Raises:
        ValueError: a root module has no source file (names it; a bug in a stage declaration).
    """
    packages = _packages(modules)
    _check_roots(modules, packages)
    closure: dict[str, Path] = {}
    pending = list(modules)
    while pending:
        name = pending.pop()
        if name in closure or name in exclude:
            continue
        path = _module_file(name, packages)
        if path is None:  # ``from X import function``: X.function is not a module
            continue
        closure[name] = path
        pending.extend(imported_modules(path.read_bytes(), name, path.name == "__init__.py", packages)
                       - closure.keys())
    return closure


@dataclass(frozen=True)
class Code:
    """The code of ours a stage runs: ``sources`` (module name -> :func:`normalised_source`) and the third-party
    ``packages`` those modules import (:func:`third_party_imports`), whose installed versions identify the rest."""

    sources: Mapping[str, str]
    packages: frozenset[str] = frozenset()

    @property
    def fingerprint(self) -> str:
        """:func:`fingerprint` of :attr:`sources`."""
        return fingerprint(self.sources)

    def __or__(self, other: Code) -> Code:
        return Code({**self.sources, **other.sources}, self.packages | other.packages)


def module_code(name: str, source: str | bytes, leave_out: Callable[[ast.stmt], bool] | None = None) -> Code:
    """:class:`Code` of one module ``name`` whose text is ``source``."""
    return Code({name: normalised_source(source, leave_out)}, frozenset(third_party_imports(source)))


@functools.cache
def _file_code(name: str, path: Path) -> Code:
    return module_code(name, path.read_bytes())


def code_of(*modules: str, closure: bool = True) -> Code:
    """:class:`Code` of :func:`module_closure` of ``modules`` (``closure=False``: of ``modules`` alone).  Each
    file is read and normalised once per process: sources do not change while it runs."""
    if closure:
        files = module_closure(*modules)
    else:
        packages = _packages(modules)
        _check_roots(modules, packages)
        files = {name: _module_file(name, packages) for name in modules}
    code = Code({})
    for name, path in sorted(files.items()):
        code = code | _file_code(name, path)
    return code
