"""Choosing the GL backend: the order from the environment, a real context-creation failure, and the forced fallback."""

from __future__ import annotations

import pytest

from beat2g1.errors import ConfigurationError
from beat2g1.render import GL_ENV_VAR, backend_order, choose_backend
from beat2g1.render.gl import probe


@pytest.mark.parametrize(("environ", "order"), [
    ({}, ("egl", "osmesa")),
    ({"MUJOCO_GL": "osmesa"}, ("osmesa", "egl")),
    ({"MUJOCO_GL": "glfw"}, ("egl", "osmesa")),  # needs a display: never tried offscreen
    ({"MUJOCO_GL": "disable"}, ()),
    ({GL_ENV_VAR: "none"}, ()),
    ({GL_ENV_VAR: "osmesa"}, ("osmesa",)),
    ({GL_ENV_VAR: "osmesa, egl", "MUJOCO_GL": "disable"}, ("osmesa", "egl")),
])
def test_backend_order(environ, order):
    assert backend_order(environ) == order


def test_unknown_backend_is_a_configuration_error():
    with pytest.raises(ConfigurationError, match=f"{GL_ENV_VAR}='glx'.*egl, osmesa, or none"):
        backend_order({GL_ENV_VAR: "glx"})


def test_switched_off_gives_the_reason_in_one_line():
    choice = choose_backend(())
    assert choice.backend is None and "switched off" in choice.reason and "\n" not in choice.reason


def test_a_context_that_cannot_be_made_is_reported_not_raised(monkeypatch):
    # An EGL device index beyond the devices present makes mujoco.egl's context creation itself fail (in the child
    # process), wherever EGL is installed or not.
    monkeypatch.setenv("MUJOCO_EGL_DEVICE_ID", "999")
    problem = probe("egl")
    assert problem is not None and "\n" not in problem
    choose_backend.cache_clear()
    try:
        choice = choose_backend(("egl",))
    finally:
        choose_backend.cache_clear()
    assert choice.backend is None and choice.reason.startswith("no OpenGL context: egl: ")
