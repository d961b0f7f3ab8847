"""MuJoCo views of a scene: the top-down camera over the whole map and a chase camera per robot.

Rendering on a software rasteriser (Mesa llvmpipe) is dominated by multisampling, shadows,
reflections and the skybox; the scene builder already sets ``offsamples=0`` and
``shadowsize=0``, and :class:`SceneRenderer` turns the remaining effects off. The top-down
view shows each robot's visual-only marker (geom group 4, scaled to the map) so that robots
stay visible at whole-map scale and draws the plain floor; chase views hide the markers and
draw the checker floor instead (a textured plane across the whole map costs ~3x on llvmpipe).

Example
-------
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import MultiRobotSim
>>> from coverage_env.render import SceneRenderer, gl_available
>>> sim = MultiRobotSim(load_map("lshape"), n_robots=2, seed=0)
>>> if gl_available():
...     with SceneRenderer(sim.model, 120, 120) as r:
...         img = r.topdown(sim.data)
...     assert img.shape == (120, 120, 3)
"""

from __future__ import annotations

from ..sim import _gl  # noqa: F401

import mujoco
import numpy as np

from ..sim.scene import GROUP_FLOOR, GROUP_FLOOR_GRID, GROUP_MARKER
from .backend import make_renderer

__all__ = ["SceneRenderer"]


class SceneRenderer:
    """Off-screen renderer for a coverage scene (wraps :class:`mujoco.Renderer`).

    Parameters
    ----------
    model : mujoco.MjModel
        A model built by :func:`coverage_env.sim.build_scene` (it names the cameras
        ``topdown`` and ``robot_{i}/chase``).
    height, width : int
        Image size in pixels (at most ``SceneConfig.offscreen_size``).

    Examples
    --------
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim import MultiRobotSim
    >>> from coverage_env.render import SceneRenderer, gl_available
    >>> sim = MultiRobotSim(load_map("office"), n_robots=1, seed=0)
    >>> if gl_available():
    ...     r = SceneRenderer(sim.model, 64, 96)
    ...     assert r.chase(sim.data, 0).shape == (64, 96, 3)
    ...     r.close()
    """

    def __init__(self, model: mujoco.MjModel, height: int = 480, width: int = 480) -> None:
        self.model = model
        self.height, self.width = int(height), int(width)
        self._r = make_renderer(model, self.height, self.width)
        self._top_cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "topdown")
        self._opt_top = mujoco.MjvOption()
        self._opt_chase = mujoco.MjvOption()
        for opt, top in ((self._opt_top, 1), (self._opt_chase, 0)):
            opt.geomgroup[:3] = 1                 # walls, robots, decoration
            opt.geomgroup[GROUP_FLOOR] = top      # plain floor: cheap at whole-map scale
            opt.geomgroup[GROUP_MARKER] = top     # markers: only where robots are tiny
            opt.geomgroup[GROUP_FLOOR_GRID] = 1 - top
        flags = self._r.scene.flags
        for f in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                  mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_FOG,
                  mujoco.mjtRndFlag.mjRND_HAZE):
            flags[f] = 0

    def _render(self, data: mujoco.MjData, camera: int | str, opt: mujoco.MjvOption,
                out: np.ndarray | None) -> np.ndarray:
        self._r.update_scene(data, camera=camera, scene_option=opt)
        return self._r.render(out=out)

    def topdown(self, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        """Orthographic view of the whole map from above, ``(height, width, 3)`` uint8.

        Image up is the map's +y axis, image right its +x axis.
        """
        if self._top_cam < 0:
            raise ValueError("model has no camera named 'topdown' (build it with build_scene)")
        return self._render(data, self._top_cam, self._opt_top, out)

    def chase(self, data: mujoco.MjData, robot: int, out: np.ndarray | None = None) -> np.ndarray:
        """View from behind and above robot ``robot`` (camera ``robot_{i}/chase``)."""
        cam = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, f"robot_{robot}/chase")
        if cam < 0:
            raise ValueError(f"model has no chase camera for robot {robot}")
        return self._render(data, cam, self._opt_chase, out)

    def close(self) -> None:
        """Free the GL context."""
        if self._r is not None:
            self._r.close()
            self._r = None

    def __enter__(self) -> "SceneRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
