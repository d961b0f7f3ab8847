"""What an exploring team can see at all: the cells exploration tasks are scored on.

An exploration task is done when its robots have explored the floor, but not every floor
cell of a real map can be seen by a robot with a body.  SLAM maps carry thin fans of free
cells into rooms (the mapping robot's beams through doorways) and strips behind passages
narrower than the robot; a lidar on a robot that cannot drive in may never cross them.
Scoring them would make a task that no policy can finish (on Willow Garage at 0.2 m, 0.5 %
of the free cells; its done threshold leaves 0.1 %).  So the env scores the *observable*
cells of the true map:

* a robot may stand where its centre is at least ``body_radius`` from every wall cell's
  square (the physical body fits; the reference policy plans with a margin on top), in a
  component (4-connected) of that configuration space holding a robot's start;
* a free cell is observable when a segment from the centre of such a stand to its centre,
  or to a point a tenth of a cell inside one of its corners, is no longer than the sensor
  range and crosses free cells only (:func:`~coverage_env.exploration.raycast.walk_segment`,
  the lidar's own ray walker).

Walls are every cell that is not free (on coarse planning grids, cells that are not
entirely floor block the segment: a slight undercount).  Stands are cell centres, so a
cell only a robot's off-centre pose could see may be missed (an undercount too); the
set never holds a cell no robot could see.  On the office map every free cell is
observable (`tests/test_env.py`).

Examples
--------
>>> import numpy as np
>>> from coverage_env.tasks.observable import observable_cells
>>> free = np.ones((30, 10), bool); free[15, :] = False; free[15, 5] = True   # a wall, one slit
>>> seen = observable_cells(free, 0.1, body_radius=0.17, sensor_range=4.0, starts=[[0.5, 0.5]])
>>> bool(seen[10, 5]), bool(seen[15, 5]), int(seen[20:].sum()) > 0   # the slit; through it
(True, True, True)
>>> bool(seen[16, 0])     # just behind the wall, off every line through the slit
False
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import ndimage

from ..exploration.raycast import max_cells, sees_cell
from .walls import clearance_footprint

__all__ = ["ObservableCells", "observable_cells", "standing_cells"]


def standing_cells(free: np.ndarray, resolution: float, body_radius: float) -> np.ndarray:
    """Cells whose centre is at least ``body_radius`` from every non-free cell's square
    (cells outside the grid count as walls): where a disc robot's centre fits."""
    free = np.asarray(free, bool)
    stamp = clearance_footprint(body_radius, resolution)
    r = stamp.shape[0] // 2
    wall = np.pad(~free, r, constant_values=True)
    return ~ndimage.binary_dilation(wall, structure=stamp)[r:r + free.shape[0], r:r + free.shape[1]]


class ObservableCells:
    """The observable cells of one true floor, for any robots' starts; see the module docstring.

    Parameters
    ----------
    free : numpy.ndarray of bool, shape (nx, ny)
        The true floor on the planning grid.
    resolution : float
        Cell size, m.
    body_radius, sensor_range : float
        The robots' radius and their largest sensor range, m.

    Calling it with the starts (chart coordinates, m from the grid's lower-left corner,
    shape ``(n, 2)``) gives the observable cells (a read-only subset of ``free``): one
    compiled pass (6 ms on the office map, 31 ms on Willow at 0.2 m), kept for the next call
    whose starts lie in the same configuration-space components.
    """

    def __init__(self, free, resolution: float, *, body_radius: float, sensor_range: float) -> None:
        free = np.asarray(free, bool)
        if free.ndim != 2:
            raise ValueError(f"free must be a 2-D bool array, got shape {free.shape}")
        h = float(resolution)
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f"resolution must be > 0, got {resolution!r}")
        if not (body_radius >= 0 and math.isfinite(body_radius)):
            raise ValueError(f"body_radius must be >= 0, got {body_radius!r}")
        if not (sensor_range > 0 and math.isfinite(sensor_range)):
            raise ValueError(f"sensor_range must be > 0, got {sensor_range!r}")
        self.free, self.h = free, h
        self.labels, _ = ndimage.label(standing_cells(free, h, body_radius) & free)
        self.range_cells = sensor_range / h
        reach = self.range_cells + 0.6               # a corner point lies up to 0.57 cells off the centre
        r = int(math.floor(reach))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        d2 = (di ** 2 + dj ** 2).ravel()
        keep = d2 <= reach * reach
        order = np.argsort(d2[keep], kind="stable")  # nearest stands first
        self._off = np.stack([di.ravel()[keep][order], dj.ravel()[keep][order]], axis=1).astype(np.int64)
        self._key: tuple | None = None
        self._mask: np.ndarray | None = None

    def components(self, starts) -> tuple[int, ...]:
        """Labels of the configuration-space components holding a start (0: none)."""
        starts = np.asarray(starts, float).reshape(-1, 2)
        nx, ny = self.free.shape
        ij = np.clip(np.floor(starts / self.h).astype(np.int64), 0, [nx - 1, ny - 1])
        return tuple(int(c) for c in np.unique(self.labels[ij[:, 0], ij[:, 1]]) if c > 0)

    def __call__(self, starts) -> np.ndarray:
        key = self.components(starts)
        if key != self._key or self._mask is None:
            stand = np.isin(self.labels, key)
            out = np.zeros(self.free.shape, bool)
            _observable(self.free, stand, self._off, self.range_cells,
                        np.zeros(max_cells(self.free.shape), np.int64), out)
            out.flags.writeable = False
            self._key, self._mask = key, out
        return self._mask


def observable_cells(free, resolution: float, *, body_radius: float, sensor_range: float,
                     starts) -> np.ndarray:
    """The free cells a robot's sensor can cross from somewhere it can stand
    (:class:`ObservableCells` for one set of starts)."""
    return ObservableCells(free, resolution, body_radius=body_radius, sensor_range=sensor_range)(starts)


@njit(cache=True, nogil=True)
def _observable(free, stand, off, rc, buf, out):  # pragma: no cover - jit
    nx, ny = free.shape
    flat = free.ravel()
    r2 = rc * rc
    for i in range(nx):
        for j in range(ny):
            if not free[i, j]:
                continue
            if stand[i, j]:
                out[i, j] = True
                continue
            found = False
            for m in range(off.shape[0]):
                si = i + off[m, 0]
                sj = j + off[m, 1]
                if si < 0 or si >= nx or sj < 0 or sj >= ny or not stand[si, sj]:
                    continue
                if sees_cell(si, sj, i, j, flat, nx, ny, r2, buf):  # (i, j) is free itself
                    found = True
                    break
            out[i, j] = found
