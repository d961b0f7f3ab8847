"""What the baselines share: the frames, a configuration-space planner, and the drive.

Everything here works from the observations (the ``global`` layout's ``maps``, ``pose``,
``positions``) and the env's static description (grid geometry, robot limits, the
scenario); nothing reads the simulator or ``env.truth_free``.

* :meth:`TeamPolicy.nav_space`: the configuration space -- cells the team believes to be
  walls, dilated by the robot's radius plus a margin (the discs round the robots left open,
  they stand there) -- as a unit-weight view of one full-grid :class:`GridSpace`, so a
  distance field is one compiled sweep (about 1-3 ms on the office map).
* :meth:`TeamPolicy.carrot`: follow a distance field: head for the cell within
  ``lookahead`` closest to the target (the reference policy's ``_descend``, reimplemented
  here so the baselines do not depend on its private helpers).
* :meth:`TeamPolicy.drive`: the reference policy's safety and drive --
  :class:`~coverage_env.policies.control.WallGuard` on the observed occupancy, then
  :func:`~coverage_env.policies.control.unicycle_command` -- so every baseline gets the same
  low-level controller and differs only in where it wants to go.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from coverage_env.geometry import GridSpace, geodesic_voronoi
from coverage_env.policies.control import WallGuard, unicycle_command
from coverage_env.tasks import TeamPlanner

LN2 = math.log(2.0)


class TeamPolicy:
    """Base of the baselines: ``policy = Cls(env)``, ``policy.reset()`` after ``env.reset``,
    ``actions = policy(observations)`` (actions for the team, never for ``external`` robots).

    Parameters
    ----------
    env : CoverageParallelEnv
        Read for its static description only.
    margin : float
        Extra clearance (m) added to the robot radius in the configuration space.
    lookahead : float
        Radius (m) of the disc in which :meth:`carrot` looks for the next cell.
    """

    #: registry name (set by each subclass)
    name = "base"

    def __init__(self, env, *, margin: float = 0.05, lookahead: float = 0.35) -> None:
        s = env.scenario
        if s.obs_layout != "global":
            raise ValueError(f"{type(self).__name__} reads whole-grid maps: use obs_layout='global'")
        self.scenario = s
        self.agents = list(env.possible_agents)
        self.index = {a: i for i, a in enumerate(self.agents)}
        self.team = [a for i, a in enumerate(self.agents) if i not in s.external]
        self.exploration = s.task == "exploration"
        g = env.grid
        self.shape = tuple(int(v) for v in g.shape)
        self.h = float(g.resolution)
        self.origin = tuple(g.origin)
        # frames only (chart <-> world); its own tessellation is never used
        self.frames = TeamPlanner(self.shape, self.h, self.origin, task="coverage",
                                  free=np.ones(self.shape, bool))
        self.base = GridSpace.plane(np.ones(self.shape, bool), self.h)
        nx, ny = self.shape
        ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        self.centres = np.column_stack([(ci.ravel() + 0.5) * self.h, (cj.ravel() + 0.5) * self.h])
        self.max_linear = np.asarray(env.max_linear, float)
        self.max_angular = np.asarray(env.max_angular, float)
        self.body_radius = float(env.body_radius)
        self.guard = WallGuard(self.shape, self.h, self.body_radius)
        self.margin = float(margin)
        self.wall_threshold = s.occupied_threshold if self.exploration else 0.5
        r = max(1, int(round(lookahead / self.h)))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        inside = di ** 2 + dj ** 2 <= r * r
        self._disc = (di[inside], dj[inside])
        self._nav_key = None
        self._nav = None
        self.t = 0

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> None:
        """Forget the episode (call after ``env.reset``); ``seed`` is used by randomised
        policies only."""
        self.t = 0
        self._nav_key = None
        self._nav = None

    def __call__(self, observations: dict) -> dict:
        if not observations:
            return {}
        any_obs = next(iter(observations.values()))
        maps = np.asarray(any_obs["maps"])
        ent, occ = maps[..., 0], maps[..., 1]
        chart = self.frames.to_chart(np.asarray(any_obs["positions"], float))
        chart = np.clip(chart, 1e-6, np.array(self.shape) * self.h - 1e-6)
        self.t += 1
        return self.act(observations, ent, occ, chart)

    def act(self, observations, ent, occ, chart) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    # ------------------------------------------------------------------ helpers
    def cell(self, p) -> tuple[int, int]:
        i = min(max(int(p[0] // self.h), 0), self.shape[0] - 1)
        j = min(max(int(p[1] // self.h), 0), self.shape[1] - 1)
        return i, j

    def vertex(self, p) -> int:
        i, j = self.cell(p)
        return i * self.shape[1] + j

    def walls(self, occ) -> np.ndarray:
        """Cells believed occupied (bool grid)."""
        return occ > self.wall_threshold

    def nav_space(self, occ, chart):
        """The configuration space for this step's maps (cached per step)."""
        if self._nav_key == self.t and self._nav is not None:
            return self._nav
        wall = self.walls(occ)
        blocked = ndimage.distance_transform_edt(~wall) * self.h < self.body_radius + self.margin
        nx, ny = self.shape
        r = int(np.ceil((self.body_radius + self.margin) / self.h))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        disc = di ** 2 + dj ** 2 <= r * r
        for p in chart:
            i, j = self.cell(p)
            ii, jj = i + di[disc], j + dj[disc]
            ok = (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < ny)
            ii, jj = ii[ok], jj[ok]
            blocked[ii, jj] &= wall[ii, jj]
        self._nav = self.base.reweighted(None, blocked)
        self._nav_key = self.t
        return self._nav

    def distance_from(self, space, point) -> np.ndarray:
        """Distance (m) along ``space`` from the chart ``point`` to every vertex (inf where
        unreachable); one sweep."""
        point = np.asarray(point, float)
        v = self.vertex(point)
        if getattr(space, "blocked", None) is not None and space.blocked[v]:
            return np.full(space.n_vertices, np.inf)
        return geodesic_voronoi(space, point[None], direction="first_edge").distance

    def carrot(self, field: np.ndarray, p, k: int, target_xy) -> np.ndarray:
        """Chart velocity (top speed) towards the cell within ``lookahead`` nearest the target
        along ``field`` (distance to the target per vertex); the target itself when no
        neighbour is nearer; zero when nothing nearby is reachable."""
        nx, ny = self.shape
        ci, cj = self.cell(p)
        i, j = ci + self._disc[0], cj + self._disc[1]
        ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        i, j = i[ok], j[ok]
        vals = field[i * ny + j]
        m = int(np.argmin(vals))
        if not np.isfinite(vals[m]):
            return np.zeros(2)
        own = field[ci * ny + cj]
        goal = np.asarray(target_xy, float) if vals[m] >= own else (np.array([i[m], j[m]], float) + 0.5) * self.h
        step = goal - p
        n = float(np.linalg.norm(step))
        if n < 1e-9:
            return np.zeros(2)
        return step / n * self.max_linear[k]

    def drive(self, k: int, v_chart, p, pose, occ) -> np.ndarray:
        """Wall guard + turn-then-drive: the normalised action for robot ``k``."""
        v = self.guard.apply(np.asarray(v_chart, float), p, occ)
        vw = self.frames.to_world(v, vector=True)
        lin, ang = unicycle_command(vw, float(pose[2]), self.max_linear[k], self.max_angular[k])
        return np.array([lin / self.max_linear[k], ang / self.max_angular[k]], np.float32)

    def density(self, ent, occ) -> np.ndarray:
        """Per-cell density the coverage functional uses, flattened row-major: ``1`` on the
        known free cells (coverage tasks); eq. 10's ``phi`` on cells not believed occupied
        (exploration tasks: the entropy, ``eps_phi`` where explored)."""
        free = ~self.walls(occ)
        if not self.exploration:
            return free.ravel().astype(float)
        s = self.scenario
        e = ent.astype(np.float64) * LN2
        phi = np.where(e < s.tau, s.eps_phi, e)
        return np.where(free, phi, 0.0).ravel()
