"""The reference policy's step: the law, the switch to the fallback and back, the drive.

:class:`GeodesicLloydPolicy` (overview in :mod:`coverage_env.policies.lloyd`) builds on
:class:`~coverage_env.policies.base.TeamPolicy` (the read, the wall guard, the drive) and
takes its fallback's targets from :class:`~.targets.FallbackTargets` and its view stands
from :class:`~.stands.ViewStands`.  Here: the planner it shares with the env, the law
(:meth:`GeodesicLloydPolicy._law`), each robot's mode machine (exploration:
:meth:`GeodesicLloydPolicy._explore`; coverage: :meth:`GeodesicLloydPolicy._cover`) and the
modes it reports (:attr:`GeodesicLloydPolicy.modes`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ...exploration.raycast import max_cells
from ...tasks import TeamGeometry, TeamPlanner
from ..base import TeamPolicy
from .config import LloydConfig
from .sight import view_geometry
from .stands import ViewStands
from .targets import FallbackTargets

__all__ = ["GeodesicLloydPolicy", "MODES"]

#: the values :attr:`GeodesicLloydPolicy.modes` takes (what drives a robot on a step)
MODES = ("law", "stand", "goto:own", "goto:frontier", "goto:view", "goto:last_resort", "goto:wall")


_DEFAULT = LloydConfig()  # frozen: one shared default is safe


@dataclass
class _Robot:
    history: deque                 # the last stuck_steps positions
    mode: str = "lloyd"            # "lloyd" or "goto"
    kind: str = ""                 # goto: "own", "frontier", "view", "last_resort" or "wall"
    target: int = -1               # vertex
    watch: int = -1                # the frontier cell it goes to see (the target, or one near it)
    to_target: np.ndarray | None = None  # distance to the target per vertex
    reach: float = np.inf          # to_target is exact below this (inf beyond: not swept)
    field_age: int = 0
    until: int = 0                 # step at which the commitment ends
    blacklist: np.ndarray | None = None  # per vertex, the step until which it is no target
    hold: bool = False             # nothing to go to and the law presses into a wall: stand
    pressed: int = 0               # steps in a row the wall guard cancelled most of the law


class GeodesicLloydPolicy(FallbackTargets, ViewStands, TeamPolicy):
    """The geodesic-Lloyd reference policy (see :mod:`coverage_env.policies.lloyd`).

    Parameters
    ----------
    env : CoverageParallelEnv
        Read for its static description only (``scenario``, ``grid`` geometry, robot
        limits, ``body_radius``, ``control_dt``, and the env's ``planner`` it shares); the
        policy works from the observations it is given (``env.state()`` in the layouts
        without the whole-grid maps).
    config : LloydConfig, optional
        The parameters (default ``LloydConfig()``, shown in the signature so that a changed
        default shows in it; every field is documented there).
    **overrides
        Fields of ``config`` to replace (``GeodesicLloydPolicy(env, gain=0.5)``); an unknown
        name is a ``TypeError``.

    Attributes
    ----------
    config : LloydConfig
    modes : dict of str to str
        What drove each team robot present in the last call's observations, updated every
        call (external robots never appear):

        - ``"law"`` -- the paper's control law (eq. 9), through the wall guard;
        - ``"stand"`` -- exploration, nothing to go to and the law presses into a wall: it
          stands (the law is checked again every step);
        - ``"goto:own"`` -- the fallback, heading for a frontier cell of its own cell;
        - ``"goto:frontier"`` -- the fallback, for the nearest frontier cell it can reach;
        - ``"goto:view"`` -- the fallback, for a view stand that sees a frontier cell it
          cannot reach;
        - ``"goto:last_resort"`` -- the fallback, for a stand whose ray to an unexplored
          cell may cross never-seen cells (nothing else left);
        - ``"goto:wall"`` -- coverage: the law pressed it into a wall; it drives along the
          map to the vertex of its cell nearest the law's goal.

        Empty after :meth:`reset`.  The values are :data:`MODES`.
    last_geometry : TeamGeometry or None
        The tessellation of the last call.
    """

    def __init__(self, env, config: LloydConfig = _DEFAULT, **overrides) -> None:
        if config is None:
            config = LloydConfig()
        elif not isinstance(config, LloydConfig):
            raise TypeError(f"config must be a LloydConfig, got {type(config).__name__}")
        c = self.config = config.replace(**overrides)
        super().__init__(env, margin=c.margin, lookahead=c.lookahead)
        s = self.scenario
        self._source = env
        self.planner = None
        self._attach()
        r = int(np.ceil(c.claim_radius / self.h))
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        inside = (di * self.h) ** 2 + (dj * self.h) ** 2 < c.claim_radius ** 2
        self._claim_disc = (di[inside], dj[inside])
        # the last resort's stands: within last_reach of the shortest sensor range of the team
        self._last_reach = c.last_reach * float(min(s.radii()))
        self._last_offsets = view_geometry(self._last_reach, self.h)[1]
        self._ray_buf = np.empty(max_cells(self.shape), np.int64)
        self._sight, self._view_offsets = view_geometry(c.view_reach, self.h)
        self.dt = float(getattr(env, "control_dt", 0.1))  # the env's static description
        self.reset()

    def _attach(self) -> None:
        """The planner for the env's current map: the env's own (``env.planner``) when it
        computes the same geometry, so its one-entry cache holds the step's tessellation the
        env made for its reward; else one of the policy's.  A procedural scenario's reset may
        bring a new map (coverage: new known free cells) and a new planner."""
        env, s = self._source, self.scenario
        shared = getattr(env, "planner", None)
        if isinstance(shared, TeamPlanner) and shared.serves(s, env.grid):
            self.planner = shared
        elif self.planner is None or not self.planner.serves(s, env.grid):
            self.planner = TeamPlanner.for_scenario(s, env.grid)
        self.frames = self.planner  # the planner's chart is the policy's (a GridFrame)

    def reset(self, seed: int | None = None) -> None:
        """Forget the episode's state (call after ``env.reset``; a procedural scenario's new
        map is taken up here).  ``seed`` is unused (the policy is deterministic)."""
        super().reset()
        self._attach()
        n = self.config.stuck_steps
        self._robots = {a: _Robot(history=deque(maxlen=n)) for a in self.agents}
        self.modes: dict[str, str] = {}
        self.last_geometry: TeamGeometry | None = None
        self._last = None  # the last resort's stands and the step they were made (_last_views)

    # ------------------------------------------------------------------ the step
    def act(self, observations, ent, occ, chart) -> dict:
        """Actions for the team's agents present in ``observations`` (external robots
        excluded); ``modes`` says what drove each."""
        poses = self.poses
        positions = poses[:, :2]
        geo = self.planner(positions, ent, occ) if self.exploration else self.planner(positions)
        self.last_geometry = geo
        actions = {}
        modes = {}
        self._frontier_cache = None  # this step's frontier grid, made at its first retarget
        self._maps = (ent, occ)
        self._unexplored = None  # per robot: cells of its cell still above tau, made when first asked
        self._views = None  # this step's view points, made when no frontier cell is reachable
        c = self.config
        for a in self.team:
            if a not in observations:
                continue
            k = self.index[a]
            pose = poses[k].astype(float)
            p = geo.positions[k]
            rob = self._robots[a]
            rob.history.append(p.copy())
            u = geo.velocity[k]
            if self.exploration:
                v_chart = self._explore(a, k, rob, geo, u, p, occ)
            else:
                v_chart = self._cover(k, rob, geo, u, p, occ)
            law = self._law(u, k) if rob.hold else v_chart  # a standing robot: is the law still pressing?
            wanted = float(np.linalg.norm(law))
            guarded = self.guarded(k, law, p, occ, geo.positions)
            v_chart = np.zeros(2) if rob.hold else guarded
            # the law pressing into a wall (density behind it that no robot can reach)
            pressed = (rob.mode == "lloyd" and wanted > c.pressed_speed
                       and float(np.linalg.norm(guarded)) < c.pressed_ratio * wanted)
            rob.pressed = rob.pressed + 1 if pressed else 0
            actions[a] = self.command(k, v_chart, p, pose, occ, np.delete(positions, k, axis=0))
            modes[a] = "stand" if rob.hold else ("goto:" + rob.kind if rob.mode == "goto" else "law")
        self.modes = modes
        return actions

    def _law(self, u: np.ndarray, k: int) -> np.ndarray:
        """Eq. 9's step ``u`` times ``gain``, capped at robot ``k``'s top speed."""
        v = self.config.gain * np.asarray(u, float)
        speed = float(np.linalg.norm(v))
        cap = self.max_linear[k]
        return v * (cap / speed) if speed > cap else v

    def _stuck(self, rob: _Robot) -> bool:
        """Whether the robot moved less than ``stuck_distance`` over a full history window."""
        if len(rob.history) < rob.history.maxlen:
            return False
        return float(np.linalg.norm(rob.history[-1] - rob.history[0])) < self.config.stuck_distance

    # ------------------------------------------------------------------ coverage
    def _cover(self, k, rob: _Robot, geo: TeamGeometry, u, p, occ) -> np.ndarray:
        """The law; a robot it presses into a wall (its cell reaches round the wall, and
        the mean first-edge direction points into it) drives along the map to the reachable
        vertex of its cell nearest the law's goal ``p + u`` (``goto:wall``), then hands back
        to the law."""
        c = self.config
        if rob.mode == "goto":
            reached = float(np.linalg.norm(self.cspace.base.coords[rob.target] - p)) < c.wall_reached
            if reached or self.t >= rob.until or self._stuck(rob):
                rob.mode = "lloyd"
                rob.pressed = 0
                rob.history.clear()
            else:
                rob.field_age += 1
                if rob.field_age > c.wall_refresh_steps:
                    self._plan(rob, p, occ, geo)
                self._reachable(rob, p, occ, geo)  # sweeps the field again if the robot left it
                return self._descend(rob, p, k)
        if rob.pressed >= c.pressed_steps:
            self._nav_space(occ, geo)                  # brings the configuration space to this step
            cells = np.ravel_multi_index(geo.space.cells.T, self.shape)  # the vertices as grid cells
            ok = (geo.tess.owner == k) & self.cspace.clear[cells]
            if ok.any():
                d = np.linalg.norm(geo.space.coords - (p + u), axis=1)
                rob.target = rob.watch = int(cells[np.argmin(np.where(ok, d, np.inf))])
                self._plan(rob, p, occ, geo)
                rob.mode, rob.kind = "goto", "wall"
                rob.until = self.t + c.commit_steps
                rob.history.clear()
                return self._descend(rob, p, k)
        return self._law(u, k)

    # ------------------------------------------------------------------ exploration
    def _unexplored_in_cell(self, geo: TeamGeometry, k: int) -> bool:
        """Whether robot ``k``'s cell still has cells with entropy at least ``tau`` (one pass
        for the team, made the first time a step asks: only robots whose law vanished do)."""
        if self._unexplored is None:
            owner = geo.tess.owner
            self._unexplored = np.bincount(owner[(geo.entropy >= self.scenario.tau) & (owner >= 0)],
                                           minlength=len(self.agents))
        return bool(self._unexplored[k] > 0)

    def _explore(self, a, k, rob: _Robot, geo: TeamGeometry, u, p, occ) -> np.ndarray:
        """The law until it vanishes in a cell with unexplored cells, the robot is stuck,
        or the wall guard cancelled it ``pressed_steps`` in a row; then a target
        (:meth:`~.targets.FallbackTargets._retarget`) for the commitment, retargeting
        when the watched cell is seen, banning it when the robot gets stuck or the way is
        walled off; back to the law when there is no target left."""
        c = self.config
        tau = self.scenario.tau
        stuck = self._stuck(rob)
        rob.hold = False
        if rob.mode == "lloyd":
            vanished = float(np.linalg.norm(u)) < c.u_min and self._unexplored_in_cell(geo, k)
            if vanished or stuck or rob.pressed >= c.pressed_steps:
                rob.until = self.t + c.commit_steps
                if self._retarget(a, k, rob, geo, p, occ):
                    rob.mode = "goto"
                    rob.history.clear()
            if rob.mode == "lloyd":
                # pressed into a wall with no frontier to go to: stand rather than push
                rob.hold = rob.pressed >= c.pressed_steps
                return self._law(u, k)
        # goto: follow the target's distance field
        if stuck:
            self._blacklist(rob, geo)
            rob.history.clear()
            if not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        elif geo.entropy[rob.watch] < tau:  # seen: next target, or back to the law
            if self.t >= rob.until or not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        elif self.t >= rob.until:  # not seen in the time its path needed: not for a while
            self._blacklist(rob, geo, c.retry_steps)
            rob.mode = "lloyd"
            return self._law(u, k)
        rob.field_age += 1
        if rob.field_age > c.refresh_steps:  # walls seen since: refresh the path
            self._plan(rob, p, occ, geo)
        if not self._reachable(rob, p, occ, geo):  # the target or the way there got walled off
            self._blacklist(rob, geo)
            if not self._retarget(a, k, rob, geo, p, occ):
                rob.mode = "lloyd"
                return self._law(u, k)
        return self._descend(rob, p, k)
