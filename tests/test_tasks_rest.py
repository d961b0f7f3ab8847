"""The rest criterion (:class:`coverage_env.tasks.walls.RestMonitor`): a push a wall stops
and a law that chatters about a point are rest; a slide along a wall, a steady drift, a
push into a wall farther than ``radius`` and a window not yet full are not."""

from __future__ import annotations

import numpy as np
import pytest

from coverage_env.tasks.walls import RestMonitor, nearest_points, slide_off, wall_distances, walls_near

H = 0.05
OCC = np.zeros((40, 40), np.float32)
OCC[24:, :] = 1.0                     # a wall from x = 1.2 m
NEAR = np.array([[1.025, 1.025]])     # 0.175 m from the wall's face
FAR = np.array([[0.525, 1.025]])      # 0.675 m from it


def _monitor(steps=5, radius=0.4):
    return RestMonitor(1, steps=steps, tol=0.05, resolution=H, radius=radius, threshold=0.5)


def _feed(mon, velocities, p):
    out = [mon.update(np.array([v], float), p, OCC) for v in velocities]
    return out[-1], float(mon.speed[0])


def test_push_into_a_near_wall_is_rest_and_into_a_far_one_is_not():
    rest, speed = _feed(_monitor(), [(0.5, 0.01)] * 5, NEAR)
    assert rest and speed == pytest.approx(0.01)
    rest, speed = _feed(_monitor(), [(0.5, 0.01)] * 5, FAR)
    assert not rest and speed == pytest.approx(np.hypot(0.5, 0.01))
    rest, _ = _feed(_monitor(radius=0.1), [(0.5, 0.01)] * 5, NEAR)   # the wall beyond radius
    assert not rest


def test_chatter_about_a_point_is_rest_a_drift_or_a_slide_is_not():
    # the office's robot 0 (seed 0): u flipping between two values within 2 cm
    chatter = [(-0.04, -0.13), (0.04, 0.13)] * 3
    rest, speed = _feed(_monitor(steps=6), chatter, FAR)
    assert rest and speed < 1e-12
    rest, speed = _feed(_monitor(steps=6), [(0.0, 0.1), (0.0, 0.0)] * 3, FAR)   # mean 0.05: drifts
    assert not rest and speed == pytest.approx(0.05)
    rest, speed = _feed(_monitor(), [(0.3, -0.2)] * 5, NEAR)                    # along the wall
    assert not rest and speed == pytest.approx(0.2)


def test_no_rest_before_the_window_is_full_and_reset_empties_it():
    mon = _monitor(steps=5)
    assert [mon.update(np.zeros((1, 2)), FAR, OCC) for _ in range(5)] == [False] * 4 + [True]
    mon.reset()
    assert not mon.update(np.zeros((1, 2)), FAR, OCC)
    with pytest.raises(ValueError, match="steps"):
        _monitor(steps=0)


def test_outside_the_grid_is_wall_and_the_guard_slides_by_the_same_rule():
    off = walls_near(OCC, np.array([0.025, 1.025]), H, 0.4, 0.5)    # against the grid's edge
    np.testing.assert_allclose(slide_off(np.array([-1.0, 0.3]), off, H, 0.4), [0.0, 0.3], atol=1e-12)
    from coverage_env.policies.control import WallGuard
    guard = WallGuard(OCC.shape, H, 0.17, slide_radius=0.4, look_ahead=0.8, threshold=0.5)
    v = np.array([0.4, 0.1])
    g = guard.apply(v, NEAR[0], OCC)
    assert g[0] == pytest.approx(0.0, abs=1e-12) and 0.0 < g[1] <= 0.1


def test_wall_distance_is_to_the_cells_square_and_the_slide_is_away_from_its_nearest_point():
    # one 0.2 m wall cell, [0.4, 0.6) x [0.4, 0.6); a point off its corner and one off its face
    h = 0.2
    occ = np.zeros((5, 5), np.float32)
    occ[2, 2] = 1.0
    corner = np.array([0.3, 0.3])            # 0.1 m from the corner (0.4, 0.4) in x and y
    off = walls_near(occ, corner, h, 0.3, 0.5)
    off = off[np.all(np.abs(off - [0.2, 0.2]) < 1e-12, axis=1)]   # the wall cell (outside cells too)
    assert wall_distances(off, h)[0] == pytest.approx(np.hypot(0.1, 0.1))
    # the old rule (centre distance less half a cell) said 0.183 m, 4 cm more
    assert np.linalg.norm(off[0]) - 0.5 * h == pytest.approx(0.2 * np.sqrt(2) - 0.1)
    np.testing.assert_allclose(nearest_points(off, h), [[0.1, 0.1]])
    face = np.array([[0.25, 0.05], [0.05, -0.25], [0.02, 0.03]])     # across a face; inside
    np.testing.assert_allclose(wall_distances(face, h), [0.15, 0.15, 0.0])
    np.testing.assert_allclose(nearest_points(face, h), [[0.15, 0.0], [0.0, -0.15], [0.02, 0.03]])
    # off the diagonal, the push goes along the line to the corner, not to the centre
    # (that one would leave (0.36, -0.48))
    v = slide_off(np.array([1.0, 0.0]), np.array([[0.2, 0.15]]), h, 0.4)
    np.testing.assert_allclose(v, [0.2, -0.4], atol=1e-12)
