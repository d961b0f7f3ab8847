"""MuJoCo simulation of differential-drive robots in occupancy maps.

* :func:`build_scene` -- an :class:`mujoco.MjSpec` scene from a map: floor, walls merged into
  few boxes (:mod:`coverage_env.sim.walls`), robots attached as ``robot_{i}/``.
* :class:`MultiRobotSim` -- owns ``MjModel``/``MjData``; (v, omega) commands, stepping with
  stability checks (:class:`SimulationUnstable`), a 2-D lidar per robot (``mj_multiRay``).
* :func:`spawn_poses` -- random poses with clearance (distance transform).
* :func:`mark_scan` -- the grid cells a lidar scan saw (exploration) and hit.
* :class:`RobotConfig` -- per-robot lidar range (sensor footprint), ray count, limits.

Importing this package sets ``MUJOCO_GL=egl`` if the user has not chosen a GL backend (see
:mod:`coverage_env.sim._gl`); nothing here renders.

Example
-------
>>> import numpy as np
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import MultiRobotSim
>>> sim = MultiRobotSim(load_map("office"), n_robots=4, seed=1)
>>> for _ in range(5):
...     _ = sim.step(np.tile([0.3, 0.0], (4, 1)))
>>> sim.failure is None
True
"""

from . import _gl  # noqa: F401  (must precede any mujoco import)
from .robot import DiffDriveParams, RobotConfig, robot_xml_path, wheel_speeds
from .scene import RobotHandle, Scene, SceneConfig, build_scene
from .lidar_grid import mark_scan
from .spawn import spawn_poses
from .walls import WallReport, merge_boxes, wall_boxes
from .world import LidarScan, MultiRobotSim, SimulationUnstable, StabilityLimits

__all__ = [
    "build_scene", "Scene", "SceneConfig", "RobotHandle",
    "MultiRobotSim", "SimulationUnstable", "StabilityLimits", "LidarScan",
    "RobotConfig", "DiffDriveParams", "wheel_speeds", "robot_xml_path",
    "spawn_poses", "wall_boxes", "merge_boxes", "WallReport", "mark_scan",
]
