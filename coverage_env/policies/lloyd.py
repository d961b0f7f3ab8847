"""The reference policy: the paper's geodesic Lloyd law with its Section 5.2 greedy fallback.

:class:`GeodesicLloydPolicy` maps the team's observations to actions:

1. **The control law** (eq. 9; eq. 6 where the metric is anisotropic): each robot's desired
   velocity is ``u_k = sum_{q in V_k} d z phi dA / sum phi dA`` on the tessellation of the
   team's maps (:class:`~coverage_env.tasks.TeamPlanner`, the one the env's reward uses, so
   it is computed once per step), scaled by ``gain`` and capped at the robot's top speed.
   ``z`` has metric length 1, i.e. chart length ``1 / sqrt(zeta)``, which is large in
   explored space; only the cap bounds the speed there, on purpose.
2. **The greedy fallback** (exploration): a robot whose control vanishes (``|u| < u_min``)
   while its cell still holds density above ``eps_phi``, or that has moved less than
   ``stuck_distance`` in ``stuck_steps``, or whose law the wall guard has cancelled for
   ``pressed_steps`` (density behind a wall: wall interiors and the building's outside stay
   unexplored for ever and pull the law into walls), heads for the nearest frontier cell (entropy above
   ``tau`` next to explored free space; targets a teammate already claimed cost extra) along
   the shortest path on the team's map, and commits to it for ``commit_steps`` (re-targeting
   when the target has been seen; blacklisting it when the robot gets stuck), then returns to
   the law.  A prototype found that switching back after a short greedy spell makes robots
   swing between two places for 1000+ steps; committing fixed it.  The commitment lasts at
   least as long as the planned path takes to drive (``travel_slack``) plus ``view_steps``
   (on Willow a fixed 150 steps ended half way to far targets and the law pulled the robot
   back: 300-step swings, 54.5 % explored); a target not seen by then is left for
   ``retry_steps``.  Frontier cells the configuration space excludes (narrow gaps, next to
   walls) are served from view stands: a free configuration within ``view_reach`` that sees
   one across cells seen free, the nearest, else the nearest that sees it from a part of the
   configuration space a robot stands in; so are those of free pockets no robot's part
   holds; the stands compete with the reachable frontier cells, nearest first.  The
   robot's own-cell candidates are ranked by the tessellation's distance and checked for a
   way in.  A robot with none of these goes, as a last resort, to the nearest stand whose
   ray to any unexplored cell crosses no believed wall (never-seen cells included).  When
   there is nothing at all and the law presses into a wall, it stands instead of pushing
   (Intel: thousands of robot-steps in contact).
3. **Safety and drive**: the component of the velocity into the nearest wall the team has
   seen is dropped and the speed is capped by the clearance ahead
   (:class:`~coverage_env.policies.control.WallGuard`), then a turn-then-drive controller makes
   the differential-drive command (:func:`~coverage_env.policies.control.unicycle_command`).

It reads observations only (the ``global`` layout's maps, positions and poses) plus the
env's static description (grid geometry, robot limits, the scenario's parameters), never
the simulator.  In the ``egocentric`` and ``flat`` layouts, whose observations lack the
whole-grid maps, it reads the same values from ``env.state()``: a centralised, privileged
reference, which gives the same actions as in the ``global`` layout for the same seed.  It
shares the env's :class:`~coverage_env.tasks.TeamPlanner` (``env.planner``), whose cache
then holds the step's tessellation the env computed for its reward.  Robots the scenario marks ``external`` get no action from it.

Examples
--------
>>> import coverage_env
>>> from coverage_env.policies import GeodesicLloydPolicy
>>> env = coverage_env.parallel_env("l_shape_coverage", max_cycles=20)
>>> policy = GeodesicLloydPolicy(env)
>>> obs, infos = env.reset(seed=0)
>>> H0 = infos["robot_0"]["H"]
>>> policy.reset()
>>> while env.agents:
...     obs, rewards, terms, truncs, infos = env.step(policy(obs))
>>> bool(infos["robot_0"]["H"] < 0.9 * H0)          # 2 s of Lloyd lowers H
True
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy import ndimage

from ..exploration.raycast import max_cells, sees_cell
from ..tasks import TeamGeometry, TeamPlanner
from .control import TeammateStop, WallGuard, drive_action
from .navigation import ConfigurationSpace, carrot, frontier_cells

__all__ = ["GeodesicLloydPolicy"]

LN2 = math.log(2.0)


@dataclass
class _Robot:
    mode: str = "lloyd"            # "lloyd" or "goto"
    target: int = -1               # vertex
    watch: int = -1                # the frontier cell it goes to see (the target, or one near it)
    to_target: np.ndarray | None = None  # distance to the target per vertex
    reach: float = np.inf          # to_target is exact below this (inf beyond: not swept)
    field_age: int = 0
    until: int = 0                 # step at which the commitment ends
    history: deque = field(default_factory=lambda: deque(maxlen=40))
    blacklist: np.ndarray | None = None  # per vertex, the step until which it is no target
    hold: bool = False             # nothing to go to and the law presses into a wall: stand
    pressed: int = 0               # steps in a row the wall guard cancelled most of the law


class GeodesicLloydPolicy:
    """The geodesic-Lloyd reference policy (see the module docstring).

    Parameters
    ----------
    env : CoverageParallelEnv
        Read for its static description only (``scenario``, ``grid`` geometry, robot
        limits, ``body_radius``, ``control_dt``); the policy works from the observations it
        is given.
    gain : float
        Velocity per metre of ``u`` (1/s).
    u_min : float
        ``|u|`` (m) below which the law counts as vanished (exploration fallback).
    commit_steps, stuck_steps, stuck_distance : int, int, float
        Fallback commitment and stuck detection.
    field_slack : float
        A target's distance field is swept from the target until the robot, and this far
        (m) beyond it: enough for the look-ahead as the robot moves, and a fraction of the
        map (the field is swept again when the robot leaves it).
    travel_slack, view_steps : float, int
        A goto commitment lasts at least ``travel_slack`` times the path's driving time at
        top speed plus ``view_steps`` (and at least ``commit_steps``).
    retry_steps : int
        A target not seen when its commitment ends is no target for this many steps.
    view_reach : float
        How far (m) from a frontier cell the configuration space excludes a robot may stand
        to see it.  3 m: with 1.5 m, Stata seed 0 ended 2 cells short at 6,000 steps; with
        3 m the cells of a wedge between diagonal walls are seen from 2.6-3 m and it was done
        at 3,604, and 6 of the 7 real-map runs ended done instead of 5 (README, real maps).
    view_always : bool
        View stands compete with the reachable frontier cells, nearest first (True), or are
        sought only when no frontier cell is reachable (False, before 2026-12-17; on Willow
        one always was).
    view_strict : bool
        A stand's line of sight crosses only cells seen more likely free than not (True), or
        any cell not more likely wall than free (False, before 2026-12-17: a never-seen cell
        may be wall, and a stand that looks through one sees nothing).
    own_checked : bool
        Plan the best own-cell candidate before taking it, and pass over it and its part of
        the configuration space where the path never reaches the robot (True); False takes
        it unchecked, as before 2026-12-17: the robot finds its way closed at once and bans
        it for good, one candidate a step.
    view_pockets : bool
        View stands also for the frontier of free pockets of the configuration space that
        no robot's part holds (a room behind a gap narrower than the body: no path leads
        there either); False serves only frontier cells inside the configuration space's
        obstacles, as before 2026-12-17 (Willow at 20,000 steps: 99.55 / 99.29 % on seeds
        0 / 1 against 99.64 / 99.83 %; every other run the same episode).
    view_last, last_every : bool, int
        The last resort of a robot with no frontier cell and no view stand to go to: the
        nearest stand (in its part of the configuration space, within 0.9 of the team's
        shortest sensor range) whose ray to any unexplored cell next to seen free space
        crosses no cell more likely wall than free, never-seen cells included; made for
        the team every ``last_every`` steps.  Without it (as before the flag) Willow stalled
        at 99.64 / 99.83 % on seeds 0 / 1, no robot with a target; with it both are done,
        at 18,084 / 18,917 steps.
    """

    def __init__(self, env, *, gain: float = 1.0, u_min: float = 0.15, commit_steps: int = 150,
                 stuck_steps: int = 40, stuck_distance: float = 0.1, claim_radius: float = 1.5,
                 margin: float = 0.05, blacklist_radius: float = 0.5, pressed_ratio: float = 0.3,
                 pressed_steps: int = 10, lookahead: float = 0.35, field_slack: float = 1.0,
                 travel_slack: float = 1.5, view_steps: int = 30, retry_steps: int = 600,
                 view_reach: float = 3.0, view_always: bool = True, view_strict: bool = True,
                 own_checked: bool = True, view_pockets: bool = True, view_last: bool = True,
                 last_every: int = 20) -> None:
        s = env.scenario
        self.scenario = s
        self.agents = list(env.possible_agents)
        self.team = [a for i, a in enumerate(self.agents) if i not in s.external]
        self.exploration = s.task == "exploration"
        grid = env.grid
        self.shape = grid.shape
        self.h = float(grid.resolution)
        self._source = env
        self._known_free = None
        self.planner = None
        self._attach()
        # layouts without the whole-grid maps: read them from env.state() (privileged)
        self._env = env if s.obs_layout != "global" else None
        self._n_cells = int(grid.shape[0] * grid.shape[1])
        self.max_linear = np.asarray(env.max_linear, float)
        self.max_angular = np.asarray(env.max_angular, float)
        self.guard = WallGuard(grid.shape, grid.resolution, env.body_radius)
        self.stop = TeammateStop(len(self.agents), env.body_radius)
        self.gain, self.u_min = float(gain), float(u_min)
        self.commit_steps, self.stuck_steps = int(commit_steps), int(stuck_steps)
        self.stuck_distance, self.claim_radius = float(stuck_distance), float(claim_radius)
        self.blacklist_radius = float(blacklist_radius)
        r = int(np.ceil(self.claim_radius / self.h))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        inside = (di * self.h) ** 2 + (dj * self.h) ** 2 < self.claim_radius ** 2
        self._claim_disc = (di[inside], dj[inside])
        self.pressed_ratio, self.pressed_steps = float(pressed_ratio), int(pressed_steps)
        self.field_slack = float(field_slack)
        self.travel_slack, self.view_steps = float(travel_slack), int(view_steps)
        self.retry_steps = int(retry_steps)
        self.view_reach = float(view_reach)
        self.view_always = bool(view_always)
        self.own_checked = bool(own_checked)
        self.view_pockets = bool(view_pockets)
        self.view_last, self.last_every = bool(view_last), int(last_every)
        # the last resort's stands: within 0.9 of the shortest sensor range of the team
        self._last_reach = 0.9 * float(min(s.radii()))
        self._last_offsets = _view_geometry(self._last_reach, self.h)[1]
        self._ray_buf = np.empty(max_cells(grid.shape), np.int64)
        self._sight_limit = 0.49 if view_strict else 0.5
        self._sight, self._view_offsets = _view_geometry(self.view_reach, self.h)
        self.dt = float(getattr(env, "control_dt", 0.1))  # the env's static description
        self.cspace = ConfigurationSpace(grid.shape, grid.resolution, env.body_radius, margin=margin,
                                         lookahead=lookahead)
        self.reset()

    def _attach(self) -> None:
        """The planner for the env's current map: the env's own (``env.planner``) when it
        computes the same geometry, so its one-entry cache holds the step's tessellation the
        env made for its reward; else one of the policy's.  A procedural scenario's reset may
        bring a new map (coverage: new known free cells) and a new planner."""
        env, s = self._source, self.scenario
        grid = env.grid
        free = None if self.exploration else np.asarray(grid.free)
        shared = getattr(env, "planner", None)
        if self.planner is not None and shared is self.planner:
            return
        if (self.planner is not None and shared is None and
                (self.exploration or np.array_equal(free, self._known_free))):
            return
        self._known_free = None if free is None else free.copy()
        planner = TeamPlanner(grid.shape, grid.resolution, grid.origin, task=s.task,
                              free=self._known_free, radii=s.radii(), tau=s.tau,
                              eps_phi=s.eps_phi, eps_zeta=s.eps_zeta,
                              occupied_threshold=s.occupied_threshold)
        self.planner = shared if planner.compatible(shared) else planner

    def reset(self) -> None:
        """Forget the episode's state (call after ``env.reset``; a procedural scenario's new
        map is taken up here)."""
        self._attach()
        self._robots = {a: _Robot() for a in self.agents}
        self._t = 0
        self.stop.reset()
        self.last_geometry: TeamGeometry | None = None
        self._last = None  # the last resort's stands and the step they were made (_last_views)

    # ------------------------------------------------------------------ the step
    def __call__(self, observations: dict) -> dict:
        """Actions for the team's agents present in ``observations`` (external robots excluded)."""
        if not observations:
            return {}
        ent, occ, poses = self._read(observations)
        positions = poses[:, :2]
        geo = self.planner(positions, ent, occ) if self.exploration else self.planner(positions)
        self.last_geometry = geo
        self._t += 1
        actions = {}
        self._frontier_cache = None  # this step's frontier grid, made at its first retarget
        self._maps = (ent, occ)
        self._unexplored = None  # per robot: cells of its cell still above tau, made when first asked
        self._views = None  # this step's view points, made when no frontier cell is reachable
        for a in self.team:
            if a not in observations:
                continue
            k = self.agents.index(a)
            pose = poses[k].astype(float)
            p = geo.positions[k]
            rob = self._robots[a]
            rob.history.append(p.copy())
            u = geo.velocity[k]
            if self.exploration:
                v_chart = self._explore(a, k, rob, geo, u, p, occ)
            else:
                v_chart = self._cover(k, rob, geo, u, p, occ)
            others = np.delete(geo.positions, k, axis=0)
            law = self._law(u, k) if rob.hold else v_chart  # a standing robot: is the law still pressing?
            wanted = float(np.linalg.norm(law))
            guarded = self.guard.apply(law, p, occ, others)
            v_chart = np.zeros(2) if rob.hold else guarded
            # the law pressing into a wall (density behind it that no robot can reach)
            pressed = (rob.mode == "lloyd" and wanted > 0.05
                       and float(np.linalg.norm(guarded)) < self.pressed_ratio * wanted)
            rob.pressed = rob.pressed + 1 if pressed else 0
            wedged = self.guard.touching_ahead(p, float(pose[2]) - self.planner.origin[2], occ)
            actions[a] = drive_action(self.planner.to_world(v_chart, vector=True), pose, self.max_linear[k],
                                      self.max_angular[k], stop=self.stop, k=k,
                                      others=np.delete(positions, k, axis=0), wall_ahead=wedged)
        return actions

    def _read(self, observations: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The team's entropy / ln 2 and occupancy grids and every robot's pose ``(n, 3)``:
        from the observations in the ``global`` layout, else from ``env.state()`` (the same
        float32 values: a centralised, privileged reference)."""
        if self._env is None:
            any_obs = next(iter(observations.values()))
            maps = any_obs["maps"]
            poses = np.zeros((len(self.agents), 3), np.float32)
            poses[:, :2] = any_obs["positions"]
            for a, o in observations.items():
                poses[self.agents.index(a), 2] = o["pose"][2]
            return maps[..., 0], maps[..., 1], poses
        st = self._env.state()
        n = self._n_cells
        return (st[:n].reshape(self.shape), st[n:2 * n].reshape(self.shape),
                st[2 * n:].reshape(len(self.agents), 3))

    def _law(self, u: np.ndarray, k: int) -> np.ndarray:
        v = self.gain * np.asarray(u, float)
        speed = float(np.linalg.norm(v))
        cap = self.max_linear[k]
        return v * (cap / speed) if speed > cap else v

    # ------------------------------------------------------------------ coverage
    def _cover(self, k, rob: _Robot, geo: TeamGeometry, u, p, occ) -> np.ndarray:
        """The law; a robot it presses into a wall (its cell reaches round the wall, and
        the mean first-edge direction points into it) drives along the map to the reachable
        vertex of its cell nearest the law's goal ``p + u``, then hands back to the law."""
        if rob.mode == "goto":
            reached = float(np.linalg.norm(self.cspace.base.coords[rob.target] - p)) < 0.2
            if reached or self._t >= rob.until or self._stuck(rob):
                rob.mode = "lloyd"
                rob.pressed = 0
                rob.history.clear()
            else:
                rob.field_age += 1
                if rob.field_age > 25:
                    self._plan(rob, p, occ, geo)
                self._reachable(rob, p, occ, geo)  # sweeps the field again if the robot left it
                return self._descend(rob, p, k)
        if rob.pressed >= self.pressed_steps:
            self._nav_space(occ, geo)                  # brings the configuration space to this step
            cells = np.ravel_multi_index(geo.space.cells.T, self.shape)  # the vertices as grid cells
            ok = (geo.tess.owner == k) & self.cspace.clear[cells]
            if ok.any():
                d = np.linalg.norm(geo.space.coords - (p + u), axis=1)
                rob.target = rob.watch = int(cells[np.argmin(np.where(ok, d, np.inf))])
                self._plan(rob, p, occ, geo)
                rob.mode = "goto"
                rob.until = self._t + self.commit_steps
                rob.history.clear()
                return self._descend(rob, p, k)
        return self._law(u, k)

    # ------------------------------------------------------------------ exploration
    def _frontier(self) -> np.ndarray:
        """This step's unexplored cells next to explored free space (:func:`frontier_cells`),
        computed at the step's first retarget and shared by the team."""
        if self._frontier_cache is None:
            ent, occ = self._maps
            self._frontier_cache = frontier_cells(ent * LN2, occ, self.scenario.tau,
                                                  self.scenario.occupied_threshold)
        return self._frontier_cache

    def _stuck(self, rob: _Robot) -> bool:
        if len(rob.history) < rob.history.maxlen:
            return False
        return float(np.linalg.norm(rob.history[-1] - rob.history[0])) < self.stuck_distance

    def _unexplored_in_cell(self, geo: TeamGeometry, k: int) -> bool:
        """Whether robot ``k``'s cell still has cells with entropy at least ``tau`` (one pass
        for the team, made the first time a step asks: only robots whose law vanished do)."""
        if self._unexplored is None:
            owner = geo.tess.owner
            self._unexplored = np.bincount(owner[(geo.entropy >= self.scenario.tau) & (owner >= 0)],
                                           minlength=len(self.agents))
        return bool(self._unexplored[k] > 0)

    def _explore(self, a, k, rob: _Robot, geo: TeamGeometry, u, p, occ) -> np.ndarray:
        tau = self.scenario.tau
        stuck = self._stuck(rob)
        rob.hold = False
        if rob.mode == "lloyd":
            vanished = float(np.linalg.norm(u)) < self.u_min and self._unexplored_in_cell(geo, k)
            if vanished or stuck or rob.pressed >= self.pressed_steps:
                rob.until = self._t + self.commit_steps
                if self._retarget(a, k, rob, geo, p, occ):
                    rob.mode = "goto"
                    rob.history.clear()
            if rob.mode == "lloyd":
                # pressed into a wall with no frontier to go to: stand rather than push
                rob.hold = rob.pressed >= self.pressed_steps
                return self._law(u, k)
        # goto: follow the target's distance field
        if stuck:
            self._blacklist(rob, geo)
            rob.history.clear()
            if not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        elif geo.entropy[rob.watch] < tau:  # seen: next target, or back to the law
            if self._t >= rob.until or not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        elif self._t >= rob.until:  # not seen in the time its path needed: not for a while
            self._blacklist(rob, geo, self.retry_steps)
            rob.mode = "lloyd"
            return self._law(u, k)
        rob.field_age += 1
        if rob.field_age > 40:  # walls seen since: refresh the path
            self._plan(rob, p, occ, geo)
        if not self._reachable(rob, p, occ, geo):  # the target or the way there got walled off
            self._blacklist(rob, geo)
            if not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        return self._descend(rob, p, k)

    def _near(self, p) -> np.ndarray:
        """Vertices of the robot's cell and its neighbours (3 x 3, clipped to the grid)."""
        ci, cj = self.cspace.cell(p)
        nx, ny = self.shape
        i = np.arange(max(ci - 1, 0), min(ci + 2, nx))
        j = np.arange(max(cj - 1, 0), min(cj + 2, ny))
        return (i[:, None] * ny + j[None, :]).ravel()

    def _reachable(self, rob: _Robot, p, occ, geo: TeamGeometry) -> bool:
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

    def _blacklist(self, rob: _Robot, geo: TeamGeometry, steps: int | None = None) -> None:
        """No target within ``blacklist_radius`` of the current one: for ``steps`` steps, or
        for good (``None``)."""
        c = self.cspace.base.coords
        near = np.linalg.norm(c - c[rob.watch], axis=1) < self.blacklist_radius
        until = np.iinfo(np.int64).max if steps is None else self._t + int(steps)
        if rob.blacklist is None:
            rob.blacklist = np.zeros(len(c), np.int64)
        rob.blacklist[near] = np.maximum(rob.blacklist[near], until)

    def _retarget(self, a, k, rob: _Robot, geo: TeamGeometry, p, occ) -> bool:
        """Pick the nearest reachable frontier cell, not blacklisted, away from targets
        teammates claimed; plan the path there.  False when there is none.

        Its own cell's candidates come first, ranked by the team tessellation's distances
        (already computed this step); only when its cell has none does a sweep from the
        robot rank the rest (metres along the configuration space)."""
        nav = self._nav_space(occ, geo)
        allowed = np.ones(nav.blocked.shape, bool) if rob.blacklist is None else rob.blacklist <= self._t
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
        best, planned = -1, False
        if self.own_checked:
            best, planned = self._own_candidate(rob, own, cand, geo, p, occ)
        elif own.any():
            best = _nearest(np.where(own, geo.tess.distance, np.inf))
        watch = best
        stands_ranked = False
        if best < 0 and cand.any():  # the nearest candidate (the sweep stops there) ...
            goal = cand
            if self.view_always:  # ... or the nearest stand that sees one
                stand, watch_of = self._view_points(nav, occ, allowed, geo.positions)
                if stand is not None:
                    goal = cand | _stand_mask(stand, claimed)
                    stands_ranked = True
            best = watch = _nearest(np.where(goal, self.cspace.distance_from(nav, p, toward=goal)[0], np.inf))
            if best >= 0 and not cand[best]:
                watch = int(watch_of[np.flatnonzero(stand == best)[0]])
        if best < 0 and not stands_ranked:  # none the robot can reach: a place it can reach that sees one
            stand, watch_of = self._view_points(nav, occ, allowed, geo.positions)
            if stand is not None:
                best, watch = self._nearest_stand(nav, p, stand, watch_of, claimed)
        if best < 0 and self.view_last:  # nothing at all: any unexplored cell a reachable stand may see
            stand, watch_of = self._last_views(nav, occ, geo.positions)
            if stand is not None:
                ok = allowed[watch_of]
                if ok.any():
                    best, watch = self._nearest_stand(nav, p, stand[ok], watch_of[ok], claimed)
        if best < 0:
            return False
        rob.target, rob.watch = best, watch
        if not planned:
            self._plan(rob, p, occ, geo)
        rob.until = max(rob.until, self._t + self._travel_steps(rob, p, k))
        return True

    def _own_candidate(self, rob: _Robot, own, cand, geo: TeamGeometry, p, occ) -> tuple[int, bool]:
        """The best own-cell candidate by the tessellation's distance whose path reaches the
        robot, planned: ``(vertex, True)``, or ``(-1, False)``.  The tessellation's distances
        run through space the configuration space may close: where a candidate's field never
        reaches the robot, it and every candidate that field reached (the same part) are
        dropped from ``own`` and ``cand`` (in place) and the next is tried."""
        while own.any():
            best = _nearest(np.where(own, geo.tess.distance, np.inf))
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

    def _nearest_stand(self, nav, p, stand, watch_of, claimed) -> tuple[int, int]:
        """The stand nearest the robot along the configuration space, teammates' claims
        avoided unless only they are left, and the cell it watches: ``(stand, watch)``, or
        ``(-1, -1)`` where none is reachable."""
        mask = _stand_mask(stand, claimed)
        best = _nearest(np.where(mask, self.cspace.distance_from(nav, p, toward=mask)[0], np.inf))
        if best < 0:
            return -1, -1
        return best, int(watch_of[np.flatnonzero(stand == best)[0]])

    def _our_parts(self, nav, positions) -> np.ndarray:
        """Bool grid: the configuration space's free cells in a part (4-connected) that a
        robot stands in."""
        part, _ = ndimage.label(~nav.blocked.reshape(self.shape))
        ours = np.zeros(int(part.max()) + 1, bool)
        for p in positions:
            ours[part[self.cspace.cell(p)]] = True
        ours[0] = False
        return ours[part]

    def _last_views(self, nav, occ, positions):
        """The last resort, for a robot with no frontier cell and no view stand to go to:
        every unexplored cell not more likely wall than free that is, or touches (8
        neighbours), a cell seen more likely free, paired with the nearest stand within
        ``0.9`` of the team's shortest sensor range, in a part a robot stands in, whose
        segment to the cell's centre or to a point a tenth inside one of its corners
        crosses no cell more likely wall than free (the lidar's ray walker; never-seen
        cells may be crossed: nothing else is left).  ``(stands, watched)``, bans not
        applied (the caller filters its own), or ``(None, None)``.

        Made for the team at most every ``last_every`` steps (25 ms on Willow at 0.2 m
        with 2,700 such cells; robots with nothing to do ask every step) and, between,
        less the cells explored since."""
        t = self._t
        if self._last is None or t - self._last[0] >= self.last_every:
            self._last = (t, *self._last_views_now(nav, occ, positions))
        _, stand, watched = self._last
        if stand is None:
            return None, None
        ent = self._maps[0].ravel()
        left = ent[watched] * LN2 >= self.scenario.tau
        return (stand[left], watched[left]) if left.any() else (None, None)

    def _last_views_now(self, nav, occ, positions):
        ent, _ = self._maps
        passable = occ <= 0.5
        cand = (ent * LN2 >= self.scenario.tau) & passable
        cand &= ndimage.binary_dilation(occ < 0.5, structure=np.ones((3, 3), bool))
        fi, fj = np.nonzero(cand)
        if fi.size == 0:
            return None, None
        usable = self._our_parts(nav, positions)
        di, dj = self._last_offsets
        out = np.full((fi.size, 2), -1, np.int64)
        _nearest_view_rays(fi.astype(np.int64), fj.astype(np.int64), di, dj, usable, passable,
                           self._last_reach / self.h, self._ray_buf, out)
        got = out[:, 0] >= 0
        if not got.any():
            return None, None
        ny = self.shape[1]
        return out[got, 0] * ny + out[got, 1], fi[got] * ny + fj[got]

    def _view_points(self, nav, occ, allowed, positions):
        """Frontier cells inside the configuration space's obstacles (narrow gaps, next to
        walls), and with ``view_pockets`` in free pockets no robot's part holds, paired with
        a free configuration within ``view_reach`` that sees them (with ``view_strict``, only
        cells seen more likely free than not on the straight line): ``(stands, watched)``
        vertex arrays, or ``(None, None)``.  Once per step.

        The nearest free configuration is tried first.  Where it does not see the cell, or
        lies in a part of the configuration space no robot stands in (a pocket behind the
        gap), the nearest one within ``view_reach`` that does and that a robot's part holds
        is taken instead (``_nearest_view``, compiled)."""
        if self._views is not None:
            return self._views
        self._views = (None, None)
        if nav.blocked.all():
            return self._views
        ny = self.shape[1]
        blocked = nav.blocked.reshape(self.shape)
        ours = self._our_parts(nav, positions)  # the parts of the configuration space the robots stand in
        out_of_reach = nav.blocked
        if self.view_pockets:  # free pockets no robot's part holds: no path leads there either
            out_of_reach = nav.blocked | ~ours.ravel()
        f = np.flatnonzero(self._frontier().ravel() & out_of_reach & allowed)
        if f.size == 0:
            return self._views
        dist, (si, sj) = ndimage.distance_transform_edt(blocked, return_indices=True)
        fi, fj = f // ny, f % ny
        keep = dist[fi, fj] * self.h <= self.view_reach
        fi, fj, f = fi[keep], fj[keep], f[keep]
        si, sj = si[fi, fj], sj[fi, fj]
        s = self._sight
        seen = np.empty(f.size, bool)
        _sees_each(si, sj, fi, fj, occ, s, self._sight_limit, seen)  # the line's cells (_sees)
        usable = seen & ours[si, sj]
        retry = np.flatnonzero(~usable)
        if retry.size:
            di, dj = self._view_offsets
            out = np.full((retry.size, 2), -1, np.int64)
            _nearest_view(fi[retry], fj[retry], di, dj, ours, occ, s, self._sight_limit, out)
            got = out[:, 0] >= 0
            si[retry[got]], sj[retry[got]] = out[got, 0], out[got, 1]
            seen[retry[got]] = True
        if seen.any():
            self._views = ((si * ny + sj)[seen], f[seen])
        return self._views

    def _travel_steps(self, rob: _Robot, p, k) -> int:
        """Steps to drive the planned path to the target (``travel_slack`` times its length
        at top speed) plus ``view_steps``: a commitment shorter than the way there makes the
        robot turn back to the law half way and come again (a swing of hundreds of steps)."""
        if rob.to_target is None:
            return 0
        d = rob.to_target[self._near(p)]
        d = float(d[np.isfinite(d)].min()) if np.isfinite(d).any() else 0.0
        return int(math.ceil(self.travel_slack * d / (self.max_linear[k] * self.dt))) + self.view_steps

    def _nav_space(self, occ, geo: TeamGeometry):
        """The configuration space of this step (cells farther than the robot's radius plus
        ``margin`` from every seen wall cell's square; the discs round the robots open)."""
        return self.cspace.space(occ, geo.positions, self.scenario.occupied_threshold, key=self._t)

    def _plan(self, rob: _Robot, p, occ, geo: TeamGeometry) -> None:
        """The target's distance field, swept until the robot and ``field_slack`` beyond."""
        nav = self._nav_space(occ, geo)
        rob.to_target, rob.reach = None, np.inf
        if not nav.blocked[rob.target]:
            rob.to_target, rob.reach = self.cspace.distance_from(
                nav, self.cspace.base.coords[rob.target], toward=self._near(p), slack=self.field_slack)
        rob.field_age = 0

    def _descend(self, rob: _Robot, p, k) -> np.ndarray:
        """Velocity towards a carrot on the path to the target (:func:`carrot`)."""
        if rob.to_target is None:
            return np.zeros(2)
        return carrot(rob.to_target, p, self.cspace, self.cspace.base.coords[rob.target], self.max_linear[k])


def _nearest(score: np.ndarray) -> int:
    """The vertex of the smallest finite ``score``, or -1 where none is finite."""
    best = int(np.argmin(score))
    return best if np.isfinite(score[best]) else -1


def _stand_mask(stand: np.ndarray, claimed: np.ndarray) -> np.ndarray:
    """Per vertex, the view stands ``stand``, less those teammates claimed unless that
    leaves none."""
    mask = np.zeros(claimed.shape, bool)
    mask[stand] = True
    if (mask & ~claimed).any():
        mask &= ~claimed
    return mask


def _view_geometry(reach: float, h: float):
    """The fractions along a line of sight at which its cells are tested (ends excluded),
    and the cell offsets within ``reach``, nearest first (ties: row-major)."""
    r = int(math.ceil(reach / h))
    sight = np.linspace(0.0, 1.0, 2 * r + 2)[1:-1]
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    di, dj = di.ravel(), dj.ravel()
    d2 = di * di + dj * dj
    keep = np.sqrt(d2.astype(np.float64)) * h <= reach
    di, dj, d2 = di[keep], dj[keep], d2[keep]
    order = np.lexsort((dj, di, d2))
    return sight, (di[order].astype(np.int64), dj[order].astype(np.int64))


@njit(cache=True, nogil=True, inline="always")
def _sees(i, j, a, b, occ, s, lim):  # pragma: no cover - jit
    """Whether cell ``(i, j)`` sees cell ``(a, b)``: no cell with ``occ > lim`` on the
    straight line between their centres at the fractions ``s``, ``(a, b)`` itself excepted
    (``lim`` 0.5: only cells more likely wall than free block; 0.49, ``view_strict``: a
    never-seen cell, 0.5, blocks too)."""
    for t in range(s.shape[0]):
        li = np.int64(np.rint(i + (a - i) * s[t]))
        lj = np.int64(np.rint(j + (b - j) * s[t]))
        if (li != a or lj != b) and occ[li, lj] > lim:
            return False
    return True


@njit(cache=True, nogil=True)
def _sees_each(si, sj, fi, fj, occ, s, lim, out):  # pragma: no cover - jit
    """``out[m]``: whether ``(si[m], sj[m])`` sees ``(fi[m], fj[m])`` (:func:`_sees`)."""
    for m in range(fi.shape[0]):
        out[m] = _sees(si[m], sj[m], fi[m], fj[m], occ, s, lim)


@njit(cache=True, nogil=True)
def _nearest_view(fi, fj, di, dj, usable, occ, s, lim, out):  # pragma: no cover - jit
    """For each frontier cell ``(fi, fj)``: the first cell at the offsets ``(di, dj)``
    (nearest first) that is ``usable`` and sees it (:func:`_sees`); ``out`` gets its
    ``(i, j)`` or stays ``-1``."""
    nx, ny = usable.shape
    for m in range(fi.shape[0]):
        a, b = fi[m], fj[m]
        for q in range(di.shape[0]):
            i, j = a + di[q], b + dj[q]
            if i < 0 or i >= nx or j < 0 or j >= ny or not usable[i, j]:
                continue
            if _sees(i, j, a, b, occ, s, lim):
                out[m, 0] = i
                out[m, 1] = j
                break


@njit(cache=True, nogil=True)
def _nearest_view_rays(fi, fj, di, dj, usable, passable, rc, buf, out):  # pragma: no cover - jit
    """For each cell ``(fi, fj)``: the first ``usable`` cell at the offsets ``(di, dj)``
    (nearest first) that sees it across ``passable`` cells within ``rc`` cells
    (:func:`~coverage_env.exploration.raycast.sees_cell`); ``out`` gets its ``(i, j)`` or
    stays ``-1``."""
    nx, ny = usable.shape
    flat = passable.ravel()
    r2 = rc * rc
    for m in range(fi.shape[0]):
        a, b = fi[m], fj[m]
        for q in range(di.shape[0]):
            i, j = a + di[q], b + dj[q]
            if i < 0 or i >= nx or j < 0 or j >= ny or not usable[i, j]:
                continue
            if sees_cell(i, j, a, b, flat, nx, ny, r2, buf):
                out[m, 0] = i
                out[m, 1] = j
                break
