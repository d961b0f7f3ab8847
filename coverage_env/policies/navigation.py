"""Navigation on the team's map, shared by the reference policy and the baselines.

* :class:`ConfigurationSpace` -- the cells a robot's centre may occupy: cells whose centre
  lies farther than the robot's radius plus a margin from every cell the team believes to be
  a wall (distance to the wall cell's square; the discs round the robots left open: they
  stand there), as a unit-weight view of one full-grid
  :class:`~coverage_env.geometry.GridSpace` (paths in metres; a distance field is one
  compiled sweep, 1-3 ms on the office map, less when it stops early: see
  :meth:`ConfigurationSpace.distance_from`).  Cached per step; the dilation is updated
  cell by cell while walls are only added (the team's map grows), and redone in full when
  one disappears.
* :func:`frontier_cells` -- unexplored cells next to explored free space.
* :func:`carrot` -- follow a distance field: head for the cell within a disc round the
  robot that is closest to the target along the field (one neighbouring cell ahead is too
  short a lever on a 5 cm grid: its direction flips from step to step).

Examples
--------
>>> import numpy as np
>>> from coverage_env.policies.navigation import ConfigurationSpace, carrot
>>> cs = ConfigurationSpace((40, 20), 0.1, body_radius=0.17)
>>> occ = np.zeros((40, 20)); occ[20, :15] = 1.0              # a wall with a gap at the top
>>> nav = cs.space(occ, [[0.5, 0.5]], threshold=0.5, key=0)
>>> field = cs.distance_from(nav, [3.5, 0.5])                # distances to a goal behind it
>>> v = carrot(field, np.array([0.5, 0.5]), cs, target=[3.5, 0.5], speed=0.5)
>>> bool(v[1] > 0)                                           # round the wall: up first
True
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..geometry import GridSpace, geodesic_voronoi
from ..tasks.walls import clearance_footprint

__all__ = ["ConfigurationSpace", "carrot", "frontier_cells"]


class ConfigurationSpace:
    """Configuration space of a disc robot on a grid; see the module docstring.

    Parameters
    ----------
    shape : (int, int)
        The planning grid.
    resolution : float
        Cell size, m.
    body_radius : float
        Robot radius, m.
    margin : float
        Extra clearance, m.
    lookahead : float
        Radius of the disc :func:`carrot` searches, m.
    """

    def __init__(self, shape, resolution: float, body_radius: float, *, margin: float = 0.05,
                 lookahead: float = 0.35) -> None:
        self.shape = (int(shape[0]), int(shape[1]))
        self.h = float(resolution)
        self.radius = float(body_radius) + float(margin)
        self.base = GridSpace.plane(np.ones(self.shape, bool), self.h)  # vertex = i * ny + j
        r = int(np.ceil(self.radius / self.h))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        keep = di ** 2 + dj ** 2 <= r * r
        self._robot_disc = (di[keep], dj[keep])
        # the dilation's stamp: the cells nearer than the radius to a wall cell's square
        # (the guard's rule)
        self._footprint = clearance_footprint(self.radius, self.h)
        self._stamp = (di[self._footprint], dj[self._footprint])
        r = max(1, int(round(float(lookahead) / self.h)))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        keep = di ** 2 + dj ** 2 <= r * r
        self.disc = (di[keep], dj[keep])
        self._key = None
        self._view = None
        self._walls = None
        self._dilated = None

    def cell(self, p) -> tuple[int, int]:
        """Grid cell of a chart point (clipped into the grid)."""
        i = min(max(int(p[0] // self.h), 0), self.shape[0] - 1)
        j = min(max(int(p[1] // self.h), 0), self.shape[1] - 1)
        return i, j

    def vertex(self, p) -> int:
        i, j = self.cell(p)
        return i * self.shape[1] + j

    def space(self, occ: np.ndarray, positions, threshold: float, key=None):
        """The view for walls ``occ > threshold`` and robots at chart ``positions``; the
        previous view when ``key`` equals the previous call's (e.g. the step number)."""
        if key is not None and key == self._key and self._view is not None:
            return self._view
        wall = occ > threshold
        self._dilate(wall)
        blocked = self._dilated.copy()
        nx, ny = self.shape
        for p in positions:
            i, j = self.cell(p)
            ii, jj = i + self._robot_disc[0], j + self._robot_disc[1]
            ok = (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < ny)
            ii, jj = ii[ok], jj[ok]
            blocked[ii, jj] &= wall[ii, jj]
        self._view = self.base.reweighted(None, blocked)
        self._key = key
        return self._view

    @property
    def clear(self) -> np.ndarray:
        """Flat bool per vertex: the cells a robot's centre may occupy as of the last
        :meth:`space` call (outside the grown walls, without the discs left open round the
        robots: a target must be such a cell, or the robot drives into the wall to reach it)."""
        return ~self._dilated.ravel()

    def _dilate(self, wall: np.ndarray) -> None:
        """Bring ``self._dilated`` (walls grown by the radius) up to date with ``wall``:
        stamp the footprint round each new wall cell, or one binary dilation when a wall cell
        has gone (or on the first call)."""
        old = self._walls
        if old is not None and not np.any(old & ~wall):
            new = np.flatnonzero(wall & ~old)
            if new.size:
                nx, ny = self.shape
                i = (new // ny)[:, None] + self._stamp[0][None]
                j = (new % ny)[:, None] + self._stamp[1][None]
                ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
                self._dilated[i[ok], j[ok]] = True
                self._walls = wall
            return
        self._dilated = ndimage.binary_dilation(wall, structure=self._footprint)
        self._walls = wall

    def distance_from(self, view, point, *, toward=None, slack: float = 0.0):
        """Distance (m) along ``view`` from a chart point to every vertex (inf where
        unreachable, everywhere when the point's cell is blocked); one sweep.

        With ``toward`` (vertex indices or a mask), the sweep stops ``slack`` metres beyond
        the nearest of them, and the result is ``(distance, reach)``: exact below ``reach``,
        ``inf`` beyond (``reach`` is ``inf`` when the sweep ran to the end)."""
        point = np.asarray(point, float)
        if view.blocked[self.vertex(point)]:
            out = np.full(view.n_vertices, np.inf)
            return out if toward is None else (out, np.inf)
        if toward is None:
            return geodesic_voronoi(view, point[None], direction="first_edge").distance
        t = geodesic_voronoi(view, point[None], direction="first_edge", targets=toward, target_slack=slack)
        return t.distance, t.reach


def carrot(field: np.ndarray, p: np.ndarray, cs: ConfigurationSpace, target, speed: float) -> np.ndarray:
    """Chart velocity (``speed``) towards the cell within ``cs``'s look-ahead disc nearest the
    target along ``field`` (distance to the target per vertex of ``cs.base``); towards the
    target itself when no cell nearby is nearer than the robot's own; zero when nothing
    nearby is reachable."""
    nx, ny = cs.shape
    ci, cj = int(p[0] // cs.h), int(p[1] // cs.h)
    i, j = ci + cs.disc[0], cj + cs.disc[1]
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    i, j = i[ok], j[ok]
    vals = field[i * ny + j]
    m = int(np.argmin(vals))
    if not np.isfinite(vals[m]):
        return np.zeros(2)
    own = field[ci * ny + cj] if (0 <= ci < nx and 0 <= cj < ny) else np.inf
    goal = np.asarray(target, float) if vals[m] >= own else (np.array([i[m], j[m]], float) + 0.5) * cs.h
    step = goal - p
    n = float(np.linalg.norm(step))
    if n < 1e-9:
        return np.zeros(2)
    return step / n * speed


def frontier_cells(entropy: np.ndarray, occ: np.ndarray, tau: float, occupied_threshold: float) -> np.ndarray:
    """Frontier cells, bool grid: entropy (nats) at least ``tau``, not believed occupied, next
    (4-neighbours) to a cell that is explored (``< tau``) and more likely free than not."""
    known_free = (entropy < tau) & (occ < 0.5)
    near = np.zeros_like(known_free)
    near[1:] |= known_free[:-1]
    near[:-1] |= known_free[1:]
    near[:, 1:] |= known_free[:, :-1]
    near[:, :-1] |= known_free[:, 1:]
    return (entropy >= tau) & (occ <= occupied_threshold) & near
