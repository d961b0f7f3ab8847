"""The multi-robot simulation: owns ``MjModel``/``MjData``, steps them, checks stability, scans.

:class:`MultiRobotSim` is the only owner of the MuJoCo model and data in this package. One
call to :meth:`MultiRobotSim.step` is one control step (``SceneConfig.control_dt``, 0.1 s by
default): the (v, omega) commands become wheel speeds within the actuators' limits, then the
physics advances ``substeps`` times. After **every** physics step the simulator checks

* MuJoCo's warning counters (``data.warning``: BADQACC, BADQPOS, contact-buffer overflow, ...)
  -- MuJoCo only prints these, and (with auto-reset, which the scene disables) would even
  reset the state silently;
* that ``qpos``/``qvel``/``qacc`` are finite;

and after every control step that no robot moves implausibly fast, spins its wheels past
their limit, tilts, sinks into the floor or leaves it -- blow-ups that raise no MuJoCo
warning. A failure raises :class:`SimulationUnstable` (``strict=True``, the default) or sets
:attr:`MultiRobotSim.failure` and makes further steps raise until :meth:`reset`.

Example
-------
>>> import numpy as np
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import MultiRobotSim
>>> sim = MultiRobotSim(load_map("office"), n_robots=4, seed=0)
>>> info = sim.step(np.tile([0.3, 0.2], (4, 1)))
>>> sim.time, sim.poses().shape, sim.failure
(0.1, (4, 3), None)
>>> scan = sim.lidar()
>>> len(scan.ranges), scan.ranges[0].shape
(4, (180,))
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from . import _gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

import mujoco
import numpy as np
from numba import njit

from ..maps import OccupancyMap
from .robot import RobotConfig, robot_body_radius
from .scene import BASE_Z, GROUP_ROBOT, GROUP_WALLS, Scene, SceneConfig, build_scene, yaw_quat
from .spawn import spawn_poses
from .walls import wall_boxes

__all__ = ["MultiRobotSim", "SimulationUnstable", "LidarScan", "StabilityLimits"]

_WARNING_NAMES = [n for n in mujoco.mjtWarning.__members__ if n != "mjNWARNING"]


class SimulationUnstable(RuntimeError):
    """The physics blew up (MuJoCo warning, non-finite state, or an implausible state).

    Attributes
    ----------
    reason : str
        What was detected.
    robot : int or None
        The robot concerned, when one is.
    time : float
        Simulated time of detection.
    """

    def __init__(self, reason: str, robot: int | None = None, time: float = float("nan")):
        where = f" (robot {robot})" if robot is not None else ""
        super().__init__(f"simulation unstable at t={time:.3f}s{where}: {reason}")
        self.reason = reason
        self.robot = robot
        self.time = time


@dataclass(frozen=True)
class StabilityLimits:
    """Thresholds of the per-control-step plausibility check.

    The robot's top speed is about 0.7 m/s and it cannot tip over on flat ground, so these
    limits are far outside normal motion and well inside a blow-up.
    """

    max_speed: float = 3.0          #: base linear speed, m/s
    max_yaw_rate: float = 30.0      #: base angular speed, rad/s
    max_wheel_speed: float = 60.0   #: wheel spin, rad/s (actuator limit is 20)
    max_tilt: float = math.radians(25)  #: angle between the base's z axis and vertical
    z_range: tuple[float, float] = (-0.03, 0.08)  #: base origin height, m


@dataclass(frozen=True)
class LidarScan:
    """One scan of every robot's lidar (robots may have different ray counts).

    Attributes
    ----------
    origins : numpy.ndarray, shape (n_robots, 3)
        World position of each lidar.
    angles : list of numpy.ndarray
        World ray angles per robot (heading + relative angle), radians.
    ranges : list of numpy.ndarray
        Distance per ray, clipped to the robot's lidar range (a ray with no hit reads the
        range).
    hit : list of numpy.ndarray of bool
        Whether each ray hit something within range.
    geom : list of numpy.ndarray of int
        Geom id hit per ray (-1 = none).
    max_range : numpy.ndarray, shape (n_robots,)
    inside : list of numpy.ndarray, shape (rays, 2), optional
        Per ray, a world ``(x, y)`` point inside the box geom it hit: the hit point clamped
        into the box shrunk by 1 um (NaN where the ray hit nothing or a geom that is not a
        box).  An occupancy grid takes its hit cell there: a point a little beyond the hit
        along the ray leaves the wall where a ray grazes a wall's end or corner (on the
        0.2 m Intel grid 4 % of the hits land in a truly free cell that way).
    """

    origins: np.ndarray
    angles: list[np.ndarray]
    ranges: list[np.ndarray]
    hit: list[np.ndarray]
    geom: list[np.ndarray]
    max_range: np.ndarray
    inside: list[np.ndarray] | None = None

    def endpoints(self, robot: int) -> np.ndarray:
        """World ``(x, y)`` of each ray's end (hit point, or the range limit), shape (rays, 2)."""
        a, r = self.angles[robot], self.ranges[robot]
        o = self.origins[robot]
        return np.stack([o[0] + r * np.cos(a), o[1] + r * np.sin(a)], axis=-1)


class MultiRobotSim:
    """Differential-drive robots in a MuJoCo scene built from an occupancy map.

    Parameters
    ----------
    occ : OccupancyMap
        The map.
    poses : sequence of (x, y, yaw), optional
        Initial world poses. If omitted, ``n_robots`` poses are drawn with
        :func:`coverage_env.sim.spawn_poses` (clearance from walls and from each other).
    n_robots : int, optional
        Number of robots when ``poses`` is omitted (default: the number of ``robots``
        configs, else 4).
    robots : RobotConfig or sequence of RobotConfig, optional
        Per-robot lidar and limits (heterogeneous teams).
    config : SceneConfig, optional
    seed : int or numpy.random.Generator, optional
        For spawning.
    strict : bool
        Raise :class:`SimulationUnstable` on a blow-up (default). With ``False`` the failure
        is recorded in :attr:`failure` instead and :meth:`step` returns immediately.
    limits : StabilityLimits, optional

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim import MultiRobotSim, RobotConfig
    >>> sim = MultiRobotSim(load_map("lshape"), poses=[(1, 1, 0), (8.5, 8.5, 0)],
    ...                     robots=[RobotConfig(lidar_range=2.0), RobotConfig(lidar_range=5.0)])
    >>> for _ in range(10):
    ...     _ = sim.step([[0.4, 0.0], [0.0, 1.0]])
    >>> bool(sim.poses()[0, 0] > 1.2)
    True
    """

    def __init__(self, occ: OccupancyMap, poses: Sequence[Sequence[float]] | None = None, *,
                 n_robots: int | None = None,
                 robots: RobotConfig | Sequence[RobotConfig] | None = None,
                 config: SceneConfig | None = None, seed: int | np.random.Generator | None = None,
                 strict: bool = True, limits: StabilityLimits | None = None) -> None:
        config = config or SceneConfig()
        self._rng = np.random.default_rng(seed)
        if poses is None:
            if n_robots is None:
                n_robots = len(robots) if isinstance(robots, (list, tuple)) else 4
            # Spawn on the floor the physics will have (the simplified wall map).
            _, floor, _ = wall_boxes(
                occ, cell_size=config.wall_cell_size, min_free_fraction=config.min_free_fraction,
                keep_largest=config.keep_largest, exclude_border=config.exclude_border,
                opening=config.wall_opening, closing=config.wall_closing)
            poses = spawn_poses(floor, n_robots, rng=self._rng,
                                body_radius=robot_body_radius(config.robot_xml))
        self.scene: Scene = build_scene(occ, poses, robots=robots, config=config)
        self.model: mujoco.MjModel = self.scene.model
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self.strict = strict
        self.limits = limits or StabilityLimits()
        self.failure: SimulationUnstable | None = None
        self.n_substeps = self.scene.config.substeps
        self.steps = 0
        r = self.scene.robots
        self._qpos_adr = np.array([h.qpos_adr for h in r])
        self._qvel_adr = np.array([h.qvel_adr for h in r])
        self._wheel_qvel = np.array([h.wheel_qvel for h in r]).ravel()
        self._act = np.array([h.actuators for h in r])
        self._lidar_sites = np.array([h.lidar_site for h in r])
        self._bodies = np.array([h.body for h in r])
        self._max_lin = np.array([h.config.max_linear for h in r])
        self._max_ang = np.array([h.config.max_angular for h in r])
        self._lin_idx = self._qvel_adr[:, None] + np.arange(3)
        self._ang_idx = self._qvel_adr[:, None] + np.arange(3, 6)
        self._warn_view = self.data.warning.number  # views into mjData, updated in place
        self._qvel_view = self.data.qvel
        self._qpos_view = self.data.qpos
        self._angles_rel = [h.config.angles() for h in r]
        self._ray_buf = [(np.zeros(3 * len(a)), np.zeros(len(a)), np.zeros(len(a), np.int32))
                         for a in self._angles_rel]
        geom_robot = np.full(self.model.ngeom, -1, np.int64)
        for h in r:
            geom_robot[list(h.geoms)] = h.index
        self._geom_robot = geom_robot
        self._geom_wall = self.model.geom_group == GROUP_WALLS
        self._is_box = self.model.geom_type == mujoco.mjtGeom.mjGEOM_BOX
        self._geomgroup = np.zeros(6, np.uint8)
        self._geomgroup[[GROUP_WALLS, GROUP_ROBOT]] = 1
        self.reset(poses)

    # ------------------------------------------------------------------ properties
    @property
    def n_robots(self) -> int:
        return self.scene.n_robots

    @property
    def time(self) -> float:
        """Simulated time, seconds (rounded to the physics step)."""
        return round(self.data.time, 9)

    @property
    def map(self) -> OccupancyMap:
        """The map as the physics sees it (``Scene.wall_map``)."""
        return self.scene.wall_map

    # ------------------------------------------------------------------ state
    def reset(self, poses: Sequence[Sequence[float]] | None = None) -> None:
        """Reset physics to rest at ``poses`` (default: the poses of the last reset/build).

        Clears :attr:`failure` and the warning baseline.

        Raises
        ------
        ValueError
            A pose off the reachable floor (``self.map``), a body overlapping a wall, or two
            robots overlapping.
        """
        if poses is None:
            poses = self._initial_poses
        poses = np.asarray(poses, dtype=float)
        if poses.shape != (self.n_robots, 3) or not np.isfinite(poses).all():
            raise ValueError(f"poses must be finite with shape ({self.n_robots}, 3), got {poses.shape}")
        self._validate_poses(poses)
        self._initial_poses = poses.copy()
        mujoco.mj_resetData(self.model, self.data)
        for h, (x, y, yaw) in zip(self.scene.robots, poses):
            a = h.qpos_adr
            self.data.qpos[a:a + 3] = (x, y, BASE_Z)
            self.data.qpos[a + 3:a + 7] = yaw_quat(yaw)
        mujoco.mj_forward(self.model, self.data)
        self._warn0 = self._warn_view.copy()
        self._warn_sum0 = int(self._warn0.sum())
        self.failure = None
        self.steps = 0

    def _validate_poses(self, poses: np.ndarray) -> None:
        """Robots must start on reachable floor and must not overlap (the contact solver
        would eject them: a bounded blow-up no MuJoCo warning reports)."""
        free = self.map.is_free_world(poses[:, :2])
        if not free.all():
            k = int(np.flatnonzero(~free)[0])
            raise ValueError(f"robot {k} pose {tuple(poses[k])} is not on the map's reachable floor")
        r = self.scene.body_radius
        for k, (x, y, _) in enumerate(poses):
            gap = self._wall_gap(x, y, r)
            if gap < r - 1e-9:
                raise ValueError(f"robot {k} pose {tuple(float(v) for v in poses[k])} is on the floor but its "
                                 f"body (radius {r:.3f} m) overlaps a wall: the nearest obstacle is "
                                 f"{gap:.3f} m from its centre")
        if len(poses) > 1:
            d = np.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
            d[np.diag_indices(len(poses))] = np.inf
            if d.min() < 2 * r:
                i, j = np.unravel_index(int(np.argmin(d)), d.shape)
                raise ValueError(f"robots {i} and {j} overlap ({d[i, j]:.3f} m apart, "
                                 f"bodies need {2 * r:.2f} m)")

    def _wall_gap(self, x: float, y: float, reach: float) -> float:
        """Distance (m) from the world point to the nearest obstacle cell's square (cells
        outside the map count as obstacles), searched within ``reach`` plus a cell; beyond
        that, ``inf``."""
        m = self.map
        h = m.resolution
        lx, ly = m.world_to_local([x, y])
        n = int(np.ceil(reach / h)) + 1
        ci, cj = int(np.floor(lx / h)), int(np.floor(ly / h))
        ii, jj = np.meshgrid(np.arange(ci - n, ci + n + 1), np.arange(cj - n, cj + n + 1), indexing="ij")
        inside = (ii >= 0) & (jj >= 0) & (ii < m.shape[0]) & (jj < m.shape[1])
        blocked = ~inside
        blocked[inside] = ~m.free[ii[inside], jj[inside]]
        if not blocked.any():
            return float("inf")
        dx = np.maximum(np.maximum(ii * h - lx, lx - (ii + 1) * h), 0.0)
        dy = np.maximum(np.maximum(jj * h - ly, ly - (jj + 1) * h), 0.0)
        return float(np.hypot(dx, dy)[blocked].min())

    def poses(self) -> np.ndarray:
        """World poses ``(x, y, yaw)`` of all robots, shape (n_robots, 3)."""
        q = self.data.qpos
        a = self._qpos_adr
        w, x, y, z = q[a + 3], q[a + 4], q[a + 5], q[a + 6]
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return np.column_stack([q[a], q[a + 1], yaw])

    def velocities(self) -> np.ndarray:
        """``(v, omega)`` per robot: forward speed along the heading (m/s), yaw rate (rad/s)."""
        yaw = self.poses()[:, 2]
        qv = self.data.qvel
        a = self._qvel_adr
        v = qv[a] * np.cos(yaw) + qv[a + 1] * np.sin(yaw)
        return np.column_stack([v, qv[a + 5]])

    # ------------------------------------------------------------------ control
    def set_commands(self, commands: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """Set wheel-speed targets from ``(v, omega)`` per robot; returns the ctrl vector."""
        cmd = np.asarray(commands, dtype=float)
        if cmd.shape != (self.n_robots, 2):
            raise ValueError(f"commands must have shape ({self.n_robots}, 2), got {cmd.shape}")
        if not np.isfinite(cmd).all():
            raise ValueError(f"non-finite velocity command {cmd.tolist()}")
        # Vectorised wheel_speeds(): clip to the robot's limits, then scale both wheels by one
        # factor where a wheel would exceed the actuator limit (keeps the curvature).
        d = self.scene.drive
        v = np.clip(cmd[:, 0], -self._max_lin, self._max_lin)
        w = np.clip(cmd[:, 1], -self._max_ang, self._max_ang)
        half = 0.5 * d.track * w
        wheels = np.column_stack([v - half, v + half]) / d.wheel_radius
        peak = np.abs(wheels).max(axis=1)
        scale = np.where(peak > d.max_wheel_speed, d.max_wheel_speed / np.maximum(peak, 1e-300), 1.0)
        self.data.ctrl[self._act.ravel()] = (wheels * scale[:, None]).ravel()
        return self.data.ctrl.copy()

    def step(self, commands: np.ndarray | Sequence[Sequence[float]] | None = None) -> dict:
        """Advance one control step (``n_substeps`` physics steps) under ``commands``.

        Parameters
        ----------
        commands : array_like, shape (n_robots, 2), optional
            ``(v, omega)`` per robot; ``None`` keeps the previous wheel targets.

        Returns
        -------
        dict
            ``{"time": float, "ok": bool, "failure": str or None}``.

        Raises
        ------
        SimulationUnstable
            On a blow-up when ``strict`` (and always when stepping after a recorded failure).
        """
        if self.failure is not None:
            raise SimulationUnstable(f"stepping after an earlier failure ({self.failure.reason}); "
                                     "call reset()", self.failure.robot, self.data.time)
        if commands is not None:
            self.set_commands(commands)
        m, d = self.model, self.data
        for _ in range(self.n_substeps):
            mujoco.mj_step(m, d)
            err = self._check_physics()
            if err is not None:
                return self._fail(*err)
        err = self._check_plausible()
        if err is not None:
            return self._fail(*err)
        self.steps += 1
        return {"time": self.time, "ok": True, "failure": None}

    def _fail(self, reason: str, robot: int | None) -> dict:
        self.failure = SimulationUnstable(reason, robot, self.data.time)
        if self.strict:
            raise self.failure
        return {"time": self.time, "ok": False, "failure": str(self.failure)}

    def _check_physics(self) -> tuple[str, int | None] | None:
        # Cached views into mjData: a few microseconds per physics step.
        if self._warn_view.sum() != self._warn_sum0:
            num = self._warn_view
            k = int(np.flatnonzero(num != self._warn0)[0])
            info = int(self.data.warning.lastinfo[k])
            self._warn0 = num.copy()
            self._warn_sum0 = int(num.sum())
            return (f"MuJoCo warning {_WARNING_NAMES[k]} (info {info})",
                    self._robot_of_dof(info) if "BADQ" in _WARNING_NAMES[k] else None)
        # one reduction each: any NaN/inf (or an overflow to inf) makes the sum non-finite
        if not (math.isfinite(self._qvel_view.sum()) and math.isfinite(self._qpos_view.sum())):
            bad = np.flatnonzero(~np.isfinite(self._qvel_view))
            return "non-finite state (qpos/qvel)", self._robot_of_dof(int(bad[0])) if len(bad) else None
        return None

    def _robot_of_dof(self, dof: int) -> int | None:
        for h in reversed(self.scene.robots):
            if dof >= h.qvel_adr:
                return h.index
        return None

    def _check_plausible(self) -> tuple[str, int] | None:
        d, lim = self.data, self.limits
        qv = d.qvel
        lin = np.linalg.norm(qv[self._lin_idx], axis=1)
        ang = np.abs(qv[self._ang_idx]).max(axis=1)
        wheels = np.abs(qv[self._wheel_qvel].reshape(-1, 2)).max(axis=1)
        zz = d.xmat[self._bodies, 8]  # z component of each base's z axis
        z = d.qpos[self._qpos_adr + 2]
        bad = ((lin > lim.max_speed) | (ang > lim.max_yaw_rate) | (wheels > lim.max_wheel_speed)
               | (zz < math.cos(lim.max_tilt)) | (z < lim.z_range[0]) | (z > lim.z_range[1]))
        if not bad.any():
            return None
        k = int(np.flatnonzero(bad)[0])
        if lin[k] > lim.max_speed:
            return f"base speed {lin[k]:.3g} m/s > {lim.max_speed}", k
        if ang[k] > lim.max_yaw_rate:
            return f"base angular speed {ang[k]:.3g} rad/s > {lim.max_yaw_rate}", k
        if wheels[k] > lim.max_wheel_speed:
            return f"wheel speed {wheels[k]:.3g} rad/s > {lim.max_wheel_speed}", k
        if zz[k] < math.cos(lim.max_tilt):
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(zz[k])))))
            return f"tilted {tilt:.1f} deg > {math.degrees(lim.max_tilt):.0f}", k
        return f"base height {z[k]:.3f} m outside {lim.z_range}", k

    def check(self) -> str | None:
        """Run all stability checks on the current state; the problem found, or None."""
        err = self._check_physics() or self._check_plausible()
        return None if err is None else err[0]

    def contacts(self) -> np.ndarray:
        """Which robots touch a wall or another robot now, bool per robot.

        Read from MuJoCo's contact list after the last physics step (wheels on the floor
        are not contacts of interest; the floor is in neither group).

        Examples
        --------
        >>> from coverage_env.maps import load_map
        >>> from coverage_env.sim import MultiRobotSim
        >>> sim = MultiRobotSim(load_map("lshape"), poses=[(1, 1, 0), (8.5, 8.5, 0)])
        >>> sim.contacts().tolist()
        [False, False]
        """
        d = self.data
        out = np.zeros(self.n_robots, dtype=bool)
        if d.ncon == 0:
            return out
        g = d.contact.geom[: d.ncon]
        r1, r2 = self._geom_robot[g[:, 0]], self._geom_robot[g[:, 1]]
        w1, w2 = self._geom_wall[g[:, 0]], self._geom_wall[g[:, 1]]
        hit_wall = ((r1 >= 0) & w2) | ((r2 >= 0) & w1)
        both = (r1 >= 0) & (r2 >= 0) & (r1 != r2)
        for k in np.concatenate([r1[hit_wall & (r1 >= 0)], r2[hit_wall & (r2 >= 0)], r1[both], r2[both]]):
            out[k] = True
        return out

    def robot_geoms(self) -> np.ndarray:
        """Robot index of each geom (-1 for geoms of no robot), shape (ngeom,)."""
        return self._geom_robot.copy()

    # ------------------------------------------------------------------ sensing
    def lidar(self, robots: Sequence[int] | None = None) -> LidarScan:
        """Cast every robot's lidar with ``mujoco.mj_multiRay``.

        Rays are horizontal in the world, from the lidar site (0.10 m up, above the wheels)
        at the robot's heading plus the config's angles. Walls (static, ``flg_static=1``)
        and other robots are seen; the floor, decoration and markers are excluded by geom
        group, and the robot's own chassis and casters through ``bodyexclude`` (its wheels
        lie below the scan plane). MuJoCo's "-1 = no hit" and hits beyond the range both
        read the range.

        Parameters
        ----------
        robots : sequence of int, optional
            Only scan these robots (the other entries are empty arrays).

        Returns
        -------
        LidarScan
        """
        m, d = self.model, self.data
        idx = range(self.n_robots) if robots is None else list(robots)
        origins = d.site_xpos[self._lidar_sites].copy()
        yaw = self.poses()[:, 2]
        empty = np.zeros(0)
        angles = [empty] * self.n_robots
        ranges = [empty] * self.n_robots
        hits = [np.zeros(0, bool)] * self.n_robots
        geoms = [np.zeros(0, np.int32)] * self.n_robots
        inside = [np.zeros((0, 2))] * self.n_robots
        maxr = np.array([h.config.lidar_range for h in self.scene.robots])
        for k in idx:
            h = self.scene.robots[k]
            ang = yaw[k] + self._angles_rel[k]
            vec, dist, gid = self._ray_buf[k]
            vec[0::3] = np.cos(ang)
            vec[1::3] = np.sin(ang)
            vec[2::3] = 0.0
            nray = len(ang)
            mujoco.mj_multiRay(m, d, origins[k], vec, self._geomgroup, 1, h.body, gid, dist,
                               None, nray, float(maxr[k]))
            hit = (dist >= 0) & (dist <= maxr[k])
            angles[k] = ang
            ranges[k] = np.where(hit, dist, maxr[k])
            hits[k] = hit
            geoms[k] = np.where(hit, gid, -1)
            inside[k] = self._inside(origins[k], vec, dist, gid, hit)
        return LidarScan(origins=origins, angles=angles, ranges=ranges, hit=hits, geom=geoms,
                         max_range=maxr, inside=inside)

    def _inside(self, origin: np.ndarray, vec: np.ndarray, dist: np.ndarray, gid: np.ndarray,
                hit: np.ndarray) -> np.ndarray:
        """:attr:`LidarScan.inside` for one robot's rays (:func:`_clamp_into_boxes`)."""
        out = np.empty((dist.shape[0], 2))
        _clamp_into_boxes(origin, vec, dist, gid, hit, self._is_box, self.data.geom_xpos,
                          self.data.geom_xmat, self.model.geom_size, out)
        return out


@njit(cache=True, nogil=True)
def _clamp_into_boxes(origin, vec, dist, gid, hit, is_box, xpos, xmat, size, out):  # pragma: no cover - jit
    """Each hit point clamped into the box geom it hit, in the box's frame, the box shrunk by
    1 um (``out[j]`` = world x, y); NaN where a ray hit nothing or a geom that is not a box."""
    for j in range(dist.shape[0]):
        g = gid[j]
        if not hit[j] or g < 0 or not is_box[g]:
            out[j, 0] = np.nan
            out[j, 1] = np.nan
            continue
        px = origin[0] + dist[j] * vec[3 * j] - xpos[g, 0]
        py = origin[1] + dist[j] * vec[3 * j + 1] - xpos[g, 1]
        pz = origin[2] + dist[j] * vec[3 * j + 2] - xpos[g, 2]
        # box frame: R^T (p - c), R = xmat row-major; clamped into the shrunk box
        q0 = px * xmat[g, 0] + py * xmat[g, 3] + pz * xmat[g, 6]
        q1 = px * xmat[g, 1] + py * xmat[g, 4] + pz * xmat[g, 7]
        q2 = px * xmat[g, 2] + py * xmat[g, 5] + pz * xmat[g, 8]
        h0 = max(size[g, 0] - 1e-6, 0.0)
        h1 = max(size[g, 1] - 1e-6, 0.0)
        h2 = max(size[g, 2] - 1e-6, 0.0)
        q0 = min(max(q0, -h0), h0)
        q1 = min(max(q1, -h1), h1)
        q2 = min(max(q2, -h2), h2)
        out[j, 0] = xpos[g, 0] + xmat[g, 0] * q0 + xmat[g, 1] * q1 + xmat[g, 2] * q2
        out[j, 1] = xpos[g, 1] + xmat[g, 3] * q0 + xmat[g, 4] * q1 + xmat[g, 5] * q2
