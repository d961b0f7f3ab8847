"""The straight-line (Cortes et al.) Lloyd baseline that the geodesic controller generalises.

Each robot owns the free cells nearest to it in straight-line chart distance and moves to
its cell's centroid.  Exact for convex flat domains; in a non-convex one the centroid can
fall inside an obstacle, and a robot heading there stops against it.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry import GridSpace, euclidean_lloyd_step
>>> space = GridSpace.plane(np.ones((40, 40), bool), cell_size=0.025)
>>> np.round(euclidean_lloyd_step(space, [[0.2, 0.5], [0.7, 0.5]]), 3).tolist()
[[0.225, 0.5], [0.725, 0.5]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .coverage import check_density
from .space import GridSpace
from .voronoi import validate_sites

__all__ = ["EuclideanLloydResult", "euclidean_voronoi", "euclidean_lloyd_step", "euclidean_lloyd"]


def euclidean_voronoi(space: GridSpace, sites) -> np.ndarray:
    """Owner of each free vertex by straight-line chart distance (ties: lowest index)."""
    p = validate_sites(space, sites)
    _, owner = cKDTree(p).query(space.coords)
    return owner.astype(np.int32)


def euclidean_lloyd_step(space: GridSpace, sites, density=None) -> np.ndarray:
    """Centroids (chart coordinates) of the straight-line Voronoi cells, shape (n, 2).

    The centroid of a cell with no mass is the robot's own position.
    """
    p = validate_sites(space, sites)
    phi = check_density(space, density)
    owner = euclidean_voronoi(space, p)
    w = phi * space.volume
    mass = np.bincount(owner, weights=w, minlength=p.shape[0])
    cx = np.bincount(owner, weights=w * space.coords[:, 0], minlength=p.shape[0])
    cy = np.bincount(owner, weights=w * space.coords[:, 1], minlength=p.shape[0])
    out = p.copy()
    ok = mass > 0
    out[ok, 0] = cx[ok] / mass[ok]
    out[ok, 1] = cy[ok] / mass[ok]
    return out


@dataclass(frozen=True)
class EuclideanLloydResult:
    """Outcome of :func:`euclidean_lloyd`.

    Attributes
    ----------
    positions : ndarray, shape (n, 2)
    trajectory : ndarray, shape (T + 1, n, 2)
    centroids : ndarray, shape (T, n, 2)
        The straight-line centroid each robot headed for at each step.
    centroid_free : ndarray of bool, shape (T, n)
        Whether that centroid lies in free space.
    blocked : ndarray of bool, shape (T, n)
        Whether an obstacle stopped the robot short of its centroid.
    converged : bool
    """

    positions: np.ndarray
    trajectory: np.ndarray
    centroids: np.ndarray
    centroid_free: np.ndarray
    blocked: np.ndarray
    converged: bool


def euclidean_lloyd(space: GridSpace, sites, density=None, steps: int = 200, tol: float | None = None) -> EuclideanLloydResult:
    """Iterate the straight-line Lloyd step; a robot drives straight to its centroid and
    stops at the last free point of that segment if an obstacle is in the way.

    Examples
    --------
    >>> import numpy as np
    >>> free = np.ones((40, 40), bool)
    >>> res = euclidean_lloyd(GridSpace.plane(free, 0.025), [[0.1, 0.1], [0.2, 0.1]])
    >>> bool(res.converged and res.centroid_free.all() and not res.blocked.any())
    True
    """
    p = validate_sites(space, sites)
    h = float(np.min(space.spacing))
    tol = 0.1 * h if tol is None else tol
    traj, cents, cfree, blocked = [p.copy()], [], [], []
    converged = False
    for _ in range(steps):
        c = euclidean_lloyd_step(space, p, density)
        cents.append(c)
        cfree.append(space.is_free(c))
        new = p.copy()
        blk = np.zeros(p.shape[0], dtype=bool)
        for k in range(p.shape[0]):
            seg = c[k] - p[k]
            n = max(1, int(np.ceil(np.linalg.norm(seg) / (0.25 * h))))
            ts = np.linspace(0.0, 1.0, n + 1)[1:]
            pts = p[k] + ts[:, None] * seg
            ok = space.is_free(pts)
            if ok.all():
                new[k] = c[k]
            else:
                first_bad = int(np.argmin(ok))
                new[k] = pts[first_bad - 1] if first_bad > 0 else p[k]
                blk[k] = True
        blocked.append(blk)
        moved = np.max(np.linalg.norm(new - p, axis=1))
        if np.unique(new, axis=0).shape[0] < new.shape[0]:
            break
        p = new
        traj.append(p.copy())
        if moved < tol:
            converged = True
            break
    return EuclideanLloydResult(
        positions=p, trajectory=np.asarray(traj), centroids=np.asarray(cents).reshape(-1, p.shape[0], 2),
        centroid_free=np.asarray(cfree, dtype=bool).reshape(-1, p.shape[0]),
        blocked=np.asarray(blocked, dtype=bool).reshape(-1, p.shape[0]), converged=converged,
    )
