"""MuJoCo world: robot model, wall boxes, scene, control, contacts, lidar, stability, spawning."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coverage_env.maps import OccupancyMap, builtin_maps, load_map
from coverage_env.sim import (DiffDriveParams, MultiRobotSim, RobotConfig, SceneConfig,
                              SimulationUnstable, build_scene, merge_boxes, robot_xml_path,
                              spawn_poses, wall_boxes, wheel_speeds)
from coverage_env.sim.walls import boxes_to_mask

from conftest import shared_map

PINNED = tomllib.loads((Path(__file__).parent / "data" / "pinned.toml").read_text())


@pytest.fixture(scope="module")
def lshape() -> OccupancyMap:
    return load_map("lshape")


@pytest.fixture(scope="module")
def office() -> OccupancyMap:
    return load_map("office")


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Run in a temporary folder: MuJoCo writes MUJOCO_LOG.TXT on warnings."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ----------------------------------------------------------------------------- robot model
def test_robot_mjcf_is_menagerie_style() -> None:
    spec = mujoco.MjSpec.from_file(str(robot_xml_path()))
    model = spec.compile()
    for kind, n, obj in [("body", model.nbody, mujoco.mjtObj.mjOBJ_BODY),
                         ("joint", model.njnt, mujoco.mjtObj.mjOBJ_JOINT),
                         ("geom", model.ngeom, mujoco.mjtObj.mjOBJ_GEOM),
                         ("actuator", model.nu, mujoco.mjtObj.mjOBJ_ACTUATOR),
                         ("site", model.nsite, mujoco.mjtObj.mjOBJ_SITE),
                         ("sensor", model.nsensor, mujoco.mjtObj.mjOBJ_SENSOR)]:
        start = 1 if kind == "body" else 0       # body 0 is the world
        for i in range(start, n):
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {kind} {i}"
    assert model.nu == 2 and model.nsensor >= 2 and model.nsite >= 1
    for cls in ("diffbot", "wheel", "caster", "chassis", "visual", "marker"):
        assert spec.find_default(cls) is not None, cls
    # velocity actuators with ctrl and force limits
    assert model.actuator_ctrllimited.all() and model.actuator_forcelimited.all()
    assert (model.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED).all()
    assert (model.actuator_biasprm[:, 2] < 0).all()        # velocity servo: bias -kv * qvel
    # sphere wheels, frictionless casters that win the contact (priority)
    for name in ("left_wheel", "right_wheel"):
        assert model.geom(name).type == mujoco.mjtGeom.mjGEOM_SPHERE
    for name in ("caster_front", "caster_rear"):
        g = model.geom(name)
        assert g.priority[0] == 1 and g.condim[0] == 1 and np.all(g.friction == 0)
    # realistic size and mass for a small indoor robot
    mass = model.body_subtreemass[model.body("base").id]
    diameter = 2 * model.geom("chassis").size[0]
    assert 2.0 <= mass <= 6.0 and 0.3 <= diameter <= 0.4
    r = model.geom("left_wheel").size[0]
    track = abs(model.body("left_wheel").pos[1] - model.body("right_wheel").pos[1])
    assert 0.02 <= r <= 0.06 and 0.15 <= track <= 0.35
    # the lidar scans above the wheels and inside the chassis height
    lidar_z = model.site("lidar").pos[2]
    chassis = model.geom("chassis")
    assert lidar_z > model.body("left_wheel").pos[2] + r
    assert chassis.pos[2] - chassis.size[1] < lidar_z < chassis.pos[2] + chassis.size[1]


@settings(max_examples=200, deadline=None)
@given(v=st.floats(-3, 3), w=st.floats(-20, 20))
def test_wheel_speeds_within_limits_and_keep_curvature(v: float, w: float) -> None:
    p = DiffDriveParams(wheel_radius=0.035, track=0.23, max_wheel_speed=20.0)
    wl, wr = wheel_speeds(v, w, p, max_linear=0.6, max_angular=2.5)
    assert abs(wl) <= 20.0 + 1e-9 and abs(wr) <= 20.0 + 1e-9
    v_out = p.wheel_radius * (wl + wr) / 2
    w_out = p.wheel_radius * (wr - wl) / p.track
    vc, wc = np.clip(v, -0.6, 0.6), np.clip(w, -2.5, 2.5)
    assert abs(v_out) <= abs(vc) + 1e-9 and abs(w_out) <= abs(wc) + 1e-9
    # same direction of travel and same curvature (a common scale factor)
    assert v_out * vc >= -1e-12 and w_out * wc >= -1e-12
    assert abs(v_out * wc - w_out * vc) < 1e-9
    if abs(vc) / p.wheel_radius + abs(wc) * p.track / 2 / p.wheel_radius <= 20.0:
        assert v_out == pytest.approx(vc, abs=1e-9) and w_out == pytest.approx(wc, abs=1e-9)


def test_wheel_speeds_rejects_nan() -> None:
    with pytest.raises(ValueError):
        wheel_speeds(float("nan"), 0.0, DiffDriveParams(0.035, 0.23, 20.0))


# ----------------------------------------------------------------------------- walls
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), p=st.floats(0.1, 0.9))
def test_merge_boxes_cover_walls_exactly(seed: int, p: float) -> None:
    rng = np.random.default_rng(seed)
    solid = rng.random((30, 25)) < p
    boxes = merge_boxes(solid)
    covered = boxes_to_mask(boxes, solid.shape)
    assert not (covered & ~solid).any()                       # never covers free space
    near_free = solid & ~np.all([np.roll(np.roll(~solid, a, 0), b, 1) == 0
                                 for a in (-1, 0, 1) for b in (-1, 0, 1)], axis=0)
    # every solid cell with a free 8-neighbour (inside the grid) is covered
    inner = np.zeros_like(solid)
    inner[1:-1, 1:-1] = True
    assert not (near_free & inner & ~covered).any()
    assert len(boxes) <= solid.sum()


def test_wall_box_counts_builtin(lshape, office) -> None:
    """Exact walls at full resolution; box counts are pinned regression values
    (tests/data/pinned.toml), the same numbers the README quotes."""
    b, wm, rep = wall_boxes(lshape)
    assert rep.n_boxes == len(b) == PINNED["wall_boxes"]["lshape"]
    assert rep.blocked_free_cells == 0 and rep.opened_obstacle_cells == 0
    assert np.array_equal(wm.free, lshape.free)
    b, wm, rep = wall_boxes(office)
    assert rep.n_boxes == len(b) == PINNED["wall_boxes"]["office"]
    assert rep.blocked_free_cells == 0 and rep.opened_obstacle_cells == 0
    # the boxes reproduce the map exactly: uncovered cells == free cells
    covered = boxes_to_mask(np.maximum(b, 0), office.shape)
    assert np.array_equal(~covered, office.free)


def test_willow_wall_boxes_are_the_readme_figures() -> None:
    """README: Willow 4,640 boxes at full resolution, 1,754 pooled to 0.2 m at a cost of
    1.6 % of its free cells.  Counts pinned (tests/data/pinned.toml); the fraction within
    the README's rounding (1.55 % to 1.65 %); full resolution is exact."""
    occ = load_map(shared_map("willow"))
    b, wm, rep = wall_boxes(occ)
    assert rep.n_boxes == len(b) == PINNED["wall_boxes"]["willow_full"]
    assert rep.blocked_free_cells == 0 and rep.opened_obstacle_cells == 0
    floor = occ.largest_component()                  # the scene keeps the robots' component
    assert np.array_equal(wm.free, floor.free)
    assert not (boxes_to_mask(np.maximum(b, 0), occ.shape) & floor.free).any()  # no box on the floor
    _, wm, rep = wall_boxes(occ, cell_size=0.2)
    assert rep.n_boxes == PINNED["wall_boxes"]["willow_pooled_0_2"]
    assert 0.0155 <= rep.blocked_fraction < 0.0165
    assert rep.blocked_fraction == pytest.approx(rep.blocked_free_cells / floor.n_free)


def test_wall_simplification_reports_cost(office) -> None:
    _, wm, rep = wall_boxes(office, cell_size=0.2)
    assert rep.cell_size == 0.2 and wm.resolution == 0.2
    assert rep.blocked_free_cells + rep.opened_obstacle_cells > 0   # pooling is not free
    assert "wall boxes" in str(rep)


# ----------------------------------------------------------------------------- scene
def test_scene_structure(office) -> None:
    poses = [(2.0, 2.0, 0.0), (3.0, 2.0, 1.0), (2.0, 3.0, 2.0)]
    cfgs = [RobotConfig(lidar_range=2.0), RobotConfig(lidar_range=4.0, lidar_rays=90),
            RobotConfig(lidar_range=6.0)]
    s = build_scene(office, poses, robots=cfgs)
    m = s.model
    assert m.nu == 6 and s.n_robots == 3
    assert [r.prefix for r in s.robots] == ["robot_0/", "robot_1/", "robot_2/"]
    assert [r.sensor_radius for r in s.robots] == [2.0, 4.0, 6.0]   # heterogeneous footprints
    names = {m.geom(i).name for i in range(m.ngeom)}
    walls = [n for n in names if n.startswith("wall_")]
    assert len(walls) == s.walls.n_boxes == len(s.boxes) > 0
    assert {"floor", "robot_0/chassis", "robot_2/left_wheel"} <= names
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == pytest.approx(0.005)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET
    assert m.vis.quality.offsamples == 0
    assert s.topdown_camera >= 0 and all(r.chase_camera >= 0 for r in s.robots)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for r, (x, y, _) in zip(s.robots, poses):
        assert d.xpos[r.body][:2] == pytest.approx((x, y), abs=1e-9)


def test_scene_errors(office) -> None:
    with pytest.raises(ValueError):
        build_scene(office, [])
    with pytest.raises(ValueError):
        build_scene(office, [(1.0, 2.0)])
    with pytest.raises(ValueError):
        build_scene(office, [(1, 1, 0)], robots=[RobotConfig(), RobotConfig()])
    with pytest.raises(ValueError):
        SceneConfig(timestep=0.005, control_dt=0.0123)


def test_map_origin_and_yaw_are_applied() -> None:
    f = np.ones((40, 20), bool)
    f[:, 0] = f[:, -1] = f[0, :] = f[-1, :] = False
    m = OccupancyMap(f, 0.1, (5.0, -3.0, math.pi / 2))
    s = build_scene(m, [tuple(m.cell_to_world(20, 10)) + (0.0,)])
    model = s.model
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    # wall boxes rotated by 90 degrees: the long side of the grid (x, 4 m) runs along world y
    lo = np.min([d.geom_xpos[i] - np.abs(d.geom_xmat[i].reshape(3, 3)) @ model.geom_size[i]
                 for i in s.wall_geoms], axis=0)
    hi = np.max([d.geom_xpos[i] + np.abs(d.geom_xmat[i].reshape(3, 3)) @ model.geom_size[i]
                 for i in s.wall_geoms], axis=0)
    # (boxes may reach one cell past the grid: the fence ring added around it)
    assert lo[:2] == pytest.approx((5.0 - 2.0 - 0.1, -3.0 - 0.1), abs=1e-6)
    assert hi[:2] == pytest.approx((5.0 + 0.1, 1.0 + 0.1), abs=1e-6)
    # and the robot placed at the grid's centre cell is at its rotated world position
    assert d.xpos[s.robots[0].body][:2] == pytest.approx((5.0 - 1.05, -3.0 + 2.05), abs=1e-9)


# ----------------------------------------------------------------------------- control & contacts
def test_drive_straight_and_spin(lshape) -> None:
    sim = MultiRobotSim(lshape, poses=[(1.0, 1.0, 0.0), (8.0, 8.0, 0.0)])
    for _ in range(20):                                       # 2 s
        sim.step([[0.3, 0.0], [0.0, 1.0]])
    p = sim.poses()
    assert p[0, 0] - 1.0 == pytest.approx(0.6, abs=0.06)     # 0.3 m/s for 2 s (spin-up lag)
    assert abs(p[0, 1] - 1.0) < 0.02 and abs(p[0, 2]) < 0.05
    assert p[1, 2] == pytest.approx(2.0, abs=0.15)           # 1 rad/s for 2 s
    assert np.hypot(p[1, 0] - 8.0, p[1, 1] - 8.0) < 0.03     # spins in place
    v = sim.velocities()
    assert v[0, 0] == pytest.approx(0.3, abs=0.02) and v[1, 1] == pytest.approx(1.0, abs=0.05)
    assert sim.data.warning.number.sum() == 0


def test_wheel_speed_limits_respected(lshape) -> None:
    sim = MultiRobotSim(lshape, poses=[(5.0, 1.0, 0.0)], robots=RobotConfig(max_linear=5.0))
    for _ in range(10):
        ctrl = sim.set_commands([[5.0, 0.0]])
        sim.step()
    lim = sim.model.actuator_ctrlrange[:, 1]
    assert np.all(np.abs(ctrl) <= lim + 1e-12)
    assert sim.velocities()[0, 0] <= sim.scene.drive.max_linear + 0.02


def test_no_robot_passes_through_a_wall(lshape) -> None:
    # full speed into the outer wall, into the L obstacle, and diagonally into a corner
    poses = [(8.5, 5.0, 0.0), (2.0, 5.0, 0.0), (8.5, 8.5, math.pi / 4)]
    sim = MultiRobotSim(lshape, poses=poses, robots=RobotConfig(max_linear=1.0))
    r = sim.scene.body_radius
    for _ in range(80):                                       # 8 s pushing against walls
        sim.step([[1.0, 0.0]] * 3)
        p = sim.poses()
        assert np.all(lshape.is_free_world(p[:, :2]))
    d = lshape.distance_to_obstacle()
    for x, y, _ in sim.poses():
        ix, iy = lshape.world_to_cell(x, y)
        assert d[ix, iy] >= r - 0.03                          # stopped at the wall, not in it
    assert sim.poses()[0, 0] == pytest.approx(9.9 - r, abs=0.03)
    assert sim.poses()[1, 0] == pytest.approx(3.0 - r, abs=0.03)


def test_robots_collide_with_each_other(lshape) -> None:
    sim = MultiRobotSim(lshape, poses=[(6.0, 8.0, 0.0), (8.0, 8.0, math.pi)])
    for _ in range(50):                                       # head-on, then pushing
        sim.step([[0.5, 0.0], [0.5, 0.0]])
        p = sim.poses()
        assert np.hypot(*(p[0, :2] - p[1, :2])) >= 2 * sim.scene.body_radius - 0.02
    assert sim.poses()[0, 0] < sim.poses()[1, 0]              # nobody passed the other


def test_builtin_maps_4_robots_10_seconds_zero_warnings(in_tmp) -> None:
    """Menagerie-style model test: every built-in map, 4 robots, 10 s of random commands."""
    for name in builtin_maps():
        rng = np.random.default_rng(7)
        sim = MultiRobotSim(load_map(name), n_robots=4, seed=11)
        for k in range(100):
            if k % 5 == 0:
                cmd = np.column_stack([rng.uniform(-0.6, 0.8, 4), rng.uniform(-3, 3, 4)])
            info = sim.step(cmd)
            assert info["ok"]
        assert sim.time == pytest.approx(10.0)
        assert sim.data.warning.number.sum() == 0, name
        assert sim.check() is None
        assert np.all(sim.map.is_free_world(sim.poses()[:, :2]))
    assert not (in_tmp / "MUJOCO_LOG.TXT").exists()


# ----------------------------------------------------------------------------- lidar
def test_lidar_ranges_match_geometry(lshape) -> None:
    # robot at (4, 1) facing +x: west wall face at x = 0.1, south at y = 0.1, the L at y = 2.5
    sim = MultiRobotSim(lshape, poses=[(4.0, 1.0, 0.0)], robots=RobotConfig(lidar_range=4.0,
                                                                             lidar_rays=4))
    scan = sim.lidar()
    ang = (scan.angles[0] + np.pi) % (2 * np.pi) - np.pi
    rng_by_dir = {round(math.degrees(a)) % 360: r for a, r in zip(ang, scan.ranges[0])}
    hit_by_dir = {round(math.degrees(a)) % 360: h for a, h in zip(ang, scan.hit[0])}
    assert rng_by_dir[0] == pytest.approx(4.0) and not hit_by_dir[0]   # east: 5.9 m > range
    assert rng_by_dir[90] == pytest.approx(1.5, abs=0.01)              # north: the L's foot
    assert rng_by_dir[180] == pytest.approx(3.9, abs=0.01)             # west wall
    assert rng_by_dir[270] == pytest.approx(0.9, abs=0.01)             # south wall
    assert all(sim.model.geom(g).name.startswith("wall_") for g in scan.geom[0] if g >= 0)


def test_lidar_excludes_own_robot_and_sees_others(lshape) -> None:
    cfg = RobotConfig(lidar_range=1.5, lidar_rays=360)
    sim = MultiRobotSim(lshape, poses=[(7.0, 6.0, 0.3)], robots=cfg)
    scan = sim.lidar()
    assert not scan.hit[0].any() and np.all(scan.ranges[0] == 1.5)   # own geoms never hit
    sim = MultiRobotSim(lshape, poses=[(7.0, 6.0, 0.0), (8.0, 6.0, 0.0)], robots=cfg)
    scan = sim.lidar()
    i = int(np.argmin(np.abs(scan.angles[0])))
    assert scan.hit[0][i] and scan.ranges[0][i] == pytest.approx(1.0 - 0.17, abs=0.01)
    assert sim.model.geom(scan.geom[0][i]).name == "robot_1/chassis"
    ends = scan.endpoints(0)
    assert ends[i] == pytest.approx((7.83, 6.0), abs=0.01)


def test_lidar_inside_points_lie_in_the_wall_each_ray_hit(office) -> None:
    """``LidarScan.inside``: for every ray that hit a wall, a point within a micrometre of the
    hit point's projection into the wall box, inside that box and in an occupied map cell
    (never a free one, where the point a margin beyond the hit along the ray can be);
    NaN for rays that hit nothing or another robot's chassis (not a box)."""
    sim = MultiRobotSim(office, n_robots=4, seed=3, robots=RobotConfig(lidar_range=4.0, lidar_rays=360))
    m, d = sim.model, sim.data
    n_along_free = 0
    for step in range(3):
        sim.step([[0.4, 0.3], [0.4, -0.3], [0.2, 0.5], [0.3, 0.0]] if step else [[0, 0]] * 4)
        scan = sim.lidar()
        for k in range(4):
            ins, hit, gid = scan.inside[k], scan.hit[k], scan.geom[k]
            assert ins.shape == (len(hit), 2)
            box = hit & (gid >= 0)
            box[box] = m.geom_type[gid[box]] == mujoco.mjtGeom.mjGEOM_BOX
            assert np.isnan(ins[~box]).all() and np.isfinite(ins[box]).all()
            g = gid[box]
            rot = d.geom_xmat[g].reshape(-1, 3, 3)[:, :2, :2]
            loc = np.einsum("nji,nj->ni", rot, ins[box] - d.geom_xpos[g, :2])
            assert (np.abs(loc) <= m.geom_size[g, :2]).all()            # inside the box it hit
            ends = scan.endpoints(k)[box]
            assert np.abs(ins[box] - ends).max() < 0.01                 # at the hit point
            cells = office.world_to_cell(*ins[box].T).reshape(-1, 2)
            assert not office.free[cells[:, 0], cells[:, 1]].any()      # a wall cell
            a = scan.angles[k][box]
            along = office.world_to_cell(*(ends + 0.25 * office.resolution
                                           * np.stack([np.cos(a), np.sin(a)], -1)).T).reshape(-1, 2)
            n_along_free += int(office.free[along[:, 0], along[:, 1]].sum())
    assert n_along_free > 0   # the rule it replaces: a margin along the ray, sometimes free


def test_lidar_heterogeneous_and_rotation(lshape) -> None:
    cfgs = [RobotConfig(lidar_range=1.0, lidar_rays=8),
            RobotConfig(lidar_range=3.0, lidar_rays=50, lidar_fov=math.pi)]
    sim = MultiRobotSim(lshape, poses=[(5.0, 9.0, 0.0), (1.0, 5.0, math.pi)], robots=cfgs)
    scan = sim.lidar()
    assert [len(r) for r in scan.ranges] == [8, 50]
    assert np.all(scan.ranges[0] <= 1.0) and np.all(scan.ranges[1] <= 3.0)
    # robot 1 faces west (-x): its middle ray hits the west wall at 0.9 m
    mid = len(scan.ranges[1]) // 2
    assert scan.angles[1][mid] == pytest.approx(math.pi, abs=0.04)
    assert scan.ranges[1][mid] == pytest.approx(0.9, abs=0.02)
    assert scan.max_range.tolist() == [1.0, 3.0]
    only1 = sim.lidar(robots=[1])
    assert len(only1.ranges[0]) == 0 and np.allclose(only1.ranges[1], scan.ranges[1])


# ----------------------------------------------------------------------------- stability
def test_nan_state_raises(lshape, in_tmp) -> None:
    sim = MultiRobotSim(lshape, poses=[(2, 1, 0), (5, 9, 0)])
    sim.step([[0.2, 0.0]] * 2)
    sim.data.qvel[sim.scene.robots[1].qvel_adr] = np.nan
    with pytest.raises(SimulationUnstable) as e:
        sim.step()
    assert "robot 1" in str(e.value) or e.value.robot == 1


def test_mujoco_warning_is_reported_not_reset(lshape, in_tmp) -> None:
    sim = MultiRobotSim(lshape, poses=[(2, 1, 0)], strict=False)
    sim.step([[0.2, 0.0]])
    before = sim.poses().copy()
    sim.data.qvel[0] = 1e12                                  # beyond MuJoCo's BADQVEL limit
    info = sim.step()
    assert not info["ok"] and "BADQVEL" in info["failure"]
    assert isinstance(sim.failure, SimulationUnstable)
    # not silently reset to the initial pose: the state is left as it blew up
    assert sim.time > 0.1 - 1e-9 and not np.allclose(sim.poses(), before, equal_nan=True)
    with pytest.raises(SimulationUnstable, match="earlier failure"):
        sim.step()
    sim.reset()
    assert sim.failure is None and sim.step([[0.1, 0.0]])["ok"]


@pytest.mark.parametrize("what", ["spin", "tilt", "speed", "sink"])
def test_bounded_blowups_are_detected(lshape, what: str) -> None:
    sim = MultiRobotSim(lshape, poses=[(2, 1, 0), (5, 9, 0)])
    h = sim.scene.robots[1]
    if what == "spin":
        sim.data.qvel[h.wheel_qvel[0]] = 1e5
    elif what == "tilt":
        q = np.array([math.cos(0.6), math.sin(0.6), 0.0, 0.0])  # 69 deg about x
        sim.data.qpos[h.qpos_adr + 2] = 0.2
        sim.data.qpos[h.qpos_adr + 3:h.qpos_adr + 7] = q
    elif what == "speed":
        sim.data.qvel[h.qvel_adr] = 50.0
    else:
        sim.data.qpos[h.qpos_adr + 2] = -0.3
    with pytest.raises(SimulationUnstable) as e:
        sim.step()
    assert e.value.robot == 1


# ----------------------------------------------------------------------------- spawning
def test_spawn_clearance_and_separation(office) -> None:
    poses = spawn_poses(office, 8, rng=3, body_radius=0.17, clearance=0.2, separation=0.5)
    d = office.distance_to_obstacle()
    for x, y, yaw in poses:
        ix, iy = office.world_to_cell(x, y)
        assert d[ix, iy] >= 0.37 - 1e-9 and -math.pi <= yaw < math.pi
    dist = np.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
    assert dist[~np.eye(8, dtype=bool)].min() >= 0.84 - 1e-9
    assert np.array_equal(poses, spawn_poses(office, 8, rng=3, body_radius=0.17, clearance=0.2,
                                             separation=0.5))
    with pytest.raises(ValueError):
        spawn_poses(OccupancyMap(np.ones((10, 10), bool), 0.05), 2)   # 0.5 m room


def test_spawned_sim_is_at_rest_and_stable(office) -> None:
    sim = MultiRobotSim(office, n_robots=6, seed=5)
    p0 = sim.poses()
    for _ in range(10):
        sim.step(np.zeros((6, 2)))
    assert np.abs(sim.poses() - p0).max() < 1e-3                # no ejection at spawn


# ----------------------------------------------------------------------------- real maps
# Levine's outside is light grey (free under the default free_thresh) and joins the corridors.
REAL = {"willow": {}, "intel": {}, "levine": {"free_thresh": 0.1}, "stata": {}}


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_maps_build_and_step(name: str, in_tmp) -> None:
    occ = load_map(shared_map(name), **REAL[name])
    cfg = SceneConfig(wall_cell_size=0.2 if occ.resolution < 0.2 else None)
    sim = MultiRobotSim(occ, n_robots=4, seed=0, config=cfg)
    assert 0 < sim.scene.walls.n_boxes < 5000
    rng = np.random.default_rng(0)
    for _ in range(10):                                        # 1 s
        sim.step(np.column_stack([rng.uniform(0, 0.5, 4), rng.uniform(-2, 2, 4)]))
    assert sim.data.warning.number.sum() == 0
    assert all(len(r) == 180 for r in sim.lidar().ranges)
    # the robots stay on the floor the physics was built from
    assert np.all(sim.map.is_free_world(sim.poses()[:, :2]))


@settings(max_examples=50, deadline=None)
@given(cmd=st.lists(st.tuples(st.floats(-3, 3), st.floats(-20, 20)), min_size=3, max_size=3))
def test_set_commands_matches_wheel_speeds(lshape, cmd) -> None:
    """The simulator's vectorised mapping agrees with the documented scalar one."""
    cfgs = [RobotConfig(max_linear=0.4), RobotConfig(max_angular=1.0), RobotConfig()]
    sim = _three_robots(lshape, cfgs)
    ctrl = sim.set_commands(cmd)
    for h, (v, w) in zip(sim.scene.robots, cmd):
        ref = wheel_speeds(v, w, sim.scene.drive, h.config.max_linear, h.config.max_angular)
        assert ctrl[list(h.actuators)] == pytest.approx(ref, abs=1e-9)
    with pytest.raises(ValueError):
        sim.set_commands([[np.nan, 0.0]] * 3)
    with pytest.raises(ValueError):
        sim.set_commands([[0.0, 0.0]] * 2)


_SIM_CACHE: dict = {}


def _three_robots(occ, cfgs):
    key = id(occ)
    if key not in _SIM_CACHE:
        _SIM_CACHE[key] = MultiRobotSim(occ, poses=[(2, 1, 0), (5, 9, 0), (8, 1, 0)], robots=cfgs)
    return _SIM_CACHE[key]


def test_sim_benchmark_runs(capsys) -> None:
    """The benchmark's entry point runs and reports (numbers are printed, not asserted)."""
    from coverage_env.bench.sim import main

    res = main(["--quick", "--no-render", "--maps", "lshape"])
    out = capsys.readouterr().out
    assert "control step" in out and "rays/s" in out
    # the bench's scene is the office with its exact walls (pinned count, as above)
    assert res["office"]["wall_boxes"] == PINNED["wall_boxes"]["office"]
    assert res["walls"]["lshape/full"].n_boxes == PINNED["wall_boxes"]["lshape"]
    # the control step is the physics plus the lidar, and the report prints what it returns
    o = res["office"]
    assert o["control_step_ms"] == pytest.approx(o["physics_ms"] + o["lidar_ms"], rel=1e-9)
    assert f"control step             {o['control_step_ms']:6.2f} ms" in out


def test_mark_scan_sees_free_cells_and_hits_walls(lshape) -> None:
    from coverage_env.sim import mark_scan

    sim = MultiRobotSim(lshape, poses=[(4.0, 1.0, 0.3)], robots=RobotConfig(lidar_range=3.0,
                                                                             lidar_rays=360))
    grid = sim.map.resample(0.1)
    scan = sim.lidar()
    seen, hit = mark_scan(scan, grid)
    assert not (seen & ~grid.free).any()                 # rays never mark an obstacle as seen
    assert hit.any() and not (hit & grid.free).all()
    assert (hit & ~grid.free).sum() >= 0.9 * hit.sum()   # hits land on obstacle cells
    # the seen set is the visible disc: all of it within range of the lidar ...
    cells = grid.cell_to_world(np.argwhere(seen))
    assert np.hypot(*(cells - scan.origins[0][:2]).T).max() <= 3.0 + 0.08
    # ... it includes the cell under the robot and the free cells straight ahead ...
    ix, iy = grid.world_to_cell(4.0, 1.0)
    assert seen[ix, iy] and seen[ix + 10, iy + 3]
    # ... but not a free cell in range hidden behind the L's bar (the ray to it is blocked)
    ix, iy = grid.world_to_cell(2.5, 3.5)
    assert grid.free[ix, iy] and np.hypot(4.0 - 2.5, 1.0 - 3.5) < 3.0 and not seen[ix, iy]
    # accumulation in place
    seen2, _ = mark_scan(scan, grid, seen=np.zeros(grid.shape, bool))
    assert np.array_equal(seen, seen2)


def test_invalid_start_poses_are_rejected(lshape) -> None:
    with pytest.raises(ValueError, match="reachable floor"):
        MultiRobotSim(lshape, poses=[(4.0, 5.0, 0.0)])                # inside the L
    with pytest.raises(ValueError, match="overlap"):
        MultiRobotSim(lshape, poses=[(2.0, 1.0, 0.0), (2.2, 1.0, 0.0)])
    sim = MultiRobotSim(lshape, poses=[(2.0, 1.0, 0.0)])
    with pytest.raises(ValueError):
        sim.reset([(0.01, 0.01, 0.0)])                               # in the outer wall
