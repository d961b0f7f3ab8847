"""Procedural scenarios: a map drawn per reset from the seed, fixed spaces, disjoint splits, a
pinned map, and the reference policy following the map across resets."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import coverage_env
from coverage_env.policies import GeodesicLloydPolicy

PROCEDURAL = ("procedural_office_exploration", "procedural_office_coverage", "procedural_obstacles_coverage")


def _env(name, **kw):
    return coverage_env.parallel_env(name, **{"render_size": 96, **kw})


def _digest(env) -> str:
    return hashlib.sha1(np.packbits(env.truth_free).tobytes()).hexdigest()


@pytest.mark.parametrize("name", PROCEDURAL)
def test_each_reset_draws_the_seeds_map_and_spaces_stay_the_same_objects(name):
    env = _env(name, max_cycles=5)
    obs_space, act_space = env.observation_space("robot_0"), env.action_space("robot_0")
    shape = env.grid.shape
    seen = {}
    for seed in (0, 1, 2, 0):
        obs, _ = env.reset(seed=seed)
        assert env.grid.shape == shape
        assert env.observation_space("robot_0") is obs_space and env.action_space("robot_0") is act_space
        assert obs_space.contains(obs["robot_0"])
        seen.setdefault(seed, set()).add((env.map_index, _digest(env)))
    assert len(seen[0]) == 1                                  # the same seed, the same map
    assert len({next(iter(v)) for v in seen.values()}) == 3   # three seeds, three maps


def test_same_seed_same_trajectory_over_many_steps_across_map_changes():
    """Two envs, different reset histories, the same seed: the same map and the same 40 steps
    bit for bit (the map is drawn from the env's generator made in reset)."""
    runs = []
    for history in ((), (5, 7)):
        env = _env("procedural_obstacles_coverage", max_cycles=40)
        for s in history:
            env.reset(seed=s)
        policy = GeodesicLloydPolicy(env)
        obs, _ = env.reset(seed=3)
        policy.reset()
        poses = []
        while env.agents:
            obs, *_ = env.step(policy(obs))
            poses.append(env.sim.poses().copy())
        runs.append((env.map_index, np.stack(poses)))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_train_and_test_splits_draw_disjoint_maps_and_map_seed_pins_one():
    maps = {}
    for split in ("train", "test"):
        env = _env("procedural_obstacles_coverage", map_split=split, max_cycles=2)
        maps[split] = set()
        for seed in range(12):
            env.reset(seed=seed)
            maps[split].add(_digest(env))
        assert len(maps[split]) == 12
    assert not maps["train"] & maps["test"]
    pinned = _env("procedural_obstacles_coverage", map_seed=4, max_cycles=2)
    digests = set()
    for seed in range(4):
        pinned.reset(seed=seed)
        assert pinned.map_index == 4
        digests.add(_digest(pinned))
    assert len(digests) == 1


def test_reference_policy_follows_the_new_map_on_reset():
    """Coverage: the known free cells change with the map; the policy's planner is the env's
    after each reset (the same tessellation, computed once a step)."""
    env = _env("procedural_office_coverage", max_cycles=3)
    policy = GeodesicLloydPolicy(env)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        assert policy.planner is env.planner
        np.testing.assert_array_equal(policy.planner.free, env.grid.free)
        policy(obs)
        assert policy.last_geometry is env.geometry


def test_bad_procedural_options_are_clear_errors():
    with pytest.raises(ValueError, match="map_split"):
        _env("procedural_obstacles_coverage", map_split="validation")
    with pytest.raises(ValueError, match="map_seed"):
        _env("procedural_obstacles_coverage", map_seed=-1)
    with pytest.raises(ValueError, match="procedural maps only"):
        _env("l_shape_coverage", map_seed=3)
    with pytest.raises(ValueError, match="unknown procedural map"):
        _env("procedural_obstacles_coverage", map="procedural:cave")
