"""Which OpenGL backend renders offscreen: EGL, then OSMesa, else none (the stick-figure fallback).

MuJoCo renders offscreen through a GL context of ``mujoco.egl`` or ``mujoco.osmesa`` (GLFW needs a display).  A
backend is only known to work once a context has been made current and MuJoCo has built its render context in it,
and a broken driver can crash the process that tries, so each candidate is *probed in a child process* (a 16 x 16
context, an ``MjrContext`` of an empty model): the first that succeeds is used here.  PyOpenGL binds its platform
once per process, at its first import (``PYOPENGL_PLATFORM``); when it is already bound to another platform the
chosen backend cannot load here, and that is the reason given.

The order is :data:`DEFAULT_ORDER`; ``MUJOCO_GL=egl|osmesa`` puts that backend first, ``MUJOCO_GL=disable`` (or
``off``, ``false``, ``0``) and ``BEAT2G1_GL=none`` choose none, and ``BEAT2G1_GL=osmesa,egl`` sets the order.  With
none, :attr:`GLChoice.reason` says why in one line.
"""

from __future__ import annotations

import functools
import importlib
import os
import subprocess
import sys
from dataclasses import dataclass

#: Offscreen backends, in the order they are tried.
DEFAULT_ORDER = ("egl", "osmesa")
#: Overrides the order (comma-separated backends), or ``none`` to use the stick-figure fallback.
GL_ENV_VAR = "BEAT2G1_GL"
_DISABLED = ("disable", "disabled", "off", "false", "0", "none")
#: Seconds a probe may take (a context on a CPU rasteriser takes well under one).
PROBE_TIMEOUT_S = 60.0

_PROBE = """
import sys
import mujoco
module = __import__("mujoco." + sys.argv[1], fromlist=["GLContext"])
context = module.GLContext(16, 16)
context.make_current()
mujoco.MjrContext(mujoco.MjModel.from_xml_string("<mujoco/>"), mujoco.mjtFontScale.mjFONTSCALE_100)
context.free()
"""


@dataclass(frozen=True, kw_only=True)
class GLChoice:
    """The backend chosen, or None with the reason (one line: each backend tried and why it failed)."""

    backend: str | None
    reason: str
    tried: tuple[str, ...] = ()


def backend_order(environ: dict[str, str] | None = None) -> tuple[str, ...]:
    """The backends to try, in order, from :data:`GL_ENV_VAR`, ``MUJOCO_GL`` and :data:`DEFAULT_ORDER`
    (module docstring); empty when GL is switched off."""
    environ = os.environ if environ is None else environ
    forced = environ.get(GL_ENV_VAR, "").strip().lower()
    mujoco_gl = environ.get("MUJOCO_GL", "").strip().lower()
    if forced in _DISABLED or (not forced and mujoco_gl in _DISABLED):
        return ()
    if forced:
        names = tuple(dict.fromkeys(n.strip() for n in forced.split(",") if n.strip()))
        unknown = [n for n in names if n not in DEFAULT_ORDER]
        if unknown:
            from beat2g1.errors import ConfigurationError

            raise ConfigurationError(f"{GL_ENV_VAR}={forced!r}: unknown GL backend(s) {', '.join(unknown)}; use a "
                                     f"comma-separated list of {', '.join(DEFAULT_ORDER)}, or none")
        return names
    first = (mujoco_gl,) if mujoco_gl in DEFAULT_ORDER else ()
    return first + tuple(n for n in DEFAULT_ORDER if n not in first)


def probe(backend: str, environ: dict[str, str] | None = None) -> str | None:
    """None when ``backend`` makes a working MuJoCo render context in a child process, else why not (one line)."""
    env = dict(os.environ if environ is None else environ, PYOPENGL_PLATFORM=backend, MUJOCO_GL=backend)
    try:
        run = subprocess.run([sys.executable, "-c", _PROBE, backend], env=env, capture_output=True, text=True,
                             timeout=PROBE_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        return f"no context within {PROBE_TIMEOUT_S:g} s"
    if run.returncode == 0:
        return None
    lines = [line.strip() for line in run.stderr.splitlines() if line.strip()]
    return lines[-1] if lines else f"exit status {run.returncode}"


def _bound_platform() -> str | None:
    """The platform PyOpenGL is bound to in this process, or None when it is not loaded yet."""
    if "OpenGL" not in sys.modules:
        return None
    return os.environ.get("PYOPENGL_PLATFORM", "").lower() or "default"


@functools.cache
def choose_backend(order: tuple[str, ...] | None = None) -> GLChoice:
    """The first backend of ``order`` (default :func:`backend_order`) that works here (module docstring)."""
    order = backend_order() if order is None else order
    if not order:
        return GLChoice(backend=None, reason=f"OpenGL switched off ({GL_ENV_VAR} or MUJOCO_GL)")
    failures = []
    for backend in order:
        problem = probe(backend)
        if problem is None:
            bound = _bound_platform()
            if bound not in (None, backend):
                failures.append(f"{backend}: works, but PyOpenGL is already bound to {bound} in this process")
                continue
            return GLChoice(backend=backend, reason=f"{backend} (offscreen)", tried=tuple(order))
        failures.append(f"{backend}: {problem}")
    return GLChoice(backend=None, reason="no OpenGL context: " + "; ".join(failures), tried=tuple(order))


def gl_context(backend: str, width: int, height: int):
    """A current offscreen GL context of ``backend`` (``mujoco.<backend>.GLContext``), at most ``width`` x
    ``height`` pixels; the caller frees it."""
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
    context.make_current()
    return context
