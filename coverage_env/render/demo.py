"""Record a short demo video: robots wandering a map, MuJoCo top-down view beside the overlay.

The robots drive a simple reactive wander (forward, turning away from the nearest lidar
return); the overlay shows the explored cells (from :func:`coverage_env.sim.mark_scan`) as
the scalar field, the robots, their tracks and sensor footprints; the caption gives the step
and the explored fraction. Run::

    python -m coverage_env.render.demo --map office --robots 4 --steps 150 --out demo.mp4

Example
-------
>>> from coverage_env.render.demo import record
>>> path, explored = record("lshape", n_robots=2, steps=3, size=96,
...                         out="/tmp/coverage_env_demo.gif")  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["record", "wander", "main"]


def wander(scan, k: int, v: float = 0.4, gain: float = 2.0) -> tuple[float, float]:
    """A reactive wander command for robot ``k`` from its lidar scan: go forward, turn away
    from the closest return in the front half, slow down near obstacles."""
    rel = (scan.angles[k] - np.median(scan.angles[k]) + np.pi) % (2 * np.pi) - np.pi
    front = np.abs(rel) < np.pi / 2
    r = scan.ranges[k]
    if not front.any():
        return v, 0.0
    i = np.argmin(np.where(front, r, np.inf))
    near = r[i] / scan.max_range[k]
    turn = -np.sign(rel[i] or 1.0) * gain * (1.0 - near)
    return v * min(1.0, 0.2 + near), float(turn)


def record(map_name: str = "office", n_robots: int = 4, steps: int = 150, size: int = 360,
           out: str | Path = "demo.mp4", seed: int = 0, cell_size: float = 0.1,
           fps: float = 10.0, *, mujoco_view: bool = True) -> tuple[Path, float]:
    """Simulate ``steps`` control steps and write the video; returns (path, explored fraction).

    Each frame is the MuJoCo top-down view beside the overlay (``2 * size + 2`` pixels
    wide), or the overlay alone (``size`` wide) with ``mujoco_view=False``.  Where no GL
    backend works, the default raises :class:`~coverage_env.render.RenderBackendError`
    (which names the backends and how to choose one) rather than dropping the MuJoCo view.

    Parameters
    ----------
    map_name : str
        Built-in map name or map_server YAML path.
    n_robots, steps, size, seed : int
    out : str or pathlib.Path
        ``.mp4`` (GIF fallback) or ``.gif``.
    cell_size : float
        Planning-grid cell for the explored field.
    fps : float
    mujoco_view : bool
        Include the MuJoCo top-down view (needs an OpenGL backend).

    Raises
    ------
    RenderBackendError
        ``mujoco_view`` is set and no OpenGL backend works.
    """
    from ..maps import load_map
    from ..sim import MultiRobotSim, mark_scan
    from . import OverlayRenderer, SceneRenderer, VideoWriter, caption, format_caption, hstack

    sim = MultiRobotSim(load_map(map_name), n_robots=n_robots, seed=seed)
    grid = sim.map.resample(cell_size)
    seen = np.zeros(grid.shape, bool)
    hit = np.zeros(grid.shape, bool)
    ov = OverlayRenderer(sim.map, size, grid=grid, body_radius=sim.scene.body_radius)
    tracks: list[list[np.ndarray]] = [[] for _ in range(n_robots)]
    mj = SceneRenderer(sim.model, size, size) if mujoco_view else None  # raises without GL
    explored = 0.0
    try:
        with VideoWriter(out, fps=fps) as vw:
            for t in range(steps):
                scan = sim.lidar()
                mark_scan(scan, grid, seen, hit)
                explored = float((seen & grid.free).sum() / max(grid.free.sum(), 1))
                cmd = np.array([wander(scan, k) for k in range(n_robots)])
                sim.step(cmd)
                for k, p in enumerate(sim.poses()):
                    tracks[k].append(p[:2])
                field = np.where(grid.free, seen.astype(float), np.nan)
                frame = ov.draw(field=field, field_range=(0.0, 1.0), poses=sim.poses(),
                                trajectories=[np.array(tr) for tr in tracks],
                                radii=[h.sensor_radius for h in sim.scene.robots])
                if mj is not None:
                    frame = hstack([mj.topdown(sim.data), frame])
                vw.append(caption(frame, format_caption(step=t + 1, explored=explored)))
    finally:
        if mj is not None:
            mj.close()
    return vw.path, explored


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m coverage_env.render.demo")
    p.add_argument("--map", default="office")
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--steps", type=int, default=150)
    p.add_argument("--size", type=int, default=360)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="demo.mp4")
    p.add_argument("--no-mujoco", action="store_true",
                   help="overlay only (for machines without an OpenGL backend)")
    a = p.parse_args(argv)
    path, explored = record(a.map, a.robots, a.steps, a.size, a.out, a.seed,
                            mujoco_view=not a.no_mujoco)
    print(f"wrote {path} ({a.steps} frames); explored {100 * explored:.1f}% of the free cells")


if __name__ == "__main__":
    main()
