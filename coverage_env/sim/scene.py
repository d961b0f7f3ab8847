"""Build the multi-robot MuJoCo scene from an occupancy map with :class:`mujoco.MjSpec`.

The scene holds

* a floor plane (geom group 3; a visual-only checker copy in group 5 for chase views; lidars
  see neither) and a light;
* the walls: the map's obstacle cells merged into few axis-aligned boxes
  (:func:`coverage_env.sim.walls.wall_boxes`; geom group 0, static), placed through the
  map's ``origin`` (rotated by its yaw where there is one);
* ``n`` copies of the diffbot robot (``assets/robots/diffbot/diffbot.xml``) attached with the
  prefixes ``robot_0/``, ``robot_1/``, ... at the given world poses; each robot's top-down
  marker is scaled to the map so robots stay visible in whole-map views;
* a top-down orthographic camera ``topdown`` framing the reachable floor (square images show
  all of it), and a chase camera ``robot_{i}/chase`` per robot.

Physics options follow what was measured to be stable on this model: ``implicitfast``,
timestep 0.005 s, velocity actuators with a force limit, frictionless casters.

Example
-------
>>> from coverage_env.maps import load_map
>>> from coverage_env.sim import build_scene
>>> scene = build_scene(load_map("lshape"), poses=[(1.0, 1.0, 0.0), (8.5, 8.5, 3.1)])
>>> scene.model.nu, scene.walls.n_boxes
(4, 6)
>>> scene.robots[1].prefix
'robot_1/'
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import _gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

import mujoco
import numpy as np

from ..maps import OccupancyMap
from .robot import PALETTE, DiffDriveParams, RobotConfig, robot_xml_path
from .walls import WallReport, wall_boxes

__all__ = ["SceneConfig", "RobotHandle", "Scene", "build_scene", "yaw_quat",
           "GROUP_WALLS", "GROUP_ROBOT", "GROUP_VISUAL", "GROUP_FLOOR", "GROUP_MARKER",
           "GROUP_FLOOR_GRID"]

GROUP_WALLS = 0   #: walls (static boxes): seen by lidars
GROUP_ROBOT = 1   #: robot collision geoms: seen by *other* robots' lidars
GROUP_VISUAL = 2  #: robot decoration (lidar housing, stripes): ignored by lidars
GROUP_FLOOR = 3   #: the plain collision floor: drawn in top-down views only
GROUP_MARKER = 4  #: top-down robot markers: visual only, hidden in chase views
GROUP_FLOOR_GRID = 5  #: visual-only checker floor: drawn in chase views only

MAX_FOVY = 179.0  #: the widest top-down view (m): MuJoCo's limit on fovy, an orthographic camera's height
BASE_Z = 0.0005   # spawn height of the robot's body origin (wheels 0.5 mm above the floor)


def yaw_quat(yaw: float) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation by ``yaw`` about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


@dataclass(frozen=True)
class SceneConfig:
    """Scene-wide options.

    Parameters
    ----------
    timestep : float
        Physics step, seconds (0.005-0.01 measured stable with ``implicitfast``).
    control_dt : float
        Duration of one control step, seconds (a multiple of ``timestep``).
    wall_height : float
        Metres.
    wall_cell_size : float, optional
        Pool the map to this cell size (m) before building walls: far fewer boxes on noisy
        SLAM maps, at a fidelity cost reported in :attr:`Scene.walls`.
    min_free_fraction : float
        Pooling threshold (see :meth:`coverage_env.maps.OccupancyMap.resample`).
    keep_largest : bool
        Fill unreachable free pockets before building walls.
    exclude_border : bool
        Ignore free components touching the map's edge when choosing the largest
        (maps whose outside is drawn free and closed off from the inside).
    wall_opening, wall_closing : int
        Morphological simplification radii in cells
        (see :func:`coverage_env.sim.walls.simplify_obstacles`).
    marker_scale : float, optional
        Radius (m) of each robot's top-down marker disc; default ``max(0.17, L / 70)`` with
        ``L`` the side of the top-down view (the reachable floor's longer side).
    offscreen_size : int
        Off-screen framebuffer width and height (pixels) for rendering.
    robot_xml : pathlib.Path, optional
        Alternative robot MJCF (must follow diffbot's names).
    """

    timestep: float = 0.005
    control_dt: float = 0.1
    wall_height: float = 0.5
    wall_cell_size: float | None = None
    min_free_fraction: float = 0.5
    keep_largest: bool = True
    exclude_border: bool = False
    wall_opening: int = 0
    wall_closing: int = 0
    marker_scale: float | None = None
    offscreen_size: int = 1024
    robot_xml: Path | None = None

    def __post_init__(self) -> None:
        if not (0 < self.timestep <= 0.02):
            raise ValueError(f"timestep must be in (0, 0.02], got {self.timestep!r}")
        k = self.control_dt / self.timestep
        if self.control_dt <= 0 or abs(k - round(k)) > 1e-6 or round(k) < 1:
            raise ValueError(f"control_dt ({self.control_dt}) must be a positive multiple of "
                             f"timestep ({self.timestep})")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_dt / self.timestep))


@dataclass(frozen=True)
class RobotHandle:
    """Indices of one robot's elements in the compiled model."""

    index: int
    prefix: str
    config: RobotConfig
    body: int           #: base body id (also the lidar's ``bodyexclude``)
    qpos_adr: int       #: start of the free joint in qpos (x, y, z, qw, qx, qy, qz)
    qvel_adr: int       #: start of the free joint in qvel (vx, vy, vz, wx, wy, wz)
    wheel_qvel: tuple[int, int]  #: qvel addresses of the (left, right) wheel hinges
    actuators: tuple[int, int]   #: (left, right) actuator ids
    lidar_site: int
    chase_camera: int
    geoms: tuple[int, ...]       #: all geom ids of this robot

    @property
    def sensor_radius(self) -> float:
        """Radius of the sensor footprint (the lidar range), metres."""
        return self.config.lidar_range


@dataclass(eq=False)
class Scene:
    """A compiled scene: the spec, the model and what the builder knows about them.

    Attributes
    ----------
    spec : mujoco.MjSpec
    model : mujoco.MjModel
    map : OccupancyMap
        The map the scene was built from.
    wall_map : OccupancyMap
        The grid the walls were built on; its ``free`` is exactly the floor robots can reach
        (use it for spawning and, at equal resolution, for planning).
    boxes : numpy.ndarray, shape (n, 4)
        Wall boxes as cell rectangles on ``wall_map`` (see :func:`wall_boxes`).
    walls : WallReport
        Box count and fidelity cost.
    robots : list of RobotHandle
    drive : DiffDriveParams
    body_radius : float
        Radius of the robot's chassis, metres.
    config : SceneConfig
    topdown_camera : int
        Camera id of the top-down view.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    map: OccupancyMap
    wall_map: OccupancyMap
    boxes: np.ndarray
    walls: WallReport
    robots: list[RobotHandle]
    drive: DiffDriveParams
    body_radius: float
    config: SceneConfig
    topdown_camera: int
    wall_geoms: tuple[int, ...] = field(default=())

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def make_data(self) -> mujoco.MjData:
        """A fresh :class:`mujoco.MjData` for this model."""
        return mujoco.MjData(self.model)


def _robot_spec(path: Path, index: int, cfg: RobotConfig, marker_radius: float,
                marker_z: float) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(path))
    rgba = list(cfg.rgba) if cfg.rgba is not None else list(PALETTE[index % len(PALETTE)])
    disc = spec.geom("marker_disc")
    head = spec.geom("marker_heading")
    if disc is None or head is None:
        raise ValueError(f"{path}: robot model must name geoms 'marker_disc' and 'marker_heading'")
    disc.size = [marker_radius, 0.005, 0]
    disc.pos = [0, 0, marker_z]
    disc.rgba = rgba
    head.size = [0.7 * marker_radius, 0.18 * marker_radius, 0.006]
    head.pos = [0.6 * marker_radius, 0, marker_z + 0.006]
    stripe = spec.geom("bumper_stripe")
    if stripe is not None:
        stripe.rgba = rgba
    return spec


def build_scene(occ: OccupancyMap, poses: Sequence[Sequence[float]],
                robots: RobotConfig | Sequence[RobotConfig] | None = None,
                config: SceneConfig | None = None) -> Scene:
    """Build and compile the scene.

    Parameters
    ----------
    occ : OccupancyMap
        The map (world frame = the map's world frame, i.e. ``origin`` applies).
    poses : sequence of (x, y, yaw)
        One initial world pose per robot; the number of poses is the number of robots.
    robots : RobotConfig or sequence of RobotConfig, optional
        One config for all robots, or one per robot (heterogeneous sensor footprints).
    config : SceneConfig, optional

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        No poses, a pose that is not 3 finite numbers, or a config count mismatch.

    Examples
    --------
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.sim import RobotConfig, build_scene
    >>> s = build_scene(load_map("office"), [(2, 2, 0), (3, 2, 0)],
    ...                 robots=[RobotConfig(lidar_range=3.0), RobotConfig(lidar_range=5.0)])
    >>> [r.sensor_radius for r in s.robots]
    [3.0, 5.0]
    """
    config = config or SceneConfig()
    poses = [tuple(float(v) for v in p) for p in poses]
    if not poses:
        raise ValueError("build_scene needs at least one robot pose")
    for p in poses:
        if len(p) != 3 or not all(math.isfinite(v) for v in p):
            raise ValueError(f"each pose must be (x, y, yaw) finite numbers, got {p!r}")
    n = len(poses)
    if robots is None:
        cfgs = [RobotConfig()] * n
    elif isinstance(robots, RobotConfig):
        cfgs = [robots] * n
    else:
        cfgs = list(robots)
        if len(cfgs) != n:
            raise ValueError(f"{len(cfgs)} robot configs for {n} poses")

    boxes, wall_map, report = wall_boxes(
        occ, cell_size=config.wall_cell_size, min_free_fraction=config.min_free_fraction,
        keep_largest=config.keep_largest, exclude_border=config.exclude_border,
        opening=config.wall_opening, closing=config.wall_closing)

    spec = mujoco.MjSpec()
    spec.modelname = f"coverage_{occ.name or 'map'}_{n}robots"
    spec.option.timestep = config.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    # Blow-ups must be reported, not silently reset: keep NaNs/warnings, no auto-reset.
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    spec.visual.global_.offwidth = config.offscreen_size
    spec.visual.global_.offheight = config.offscreen_size
    spec.visual.quality.offsamples = 0      # MSAA costs ~4x on llvmpipe
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]

    w_m, h_m = wall_map.size_m
    res = wall_map.resolution
    center_local = np.array([w_m / 2, h_m / 2])
    cx, cy = occ.local_to_world(center_local)
    yaw0 = occ.origin[2]
    half_diag = 0.5 * math.hypot(w_m, h_m)
    spec.stat.center = [float(cx), float(cy), 0.0]
    spec.stat.extent = float(max(half_diag, 1.0))
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 50.0

    wb = spec.worldbody
    wb.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, dir=[0.3, 0.2, -1.0],
                 diffuse=[0.35, 0.35, 0.35], specular=[0, 0, 0], castshadow=False,
                 pos=[float(cx), float(cy), 10.0])
    # The collision floor is plain (group 3: top-down views; a textured plane costs ~3x on
    # llvmpipe at whole-map scale); a visual-only 1 m checker floor (group 5) just above it
    # is shown in chase views, where motion should read. Lidars ignore both groups.
    spec.add_texture(name="floor_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.80, 0.79, 0.75],
                     rgb2=[0.70, 0.69, 0.65], width=64, height=64)
    grid_mat = spec.add_material(name="floor_grid", texrepeat=[0.5, 0.5], texuniform=True,
                                 reflectance=0.0, specular=0.0, shininess=0.0)
    grid_mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "floor_grid"
    spec.add_material(name="floor", rgba=[0.78, 0.77, 0.73, 1.0], specular=0.0, shininess=0.0,
                      reflectance=0.0)
    spec.add_material(name="wall", rgba=[0.40, 0.42, 0.48, 1.0], specular=0.0, shininess=0.0,
                      reflectance=0.0)
    fsize = [half_diag + 1.0, half_diag + 1.0, 0.1]
    # The floor lives in its own static body: an infinite plane inside the world body's
    # bounding-volume tree would defeat the mid-phase for the wall boxes (measured: the
    # narrow phase on Willow drops from ~140 to ~50 us per step).
    floor = wb.add_body(name="floor", pos=[float(cx), float(cy), 0.0])
    floor.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=fsize,
                   material="floor", group=GROUP_FLOOR, friction=[1.0, 0.005, 0.0001],
                   contype=2, conaffinity=2)  # collision layer 2: wheels and casters only
    floor.add_geom(name="floor_grid", type=mujoco.mjtGeom.mjGEOM_PLANE, size=fsize,
                   pos=[0.0, 0.0, 0.0005], material="floor_grid", group=GROUP_FLOOR_GRID,
                   contype=0, conaffinity=0)

    # Walls: box centres in map-local metres, then through the origin pose.
    H = config.wall_height
    wall_quat = yaw_quat(yaw0)
    if len(boxes):
        lo = boxes[:, :2] * res
        hi = boxes[:, 2:] * res
        centres = occ.local_to_world(0.5 * (lo + hi))
        halves = 0.5 * (hi - lo)
        for k in range(len(boxes)):
            wb.add_geom(name=f"wall_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                        size=[float(halves[k, 0]), float(halves[k, 1]), H / 2],
                        pos=[float(centres[k, 0]), float(centres[k, 1]), H / 2],
                        quat=list(wall_quat), material="wall", group=GROUP_WALLS,
                        friction=[0.4, 0.005, 0.0001], contype=1, conaffinity=1)

    # Top-down orthographic camera (fovy = visible height in metres) framing the reachable
    # floor plus a margin, not the whole grid (Levine's building is a small part of its map).
    cells = np.argwhere(wall_map.free)
    lo_c, hi_c = cells.min(axis=0), cells.max(axis=0) + 1
    margin = 0.5
    lo_m = np.maximum(lo_c * res - margin, 0.0)
    hi_m = np.minimum(hi_c * res + margin, [w_m, h_m])
    tx, ty = occ.local_to_world(0.5 * (lo_m + hi_m))
    span = 1.04 * float(max(hi_m - lo_m))
    if span >= MAX_FOVY:  # MuJoCo refuses fovy >= 180 even for an orthographic camera
        warnings.warn(f"the map's floor spans {span:.0f} m: the top-down camera shows its middle "
                      f"{MAX_FOVY:.0f} m", stacklevel=3)
        span = MAX_FOVY
    wb.add_camera(name="topdown", pos=[float(tx), float(ty), H + 20.0],
                  quat=list(yaw_quat(yaw0)), proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
                  fovy=float(span))

    marker_r = config.marker_scale if config.marker_scale else max(0.17, span / 70.0)
    xml = Path(config.robot_xml) if config.robot_xml else robot_xml_path()
    for i, ((x, y, yaw), cfg) in enumerate(zip(poses, cfgs)):
        child = _robot_spec(xml, i, cfg, marker_r, H + 0.05)
        frame = wb.add_frame(pos=[x, y, BASE_Z], quat=list(yaw_quat(yaw)))
        spec.attach(child, prefix=f"robot_{i}/", frame=frame)

    model = spec.compile()

    handles = []
    for i, cfg in enumerate(cfgs):
        p = f"robot_{i}/"
        body = model.body(p + "base").id
        root = model.joint(p + "root")
        lw, rw = model.joint(p + "left_wheel"), model.joint(p + "right_wheel")
        geoms = tuple(int(g) for g in np.flatnonzero(
            np.isin(model.geom_bodyid, [body, model.body(p + "left_wheel").id,
                                        model.body(p + "right_wheel").id])))
        handles.append(RobotHandle(
            index=i, prefix=p, config=cfg, body=body, qpos_adr=int(root.qposadr[0]),
            qvel_adr=int(root.dofadr[0]), wheel_qvel=(int(lw.dofadr[0]), int(rw.dofadr[0])),
            actuators=(model.actuator(p + "left_wheel").id, model.actuator(p + "right_wheel").id),
            lidar_site=model.site(p + "lidar").id, chase_camera=model.camera(p + "chase").id,
            geoms=geoms))

    wheel_geom = model.geom("robot_0/left_wheel")
    lw_body = model.body("robot_0/left_wheel")
    rw_body = model.body("robot_0/right_wheel")
    drive = DiffDriveParams(
        wheel_radius=float(wheel_geom.size[0]),
        track=float(abs(lw_body.pos[1] - rw_body.pos[1])),
        max_wheel_speed=float(np.min(np.abs(model.actuator_ctrlrange[handles[0].actuators[0]]))))
    body_radius = float(model.geom("robot_0/chassis").size[0])
    wall_geoms = tuple(model.geom(f"wall_{k}").id for k in range(len(boxes)))
    return Scene(spec=spec, model=model, map=occ, wall_map=wall_map, boxes=boxes, walls=report,
                 robots=handles, drive=drive, body_radius=body_radius, config=config,
                 topdown_camera=model.camera("topdown").id, wall_geoms=wall_geoms)
