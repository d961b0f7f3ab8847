"""Multi-robot coverage and exploration as a PettingZoo ``ParallelEnv``.

``coverage_env.parallel_env(scenario, **overrides)`` -- the scenarios are listed in
:mod:`coverage_env.tasks.scenarios` (and the README); ``coverage_env.env(...)`` is the AEC
version (PettingZoo's ``parallel_to_aec``).

>>> import coverage_env
>>> env = coverage_env.parallel_env("l_shape_coverage", max_cycles=5)
>>> obs, infos = env.reset(seed=0)
>>> env.agents
['robot_0', 'robot_1', 'robot_2']
>>> obs["robot_0"]["maps"].shape, obs["robot_0"]["maps"].dtype
((200, 200, 3), dtype('float32'))
>>> actions = {a: env.action_space(a).sample() for a in env.agents}
>>> obs, rewards, terms, truncs, infos = env.step(actions)
>>> sorted(infos["robot_0"])[:6]
['H', 'H_0', 'H_grid', 'H_k', 'H_ref', 'at_rest']

Agents
    ``robot_0 ... robot_{n-1}``, a fixed set that ends together (termination or truncation
    of the whole team; no agent leaves early).  All share one action and one observation
    space object.

Action
    ``Box(-1, 1, (2,), float32)``: normalised ``(forward, turn)``, scaled to the robot's
    limits (``RobotConfig.max_linear`` m/s, ``max_angular`` rad/s) and clipped.  One step is
    0.1 s of simulated time (20 physics steps of 5 ms).

Observation (``obs_layout="global"``, a ``Dict``; every leaf float32)
    ``maps``: ``(nx, ny, 3)`` image of the planning grid, x first (``[ix, iy]``, ``iy = 0`` the
    bottom row), channels: 0 the team's entropy / ln 2 (0 on coverage tasks, whose map is
    known), 1 the occupancy probability (the known map 0 / 1 on coverage tasks, the team's
    belief on exploration tasks), 2 the robots' cells (1 at each robot's cell, else 0).  In
    this layout ``maps`` is one read-only array a step, the same object for every agent (a
    new one each step, so an observation kept stays as it was).
    ``pose``: own world ``(x, y, yaw)``.  ``positions``: ``(n, 2)`` world positions of all
    robots, in index order.  ``radii``: ``(n,)`` sensor radii (m).
    ``agent_id``: ``(n,)`` one-hot of this robot's index (for a shared-parameter policy).
    ``teammates``: ``(n - 1, 3)``: each other robot's ``(dx, dy, dyaw)`` in this robot's
    frame (x ahead, y to its left, m; ``dyaw`` in ``[-pi, pi)``), in index order without
    itself.
    ``obs_layout="egocentric"``: ``maps`` is a ``window x window`` crop centred on the robot's
    cell, north up (the grid's axes: cells are copied, never resampled, and the heading is
    in ``pose``); outside the grid entropy 0, occupancy 1; channel 2 marks the robots inside
    the window (this robot at the centre).  ``obs_layout="flat"``: the global Dict
    flattened into one ``Box`` by ``gymnasium.spaces.flatten`` (keys in sorted order).
    ``state()``: entropy / ln 2 and occupancy of the whole grid, raveled, then all poses.

Reward
    One team reward, copied to every agent:

    ``r_t = (H_{t-1} - H_t) / G + collision_penalty * (robots in contact)``,
    ``G = max(H_0 - H_ref, MIN_GAP * H_0)``

    so an episode's coverage terms sum to ``(H_0 - H_T) / G``: 1 when the team ends where the
    reference descent ends, above 1 if it finds a better configuration.  ``H`` is the
    coverage functional over the **scored cells**: on coverage tasks the known map's free
    cells (eq. 1, ``phi = 1``); on exploration tasks the observable floor
    (``env.truth_observable``), the cells a robot could ever see.  The paper's functional
    over the whole planning grid is ``H_grid`` in the infos: on exploration it also
    integrates the wall interiors and the outside of the building, which are never seen,
    keep their unexplored density and dominate it at the end of a complete exploration (so
    it rises while exploration completes); it is reported, not rewarded.  ``H_ref``: on
    coverage tasks the functional where the geometry core's point-robot Lloyd descent
    (:meth:`TeamPlanner.descent_H <coverage_env.tasks.TeamPlanner.descent_H>`, 300 steps)
    ends from the start poses, computed at reset; on exploration tasks 0 (a fully explored
    floor's ``H`` is ``eps_phi``-small), so the return is ``1 - H_T / H_0``.  ``MIN_GAP``
    (0.05) bounds the rewards of a start already at the optimum.  On exploration tasks ``H``
    need not fall at every step (the last unexplored cells grow farther away), so some
    rewards are negative.

Infos (per agent; the same float keys at reset and at every step)
    ``H``, ``H_k`` (this robot's cell term), both over the scored cells; ``H_grid`` (the
    paper's whole-grid value), ``H_0``, ``H_ref`` (the reward's reference, above);
    ``explored_fraction`` (of the observable floor
    cells, ``env.truth_observable``: the truly free cells a robot's lidar can cross from where
    its body fits, :mod:`coverage_env.tasks.observable`; entropy below ``tau``; 1 on coverage
    tasks), ``collisions`` (this robot touches a wall or a robot, 0/1), ``collisions_total``,
    ``reward_coverage``, ``reward_collision`` (the two terms of the reward), ``speed_ref``
    (this robot's reference speed ``|u_k|``), ``rest_speed`` (the length of its mean over the
    rest window, less the push into a near wall: what the rest criterion compares),
    ``at_rest``, ``sim_failure`` (1 after a physics blow-up, which ends the episode), ``step``.

Episode end
    Termination: exploration tasks when every observable cell is explored (``explore_done``
    of them, 0.999 by default: a few cells beside walls may be crossed by no ray); coverage tasks
    when the team is at rest: every ``rest_speed < rest_tol``, the mean taken over the last
    ``rest_steps`` steps, the push into a wall within ``rest_wall`` removed
    (:class:`~coverage_env.tasks.walls.RestMonitor`, which says why); any task
    on a physics failure.  Truncation: exactly at ``max_cycles``.  The final step's infos
    carry the episode's metrics.

Rendering
    ``"rgb_array"``: the top-down MuJoCo frame (off-screen, EGL; the true map) beside the
    coverage overlay (on exploration the team's belief: entropy and believed walls; each
    robot's cell tinted in its colour, boundaries, robots, tracks, sensor radii), under a
    caption bar with step, H, explored and what each half shows.  ``"human"``: MuJoCo's viewer, opened at the first ``render()``; without a
    display it warns once and renders nothing.  ``render()`` takes and ignores positional
    arguments (RLlib passes one); ``close()`` may be called twice.

Seeding and pickling
    One generator per env, made in ``reset(seed)`` (start poses); the rest is deterministic,
    so a seed fixes the episode bit for bit given the actions.  ``reset(options={"poses":
    [[x, y, yaw], ...]})`` places the team (an error for a pose off the floor or overlapping
    robots).  A pickled env unpickles as a fresh env of the same scenario (the episode in
    progress stays behind).

Static description (what a policy may read besides observations)
    ``scenario``, ``grid`` (the planning grid: shape, resolution, origin), ``possible_agents``,
    ``max_linear`` / ``max_angular`` (per robot), ``body_radius`` (m), ``control_dt`` (s per
    step), ``planner`` (the :class:`~coverage_env.tasks.TeamPlanner` of the observed maps, whose
    one-entry cache a policy built on this env may share).  The reference policy reads
    nothing else of the env (and ``state()`` in the layouts without whole-grid maps).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..exploration import OccupancyBelief
from ..maps import load_map
from ..maps.procedural import procedural_map
from ..sim import MultiRobotSim, RobotConfig, SceneConfig, spawn_poses
from ..tasks import Scenario, TeamGeometry, TeamPlanner, get_scenario
from ..tasks.scenarios import procedural_kind
from ..tasks.observable import ObservableCells
from ..tasks.walls import RestMonitor

__all__ = ["CoverageParallelEnv", "INFO_KEYS", "MIN_GAP"]

LN2 = math.log(2.0)

#: The info keys of every agent, at reset and at every step (all floats).
INFO_KEYS = ("H", "H_k", "H_grid", "H_0", "H_ref", "explored_fraction", "collisions", "collisions_total",
             "reward_coverage", "reward_collision", "speed_ref", "rest_speed", "at_rest", "sim_failure",
             "step")

#: How far (m) from the world's origin a map may reach: float32 observations resolve 8 mm there.
MAX_WORLD = 1e5

#: Procedural maps an unpinned reset draws from: indices ``0 .. MAP_INDICES - 1`` of the split.
MAP_INDICES = 2 ** 31

#: The smallest normaliser of the coverage reward, as a share of ``H_0``: a start already at
#: (or next to) the descent's optimum would otherwise divide by (nearly) zero.
MIN_GAP = 0.05


class CoverageParallelEnv(ParallelEnv):
    """See the module docstring.

    Parameters
    ----------
    scenario : str or Scenario
        A registered name (``office_exploration``, ...) or a :class:`Scenario`.
    render_mode : {None, "rgb_array", "human"}
    **overrides
        Scenario fields to replace (``n_robots``, ``map``, ``sensor_radius``, ``cell_size``,
        ``max_cycles``, ``obs_layout``, eq. 10's ``tau`` ...); an unknown key is an error.
    """

    metadata = {"name": "coverage_env_v0", "render_modes": ["human", "rgb_array"], "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, scenario: str | Scenario = "office_exploration", render_mode: str | None = None,
                 **overrides: Any) -> None:
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        self.spec_ = get_scenario(scenario, **overrides)
        self.render_mode = render_mode
        self._init_args = (scenario, render_mode, overrides)
        s = self.spec_
        self.n = s.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(self.n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        radii = s.radii()
        self._robots = [RobotConfig(lidar_range=r, lidar_rays=s.lidar_rays) for r in radii]
        self.radii = np.asarray(radii, dtype=np.float32)
        self.max_linear = np.array([r.max_linear for r in self._robots])
        self.max_angular = np.array([r.max_angular for r in self._robots])
        self.exploration = s.task == "exploration"
        self._procedural = procedural_kind(s.map)
        self._rng: np.random.Generator | None = None
        self._renderer = None
        self._overlay = None
        self._viewer = None
        self._warned_display = False
        self._t = 0
        self.geometry: TeamGeometry | None = None
        self.sim = None
        self.map_index: int | None = None  # the procedural map's index in its split
        if self._procedural is None:
            extra = {} if s.free_thresh is None else {"free_thresh": s.free_thresh}
            # the planning grid covers the floor, not the image: cut to the floor's bounding
            # box grown by the longest sensor range (a lidar sees nothing farther out)
            occ = load_map(s.map, keep_largest=True, exclude_border=s.exclude_border,
                           crop_margin=max(radii), **extra)
        else:  # a placeholder until reset draws the episode's map (the same shape and frame)
            self.map_index = 0 if s.map_seed is None else int(s.map_seed)
            occ = self._draw_map(self.map_index)
        self._build_world(occ)
        self._build_spaces()

    def _draw_map(self, index: int):
        """The procedural map ``index`` of the scenario's split (its generator's parameters)."""
        return procedural_map(self._procedural, index, split=self.spec_.map_split,
                              **dict(self.spec_.map_params))

    def _build_world(self, occ) -> None:
        """Everything that depends on the map: the MuJoCo scene, the planning grid, the
        planner, the belief, the scored cells and the observed maps' buffer."""
        s = self.spec_
        if self.sim is not None:  # a new map: what is bound to the old MuJoCo model goes
            self.close()
        self._overlay = None
        if s.cell_size is not None and s.cell_size < occ.resolution * (1 - 1e-9):
            raise ValueError(f"cell_size {s.cell_size} m is finer than the map's resolution {occ.resolution} m: "
                             "the planning grid can be the map's own (cell_size=None) or coarser")
        corners = np.array([occ.local_to_world([x, y]) for x in (0.0, occ.size_m[0]) for y in (0.0, occ.size_m[1])])
        if np.abs(corners).max() > MAX_WORLD:
            raise ValueError(f"the map {s.map!r} reaches {np.abs(corners).max():.3g} m from the world's origin "
                             f"(origin {tuple(occ.origin)}): observations are float32, so its coordinates must "
                             f"stay within {MAX_WORLD:g} m (move the map's origin)")
        coarse = s.cell_size is not None and s.cell_size > occ.resolution * (1 + 1e-9)
        config = SceneConfig(wall_cell_size=s.cell_size if coarse else None,
                             exclude_border=s.exclude_border)
        self.sim = MultiRobotSim(occ, n_robots=s.n_robots, robots=self._robots, config=config, seed=0,
                                 strict=False)
        self.grid = self.sim.map.resample(s.cell_size) if coarse else self.sim.map
        truth = self.grid.free
        if coarse:  # score only planning cells that are entirely floor (no half walls)
            truth = truth & self.sim.map.resample(s.cell_size, min_free_fraction=1.0).free
        self.truth_free = truth
        self.body_radius = float(self.sim.scene.body_radius)
        self.control_dt = float(self.sim.scene.config.control_dt)  # s of simulated time per step
        old = getattr(self, "planner", None)
        if old is None or not old.serves(s, self.grid):  # an exploration planner knows the grid only
            self.planner = TeamPlanner.for_scenario(s, self.grid)
        self.belief = (OccupancyBelief(self.grid, p_hit=s.p_hit, p_miss=s.p_miss, tau=s.tau,
                                       tau_prime=s.tau_prime, occupied_threshold=s.occupied_threshold)
                       if self.exploration else None)
        self._robot_geom = self.sim.robot_geoms()
        # walls for the rest criterion: the observed occupancy (the known map on coverage
        # tasks), cells above the threshold that removes them from the graph
        self._rest = RestMonitor(self.n, steps=s.rest_steps, tol=s.rest_tol, resolution=self.grid.resolution,
                                 radius=s.rest_wall, threshold=s.occupied_threshold)
        # the team's maps as observed, float32 channel-last (entropy / ln 2, occupancy, a zero
        # channel for the robots' cells): kept up to date at the cells the belief changed
        self._shared = np.zeros(self.grid.shape + (3,), np.float32)
        if not self.exploration:
            self._shared[..., 1] = ~self.grid.free
        self._ent32, self._occ32 = self._shared[..., 0], self._shared[..., 1]
        # explored cells of the truth (entropy < tau there), kept at the cells the belief
        # changed like the maps: the explored fraction is their count over the truth's
        self._explored_now = np.zeros(self.grid.shape[0] * self.grid.shape[1], bool)
        self._n_explored = 0
        # the cells exploration is scored on: the floor a robot's lidar can cross from where
        # its body fits (:mod:`coverage_env.tasks.observable`), set at each reset from the starts
        self._observable = (ObservableCells(truth, self.grid.resolution, body_radius=self.body_radius,
                                            sensor_range=float(self.radii.max()))
                            if self.exploration else None)
        self.truth_observable = truth
        self._n_truth = int(truth.sum())
        self.geometry = None

    # ------------------------------------------------------------------ spaces
    def _build_spaces(self) -> None:
        s, (nx, ny) = self.spec_, self.grid.shape
        corners = np.array([self.grid.local_to_world([x, y]) for x in (0, self.grid.size_m[0])
                            for y in (0, self.grid.size_m[1])])
        lo = (corners.min(axis=0) - 1.0).astype(np.float32)
        hi = (corners.max(axis=0) + 1.0).astype(np.float32)
        self._xy_lo, self._xy_hi = lo, hi
        side = (s.window, s.window) if s.obs_layout == "egocentric" else (nx, ny)
        maps = spaces.Box(0.0, 1.0, side + (3,), np.float32)
        pose = spaces.Box(np.array([lo[0], lo[1], -np.pi], np.float32),
                          np.array([hi[0], hi[1], np.pi], np.float32), dtype=np.float32)
        pos = spaces.Box(np.tile(lo, (self.n, 1)), np.tile(hi, (self.n, 1)), dtype=np.float32)
        radii = spaces.Box(0.0, np.float32(1e3), (self.n,), np.float32)
        agent_id = spaces.Box(0.0, 1.0, (self.n,), np.float32)
        reach = np.float32(np.linalg.norm(hi.astype(np.float64) - lo))
        mates_lo = np.tile(np.array([-reach, -reach, -np.pi], np.float32), (self.n - 1, 1))
        teammates = spaces.Box(mates_lo, -mates_lo, (self.n - 1, 3), np.float32)
        self._dict_space = spaces.Dict({"maps": maps, "pose": pose, "positions": pos, "radii": radii,
                                        "agent_id": agent_id, "teammates": teammates})
        self._eye = np.eye(self.n, dtype=np.float32)
        self._obs_space = (spaces.flatten_space(self._dict_space) if s.obs_layout == "flat"
                           else self._dict_space)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        n_state = 2 * nx * ny + 3 * self.n
        st_lo = np.concatenate([np.zeros(2 * nx * ny, np.float32), np.tile(pose.low, self.n)])
        st_hi = np.concatenate([np.ones(2 * nx * ny, np.float32), np.tile(pose.high, self.n)])
        self.state_space = spaces.Box(st_lo, st_hi, (n_state,), np.float32)

    def observation_space(self, agent: str) -> spaces.Space:
        self._check_agent(agent)
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space:
        self._check_agent(agent)
        return self._act_space

    def _check_agent(self, agent: str) -> None:
        if agent not in self._index:
            raise KeyError(f"unknown agent {agent!r}; agents are {self.possible_agents}")

    @property
    def scenario(self) -> Scenario:
        """The scenario (with overrides applied)."""
        return self.spec_

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer))
                                 or seed < 0):
            raise ValueError(f"seed must be None or a non-negative integer, got {seed!r} ({type(seed).__name__})")
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict (or None), got {type(options).__name__}")
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        if self._procedural is not None:
            # a procedural scenario draws its episode's map first (or keeps the pinned one)
            pinned = self.spec_.map_seed
            index = int(pinned) if pinned is not None else int(self._rng.integers(MAP_INDICES))
            if index != self.map_index:
                self.map_index = index
                self._build_world(self._draw_map(index))
        options = dict(options or {})
        poses = options.pop("poses", None)
        if options:  # other keys are ignored, as Gymnasium envs do (PettingZoo's test sends some)
            warnings.warn(f"reset: ignoring unknown option(s) {sorted(options)}; valid: ['poses']",
                          stacklevel=2)
        if poses is None:
            poses = spawn_poses(self.sim.map, self.n, rng=self._rng, body_radius=self.body_radius)
        else:
            poses = np.asarray(poses, dtype=float)
            if poses.ndim == 2 and poses.shape == (self.n, 2):
                poses = np.column_stack([poses, np.zeros(self.n)])
            if poses.shape != (self.n, 3):
                raise ValueError(f"options['poses'] must have shape ({self.n}, 3) or ({self.n}, 2), "
                                 f"got {poses.shape}")
        self.sim.reset(poses)  # ValueError for a pose off the floor or overlapping robots
        if self._observable is not None:
            starts = self.grid.world_to_local(self.sim.poses()[:, :2])
            self.truth_observable = self._observable(starts)
            self._n_truth = int(np.count_nonzero(self.truth_observable))
        self.agents = list(self.possible_agents)
        self._t = 0
        self._failed = False
        self._collisions_total = np.zeros(self.n)
        self._tracks = [[p[:2].copy()] for p in self.sim.poses()]
        if self.belief is not None:
            self.belief.reset()
        self._sense(full=True)
        geo = self._geometry()
        self._rest.reset()
        at_rest = self._rest.update(geo.velocity, geo.positions, self._occ32)
        H0 = self._H
        self._H0 = max(H0, 1e-300)
        # the reward's reference: the functional the point-robot descent reaches from the
        # starts (coverage), 0 on exploration (a fully explored floor's H is eps_phi-small)
        self._H_ref = self.planner.descent_H(self._positions32()) if not self.exploration else 0.0
        gap = H0 - self._H_ref
        self._gap = gap if (math.isfinite(gap) and gap >= MIN_GAP * self._H0) else MIN_GAP * self._H0
        self._H_prev = H0
        contacts = self.sim.contacts()
        info = self._infos(geo, contacts, 0.0, np.zeros(self.n), at_rest=at_rest)
        return self._observations(), info

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        cmd = self._commands(actions)
        out = self.sim.step(cmd)
        self._t += 1
        failed = not out["ok"]
        if failed:  # the blow-up ends the episode; observations keep the last sane state
            self._failed = True
            geo = self.geometry
            contacts = np.zeros(self.n, bool)
            r_cov = 0.0
        else:
            self._sense()
            for k, p in enumerate(self.sim.poses()):
                tr = self._tracks[k]
                tr.append(p[:2].copy())
                if len(tr) > 600:
                    del tr[:100]
            geo = self._geometry()
            contacts = self.sim.contacts()
            r_cov = (self._H_prev - self._H) / self._gap + 0.0
            self._H_prev = self._H
        self._collisions_total += contacts
        r_col = -self.spec_.collision_penalty * float(contacts.sum()) + 0.0  # no -0.0
        at_rest = self._rest.update(geo.velocity, geo.positions, self._occ32)
        done = (self._explored() >= self.spec_.explore_done) if self.exploration else at_rest
        done = done or failed
        trunc = self._t >= self.spec_.max_cycles
        infos = self._infos(geo, contacts, r_cov, np.full(self.n, r_col), at_rest=at_rest)
        obs = self._observations()
        reward = float(r_cov + r_col)
        rewards = {a: reward for a in self.agents}
        terms = {a: bool(done) for a in self.agents}
        truncs = {a: bool(trunc and not done) for a in self.agents}
        if done or trunc:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def _commands(self, actions: dict) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        unknown = sorted(set(actions) - set(self.agents))
        if unknown:
            raise KeyError(f"actions for unknown agent(s) {unknown}; agents are {self.agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for agent(s) {missing}: every agent acts every step")
        cmd = np.zeros((self.n, 2))
        for a, act in actions.items():
            cmd[self._index[a]] = self.validate_action(a, act)
        cmd[:, 0] *= self.max_linear
        cmd[:, 1] *= self.max_angular
        return cmd

    def validate_action(self, agent: str, action) -> np.ndarray:
        """The action of ``agent`` as float64 ``(forward, turn)`` clipped to ``[-1, 1]``; a
        clear error for anything else (the one check of actions: ``step`` and the AEC env's
        per-agent step use it)."""
        try:
            v = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action of {agent} must be two numbers (forward, turn), got {action!r}") from None
        if v.shape != (2,):
            raise ValueError(f"action of {agent} must have shape (2,), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"action of {agent} is not finite: {v.tolist()}")
        return np.clip(v, -1.0, 1.0)

    # ------------------------------------------------------------------ sensing and geometry
    def _sense(self, full: bool = False) -> None:
        if self.belief is None:
            return
        scan = self.sim.lidar()
        # rays that end on another robot saw free space up to it, but no wall
        miss_only = [h & (self._robot_geom[np.maximum(g, 0)] >= 0) for h, g in zip(scan.hit, scan.geom)]
        self.belief.update(scan, miss_only=miss_only)
        cells = slice(None) if full else self.belief.changed
        self._refresh_maps(cells)
        now = self.belief.entropy.ravel()[cells] < self.spec_.tau
        now &= self.truth_observable.ravel()[cells]
        self._n_explored += int(np.count_nonzero(now)) - int(np.count_nonzero(self._explored_now[cells]))
        self._explored_now[cells] = now

    def _refresh_maps(self, cells) -> None:
        """The observed maps at ``cells`` (flat indices, or a slice) from the belief: entropy
        / ln 2 clipped to [0, 1] and the occupancy probability, float32 (the same elementwise
        expressions at every cell, so updating the changed cells equals a full rebuild)."""
        flat = self._shared.reshape(-1, 3)
        ent = (self.belief.entropy.ravel()[cells] * (1.0 / LN2)).astype(np.float32)
        np.clip(ent, 0.0, 1.0, out=ent)
        flat[cells, 0] = ent
        flat[cells, 1] = self.belief.probability_at(cells).astype(np.float32)

    def _poses32(self) -> np.ndarray:
        """Poses as observed: float32 ``(x, y, yaw)``, positions clipped into the observation
        space's bounds, yaw wrapped into ``[-pi, pi)``."""
        p = self.sim.poses()
        p[:, :2] = np.clip(p[:, :2], self._xy_lo, self._xy_hi)
        p[:, 2] = (p[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return p.astype(np.float32)

    def _positions32(self) -> np.ndarray:
        return self._poses32()[:, :2]

    def _geometry(self) -> TeamGeometry:
        """This step's tessellation (from the observed maps) and the functional the reward
        scores: ``H`` / ``H_k`` over the scored cells (the observable floor on exploration
        tasks), ``H_grid`` over the whole space (the paper's value)."""
        ent, occ = self._ent32, self._occ32
        pos = self._positions32()
        geo = self.planner(pos, ent, occ) if self.exploration else self.planner(pos)
        self.geometry = geo
        self._H, self._H_k = self.planner.scored(geo, self.truth_observable if self.exploration else None)
        return geo

    def _explored(self) -> float:
        """What :func:`explored_fraction` gives for the belief and the truth, from the count
        kept at the changed cells (the same integer ratio; a test holds them equal)."""
        if self.belief is None:
            return 1.0
        return self._n_explored / self._n_truth if self._n_truth else 0.0

    def explored_fraction(self) -> float:
        """Fraction of the observable floor cells (``truth_observable``) explored so far."""
        return self._explored()

    # ------------------------------------------------------------------ outputs
    def _observations(self) -> dict:
        poses32 = self._poses32()
        pos32 = np.ascontiguousarray(poses32[:, :2])
        s = self.spec_
        cells = self.grid.world_to_cell(pos32[:, 0], pos32[:, 1])
        cells = np.clip(np.asarray(cells).reshape(-1, 2), 0, np.array(self.grid.shape) - 1)
        shared = self._shared
        ci, cj = cells[:, 0], cells[:, 1]
        team_maps = None
        if s.obs_layout != "egocentric":
            # one copy a step, shared by every agent and read-only: channel 2 marks the team
            team_maps = shared.copy()
            team_maps[ci, cj, 2] = 1.0
            team_maps.setflags(write=False)
        mates = self._teammates(poses32)
        out = {}
        for a in self.agents:
            k = self._index[a]
            if team_maps is None:
                maps = self._window(shared, int(ci[k]), int(cj[k]), cells)
            else:
                maps = team_maps
            o = {"maps": maps, "pose": poses32[k].copy(), "positions": pos32.copy(),
                 "radii": self.radii.copy(), "agent_id": self._eye[k].copy(), "teammates": mates[k]}
            out[a] = spaces.flatten(self._dict_space, o).astype(np.float32) if s.obs_layout == "flat" else o
        return out

    def _teammates(self, poses32: np.ndarray) -> np.ndarray:
        """``(n, n-1, 3)``: for each robot, every other robot's ``(dx, dy, dyaw)`` in its
        frame (x ahead, y to the left), in index order without itself; ``dyaw`` wrapped into
        ``[-pi, pi)``."""
        p = poses32.astype(np.float64)
        n = self.n
        d = p[None, :, :] - p[:, None, :]              # [k, j] = pose_j - pose_k
        c, sn = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
        out = np.empty((n, n, 3))
        out[..., 0] = c * d[..., 0] + sn * d[..., 1]
        out[..., 1] = -sn * d[..., 0] + c * d[..., 1]
        out[..., 2] = (d[..., 2] + np.pi) % (2 * np.pi) - np.pi
        keep = ~np.eye(n, dtype=bool)
        return out[keep].reshape(n, n - 1, 3).astype(np.float32)

    def _window(self, shared: np.ndarray, ci: int, cj: int, cells: np.ndarray) -> np.ndarray:
        """The ``window`` x ``window`` crop centred on cell ``(ci, cj)``, north up (grid
        axes, no resampling): outside the grid entropy 0 and occupancy 1; channel 2 marks
        the robots' cells inside it (this robot's is the centre)."""
        w = self.spec_.window
        h = w // 2
        out = np.zeros((w, w, 3), np.float32)
        out[..., 1] = 1.0
        nx, ny = self.grid.shape
        x0, y0 = ci - h, cj - h
        sx, sy = max(0, x0), max(0, y0)
        ex, ey = min(nx, x0 + w), min(ny, y0 + w)
        out[sx - x0:ex - x0, sy - y0:ey - y0] = shared[sx:ex, sy:ey]
        out[..., 2] = 0.0
        wi, wj = cells[:, 0] - x0, cells[:, 1] - y0
        inside = (wi >= 0) & (wi < w) & (wj >= 0) & (wj < w)
        out[wi[inside], wj[inside], 2] = 1.0
        return out

    def _infos(self, geo: TeamGeometry, contacts, r_cov: float, r_col: np.ndarray, at_rest: bool) -> dict:
        explored = self._explored()
        speed = np.linalg.norm(geo.velocity, axis=1)
        infos = {}
        for a in self.possible_agents if not self.agents else self.agents:
            k = self._index[a]
            infos[a] = {
                "H": float(self._H), "H_k": float(self._H_k[k]), "H_grid": float(geo.H),
                "H_0": float(self._H0), "H_ref": float(self._H_ref), "explored_fraction": float(explored),
                "collisions": float(contacts[k]), "collisions_total": float(self._collisions_total[k]),
                "reward_coverage": float(r_cov), "reward_collision": float(r_col[k]),
                "speed_ref": float(speed[k]), "rest_speed": float(self._rest.speed[k]),
                "at_rest": float(at_rest),
                "sim_failure": float(self._failed), "step": float(self._t),
            }
        return infos

    def state(self) -> np.ndarray:
        return np.concatenate([self._ent32.ravel(), self._occ32.ravel(), self._poses32().ravel()])

    # ------------------------------------------------------------------ rendering
    def render(self, *args: Any, **kwargs: Any):
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.geometry is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            return self._render_human()
        return self.frame()

    def frame(self, note: str | None = None) -> np.ndarray:
        """The ``rgb_array`` frame: MuJoCo's top-down view (the true map) beside the coverage
        overlay, under a caption bar (step, H, explored, what each half shows, and ``note``,
        e.g. the policy's modes) that covers neither."""
        from ..render import SceneRenderer, caption_bar, format_caption, hstack

        size = self.spec_.render_size
        if self._renderer is None:
            self._renderer = SceneRenderer(self.sim.model, size, size)
        img = hstack([self._renderer.topdown(self.sim.data), self.overlay()])
        explored = self._explored() if self.exploration else None
        head = f"\nleft: MuJoCo (the true map) | right: {self.overlay_legend()}"
        text = format_caption(step=self._t, H=self._H, explored=explored) + head
        # the bar's height fits the longest caption of the episode: every frame one size
        longest = format_caption(step=10 ** 7, H=-1.2345e-300, explored=1.0 if explored is not None else None) + head
        if note is not None:
            text += f"\n{note or ' '}"
            longest += "\n" + "  ".join(["policy:"] + [f"r{k} goto:last_resort" for k in range(self.n)])
        return caption_bar(img, text, size=max(12, img.shape[1] // 60), reserve=longest)

    def overlay_legend(self) -> str:
        """What :meth:`overlay` shows, in a line (for captions)."""
        return ("the team's belief (amber: unexplored), each robot's cell tinted" if self.exploration
                else "the known map, each robot's geodesic cell tinted")

    def overlay(self, size: int | None = None) -> np.ndarray:
        """The coverage overlay alone (no GL needed): on exploration tasks the team's entropy
        and the walls it believes in (never the true map), on coverage tasks the known map;
        each robot's cell tinted in its colour, boundaries, robots, tracks and sensor radii."""
        from ..render import OverlayRenderer

        size = int(size or self.spec_.render_size)
        if self._overlay is None or self._overlay.size != size:
            self._overlay = OverlayRenderer(self.sim.map, size, grid=self.grid, body_radius=self.body_radius)
        geo = self.geometry
        owner = self.planner.space.to_grid(geo.tess.owner, fill=-1).astype(np.int32)
        field = self._ent32.astype(np.float64) if self.exploration else None
        walls = self._occ32 > self.spec_.occupied_threshold if self.exploration else None
        return self._overlay.draw(field=field, field_range=(0.0, 1.0) if field is not None else None,
                                  owner=owner, poses=self.sim.poses(), walls=walls,
                                  cmap="entropy" if field is not None else "viridis",
                                  trajectories=[np.array(t) for t in self._tracks],
                                  radii=self.radii.tolist())

    def _render_human(self):
        if self._viewer is None:
            reason = _display_problem()
            if reason is not None:
                if not self._warned_display:
                    warnings.warn(f"render_mode='human' needs a display ({reason}); rendering nothing. "
                                  "Use render_mode='rgb_array' headless.", stacklevel=3)
                    self._warned_display = True
                return None
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
        if self._viewer.is_running():
            self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            try:
                self._viewer.close()
            finally:
                self._viewer = None

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict:
        return {"init": self._init_args}

    def __deepcopy__(self, memo):
        """A copy of an env between episodes is a fresh env of the same scenario; mid-episode
        it is an error (the MuJoCo state, the belief and the policy's view would not follow)."""
        if self.agents:
            raise TypeError("a CoverageParallelEnv cannot be deep-copied mid-episode (its MuJoCo state and "
                            "belief are not copied); make a new env of the same scenario and reset it "
                            "with the same seed to replay the episode")
        scenario, render_mode, overrides = self._init_args
        return type(self)(scenario, render_mode, **overrides)

    def __setstate__(self, state: dict) -> None:
        scenario, render_mode, overrides = state["init"]
        self.__init__(scenario, render_mode, **overrides)

    def __repr__(self) -> str:
        return f"CoverageParallelEnv({self.spec_.id}, n_robots={self.n}, grid={self.grid.shape})"


_DISPLAY_OK: dict = {}


def _display_problem() -> str | None:
    """Why MuJoCo's viewer could not open a window here, or ``None`` when it can.  A display
    that is set but cannot be reached makes GLFW exit the process from C (nothing to catch),
    so it is probed once, in a child process, before the viewer is started."""
    if os.name != "posix" or sys.platform == "darwin":
        return None
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if not display:
        return "DISPLAY is not set"
    if display not in _DISPLAY_OK:
        probe = "import glfw, sys; sys.exit(0 if glfw.init() else 3)"
        try:
            r = subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=30)
            _DISPLAY_OK[display] = r.returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            _DISPLAY_OK[display] = False
    return None if _DISPLAY_OK[display] else f"GLFW cannot open the display {display!r}"
