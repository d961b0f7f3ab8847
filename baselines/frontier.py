"""Frontier exploration in the style of ROS ``explore_lite`` (Horner 2016; after Yamauchi 1997).

What it is
    A frontier cell is an unexplored cell (entropy above ``tau``) next to a cell the team
    has explored as free, and not believed occupied; frontier cells are grouped into
    8-connected frontiers, and frontiers smaller than ``min_frontier_size`` (m) are dropped
    unless nothing else is left.  Each robot, in index order, scores every frontier as
    ``potential_scale * distance - gain_scale * size`` (explore_lite's cost without the
    orientation term, defaults 3 and 1; distance along the configuration space from the
    robot to the frontier's nearest cell, size in metres), plus ``claim_penalty`` (m) for a
    frontier a teammate already heads for (its target within ``claim_radius``, or in the
    same frontier) -- the multi-robot coordination asked for; it drives along the
    configuration space to the chosen frontier's nearest cell.  It re-plans when that
    target has been seen, every ``replan_every`` steps (explore_lite's planner frequency),
    and blacklists a target (a disc of ``blacklist_radius``) on which it made no progress
    for ``progress_steps`` (explore_lite's progress timeout).

What it sees
    The observations only: ``positions`` and ``maps`` (entropy and occupancy belief).
    In the ``egocentric`` and ``flat`` layouts, whose observations lack the whole-grid
    maps, the same values come from ``env.state()`` (:class:`coverage_env.policies.TeamPolicy`:
    a centralised, privileged read; the same actions as in the ``global`` layout).

Coverage tasks
    A known map has no frontier (entropy 0 everywhere): the robots hold still.  It is an
    exploration baseline; on coverage scenarios it is reported for completeness only.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from coverage_env.policies.navigation import frontier_cells

from ._common import LN2, TeamPolicy

__all__ = ["FrontierPolicy"]

_EIGHT = np.ones((3, 3), bool)


class FrontierPolicy(TeamPolicy):
    """explore_lite-style nearest-frontier exploration with claims; see the module docstring."""

    name = "frontier"

    def __init__(self, env, *, potential_scale: float = 3.0, gain_scale: float = 1.0,
                 min_frontier_size: float = 0.5, claim_penalty: float = 5.0, claim_radius: float = 1.5,
                 replan_every: int = 30, progress_steps: int = 50, progress_distance: float = 0.1,
                 blacklist_radius: float = 0.5, **kw) -> None:
        super().__init__(env, **kw)
        self.potential_scale, self.gain_scale = float(potential_scale), float(gain_scale)
        self.min_frontier_size = float(min_frontier_size)
        self.claim_penalty, self.claim_radius = float(claim_penalty), float(claim_radius)
        self.replan_every = int(replan_every)
        self.progress_steps, self.progress_distance = int(progress_steps), float(progress_distance)
        self.blacklist_radius = float(blacklist_radius)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset()
        self.target = {a: None for a in self.agents}       # chart xy
        self.field = {a: None for a in self.agents}        # distance to the target per vertex
        self.planned_at = {a: -10 ** 9 for a in self.agents}
        self.best = {a: np.inf for a in self.agents}       # best distance-to-target reached
        self.progress_at = {a: 0 for a in self.agents}
        self.blacklist = np.zeros(self.shape, bool)

    def frontier(self, ent, occ) -> np.ndarray:
        return frontier_cells(ent.astype(np.float64) * LN2, occ, self.scenario.tau,
                              self.scenario.occupied_threshold)

    def act(self, observations, ent, occ, chart) -> dict:
        out = {}
        if not self.exploration:
            return {a: np.zeros(2, np.float32) for a in self.team if a in observations}
        frontier = None
        for a, k, p in self.members(observations, chart):
            tgt = self.target[a]
            need = tgt is None or self.t - self.planned_at[a] >= self.replan_every
            if tgt is not None and not need:
                ti, tj = self.cell(tgt)
                if ent[ti, tj] * LN2 < self.scenario.tau:   # seen: next frontier
                    need = True
                elif self.field[a] is not None:
                    d = float(self.field[a][self.vertex(p)])
                    if d < self.best[a] - self.progress_distance:
                        self.best[a], self.progress_at[a] = d, self.t
                    elif self.t - self.progress_at[a] >= self.progress_steps:
                        self._blacklist(tgt)
                        need = True
            if need:
                if frontier is None:
                    frontier = self.frontier(ent, occ)
                self._plan(a, k, p, occ, chart, frontier)
            if self.target[a] is None or self.field[a] is None:
                v = np.zeros(2)
            else:
                v = self.carrot(self.field[a], p, k, self.target[a])
            out[a] = self.drive(k, v, p, self.poses[k], occ, chart)
        return out

    def _blacklist(self, xy) -> None:
        d2 = ((self.centres - np.asarray(xy)) ** 2).sum(axis=1)
        self.blacklist |= (d2 < self.blacklist_radius ** 2).reshape(self.shape)

    def _plan(self, a, k, p, occ, chart, frontier) -> None:
        nav = self.nav_space(occ, chart)
        cand = frontier & ~nav.blocked.reshape(self.shape) & ~self.blacklist
        self.planned_at[a] = self.t
        if not cand.any():
            self.target[a], self.field[a] = None, None
            return
        labels, n = ndimage.label(cand, structure=_EIGHT)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:] * self.h   # metres of frontier
        big = sizes >= self.min_frontier_size
        if not big.any():
            big[:] = True
        dist = self.distance_from(nav, p).reshape(self.shape)
        lab = labels.ravel()
        dflat = np.where(lab > 0, dist.ravel(), np.inf)
        # nearest cell of each frontier
        order = np.lexsort((dflat, lab))
        first = np.searchsorted(lab[order], np.arange(1, n + 1))
        nearest = order[first]
        dmin = dflat[nearest]
        score = self.potential_scale * dmin - self.gain_scale * sizes
        score[~big] = np.inf
        score[~np.isfinite(dmin)] = np.inf
        for b in self.team:
            other = self.target[b]
            if b == a or other is None:
                continue
            oi, oj = self.cell(other)
            claimed = labels[oi, oj]
            if claimed > 0:
                score[claimed - 1] += self.claim_penalty
            near = np.linalg.norm(self.centres[nearest] - np.asarray(other), axis=1) < self.claim_radius
            score[near] += self.claim_penalty
        best = int(np.argmin(score))
        if not np.isfinite(score[best]):
            self.target[a], self.field[a] = None, None
            return
        cellv = int(nearest[best])
        tgt = self.centres[cellv].copy()
        if self.target[a] is None or np.linalg.norm(tgt - self.target[a]) > 1e-9:
            self.best[a], self.progress_at[a] = np.inf, self.t
        self.target[a] = tgt
        self.field[a] = self.distance_from(nav, tgt)
