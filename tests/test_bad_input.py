"""Bad input over the public entry points, one table: each row is an input that must be a clear
error naming its cause (a ``ValueError``/``TypeError`` whose message matches), never a
failure deep in numpy, MuJoCo or pathlib, never a silently wrong result."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

import coverage_env
from coverage_env.tasks import get_scenario

SMALL = {"render_size": 96}

#: (scenario override, message fragment): the scenario options' validation layer
OVERRIDES = [
    ({"n_robots": True}, "n_robots must be an integer"),
    ({"n_robots": 0}, "n_robots must be >= 1"),
    ({"n_robots": 2.5}, "n_robots must be an integer"),
    ({"n_robots": 1000}, "n_robots must be <= 64"),
    ({"max_cycles": float("inf")}, "max_cycles must be finite"),
    ({"max_cycles": 0}, "max_cycles must be >= 1"),
    ({"max_cycles": "10"}, "max_cycles must be an integer"),
    ({"cell_size": "0.1"}, "cell_size must be a number"),
    ({"cell_size": -0.1}, "cell_size must be > 0"),
    ({"cell_size": float("nan")}, "cell_size must be finite"),
    ({"map": None}, "map must be a map name"),
    ({"map": ""}, "map must be a map name"),
    ({"map": "procedural:cave"}, "unknown procedural map"),
    ({"collision_penalty": float("nan")}, "collision_penalty must be finite"),
    ({"collision_penalty": -1.0}, "collision_penalty must be >= 0"),
    ({"sensor_radius": 1000.0}, "sensor_radius must be <= 30"),
    ({"sensor_radius": 0.0}, "sensor_radius must be > 0"),
    ({"sensor_radius": "4"}, "sensor_radius must be a number"),
    ({"sensor_radius": (1.0, 2.0)}, "sensor_radius has 2 values for 4 robots"),
    ({"external": (7,)}, "external must be <= 3"),
    ({"external": ("a",)}, "external must be an integer"),
    ({"window": 4}, "window must be >= 8"),
    ({"lidar_rays": 1e9}, "lidar_rays must be <= 4096"),
    ({"render_size": 10}, "render_size must be >= 64"),
    ({"tau": 0.9}, "tau must be <"),
    ({"tau_prime": 0.2}, "tau_prime < tau"),
    ({"p_hit": 0.3}, "p_miss < 0.5 < p_hit"),
    ({"occupied_threshold": 1.0}, "occupied_threshold must be < 1"),
    ({"explore_done": 0.0}, "explore_done must be > 0"),
    ({"exclude_border": "no"}, "exclude_border must be True or False"),
    ({"free_thresh": 1.5}, "free_thresh must be < 1"),
    ({"obs_layout": "pixels"}, "obs_layout must be one of"),
    ({"map_split": "val"}, "map_split must be one of"),
    ({"map_seed": 3}, "procedural maps only"),
    ({"n_robot": 2}, "unknown scenario option 'n_robot'"),
]


@pytest.mark.parametrize("override,message", OVERRIDES, ids=[str(o) for o, _ in OVERRIDES])
def test_scenario_options_are_validated_in_one_layer(override, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        get_scenario("office_exploration", **override)


def test_env_construction_refuses_what_would_be_silently_wrong(tmp_path):
    with pytest.raises(ValueError, match="finer than the map's resolution"):
        coverage_env.parallel_env("l_shape_coverage", cell_size=0.01, **SMALL)
    from PIL import Image

    img = np.full((40, 40), 254, np.uint8)
    img[0], img[-1], img[:, 0], img[:, -1] = 0, 0, 0, 0
    Image.fromarray(img).save(tmp_path / "far.png")
    (tmp_path / "far.yaml").write_text("image: far.png\nresolution: 0.05\norigin: [1000000000.0, 0.0, 0.0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(ValueError, match="float32"):
        coverage_env.parallel_env("l_shape_coverage", map=str(tmp_path / "far.yaml"), **SMALL)
    # a map wider than MuJoCo's widest camera: a warning and a working env, not a MuJoCo error
    big = np.full((200, 200), 254, np.uint8)
    big[0], big[-1], big[:, 0], big[:, -1] = 0, 0, 0, 0
    Image.fromarray(big).save(tmp_path / "big.png")
    (tmp_path / "big.yaml").write_text("image: big.png\nresolution: 1.0\norigin: [0.0, 0.0, 0.0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.warns(UserWarning, match="top-down camera"):
        env = coverage_env.parallel_env("l_shape_coverage", map=str(tmp_path / "big.yaml"), n_robots=2, **SMALL)
    env.reset(seed=0)


@pytest.fixture(scope="module")
def lshape():
    e = coverage_env.parallel_env("l_shape_coverage", max_cycles=20, **SMALL)
    yield e
    e.close()


@pytest.mark.parametrize("seed", [-1, "a", 1.5, True, np.bool_(True), [1]])
def test_reset_seed_must_be_a_non_negative_integer(lshape, seed):
    with pytest.raises(ValueError, match="seed must be None or a non-negative integer"):
        lshape.reset(seed=seed)


def test_reset_accepts_numpy_integer_seeds(lshape):
    a, _ = lshape.reset(seed=np.int64(3))
    b, _ = lshape.reset(seed=3)
    np.testing.assert_array_equal(a["robot_0"]["pose"], b["robot_0"]["pose"])


def test_reset_options_and_poses(lshape):
    with pytest.raises(ValueError, match="options must be a dict"):
        lshape.reset(seed=0, options=[1, 2])
    lshape.reset(seed=0)
    m = lshape.sim.map
    d = m.distance_to_obstacle()
    ij = np.argwhere((d > 0.06) & (d < 0.1) & m.free)[0]
    poses = lshape.sim.poses().copy()
    poses[0, :2] = m.cell_to_world(ij[0], ij[1])
    with pytest.raises(ValueError, match="overlaps a wall"):
        lshape.reset(options={"poses": poses})
    with pytest.raises(ValueError, match=r"must have shape \(3, 3\)"):
        lshape.reset(options={"poses": np.zeros((2, 3))})


@pytest.mark.parametrize("action,message", [
    ("ab", "must be two numbers"),
    ([1.0], r"must have shape \(2,\)"),
    ([np.nan, 0.0], "is not finite"),
    ({"x": 1}, "must be two numbers"),
    (None, r"must have shape \(2,\)"),
])
def test_bad_actions_name_the_agent(lshape, action, message):
    lshape.reset(seed=0)
    acts = {a: np.zeros(2) for a in lshape.agents}
    acts["robot_1"] = action
    with pytest.raises(ValueError, match="robot_1.*" + message if "shape" not in message else message):
        lshape.step(acts)
    # nothing was consumed: the next good step is step 1
    _, _, _, _, infos = lshape.step({a: np.zeros(2) for a in lshape.agents})
    assert infos["robot_0"]["step"] == 1.0


def test_aec_env_refuses_a_bad_action_at_once_and_goes_on():
    env = coverage_env.env("l_shape_coverage", max_cycles=4, **SMALL)
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))           # robot_0
    with pytest.raises(ValueError, match="robot_1"):
        env.step("ab")                           # robot_1's bad action is not stored
    assert env.agent_selection == "robot_1"
    for _ in range(3 * 4 - 1):                   # the rest of the episode runs
        env.step(np.zeros(2, np.float32))
    assert all(env.truncations.values())


def test_deepcopy_mid_episode_is_an_error_and_between_episodes_a_fresh_env(lshape):
    lshape.reset(seed=0)
    with pytest.raises(TypeError, match="mid-episode"):
        copy.deepcopy(lshape)
    while lshape.agents:
        lshape.step({a: np.zeros(2) for a in lshape.agents})
    fresh = copy.deepcopy(lshape)
    assert fresh is not lshape and fresh.scenario == lshape.scenario and not fresh.agents


def test_human_render_with_an_unreachable_display_warns_and_survives(monkeypatch):
    """GLFW exits the process on an unreachable display: the env probes it in a child first."""
    from coverage_env.envs import multi_robot

    monkeypatch.setenv("DISPLAY", ":97")
    monkeypatch.setattr(multi_robot, "_DISPLAY_OK", {})
    env = coverage_env.parallel_env("l_shape_coverage", render_mode="human", max_cycles=2, **SMALL)
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert env.render() is None
    assert any("cannot open the display" in str(x.message) for x in w)
    env.close()


#: (command-line arguments, message fragment): every flag of the two commands a user runs
ROLLOUT_FLAGS = [
    (["--scenario", "office_explore"], "unknown scenario"),
    (["--seed", "-1"], "seed must be a non-negative integer"),
    (["--seed", "x"], "invalid int value"),
    (["--max-cycles", "0"], "max_cycles must be >= 1"),
    (["--every", "0"], "every must be >= 1"),
    (["--size", "10"], "render_size must be >= 64"),
    (["--map", "no_such_map.yaml"], "no_such_map"),
    (["--cell-size", "-1"], "cell_size must be > 0"),
    (["--free-thresh", "2"], "free_thresh must be < 1"),
]
EVALUATE_FLAGS = [
    (["--scenarios", "nope"], "unknown scenario"),
    (["--policies", "nope"], "unknown policy"),
    (["--seeds", "a-b"], "malformed seed"),
    (["--seeds", "0-100000000"], "more than 100,000"),
    (["--max-cycles", "0"], "--max-cycles must be a positive integer"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--split", "val"], "invalid choice"),
    (["--ray-address", "x:1"], "--ray-address needs --ray"),
]


@pytest.mark.parametrize("args,message", ROLLOUT_FLAGS, ids=[" ".join(a) for a, _ in ROLLOUT_FLAGS])
def test_rollout_flags_fail_before_any_work(args, message, tmp_path, capsys):
    from coverage_env import rollout

    out = tmp_path / "runs"
    with pytest.raises(SystemExit) as e:
        rollout.main(["--scenario", "l_shape_coverage", "--no-video", "--out", str(out), *args])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("args,message", EVALUATE_FLAGS, ids=[" ".join(a) for a, _ in EVALUATE_FLAGS])
def test_evaluate_flags_fail_before_any_work(args, message, tmp_path, capsys):
    from baselines import evaluate

    out = tmp_path / "res"
    base = {"--scenarios": "l_shape_coverage", "--policies": "random", "--seeds": "0", "--out": str(out)}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    argv = [x for kv in base.items() for x in kv]
    with pytest.raises(SystemExit) as e:
        evaluate.main(argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_the_policy_refuses_what_is_not_its_envs(lshape):
    from coverage_env.policies import GeodesicLloydPolicy

    policy = GeodesicLloydPolicy(lshape)
    lshape.reset(seed=0)
    policy.reset()
    other = coverage_env.parallel_env("office_coverage", max_cycles=2, **SMALL)
    o2, _ = other.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agent|the env it was built for"):
        policy(o2)
    with pytest.raises(ValueError, match="observations must be a dict"):
        policy([1, 2])
    with pytest.raises(TypeError, match="unknown LloydConfig field"):
        GeodesicLloydPolicy(lshape, gian=2.0)
    with pytest.raises(ValueError, match="gain"):
        GeodesicLloydPolicy(lshape, gain=-1.0)
    with pytest.raises(TypeError, match="needs a coverage_env env"):
        GeodesicLloydPolicy(object())
