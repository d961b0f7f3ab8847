"""The learner's contract: H over the scored cells, the normalised reward and its closed form,
``agent_id`` / ``teammates``, and the reference policy in every observation layout."""

from __future__ import annotations

import numpy as np
import pytest

import coverage_env
from coverage_env.envs.multi_robot import MIN_GAP
from coverage_env.policies import GeodesicLloydPolicy

SMALL = {"render_size": 96}


def _env(name, **kw):
    return coverage_env.parallel_env(name, **{**SMALL, **kw})


def _brute_H(geo, mask=None):
    """sum over owned vertices (in ``mask``) of (d^2 + c_k) phi dA, by plain numpy."""
    space, t = geo.space, geo.tess
    own = t.owner
    keep = own >= 0
    if mask is not None:
        keep &= mask[space.free]
    c = np.zeros(t.n_robots) if t.offsets is None else np.asarray(t.offsets)
    dA = space.volume if space._uniform_area is None else np.full(space.n_vertices, space._uniform_area)
    f = (t.distance ** 2 + c[np.maximum(own, 0)]) * geo.phi * dA
    return float(f[keep].sum())


def test_exploration_H_integrates_the_observable_floor_only():
    """H (and H_k) equal a brute-force sum over the observable floor's vertices; the paper's
    whole-grid value is H_grid; a non-floor cell's density moves H_grid, never H."""
    env = _env("office_exploration", max_cycles=40)
    obs, infos = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, _, _, _, infos = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
    geo, floor = env.geometry, env.truth_observable
    i = infos["robot_0"]
    assert (~floor).sum() > 1000                      # the office has cells that are not floor
    assert i["H"] == pytest.approx(_brute_H(geo, floor), rel=1e-9)
    assert i["H_grid"] == pytest.approx(_brute_H(geo), rel=1e-9)
    assert i["H"] < i["H_grid"]
    assert sum(infos[a]["H_k"] for a in infos) == pytest.approx(i["H"], rel=1e-12)
    # planting density on a cell that is not floor changes the whole-grid value only
    k = np.flatnonzero(~floor[geo.space.free] & (geo.tess.owner >= 0))[0]
    phi = geo.phi.copy()
    phi[k] += 10.0
    bumped = type(geo)(**{**geo.__dict__, "phi": phi})
    H, _ = env.planner.scored(bumped, floor)
    assert H == pytest.approx(i["H"], rel=1e-12)
    assert env.planner.scored(bumped, None)[0] == pytest.approx(i["H_grid"], rel=1e-12)  # unmasked
    H_all, _ = env.planner.scored(bumped, np.ones_like(floor))
    assert H_all > i["H_grid"] + 1e-6                 # the masked pass does see phi


def test_coverage_H_is_the_free_cells_functional_and_H_ref_the_descent():
    env = _env("l_shape_coverage", max_cycles=5)
    _, infos = env.reset(seed=4)
    i = infos["robot_0"]
    assert i["H"] == i["H_grid"] == i["H_0"]          # the known free cells are the whole space
    assert i["H"] == pytest.approx(_brute_H(env.geometry), rel=1e-9)
    assert 0 < i["H_ref"] < i["H_0"]
    assert i["H_ref"] == env.planner.descent_H(env.sim.poses()[:, :2].astype(np.float32))


def test_exploration_reference_is_zero_and_return_is_one_minus_ratio():
    env = _env("office_exploration", max_cycles=25)
    _, infos = env.reset(seed=2)
    H0 = infos["robot_0"]["H_0"]
    assert infos["robot_0"]["H_ref"] == 0.0
    rng = np.random.default_rng(1)
    total = 0.0
    while env.agents:
        _, rew, _, _, infos = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        total += rew["robot_0"]
    assert total == pytest.approx(1 - infos["robot_0"]["H"] / H0, rel=1e-9)


def test_start_at_the_optimum_uses_the_floored_gap_not_a_division_by_zero():
    """Starting where the descent ends: H_0 - H_ref is ~0, the normaliser is MIN_GAP * H_0
    and every reward is finite."""
    env = _env("l_shape_coverage", max_cycles=10)
    env.reset(seed=0)
    from coverage_env.geometry import lloyd

    p = env.planner
    chart = p._snap(p.to_chart(env.sim.poses()[:, :2]))
    end = lloyd(p.space, chart, steps=300, polish=False).positions
    poses = np.column_stack([p.to_world(end), np.zeros(env.n)])
    _, infos = env.reset(options={"poses": poses})
    i = infos["robot_0"]
    assert i["H_0"] - i["H_ref"] < MIN_GAP * i["H_0"]
    total = 0.0
    while env.agents:
        _, rew, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
        assert np.isfinite(rew["robot_0"])
        total += rew["robot_0"]
    assert total == pytest.approx((i["H_0"] - infos["robot_0"]["H"]) / (MIN_GAP * i["H_0"]), rel=1e-9)


@pytest.mark.parametrize("layout", ["global", "egocentric", "flat"])
def test_agent_id_and_teammates_follow_the_robot_not_the_order(layout):
    """Permuted start poses: robot k's agent_id stays e_k and its teammates are the others'
    poses in its frame, in index order without itself (checked by hand)."""
    env = _env("office_coverage", obs_layout=layout, window=32, max_cycles=3)
    env.reset(seed=0)
    poses = env.sim.poses().copy()
    poses[:, 2] = [0.3, -2.0, 1.4, 3.0]
    perm = [2, 0, 3, 1]
    obs, _ = env.reset(options={"poses": poses[perm]})
    space = env._dict_space
    from gymnasium import spaces

    for k, a in enumerate(env.possible_agents):
        o = obs[a] if layout != "flat" else spaces.unflatten(space, obs[a])
        assert o["agent_id"].dtype == np.float32 and o["agent_id"].shape == (env.n,)
        assert np.argmax(o["agent_id"]) == k and o["agent_id"].sum() == 1.0
        me = poses[perm][k]
        np.testing.assert_allclose(o["pose"][:2], me[:2], atol=1e-4)
        others = [j for j in range(env.n) if j != k]
        assert o["teammates"].shape == (env.n - 1, 3) and o["teammates"].dtype == np.float32
        for row, j in zip(o["teammates"], others):
            d = poses[perm][j, :2] - me[:2]
            c, s = np.cos(me[2]), np.sin(me[2])
            np.testing.assert_allclose(row[:2], [c * d[0] + s * d[1], -s * d[0] + c * d[1]], atol=1e-3)
            dyaw = (poses[perm][j, 2] - me[2] + np.pi) % (2 * np.pi) - np.pi
            assert abs(((row[2] - dyaw) + np.pi) % (2 * np.pi) - np.pi) < 1e-4
        assert env.observation_space(a).contains(obs[a])


def test_one_robot_has_no_teammates():
    env = _env("l_shape_coverage", n_robots=1, max_cycles=2)
    obs, _ = env.reset(seed=0)
    assert obs["robot_0"]["teammates"].shape == (0, 3)
    assert env.observation_space("robot_0").contains(obs["robot_0"])


@pytest.mark.parametrize("name,steps", [("l_shape_coverage", 40), ("office_exploration", 60)])
def test_reference_policy_gives_the_same_actions_in_every_layout(name, steps):
    runs = {}
    for layout in ("global", "egocentric", "flat"):
        env = _env(name, obs_layout=layout, max_cycles=steps)
        policy = GeodesicLloydPolicy(env)
        obs, _ = env.reset(seed=1)
        policy.reset()
        acts = []
        while env.agents:
            a = policy(obs)
            acts.append(np.stack([a[k] for k in sorted(a)]))
            obs, *_ = env.step(a)
        runs[layout] = np.stack(acts)
    assert runs["global"].shape[0] == steps
    np.testing.assert_array_equal(runs["global"], runs["egocentric"])
    np.testing.assert_array_equal(runs["global"], runs["flat"])


def test_two_envs_in_one_process_keep_their_own_planner_cache():
    """Each env's planner caches its own step; the policy shares its env's planner."""
    a, b = _env("l_shape_coverage", max_cycles=5), _env("l_shape_coverage", max_cycles=5)
    pa, pb = GeodesicLloydPolicy(a), GeodesicLloydPolicy(b)
    assert pa.planner is a.planner and pb.planner is b.planner and a.planner is not b.planner
    oa, _ = a.reset(seed=0)
    ob, _ = b.reset(seed=1)
    pa.reset()
    pb.reset()
    ga, gb = a.geometry, b.geometry
    pa(oa)
    pb(ob)
    assert pa.last_geometry is ga and pb.last_geometry is gb  # both cache hits
