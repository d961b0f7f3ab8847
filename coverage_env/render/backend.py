"""OpenGL backend selection for off-screen MuJoCo rendering.

MuJoCo picks its GL backend from ``MUJOCO_GL`` once, when :mod:`mujoco` is imported.
:mod:`coverage_env.sim._gl` (imported before mujoco by this package and by
:mod:`coverage_env.sim`) sets ``MUJOCO_GL=egl`` when the user has not chosen one and
``libEGL`` exists, else ``osmesa`` when ``libOSMesa`` exists. :func:`make_renderer` then
creates a :class:`mujoco.Renderer`; if that fails (for instance because :mod:`mujoco` was
imported before ``MUJOCO_GL`` was set and chose GLFW without a display), it retries with
EGL and then OSMesa in this process, as long as PyOpenGL is not yet bound to another
platform; otherwise it raises :class:`RenderBackendError`, whose message lists every backend
with what happened to it and how to choose another.

Example
-------
>>> from coverage_env.render import gl_available
>>> isinstance(gl_available(), bool)
True
"""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

from ..sim import _gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

import mujoco

__all__ = ["RenderBackendError", "make_renderer", "gl_available", "probe_backends", "gl_backend"]


class RenderBackendError(RuntimeError):
    """No OpenGL backend could create an off-screen MuJoCo context."""


def gl_backend() -> str:
    """The ``MUJOCO_GL`` value in effect (``""`` = MuJoCo's default, GLFW)."""
    return os.environ.get("MUJOCO_GL", "")


def _libraries() -> str:
    libs = {"EGL": ctypes.util.find_library("EGL"), "OSMesa": ctypes.util.find_library("OSMesa"),
            "GL": ctypes.util.find_library("GL")}
    return ", ".join(f"lib{k}: {'found' if v else 'missing'}" for k, v in libs.items())


def probe_backends(timeout: float = 30.0) -> dict[str, str]:
    """Try each backend in a fresh Python process; ``{backend: "ok" or the error}``.

    Slow (one interpreter start per backend); used to explain a failure.
    """
    code = ("import mujoco;m=mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/>"
            "</worldbody></mujoco>');r=mujoco.Renderer(m,8,8);r.update_scene(mujoco.MjData(m));"
            "r.render();print('ok')")
    out = {}
    for b in ("egl", "osmesa", "glfw"):
        env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
        env["MUJOCO_GL"] = b
        try:
            p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, timeout=timeout)
            if p.returncode == 0 and "ok" in p.stdout:
                out[b] = "ok"
            else:
                lines = (p.stderr or p.stdout).strip().splitlines()
                out[b] = lines[-1] if lines else f"exit code {p.returncode}"
        except Exception as e:  # pragma: no cover - timeout or spawn failure
            out[b] = f"{type(e).__name__}: {e}"
    return out


def _error(errors: list[tuple[str, BaseException | str]], probe: bool) -> RenderBackendError:
    lines = [f"  MUJOCO_GL={b or '(unset: glfw)'} in this process: "
             + (e if isinstance(e, str) else f"{type(e).__name__}: {e}") for b, e in errors]
    if probe:
        for b, msg in probe_backends().items():
            lines.append(f"  MUJOCO_GL={b} in a fresh process: {msg}")
    return RenderBackendError(
        "no OpenGL backend could create an off-screen MuJoCo context.\n" + "\n".join(lines)
        + f"\n  ({_libraries()})\n"
        "Choose a backend before importing mujoco: MUJOCO_GL=egl (GPU or Mesa's libEGL), "
        "MUJOCO_GL=osmesa (software; apt install libosmesa6), or MUJOCO_GL=glfw (needs a display).")


def make_renderer(model: mujoco.MjModel, height: int, width: int, *, probe_on_error: bool = True
                  ) -> mujoco.Renderer:
    """Create a :class:`mujoco.Renderer`, falling back to OSMesa, else a clear error.

    Parameters
    ----------
    model : mujoco.MjModel
    height, width : int
        Pixels; at most the model's off-screen buffer (``SceneConfig.offscreen_size``).
    probe_on_error : bool
        On failure, try every backend in a subprocess to list what works.

    Returns
    -------
    mujoco.Renderer

    Raises
    ------
    RenderBackendError
        No backend works.
    ValueError
        The size exceeds the model's off-screen buffer.

    Examples
    --------
    >>> import mujoco
    >>> from coverage_env.render import gl_available, make_renderer
    >>> m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    >>> if gl_available():
    ...     r = make_renderer(m, 32, 32)
    ...     r.update_scene(mujoco.MjData(m))
    ...     assert r.render().shape == (32, 32, 3)
    ...     r.close()
    """
    errors: list[tuple[str, BaseException | str]] = []
    current = gl_backend().lower()
    glfw_default = current in ("", "glfw") and sys.platform.startswith("linux")
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if glfw_default and headless:
        # mujoco was imported before MUJOCO_GL was set and chose GLFW; without a display it
        # cannot work, and a failed GLFW attempt leaves the process unable to try EGL.
        errors.append((current, "not tried: GLFW needs a display (no DISPLAY/WAYLAND_DISPLAY)"))
    else:
        try:
            return mujoco.Renderer(model, height=height, width=width)
        except ValueError:
            raise
        except Exception as e:  # ImportError, RuntimeError, GL errors
            errors.append((current, e))
            if glfw_default:
                raise _error(errors, probe_on_error) from e
    # In-process fallbacks. mujoco chose its backend at import time (maybe GLFW, if it was
    # imported before MUJOCO_GL was set); another backend can still be swapped in as long as
    # PyOpenGL has not been bound to a different platform.
    for name in ("egl", "osmesa"):
        if name == gl_backend():
            continue
        bound = os.environ.get("PYOPENGL_PLATFORM", "")
        if "OpenGL" in sys.modules and bound.lower() != name:
            errors.append((name, f"not tried: PyOpenGL is already bound to {bound or 'its default'}"))
            continue
        try:
            if name == "egl":
                from mujoco.egl import GLContext
            else:
                from mujoco.osmesa import GLContext
            from mujoco.rendering.classic import gl_context

            previous = getattr(gl_context, "GLContext", None)
            gl_context.GLContext = GLContext
            try:
                r = mujoco.Renderer(model, height=height, width=width)
            except Exception:
                if previous is None:
                    del gl_context.GLContext
                else:
                    gl_context.GLContext = previous
                raise
            os.environ["MUJOCO_GL"] = name
            return r
        except Exception as e:
            errors.append((name, e))
    raise _error(errors, probe_on_error)


_AVAILABLE: bool | None = None


def gl_available() -> bool:
    """Whether an off-screen renderer can be created in this process (cached).

    False only when :func:`make_renderer` reports that no backend works
    (:class:`RenderBackendError`); any other exception is a bug in this package or in
    MuJoCo and propagates, so that it is not mistaken for a machine without OpenGL.
    """
    global _AVAILABLE
    if _AVAILABLE is None:
        m = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        try:
            r = make_renderer(m, 8, 8, probe_on_error=False)
        except RenderBackendError:
            _AVAILABLE = False
            return False
        try:
            r.update_scene(mujoco.MjData(m))
            r.render()
        finally:
            r.close()
        _AVAILABLE = True
    return _AVAILABLE
