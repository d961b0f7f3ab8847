"""The PettingZoo env: PettingZoo's own API tests on every scenario, our multi-step
determinism check, wrappers (SuperSuit, TorchRL), bad input, failures, rendering, pickling."""

from __future__ import annotations

import functools
import pickle
import types
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, render_test
from pettingzoo.test.state_test import state_test

import coverage_env
from coverage_env.envs import INFO_KEYS
from coverage_env.exploration import explored_fraction
from coverage_env.tasks import scenario_names

SCENARIOS = scenario_names()
SMALL = {"render_size": 96}


def _env(name, **kw):
    return coverage_env.parallel_env(name, **{**SMALL, **kw})


@pytest.fixture(scope="module")
def office():
    e = _env("office_exploration", max_cycles=400)
    yield e
    e.close()


@pytest.mark.parametrize("name", SCENARIOS)
def test_pettingzoo_parallel_and_aec_api(name):
    parallel_api_test(_env(name, max_cycles=30), num_cycles=30)
    api_test(coverage_env.env(name, max_cycles=12, **SMALL), num_cycles=12)


@pytest.mark.parametrize("name", SCENARIOS)
def test_pettingzoo_max_cycles_and_state(name):
    mod = types.SimpleNamespace(parallel_env=functools.partial(_env, name),
                                env=functools.partial(coverage_env.env, name, **SMALL))
    max_cycles_test(mod)
    state_test(coverage_env.env(name, max_cycles=8, **SMALL), _env(name, max_cycles=8), num_cycles=8)


def test_pettingzoo_render_test_headless():
    """render_test starts with render_mode="human": headless, the viewer is skipped with a
    warning and render() returns None; "rgb_array" gives uint8 frames."""
    def make(render_mode=None):
        return coverage_env.env("l_shape_coverage", render_mode=render_mode, max_cycles=20, **SMALL)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        render_test(make)


def test_rgb_frame_shows_both_halves():
    env = _env("l_shape_coverage", render_mode="rgb_array", max_cycles=5)
    env.reset(seed=0)
    frame = env.render("ignored positional argument")           # RLlib passes one
    assert frame.dtype == np.uint8 and frame.shape[2] == 3
    h = SMALL["render_size"]
    assert frame.shape[0] > h and frame.shape[1] >= 2 * h      # a caption bar above the halves
    bar = frame.shape[0] - h
    assert frame[:bar].std() > 5                                  # the caption has text
    left, right = frame[bar:, :h], frame[bar:, -h:]
    assert left.std() > 5 and right.std() > 5                     # both halves drew something
    env.close()
    env.close()                                                   # harmless twice


def _random_actions(env, rng):
    return {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}


def _run(env, seed, steps, action_seed=1):
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    for _ in range(steps):
        if not env.agents:
            break
        trace.append(env.step(_random_actions(env, rng)))
    return trace


def _assert_identical(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_identical(a[k], b[k])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_identical(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    else:
        assert a == b and type(a) is type(b)


def test_determinism_300_steps_bit_identical(office):
    """Two envs, the same seed and actions for 300 steps: every output bit-identical
    (PettingZoo's seed test compares one step).  The same env reset with the same seed
    repeats the episode; another seed gives another one."""
    other = _env("office_exploration", max_cycles=400)
    t1 = _run(office, seed=7, steps=300)
    t2 = _run(other, seed=7, steps=300)
    assert len(t1) == 301
    _assert_identical(t1, t2)
    _assert_identical(_run(office, seed=7, steps=40), t1[:41])
    t3 = _run(office, seed=8, steps=5)
    assert not np.array_equal(t3[0][0]["robot_0"]["pose"], t1[0][0]["robot_0"]["pose"])


def test_observed_maps_kept_at_changed_cells_equal_a_full_rebuild(office):
    """The env updates its float32 maps and its explored count at the cells each scan
    changed; after 60 steps the maps equal those built from the whole belief, bit for bit,
    and so do the observations; the explored fraction equals the full count every step."""
    rng = np.random.default_rng(1)
    obs, infos = office.reset(seed=3)
    b = office.belief
    fractions = []
    for _ in range(60):
        full = explored_fraction(b.entropy, office.truth_observable, office.scenario.tau)
        assert infos["robot_0"]["explored_fraction"] == full
        fractions.append(full)
        obs, _, _, _, infos = office.step(_random_actions(office, rng))
    assert fractions[-1] > 0.0  # cells did get explored along the way
    ent = np.clip((b.entropy * (1.0 / np.log(2.0))).astype(np.float32), 0.0, 1.0)
    occ = b.probability.astype(np.float32)
    assert np.count_nonzero(ent < 1.0) > 1000  # the scans did change the maps
    maps = obs["robot_1"]["maps"]
    np.testing.assert_array_equal(maps[..., 0], ent)
    np.testing.assert_array_equal(maps[..., 1], occ)
    assert maps[..., 2].sum() == office.n  # every robot's cell (robots are far apart at start)


def test_infos_same_numeric_keys_and_reward_terms_add_up():
    env = _env("l_shape_coverage", max_cycles=60, collision_penalty=0.01)
    obs, infos = env.reset(seed=3)
    for a in env.possible_agents:
        assert tuple(sorted(infos[a])) == tuple(sorted(INFO_KEYS))
        assert all(isinstance(v, float) for v in infos[a].values())
    rng = np.random.default_rng(0)
    H0 = infos["robot_0"]["H"]
    gap = max(H0 - infos["robot_0"]["H_ref"], 0.05 * H0)
    total = 0.0
    while env.agents:
        obs, rew, term, trunc, infos = env.step(_random_actions(env, rng))
        for a in infos:
            i = infos[a]
            assert tuple(sorted(i)) == tuple(sorted(INFO_KEYS))
            assert rew[a] == pytest.approx(i["reward_coverage"] + i["reward_collision"], abs=1e-15)
            team_contacts = sum(infos[b]["collisions"] for b in infos)
            assert i["reward_collision"] == pytest.approx(-0.01 * team_contacts)
        total += sum(infos[a]["reward_coverage"] for a in infos) / len(infos)
    # the coverage terms telescope: an episode's rewards sum to (H_0 - H_T) / G
    assert total == pytest.approx((H0 - infos["robot_0"]["H"]) / gap, rel=1e-9)
    assert trunc["robot_0"] and not term["robot_0"]


def test_spaces_are_cached_and_observations_conform():
    for layout in ("global", "egocentric", "flat"):
        env = _env("office_coverage", obs_layout=layout, window=32, max_cycles=3)
        assert env.observation_space("robot_0") is env.observation_space("robot_3")
        assert env.action_space("robot_1") is env.action_space("robot_2")
        obs, _ = env.reset(seed=0)
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), layout
        if layout == "egocentric":
            assert obs["robot_0"]["maps"].shape == (32, 32, 3)
            assert obs["robot_0"]["maps"][16, 16, 2] == 1.0
        if layout == "global":
            m = obs["robot_2"]["maps"]
            assert m[..., 2].sum() == env.n                       # the team's cells
            assert m is obs["robot_0"]["maps"] and not m.flags.writeable  # one shared read-only copy
            assert np.array_equal(m[..., 1] > 0.5, ~env.grid.free)  # the known map
        assert env.state_space.contains(env.state())


def test_bad_actions_are_clear_errors():
    env = _env("l_shape_coverage", max_cycles=10)
    env.reset(seed=0)
    ok = {a: np.zeros(2, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match="shape"):
        env.step({**ok, "robot_0": np.zeros(3)})
    with pytest.raises(ValueError, match="not finite"):
        env.step({**ok, "robot_1": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="not finite"):
        env.step({**ok, "robot_1": np.array([np.inf, 0.0])})
    with pytest.raises(KeyError, match="unknown agent"):
        env.step({**ok, "robot_9": np.zeros(2)})
    with pytest.raises(KeyError, match="no action"):
        env.step({a: v for a, v in ok.items() if a != "robot_2"})
    with pytest.raises(TypeError):
        env.step([np.zeros(2)] * 3)
    # out-of-range actions are clipped, not errors
    env.step({a: np.array([5.0, -5.0], np.float32) for a in env.agents})


def test_unknown_override_and_bad_start_poses():
    with pytest.raises(ValueError, match="valid options: .*max_cycles"):
        coverage_env.parallel_env("office_coverage", max_cycle=3)
    with pytest.raises(ValueError, match="unknown scenario"):
        coverage_env.parallel_env("office_explore")
    for bad in ({"rest_tol": 0.0}, {"rest_wall": -0.1}):
        with pytest.raises(ValueError, match="rest_tol must be > 0|rest_wall must be >= 0"):
            coverage_env.parallel_env("office_coverage", **bad)
    env = _env("l_shape_coverage")
    with pytest.raises(ValueError, match="floor"):
        env.reset(options={"poses": [[3.5, 3.5, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.0]]})  # in the L
    with pytest.raises(ValueError, match="overlap"):
        env.reset(options={"poses": [[1.0, 1.0, 0.0], [1.1, 1.0, 0.0], [2.0, 1.0, 0.0]]})
    with pytest.warns(UserWarning, match="unknown option"):
        env.reset(options={"pose": None})
    obs, _ = env.reset(options={"poses": [[1.0, 1.0, 0.5], [1.0, 2.0, 0.0], [2.0, 1.0, 0.0]]})
    np.testing.assert_allclose(obs["robot_0"]["pose"], [1.0, 1.0, 0.5], atol=1e-6)


def test_physics_blow_up_ends_the_episode_with_a_flag_not_nan():
    env = _env("l_shape_coverage", max_cycles=50)
    env.reset(seed=0)
    h = env.sim.scene.robots[1]
    env.sim.data.qvel[h.qvel_adr] = 50.0                # an impossible speed: the check trips
    obs, rew, term, trunc, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert all(term.values()) and infos["robot_0"]["sim_failure"] == 1.0
    assert env.agents == []
    for o in obs.values():
        for leaf in o.values():
            assert np.all(np.isfinite(leaf))
    assert all(np.isfinite(r) for r in rew.values())


def test_pickles_as_a_fresh_env_of_the_same_scenario():
    env = _env("l_shape_coverage", max_cycles=7)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.scenario == env.scenario
    o1, _ = clone.reset(seed=5)
    o2, _ = env.reset(seed=5)
    _assert_identical(o1, o2)


def test_supersuit_vector_env_steps():
    ss = pytest.importorskip("supersuit")
    env = _env("l_shape_coverage", max_cycles=6, obs_layout="flat")
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="gymnasium")
    obs, infos = vec.reset(seed=0)
    assert obs.shape[0] == 2 * 3
    for _ in range(8):  # runs past an episode's end: the vector env resets it
        obs, rew, term, trunc, infos = vec.step(np.zeros((6, 2), np.float32))
    assert obs.shape == (6,) + env.observation_space("robot_0").shape and np.all(np.isfinite(obs))
    vec.close()


def test_torchrl_wrapper_rolls_out():
    pytest.importorskip("torch")
    torchrl_envs = pytest.importorskip("torchrl.envs")
    env = _env("l_shape_coverage", max_cycles=5, obs_layout="flat")
    wrapped = torchrl_envs.PettingZooWrapper(env, use_mask=False, categorical_actions=False)
    td = wrapped.rollout(4)
    assert td.batch_size[0] == 4
    assert wrapped.group_map == {"robot": ["robot_0", "robot_1", "robot_2"]}


def test_play_without_a_display_exits_with_a_message(monkeypatch, capsys):
    from coverage_env import play

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(play.sys, "platform", "linux")
    assert play.main([]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_rollout_writes_video_picture_and_summary(tmp_path):
    from coverage_env.rollout import main, rollout

    r = rollout("l_shape_coverage", out=tmp_path, max_cycles=6, size=96, progress=False)
    assert (tmp_path / "l_shape_coverage_seed0.mp4").stat().st_size > 1000
    assert (tmp_path / "l_shape_coverage_seed0_final.png").stat().st_size > 1000
    assert r["steps"] == 6 and r["final_H"] < r["H0"]
    import json
    rec = json.loads((tmp_path / "l_shape_coverage_seed0.json").read_text())
    assert len(rec["H"]) == 7 and rec["final_H"] == rec["H"][-1]
    with pytest.raises(SystemExit):
        main(["--scenario", "l_shape_coverage", "--out", str(tmp_path / "l_shape_coverage_seed0.json")])


def test_geometry_benchmark_captures_the_view_the_env_sweeps():
    """``bench geometry`` times sweeps on the view the env tessellates after some steps of
    ``office_exploration``: eq. 10's weight of that step's belief, its blocked cells and
    the robots' positions, on the planning grid."""
    from coverage_env.bench.geometry import captured_view
    from coverage_env.policies import GeodesicLloydPolicy

    zeta, blocked, sites = captured_view(5)
    env = coverage_env.parallel_env("office_exploration", max_cycles=6)
    policy = GeodesicLloydPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(5):
        obs, *_ = env.step(policy(obs))
    s = env.scenario
    e = env.belief.entropy
    assert zeta.shape == blocked.shape == env.grid.shape and sites.shape == (4, 2)
    low = e < s.tau
    assert 0 < low.sum() < low.size  # the robots have seen some cells after 5 steps
    np.testing.assert_array_equal(zeta[low & (np.abs(e - s.tau) > 1e-6)], s.eps_zeta)
    np.testing.assert_allclose(zeta[~low], e[~low], rtol=1e-6)  # from the float32 observations
    assert not blocked[low & (env.belief.probability < 0.5)].any()
    env.close()


def test_env_benchmark_runs_and_reports_every_part():
    """``bench env``'s measurement runs on the real code path and reports each part, the
    sweep as a share of the tessellation (a smoke test: numbers are printed, not asserted)."""
    from coverage_env.bench.env import measure

    r = measure("office_exploration", steps=6, warmup=2)
    p = r["parts"]
    assert r["steps"] == 6 and r["robots"] == 4 and r["grid"] == (284, 333)
    assert set(p) == {"physics", "lidar", "belief", "tessellation", "  the sweep", "observations", "policy",
                      "other env"}
    assert all(v > 0.0 for v in p.values()), p  # every wrapped part ran; the remainder is not negative
    assert p["  the sweep"] < p["tessellation"]
