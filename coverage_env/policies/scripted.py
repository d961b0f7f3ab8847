"""A scripted stand-in for the externally driven robot: it keeps one robot inside its room.

The paper's Fig. 10 has a robot driven from outside the team; the scenario
``office_exploration_heterogeneous`` leaves robot 0's action to the caller.  A person can
drive it (``python -m coverage_env.play``); :class:`RoomKeeper` is the scripted driver for
tests and videos: it patrols waypoints within ``radius`` of its start, in the free space
connected to the start (so it stays in the room it starts in), looking around as it goes.
Like a person who knows the building, it reads the env's map of the floor (not the team's
belief); it uses the same drive and wall guard as the reference policy.

Examples
--------
>>> import coverage_env
>>> from coverage_env.policies import RoomKeeper
>>> env = coverage_env.parallel_env("office_exploration_heterogeneous", max_cycles=30)
>>> obs, _ = env.reset(seed=0)
>>> keeper = RoomKeeper(env, robot=0)
>>> keeper.reset(obs)
>>> start = obs["robot_0"]["pose"][:2].copy()
>>> for _ in range(30):
...     act = keeper(obs)
...     rest = {a: [0.0, 0.0] for a in env.agents if a != "robot_0"}
...     obs, *_ = env.step({**act, **rest})
>>> bool(((obs["robot_0"]["pose"][:2] - start) ** 2).sum() ** 0.5 < keeper.radius + 0.3)
True
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..tasks import GridFrame
from .control import WallGuard, drive_action

__all__ = ["RoomKeeper"]


class RoomKeeper:
    """Patrol waypoints near the robot's start, inside the free space connected to it.

    Parameters
    ----------
    env : CoverageParallelEnv
        Its ``grid`` and ``truth_free`` (the floor) and robot limits are read.
    robot : int
        The robot driven.
    radius : float
        Waypoints lie within this distance of the start (m).
    clearance : float
        Minimum distance of a waypoint from walls (m).
    """

    def __init__(self, env, robot: int = 0, *, radius: float = 1.5, clearance: float = 0.45) -> None:
        self.agent = env.possible_agents[robot]
        self.k = int(robot)
        g = env.grid
        self.grid = g
        self.h = float(g.resolution)
        self.free = env.truth_free
        self.radius, self.clearance = float(radius), float(clearance)
        self.planner = GridFrame(g.origin)
        self.guard = WallGuard(g.shape, g.resolution, env.body_radius)
        self.max_linear = float(env.max_linear[robot])
        self.max_angular = float(env.max_angular[robot])
        self._occ = (~self.free).astype(np.float32)
        self.waypoints = np.zeros((0, 2))
        self._i = 0

    def reset(self, observations: dict) -> None:
        """Choose the waypoints around the robot's pose in ``observations``."""
        p = self.planner.to_chart(np.asarray(observations[self.agent]["pose"][:2], float))
        ij = np.floor(p / self.h).astype(int)
        clear = ndimage.distance_transform_edt(self.free) * self.h >= self.clearance
        nx, ny = self.free.shape
        ci, cj = np.meshgrid((np.arange(nx) + 0.5) * self.h, (np.arange(ny) + 0.5) * self.h, indexing="ij")
        disc = (ci - p[0]) ** 2 + (cj - p[1]) ** 2 <= self.radius ** 2
        labels, _ = ndimage.label(self.free & disc)
        room = labels == labels[ij[0], ij[1]] if labels[ij[0], ij[1]] > 0 else disc & self.free
        ok = room & clear
        pts = np.column_stack([ci[ok], cj[ok]])
        if len(pts) == 0:
            self.waypoints = p[None]
        else:  # four far-apart waypoints: the farthest in each quadrant of the disc
            wps = []
            for sx in (1, -1):
                for sy in (1, -1):
                    q = pts[((pts[:, 0] - p[0]) * sx >= 0) & ((pts[:, 1] - p[1]) * sy >= 0)]
                    if len(q):
                        wps.append(q[np.argmax(np.linalg.norm(q - p, axis=1))])
            order = [0, 1, 3, 2][: len(wps)]
            self.waypoints = np.array([wps[i] for i in order if i < len(wps)])
        self._i = 0

    def __call__(self, observations: dict) -> dict:
        """The driven robot's action (``{agent: action}``; empty once it has left)."""
        if self.agent not in observations:
            return {}
        if len(self.waypoints) == 0:
            self.reset(observations)
        pose = np.asarray(observations[self.agent]["pose"], float)
        p = self.planner.to_chart(pose[:2])
        goal = self.waypoints[self._i % len(self.waypoints)]
        step = goal - p
        if np.linalg.norm(step) < 0.25:
            self._i += 1
            step = self.waypoints[self._i % len(self.waypoints)] - p
        n = float(np.linalg.norm(step))
        v = step / n * 0.6 * self.max_linear if n > 1e-9 else np.zeros(2)
        v = self.guard.apply(v, p, self._occ)
        wedged = self.guard.touching_ahead(p, float(pose[2]) - self.planner.origin[2], self._occ)
        return {self.agent: drive_action(self.planner.to_world(v, vector=True), pose, self.max_linear,
                                         self.max_angular, wall_ahead=wedged)}
