"""Choose MuJoCo's OpenGL backend before :mod:`mujoco` is first imported.

MuJoCo reads ``MUJOCO_GL`` once, at ``import mujoco``. This module is imported by
:mod:`coverage_env.sim` and :mod:`coverage_env.render` before they import mujoco, and sets
``MUJOCO_GL`` when the user has not chosen a backend: ``egl`` (head-less GPU or Mesa) when
``libEGL`` is found, else ``osmesa`` when ``libOSMesa`` is found, else ``egl`` (rendering then
fails with a clear error listing the backends; simulation works regardless). A value the
user set is never changed.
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
    else:
        choice = "egl"
    os.environ["MUJOCO_GL"] = choice
    if choice == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    DEFAULTED = True
    return choice


choose_gl_backend()
