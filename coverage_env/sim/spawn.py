"""Spawn poses with clearance from walls and from each other (via a distance transform).

Robots spawned touching a wall or overlapping each other are ejected by the contact solver:
a bounded blow-up that raises no MuJoCo warning. :func:`spawn_poses` only picks cells whose
distance to the nearest obstacle (Euclidean distance transform of the free mask) is at least
``body_radius + clearance``, at least ``2 body_radius + separation`` apart.

Example
-------
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import spawn_poses
>>> poses = spawn_poses(load_map("office"), 4, rng=0)
>>> poses.shape
(4, 3)
"""

from __future__ import annotations

import numpy as np

from ..maps import OccupancyMap

__all__ = ["spawn_poses"]


def spawn_poses(occ: OccupancyMap, n: int, *, rng: int | np.random.Generator | None = None,
                body_radius: float = 0.17, clearance: float = 0.15, separation: float = 0.3,
                region: np.ndarray | None = None) -> np.ndarray:
    """Draw ``n`` random world poses ``(x, y, yaw)`` in free space, well clear of obstacles.

    Parameters
    ----------
    occ : OccupancyMap
        Use the map the physics sees (``Scene.wall_map``), so that spawn points are reachable.
    n : int
        Number of robots.
    rng : int or numpy.random.Generator, optional
    body_radius : float
        Robot radius, metres.
    clearance : float
        Extra gap to the nearest obstacle, metres.
    separation : float
        Extra gap between robots (centre distance >= ``2 body_radius + separation``).
    region : numpy.ndarray of bool, optional
        Restrict spawning to these cells (same shape as ``occ.free``), e.g. one room.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        World poses; yaw uniform in ``[-pi, pi)``.

    Raises
    ------
    ValueError
        When fewer than ``n`` such poses exist.

    Examples
    --------
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim import spawn_poses
    >>> m = load_map("lshape")
    >>> p = spawn_poses(m, 3, rng=1)
    >>> bool(m.is_free_world(p[:, :2]).all())
    True
    """
    rng = np.random.default_rng(rng)
    dist = occ.distance_to_obstacle()
    ok = dist >= body_radius + clearance
    if region is not None:
        ok &= np.asarray(region, bool)
    cells = np.argwhere(ok)
    if len(cells) < n:
        raise ValueError(f"map {occ.name!r}: only {len(cells)} cells have {body_radius + clearance:.2f} m "
                         f"clearance; cannot spawn {n} robots")
    order = rng.permutation(len(cells))
    min_d = 2 * body_radius + separation
    chosen: list[np.ndarray] = []
    for k in order:
        p = occ.cell_to_world(cells[k])
        if all(np.hypot(*(p - q)) >= min_d for q in chosen):
            chosen.append(p)
            if len(chosen) == n:
                break
    if len(chosen) < n:
        raise ValueError(f"map {occ.name!r}: could place only {len(chosen)} of {n} robots "
                         f"{min_d:.2f} m apart")
    yaw = rng.uniform(-np.pi, np.pi, size=n)
    return np.column_stack([np.array(chosen), yaw])
