"""Random walk with wall avoidance: the floor of the benchmark.

What it is
    Each robot drives straight ahead at ``speed`` times its top speed along a random
    heading for a random time (``duration`` seconds, uniform), then draws a new heading; a
    robot whose way is blocked (a wall it has seen within ``clearance`` ahead, or the wall
    guard cancelling most of its velocity) draws a new heading at once among the directions
    that are clear in the observed map.  The classic "bump and turn" floor used for coverage
    robots; no coordination, no map of what is left to see.

What it sees
    Its own ``pose`` and the occupancy channel of ``maps`` (known map on coverage tasks, the
    team's belief on exploration tasks); nothing else.
    In the ``egocentric`` and ``flat`` layouts, whose observations lack the whole-grid
    maps, the same values come from ``env.state()`` (:class:`coverage_env.policies.TeamPolicy`:
    a centralised, privileged read; the same actions as in the ``global`` layout).

Determinism
    All randomness comes from one ``numpy.random.Generator`` made in :meth:`reset` from
    ``reset(seed)`` or, without one, from the ``seed`` given at construction, so an
    episode is reproducible bit for bit for a seed.
"""

from __future__ import annotations

import math

import numpy as np

from ._common import TeamPolicy

__all__ = ["RandomWalkPolicy"]


class RandomWalkPolicy(TeamPolicy):
    """Random headings, straight runs, a new heading when blocked; see the module docstring.

    Parameters
    ----------
    env : CoverageParallelEnv
    seed : int
        Seed used by :meth:`reset` when it is given none.
    speed : float
        Fraction of the top speed.
    duration : (float, float)
        Range of a run's length (s).
    clearance : float
        Free distance (m, from the robot's edge) needed ahead to keep going.
    """

    name = "random"

    def __init__(self, env, *, seed: int = 0, speed: float = 0.8, duration=(2.0, 6.0),
                 clearance: float = 0.35, n_headings: int = 24, **kw) -> None:
        super().__init__(env, **kw)
        self.seed = int(seed)
        self.speed = float(speed)
        self.duration = (float(duration[0]), float(duration[1]))
        self.clearance = float(clearance)
        self.n_headings = int(n_headings)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset()
        self.rng = np.random.default_rng(self.seed if seed is None else seed)
        self.heading = {a: None for a in self.agents}
        self.until = {a: 0 for a in self.agents}

    def _clear(self, occ, p, theta: float) -> bool:
        """Whether the ray from ``p`` along chart angle ``theta`` is free of observed walls
        for body radius + clearance (sampled every half cell, a body-wide corridor)."""
        d = np.array([math.cos(theta), math.sin(theta)])
        side = np.array([-d[1], d[0]])
        reach = self.body_radius + self.clearance
        ts = np.arange(self.h, reach + 1e-9, 0.5 * self.h)
        for off in (-0.7 * self.body_radius, 0.0, 0.7 * self.body_radius):
            pts = p + ts[:, None] * d + off * side
            ij = np.floor(pts / self.h).astype(int)
            inside = (ij[:, 0] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.shape[1])
            if not inside.all():
                return False
            if np.any(occ[ij[:, 0], ij[:, 1]] > self.guard.threshold):
                return False
        return True

    def _new_heading(self, a, occ, p) -> None:
        cand = self.rng.permutation(self.n_headings) * (2 * math.pi / self.n_headings)
        cand = cand + self.rng.uniform(0, 2 * math.pi / self.n_headings)
        choice = None
        for th in cand:
            if self._clear(occ, p, float(th)):
                choice = float(th)
                break
        self.heading[a] = float(cand[0]) if choice is None else choice
        self.until[a] = self.t + int(round(10 * self.rng.uniform(*self.duration)))

    def act(self, observations, ent, occ, chart) -> dict:
        out = {}
        for a, k, p in self.members(observations, chart):
            if self.heading[a] is None or self.t >= self.until[a] or not self._clear(occ, p, self.heading[a]):
                self._new_heading(a, occ, p)
            th = self.heading[a]
            v = self.speed * self.max_linear[k] * np.array([math.cos(th), math.sin(th)])
            guarded = self.guard.apply(v, p, occ)
            if np.linalg.norm(guarded) < 0.3 * np.linalg.norm(v):
                self._new_heading(a, occ, p)
                th = self.heading[a]
                v = self.speed * self.max_linear[k] * np.array([math.cos(th), math.sin(th)])
            out[a] = self.drive(k, v, p, self.poses[k], occ, chart)
        return out
