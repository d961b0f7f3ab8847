"""Rasterise lidar scans onto an occupancy grid: which cells a scan saw, and where it hit.

Exploration needs the set of cells each scan observed. :func:`mark_scan` walks every ray of
a :class:`~coverage_env.sim.LidarScan` through a grid (an :class:`OccupancyMap`, typically the
planning grid ``sim.map.resample(cell_size)``) in steps of half a cell and marks the cells
it crosses as *seen*, and the cell at the end of each ray that hit something as *hit*. It is
compiled with numba: a few hundred microseconds for 4 robots x 180 rays.

Example
-------
>>> import numpy as np
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import MultiRobotSim, mark_scan
>>> sim = MultiRobotSim(load_map("lshape"), poses=[(2.0, 1.0, 0.0)])
>>> grid = sim.map.resample(0.1)
>>> seen, hit = mark_scan(sim.lidar(), grid)
>>> seen.shape == grid.shape, bool(seen.any()), bool(hit.any())
(True, True, True)
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..maps import OccupancyMap

__all__ = ["mark_scan"]


@numba.njit(cache=True)
def _walk(seen, hit, ox, oy, ang, rng, ishit, res, step):  # pragma: no cover - jit
    nx, ny = seen.shape
    for k in range(ang.shape[0]):
        c, s = math.cos(ang[k]), math.sin(ang[k])
        # a hit ray stops a quarter cell short of the surface: the cell it hit is not free
        end = max(rng[k] - 0.25 * res, 0.0) if ishit[k] else rng[k]
        n = int(end / step) + 1
        for t in range(n + 1):
            d = min(t * step, end)
            ix = int(math.floor((ox + c * d) / res))
            iy = int(math.floor((oy + s * d) / res))
            if 0 <= ix < nx and 0 <= iy < ny:
                seen[ix, iy] = True
        if ishit[k]:
            # nudge past the surface so the hit cell is the obstacle's, not the last free one
            d = rng[k] + 0.25 * res
            ix = int(math.floor((ox + c * d) / res))
            iy = int(math.floor((oy + s * d) / res))
            if 0 <= ix < nx and 0 <= iy < ny:
                hit[ix, iy] = True


def mark_scan(scan, grid: OccupancyMap, seen: np.ndarray | None = None,
              hit: np.ndarray | None = None, robots=None) -> tuple[np.ndarray, np.ndarray]:
    """Mark the grid cells the rays of ``scan`` crossed (``seen``) and ended on (``hit``).

    Parameters
    ----------
    scan : LidarScan
        From :meth:`MultiRobotSim.lidar`.
    grid : OccupancyMap
        The grid to mark (any resolution; the map's ``origin`` and yaw are honoured).
    seen, hit : numpy.ndarray of bool, optional
        Arrays of shape ``grid.shape`` to update in place (accumulate over time); new ones
        if omitted.
    robots : sequence of int, optional
        Only these robots' rays.

    Returns
    -------
    seen, hit : numpy.ndarray of bool
        ``seen`` includes the cells under the robots and every cell a ray passed through up
        to its end (the range limit, or just before the surface it hit); ``hit`` the cells
        just beyond each hit point.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim import MultiRobotSim, mark_scan
    >>> sim = MultiRobotSim(load_map("office"), n_robots=2, seed=0)
    >>> grid = sim.map.resample(0.25)
    >>> seen = np.zeros(grid.shape, bool); hit = np.zeros(grid.shape, bool)
    >>> for _ in range(3):                      # accumulate while driving
    ...     _ = sim.step([[0.3, 0.2], [0.3, -0.2]])
    ...     _ = mark_scan(sim.lidar(), grid, seen, hit)
    >>> bool(seen.sum() > 50)
    True
    """
    if seen is None:
        seen = np.zeros(grid.shape, bool)
    if hit is None:
        hit = np.zeros(grid.shape, bool)
    if seen.shape != grid.shape or hit.shape != grid.shape:
        raise ValueError(f"seen/hit must have the grid's shape {grid.shape}")
    yaw = grid.origin[2]
    idx = range(len(scan.ranges)) if robots is None else robots
    for k in idx:
        if len(scan.ranges[k]) == 0:
            continue
        ox, oy = grid.world_to_local(scan.origins[k][:2])
        _walk(seen, hit, float(ox), float(oy), np.asarray(scan.angles[k], np.float64) - yaw,
              np.asarray(scan.ranges[k], np.float64), np.asarray(scan.hit[k], np.bool_),
              float(grid.resolution), 0.5 * float(grid.resolution))
    return seen, hit
