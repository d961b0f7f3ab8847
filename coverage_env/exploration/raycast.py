"""The project's one ray walker: exact grid traversal of a segment (Amanatides & Woo, 1987).

Coordinates here are *grid units*: cell ``(ix, iy)`` is the unit square
``[ix, ix + 1) x [iy, iy + 1)`` and the grid is ``[0, nx) x [0, ny)``; a point belongs to the
cell ``(floor(x), floor(y))``. Callers convert world metres with the grid's origin, yaw and
resolution first (:class:`~coverage_env.exploration.OccupancyBelief` and
:func:`coverage_env.sim.mark_scan` do).

:func:`walk_segment` (numba, callable from other kernels) lists, in order from the start, the
cells the segment ``(x0, y0) -> (x1, y1)`` passes through, clipped to the grid:

* it steps from cell to cell across one cell edge at a time (a 4-connected path: a ray never
  slips diagonally between two cells that share only a corner, so it cannot leak through a
  diagonal wall);
* the first cell is the one containing the start (or where the segment enters the grid), the
  last the one containing the end (or where it leaves the grid);
* exactly the cells whose interior the segment crosses, plus the start and end cells, with one
  boundary case: where the segment passes exactly through a grid vertex, the walker steps in x
  first, adding one of the two cells that touch the segment only at that vertex.
  A segment running exactly along a grid line belongs to the cells on the side ``floor``
  gives (``y = 2.0`` runs through row 2).

:func:`sees_cell` (numba) is the line-of-sight test built on it that the observable cells
and the reference policy's last resort share: a segment from a cell's centre to another
cell's centre or a point a tenth inside one of its corners, within a range, crossing only
passable cells.

:func:`ray_cells` is the same walk from Python (an ``(k, 2)`` index array), for tests and
plots. :func:`ray_extent` and :func:`hit_cell` hold the inverse sensor model's geometry, shared
by the belief and by ``mark_scan``: a ray that hit something is walked to ``margin`` cells
short of its range (those cells are free), and the cell ``margin`` beyond the range is the one
it hit (a wall surface lies on a cell edge, so without the nudge ``floor`` would pick the free
cell in front of a wall for rays travelling in -x or -y).

Examples
--------
>>> from coverage_env.exploration.raycast import ray_cells
>>> ray_cells((0.5, 0.5), (3.5, 1.9), (5, 5)).tolist()
[[0, 0], [1, 0], [1, 1], [2, 1], [3, 1]]
>>> ray_cells((-2.0, 0.5), (1.5, 0.5), (5, 5)).tolist()   # clipped: enters at x = 0
[[0, 0], [1, 0]]
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["walk_segment", "sees_cell", "ray_cells", "ray_extent", "hit_cell", "point_cell", "max_cells"]

# the points of a cell a line of sight may end at (grid units from its lower corner): its
# centre, then a tenth of a cell inside each corner (:func:`sees_cell`)
_END_X = np.array([0.5, 0.1, 0.9, 0.1, 0.9])
_END_Y = np.array([0.5, 0.1, 0.1, 0.9, 0.9])


def max_cells(shape) -> int:
    """Buffer length :func:`walk_segment` may need on a grid of ``shape``: ``nx + ny``."""
    return int(shape[0]) + int(shape[1])


@numba.njit(cache=True, nogil=True)
def walk_segment(x0, y0, x1, y1, nx, ny, out):  # pragma: no cover - jit
    """Write the flat indices ``ix * ny + iy`` of the cells the segment crosses into ``out``.

    Parameters
    ----------
    x0, y0, x1, y1 : float
        Segment ends in grid units (finite).
    nx, ny : int
        Grid shape.
    out : numpy.ndarray of int64
        Buffer of length >= ``nx + ny`` (:func:`max_cells`).

    Returns
    -------
    int
        Number of cells written, in order from the start (0 if the segment misses the grid).
    """
    dx = x1 - x0
    dy = y1 - y0
    # Liang-Barsky clip of t in [0, 1] to the box [0, nx] x [0, ny]
    t0 = 0.0
    t1 = 1.0
    if dx == 0.0:
        if x0 < 0.0 or x0 >= nx:        # parallel to x = const, outside (x = nx is outside)
            return 0
    else:
        ta = (0.0 - x0) / dx
        tb = (nx - x0) / dx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    if dy == 0.0:
        if y0 < 0.0 or y0 >= ny:
            return 0
    else:
        ta = (0.0 - y0) / dy
        tb = (ny - y0) / dy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    if t0 > t1:
        return 0
    sx = x0 + t0 * dx if t0 > 0.0 else x0
    sy = y0 + t0 * dy if t0 > 0.0 else y0
    ex = x0 + t1 * dx if t1 < 1.0 else x1
    ey = y0 + t1 * dy if t1 < 1.0 else y1
    # a point on the high edge (x = nx) belongs to no cell; the segment next to it to nx - 1
    ix = min(max(int(math.floor(sx)), 0), nx - 1)
    iy = min(max(int(math.floor(sy)), 0), ny - 1)
    jx = min(max(int(math.floor(ex)), 0), nx - 1)
    jy = min(max(int(math.floor(ey)), 0), ny - 1)
    if t0 == t1 and (sx >= nx or sy >= ny):
        return 0                          # touches the high edge at one point only
    sfx = ny if dx > 0.0 else -ny         # a step in x moves the flat index by +-ny
    sfy = 1 if dy > 0.0 else -1
    # parameter t at which the segment crosses the next vertical / horizontal cell edge, and
    # the t per cell; an axis with no step left is never compared again (below)
    tdx = abs(1.0 / dx) if dx != 0.0 else math.inf
    tdy = abs(1.0 / dy) if dy != 0.0 else math.inf
    tmx = ((ix + 1.0 if dx > 0.0 else ix * 1.0) - x0) / dx if dx != 0.0 else math.inf
    tmy = ((iy + 1.0 if dy > 0.0 else iy * 1.0) - y0) / dy if dy != 0.0 else math.inf
    nsx = abs(jx - ix)
    nsy = abs(jy - iy)
    f = ix * ny + iy
    out[0] = f
    k = 1
    # exactly nsx + nsy steps to the end cell, so rounding in tmx / tmy can reorder a
    # near-corner crossing but never overshoot or leave the grid; ties step in x
    while nsx > 0 and nsy > 0:
        if tmy < tmx:
            f += sfy
            tmy += tdy
            nsy -= 1
        else:
            f += sfx
            tmx += tdx
            nsx -= 1
        out[k] = f
        k += 1
    for _ in range(nsy):
        f += sfy
        out[k] = f
        k += 1
    for _ in range(nsx):
        f += sfx
        out[k] = f
        k += 1
    return k


@numba.njit(cache=True, nogil=True, inline="always")
def sees_cell(si, sj, i, j, passable, nx, ny, r2, buf):  # pragma: no cover - jit
    """Whether a segment from the centre of cell ``(si, sj)`` to the centre of cell ``(i, j)``,
    or to a point a tenth of a cell inside one of its corners, at most ``sqrt(r2)`` cells
    long, crosses only cells ``passable`` holds (flat bool of an ``nx x ny`` grid; ``(i, j)``
    itself excepted).  ``buf``: a :func:`walk_segment` buffer (:func:`max_cells`)."""
    goal = i * ny + j
    for t in range(_END_X.shape[0]):
        ex = i + _END_X[t]
        ey = j + _END_Y[t]
        dx = ex - (si + 0.5)
        dy = ey - (sj + 0.5)
        if dx * dx + dy * dy > r2:
            continue
        k = walk_segment(si + 0.5, sj + 0.5, ex, ey, nx, ny, buf)
        clear = True
        for q in range(k):
            c = buf[q]
            if c != goal and not passable[c]:
                clear = False
                break
        if clear:
            return True
    return False


@numba.njit(cache=True, nogil=True, inline="always")
def ray_extent(rng, is_hit, margin):  # pragma: no cover - jit
    """Length (grid units) of the free part of a ray: ``max(rng - margin, 0)`` if it hit
    something, else ``rng`` (a range-limit ray is free all the way)."""
    if is_hit:
        return max(rng - margin, 0.0)
    return rng


@numba.njit(cache=True, nogil=True, inline="always")
def point_cell(gx, gy, nx, ny):  # pragma: no cover - jit
    """Flat index of the cell holding the point ``(gx, gy)`` (grid units), or -1 off the grid
    (a ray's point inside the obstacle it hit)."""
    if 0.0 <= gx < nx and 0.0 <= gy < ny:
        return int(math.floor(gx)) * ny + int(math.floor(gy))
    return -1


@numba.njit(cache=True, nogil=True, inline="always")
def hit_cell(ox, oy, c, s, rng, margin, nx, ny):  # pragma: no cover - jit
    """Flat index of the cell ``margin`` beyond the end of a ray that hit something, or -1
    where that point is off the grid."""
    d = rng + margin
    return point_cell(ox + c * d, oy + s * d, nx, ny)


def ray_cells(start, end, shape) -> np.ndarray:
    """Cells ``(ix, iy)`` the segment ``start -> end`` (grid units) crosses, in order.

    Parameters
    ----------
    start, end : array_like of float, shape (2,)
        Segment ends in grid units (cell ``(i, j)`` is ``[i, i+1) x [j, j+1)``).
    shape : tuple of int
        ``(nx, ny)``; the walk is clipped to the grid.

    Returns
    -------
    numpy.ndarray of int64, shape (k, 2)

    Raises
    ------
    ValueError
        Non-finite coordinates or a bad shape.

    Examples
    --------
    >>> from coverage_env.exploration.raycast import ray_cells
    >>> ray_cells((2.5, 2.5), (0.2, 2.5), (4, 4)).tolist()     # walking in -x
    [[2, 2], [1, 2], [0, 2]]
    """
    x0, y0 = (float(v) for v in np.asarray(start, float).reshape(2))
    x1, y1 = (float(v) for v in np.asarray(end, float).reshape(2))
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
        raise ValueError(f"start and end must be finite, got {start!r}, {end!r}")
    nx, ny = (int(v) for v in shape)
    if nx < 1 or ny < 1:
        raise ValueError(f"shape must be positive, got {shape!r}")
    buf = np.empty(nx + ny, np.int64)
    n = walk_segment(x0, y0, x1, y1, nx, ny, buf)
    return np.stack(np.divmod(buf[:n], ny), axis=-1)
