"""Straight-line Lloyd (Cortes, Martinez, Karatas, Bullo 2004): the method the paper generalises.

What it is
    Each robot owns the cells nearest to it in *straight-line* distance (the Euclidean
    Voronoi cell, walls ignored) and its velocity is ``gain * (C_k - p_k)``, ``C_k`` the
    cell's centroid under the density (Cortes et al., "Coverage control for mobile sensing
    networks", IEEE T-RA 20(2), 2004), capped at the robot's top speed.

What it sees
    The observations only: ``positions`` (all robots) and the ``maps`` channels -- the
    occupancy (coverage tasks: the known map; exploration: the team's belief), and on
    exploration tasks the entropy, which gives the density of the paper's eq. 10 (``phi =
    e``, ``eps_phi`` where explored; cells believed occupied carry no mass).  It uses no
    geodesic distance and no path planning: walls only enter through the density's support.
    In the ``egocentric`` and ``flat`` layouts, whose observations lack the whole-grid
    maps, the same values come from ``env.state()`` (:class:`coverage_env.policies.TeamPolicy`:
    a centralised, privileged read; the same actions as in the ``global`` layout).

Around walls: honestly stuck
    It does **not** drive round walls.  The centroid of a straight-line cell in a
    non-convex room can lie behind or inside a wall; the robot heads straight for it, the
    wall guard (:class:`~coverage_env.policies.control.WallGuard`, the reference policy's
    safety layer, on the observed occupancy) removes the velocity component into the wall so
    it slides along the wall instead of ramming it, and where the sliding component vanishes
    the robot stops against the wall.  No fallback: that is the behaviour the geodesic law
    is designed to fix, and what the benchmark should show.
"""

from __future__ import annotations

import numpy as np

from ._common import TeamPolicy

__all__ = ["EuclideanLloydPolicy"]


class EuclideanLloydPolicy(TeamPolicy):
    """Cortes et al. (2004) straight-line Lloyd; see the module docstring.

    Parameters
    ----------
    env : CoverageParallelEnv
    gain : float
        Velocity per metre to the centroid (1/s).
    """

    name = "euclidean_lloyd"

    def __init__(self, env, *, gain: float = 1.0, **kw) -> None:
        super().__init__(env, **kw)
        self.gain = float(gain)
        self.last_centroids: np.ndarray | None = None

    def centroids(self, ent, occ, chart) -> tuple[np.ndarray, np.ndarray]:
        """Straight-line Voronoi owner per cell (row-major) and the cells' centroids (chart)."""
        phi = self.density(ent, occ)
        d2 = ((self.centres[:, None, :] - chart[None, :, :]) ** 2).sum(axis=2)
        owner = np.argmin(d2, axis=1)       # ties: lowest index
        n = chart.shape[0]
        mass = np.bincount(owner, weights=phi, minlength=n)
        cx = np.bincount(owner, weights=phi * self.centres[:, 0], minlength=n)
        cy = np.bincount(owner, weights=phi * self.centres[:, 1], minlength=n)
        c = chart.copy()
        ok = mass > 0
        c[ok, 0] = cx[ok] / mass[ok]
        c[ok, 1] = cy[ok] / mass[ok]
        return owner, c

    def act(self, observations, ent, occ, chart) -> dict:
        _, c = self.centroids(ent, occ, chart)
        self.last_centroids = c
        out = {}
        for a, k, p in self.members(observations, chart):
            v = self.gain * (c[k] - p)
            speed = float(np.linalg.norm(v))
            if speed > self.max_linear[k]:
                v *= self.max_linear[k] / speed
            out[a] = self.drive(k, v, p, self.poses[k], occ, chart)
        return out
