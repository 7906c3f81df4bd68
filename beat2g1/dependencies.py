"""The installed third-party code a stage runs: distributions and exact versions, for its cache key and the manifest.

Our own code is identified by its fingerprint (:mod:`beat2g1.fingerprint`); the libraries it calls are identified by
what is installed.  :func:`dependency_versions` takes the third-party packages a stage's modules import (read
statically, :attr:`beat2g1.fingerprint.Code.packages`), finds the installed
distribution of each (``import pinocchio`` -> ``pin``, ``import fcl`` -> ``python-fcl``) and follows every
distribution's declared requirements that are installed, with the extras named (``mink`` -> ``qpsolvers[daqp]``
-> ``daqp``, ``numpy``, ``scipy``), so a new mink, mujoco, pinocchio, numpy, scipy, daqp, python-fcl or trimesh
changes the key of every stage that uses it, and only of those.  The Python version is recorded as ``python``.

Left out: :data:`OUTPUT_NEUTRAL`, packages that only draw progress on the terminal.  ``constraints.txt`` pins all
of them, so that a fresh machine installs the same versions and therefore builds the same bytes under the same keys.
"""

from __future__ import annotations

import functools
import importlib.metadata as metadata
import platform
import re
from collections.abc import Iterable

from packaging.markers import UndefinedEnvironmentName
from packaging.requirements import InvalidRequirement, Requirement

#: Imported packages that never change a stage's output (terminal progress only).
OUTPUT_NEUTRAL = frozenset({"rich", "tqdm"})


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


@functools.cache
def _distributions() -> dict[str, metadata.Distribution]:
    """Installed distributions by canonical name (the first found on ``sys.path`` wins, as for imports)."""
    found: dict[str, metadata.Distribution] = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            found.setdefault(_canonical(name), dist)
    return found


@functools.cache
def _listed_tops() -> tuple[dict[str, set[str]], tuple[str, ...]]:
    """``top-level name -> distributions`` from every ``top_level.txt`` that lists names, and the distributions
    without one."""
    listed: dict[str, set[str]] = {}
    unlisted = []
    for name, dist in _distributions().items():
        tops = (dist.read_text("top_level.txt") or "").split()
        for top in tops:
            listed.setdefault(top, set()).add(name)
        if not tops:
            unlisted.append(name)
    return listed, tuple(unlisted)


def _holds(dist: metadata.Distribution, package: str) -> bool:
    """Whether ``dist``'s file list (``RECORD``) installs top-level ``package``: as the first path part
    (``numpy/...``), or after a ``site-packages`` part for distributions that install into a nested prefix
    (pinocchio's ``cmeel.prefix/lib/python3.11/site-packages/pinocchio/...``)."""
    record = dist.read_text("RECORD") or ""
    return re.search(rf"^(?:[^,\n]*/site-packages/)?{re.escape(package)}(?:/|\.py,|\.[^/,]*\.so,)", record,
                     re.MULTILINE) is not None


@functools.cache
def distributions_of(package: str) -> tuple[str, ...]:
    """Canonical names of the installed distributions that provide top-level package ``package`` (empty when none:
    a package that is not installed cannot have been used): those whose ``top_level.txt`` lists it, else the one
    named like it, else those whose files hold it."""
    listed, unlisted = _listed_tops()
    if package in listed:
        return tuple(sorted(listed[package]))
    if _canonical(package) in unlisted:
        return (_canonical(package),)
    return tuple(name for name in unlisted if _holds(_distributions()[name], package))


def _requirement_closure(roots: Iterable[tuple[str, frozenset[str]]]) -> set[str]:
    """The canonical names of ``roots`` (distribution, extras) and of every installed requirement they declare,
    transitively, markers evaluated for this interpreter and the requested extras."""
    installed = _distributions()
    seen: set[tuple[str, frozenset[str]]] = set()
    pending = list(roots)
    while pending:
        name, extras = pending.pop()
        if (name, extras) in seen or name not in installed:
            continue
        seen.add((name, extras))
        for line in installed[name].requires or ():
            try:
                requirement = Requirement(line)
            except InvalidRequirement:
                continue
            if requirement.marker is not None:
                try:
                    wanted = any(requirement.marker.evaluate({"extra": extra}) for extra in (extras or {""}))
                except UndefinedEnvironmentName:
                    wanted = False
                if not wanted:
                    continue
            pending.append((_canonical(requirement.name), frozenset(requirement.extras)))
    return {name for name, _ in seen}


@functools.cache
def _versions(packages: frozenset[str]) -> tuple[tuple[str, str], ...]:
    roots = {(dist, frozenset()) for package in packages - OUTPUT_NEUTRAL for dist in distributions_of(package)}
    installed = _distributions()
    return tuple(sorted((name, installed[name].version) for name in _requirement_closure(roots)))


def dependency_versions(packages: Iterable[str]) -> dict[str, str]:
    """``{distribution: version}`` of the third-party code behind the top-level ``packages`` a stage's code imports
    (:attr:`beat2g1.fingerprint.Code.packages`), and ``"python"``: see the module docstring."""
    return {"python": platform.python_version(), **dict(_versions(frozenset(packages)))}
