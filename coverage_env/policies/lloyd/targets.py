"""The fallback's targets: which cell a robot goes to when the law does not serve, and the way there.

:class:`FallbackTargets`, a part of :class:`~coverage_env.policies.GeodesicLloydPolicy`:

* :meth:`FallbackTargets._retarget` -- the choice, in order: the robot's own cell's frontier
  cells ranked by the tessellation's distance and checked for a way in (``goto:own``); the
  nearest frontier cell or view stand along the configuration space (``goto:frontier``,
  ``goto:view``); a view stand for a frontier no robot can reach (``goto:view``); the last
  resort (``goto:last_resort``).  Targets a teammate claimed are avoided unless only they
  are left; banned targets (:meth:`FallbackTargets._blacklist`) are skipped.
* :meth:`FallbackTargets._plan`, :meth:`FallbackTargets._reachable`,
  :meth:`FallbackTargets._descend` -- the target's distance field on the configuration space,
  whether it reaches the robot, and the carrot the robot follows on it.
* :meth:`FallbackTargets._travel_steps` -- how long a commitment lasts.
"""

from __future__ import annotations

import math

import numpy as np

from ...tasks import TeamGeometry
from ..navigation import carrot, frontier_cells
from .stands import nearest, stand_mask

__all__ = ["FallbackTargets"]

LN2 = math.log(2.0)


class FallbackTargets:
    """The fallback's target choice and path following (a mixin of
    :class:`~coverage_env.policies.GeodesicLloydPolicy`; see the module docstring)."""

    def _frontier(self) -> np.ndarray:
        """This step's unexplored cells next to explored free space (:func:`frontier_cells`),
        computed at the step's first retarget and shared by the team."""
        if self._frontier_cache is None:
            ent, occ = self._maps
            self._frontier_cache = frontier_cells(ent * LN2, occ, self.scenario.tau,
                                                  self.scenario.occupied_threshold)
        return self._frontier_cache

    def _near(self, p) -> np.ndarray:
        """Vertices of the robot's cell and its neighbours (3 x 3, clipped to the grid)."""
        ci, cj = self.cspace.cell(p)
        nx, ny = self.shape
        i = np.arange(max(ci - 1, 0), min(ci + 2, nx))
        j = np.arange(max(cj - 1, 0), min(cj + 2, ny))
        return (i[:, None] * ny + j[None, :]).ravel()

    def _reachable(self, rob, p, occ, geo: TeamGeometry) -> bool:
        """Whether the target's distance field reaches the robot's cell (or a neighbour);
        a field that stopped short of the robot (it moved away) is swept again first."""
        if rob.to_target is None:
            return False
        near = self._near(p)
        if np.isfinite(rob.to_target[near]).any():
            return True
        if rob.reach < np.inf:
            self._plan(rob, p, occ, geo)
            return rob.to_target is not None and bool(np.isfinite(rob.to_target[near]).any())
        return False

    def _blacklist(self, rob, geo: TeamGeometry, steps: int | None = None) -> None:
        """No target within ``blacklist_radius`` of the current one: for ``steps`` steps, or
        for good (``None``)."""
        c = self.cspace.base.coords
        near = np.linalg.norm(c - c[rob.watch], axis=1) < self.config.blacklist_radius
        until = np.iinfo(np.int64).max if steps is None else self.t + int(steps)
        if rob.blacklist is None:
            rob.blacklist = np.zeros(len(c), np.int64)
        rob.blacklist[near] = np.maximum(rob.blacklist[near], until)

    def _retarget(self, a, k, rob, geo: TeamGeometry, p, occ) -> bool:
        """Pick the nearest reachable frontier cell, not blacklisted, away from targets
        teammates claimed; plan the path there and set ``rob.kind``.  False when there is
        none.

        Its own cell's candidates come first, ranked by the team tessellation's distances
        (already computed this step); only when its cell has none does a sweep from the
        robot rank the rest (metres along the configuration space)."""
        nav = self._nav_space(occ, geo)
        allowed = np.ones(nav.blocked.shape, bool) if rob.blacklist is None else rob.blacklist <= self.t
        cand = self._frontier().ravel() & ~nav.blocked & allowed
        claimed = np.zeros(self.shape, bool)
        nx, ny = self.shape
        ci, cj = self._claim_disc
        for b, other in self._robots.items():
            if b != a and other.mode == "goto" and other.target >= 0:
                ti, tj = divmod(other.target, ny)   # a disc window round the claimed target
                i, j = ti + ci, tj + cj
                ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
                claimed[i[ok], j[ok]] = True
        claimed = claimed.ravel()
        if (cand & ~claimed).any():
            cand &= ~claimed
        own = cand & (geo.tess.owner == k)
        best, planned = self._own_candidate(rob, own, cand, geo, p, occ)
        kind = "own"
        watch = best
        stands_ranked = False
        if best < 0 and cand.any():  # the nearest candidate (the sweep stops there) or stand that sees one
            goal = cand
            stand, watch_of = self._view_points(nav, occ, allowed, geo.positions)
            if stand is not None:
                goal = cand | stand_mask(stand, claimed)
                stands_ranked = True
            best = watch = nearest(np.where(goal, self.cspace.distance_from(nav, p, toward=goal)[0], np.inf))
            kind = "frontier"
            if best >= 0 and not cand[best]:
                watch = int(watch_of[np.flatnonzero(stand == best)[0]])
                kind = "view"
        if best < 0 and not stands_ranked:  # none the robot can reach: a place it can reach that sees one
            stand, watch_of = self._view_points(nav, occ, allowed, geo.positions)
            if stand is not None:
                best, watch = self._nearest_stand(nav, p, stand, watch_of, claimed)
                kind = "view"
        if best < 0:  # nothing at all: any unexplored cell a reachable stand may see
            stand, watch_of = self._last_views(nav, occ, geo.positions)
            if stand is not None:
                ok = allowed[watch_of]
                if ok.any():
                    best, watch = self._nearest_stand(nav, p, stand[ok], watch_of[ok], claimed)
                    kind = "last_resort"
        if best < 0:
            return False
        rob.target, rob.watch, rob.kind = best, watch, kind
        if not planned:
            self._plan(rob, p, occ, geo)
        rob.until = max(rob.until, self.t + self._travel_steps(rob, p, k))
        return True

    def _own_candidate(self, rob, own, cand, geo: TeamGeometry, p, occ) -> tuple[int, bool]:
        """The best own-cell candidate by the tessellation's distance whose path reaches the
        robot, planned: ``(vertex, True)``, or ``(-1, False)``.  The tessellation's distances
        run through space the configuration space may close: where a candidate's field never
        reaches the robot, it and every candidate that field reached (the same part) are
        dropped from ``own`` and ``cand`` (in place) and the next is tried."""
        while own.any():
            best = nearest(np.where(own, geo.tess.distance, np.inf))
            if best < 0:
                break
            rob.target = rob.watch = best
            self._plan(rob, p, occ, geo)
            if self._reachable(rob, p, occ, geo):
                return best, True
            part = np.isfinite(rob.to_target) if rob.to_target is not None else np.zeros_like(own)
            part[best] = True
            own &= ~part
            cand &= ~part
        return -1, False

    def _travel_steps(self, rob, p, k) -> int:
        """Steps to drive the planned path to the target (``travel_slack`` times its length
        at top speed) plus ``view_steps``: a commitment shorter than the way there makes the
        robot turn back to the law half way and come again (a swing of hundreds of steps)."""
        if rob.to_target is None:
            return 0
        d = rob.to_target[self._near(p)]
        d = float(d[np.isfinite(d)].min()) if np.isfinite(d).any() else 0.0
        c = self.config
        return int(math.ceil(c.travel_slack * d / (self.max_linear[k] * self.dt))) + c.view_steps

    def _nav_space(self, occ, geo: TeamGeometry):
        """The configuration space of this step (cells farther than the robot's radius plus
        ``margin`` from every seen wall cell's square; the discs round the robots open)."""
        return self.cspace.space(occ, geo.positions, self.scenario.occupied_threshold, key=self.t)

    def _plan(self, rob, p, occ, geo: TeamGeometry) -> None:
        """The target's distance field, swept until the robot and ``field_slack`` beyond."""
        nav = self._nav_space(occ, geo)
        rob.to_target, rob.reach = None, np.inf
        if not nav.blocked[rob.target]:
            rob.to_target, rob.reach = self.cspace.distance_from(
                nav, self.cspace.base.coords[rob.target], toward=self._near(p), slack=self.config.field_slack)
        rob.field_age = 0

    def _descend(self, rob, p, k) -> np.ndarray:
        """Velocity towards a carrot on the path to the target (:func:`carrot`)."""
        if rob.to_target is None:
            return np.zeros(2)
        return carrot(rob.to_target, p, self.cspace, self.cspace.base.coords[rob.target], self.max_linear[k])
