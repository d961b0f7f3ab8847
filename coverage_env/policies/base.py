"""The base of the team policies: what the reference policy and the baselines share.

:class:`TeamPolicy` holds the interface (``policy = Cls(env)``, ``policy.reset()`` after
``env.reset``, ``actions = policy(observations)``: actions for the team, never for the
scenario's ``external`` robots) and the parts every policy of the project drives with:

* the **read**: the team's entropy / ln 2 and occupancy grids and every robot's pose, from
  the observations in the ``global`` layout, else from ``env.state()`` (the same float32
  values; the ``egocentric`` and ``flat`` layouts lack the whole-grid maps: a centralised,
  privileged read, which gives the same actions as the ``global`` layout for the same seed);
* the **frames** (chart <-> world, :class:`~coverage_env.tasks.GridFrame`) and the
  configuration space of :mod:`coverage_env.policies.navigation` (:meth:`TeamPolicy.nav_space`,
  :meth:`TeamPolicy.distance_from`, :meth:`TeamPolicy.carrot`);
* the **safety and drive**: :class:`~coverage_env.policies.control.WallGuard` on the observed
  occupancy and the teammates' positions (:meth:`TeamPolicy.guarded`), then
  :func:`~coverage_env.policies.control.drive_action` -- turn-then-drive, no forward drive into
  a wall the body touches nor into a teammate in front (:meth:`TeamPolicy.command`);
  :meth:`TeamPolicy.drive` is both.  So every policy gets the same low-level controller and
  differs only in where it wants to go.

Nothing here reads the simulator or ``env.truth_free``: the observations (or, in the
layouts without the maps, the env's state vector) and the env's static description (grid
geometry, robot limits, the scenario).
"""

from __future__ import annotations

import math

import numpy as np

from ..exploration import exploration_fields
from ..tasks import GridFrame
from .control import TeammateStop, WallGuard, drive_action
from .navigation import ConfigurationSpace, carrot

__all__ = ["TeamPolicy"]

LN2 = math.log(2.0)


class TeamPolicy:
    """Base of the team policies: ``policy = Cls(env)``, ``policy.reset()`` after
    ``env.reset``, ``actions = policy(observations)`` (actions for the team, never for
    ``external`` robots).  A subclass implements :meth:`act`.

    Parameters
    ----------
    env : CoverageParallelEnv
        Read for its static description (``scenario``, ``grid`` geometry, robot limits,
        ``body_radius``); in the ``egocentric`` and ``flat`` layouts also for
        ``env.state()`` (see the module docstring).
    margin : float
        Extra clearance (m) added to the robot radius in the configuration space.
    lookahead : float
        Radius (m) of the disc in which :meth:`carrot` looks for the next cell.
    """

    #: registry name (set by each subclass)
    name = "base"

    def __init__(self, env, *, margin: float = 0.05, lookahead: float = 0.35) -> None:
        missing = [k for k in ("scenario", "grid", "possible_agents", "max_linear", "max_angular", "body_radius")
                   if not hasattr(env, k)]
        if missing:
            raise TypeError(f"{type(self).__name__} needs a coverage_env env (or its static description); "
                            f"{type(env).__name__} has no {', '.join(missing)}")
        s = env.scenario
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
        self.stop = TeammateStop(len(self.agents), self.body_radius)
        self.wall_threshold = s.occupied_threshold if self.exploration else 0.5
        # layouts without the whole-grid maps: read them from env.state() (privileged)
        self._state_of = env if s.obs_layout != "global" else None
        self._n_cells = int(self.shape[0] * self.shape[1])
        self.poses: np.ndarray | None = None  # this step's poses (n, 3), world, float32
        #: the world velocity (m/s, guarded) each robot's last command tracked by turn-then-drive
        #: (:meth:`command`): the intent behind the action, what a student can learn
        self.intent = np.zeros((len(self.agents), 2))
        self.t = 0

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> None:
        """Forget the episode (call after ``env.reset``); ``seed`` is used by randomised
        policies only."""
        self.t = 0
        self.stop.reset()
        self.intent[:] = 0.0

    def __call__(self, observations: dict) -> dict:
        """Actions for the team's agents present in ``observations`` (external robots excluded)."""
        if not observations:
            return {}
        ent, occ, poses = self.read(observations)
        self.poses = poses
        chart = self.frames.to_chart(np.asarray(poses[:, :2], float))
        chart = np.clip(chart, 1e-6, np.array(self.shape) * self.h - 1e-6)
        self.t += 1
        return self.act(observations, ent, occ, chart)

    def act(self, observations, ent, occ, chart) -> dict:  # pragma: no cover - abstract
        """The step's actions from the maps ``ent`` (entropy / ln 2) and ``occ`` and the
        robots' chart positions ``chart`` (clipped into the grid); ``self.poses`` holds the
        world poses."""
        raise NotImplementedError

    def read(self, observations: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The team's entropy / ln 2 and occupancy grids and every robot's world pose
        ``(n, 3)``, float32: from the observations in the ``global`` layout, else from
        ``env.state()`` (the same values)."""
        if not isinstance(observations, dict):
            raise ValueError(f"observations must be a dict agent -> observation, got {type(observations).__name__}")
        unknown = sorted(set(observations) - set(self.index))
        if unknown:
            raise ValueError(f"observations of unknown agent(s) {unknown}: this policy was built for "
                             f"{self.agents} (an env of another scenario or team?)")
        if self._state_of is None:
            any_obs = next(iter(observations.values()))
            maps = np.asarray(any_obs["maps"])
            if maps.shape[:2] != self.shape or np.shape(any_obs["positions"]) != (len(self.agents), 2):
                raise ValueError(f"observations have maps {maps.shape[:2]} and positions "
                                 f"{np.shape(any_obs['positions'])}, but this policy's env has a {self.shape} grid "
                                 f"and {len(self.agents)} robots: pass the observations of the env it was built for")
            poses = np.zeros((len(self.agents), 3), np.float32)
            poses[:, :2] = any_obs["positions"]
            for a, o in observations.items():
                poses[self.index[a], 2] = o["pose"][2]
            return maps[..., 0], maps[..., 1], poses
        st = self._state_of.state()
        n = self._n_cells
        return (st[:n].reshape(self.shape), st[n:2 * n].reshape(self.shape),
                st[2 * n:].reshape(len(self.agents), 3))

    # ------------------------------------------------------------------ helpers
    def cell(self, p) -> tuple[int, int]:
        return self.cspace.cell(p)

    def vertex(self, p) -> int:
        return self.cspace.vertex(p)

    def members(self, observations: dict, chart):
        """The team's agents present in ``observations``: ``(agent, index, chart position)``."""
        for a in self.team:
            if a in observations:
                k = self.index[a]
                yield a, k, chart[k]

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

    # ------------------------------------------------------------------ safety and drive
    def guarded(self, k: int, v_chart, p, occ, chart=None) -> np.ndarray:
        """The wall guard on chart velocity ``v_chart`` of robot ``k`` at chart ``p``: the
        component into the nearest seen wall dropped, the speed capped by the clearance
        ahead; with the team's chart positions ``chart``, teammates are slid past too."""
        others = None if chart is None else np.delete(np.asarray(chart, float), k, axis=0)
        return self.guard.apply(np.asarray(v_chart, float), p, occ, others)

    def command(self, k: int, v_chart, p, pose, occ, others_world=None) -> np.ndarray:
        """Turn-then-drive on an already guarded chart velocity: the normalised action for
        robot ``k`` at world ``pose``; no forward drive while the body touches a wall ahead,
        nor, with the teammates' world positions ``others_world``, into one in front."""
        wedged = self.guard.touching_ahead(p, float(pose[2]) - self.frames.origin[2], occ)
        v_world = self.frames.to_world(v_chart, vector=True)
        self.intent[k] = v_world
        return drive_action(v_world, pose, self.max_linear[k],
                            self.max_angular[k], stop=self.stop, k=k, others=others_world,
                            wall_ahead=wedged)

    def drive(self, k: int, v_chart, p, pose, occ, chart=None) -> np.ndarray:
        """Wall guard + turn-then-drive (:meth:`guarded`, :meth:`command`): the normalised
        action for robot ``k``; with the team's chart positions ``chart``, teammates are
        slid past and not driven into, as the reference policy does."""
        v = self.guarded(k, v_chart, p, occ, chart)
        others = None if chart is None else self.frames.to_world(np.delete(np.asarray(chart, float), k, axis=0))
        return self.command(k, v, p, pose, occ, others)
