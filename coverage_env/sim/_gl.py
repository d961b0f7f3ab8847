"""Choose MuJoCo's OpenGL backend before :mod:`mujoco` is first imported.

MuJoCo reads ``MUJOCO_GL`` once, at ``import mujoco``. This module is imported by
:mod:`coverage_env.sim` and :mod:`coverage_env.render` before they import mujoco, and sets
``MUJOCO_GL`` when the user has not chosen a backend (Linux only): ``egl`` (head-less GPU or
Mesa) when ``libEGL`` is found, else ``osmesa`` when ``libOSMesa`` is found, else nothing on a
desktop (GLFW) and ``disable`` on a head-less machine, so that simulation still works and
rendering fails with a clear error listing the backends. A value the user set is never
changed.
"""

from __future__ import annotations

import ctypes.util
import os
import platform
import sys

__all__ = ["choose_gl_backend", "DEFAULTED"]

#: True when this module picked the backend (the user had not set ``MUJOCO_GL``).
DEFAULTED = False


def choose_gl_backend() -> str:
    """Set ``MUJOCO_GL`` if unset (Linux only) and return the value in effect."""
    global DEFAULTED
    if os.environ.get("MUJOCO_GL", "").strip():
        return os.environ["MUJOCO_GL"]
    if platform.system() != "Linux":
        return ""
    if "mujoco" in sys.modules:  # too late to matter; say what mujoco chose ("" = glfw)
        return ""
    if ctypes.util.find_library("EGL"):
        choice = "egl"
    elif ctypes.util.find_library("OSMesa"):
        choice = "osmesa"
    elif os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return ""  # a desktop: MuJoCo's default (GLFW) can work
    else:
        # No GL library at all: "disable" keeps ``import mujoco`` working (PyOpenGL can fail
        # with errors mujoco does not catch); rendering then raises a clear error.
        choice = "disable"
    os.environ["MUJOCO_GL"] = choice
    if choice == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    DEFAULTED = True
    return choice


choose_gl_backend()
