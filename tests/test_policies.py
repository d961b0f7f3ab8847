"""The reference policy and the team geometry it shares with the env: outcomes, not internals."""

from __future__ import annotations

import types

import numpy as np
import pytest

import coverage_env
from coverage_env.geometry import GridSpace, geodesic_voronoi, lloyd
from coverage_env.policies import GeodesicLloydPolicy, RoomKeeper
from coverage_env.exploration import power_offsets
from coverage_env.tasks import TeamPlanner


def _episode(env, policy, seed, keepers=()):
    obs, infos = env.reset(seed=seed)
    policy.reset()
    for kp in keepers:
        kp.reset(obs)
    first = infos["robot_0"]
    steps = 0
    track = []
    while env.agents:
        act = policy(obs)
        for kp in keepers:
            act.update(kp(obs))
        obs, rew, term, trunc, infos = env.step(act)
        steps += 1
        track.append(env.sim.poses()[:, :2].copy())
    return first, infos["robot_0"], term["robot_0"], steps, np.array(track)


def test_office_exploration_converges_within_the_episode():
    """The issue's bar: the reference policy explores the reachable office within the
    default episode length (1500 steps).  Measured seeds 0 / 1: done at 639 / 914 steps,
    99 % explored at 626 / 687 (README)."""
    env = coverage_env.parallel_env("office_exploration")
    first, last, terminated, steps, _ = _episode(env, GeodesicLloydPolicy(env), seed=0)
    assert terminated and steps < env.scenario.max_cycles
    assert last["explored_fraction"] >= env.scenario.explore_done
    assert last["sim_failure"] == 0.0
    assert last["H"] < first["H"]
    # measured 0 robot-steps in contact on seeds 0-2 since the guard slides past teammates
    # (28 before on seed 0); a few grazes would not be a behaviour change
    assert env._collisions_total.sum() < 10


def test_l_shape_coverage_reaches_rest_near_the_point_robot_lloyd_optimum():
    """Physical robots under the reference policy vs the geometry layer's point-robot Lloyd
    descent from the same start: the env's final H may not be worse by more than 5 %
    (measured on seed 0: 598.9 for the robots at rest after 87 steps, against the point
    descent from their start)."""
    env = coverage_env.parallel_env("l_shape_coverage")
    policy = GeodesicLloydPolicy(env)
    first, last, terminated, steps, track = _episode(env, policy, seed=0)
    assert terminated and last["at_rest"] == 1.0
    start = track[0]
    ref = lloyd(env.planner.space, env.planner.to_chart(start), steps=300)
    assert last["H"] < 1.05 * ref.H[-1]
    assert last["H"] < 0.75 * first["H"]               # measured 598.9 / 884.5 = 0.68 (seed 0)


@pytest.mark.parametrize("seed", [0, 2])
def test_office_coverage_comes_to_rest(seed):
    """office_coverage ends at rest, not at truncation (measured: seed 0 at rest at step 200
    with H 4874.49, seed 2 at 236 with H 4406.44).  Under the plain rule, every |u_k| below
    rest_tol, it never would: seed 0's robot 3 stays pressed towards a wall with |u| = 0.22,
    which the criterion discounts (its rest_speed is 0.002 while its speed_ref is not small).
    Seed 2 ran to truncation while the wall fallback could pick a target in the disc the
    configuration space leaves open round the robot: robot 0 headed for a cell 7.5 cm from a
    wall, which the guard never let it reach (targets are now clear cells)."""
    env = coverage_env.parallel_env("office_coverage")
    policy = GeodesicLloydPolicy(env)
    obs, infos = env.reset(seed=seed)
    policy.reset()
    while env.agents:
        obs, _, term, trunc, infos = env.step(policy(obs))
    assert all(term.values()) and not any(trunc.values())
    last = [infos[a] for a in env.possible_agents]
    assert all(i["at_rest"] == 1.0 and i["rest_speed"] < env.scenario.rest_tol for i in last)
    assert max(i["speed_ref"] for i in last) > 2 * env.scenario.rest_tol   # the wall push
    assert last[0]["step"] < 300


def test_policy_needs_no_simulator_and_shares_the_envs_tessellation():
    env = coverage_env.parallel_env("office_exploration", max_cycles=30)
    static = dict(scenario=env.scenario, grid=env.grid, possible_agents=env.possible_agents,
                  max_linear=env.max_linear, max_angular=env.max_angular,
                  body_radius=env.body_radius, control_dt=env.control_dt)
    # no sim, belief or planner: observations only
    alone = GeodesicLloydPolicy(types.SimpleNamespace(**static))
    # the env's planner given: its cache is shared
    shared = GeodesicLloydPolicy(types.SimpleNamespace(**static, planner=env.planner))
    assert shared.planner is env.planner and alone.planner is not env.planner
    obs, _ = env.reset(seed=4)
    alone.reset()
    shared.reset()
    for _ in range(10):
        obs, *_ = env.step(shared(obs))
    shared(obs)
    # computed once per step: the policy found the env's geometry of this step in the cache
    assert shared.last_geometry is env.geometry
    # and a cold computation from the observations alone gives the same tessellation
    alone(obs)
    assert alone.last_geometry is not env.geometry
    np.testing.assert_array_equal(alone.last_geometry.tess.owner, env.geometry.tess.owner)
    assert alone.last_geometry.H == env.geometry.H


def test_config_fields_and_keyword_overrides():
    """``GeodesicLloydPolicy(env, config=LloydConfig(...))``; keyword overrides replace
    fields of it (``make_policy(name, env, gain=0.5)``); an unknown key, one of the removed
    options included, is a TypeError that says so; the history window is ``stuck_steps``."""
    import dataclasses

    from coverage_env.policies import LloydConfig

    env = coverage_env.parallel_env("office_exploration", max_cycles=3)
    base = LloydConfig(view_reach=2.0, stuck_steps=7)
    pol = GeodesicLloydPolicy(env, config=base, gain=0.5)
    assert pol.config == dataclasses.replace(base, gain=0.5) and base.gain == 1.0
    assert all(r.history.maxlen == 7 for r in pol._robots.values())
    assert GeodesicLloydPolicy(env).config == LloydConfig()
    assert LloydConfig().stuck_steps == 40 and isinstance(LloydConfig(gain=1).gain, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.gain = 2.0
    with pytest.raises(TypeError, match="unknown LloydConfig field.*'gian'.*known: gain"):
        GeodesicLloydPolicy(env, gian=0.5)
    with pytest.raises(TypeError, match="view_always: removed"):
        GeodesicLloydPolicy(env, view_always=False)
    with pytest.raises(ValueError, match="stuck_steps must be at least 1"):
        LloydConfig(stuck_steps=0)
    with pytest.raises(TypeError, match="must be an integer"):
        LloydConfig(commit_steps=1.5)
    with pytest.raises(TypeError, match="config must be a LloydConfig"):
        GeodesicLloydPolicy(env, config={"gain": 0.5})


def test_modes_say_what_drives_each_robot():
    """``policy.modes``: one entry per team robot present, updated every call, from
    ``MODES``; the law drives at the start; on the office robots fall back (a ``goto:``
    mode) within the first 120 steps (seed 0); an external robot never appears."""
    from coverage_env.policies.lloyd import MODES

    env = coverage_env.parallel_env("office_exploration", max_cycles=120)
    policy = GeodesicLloydPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    assert policy.modes == {}
    seen = []
    while env.agents:
        act = policy(obs)
        assert set(policy.modes) == set(act) == set(env.agents)
        seen.append(dict(policy.modes))
        obs, *_ = env.step(act)
    assert set(seen[0].values()) == {"law"}
    assert {m for step in seen for m in step.values()} <= set(MODES)
    assert any(m.startswith("goto:") for step in seen for m in step.values())
    het = coverage_env.parallel_env("office_exploration_heterogeneous", max_cycles=3)
    hp = GeodesicLloydPolicy(het)
    obs, _ = het.reset(seed=0)
    hp.reset()
    hp(obs)
    assert set(hp.modes) == {"robot_1", "robot_2", "robot_3"}


def test_external_robot_gets_no_action_and_the_room_keeper_stays_in_its_room():
    env = coverage_env.parallel_env("office_exploration_heterogeneous", max_cycles=250)
    policy = GeodesicLloydPolicy(env)
    keeper = RoomKeeper(env, robot=0)
    obs, _ = env.reset(seed=2)
    assert "robot_0" not in policy(obs)
    _, last, _, _, track = _episode(env, policy, seed=2, keepers=[keeper])
    start = track[0, 0]
    dist = np.linalg.norm(track[:, 0] - start, axis=1)
    assert dist.max() < keeper.radius + 0.3            # it patrols near its start...
    assert np.ptp(track[:, 0], axis=0).max() > 0.8     # ...and does move
    # same room: every visited cell is in the start's connected free region of the disc
    from scipy import ndimage
    g = env.grid
    ij = lambda p: tuple(np.floor(env.planner.to_chart(p) / g.resolution).astype(int))  # noqa: E731
    nx, ny = g.shape
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * g.resolution, (np.arange(ny) + 0.5) * g.resolution, indexing="ij")
    c = env.planner.to_chart(start)
    disc = (X - c[0]) ** 2 + (Y - c[1]) ** 2 <= (keeper.radius + 0.3) ** 2
    lab, _ = ndimage.label(env.truth_free & disc)
    assert {int(lab[ij(p)]) for p in track[:, 0]} == {int(lab[ij(start)])}
    assert last["sim_failure"] == 0.0


@pytest.mark.parametrize("scale_name", ["explored metric", "unit metric"])
def test_power_offsets_larger_radius_larger_cell_without_swallowing(scale_name):
    """Offsets c_k = s (R_max^2 - R_k^2) with s the metric weight where the sensors work
    (eps_zeta in explored space): the 5 m sensor gets a larger cell than with equal
    offsets, and every robot keeps a real cell.  With -R^2 in square metres in explored
    space (s = 1 against distances shrunk to a tenth) the 5 m sensor swallows the rest,
    which is why the offsets carry the metric's scale."""
    n, h = 160, 0.05
    zeta_value = 1e-2 if scale_name == "explored metric" else 1.0
    base = GridSpace.plane(np.ones((n, n), bool), h)
    view = base.reweighted(np.full((n, n), zeta_value))
    sites = np.array([[1.5, 1.5], [6.5, 1.5], [1.5, 6.5], [6.5, 6.5]])
    radii = [2.5, 4.0, 3.0, 5.0]
    equal = np.bincount(geodesic_voronoi(view, sites).owner, minlength=4)
    power = np.bincount(geodesic_voronoi(view, sites, power_offsets(radii, zeta_value)).owner, minlength=4)
    assert power[3] > 1.3 * equal[3]                      # the largest sensor grows
    assert power.min() > 0.05 * base.n_vertices           # nobody is swallowed
    assert np.argsort(power).tolist()[-1] == 3
    if scale_name == "explored metric":
        wrong = np.bincount(geodesic_voronoi(view, sites, power_offsets(radii, 1.0)).owner, minlength=4)
        assert wrong[3] > 0.9 * base.n_vertices           # metres^2 against metric distances


def test_team_planner_blocks_believed_walls_but_never_a_robots_cell():
    shape = (40, 30)
    planner = TeamPlanner(shape, 0.1, task="exploration")
    ent = np.ones(shape, np.float32)
    occ = np.full(shape, 0.5, np.float32)
    occ[20, :] = 0.95                                     # a believed wall across the grid
    occ[5, 5] = 0.95                                      # a stray belief under robot 0
    g = planner([[0.55, 0.55], [3.05, 2.05]], ent, occ)
    wall = np.zeros(shape, bool)
    wall[20, :] = True
    assert np.all(g.tess.owner[wall.ravel()] == -1)
    assert g.tess.owner[5 * 30 + 5] == 0                  # its own cell stays in the graph
    left = (np.arange(40) < 20)[:, None] & np.ones(shape, bool)
    assert np.all(g.tess.owner[left.ravel() & ~wall.ravel()] == 0)   # the wall splits the grid


def test_wall_guard_slides_past_teammates_and_walls():
    from coverage_env.policies.control import WallGuard

    g = WallGuard((40, 40), 0.05, body_radius=0.17)
    free = np.zeros((40, 40), np.float32)
    p = np.array([1.0, 1.0])
    # a teammate 0.4 m ahead: the component towards it goes, the sideways part stays
    v = g.apply(np.array([0.3, 0.1]), p, free, others=np.array([[1.4, 1.0]]))
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[1] == pytest.approx(0.1)
    # moving away from it is untouched; a teammate far away changes nothing
    np.testing.assert_allclose(g.apply(np.array([-0.3, 0.1]), p, free, others=np.array([[1.4, 1.0]])), [-0.3, 0.1])
    np.testing.assert_allclose(g.apply(np.array([0.3, 0.1]), p, free, others=np.array([[1.9, 1.0]])), [0.3, 0.1])
    # a wall 0.2 m ahead (x): the push into it goes (what remains is a slide along the wall,
    # the normal taken towards the nearest wall cell's centre, a little off the x axis)
    wall = free.copy()
    wall[24, :] = 1.0
    v = g.apply(np.array([0.3, 0.0]), p, wall)
    assert v[0] < 0.01


def test_teammate_ahead_stops_the_drive_not_the_turn():
    """Turn-then-drive moves along the heading: a teammate in front within two bodies and a
    margin stops the forward command (office seed 1 had two robots meet at the last frontier
    cell: 22 robot-steps in contact, 0 with the stop); beside, behind or farther it does not."""
    from coverage_env.policies.control import teammate_ahead

    pose = np.array([1.0, 1.0, np.pi / 2])               # heading +y
    assert teammate_ahead(pose, [[1.05, 1.40]], 0.17)      # 0.40 m ahead
    assert not teammate_ahead(pose, [[1.05, 1.50]], 0.17)  # beyond 2 * 0.17 + 0.1
    assert not teammate_ahead(pose, [[1.40, 1.0]], 0.17)   # beside
    assert not teammate_ahead(pose, [[1.0, 0.6]], 0.17)    # behind
    assert not teammate_ahead(pose, np.zeros((0, 2)), 0.17)


def test_teammate_stop_waits_a_bounded_time():
    """Face to face, each robot waits ``max_wait`` steps and then drives as it wants (the
    frontier baseline's robots waited 200 steps and the episode stalled at 99.1 %); a clear
    way resets the wait."""
    from coverage_env.policies.control import TeammateStop

    stop = TeammateStop(2, 0.17, max_wait=3)
    pose, other = np.array([0.0, 0.0, 0.0]), np.array([[0.4, 0.0]])
    assert [stop.apply(0, 0.3, pose, other) for _ in range(5)] == [0.0, 0.0, 0.0, 0.3, 0.3]
    assert stop.apply(0, 0.3, pose, np.array([[-0.4, 0.0]])) == 0.3   # clear: the wait resets
    assert stop.apply(0, 0.3, pose, other) == 0.0
    assert stop.apply(1, -0.2, pose, other) == -0.2                    # backing away is never stopped
    stop.reset()
    assert np.all(stop.waited == 0)


def _square_dilation(wall: np.ndarray, h: float, radius: float) -> np.ndarray:
    """Brute force: cells whose centre is nearer than ``radius`` to some wall cell's square."""
    nx, ny = wall.shape
    ci, cj = np.meshgrid((np.arange(nx) + 0.5) * h, (np.arange(ny) + 0.5) * h, indexing="ij")
    out = np.zeros(wall.shape, bool)
    for i, j in zip(*np.nonzero(wall)):
        dx = np.maximum(np.abs(ci - (i + 0.5) * h) - 0.5 * h, 0.0)
        dy = np.maximum(np.abs(cj - (j + 0.5) * h) - 0.5 * h, 0.0)
        out |= np.hypot(dx, dy) < radius - 1e-12
    return out


def test_configuration_space_dilation_kept_up_cell_by_cell_equals_brute_force():
    """Walls added step by step (stamped) and one removed (redone in full): the blocked map
    is, every time, the cells whose centre lies within the radius of a wall cell's square
    (brute force over the wall cells; the centre-to-centre rule leaves a 0.2 m grid's
    diagonal neighbours of a wall open with their centres 0.14 m from its corner)."""
    from coverage_env.policies.navigation import ConfigurationSpace

    rng = np.random.default_rng(0)
    for h in (0.05, 0.2):
        cs = ConfigurationSpace((60, 50), h, body_radius=0.17)
        occ = np.zeros((60, 50))
        for step in range(12):
            if step == 8:
                occ[:30] = 0.0  # the left half's walls go (the belief changed its mind)
            else:
                occ[rng.integers(0, 60, 15), rng.integers(0, 50, 15)] = 1.0
            view = cs.space(occ, [], threshold=0.5, key=(h, step))
            want = _square_dilation(occ > 0.5, cs.h, cs.radius)
            np.testing.assert_array_equal(view.blocked.reshape(cs.shape), want, err_msg=f"h {h} step {step}")
    # on the 0.2 m grid a lone wall cell blocks its diagonal neighbours too (0.14 m < 0.22 m)
    occ = np.zeros((9, 9)); occ[4, 4] = 1.0
    cs = ConfigurationSpace((9, 9), 0.2, body_radius=0.17)
    blocked = cs.space(occ, [], threshold=0.5, key=0).blocked.reshape(9, 9)
    assert blocked[3:6, 3:6].all() and not blocked[2, 2] and not blocked[4, 2]
    # a robot standing next to the wall: its disc is open in the view (it must be able to
    # plan away), but ``clear`` -- where targets come from -- still excludes the grown wall
    near = cs.space(occ, [[0.7, 0.9]], threshold=0.5, key=1).blocked.reshape(9, 9)
    clear = cs.clear.reshape(9, 9)
    assert not near[3, 4] and not near[3, 3] and near[4, 4] and near[5, 5]   # the wall itself stays
    np.testing.assert_array_equal(clear, ~blocked)


def test_goal_directed_fields_match_full_sweeps_where_the_policy_reads_them():
    """A field swept from the target until the robot (and a slack beyond) equals the full
    field on the robot's look-ahead disc, and stops before covering the map."""
    from coverage_env.policies.navigation import ConfigurationSpace, carrot

    cs = ConfigurationSpace((80, 60), 0.05, body_radius=0.17)
    occ = np.zeros((80, 60))
    occ[40, 5:] = 1.0
    nav = cs.space(occ, [[0.5, 0.5]], threshold=0.5, key=0)
    robot, target = np.array([1.0, 2.0]), np.array([2.5, 2.0])
    full = cs.distance_from(nav, target)
    near = np.array([cs.vertex(robot)])
    part, reach = cs.distance_from(nav, target, toward=near, slack=0.5)
    assert full[near[0]] < reach < np.inf
    assert np.isinf(part).sum() > np.isinf(full).sum()         # it stopped short
    ok = full < reach
    np.testing.assert_array_equal(part[ok], full[ok])
    np.testing.assert_array_equal(carrot(part, robot, cs, target, 0.5), carrot(full, robot, cs, target, 0.5))


def _small_policy(shape=(60, 40), h=0.05, **kwargs):
    """The reference policy over a synthetic exploration grid (no env, no simulator)."""
    from coverage_env.tasks import get_scenario

    scen = get_scenario("office_exploration")
    grid = types.SimpleNamespace(shape=shape, resolution=h, origin=(0.0, 0.0, 0.0), free=np.ones(shape, bool))
    static = types.SimpleNamespace(scenario=scen, grid=grid, possible_agents=[f"robot_{i}" for i in range(scen.n_robots)],
                                   max_linear=np.full(scen.n_robots, 0.5), max_angular=np.full(scen.n_robots, 2.5),
                                   body_radius=0.17, control_dt=0.1)
    return GeodesicLloydPolicy(static, **kwargs)


def test_commitment_covers_the_drive_and_unseen_targets_are_left_for_a_while():
    """A goto commitment lasts 1.5 x the path's driving time at top speed + 30 steps (Willow:
    a fixed 150 steps ended half way to far targets); a target not seen by then is no
    target for ``retry_steps`` (a stuck robot's stays banned for good)."""
    pol = _small_policy()
    rob = pol._robots["robot_0"]
    p = np.array([1.0, 1.0])
    rob.to_target = np.full(pol.cspace.base.n_vertices, np.inf)
    rob.to_target[pol._near(p)] = 2.0                     # 2 m to go
    assert pol._travel_steps(rob, p, 0) == int(np.ceil(1.5 * 2.0 / (0.5 * 0.1))) + 30 == 90
    pol.t = 100
    rob.watch = pol.cspace.vertex([2.0, 1.0])
    pol._blacklist(rob, None, pol.config.retry_steps)
    c = pol.cspace.base.coords
    near = np.linalg.norm(c - c[rob.watch], axis=1) < pol.config.blacklist_radius
    assert np.all(rob.blacklist[near] == 100 + pol.config.retry_steps) and np.all(rob.blacklist[~near] == 0)
    rob.watch = pol.cspace.vertex([0.5, 0.5])
    pol._blacklist(rob, None)                             # stuck: for good
    assert rob.blacklist[rob.watch] == np.iinfo(np.int64).max


def test_view_points_see_a_frontier_slot_narrower_than_the_robot():
    """A 0.2 m slot (the configuration space closes it: 2 x 0.22 m clearance) still to be
    seen: each view point is a free configuration within ``view_reach`` of a frontier cell
    in the slot, with no believed wall on the straight line, in a part of the configuration
    space a robot stands in.  The nearest configuration first; where it is behind the slot's
    wall, the nearest one that sees (down the slot from its mouth); none beyond reach, none
    for a robot shut in elsewhere, none without a frontier.  ``view_reach`` 1.5 m here (the
    default is 3 m), so that the grid, 3 x 2 m, can hold a frontier beyond it."""
    pol = _small_policy(view_reach=1.5)
    nx, ny = pol.shape
    occ = np.zeros((nx, ny), np.float32)
    ent = np.zeros((nx, ny), np.float32)
    occ[30:, 18] = occ[30:, 23] = 1.0                    # the slot's walls
    ent[30:, 19:23] = 1.0                                # its inside unseen
    robot = [[0.5, 0.5]]
    nav = pol.cspace.space(occ, robot, pol.scenario.occupied_threshold, key=1)
    pol._maps, pol._frontier_cache, pol._views = (ent, occ), None, None
    allowed = np.ones(nx * ny, bool)
    c = pol.cspace.base.coords

    def check(stands, watched):
        assert stands is not None and len(stands) > 0
        assert not nav.blocked[stands].any() and nav.blocked[watched].all()
        assert np.all(pol._frontier().ravel()[watched])
        assert np.all(np.linalg.norm(c[stands] - c[watched], axis=1) <= pol.config.view_reach + 1e-9)
        for s, w in zip(stands, watched):                 # line of sight over believed free cells
            for t in np.linspace(0.0, 1.0, 40)[1:-1]:
                i, j = np.rint(np.array(divmod(s, ny)) * (1 - t) + np.array(divmod(w, ny)) * t).astype(int)
                assert occ[i, j] <= 0.5 or (i * ny + j) == w

    check(*pol._view_points(nav, occ, allowed, robot))
    # the slot seen 0.5 m deep: its frontier's nearest free configuration is beside the slot,
    # behind its wall; the nearest that sees it is in front of the mouth, down the slot
    ent[30:40, 19:23] = 0.0
    pol._frontier_cache, pol._views = None, None
    assert pol._frontier()[40, 19:23].all()
    stands, watched = pol._view_points(nav, occ, allowed, robot)
    check(stands, watched)
    assert set(watched // ny) == {40} and np.all(stands // ny < 30) and np.all(np.abs(stands % ny - 20.5) < 2)
    # a robot shut in a box elsewhere: the mouth is in no robot's part, so no view point
    box = occ.copy()
    box[2:17, 2] = box[2:17, 16] = box[2, 2:17] = box[16, 2:17] = 1.0
    inside = [[0.475, 0.475]]
    nav_box = pol.cspace.space(box, inside, pol.scenario.occupied_threshold, key=2)
    pol._views = None
    assert pol._view_points(nav_box, box, allowed, inside) == (None, None)
    pol._views = None
    assert pol._view_points(nav_box, box, allowed, inside + [[0.5, 1.7]])[0] is not None
    # seen 1.4 m deep: the mouth is 1.65 m from the frontier, beyond view_reach; within the
    # default 3 m, the nearest that sees is down the slot from its mouth
    ent[30:58, 19:23] = 0.0
    pol._frontier_cache, pol._views = None, None
    assert pol._frontier()[58, 19:23].all()
    assert pol._view_points(nav, occ, allowed, robot) == (None, None)
    far = _small_policy()
    assert far.config.view_reach == 3.0
    nav_far = far.cspace.space(occ, robot, far.scenario.occupied_threshold, key=1)
    far._maps, far._frontier_cache, far._views = (ent, occ), None, None
    stands, watched = far._view_points(nav_far, occ, allowed, robot)
    assert stands is not None and set(watched // ny) == {58} and np.all(stands // ny < 30)
    assert np.all(np.linalg.norm(c[stands] - c[watched], axis=1) <= far.config.view_reach + 1e-9)
    pol._frontier_cache, pol._views = None, None
    pol._maps = (np.zeros_like(ent), occ)                # all seen: no frontier, no view point
    assert pol._view_points(nav, occ, allowed, robot) == (None, None)


def _gap_wall_maps(pol):
    """Observed maps of the small policy's 3 x 2 m grid, all seen: a wall at x = 1.5 m with a
    0.2 m gap in it (narrower than the body: the configuration space closes it).  Returns
    ``(occ, ent)`` float32."""
    nx, ny = pol.shape
    occ = np.zeros((nx, ny), np.float32)
    ent = np.zeros((nx, ny), np.float32)
    occ[30, :] = 1.0
    occ[30, 18:22] = 0.0                                 # the gap, 0.2 m
    return occ, ent


def _walled_off_candidate(**kwargs):
    """The gap wall's grid (:func:`_gap_wall_maps`), robot 0 at (0.5, 0.5) owning every
    vertex, two unseen patches: one behind the wall, nearer in the (fake) tessellation's
    distance, one on the robot's side in a corner.  Returns the policy after one retarget,
    and both patches."""
    pol = _small_policy(**kwargs)
    nx, ny = pol.shape
    occ, ent = _gap_wall_maps(pol)
    ent[34:38, 18:22] = 1.0                              # unseen, behind the wall
    ent[3:7, 33:37] = 1.0                                # unseen, the robot's side
    behind, ours = np.zeros((nx, ny), bool), np.zeros((nx, ny), bool)
    behind[33:39, 17:23] = ours[2:8, 32:38] = True
    c = pol.cspace.base.coords
    positions = np.array([[0.5, 0.5], [2.8, 0.2], [2.8, 1.8], [2.5, 1.0]])
    tess = types.SimpleNamespace(owner=np.zeros(nx * ny, np.int64),
                                 distance=np.linalg.norm(c - [1.6, 1.0], axis=1))
    geo = types.SimpleNamespace(tess=tess, positions=positions, entropy=ent.ravel())
    pol.t = 1
    pol._maps, pol._frontier_cache, pol._views = (ent, occ), None, None
    rob = pol._robots["robot_0"]
    ok = pol._retarget("robot_0", 0, rob, geo, positions[0], occ)
    return pol, rob, ok, geo, behind.ravel(), ours.ravel()


def test_own_cell_candidate_the_configuration_space_walls_off_is_passed_over():
    """The robot's own-cell frontier candidates are ranked by the tessellation's distance,
    which runs through space the configuration space closes; the nearest such candidate,
    behind a gap the body does not fit, is passed over (with every candidate of its part)
    for the reachable one, and nothing is banned (taking it unchecked, the robot found its
    way closed at once and banned it for good, one candidate a step: Willow seed 0, steps
    5,236-5,240, five in a row)."""
    pol, rob, ok, geo, behind, ours = _walled_off_candidate()
    assert ok and ours[rob.watch] and rob.target == rob.watch and not behind[rob.watch]
    assert rob.kind == "own"
    assert pol._reachable(rob, geo.positions[0], pol._maps[1], geo)
    assert rob.blacklist is None


def test_view_points_for_a_free_pocket_no_robot_stands_in():
    """A room behind a gap narrower than the body is free configuration space, but no
    robot's part of it: no path leads to its frontier, so it needs a view stand as much as
    a slot does: its frontier cells get stands on the robots' side, looking through the gap
    (Willow at 20,000 steps: the patches left were such pockets, 99.55 / 99.29 % on seeds
    0 / 1 without stands for them, against 99.64 / 99.83 with)."""
    def views(**kwargs):
        pol = _small_policy(**kwargs)
        nx, ny = pol.shape
        occ, ent = _gap_wall_maps(pol)
        ent[45:50, 18:22] = 1.0                          # unseen, in the room behind it
        robots = [[0.5, 0.5], [0.5, 1.5], [1.0, 1.0], [0.3, 1.0]]
        nav = pol.cspace.space(occ, robots, pol.scenario.occupied_threshold, key=1)
        pol._maps, pol._frontier_cache, pol._views = (ent, occ), None, None
        assert not nav.blocked[45 * ny + 19]             # the room is free configuration space
        return pol, nav, pol._view_points(nav, occ, np.ones(nx * ny, bool), robots)

    pol, nav, (stands, watched) = views()
    ny = pol.shape[1]
    assert stands is not None and 45 in set(watched // ny)
    assert np.all((watched // ny >= 45) & (watched // ny < 50) & (watched % ny >= 18) & (watched % ny < 22))
    assert np.all(stands // ny < 30) and not nav.blocked[stands].any()
    c = pol.cspace.base.coords
    assert np.all(np.linalg.norm(c[stands] - c[watched], axis=1) <= pol.config.view_reach + 1e-9)


def test_view_lines_cross_only_cells_seen_free():
    """A view stand's line of sight may not cross a never-seen cell (occupancy 0.5): an
    unseen cell may be wall (Willow's fan tips), and a stand that sees through it sees
    nothing (``sight_limit`` 0.49; at 0.5, the rule before 2026-12-17, only cells more
    likely wall than free block the line)."""
    from coverage_env.policies.lloyd.sight import sees_line as _sees

    occ = np.zeros((10, 3), np.float32)
    s = np.linspace(0.0, 1.0, 22)[1:-1]
    strict, loose = _small_policy().config.sight_limit, _small_policy(sight_limit=0.5).config.sight_limit
    assert _sees(0, 1, 9, 1, occ, s, strict)
    occ[5, 1] = 0.5
    assert not _sees(0, 1, 9, 1, occ, s, strict) and _sees(0, 1, 9, 1, occ, s, loose)
    occ[5, 1] = 0.45                                     # seen, more likely free
    assert _sees(0, 1, 9, 1, occ, s, strict)
    occ[5, 1], occ[9, 1] = 0.0, 0.5                      # the watched cell itself is unseen
    assert _sees(0, 1, 9, 1, occ, s, strict)


def _behind_unseen_gap(**kwargs):
    """The gap wall's grid (:func:`_gap_wall_maps`) with the gap and the room behind never
    seen (occupancy 0.5), but for a patch behind the gap seen free once, not explored;
    robot 0 at (0.5, 1.0) owns every vertex and has banned the gap's cells (its only
    frontier) for good.  Returns the policy after one retarget, the robot, whether it found
    a target, and the mask of the room behind the wall."""
    pol = _small_policy(**kwargs)
    nx, ny = pol.shape
    occ, ent = _gap_wall_maps(pol)
    occ[30, 18:22], ent[30, 18:22] = 0.5, 1.0            # the gap: never seen
    occ[31:], ent[31:] = 0.5, 1.0                        # nor the room behind it ...
    occ[31:36, 17:23], ent[31:36, 17:23] = 0.3, 0.9      # ... but for a patch seen free once
    behind = np.zeros((nx, ny), bool)
    behind[31:] = True
    positions = np.array([[0.5, 1.0], [0.3, 0.3], [0.3, 1.7], [1.0, 0.3]])
    c = pol.cspace.base.coords
    tess = types.SimpleNamespace(owner=np.zeros(nx * ny, np.int64), distance=np.linalg.norm(c - positions[0], axis=1))
    geo = types.SimpleNamespace(tess=tess, positions=positions, entropy=ent.ravel())
    pol.t = 1
    pol._maps, pol._frontier_cache, pol._views = (ent, occ), None, None
    rob = pol._robots["robot_0"]
    rob.blacklist = np.zeros(nx * ny, np.int64)
    gap = np.zeros((nx, ny), bool)
    gap[30, 18:22] = True
    assert np.array_equal(pol._frontier() & ~gap, np.zeros_like(gap))   # the gap is the only frontier
    rob.blacklist[gap.ravel()] = np.iinfo(np.int64).max
    ok = pol._retarget("robot_0", 0, rob, geo, positions[0], occ)
    return pol, rob, ok, behind.ravel()


def test_last_resort_stands_look_through_never_seen_cells():
    """A robot with no frontier cell and no view stand left (here: it banned the only
    frontier, a never-seen gap narrower than the body) takes the last resort: a stand in
    its part of the configuration space, within 0.9 of the sensor range, whose segment to
    a cell still unexplored behind the gap crosses no cell more likely wall than free
    (through the never-seen gap: nothing else is left).  The stands are made every
    ``last_every`` steps, and cells explored in between are dropped.  Without it there was no
    target (Willow seed 0 at 20,000-30,000 steps: no robot had one, 101 cells left)."""
    from coverage_env.exploration.raycast import max_cells, walk_segment

    pol, rob, ok, behind = _behind_unseen_gap()
    assert ok and behind[rob.watch] and rob.target != rob.watch and rob.kind == "last_resort"
    assert pol._reachable(rob, np.array([0.5, 1.0]), pol._maps[1], types.SimpleNamespace(positions=None))
    ny = pol.shape[1]
    (si, sj), (fi, fj) = divmod(rob.target, ny), divmod(rob.watch, ny)
    assert si < 30 and np.hypot(si - fi, sj - fj) * pol.h <= 0.9 * 4.0
    occ = pol._maps[1]
    buf = np.empty(max_cells(pol.shape), np.int64)
    ends = [(fi + x, fj + y) for x, y in [(0.5, 0.5), (0.1, 0.1), (0.9, 0.1), (0.1, 0.9), (0.9, 0.9)]]
    lines = [buf[:walk_segment(si + 0.5, sj + 0.5, x, y, *pol.shape, buf)].copy() for x, y in ends]
    clear = [line for line in lines if np.all(occ.ravel()[line[line != rob.watch]] <= 0.5)]
    assert clear and any((occ.ravel()[line] == 0.5).any() for line in clear)   # through the gap
    # made for the team every ``last_every`` steps; in between, cells explored since are dropped
    made, stands, watched = pol._last
    pol.t = made + pol.config.last_every - 1
    ent = pol._maps[0]
    ent.ravel()[rob.watch] = 0.0                          # the watched cell is explored now
    nav = pol._nav_space(occ, types.SimpleNamespace(positions=np.array([[0.5, 1.0]])))
    kept_stands, kept = pol._last_views(nav, occ, np.array([[0.5, 1.0]]))
    assert pol._last[0] == made and rob.watch in watched and rob.watch not in kept
    assert set(kept) == set(watched) - {rob.watch} and len(kept_stands) == len(kept)
    pol.t = made + pol.config.last_every                        # due: made again from this step's maps
    pol._last_views(nav, occ, np.array([[0.5, 1.0]]))
    assert pol._last[0] == made + pol.config.last_every and rob.watch not in pol._last[2]


def test_planner_cache_key_compares_maps_as_array_equal_does():
    """The one-pass comparison of the cached maps (strided channels of one image, as in the
    observations) agrees with ``np.array_equal`` on both: -0 equals 0, NaN differs from
    itself, one changed cell in either map is a miss, and ``None`` matches only ``None``."""
    from coverage_env.tasks.team import _same_maps

    img = np.random.default_rng(0).random((7, 5, 3)).astype(np.float32)
    e, o = img[..., 0], img[..., 1]
    ce, co = e.copy(), o.copy()
    assert _same_maps(ce, co, e, o)
    for ch, (i, j), value in ((0, (3, 2), 0.5), (1, (6, 4), 0.25)):
        other = img.copy()
        other[i, j, ch] = value
        assert not _same_maps(ce, co, other[..., 0], other[..., 1])
    z = np.zeros((2, 2), np.float32)
    assert _same_maps(z, z, -z, z)
    nan = np.full((2, 2), np.nan, np.float32)
    assert not _same_maps(nan, z, nan, z) and not np.array_equal(nan, nan)
    assert not _same_maps(z, z, np.zeros((2, 3), np.float32), z)
    assert _same_maps(None, None, None, None) and not _same_maps(None, None, z, z)


def test_no_forward_drive_into_a_wall_the_body_touches():
    """Turn-then-drive moves along the heading, which can point into a wall the guarded
    velocity slides along: a robot touching a wall does not drive forward while its heading
    points into it by more than 10 degrees (it still turns); along, away or not touching it
    drives."""
    import math

    from coverage_env.policies.control import WallGuard, drive_action

    h = 0.05
    occ = np.zeros((40, 40), np.float32)
    occ[24:, :] = 1.0                          # a wall from x = 1.2 m
    guard = WallGuard(occ.shape, h, 0.17, threshold=0.5)
    touching = np.array([1.2 - 0.18, 1.0])     # 1 cm from the body touching it
    assert guard.touching_ahead(touching, 0.0, occ)                       # square into it
    assert guard.touching_ahead(touching, math.radians(60), occ)          # 60 degrees off: still into it
    assert not guard.touching_ahead(touching, math.radians(85), occ)      # 5 degrees into it: allowed
    assert not guard.touching_ahead(touching, math.pi / 2, occ)           # along it
    assert not guard.touching_ahead(touching, math.pi, occ)               # away from it
    assert not guard.touching_ahead(np.array([1.2 - 0.25, 1.0]), 0.0, occ)  # 8 cm off: not touching
    a = drive_action(np.array([0.0, 0.3]), [1.02, 1.0, math.radians(40)], 0.5, 2.5, wall_ahead=True)
    b = drive_action(np.array([0.0, 0.3]), [1.02, 1.0, math.radians(40)], 0.5, 2.5)
    assert a[0] == 0.0 and b[0] > 0.0 and a[1] == b[1] > 0.0               # turns, does not drive
