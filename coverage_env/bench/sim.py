"""Benchmark of the MuJoCo world: physics, lidar, wall boxes and rendering (printed, not asserted).

Reports

* wall-box counts (and fidelity cost of simplification) for the built-in maps and the real
  maps in ``../shared/maps`` (skipped where absent);
* MuJoCo steps per second for the office scene with 4 robots (bare ``mj_step`` and through
  :meth:`MultiRobotSim.step` with its stability checks);
* lidar rays per second (``mj_multiRay``, 4 robots x 180 rays, 4 m range), and the cost of
  rasterising a scan onto a 0.1 m grid (:func:`coverage_env.sim.mark_scan`);
* physics + lidar milliseconds per control step (0.1 s of simulated time, 4 robots) on the
  office map and on the Willow Garage map (budget: 2 ms and 5 ms);
* rendered frames per second at 480 x 480 for the top-down MuJoCo view and the 2-D overlay.

Run ``python -m coverage_env.bench.sim`` (``--quick`` for a shorter run); the package-wide
``python -m coverage_env.bench`` calls :func:`main` too.

Example
-------
>>> from coverage_env.bench.sim import main
>>> results = main(["--quick", "--no-render", "--maps", "lshape"])  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import time
from typing import Callable

import numpy as np

from . import shared_maps_dir

__all__ = ["main", "run", "WILLOW_CONFIG", "MAP_OPTIONS", "shared_maps_dir"]

#: Scene settings used for Willow: walls pooled to a 0.2 m grid (full resolution has ~4,500
#: boxes and costs ~10 ms per control step; see the printed fidelity cost).
WILLOW_CONFIG = {"wall_cell_size": 0.2}

#: Per-map loading options. Levine draws its outside light grey (216: p = 0.153, free under
#: map_server's default free_thresh = 0.196) and its corridors, which open onto it, white:
#: a lower free_thresh keeps the corridors only.
MAP_OPTIONS = {"willow": {}, "intel": {}, "levine": {"free_thresh": 0.1}, "stata": {}}
_REAL = MAP_OPTIONS


def _best(fn: Callable[[], object], repeat: int, number: int) -> float:
    """Best-of-``repeat`` mean seconds per call over ``number`` calls."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


def _random_commands(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack([rng.uniform(-0.3, 0.6, n), rng.uniform(-2.0, 2.0, n)])


def _control_step_ms(sim, steps: int, seed: int = 0) -> tuple[float, float, float]:
    """(physics ms, lidar ms, total ms) per control step under random commands."""
    rng = np.random.default_rng(seed)
    tp = tl = 0.0
    cmd = _random_commands(rng, sim.n_robots)
    for k in range(steps):
        if k % 10 == 0:
            cmd = _random_commands(rng, sim.n_robots)
        t0 = time.perf_counter()
        sim.step(cmd)
        t1 = time.perf_counter()
        sim.lidar()
        t2 = time.perf_counter()
        tp += t1 - t0
        tl += t2 - t1
    return 1e3 * tp / steps, 1e3 * tl / steps, 1e3 * (tp + tl) / steps


def run(quick: bool = False, render: bool = True, maps: list[str] | None = None,
        out: Callable[[str], None] = print) -> dict:
    """Run the benchmark, print a report through ``out``, return the numbers.

    Parameters
    ----------
    quick : bool
        Fewer repetitions (for smoke tests).
    render : bool
        Include the rendering benchmarks.
    maps : list of str, optional
        Maps for the wall-box table (built-in names or real-map folder names); default all.
    out : callable
        Where lines go.

    Returns
    -------
    dict
        ``walls``, ``office``, ``willow``, ``render`` sections with the measured values.
    """
    import mujoco

    from ..maps import builtin_maps, load_map
    from ..sim import MultiRobotSim, SceneConfig, mark_scan, wall_boxes

    res: dict = {"walls": {}}
    steps = 30 if quick else 200
    shared = shared_maps_dir()

    # ---------------------------------------------------------------- wall boxes
    out("== wall boxes (obstacle cells merged into boxes; fidelity vs the source map)")
    names = maps if maps is not None else builtin_maps("drawn") + list(_REAL)
    for name in names:
        if name in _REAL:
            folder = shared / name
            if not folder.is_dir():
                out(f"  {name:<8} skipped ({folder} absent)")
                continue
            occ, kw = load_map(folder, **_REAL[name]), {}
        else:
            occ, kw = load_map(name), {}
        variants = [("full", {})]
        if occ.resolution < 0.2:
            variants.append(("pool 0.2 m", {"cell_size": 0.2}))
        for label, extra in variants:
            t = time.perf_counter()
            _, _, rep = wall_boxes(occ, **kw, **extra)
            dt = time.perf_counter() - t
            res["walls"][f"{name}/{label}"] = rep
            out(f"  {name:<8} {occ.shape[0]:>5} x {occ.shape[1]:<5} {label:<11} {rep.n_boxes:>6} boxes  "
                f"blocked {rep.blocked_free_cells:>6} free cells ({100 * rep.blocked_fraction:5.2f}%)  "
                f"opened {rep.opened_obstacle_cells:>6} obstacle cells  [{1e3 * dt:6.0f} ms]")

    # ---------------------------------------------------------------- office physics
    out("== office, 4 robots (timestep 0.005 s, 20 physics steps per 0.1 s control step)")
    sim = MultiRobotSim(load_map("office"), n_robots=4, seed=0)
    m, d = sim.model, sim.data
    sim.set_commands(np.tile([0.3, 0.5], (4, 1)))
    n = 200 if quick else 2000
    t_bare = _best(lambda: mujoco.mj_step(m, d), 3, n)
    sim.reset()
    t_ctrl = _best(lambda: sim.step(np.tile([0.3, 0.5], (4, 1))), 3, max(5, n // 40))
    phys_sps = sim.n_substeps / t_ctrl
    rays = sum(h.config.lidar_rays for h in sim.scene.robots)
    t_lidar = _best(sim.lidar, 3, 20 if quick else 200)
    p_ms, l_ms, tot_ms = _control_step_ms(sim, steps)
    grid = sim.map.resample(0.1)
    scan = sim.lidar()
    seen, hit = mark_scan(scan, grid)  # compile / warm up
    t_mark = _best(lambda: mark_scan(scan, grid, seen, hit), 3, 20 if quick else 200)
    res["office"] = {"mj_step_per_s": 1 / t_bare, "sim_steps_per_s": phys_sps,
                     "lidar_rays_per_s": rays / t_lidar, "physics_ms": p_ms, "lidar_ms": l_ms,
                     "control_step_ms": tot_ms, "wall_boxes": sim.scene.walls.n_boxes,
                     "mark_scan_ms": 1e3 * t_mark}
    out(f"  mj_step                  {1 / t_bare:10.0f} steps/s  ({1e6 * t_bare:.1f} us)")
    out(f"  MultiRobotSim.step       {phys_sps:10.0f} physics steps/s (with stability checks)")
    out(f"  lidar (mj_multiRay)      {rays / t_lidar:10.0f} rays/s  ({rays} rays per scan, "
        f"{1e3 * t_lidar:.2f} ms)")
    out(f"  control step             {tot_ms:6.2f} ms  = physics {p_ms:.2f} + lidar {l_ms:.2f}"
        f"   (budget 2 ms)")
    out(f"  mark_scan (0.1 m grid)   {1e3 * t_mark:6.2f} ms  ({rays} rays onto {grid.shape[0]} x "
        f"{grid.shape[1]} cells)")

    # ---------------------------------------------------------------- Willow
    folder = shared / "willow"
    if folder.is_dir():
        occ = load_map(folder)
        res["willow"] = {}
        for label, cfg in (("pool 0.2 m", WILLOW_CONFIG), ("full res", {})):
            s = MultiRobotSim(occ, n_robots=4, seed=0, config=SceneConfig(**cfg))
            p_ms, l_ms, tot_ms = _control_step_ms(s, steps // 2 if label == "full res" else steps)
            res["willow"][label] = {"physics_ms": p_ms, "lidar_ms": l_ms, "control_step_ms": tot_ms,
                                    "wall_boxes": s.scene.walls.n_boxes}
            out(f"== willow ({label}, {s.scene.walls.n_boxes} wall boxes), 4 robots: control step "
                f"{tot_ms:6.2f} ms = physics {p_ms:.2f} + lidar {l_ms:.2f}"
                + ("   (budget 5 ms)" if label == "pool 0.2 m" else "   (reference)"))
    else:
        out(f"== willow skipped ({folder} absent)")

    # ---------------------------------------------------------------- rendering
    if render:
        from ..render import OverlayRenderer, SceneRenderer, format_caption, gl_available

        res["render"] = {}
        frames = 10 if quick else 60
        if gl_available():
            with SceneRenderer(sim.model, 480, 480) as r:
                r.topdown(sim.data)  # warm-up
                t = _best(lambda: r.topdown(sim.data), 2, frames)
                tc = _best(lambda: r.chase(sim.data, 0), 1, max(5, frames // 3))
            res["render"]["topdown_fps"] = 1 / t
            res["render"]["chase_fps"] = 1 / tc
            out(f"== render 480 x 480: top-down MuJoCo {1 / t:6.1f} fps (budget 20), "
                f"chase {1 / tc:6.1f} fps")
        else:
            out("== render: no OpenGL backend; MuJoCo views skipped")
        grid = sim.map.resample(0.1)
        ov = OverlayRenderer(sim.map, 480, grid=grid)
        rng = np.random.default_rng(0)
        field = np.where(grid.free, rng.random(grid.shape), np.nan)
        owner = np.where(grid.free, (np.arange(grid.shape[0])[:, None] * 4 // grid.shape[0])
                         + 0 * np.arange(grid.shape[1])[None, :], -1)
        tracks = [np.cumsum(rng.normal(0, 0.02, (300, 2)), axis=0) + p[:2] for p in sim.poses()]
        text = format_caption(step=123, H=4.56, explored=0.5)
        t = _best(lambda: ov.draw(field=field, owner=owner, poses=sim.poses(), trajectories=tracks,
                                  radii=[4.0] * 4, caption=text), 2, frames)
        res["render"]["overlay_fps"] = 1 / t
        out(f"== render 480 x 480: 2-D overlay (field + owners + robots + tracks + caption) "
            f"{1 / t:6.1f} fps")
    return res


def main(argv: list[str] | None = None) -> dict:
    """Command-line entry point; returns the results of :func:`run`.

    Examples
    --------
    >>> from coverage_env.bench.sim import main
    >>> r = main(["--quick", "--no-render", "--maps", "lshape"])  # doctest: +ELLIPSIS
    == wall boxes ...
    >>> r["office"]["wall_boxes"] > 0
    True
    """
    p = argparse.ArgumentParser(prog="python -m coverage_env.bench.sim", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.add_argument("--no-render", action="store_true", help="skip rendering benchmarks")
    p.add_argument("--maps", nargs="*", default=None,
                   help="maps for the wall-box table (default: lshape office willow intel levine stata)")
    # parse_known_args: a parent command (python -m coverage_env.bench) may pass its own flags
    a, _unknown = p.parse_known_args(argv)
    return run(quick=a.quick, render=not a.no_render, maps=a.maps)


if __name__ == "__main__":
    main()
