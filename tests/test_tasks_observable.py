"""The cells exploration tasks are scored on (`coverage_env.tasks.observable`)."""

from __future__ import annotations

import numpy as np
import pytest

from coverage_env.exploration.raycast import ray_cells
from coverage_env.tasks.observable import ObservableCells, observable_cells, standing_cells
from coverage_env.tasks.walls import wall_distances

from conftest import shared_map


def _brute_force(free, h, body, rng_m, starts):
    """Independent of the module's loops: stands from the clearance to every wall square
    (the grid's outside a wall), 4-connected flood fill from the starts, and every stand
    and end point tried for every free cell."""
    nx, ny = free.shape
    walls = np.argwhere(~free)
    border = [(i, j) for i in range(-1, nx + 1) for j in (-1, ny)] + \
             [(i, j) for i in (-1, nx) for j in range(ny)]
    walls = np.concatenate([walls, np.array(border)])
    stand = np.zeros_like(free)
    for i, j in np.argwhere(free):
        off = (walls - [i, j]) * h * -1.0          # cell centre relative to each wall cell's corner
        stand[i, j] = wall_distances(off, h).min() >= body
    comp = np.zeros_like(free)
    todo = [tuple(np.floor(np.asarray(s) / h).astype(int)) for s in starts]
    todo = [c for c in todo if stand[c]]
    while todo:
        c = todo.pop()
        if comp[c]:
            continue
        comp[c] = True
        for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            q = (c[0] + d[0], c[1] + d[1])
            if 0 <= q[0] < nx and 0 <= q[1] < ny and stand[q] and not comp[q]:
                todo.append(q)
    out = np.zeros_like(free)
    stands = np.argwhere(comp) + 0.5
    ends = [(0.5, 0.5), (0.1, 0.1), (0.9, 0.1), (0.1, 0.9), (0.9, 0.9)]
    for i, j in np.argwhere(free):
        for ex, ey in ends:
            e = np.array([i + ex, j + ey])
            for s in stands[np.hypot(*(stands - e).T) <= rng_m / h]:
                cells = ray_cells(tuple(s), tuple(e), free.shape)
                if free[cells[:, 0], cells[:, 1]].all():
                    out[i, j] = True
                    break
            if out[i, j]:
                break
    return out


def _rooms(seed):
    """A 24 x 18 grid of rooms: random walls, doors of one to four cells, a few blocks."""
    rng = np.random.default_rng(seed)
    free = np.ones((24, 18), bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    for x in rng.choice(np.arange(5, 19), 2, replace=False):
        free[x, :] = False
        d = rng.integers(1, 15)
        free[x, d:d + rng.integers(1, 5)] = True
    for _ in range(4):
        i, j = rng.integers(1, 22), rng.integers(1, 16)
        free[i:i + 2, j] = False
    return free


@pytest.mark.parametrize("seed", [0, 2, 3, 4])
def test_matches_a_brute_force_search(seed):
    """On random rooms with doors one to four cells wide (0.1 m cells, a 0.17 m body, a
    1.2 m sensor), the set equals a brute-force search over every stand, and it drops some
    free cells (narrow doors, corners out of range) but never a stand."""
    free = _rooms(seed)
    starts = [[0.35, 0.35], [2.05, 1.45]]
    got = observable_cells(free, 0.1, body_radius=0.17, sensor_range=1.2, starts=starts)
    want = _brute_force(free, 0.1, 0.17, 1.2, starts)
    np.testing.assert_array_equal(got, want)
    assert not (got & ~free).any()
    assert (free & ~got).any()


def test_standing_cells_is_the_clearance_to_wall_squares():
    """A stand is a cell whose centre is at least the body's radius from every wall
    cell's square: on a 0.2 m grid a wall's diagonal neighbour (its centre 0.14 m from the
    wall's corner) is no stand for a 0.17 m body, the next cell along the row is."""
    free = np.ones((9, 9), bool)
    free[4, 4] = False
    s = standing_cells(free, 0.2, 0.17)
    assert not s[5, 5] and not s[5, 4]
    assert s[6, 4] and s[6, 6] and s[6, 5]
    assert not s[0, 4]                      # the grid's edge is a wall
    assert standing_cells(free, 0.2, 0.13)[5, 5]   # 0.14 m clears a 0.13 m body


def test_only_components_holding_a_start_and_only_within_range():
    """A room sealed off from the start adds nothing, though a robot's start in it adds it;
    a strip one cell wide (no stand in it) is seen as far as the sensor reaches from the
    last stand on its line."""
    free = np.zeros((60, 12), bool)
    free[1:10, 1:5] = True                  # a room (0.9 x 0.4 m) ...
    free[10:59, 2] = True                   # ... and a strip 0.1 m wide out of it
    free[1:10, 7:11] = True                 # a sealed room beside them
    cells = ObservableCells(free, 0.1, body_radius=0.12, sensor_range=2.0)
    seen = cells([[0.25, 0.3]])
    assert not seen[1:10, 7:11].any()
    assert seen[1:10, 1:5].all()
    # the last stand on the strip's line is cell (8, 2), centre x = 0.85 m: 2 m reach the
    # point a tenth inside cell 28's near corners (x = 2.81 m), not cell 29's (2.91 m)
    assert np.flatnonzero(seen[10:, 2]).max() + 10 == 28
    assert seen[10:29, 2].all()
    both = cells([[0.25, 0.3], [0.5, 0.9]])
    assert both[1:10, 7:11].all()
    assert cells.components([[0.25, 0.3], [0.5, 0.9]]) == cells.components([[0.5, 0.9], [0.35, 0.3]])
    assert cells.components([[0.05, 0.05]]) == ()   # not a stand: no component
    assert not seen.flags.writeable


def test_bad_arguments_are_clear_errors():
    free = np.ones((5, 5), bool)
    with pytest.raises(ValueError, match="free"):
        ObservableCells(np.ones(5, bool), 0.1, body_radius=0.1, sensor_range=1.0)
    with pytest.raises(ValueError, match="resolution"):
        ObservableCells(free, 0.0, body_radius=0.1, sensor_range=1.0)
    with pytest.raises(ValueError, match="body_radius"):
        ObservableCells(free, 0.1, body_radius=float("nan"), sensor_range=1.0)
    with pytest.raises(ValueError, match="sensor_range"):
        ObservableCells(free, 0.1, body_radius=0.1, sensor_range=-1.0)


def test_office_scores_every_floor_cell_and_willow_not_all():
    """The office's exploration task scores all its floor (its episodes are those of
    before); Willow at 0.2 m leaves out 174 of its 28,318 floor cells (0.61 %), thin fan
    tips no stand sees within 4 m."""
    import coverage_env

    office = coverage_env.parallel_env("office_exploration")
    office.reset(seed=0)
    np.testing.assert_array_equal(office.truth_observable, office.truth_free)
    willow = shared_map("willow") / "willow-2010-02-18-0.10.yaml"
    env = coverage_env.parallel_env("office_exploration", map=str(willow), cell_size=0.2)
    env.reset(seed=0)
    assert not (env.truth_observable & ~env.truth_free).any()
    assert int(env.truth_free.sum()) == 28318
    assert int(env.truth_observable.sum()) == 28144
    # the env's explored fraction is over these cells (12 scans standing still: a cell is
    # explored after 10 misses)
    from coverage_env.exploration.belief import explored_fraction

    for _ in range(12):
        _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    tau = env.scenario.tau
    got = infos["robot_0"]["explored_fraction"]
    assert got > 0.0
    assert got == explored_fraction(env.belief.entropy, env.truth_observable, tau)
    assert got != explored_fraction(env.belief.entropy, env.truth_free, tau)
