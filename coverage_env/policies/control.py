"""Low-level control: a desired planar velocity -> a differential-drive command, and the
safety layer that keeps it off walls, computed from the observed occupancy grid.

Examples
--------
>>> import numpy as np
>>> from coverage_env.policies.control import unicycle_command
>>> v, w = unicycle_command(np.array([0.3, 0.0]), yaw=0.0, max_linear=0.5, max_angular=2.5)
>>> round(v, 3), round(w, 3)                      # straight ahead
(0.3, 0.0)
>>> v, w = unicycle_command(np.array([0.0, 0.3]), yaw=0.0, max_linear=0.5, max_angular=2.5)
>>> round(v, 3), w > 0                            # target to the left: turn on the spot first
(0.0, True)
"""

from __future__ import annotations

import math

import numpy as np

from ..tasks.walls import nearest_points, slide_off, wall_distances, walls_near

__all__ = ["drive_action", "unicycle_command", "teammate_ahead", "TeammateStop", "WallGuard"]


def unicycle_command(v_des: np.ndarray, yaw: float, max_linear: float, max_angular: float, *,
                     heading_gain: float = 3.0, turn_in_place: float = math.radians(60),
                     deadband: float = 0.02) -> tuple[float, float]:
    """Turn-then-drive: ``(v, omega)`` that tracks the world velocity ``v_des`` (m/s).

    The robot turns towards ``v_des`` at ``heading_gain`` times its heading error and drives
    at ``|v_des| cos^2(error)``, not at all while the error exceeds ``turn_in_place``; speeds
    below ``deadband`` are zero (no creeping).
    """
    speed = float(np.hypot(v_des[0], v_des[1]))
    if speed < deadband:
        return 0.0, 0.0
    err = (math.atan2(v_des[1], v_des[0]) - yaw + math.pi) % (2 * math.pi) - math.pi
    omega = max(-max_angular, min(max_angular, heading_gain * err))
    v = 0.0 if abs(err) > turn_in_place else min(max_linear, speed) * math.cos(err) ** 2
    return v, omega


def drive_action(v_world, pose, max_linear: float, max_angular: float, *, stop: "TeammateStop | None" = None,
                 k: int = 0, others=None, wall_ahead: bool = False) -> np.ndarray:
    """The normalised env action ``(v / max_linear, omega / max_angular)`` (float32) that
    tracks the world velocity ``v_world`` by turn-then-drive (:func:`unicycle_command`) from
    ``pose`` ``(x, y, yaw)``; with ``stop`` and the teammates' world positions ``others``, no
    forward drive into a teammate in front (robot ``k``'s wait); with ``wall_ahead``
    (:meth:`WallGuard.touching_ahead`), none at all (it may still turn).  The drive every
    policy of the project shares."""
    v, w = unicycle_command(v_world, float(pose[2]), max_linear, max_angular)
    if wall_ahead:
        v = 0.0
    if stop is not None and others is not None:
        v = stop.apply(k, v, pose, others)
    return np.array([v / max_linear, w / max_angular], np.float32)


def teammate_ahead(pose, others, body_radius: float, *, margin: float = 0.1,
                   cone: float = math.radians(60)) -> bool:
    """Whether a teammate (world ``others``, (M, 2)) stands in front of a robot at world
    ``pose`` ``(x, y, yaw)``: within ``cone`` of its heading and closer than two bodies plus
    ``margin``.  The drive then stops going forward (it may still turn): the guard slides the
    *desired* velocity past teammates, but turn-then-drive moves along the heading, which can
    still point at one (two robots heading for the last frontier cell met that way).

    Examples
    --------
    >>> teammate_ahead([0.0, 0.0, 0.0], [[0.4, 0.05]], 0.17), teammate_ahead([0.0, 0.0, 0.0], [[-0.4, 0.0]], 0.17)
    (True, False)
    """
    o = np.asarray(others, dtype=float).reshape(-1, 2)
    if o.shape[0] == 0:
        return False
    rel = o - np.asarray(pose[:2], dtype=float)
    dist = np.hypot(rel[:, 0], rel[:, 1])
    along = rel[:, 0] * math.cos(pose[2]) + rel[:, 1] * math.sin(pose[2])
    return bool(np.any((dist < 2.0 * body_radius + margin) & (along > math.cos(cone) * dist)))


class TeammateStop:
    """No forward drive into a teammate in front (:func:`teammate_ahead`), for at most
    ``max_wait`` steps in a row per robot: two robots face to face, each with its goal behind
    the other, would otherwise wait for ever (the frontier baseline did, for 200 steps); after
    the wait the robot drives as it wants until its way is clear (contact is then possible)."""

    def __init__(self, n: int, body_radius: float, *, max_wait: int = 30) -> None:
        self.body = float(body_radius)
        self.max_wait = int(max_wait)
        self.waited = np.zeros(int(n), np.int64)

    def reset(self) -> None:
        self.waited[:] = 0

    def apply(self, k: int, v: float, pose, others) -> float:
        """The forward speed for robot ``k`` (``v`` as wanted, or 0 while it waits)."""
        if v > 0.0 and teammate_ahead(pose, others, self.body):
            self.waited[k] += 1
            if self.waited[k] <= self.max_wait:
                return 0.0
            return v
        self.waited[k] = 0
        return v


class WallGuard:
    """Keeps commanded velocities off walls the team has seen (occupancy > ``threshold``).

    ``slide``: the component of the velocity that points into the nearest wall within
    ``slide_radius`` of the robot's centre is removed (the robot slides along walls instead
    of pressing into them, the failure of the literal Lloyd law next to obstacles);
    ``govern``: the speed is capped by the clearance ahead (within ``cone`` of the heading);
    teammates (given as positions) are slid past like walls.

    Parameters
    ----------
    shape, resolution, origin : grid geometry (chart = the grid's local frame)
    body_radius : float
        Robot radius, m.
    """

    def __init__(self, shape, resolution: float, body_radius: float, *, slide_radius: float = 0.4,
                 look_ahead: float = 0.8, threshold: float = 0.6, cone: float = math.radians(35)) -> None:
        self.shape = tuple(shape)
        self.h = float(resolution)
        self.body = float(body_radius)
        self.slide_radius = float(slide_radius)
        self.look_ahead = float(look_ahead)
        self.threshold = float(threshold)
        self.cone = float(cone)
        self._reach = max(self.slide_radius, self.look_ahead)

    def touching_ahead(self, p_chart: np.ndarray, heading: float, occ: np.ndarray, *,
                       contact: float = 0.02, angle: float = math.radians(10)) -> bool:
        """Whether driving forward along the chart ``heading`` (rad) pushes into a seen wall
        the body touches: the nearest, within ``contact`` of the body, with the heading more
        than ``angle`` into it (from along it).  The guard slides the *desired* velocity off walls, but turn-then-
        drive moves along the heading, up to 60 degrees away from it: a robot wedged at a
        doorway's wall stub stayed in contact for 250 steps (Intel seed 0), driving at the cap's
        5 cm/s into the stub while it turned back and forth."""
        off = walls_near(occ, p_chart, self.h, self.body + contact, self.threshold)
        if off.shape[0] == 0:
            return False
        dist = wall_distances(off, self.h)
        if not dist.min() < self.body + contact:
            return False
        # the contact normal: towards the nearest point of the walls (cells farther along a
        # flat wall have normals tilted along it, which would forbid driving along it)
        near = dist <= dist.min() + 1e-3
        n = nearest_points(off[near], self.h)
        n /= np.maximum(np.linalg.norm(n, axis=1), 1e-9)[:, None]
        return bool(np.any(n @ np.array([math.cos(heading), math.sin(heading)]) > math.sin(angle)))

    def apply(self, v_chart: np.ndarray, p_chart: np.ndarray, occ: np.ndarray,
              others: np.ndarray | None = None) -> np.ndarray:
        """The guarded chart velocity.  ``others``: chart positions of the other robots,
        which no occupancy map shows (their returns are not walls): the component towards
        any of them closer than two bodies plus ``slide_radius - body`` is removed too."""
        v = np.asarray(v_chart, dtype=float).copy()
        if others is not None and len(others):
            rel = np.asarray(others, float) - p_chart
            dist = np.linalg.norm(rel, axis=1)
            for k in np.flatnonzero(dist < self.body + self.slide_radius):
                n = rel[k] / max(dist[k], 1e-9)
                into = float(v @ n)
                if into > 0:
                    v -= into * n
        off = walls_near(occ, p_chart, self.h, self._reach, self.threshold)
        if off.shape[0] == 0:
            return v
        dist = wall_distances(off, self.h)   # to each wall cell's square
        v = slide_off(v, off, self.h, self.slide_radius, dist=dist)
        speed = float(np.linalg.norm(v))
        if speed > 1e-9:
            d = v / speed
            along = off @ d
            ahead = (along > 0) & (along > np.cos(self.cone) * np.linalg.norm(off, axis=1))
            if ahead.any():
                clear = float(dist[ahead].min()) - self.body
                cap = max(0.05, 1.2 * clear)
                if speed > cap:
                    v *= cap / speed
        return v
