"""Walls near a robot on an observed occupancy grid, and the law's push into them.

Two parts of the benchmark need the same rule: the reference policy's wall guard slides
along walls instead of pressing into them, and the env's rest criterion does not count a
push that a wall stops (:class:`RestMonitor`).  Both read the observed occupancy grid in
chart coordinates (metres from the grid's lower-left corner, axes along the grid); cells
outside the grid count as walls.

* :func:`walls_near`: offsets from a point to the centres of the occupied cells in a square
  window round it.
* :func:`slide_off`: a velocity with its component into the nearest of those walls removed,
  if that wall is within a radius (:func:`wall_distances`).
* :class:`RestMonitor`: the team is at rest when, for every robot, the mean over the last
  ``steps`` control steps of its law velocity, less the push into a near wall, is shorter
  than ``tol``.

Why the mean and the wall: the discrete law is not continuous.  On the office map (coverage,
seed 0) one robot stood 0.35 m from a wall its law pointed into with ``|u| = 0.47`` (the
point-robot optimum lies behind the wall), and another chattered where its 2 x 2 seed stencil
changes, ``u`` flipping between (-0.04, -0.13) and (0.04, 0.05) within 2 cm; the plain rule
"every ``|u_k| < tol`` for ``steps`` steps" never held and the episode ran to truncation.  A
chattering law whose mean is small moves the robot nowhere, and a push into a wall moves it
nowhere either, so neither keeps the team from rest.

Examples
--------
>>> import numpy as np
>>> from coverage_env.tasks.walls import slide_off, walls_near
>>> occ = np.zeros((20, 20), np.float32); occ[12:, :] = 1.0       # a wall from x = 0.6 m
>>> off = walls_near(occ, np.array([0.525, 0.525]), 0.05, 0.4, 0.5)   # a cell centre
>>> slide_off(np.array([1.0, 0.5]), off, 0.05, 0.4).round(6).tolist()  # the push into it goes
[0.0, 0.5]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["RestMonitor", "clearance_footprint", "nearest_points", "slide_off", "wall_distances", "walls_near"]


def walls_near(occ: np.ndarray, p: np.ndarray, resolution: float, reach: float, threshold: float) -> np.ndarray:
    """Chart offsets (m) from ``p`` to the centres of the occupied cells (``occ >
    threshold``, or outside the grid) within ``reach`` + one cell in each axis, shape (M, 2),
    in row-major window order."""
    h = float(resolution)
    r = int(math.ceil(float(reach) / h)) + 1
    ci, cj = int(p[0] // h), int(p[1] // h)
    out = np.empty(((2 * r + 1) ** 2, 2))
    m = _walls_near(occ, float(p[0]), float(p[1]), h, ci, cj, r, float(threshold), out)
    return out[:m]


@njit(cache=True, nogil=True)
def _walls_near(occ, px, py, h, ci, cj, r, threshold, out):  # pragma: no cover - jit
    nx, ny = occ.shape
    m = 0
    for di in range(-r, r + 1):
        i = ci + di
        for dj in range(-r, r + 1):
            j = cj + dj
            if 0 <= i < nx and 0 <= j < ny and not occ[i, j] > threshold:
                continue
            out[m, 0] = (i + 0.5) * h - px
            out[m, 1] = (j + 0.5) * h - py
            m += 1
    return m


def wall_distances(off: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) from the point to each wall cell of ``off`` (from :func:`walls_near`):
    to the cell's square, 0 inside it.  (Not the centre's distance less half a cell: that is
    the square's distance only straight across a face; towards a corner it overstates the
    clearance by up to ``(sqrt(2) - 1) / 2`` of a cell, 4 cm on a 0.2 m grid.)"""
    a = np.maximum(np.abs(off) - 0.5 * resolution, 0.0)
    return np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1])


def clearance_footprint(radius: float, resolution: float) -> np.ndarray:
    """Bool ``(2r + 1, 2r + 1)`` stamp, ``r = ceil(radius / resolution)``: the cells whose
    centre lies nearer than ``radius`` to the square of a wall cell at the centre
    (:func:`wall_distances`; not to its centre: on a 0.2 m grid a wall's diagonal neighbour
    has its centre 0.28 m from the wall's centre but 0.14 m from its corner, inside a
    0.17 m body).  Dilating walls by it gives the cells a disc of ``radius`` does not fit."""
    h = float(resolution)
    r = int(math.ceil(float(radius) / h))
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    off = np.stack([di.ravel(), dj.ravel()], axis=1) * h
    return (wall_distances(off, h) < radius).reshape(di.shape)


def nearest_points(off: np.ndarray, resolution: float) -> np.ndarray:
    """Offsets (m) from the point to the nearest point of each wall cell's square (the
    centre's offset where the point lies inside the square)."""
    a = np.sign(off) * np.maximum(np.abs(off) - 0.5 * resolution, 0.0)
    inside = ~np.any(a != 0.0, axis=1)
    a[inside] = off[inside]
    return a


def slide_off(v: np.ndarray, off: np.ndarray, resolution: float, radius: float, *,
              dist: np.ndarray | None = None) -> np.ndarray:
    """``v`` (a new array) less its component into the nearest wall of ``off`` (from
    :func:`walls_near`) when that wall (:func:`wall_distances`, or ``dist`` where the caller
    has them) is closer than ``radius``."""
    v = np.array(v, dtype=float)
    if off.shape[0] == 0:
        return v
    if dist is None:
        dist = wall_distances(off, resolution)
    k = int(np.argmin(dist))
    if dist[k] < radius:
        o = nearest_points(off[k:k + 1], resolution)[0]   # away from the square, not its centre
        n = o / max(float(np.linalg.norm(o)), 1e-9)
        into = float(v @ n)
        if into > 0:
            v -= into * n
    return v


class RestMonitor:
    """Whether the team is at rest: the windowed mean of each robot's law velocity, less
    its push into a wall within ``radius``, shorter than ``tol``.

    Parameters
    ----------
    n : int
        Robots.
    steps : int
        Window (control steps); no rest before it is full.  ``speed`` is the mean's length
        over the window (over its filled part before that).
    tol : float
        Speed, in the law's units (m per unit gain: the step to the cell's centroid).
    resolution : float
        Grid cell size, m.
    radius : float
        Walls nearer than this take the push (the reference policy's guard uses 0.4 m).
    threshold : float
        Occupancy above which a cell is a wall.

    Examples
    --------
    >>> import numpy as np
    >>> occ = np.zeros((20, 20), np.float32); occ[12:, :] = 1.0
    >>> rest = RestMonitor(1, steps=2, tol=0.05, resolution=0.05, radius=0.4, threshold=0.5)
    >>> p = np.array([[0.525, 0.525]])
    >>> rest.update(np.array([[0.5, 0.0]]), p, occ), rest.speed.tolist()  # into the wall
    (False, [0.0])
    >>> rest.update(np.array([[0.3, 0.02]]), p, occ), rest.speed.round(3).tolist()
    (True, [0.01])
    >>> rest.update(np.array([[0.0, -0.3]]), p, occ), rest.speed.round(3).tolist()  # along it
    (False, [0.14])
    """

    def __init__(self, n: int, *, steps: int, tol: float, resolution: float, radius: float,
                 threshold: float) -> None:
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps!r}")
        self.n, self.steps, self.tol = int(n), int(steps), float(tol)
        self.resolution, self.radius, self.threshold = float(resolution), float(radius), float(threshold)
        self.reset()

    def reset(self) -> None:
        """Empty the window."""
        self._ring = np.zeros((self.steps, self.n, 2))
        self._count = 0
        self.speed = np.zeros(self.n)  # |mean| over the window (its filled part until it is full)

    def update(self, velocity: np.ndarray, positions: np.ndarray, occ: np.ndarray) -> bool:
        """Add one step's law velocities (n, 2) at chart ``positions`` (n, 2) on the
        occupancy grid ``occ``; return whether the team is at rest."""
        row = self._ring[self._count % self.steps]
        for k in range(self.n):
            off = walls_near(occ, positions[k], self.resolution, self.radius, self.threshold)
            row[k] = slide_off(velocity[k], off, self.resolution, self.radius)
        self._count += 1
        self.speed = np.linalg.norm(self._ring[:min(self._count, self.steps)].mean(axis=0), axis=1)
        return self._count >= self.steps and bool(np.all(self.speed < self.tol))
