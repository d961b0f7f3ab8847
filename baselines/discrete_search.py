"""Discrete partition search (Durham, Carli, Frasca, Bullo 2012): the expensive alternative.

What it is
    Durham et al. ("Discrete partitioning and coverage control for gossiping robots",
    IEEE T-RO 28(2), 2012) cover a graph: robot ``k`` owns a set of vertices ``P_k`` and
    moves to the *generalised centroid* of its set, the vertex ``c`` of ``P_k`` that
    minimises the set's cost ``sum_{q in P_k} d_{P_k}(c, q)^p phi(q) dA``, with ``d_{P_k}``
    the shortest-path distance inside the subgraph ``P_k`` induces; the minimiser is found
    by searching the set's vertices, one shortest-path sweep per candidate.  That search is
    what the paper's continuous law (one sweep for the whole team per step) avoids.

    Here the partition is the geodesic (power) Voronoi tessellation of the robots' current
    positions on the team's graph -- the one the env's reward uses (eq. 1 on coverage tasks,
    eq. 10's density and metric on exploration tasks), so ``p = 2`` (the default) makes the
    searched cost exactly the robot's term ``H_k`` of the benchmark's ``H``; ``power=1`` is
    Durham et al.'s own (linear) cost.  (Their gossip protocol, which builds the partition
    pairwise without a central planner, is not modelled: the partition is computed
    centrally, the converged state of their algorithm is a Voronoi-like partition.)

Candidates (subsampled, and said so)
    Searching every vertex of a cell is ``|P_k|`` sweeps (about 20,000 on the office map
    per robot, minutes per step).  The search here evaluates the cell's vertices on a
    lattice of stride ``s`` chosen so that at most ``max_candidates`` are evaluated (plus
    the robot's own vertex and the previous winner, so the search never gets worse between
    searches); the lattice's offset rotates from one search to the next, so over ``s^2``
    searches every vertex of a steady cell is tried.  Only vertices of the configuration
    space (walls dilated by the robot's radius) are candidates: the robot must fit there.
    The search runs every ``search_every`` steps; in between the robot drives to the last
    winner along the configuration space.  ``last_cost`` records the measured time of the
    searches and the number of sweeps (the README reports them per step).

What it sees
    The observations only: ``positions`` and ``maps`` (the known map on coverage tasks,
    entropy and occupancy belief on exploration tasks), plus the scenario's eq. 10
    parameters and, on coverage tasks, the known map the env describes (``env.grid.free``,
    as the reference policy).
    In the ``egocentric`` and ``flat`` layouts, whose observations lack the whole-grid
    maps, the same values come from ``env.state()`` (:class:`coverage_env.policies.TeamPolicy`:
    a centralised, privileged read; the same actions as in the ``global`` layout).
"""

from __future__ import annotations

import math
import time

import numpy as np

from coverage_env.tasks import TeamPlanner

from ._common import TeamPolicy

__all__ = ["DiscreteSearchPolicy"]


class DiscreteSearchPolicy(TeamPolicy):
    """Move to the vertex of one's cell that minimises the cell's cost; see the module
    docstring.

    Parameters
    ----------
    env : CoverageParallelEnv
    max_candidates : int
        Vertices evaluated per robot per search (plus the own vertex and the previous winner).
    search_every : int
        Steps between searches.
    power : float
        Exponent ``p`` of the distance in the cost (2: the benchmark's ``H``; 1: Durham et al.).
    """

    name = "discrete_search"

    def __init__(self, env, *, max_candidates: int = 24, search_every: int = 5, power: float = 2.0,
                 **kw) -> None:
        super().__init__(env, **kw)
        s = env.scenario
        g = env.grid
        self.max_candidates = int(max_candidates)
        self.search_every = int(search_every)
        self.power = float(power)
        self._env = env  # its static description: a procedural scenario's reset brings a new map
        self.planner = None
        self.reset()

    def _plan_map(self) -> None:
        """The planner of the env's current map (rebuilt when a reset brought new known cells)."""
        if self.planner is None or not self.planner.serves(self.scenario, self._env.grid):
            self.planner = TeamPlanner.for_scenario(self.scenario, self._env.grid)

    def reset(self, seed: int | None = None) -> None:
        super().reset()
        self._plan_map()
        self.target = {a: None for a in self.agents}
        self.field = {a: None for a in self.agents}
        self.searches = 0
        self.sweeps = 0
        self.search_seconds = 0.0
        self.last_cost = {"sweeps": 0, "seconds": 0.0}

    # ------------------------------------------------------------------ the cell's cost
    def _cell_view(self, geo, k, zeta):
        """Owner grid, the cell's subgraph (a view of the full grid), phi * dA per grid cell."""
        cells = geo.space.cells
        owner = np.full(self.shape, -1, np.int32)
        owner[cells[:, 0], cells[:, 1]] = geo.tess.owner
        w = np.zeros(self.shape)
        w[cells[:, 0], cells[:, 1]] = geo.phi * geo.space.volume
        view = self.base.reweighted(zeta, owner != k)
        return owner == k, view, w.ravel()

    def cell_cost(self, view, mine_flat, w, c) -> float:
        """``sum_q d_P(c, q)^p phi dA`` over the cell; unreachable mass counts at the
        largest distance reached (a cell split by the belief's walls)."""
        d = self.distance_from(view, c)[mine_flat]
        ww = w[mine_flat]
        fin = np.isfinite(d)
        dmax = float(d[fin].max()) if fin.any() else 0.0
        d = np.where(fin, d, dmax)
        return float(np.sum(d ** self.power * ww))

    def _search(self, a, k, geo, zeta, nav) -> None:
        t0 = time.perf_counter()
        mine, view, w = self._cell_view(geo, k, zeta)
        ok = mine & ~nav.blocked.reshape(self.shape)
        ii, jj = np.nonzero(ok)
        p = geo.positions[k]
        cand = []
        if len(ii):
            s = max(1, int(math.ceil(math.sqrt(len(ii) / self.max_candidates))))
            off = self.searches % (s * s)
            oi, oj = off // s, off % s
            sel = ((ii % s) == oi) & ((jj % s) == oj)
            if not sel.any():
                sel = ((ii % s) == 0) & ((jj % s) == 0)
            for i, j in zip(ii[sel][: 4 * self.max_candidates], jj[sel][: 4 * self.max_candidates]):
                cand.append(((i + 0.5) * self.h, (j + 0.5) * self.h))
        cand.append(tuple(p))
        if (self.target[a] is not None and ok[self.cell(self.target[a])]):
            cand.append(tuple(self.target[a]))
        mine_flat = mine.ravel()
        best, best_c = np.inf, None
        for c in cand:
            cost = self.cell_cost(view, mine_flat, w, c)
            if cost < best:
                best, best_c = cost, np.asarray(c, float)
        self.sweeps += len(cand)
        self.target[a] = best_c
        self.field[a] = self.distance_from(nav, best_c) if nav is not None else None
        self.sweeps += 1
        dt = time.perf_counter() - t0
        self.search_seconds += dt
        self.last_cost = {"sweeps": len(cand) + 1, "seconds": dt}

    # ------------------------------------------------------------------ the step
    def act(self, observations, ent, occ, chart) -> dict:
        positions = self.poses[:, :2]
        if self.exploration:
            geo = self.planner(positions, ent, occ)
            zeta = geo.space.zeta                  # eq. 10's weight, as the view holds it
        else:
            geo = self.planner(positions)
            zeta = None
        search = (self.t - 1) % self.search_every == 0
        nav = self.nav_space(occ, chart)
        out = {}
        for a, k, p in self.members(observations, chart):
            if search or self.target[a] is None:
                self._search(a, k, geo, zeta, nav)
            v = np.zeros(2)
            if self.field[a] is not None:
                if np.linalg.norm(self.target[a] - p) > 0.5 * self.h:
                    v = self.carrot(self.field[a], p, k, self.target[a])
            out[a] = self.drive(k, v, p, self.poses[k], occ, chart)
        if search:
            self.searches += 1
        return out
