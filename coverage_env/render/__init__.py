"""Rendering: off-screen MuJoCo frames, a fast 2-D coverage overlay, captions and videos.

* :class:`SceneRenderer` -- :class:`mujoco.Renderer` views of a scene: ``topdown`` (whole
  map, orthographic, robot markers shown) and ``chase`` (behind one robot).
* :class:`OverlayRenderer` -- numpy-drawn map + scalar field + tessellation boundaries +
  robots + trajectories, as uint8 images; about a millisecond per 480 x 480 frame.
* :func:`caption`, :func:`caption_bar`, :func:`format_caption` -- text on frames (step, H, explored): in a corner, or in a bar above the picture.
* :class:`VideoWriter`, :func:`write_video` -- MP4 via imageio-ffmpeg, GIF fallback.
* :func:`gl_available`, :func:`make_renderer`, :class:`RenderBackendError` -- GL backend
  handling: ``MUJOCO_GL=egl`` unless the user chose another, OSMesa as the fallback, a clear
  error listing the backends when none works.
* :mod:`coverage_env.render.demo` -- ``python -m coverage_env.render.demo``: a captioned
  video of robots wandering a map, MuJoCo view beside the explored-cells overlay.

Example
-------
>>> import numpy as np
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import MultiRobotSim
>>> from coverage_env.render import OverlayRenderer, SceneRenderer, gl_available, hstack
>>> sim = MultiRobotSim(load_map("office"), n_robots=4, seed=0)
>>> ov = OverlayRenderer(sim.map, size=160)
>>> frame = ov.draw(poses=sim.poses(), caption="step 0")
>>> if gl_available():
...     with SceneRenderer(sim.model, 160, 160) as r:
...         frame = hstack([r.topdown(sim.data), frame])
>>> frame.shape[0]
160
"""

from ..sim import _gl  # noqa: F401  (must precede any mujoco import)

import numpy as np

from .backend import RenderBackendError, gl_available, gl_backend, make_renderer, probe_backends
from .mujoco_view import SceneRenderer
from .overlay import OverlayRenderer, colormap, robot_color
from .text import caption, caption_bar, format_caption, put_text
from .video import VideoWriter, write_video


def hstack(frames, gap: int = 2, color=(255, 255, 255)) -> np.ndarray:
    """Place uint8 frames side by side (heights padded to the tallest), ``gap`` px apart.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.render import hstack
    >>> hstack([np.zeros((4, 3, 3), np.uint8), np.zeros((2, 5, 3), np.uint8)]).shape
    (4, 10, 3)
    """
    h = max(f.shape[0] for f in frames)
    parts = []
    for k, f in enumerate(frames):
        if f.shape[0] < h:
            pad = np.empty((h - f.shape[0],) + f.shape[1:], np.uint8)
            pad[:] = color
            f = np.concatenate([f, pad], axis=0)
        if k and gap:
            g = np.empty((h, gap, 3), np.uint8)
            g[:] = color
            parts.append(g)
        parts.append(f)
    return np.concatenate(parts, axis=1)


__all__ = [
    "SceneRenderer", "OverlayRenderer", "colormap", "robot_color",
    "caption", "caption_bar", "format_caption", "put_text", "VideoWriter", "write_video", "hstack",
    "RenderBackendError", "gl_available", "gl_backend", "make_renderer", "probe_backends",
]
