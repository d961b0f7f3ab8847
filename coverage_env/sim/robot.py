"""The differential-drive robot: per-robot configuration and (v, omega) -> wheel-speed mapping.

The physical robot is the MJCF model ``assets/robots/diffbot/diffbot.xml`` (see its README);
its wheel radius, track and wheel-speed limit are read from the compiled model, never
duplicated here. A :class:`RobotConfig` holds what may differ between robots of one team:
the lidar (its range is the robot's *sensor footprint* radius), the speed limits and a colour.

Example
-------
>>> from coverage_env.sim.robot import DiffDriveParams, wheel_speeds
>>> p = DiffDriveParams(wheel_radius=0.035, track=0.23, max_wheel_speed=20.0)
>>> wheel_speeds(0.35, 0.0, p)        # straight ahead: both wheels at v / r
array([10., 10.])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._assets import assets_dir

__all__ = ["RobotConfig", "DiffDriveParams", "wheel_speeds", "robot_xml_path", "robot_body_radius",
           "PALETTE"]

#: Distinct marker colours (RGBA) used for robots without an explicit colour.
PALETTE = (
    (0.89, 0.10, 0.11, 1.0), (0.22, 0.49, 0.72, 1.0), (0.30, 0.69, 0.29, 1.0),
    (0.60, 0.31, 0.64, 1.0), (1.00, 0.50, 0.00, 1.0), (0.65, 0.34, 0.16, 1.0),
    (0.97, 0.51, 0.75, 1.0), (0.10, 0.75, 0.80, 1.0),
)


def robot_xml_path() -> Path:
    """Path of the robot's MJCF file (``assets/robots/diffbot/diffbot.xml``)."""
    return assets_dir() / "robots" / "diffbot" / "diffbot.xml"


def robot_body_radius(xml: Path | str | None = None) -> float:
    """Radius (m) of the robot's chassis cylinder, read from its MJCF (geom ``chassis``)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(xml or robot_xml_path()))
    g = spec.geom("chassis")
    if g is None:
        raise ValueError(f"{xml or robot_xml_path()}: no geom named 'chassis'")
    if g.size[0] > 0:
        return float(g.size[0])
    # size inherited from a default class
    return float(mujoco.MjModel.from_xml_path(str(xml or robot_xml_path())).geom("chassis").size[0])


@dataclass(frozen=True)
class RobotConfig:
    """What may differ between the robots of a (heterogeneous) team.

    Parameters
    ----------
    lidar_range : float
        Maximum lidar range in metres; also the radius of the robot's sensor footprint.
    lidar_rays : int
        Number of rays per scan, evenly spread over ``lidar_fov``.
    lidar_fov : float
        Field of view in radians (``2 pi`` = all round), centred on the robot's heading.
    max_linear : float
        Limit on the commanded forward speed, m/s (the wheels' limit may bind first).
    max_angular : float
        Limit on the commanded turn rate, rad/s.
    rgba : tuple of float, optional
        Marker colour; default from :data:`PALETTE` by robot index.

    Examples
    --------
    >>> from coverage_env.sim import RobotConfig
    >>> team = [RobotConfig(lidar_range=3.0), RobotConfig(lidar_range=6.0, lidar_rays=360)]
    >>> team[1].angles()[:2].round(4)
    array([-3.1416, -3.1241])
    """

    lidar_range: float = 4.0
    lidar_rays: int = 180
    lidar_fov: float = 2 * math.pi
    max_linear: float = 0.5
    max_angular: float = 2.5
    rgba: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (self.lidar_range > 0 and math.isfinite(self.lidar_range)):
            raise ValueError(f"lidar_range must be > 0, got {self.lidar_range!r}")
        if int(self.lidar_rays) != self.lidar_rays or self.lidar_rays < 1:
            raise ValueError(f"lidar_rays must be a positive integer, got {self.lidar_rays!r}")
        if not (0 < self.lidar_fov <= 2 * math.pi + 1e-12):
            raise ValueError(f"lidar_fov must be in (0, 2 pi], got {self.lidar_fov!r}")
        if self.max_linear <= 0 or self.max_angular <= 0:
            raise ValueError("max_linear and max_angular must be > 0")

    def angles(self) -> np.ndarray:
        """Ray angles relative to the heading, radians, shape ``(lidar_rays,)``.

        A full circle is sampled without repeating the end point; a partial field of view
        includes both edges.
        """
        n = int(self.lidar_rays)
        if self.lidar_fov >= 2 * math.pi - 1e-9:
            return -math.pi + 2 * math.pi * np.arange(n) / n
        if n == 1:
            return np.zeros(1)
        return np.linspace(-self.lidar_fov / 2, self.lidar_fov / 2, n)


@dataclass(frozen=True)
class DiffDriveParams:
    """Kinematic parameters of the drive, read from the compiled model.

    Attributes
    ----------
    wheel_radius : float
        Metres.
    track : float
        Distance between the two wheel contact points, metres.
    max_wheel_speed : float
        The velocity actuators' ``ctrlrange`` bound, rad/s.
    """

    wheel_radius: float
    track: float
    max_wheel_speed: float

    @property
    def max_linear(self) -> float:
        """Top forward speed the wheels allow, m/s."""
        return self.max_wheel_speed * self.wheel_radius

    @property
    def max_angular(self) -> float:
        """Top spin rate in place the wheels allow, rad/s."""
        return 2 * self.max_wheel_speed * self.wheel_radius / self.track


def wheel_speeds(v: float, omega: float, params: DiffDriveParams,
                 max_linear: float = math.inf, max_angular: float = math.inf) -> np.ndarray:
    """Map a (forward speed, turn rate) command to (left, right) wheel speeds within limits.

    ``v`` and ``omega`` are first clipped to ``max_linear`` / ``max_angular``; if a wheel
    would then still exceed ``params.max_wheel_speed`` both wheel speeds are scaled down by
    the same factor, which keeps the commanded path curvature ``omega / v``.

    Parameters
    ----------
    v : float
        Forward speed, m/s (negative = reverse).
    omega : float
        Turn rate, rad/s (positive = counter-clockwise, to the left).
    params : DiffDriveParams
    max_linear, max_angular : float
        Per-robot command limits.

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``(left, right)`` wheel angular speeds in rad/s.

    Examples
    --------
    >>> from coverage_env.sim.robot import DiffDriveParams, wheel_speeds
    >>> p = DiffDriveParams(wheel_radius=0.05, track=0.2, max_wheel_speed=10.0)
    >>> wheel_speeds(0.0, 1.0, p)                 # spin left in place
    array([-2.,  2.])
    >>> wheel_speeds(1.0, 0.0, p)                 # 1 m/s needs 20 rad/s: scaled to the limit
    array([10., 10.])
    """
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ValueError(f"non-finite velocity command ({v!r}, {omega!r})")
    v = min(max(v, -max_linear), max_linear)
    omega = min(max(omega, -max_angular), max_angular)
    half = 0.5 * params.track * omega
    w = np.array([(v - half) / params.wheel_radius, (v + half) / params.wheel_radius])
    peak = float(np.max(np.abs(w)))
    if peak > params.max_wheel_speed:
        w *= params.max_wheel_speed / peak
    return w
