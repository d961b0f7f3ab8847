"""Line of sight for the view stands: where a robot may stand to see a cell (compiled).

Two tests, on purpose (measured: one for both moves the episodes, see ``docs/policy.md``):

* :func:`sees_line` -- the view stands' test (:meth:`~.stands.ViewStands._view_points`):
  the straight line between two cells' centres, sampled at fixed fractions, crosses no cell
  with occupancy above a limit (``LloydConfig.sight_limit``: never-seen cells block).
* :func:`~coverage_env.exploration.raycast.sees_cell` -- the lidar's own ray walker, used by
  the last resort (:func:`nearest_view_rays`): every cell a segment to the cell's centre or a
  corner crosses is passable (never-seen cells may be crossed: nothing else is left).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...exploration.raycast import sees_cell

__all__ = ["view_geometry", "sees_line", "sees_each", "nearest_view", "nearest_view_rays"]


def view_geometry(reach: float, h: float):
    """The fractions along a line of sight at which its cells are tested (ends excluded),
    and the cell offsets within ``reach``, nearest first (ties: row-major)."""
    r = int(math.ceil(reach / h))
    sight = np.linspace(0.0, 1.0, 2 * r + 2)[1:-1]
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    di, dj = di.ravel(), dj.ravel()
    d2 = di * di + dj * dj
    keep = np.sqrt(d2.astype(np.float64)) * h <= reach
    di, dj, d2 = di[keep], dj[keep], d2[keep]
    order = np.lexsort((dj, di, d2))
    return sight, (di[order].astype(np.int64), dj[order].astype(np.int64))


@njit(cache=True, nogil=True, inline="always")
def sees_line(i, j, a, b, occ, s, lim):  # pragma: no cover - jit
    """Whether cell ``(i, j)`` sees cell ``(a, b)``: no cell with ``occ > lim`` on the
    straight line between their centres at the fractions ``s``, ``(a, b)`` itself excepted
    (``lim`` 0.49, the default ``sight_limit``: a never-seen cell, 0.5, blocks)."""
    for t in range(s.shape[0]):
        li = np.int64(np.rint(i + (a - i) * s[t]))
        lj = np.int64(np.rint(j + (b - j) * s[t]))
        if (li != a or lj != b) and occ[li, lj] > lim:
            return False
    return True


@njit(cache=True, nogil=True)
def sees_each(si, sj, fi, fj, occ, s, lim, out):  # pragma: no cover - jit
    """``out[m]``: whether ``(si[m], sj[m])`` sees ``(fi[m], fj[m])`` (:func:`sees_line`)."""
    for m in range(fi.shape[0]):
        out[m] = sees_line(si[m], sj[m], fi[m], fj[m], occ, s, lim)


@njit(cache=True, nogil=True)
def nearest_view(fi, fj, di, dj, usable, occ, s, lim, out):  # pragma: no cover - jit
    """For each frontier cell ``(fi, fj)``: the first cell at the offsets ``(di, dj)``
    (nearest first) that is ``usable`` and sees it (:func:`sees_line`); ``out`` gets its
    ``(i, j)`` or stays ``-1``."""
    nx, ny = usable.shape
    for m in range(fi.shape[0]):
        a, b = fi[m], fj[m]
        for q in range(di.shape[0]):
            i, j = a + di[q], b + dj[q]
            if i < 0 or i >= nx or j < 0 or j >= ny or not usable[i, j]:
                continue
            if sees_line(i, j, a, b, occ, s, lim):
                out[m, 0] = i
                out[m, 1] = j
                break


@njit(cache=True, nogil=True)
def nearest_view_rays(fi, fj, di, dj, usable, passable, rc, buf, out):  # pragma: no cover - jit
    """For each cell ``(fi, fj)``: the first ``usable`` cell at the offsets ``(di, dj)``
    (nearest first) that sees it across ``passable`` cells within ``rc`` cells
    (:func:`~coverage_env.exploration.raycast.sees_cell`); ``out`` gets its ``(i, j)`` or
    stays ``-1``."""
    nx, ny = usable.shape
    flat = passable.ravel()
    r2 = rc * rc
    for m in range(fi.shape[0]):
        a, b = fi[m], fj[m]
        for q in range(di.shape[0]):
            i, j = a + di[q], b + dj[q]
            if i < 0 or i >= nx or j < 0 or j >= ny or not usable[i, j]:
                continue
            if sees_cell(i, j, a, b, flat, nx, ny, r2, buf):
                out[m, 0] = i
                out[m, 1] = j
                break
