"""Rasterise lidar scans onto an occupancy grid: which cells a scan saw, and where it hit.

Exploration needs the set of cells each scan observed. :func:`mark_scan` walks every ray of
a :class:`~coverage_env.sim.LidarScan` through a grid (an :class:`OccupancyMap`, typically the
planning grid ``sim.map.resample(cell_size)``) with the project's one ray walker,
:func:`coverage_env.exploration.raycast.walk_segment` (exact cell-by-cell traversal), and
marks the cells it crosses as *seen*, and the cell at the end of each ray that hit something
as *hit*, with the same inverse-sensor geometry as
:class:`coverage_env.exploration.OccupancyBelief` (a hit ray is free up to a quarter cell short
of the surface; the hit cell holds the scan's point inside the wall, ``LidarScan.inside``). It is compiled with numba: well
under a millisecond for 4 robots x 180 rays.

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

from ..exploration.raycast import hit_cell, max_cells, point_cell, ray_extent, walk_segment
from ..maps import OccupancyMap

__all__ = ["mark_scan"]


@numba.njit(cache=True)
def _walk(seen, hit, ox, oy, ang, rng, ishit, inv_res, margin, buf, hgx, hgy):  # pragma: no cover - jit
    # ox, oy in grid units; ranges in metres; margin in cells; hgx, hgy: points inside what
    # each ray hit in grid units (NaN: margin beyond the end along the ray), or empty
    nx, ny = seen.shape
    for k in range(ang.shape[0]):
        c, s = math.cos(ang[k]), math.sin(ang[k])
        r = rng[k] * inv_res
        d = ray_extent(r, ishit[k], margin)
        n = walk_segment(ox, oy, ox + c * d, oy + s * d, nx, ny, buf)
        for i in range(n):
            seen[buf[i] // ny, buf[i] % ny] = True
        if ishit[k]:
            if hgx.shape[0] > 0 and hgx[k] == hgx[k]:
                f = point_cell(hgx[k], hgy[k], nx, ny)
            else:
                f = hit_cell(ox, oy, c, s, r, margin, nx, ny)
            if f >= 0:
                hit[f // ny, f % ny] = True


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
        to its end (the range limit, or just before the surface it hit); ``hit`` the cell
        holding each hit ray's point inside the wall (``scan.inside``) where the scan has
        one, else the cell just beyond the hit point along the ray.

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
    res = float(grid.resolution)
    buf = np.empty(max_cells(grid.shape), np.int64)
    idx = range(len(scan.ranges)) if robots is None else robots
    inside = getattr(scan, "inside", None)  # the hit cell holds the point inside the wall a ray hit
    for k in idx:
        if len(scan.ranges[k]) == 0:
            continue
        ox, oy = grid.world_to_local(scan.origins[k][:2])
        if inside is None:
            hgx = hgy = np.zeros(0)
        else:
            loc = grid.world_to_local(np.asarray(inside[k], np.float64)) / res
            hgx, hgy = np.ascontiguousarray(loc[:, 0]), np.ascontiguousarray(loc[:, 1])
        _walk(seen, hit, float(ox) / res, float(oy) / res,
              np.asarray(scan.angles[k], np.float64) - yaw,
              np.asarray(scan.ranges[k], np.float64), np.asarray(scan.hit[k], np.bool_),
              1.0 / res, 0.25, buf, hgx, hgy)
    return seen, hit
