"""Exploration core: the ray walker, the occupancy belief, entropy, eq. 10, explored fraction."""

from __future__ import annotations

import doctest
import math
import subprocess
import sys

import numpy as np
import pytest

import coverage_env.exploration as ex
from coverage_env.exploration import (OccupancyBelief, binary_entropy, exploration_fields,
                                      explored_fraction, power_offsets, ray_cells)
from coverage_env.exploration import belief as belief_mod
from coverage_env.exploration import raycast

L_HIT = math.log(0.7 / (1 - 0.7))     # +0.8473: logit(p_hit), the definition
L_MISS = math.log(0.4 / (1 - 0.4))    # -0.4055


def one_ray(x, y, angle, rng, hit=True):
    """Arrays for one robot with one ray."""
    return dict(origins=[[x, y]], angles=[[angle]], ranges=[[rng]], hit=[[hit]])


def repeat_miss(n, lo=-5.0):
    v = 0.0
    for _ in range(n):
        v = max(v + L_MISS, lo)
    return v


def repeat_hit(n, hi=5.0):
    v = 0.0
    for _ in range(n):
        v = min(v + L_HIT, hi)
    return v


# ---------------------------------------------------------------------------- the walker
def _reference_cells(a, b, shape):
    """Cells whose open interior the segment meets with positive length, and that length."""
    nx, ny = shape
    (x0, y0), (x1, y1) = a, b
    out = {}
    for ix in range(nx):
        for iy in range(ny):
            t0, t1, ok = 0.0, 1.0, True
            for d, lo, hi in ((x1 - x0, ix - x0, ix + 1 - x0), (y1 - y0, iy - y0, iy + 1 - y0)):
                if d == 0:
                    ok &= lo < 0 < hi
                else:
                    ta, tb = sorted((lo / d, hi / d))
                    t0, t1 = max(t0, ta), min(t1, tb)
            if ok and t1 > t0:
                out[(ix, iy)] = (t1 - t0) * math.hypot(x1 - x0, y1 - y0)
    return out


def test_walker_against_brute_force():
    rng = np.random.default_rng(7)
    shape = (7, 9)
    for trial in range(1500):
        a = rng.uniform(-3, 11, 2)
        b = a + rng.normal(0, 0.7, 2) if trial % 3 == 0 else rng.uniform(-3, 11, 2)
        got = [tuple(c) for c in ray_cells(a, b, shape)]
        assert len(set(got)) == len(got)
        # a 4-connected chain
        for p, q in zip(got, got[1:]):
            assert abs(p[0] - q[0]) + abs(p[1] - q[1]) == 1
        ref = _reference_cells(a, b, shape)
        # dense samples along the segment all fall in walked cells
        t = np.linspace(0, 1, 4001)[:, None]
        pts = np.floor(a + t * (b - a)).astype(int)
        inside = (pts[:, 0] >= 0) & (pts[:, 0] < shape[0]) & (pts[:, 1] >= 0) & (pts[:, 1] < shape[1])
        assert {tuple(p) for p in pts[inside]} <= set(got)
        # exactly the crossed cells; the only tolerated difference is a near-vertex clip
        for c in set(got) - set(ref):
            assert _touches(a, b, c), (a, b, c)
        for c in set(ref) - set(got):
            assert ref[c] < 1e-9, (a, b, c, ref[c])
        # order: start cell first, end cell last (when the ends are inside)
        if got and 0 <= a[0] < shape[0] and 0 <= a[1] < shape[1]:
            assert got[0] == tuple(np.floor(a).astype(int))
        if got and 0 <= b[0] < shape[0] and 0 <= b[1] < shape[1]:
            assert got[-1] == tuple(np.floor(b).astype(int))


def _touches(a, b, c, tol=1e-9):
    """The closed cell ``c`` (grown by ``tol``) meets the segment: the documented vertex case."""
    (x0, y0), (x1, y1) = a, b
    t0, t1 = 0.0, 1.0
    for d, lo, hi in ((x1 - x0, c[0] - tol - x0, c[0] + 1 + tol - x0),
                      (y1 - y0, c[1] - tol - y0, c[1] + 1 + tol - y0)):
        if d == 0:
            if not lo <= 0 <= hi:
                return False
        else:
            ta, tb = sorted((lo / d, hi / d))
            t0, t1 = max(t0, ta), min(t1, tb)
    return t1 >= t0


def test_walker_boundary_cases():
    # through a vertex exactly: the walker steps in x first (documented)
    assert ray_cells((0.5, 0.5), (2.5, 2.5), (4, 4)).tolist() == [[0, 0], [1, 0], [1, 1], [2, 1], [2, 2]]
    # in -x and -y through a vertex: x first again
    assert ray_cells((2.5, 2.5), (0.5, 0.5), (4, 4)).tolist() == [[2, 2], [1, 2], [1, 1], [0, 1], [0, 0]]
    # along a grid line y = 2: row 2 (floor)
    assert ray_cells((0.5, 2.0), (2.5, 2.0), (4, 4)).tolist() == [[0, 2], [1, 2], [2, 2]]
    # zero length: the cell it sits in
    assert ray_cells((1.2, 3.7), (1.2, 3.7), (4, 4)).tolist() == [[1, 3]]
    # entirely outside, and along the high edge x = nx (outside: x = 4 is in no cell)
    assert ray_cells((-1.0, -1.0), (-0.5, 5.0), (4, 4)).shape == (0, 2)
    assert ray_cells((4.0, 0.5), (4.0, 3.5), (4, 4)).shape == (0, 2)
    # crossing the whole grid from outside to outside: clipped, in order
    assert ray_cells((-5.0, 1.5), (9.0, 1.5), (4, 4)).tolist() == [[0, 1], [1, 1], [2, 1], [3, 1]]
    assert ray_cells((1.5, 9.0), (1.5, -9.0), (4, 4)).tolist() == [[1, 3], [1, 2], [1, 1], [1, 0]]
    # far-away ends do not loop for long or overflow
    assert len(ray_cells((-1e12, 0.5), (1e12, 0.5), (4, 4))) == 4
    with pytest.raises(ValueError, match="finite"):
        ray_cells((np.nan, 0), (1, 1), (4, 4))


# ---------------------------------------------------------------------------- the belief
def test_hand_worked_ray_one_update():
    b = OccupancyBelief((8, 3))
    # lidar at x = 0.5 in row 1; a wall surface at x = 5.0 (the edge between cells 4 and 5)
    n = b.update(**one_ray(0.5, 1.5, 0.0, 4.5, hit=True))
    L = b.log_odds
    assert n == 6
    np.testing.assert_array_equal(L[0:5, 1], np.full(5, L_MISS))   # free along it
    assert L[5, 1] == L_HIT                                       # occupied at its end
    assert (L[6:, 1] == 0).all() and (L[:, [0, 2]] == 0).all()    # beyond / beside: untouched
    assert b.probability[3, 1] == pytest.approx(0.4, abs=1e-15)
    assert b.probability[5, 1] == pytest.approx(0.7, abs=1e-15)
    assert b.entropy[7, 1] == math.log(2)
    assert sorted(b.changed.tolist()) == [ix * 3 + 1 for ix in range(6)]
    # the same wall seen travelling in -x: the hit is the wall's cell (1), not the free one (2)
    b2 = OccupancyBelief((8, 3))
    b2.update(**one_ray(6.5, 1.5, math.pi, 4.5, hit=True))
    assert b2.log_odds[1, 1] == L_HIT
    np.testing.assert_allclose(b2.log_odds[2:7, 1], L_MISS)
    assert b2.log_odds[0, 1] == 0 and b2.log_odds[7, 1] == 0


def test_hand_worked_ray_with_map_geometry():
    # grid rotated by 90 degrees: its x axis points along world +y
    from coverage_env.maps import OccupancyMap

    m = OccupancyMap(np.ones((6, 4), bool), resolution=0.5, origin=(10.0, 5.0, math.pi / 2))
    b = OccupancyBelief(m)
    assert (b.shape, b.resolution, b.origin) == ((6, 4), 0.5, (10.0, 5.0, math.pi / 2))
    # world (9.25, 5.25) is local (0.25, 0.75): cell (0, 1); world angle pi/2 is local +x
    b.update(**one_ray(9.25, 5.25, math.pi / 2, 0.75, hit=True))   # ends at local x = 1.0
    L = b.log_odds
    np.testing.assert_allclose(L[:2, 1], L_MISS, rtol=0, atol=1e-12)
    assert L[2, 1] == pytest.approx(L_HIT, abs=1e-12)
    assert np.count_nonzero(L) == 3
    with pytest.raises(ValueError, match="resolution/origin"):
        OccupancyBelief(m, resolution=0.5)


def test_n_updates_exact_log_odds_and_clamp():
    b = OccupancyBelief((8, 3))
    ray = one_ray(0.5, 1.5, 0.0, 4.5, hit=True)
    for n in range(1, 5):
        b.update(**ray)
        assert b.log_odds[2, 1] == repeat_miss(n)
        assert b.log_odds[5, 1] == repeat_hit(n)
    # without freezing, the clamp binds: 13 misses reach -5, 6 hits reach +5
    nf = OccupancyBelief((8, 3), tau_prime=0.0)
    for _ in range(20):
        nf.update(**ray)
    assert nf.log_odds[2, 1] == -5.0 and nf.log_odds[5, 1] == 5.0
    assert not nf.frozen.any()
    assert nf.entropy[2, 1] == pytest.approx(float(binary_entropy(1 / (1 + math.exp(5)))), rel=1e-12)
    # a tighter clamp binds earlier
    tight = OccupancyBelief((8, 3), clamp=(-4.0, 1.0), tau_prime=0.0)
    for _ in range(3):
        tight.update(**ray)
    assert tight.log_odds[5, 1] == 1.0
    assert tight.log_odds[2, 1] == repeat_miss(3)


def test_max_range_ray_gives_no_hit():
    b = OccupancyBelief((8, 3))
    b.update(**one_ray(0.5, 1.5, 0.0, 4.5, hit=False))
    L = b.log_odds
    # free to the range limit, x = 5.0, which lies in cell 5; no cell gets a hit
    np.testing.assert_array_equal(L[0:6, 1], np.full(6, L_MISS))
    assert (L <= 0).all() and (L[6:, 1] == 0).all()
    # miss_only: a ray that hit another robot is treated the same way
    b2 = OccupancyBelief((8, 3))
    b2.update(**one_ray(0.5, 1.5, 0.0, 4.5, hit=True), miss_only=[[True]])
    np.testing.assert_array_equal(b2.log_odds, b.log_odds)


def test_cell_updated_once_per_scan_and_hit_wins():
    b = OccupancyBelief((8, 3))
    # two identical rays in one scan: one miss per cell, one hit
    b.update(origins=[[0.5, 1.5]], angles=[[0.0, 0.0]], ranges=[[4.5, 4.5]], hit=[[True, True]])
    assert b.log_odds[2, 1] == L_MISS and b.log_odds[5, 1] == L_HIT
    # one ray crosses cell (3, 1), another in the same scan ends on it: hit only
    b = OccupancyBelief((8, 3))
    b.update(origins=[[0.5, 1.5]], angles=[[0.0, 0.0]], ranges=[[5.5, 2.5]], hit=[[False, True]])
    assert b.log_odds[3, 1] == L_HIT
    assert b.log_odds[2, 1] == L_MISS and b.log_odds[5, 1] == L_MISS
    # two robots in one call: two updates, in order
    b = OccupancyBelief((8, 3))
    b.update(origins=[[0.5, 1.5], [0.5, 1.5]], angles=[[0.0], [0.0]], ranges=[[4.5], [4.5]],
             hit=[[True], [True]])
    assert b.log_odds[2, 1] == 2 * L_MISS and b.log_odds[5, 1] == 2 * L_HIT
    assert b.n_updates == 2


def test_explored_and_frozen_counts_match_the_docs():
    # documented: an unseen free cell is explored (e < tau) after 10 misses, frozen after 12
    b = OccupancyBelief((8, 3))
    ray = one_ray(0.5, 1.5, 0.0, 4.5, hit=False)
    for n in range(1, 16):
        b.update(**ray)
        e = b.entropy[2, 1]
        assert (e < b.tau) == (n >= 10), n
        assert bool(b.frozen[2, 1]) == (n >= 12), n
        assert bool(b.explored[2, 1]) == (n >= 10)
    assert b.log_odds[2, 1] == repeat_miss(12)        # frozen at the 12th: no 13th miss
    # walls: explored after 5 hits, frozen after 6, believed occupied after 2
    w = OccupancyBelief((8, 3))
    hit_ray = one_ray(0.5, 1.5, 0.0, 4.5, hit=True)
    for n in range(1, 9):
        w.update(**hit_ray)
        assert bool(w.believed_occupied[5, 1]) == (n >= 2)
        assert (w.entropy[5, 1] < w.tau) == (n >= 5)
        assert bool(w.frozen[5, 1]) == (n >= 6)
    assert not w.believed_occupied[2, 1] and not w.believed_occupied[7, 1]   # free, unknown


def test_frozen_cells_never_change():
    b = OccupancyBelief((8, 3))
    for _ in range(12):
        b.update(**one_ray(0.5, 1.5, 0.0, 7.4, hit=False))    # freezes row 1, cells 0..7
    assert b.frozen[:, 1].all()
    before = b.log_odds.copy()
    # a hit on a frozen free cell, misses through frozen cells: nothing changes
    n = b.update(**one_ray(0.5, 1.5, 0.0, 3.5, hit=True))    # hit cell 4 (x = 4.25)
    assert n == 0
    np.testing.assert_array_equal(b.log_odds, before)
    # rays from another side: frozen cells stay, unfrozen ones change
    b.update(**one_ray(3.5, 0.5, math.pi / 2, 1.5, hit=True))   # (3,0) miss, (3,1) hit?, (3,2)
    assert b.log_odds[3, 1] == before[3, 1]
    assert b.log_odds[3, 0] == L_MISS and b.log_odds[3, 2] == L_HIT
    c = b.copy()
    b.reset()
    assert (b.log_odds == 0).all() and not b.frozen.any() and (b.entropy == math.log(2)).all()
    b.update(**one_ray(0.5, 1.5, 0.0, 3.5, hit=True))
    assert b.log_odds[4, 1] == L_HIT                       # reset: no longer frozen
    assert c.frozen[:, 1].all() and c.log_odds[4, 1] == before[4, 1]   # the copy is independent


def test_entropy_values_and_symmetry():
    assert binary_entropy(0.0) == 0.0 and binary_entropy(1.0) == 0.0
    assert binary_entropy(0.5) == math.log(2)
    p = np.linspace(0, 1, 101)
    e = binary_entropy(p)
    np.testing.assert_allclose(e, e[::-1], rtol=0, atol=1e-15)
    assert not np.isnan(e).any() and (e >= 0).all()
    assert binary_entropy(0.2) == pytest.approx(-(0.2 * math.log(0.2) + 0.8 * math.log(0.8)))
    with pytest.raises(ValueError, match="p"):
        binary_entropy([0.5, 1.5])
    with pytest.raises(ValueError, match="p"):
        binary_entropy([np.nan])
    # the belief's kept entropy is the entropy of its probability, at every level reached
    b = OccupancyBelief((8, 3), tau_prime=0.0)
    for k in range(16):
        b.update(**one_ray(0.5, 1.5, 0.0, 4.5, hit=k % 3 != 0))
        np.testing.assert_allclose(b.entropy, binary_entropy(b.probability), rtol=1e-12, atol=0)


def test_eq10_fields_on_a_hand_made_map():
    e = np.array([[0.0, 0.099, 0.1],
                  [0.3, math.log(2), 0.02]])
    phi, zeta = exploration_fields(e, tau=0.1, eps_phi=1e-3, eps_zeta=1e-2)
    np.testing.assert_array_equal(phi, [[1e-3, 1e-3, 0.1], [0.3, math.log(2), 1e-3]])
    np.testing.assert_array_equal(zeta, [[1e-2, 1e-2, 0.1], [0.3, math.log(2), 1e-2]])
    # defaults: tau 0.1, eps_phi 1e-3, eps_zeta 1e-2
    phi_d, zeta_d = exploration_fields(e)
    np.testing.assert_array_equal(phi_d, phi)
    np.testing.assert_array_equal(zeta_d, zeta)
    # out= writes in place; cells= rewrites only those
    out = (np.zeros_like(e), np.zeros_like(e))
    r = exploration_fields(e, tau=0.2, out=out)
    assert r[0] is out[0] and r[1] is out[1]
    assert out[0][0, 2] == 1e-3 and out[1][1, 0] == 0.3
    e2 = e.copy()
    e2[1, 0] = 0.01
    exploration_fields(e2, tau=0.2, out=out, cells=[3])
    assert out[0][1, 0] == 1e-3 and out[1][1, 0] == 1e-2
    np.testing.assert_array_equal(out[0], exploration_fields(e2, tau=0.2)[0])


def test_incremental_fields_match_full_after_updates():
    b = OccupancyBelief((30, 20), resolution=0.1)
    rng = np.random.default_rng(3)
    phi, zeta = b.fields()
    for _ in range(25):
        angs = rng.uniform(-np.pi, np.pi, 40)
        b.update(origins=rng.uniform(0.2, 2.5, (2, 2)), angles=[angs, angs + 0.1],
                 ranges=rng.uniform(0, 1.5, (2, 40)), hit=rng.random((2, 40)) < 0.5)
        b.fields(out=(phi, zeta), incremental=True)
    full = b.fields()
    np.testing.assert_array_equal(phi, full[0])
    np.testing.assert_array_equal(zeta, full[1])
    assert (b.entropy < b.tau).any()


def test_explored_fraction_hand_made():
    e = np.array([[0.0, 0.05, 0.5],
                  [0.09, 0.1, 0.7]])
    truth = np.array([[True, True, True],
                      [False, True, False]])
    # truly free: 4 cells; below 0.1: (0,0), (0,1) -> 2 of 4 ((1,0) is below but not free)
    assert explored_fraction(e, truth, tau=0.1) == 0.5
    assert explored_fraction(e, truth, tau=0.3) == 0.75     # 0.0, 0.05, 0.1 of 4
    assert explored_fraction(e, truth, tau=0.6) == 1.0
    assert explored_fraction(e, np.zeros_like(truth), tau=0.1) == 0.0
    with pytest.raises(ValueError, match="truth_free"):
        explored_fraction(e, truth[:, :2])
    with pytest.raises(ValueError, match="truth_free"):
        explored_fraction(e, truth.astype(int))
    with pytest.raises(ValueError, match="entropy"):
        explored_fraction(np.full((2, 3), np.nan), truth)
    with pytest.raises(ValueError, match="tau"):
        explored_fraction(e, truth, tau=-1.0)


def test_power_offsets():
    # c_k = s (R_max^2 - R_k^2): -s R_k^2 shifted so the largest sensor's offset is 0
    np.testing.assert_allclose(power_offsets([1.0, 2.0, 0.5], zeta_scale=0.01),
                               [0.03, 0.0, 0.0375], rtol=1e-14)
    np.testing.assert_array_equal(power_offsets([3.0], zeta_scale=1.0), [0.0])
    assert power_offsets([2.0, 1.0])[1] == pytest.approx(3 * ex.EPS_ZETA)
    for bad in ([np.nan], [-1.0], [[1.0]]):
        with pytest.raises(ValueError, match="radii"):
            power_offsets(bad)
    with pytest.raises(ValueError, match="zeta_scale"):
        power_offsets([1.0], zeta_scale=0.0)


# ---------------------------------------------------------------------------- bad input
GOOD = dict(origins=[[0.5, 1.5]], angles=[[0.0, 0.5]], ranges=[[2.0, 1.0]], hit=[[True, False]])


@pytest.mark.parametrize("change, match", [
    (dict(origins=[[np.nan, 1.5]]), "origins"),
    (dict(origins=[[0.5, 1.5, 0.0, 1.0]]), "origins"),
    (dict(origins=[0.5, 1.5]), "origins"),
    (dict(ranges=[[np.nan, 1.0]]), "ranges"),
    (dict(ranges=[[np.inf, 1.0]]), "ranges"),
    (dict(ranges=[[-0.1, 1.0]]), "ranges"),
    (dict(ranges=[[2.0]]), "ranges"),
    (dict(ranges=[[2.0, 1.0], [1.0, 1.0]]), "ranges"),
    (dict(angles=[[np.nan, 0.5]]), "angles"),
    (dict(angles=[[[0.0, 0.5]]]), "angles"),
    (dict(hit=[[True]]), "hit"),
    (dict(hit=[[2, 0]]), "hit"),
    (dict(hit=[["a", "b"]]), "hit"),
    (dict(miss_only=[[True]]), "miss_only"),
    (dict(hit=None), "hit"),
])
def test_bad_update_raises_and_changes_nothing(change, match):
    b = OccupancyBelief((8, 3))
    b.update(**GOOD)
    state = (b.log_odds.copy(), b.entropy.copy(), b.frozen.copy(), b.n_updates)
    args = {**GOOD, **change}
    with pytest.raises(ValueError, match=match):
        b.update(**args)
    np.testing.assert_array_equal(b.log_odds, state[0])
    np.testing.assert_array_equal(b.entropy, state[1])
    np.testing.assert_array_equal(b.frozen, state[2])
    assert b.n_updates == state[3]
    # and it still updates as before afterwards
    b.update(**GOOD)
    assert b.log_odds[1, 1] == 2 * L_MISS


def test_bad_update_scan_object_and_mixed_input():
    b = OccupancyBelief((8, 3))

    class Scan:
        origins = np.array([[0.5, 1.5, 0.1]])
        angles = [np.array([0.0])]
        ranges = [np.array([np.nan])]
        hit = [np.array([True])]

    with pytest.raises(ValueError, match="ranges"):
        b.update(Scan())
    with pytest.raises(ValueError, match="scan"):
        b.update(Scan(), origins=[[0, 0]])
    with pytest.raises(ValueError, match="scan"):
        b.update(object())
    assert (b.log_odds == 0).all() and b.n_updates == 0
    Scan.ranges = [np.array([2.0])]
    b.update(Scan())                       # duck-typed scan; a third origin column is ignored
    assert b.log_odds[2, 1] == L_HIT


@pytest.mark.parametrize("kwargs, match", [
    (dict(tau=0.05, tau_prime=0.05), "tau_prime"),
    (dict(tau=0.1, tau_prime=0.2), "tau_prime"),
    (dict(tau_prime=-0.01), "tau_prime"),
    (dict(clamp=(-2.0, 3.5)), "clamp"),           # OctoMap's: nothing could ever be explored
    (dict(clamp=(1.0, 2.0)), "clamp"),
    (dict(clamp=(-np.inf, 5.0)), "clamp"),
    (dict(p_hit=0.4), "p_hit"),
    (dict(p_miss=0.6), "p_miss"),
    (dict(occupied_threshold=0.3), "occupied_threshold"),
    (dict(tau=1.0), "tau"),
    (dict(surface_margin=0.9), "surface_margin"),
    (dict(resolution=0.0), "resolution"),
    (dict(origin=(0.0, np.nan, 0.0)), "origin"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OccupancyBelief((8, 3), **kwargs)


def test_bad_grid():
    for grid in ((0, 3), (3,), "ab"):
        with pytest.raises(ValueError, match="grid"):
            OccupancyBelief(grid)


@pytest.mark.parametrize("entropy, kwargs, match", [
    (np.array([0.1, np.nan]), {}, "NaN"),
    (np.array([0.1, -1e-3]), {}, ">= 0"),
    (np.zeros(3), dict(tau=np.nan), "tau"),
    (np.zeros(3), dict(eps_phi=0.0), "eps_phi"),
    (np.zeros(3), dict(eps_zeta=-1.0), "eps_zeta"),
    (np.zeros(3), dict(out=(np.zeros(4), np.zeros(3))), "out"),
    (np.zeros(3), dict(out=(np.zeros(3, np.float32), np.zeros(3))), "out"),
    (np.zeros(3), dict(cells=[0]), "cells"),
    (np.zeros(3), dict(out=(np.zeros(3), np.zeros(3)), cells=[5]), "cells"),
    (np.array(["a"]), {}, "entropy"),
])
def test_bad_fields(entropy, kwargs, match):
    with pytest.raises(ValueError, match=match):
        exploration_fields(entropy, **kwargs)


def test_bad_fields_leave_out_untouched():
    out = (np.full(3, 7.0), np.full(3, 7.0))
    with pytest.raises(ValueError):
        exploration_fields(np.array([0.0, np.nan, 1.0]), out=out)
    assert (out[0] == 7).all() and (out[1] == 7).all()


# ---------------------------------------------------------------------------- determinism
def test_deterministic_and_robot_order_fixed():
    rng = np.random.default_rng(11)
    origins = rng.uniform(0.3, 2.7, (4, 2))
    angles = rng.uniform(-np.pi, np.pi, (4, 60))
    ranges = rng.uniform(0.0, 2.0, (4, 60))
    hit = rng.random((4, 60)) < 0.6
    a, b = OccupancyBelief((30, 30), 0.1), OccupancyBelief((30, 30), 0.1)
    for _ in range(15):
        na = a.update(origins=origins, angles=angles, ranges=ranges, hit=hit)
        nb = b.update(origins=origins, angles=list(angles), ranges=list(ranges), hit=list(hit))
        assert na == nb
    np.testing.assert_array_equal(a.log_odds, b.log_odds)
    np.testing.assert_array_equal(a.entropy, b.entropy)
    np.testing.assert_array_equal(a.frozen, b.frozen)
    # order matters where freezing intervenes: robot 0's miss freezes a cell that robot 1 hits
    def primed():
        p = OccupancyBelief((8, 3))
        for _ in range(11):
            p.update(**one_ray(0.5, 1.5, 0.0, 6.5, hit=False))
        return p
    miss = dict(o=[0.5, 1.5], a=0.0, r=6.5, h=False)
    hit_ = dict(o=[6.5, 1.5], a=math.pi, r=3.5, h=True)         # hits cell (2, 1)
    first, second = primed(), primed()
    for bel, order in ((first, (miss, hit_)), (second, (hit_, miss))):
        bel.update(origins=[order[0]["o"], order[1]["o"]], angles=[[order[0]["a"]], [order[1]["a"]]],
                   ranges=[[order[0]["r"]], [order[1]["r"]]], hit=[[order[0]["h"]], [order[1]["h"]]])
    assert first.frozen[2, 1] and first.log_odds[2, 1] == repeat_miss(12)
    assert not second.frozen[2, 1]
    assert second.log_odds[2, 1] == pytest.approx(repeat_miss(11) + L_HIT + L_MISS, abs=1e-12)


# ---------------------------------------------------------------------------- layering, sim
def test_exploration_imports_neither_mujoco_nor_sim():
    code = ("import sys, coverage_env.exploration; "
            "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith('mujoco.') "
            "or m.startswith('coverage_env.sim')]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_mark_scan_uses_the_same_model():
    from coverage_env.maps import load_map
    from coverage_env.sim import MultiRobotSim, mark_scan

    sim = MultiRobotSim(load_map("lshape"), poses=[(2.0, 1.0, 0.3), (4.0, 1.0, 2.0)])
    grid = sim.map.resample(0.1)
    scan = sim.lidar()
    seen, hit = mark_scan(scan, grid)
    for k in range(2):      # one robot per belief: no cross-robot "hit wins"
        s1, h1 = mark_scan(scan, grid, robots=[k])
        b = OccupancyBelief(grid)
        b.update(origins=scan.origins[k:k + 1], angles=scan.angles[k:k + 1],
                 ranges=scan.ranges[k:k + 1], hit=scan.hit[k:k + 1], hit_points=scan.inside[k:k + 1])
        np.testing.assert_array_equal(b.log_odds > 0, h1)
        np.testing.assert_array_equal(b.log_odds < 0, s1 & ~h1)
    assert seen.any() and hit.any()
    # the whole scan's seen set is the union of the robots'
    s0, _ = mark_scan(scan, grid, robots=[0])
    s1, _ = mark_scan(scan, grid, robots=[1])
    np.testing.assert_array_equal(seen, s0 | s1)


def test_hit_points_put_a_grazing_ray_s_hit_in_the_wall_it_hit():
    """A ray that ends on a wall's face next to its corner, heading away from the wall's
    extent: a point a margin beyond the end along the ray lies in the free cell past the
    corner; the hit point clamped into the wall (``hit_points``) takes the wall's cell."""
    # wall cell (6, 6) = [6, 7] x [6, 7]; the ray from (3, 8) ends on its face x = 6 at
    # y = 6.001 and goes on down-right, towards the free cell (6, 5)
    end = np.array([6.0, 6.001])
    o = np.array([3.0, 8.0])
    ang = math.atan2(*(end - o)[::-1])
    rng = float(np.hypot(*(end - o)))
    ray = dict(origins=[o], angles=[[ang]], ranges=[[rng]], hit=[[True]])
    along = OccupancyBelief((10, 10))
    along.update(**ray)
    assert along.log_odds[6, 5] == L_HIT and along.log_odds[6, 6] == 0.0  # why hit_points exist
    b = OccupancyBelief((10, 10))
    b.update(**ray, hit_points=[[[6.0 + 1e-6, 6.001]]])
    assert b.log_odds[6, 6] == L_HIT                    # the wall's cell
    assert b.log_odds[6, 5] == 0.0                      # the free cell past the corner: untouched
    np.testing.assert_array_equal(b.log_odds[:5, :] < 0, along.log_odds[:5, :] < 0)  # same free walk
    # NaN: no point known, the rule along the ray; a scan's ``inside`` is used when present
    c = OccupancyBelief((10, 10))
    c.update(**ray, hit_points=[[[np.nan, np.nan]]])
    np.testing.assert_array_equal(c.log_odds, along.log_odds)

    class Scan:
        origins, angles, ranges, hit = ray["origins"], ray["angles"], ray["ranges"], ray["hit"]
        inside = [np.array([[6.0 + 1e-6, 6.001]])]

    d = OccupancyBelief((10, 10))
    d.update(Scan())
    np.testing.assert_array_equal(d.log_odds, b.log_odds)


@pytest.mark.parametrize("points, match", [
    ([[[1.0, 1.0]]], r"hit_points\[0\] must have shape \(2, 2\)"),
    ([[[np.inf, 1.0]] * 2], "finite"),
    ([[[np.nan, 1.0]] * 2], "NaN together"),
    ([[["a", "b"]] * 2], "numeric"),
    ([[[1.0, 1.0]] * 2, [[1.0, 1.0]] * 2], "robots"),
])
def test_bad_hit_points_raise_and_change_nothing(points, match):
    b = OccupancyBelief((8, 3))
    b.update(**GOOD)
    before = b.log_odds.copy()
    with pytest.raises(ValueError, match=match):
        b.update(**GOOD, hit_points=points)
    np.testing.assert_array_equal(b.log_odds, before)


def test_docstring_examples():
    for mod in (ex, belief_mod, raycast):
        res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
        assert res.failed == 0 and res.attempted > 0, mod.__name__


def test_observed_fields_equal_eq10_and_the_blocking_rule_bit_for_bit():
    """From float32 channels of a channel-last image (strided), with values on either side of
    tau and of the occupancy threshold: the same e, phi, zeta and blocked as
    exploration_fields and numpy's comparison give."""
    from coverage_env.exploration import observed_fields

    rng = np.random.default_rng(0)
    img = rng.uniform(0, 1, (40, 30, 3)).astype(np.float32)
    t32 = np.float32(0.8)
    img[0, :6, 1] = [t32, np.nextafter(t32, np.float32(1)), np.nextafter(t32, np.float32(0)), 0.8, 0.0, 1.0]
    img[1, :4, 0] = [0.0, 1.0, np.float32(0.1 / np.log(2)), np.float32(0.1 / np.log(2)) * np.float32(1.0000001)]
    ent, occ = img[..., 0], img[..., 1]
    e, phi, zeta, blocked = observed_fields(ent, occ, 0.1, 1e-3, 1e-2, 0.8, entropy_scale=np.log(2))
    e_ref = ent.astype(np.float64).ravel() * np.log(2)
    phi_ref, zeta_ref = exploration_fields(e_ref, 0.1, 1e-3, 1e-2)
    for got, want in ((e, e_ref), (phi, phi_ref), (zeta, zeta_ref), (blocked, occ.ravel() > 0.8)):
        np.testing.assert_array_equal(got, want)
    assert blocked[1] and not blocked[0]          # float32(0.8) itself is not above 0.8
    bad = ent.copy()
    bad[3, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        observed_fields(bad, occ)
    bad[3, 3] = -0.5
    with pytest.raises(ValueError, match=">= 0"):
        observed_fields(bad, occ)
    with pytest.raises(ValueError, match="one shape"):
        observed_fields(ent, occ[:-1])
    with pytest.raises(ValueError, match="float"):
        observed_fields(ent.astype(int), occ)
