"""What the baselines share: the frames, a configuration-space planner, and the drive.

Everything here works from the observations (the ``global`` layout's ``maps``, ``pose``,
``positions``) and the env's static description (grid geometry, robot limits, the
scenario); nothing reads the simulator or ``env.truth_free``.

* :meth:`TeamPolicy.nav_space`, :meth:`TeamPolicy.distance_from`, :meth:`TeamPolicy.carrot`:
  the configuration space and carrot following of
  :mod:`coverage_env.policies.navigation`, the same code the reference policy drives with.
* :meth:`TeamPolicy.drive`: the reference policy's safety and drive --
  :class:`~coverage_env.policies.control.WallGuard` on the observed occupancy and the
  teammates' positions, then :func:`~coverage_env.policies.control.drive_action`
  (turn-then-drive, no forward drive into a teammate in front) -- so every baseline gets the
  same low-level controller and differs only in where it wants to go.
"""

from __future__ import annotations

import math

import numpy as np

from coverage_env.exploration import exploration_fields
from coverage_env.policies.control import TeammateStop, WallGuard, drive_action
from coverage_env.policies.navigation import ConfigurationSpace, carrot
from coverage_env.tasks import GridFrame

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
        self.frames = GridFrame(self.origin)  # chart <-> world
        self.cspace = ConfigurationSpace(self.shape, self.h, float(env.body_radius), margin=margin,
                                         lookahead=lookahead)
        self.base = self.cspace.base
        self.centres = self.base.coords
        self.max_linear = np.asarray(env.max_linear, float)
        self.max_angular = np.asarray(env.max_angular, float)
        self.body_radius = float(env.body_radius)
        self.guard = WallGuard(self.shape, self.h, self.body_radius)
        self.stop = TeammateStop(len(env.possible_agents), self.body_radius)
        self.wall_threshold = s.occupied_threshold if self.exploration else 0.5
        self.t = 0

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> None:
        """Forget the episode (call after ``env.reset``); ``seed`` is used by randomised
        policies only."""
        self.t = 0
        self.stop.reset()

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
        return self.cspace.cell(p)

    def vertex(self, p) -> int:
        return self.cspace.vertex(p)

    def walls(self, occ) -> np.ndarray:
        """Cells believed occupied (bool grid)."""
        return occ > self.wall_threshold

    def nav_space(self, occ, chart):
        """The configuration space for this step's maps (cached per step)."""
        return self.cspace.space(occ, chart, self.wall_threshold, key=self.t)

    def distance_from(self, space, point) -> np.ndarray:
        """Distance (m) along ``space`` from the chart ``point`` to every vertex; one sweep."""
        return self.cspace.distance_from(space, point)

    def carrot(self, field: np.ndarray, p, k: int, target_xy) -> np.ndarray:
        """Chart velocity (top speed) towards a carrot on ``field`` (see :func:`carrot`)."""
        return carrot(field, p, self.cspace, target_xy, self.max_linear[k])

    def members(self, observations: dict, chart):
        """The team's agents present in ``observations``: ``(agent, index, chart position)``."""
        for a in self.team:
            if a in observations:
                k = self.index[a]
                yield a, k, chart[k]

    def drive(self, k: int, v_chart, p, pose, occ, chart=None) -> np.ndarray:
        """Wall guard + turn-then-drive (no forward drive into a wall the body touches): the
        normalised action for robot ``k``; with the
        team's chart positions ``chart``, teammates are slid past and not driven into, as
        the reference policy does."""
        others = None if chart is None else np.delete(np.asarray(chart, float), k, axis=0)
        v = self.guard.apply(np.asarray(v_chart, float), p, occ, others)
        wedged = self.guard.touching_ahead(p, float(pose[2]) - self.frames.origin[2], occ)
        return drive_action(self.frames.to_world(v, vector=True), pose, self.max_linear[k], self.max_angular[k],
                            stop=self.stop, k=k, others=None if others is None else self.frames.to_world(others),
                            wall_ahead=wedged)

    def density(self, ent, occ) -> np.ndarray:
        """Per-cell density the coverage functional uses, flattened row-major: ``1`` on the
        known free cells (coverage tasks); eq. 10's ``phi`` on cells not believed occupied
        (exploration tasks: the entropy, ``eps_phi`` where explored)."""
        free = ~self.walls(occ)
        if not self.exploration:
            return free.ravel().astype(float)
        s = self.scenario
        phi, _ = exploration_fields(ent.astype(np.float64) * LN2, s.tau, s.eps_phi, s.eps_zeta)
        return np.where(free, phi, 0.0).ravel()
