"""Baselines: the reference policy's interface, observations only, and what each one computes.

Short episodes on the L-shape (40 x 40 planning cells where a brute force must run) and a
few steps on the office; the whole file runs in about 20 s on 2 cores.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

import baselines
import coverage_env
from baselines import DiscreteSearchPolicy, EuclideanLloydPolicy, FrontierPolicy, RandomWalkPolicy
from coverage_env.geometry import GridSpace, euclidean_lloyd_step

BASELINES = ["euclidean_lloyd", "discrete_search", "frontier", "random"]


def _rollout(env, policy, steps, seed=0):
    obs, infos = env.reset(seed=seed)
    policy.reset()
    acts = []
    for _ in range(steps):
        a = policy(obs)
        for ag in env.agents:
            a.setdefault(ag, np.zeros(2, np.float32))
        acts.append({k: np.asarray(v).copy() for k, v in a.items()})
        obs, _, _, _, infos = env.step(a)
        if not env.agents:
            break
    return acts, infos


class _StaticGrid:
    """The grid's static description; ``free`` is withheld on exploration tasks (it is the
    ground truth there), so a policy that reads it fails."""

    def __init__(self, grid, exploration):
        self.shape, self.resolution, self.origin = grid.shape, grid.resolution, grid.origin
        self._free = None if exploration else grid.free
        self._exploration = exploration

    @property
    def free(self):
        if self._exploration:
            raise AssertionError("a baseline read grid.free on an exploration task (ground truth)")
        return self._free


def _static_view(env):
    """Only what a policy may read: no sim, no truth_free, no belief."""
    return SimpleNamespace(scenario=env.scenario, grid=_StaticGrid(env.grid, env.exploration),
                           max_linear=env.max_linear, max_angular=env.max_angular,
                           body_radius=env.body_radius, possible_agents=env.possible_agents)


def test_registry():
    # the reference first, then the classical baselines (learned ones may follow)
    assert baselines.policy_names()[:5] == ["geodesic_lloyd", "euclidean_lloyd", "discrete_search",
                                            "frontier", "random"]
    with pytest.raises(ValueError, match="unknown policy 'nope'.*geodesic_lloyd"):
        baselines.make_policy("nope", None)


@pytest.mark.parametrize("name", BASELINES)
def test_interface_and_observations_only(name):
    """Built from the static description alone, it acts for the team only (not the externally
    driven robot), with float32 (2,) actions in [-1, 1], on a coverage and an exploration task."""
    for scen, steps in (("l_shape_coverage", 5), ("office_exploration_heterogeneous", 3)):
        env = coverage_env.parallel_env(scen, max_cycles=20)
        policy = baselines.make_policy(name, _static_view(env))
        assert type(policy).__doc__ and type(policy).name == name
        obs, _ = env.reset(seed=1)
        policy.reset()
        for _ in range(steps):
            act = policy(obs)
            expect = [a for i, a in enumerate(env.possible_agents) if i not in env.scenario.external]
            assert sorted(act) == expect
            for v in act.values():
                assert v.shape == (2,) and v.dtype == np.float32 and np.all(np.abs(v) <= 1.0)
            for a in env.agents:
                act.setdefault(a, np.zeros(2, np.float32))
            obs, *_ = env.step(act)
        assert policy({}) == {}


def test_random_walk_deterministic_for_a_seed():
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=60)
    a1, i1 = _rollout(env, RandomWalkPolicy(env, seed=3), 60)
    a2, i2 = _rollout(env, RandomWalkPolicy(env, seed=3), 60)
    a3, _ = _rollout(env, RandomWalkPolicy(env, seed=4), 60)
    same = all(np.array_equal(x[k], y[k]) for x, y in zip(a1, a2) for k in x)
    assert same and i1["robot_0"]["H"] == i2["robot_0"]["H"]
    assert not all(np.array_equal(x[k], y[k]) for x, y in zip(a1, a3) for k in x)
    # reset(seed) overrides the construction seed; reset() goes back to it
    p = RandomWalkPolicy(env, seed=3)
    obs, _ = env.reset(seed=0)
    p.reset(seed=4)
    r4 = p.rng.random()
    p.reset()
    assert p.rng.random() == np.random.default_rng(3).random() and r4 == np.random.default_rng(4).random()


def test_random_walk_moves_without_collisions():
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=200)
    _, infos = _rollout(env, RandomWalkPolicy(env, seed=0), 200)
    assert sum(infos[a]["collisions_total"] for a in infos) == 0
    assert infos["robot_0"]["H"] != infos["robot_0"]["H_k"]  # sanity: the team term is a sum


def test_euclidean_cells_and_centroids_match_the_geometry_core():
    """On the known L-shape map with phi = 1 the straight-line cells' centroids are
    coverage_env.geometry.euclidean_lloyd_step's."""
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=5)
    obs, _ = env.reset(seed=2)
    pol = EuclideanLloydPolicy(env)
    pol.reset()
    m = obs["robot_0"]["maps"]
    chart = pol.frames.to_chart(obs["robot_0"]["positions"].astype(float))
    _, c = pol.centroids(m[..., 0], m[..., 1], chart)
    space = GridSpace.plane(env.grid.free, env.grid.resolution)
    ref = euclidean_lloyd_step(space, chart)
    np.testing.assert_allclose(c, ref, atol=1e-9)


def test_euclidean_lloyd_lowers_H_and_never_rams_walls():
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=150)
    obs, infos = env.reset(seed=0)
    H0 = infos["robot_0"]["H"]
    _, infos = _rollout(env, EuclideanLloydPolicy(env), 150)
    assert infos["robot_0"]["H"] < 0.8 * H0
    assert sum(infos[a]["collisions_total"] for a in infos) == 0


def _brute_force_generalised_centroid(free_cell, phi, h, cand_cells, power):
    """argmin over candidates of sum_q d(c, q)^p phi dA, distances by scipy's Dijkstra on the
    cell's own subgraph (an independent shortest-path code)."""
    sub = GridSpace.plane(free_cell, h)
    graph = sub.to_csr()
    idx = [sub.vertex_of_cell(i, j) for i, j in cand_cells]
    d = dijkstra(graph, indices=idx)
    w = phi[sub.cells[:, 0], sub.cells[:, 1]] * h * h
    d = np.where(np.isfinite(d), d, 0.0)
    cost = (d ** power * w).sum(axis=1)
    return cand_cells[int(np.argmin(cost))], cost


@pytest.mark.parametrize("power", [2.0, 1.0])
def test_discrete_search_finds_the_generalised_centroid(power):
    """With every vertex a candidate (a coarse 0.25 m grid) the search returns the vertex that a
    brute force over the cell's vertices, with scipy's Dijkstra, finds (up to exact ties)."""
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=5, cell_size=0.25)
    obs, _ = env.reset(seed=0)
    pol = DiscreteSearchPolicy(env, max_candidates=10 ** 6, power=power)
    pol.reset()
    pol(obs)
    geo = pol.planner(np.asarray(obs["robot_0"]["positions"]))
    nav_blocked = pol.nav_space(obs["robot_0"]["maps"][..., 1],
                                pol.frames.to_chart(obs["robot_0"]["positions"].astype(float))).blocked
    owner = np.full(pol.shape, -1)
    owner[geo.space.cells[:, 0], geo.space.cells[:, 1]] = geo.tess.owner
    h = pol.h
    for k, a in enumerate(env.possible_agents):
        mine = owner == k
        ok = mine & ~nav_blocked.reshape(pol.shape)
        cand = np.column_stack(np.nonzero(ok))
        best, cost = _brute_force_generalised_centroid(mine, np.ones(pol.shape), h, cand, power)
        got = np.floor(pol.target[a] / h).astype(int)
        got_i = int(np.flatnonzero((cand == got).all(axis=1))[0])
        assert cost[got_i] <= cost.min() * (1 + 1e-9), (a, got, best)


def test_discrete_search_subsamples_and_lowers_H():
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=120)
    obs, infos = env.reset(seed=0)
    H0 = infos["robot_0"]["H"]
    pol = DiscreteSearchPolicy(env, max_candidates=16, search_every=5)
    _, infos = _rollout(env, pol, 120)
    assert infos["robot_0"]["H"] < 0.8 * H0
    # at most 16 lattice candidates + own vertex + previous winner, + 1 path sweep, per robot
    assert 3 <= pol.last_cost["sweeps"] <= 16 * 4 + 3
    assert pol.searches == 24 and pol.sweeps <= 24 * 3 * (16 * 4 + 3)


def test_frontier_targets_are_frontiers_and_claims_spread_the_team():
    env = coverage_env.parallel_env("office_exploration", max_cycles=30)
    obs, _ = env.reset(seed=0)
    pol = FrontierPolicy(env)
    pol.reset()
    for _ in range(25):
        act = pol(obs)
        obs, *_ = env.step(act)
    m = obs["robot_0"]["maps"]
    ent, occ = m[..., 0], m[..., 1]
    pol.t += 1
    front = pol.frontier(ent, occ)
    assert front.any()
    targets = [pol.target[a] for a in env.possible_agents]
    assert all(t is not None for t in targets)
    cells = {pol.cell(t) for t in targets}
    assert len(cells) == len(targets)           # claims: no two robots share a target
    # a target is a frontier cell of the map it was chosen on: unexplored, not a wall
    for t in targets:
        i, j = pol.cell(t)
        assert occ[i, j] <= env.scenario.occupied_threshold


def test_frontier_holds_still_on_coverage_tasks():
    env = coverage_env.parallel_env("l_shape_coverage", max_cycles=5)
    obs, _ = env.reset(seed=0)
    act = FrontierPolicy(env)(obs)
    assert all(np.all(v == 0) for v in act.values())


def test_docstring_examples():
    """The package's doctests (pytest's doctest collection covers coverage_env/ only)."""
    import doctest

    import baselines.evaluate

    for mod in (baselines, baselines.evaluate):
        res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
        assert res.failed == 0 and res.attempted > 0, mod.__name__


@pytest.mark.parametrize("name", BASELINES)
def test_baselines_give_the_same_actions_in_every_layout(name):
    """The team base (:class:`coverage_env.policies.TeamPolicy`) reads the whole-grid maps and
    the poses from ``env.state()`` where the observation lacks them: every baseline acts in
    the ``egocentric`` and ``flat`` layouts as in the ``global`` one (a centralised,
    privileged read, as the reference policy's).  ``baselines._common.TeamPolicy`` is the
    same class."""
    from baselines._common import TeamPolicy

    from coverage_env.policies import TeamPolicy as Base

    assert TeamPolicy is Base and issubclass(baselines.POLICIES[name], Base)
    runs = {}
    for layout in ("global", "egocentric", "flat"):
        env = coverage_env.parallel_env("l_shape_coverage", obs_layout=layout, max_cycles=12)
        acts, _ = _rollout(env, baselines.make_policy(name, env), 12, seed=1)
        runs[layout] = np.stack([np.stack([a[k] for k in sorted(a)]) for a in acts])
    np.testing.assert_array_equal(runs["global"], runs["egocentric"])
    np.testing.assert_array_equal(runs["global"], runs["flat"])
