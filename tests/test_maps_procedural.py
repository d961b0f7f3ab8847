"""Procedural maps: determinism, fixed shapes, connectivity for the body, disjoint splits, errors."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from coverage_env.maps import OccupancyMap
from coverage_env.maps import procedural as P
from coverage_env.maps.procedural import (BODY_RADIUS, configuration_space, map_seed,
                                          obstacles_map, office_map, procedural_map)

# the sweeps' small maps (0.1 m cells): a few ms each
SMALL = {"office": dict(size=(8.0, 6.0), resolution=0.1),
         "obstacles": dict(size=(6.0, 6.0), resolution=0.1, n_obstacles=4)}
GEN = {"office": office_map, "obstacles": obstacles_map}


def _digest(m: OccupancyMap) -> str:
    return hashlib.sha256(np.packbits(m.free).tobytes() + repr(m.shape).encode()).hexdigest()


def _check_body_connected(m: OccupancyMap, body_radius: float = BODY_RADIUS,
                          clearance: float = 0.05) -> None:
    """The module's guarantees: the body's cells are one component, every free cell is near
    one, the free cells are one component, the outer boundary is wall."""
    c = configuration_space(m, body_radius, clearance)
    assert ndimage.label(c)[1] == 1, m.name
    assert ndimage.label(m.free)[1] == 1, m.name
    t = (body_radius + clearance) / m.resolution + 0.5
    near = ndimage.distance_transform_edt(~c) < math.sqrt(2) * t - 1e-9
    assert not (m.free & ~near).any(), m.name
    assert not (m.free[0].any() or m.free[-1].any() or m.free[:, 0].any() or m.free[:, -1].any())


# ----------------------------------------------------------------------------- body space
def test_configuration_space_matches_brute_force() -> None:
    m = obstacles_map(11, **SMALL["obstacles"])
    c = configuration_space(m, 0.17, 0.05)
    occ = np.argwhere(~m.free)
    d, _ = cKDTree(occ).query(np.argwhere(np.ones(m.shape, bool)))
    t = (0.17 + 0.05) / m.resolution + 0.5
    assert np.array_equal(c.ravel(), d >= t - 1e-9)


def test_default_body_radius_is_the_robots() -> None:
    from coverage_env.sim.robot import robot_body_radius

    assert BODY_RADIUS == pytest.approx(robot_body_radius())


def test_maps_layer_needs_no_mujoco() -> None:
    import subprocess
    import sys

    code = ("import sys, coverage_env.maps.procedural as p; p.office_map(0, size=(8.0, 6.0), "
            "resolution=0.1); assert 'mujoco' not in sys.modules and 'numba' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


# ----------------------------------------------------------------------------- determinism, shape
@pytest.mark.parametrize("kind", sorted(GEN))
def test_same_seed_same_map(kind: str) -> None:
    gen = GEN[kind]
    for seed in (0, 1, 12345):
        a, b = gen(seed), gen(seed)
        assert a.free.tobytes() == b.free.tobytes() and a.name == b.name == f"{kind}-{seed}"
    g1, g2 = np.random.default_rng(7), np.random.default_rng(7)
    assert gen(g1).free.tobytes() == gen(g2).free.tobytes()
    assert gen(g1).free.tobytes() == gen(g2).free.tobytes()     # both advanced alike
    assert gen(0).free.tobytes() != gen(1).free.tobytes()


@pytest.mark.parametrize("kind", sorted(GEN))
def test_full_size_maps_connected(kind: str) -> None:
    for seed in range(3):
        m = GEN[kind](seed)
        assert m.shape == {"office": (320, 240), "obstacles": (200, 200)}[kind]
        assert m.resolution == 0.05 and m.origin == (0.0, 0.0, 0.0)
        _check_body_connected(m)


@pytest.mark.parametrize("kind, params, shape", [
    ("office", dict(size=(8.0, 6.0), resolution=0.1), (80, 60)),
    ("office", dict(size=(9.33, 7.0), resolution=0.1), (93, 70)),
    ("office", dict(size=(12.0, 12.0), resolution=0.05, n_corridors=2), (240, 240)),
    ("obstacles", dict(size=(6.0, 4.0), resolution=0.1, n_obstacles=2), (60, 40)),
    ("obstacles", dict(size=(10.0, 10.0), resolution=0.04), (250, 250)),
])
def test_shape_depends_only_on_size(kind: str, params: dict, shape: tuple) -> None:
    for seed in range(4):
        assert GEN[kind](seed, **params).shape == shape


def test_office_variants_connected() -> None:
    for seed, params in enumerate([dict(n_corridors=0), dict(n_corridors=2),
                                   dict(size=(24.0, 10.0), wall_thickness=0.15),
                                   dict(furniture_per_room=(4, 6), extra_door_prob=0.0),
                                   dict(min_room_size=1.3, door_width=0.8, max_room_size=2.0)]):
        m = office_map(seed, **params)
        _check_body_connected(m)
    big = office_map(3, body_radius=0.3, clearance=0.1, door_width=1.2, corridor_width=1.8)
    _check_body_connected(big, body_radius=0.3, clearance=0.1)


def test_obstacles_variants_connected() -> None:
    for seed, params in enumerate([dict(round_fraction=0.0), dict(round_fraction=1.0),
                                   dict(rotate_boxes=False), dict(n_obstacles=0),
                                   dict(n_obstacles=20, box_size=(0.3, 0.8),
                                        disc_radius=(0.15, 0.4))]):
        m = obstacles_map(seed, **params)
        _check_body_connected(m)
    assert obstacles_map(0, n_obstacles=0).n_free == 196 * 196        # the bare hall


def test_obstacles_keep_min_gap() -> None:
    m = obstacles_map(4, min_gap=0.8)
    labels, n = ndimage.label(~m.free)
    assert n == 11                                  # the wall and 10 obstacles, none merged
    d = ndimage.distance_transform_edt(labels != labels[0, 0])   # to the wall
    for k in range(1, n + 1):
        if k != labels[0, 0]:
            assert d[labels == k].min() * m.resolution >= 0.8


def test_office_walls_doors_furniture() -> None:
    m = office_map(0, furniture_per_room=(0, 0), extra_door_prob=0.0)
    furnished = office_map(0)
    assert furnished.n_free < m.n_free              # furniture takes floor
    occ = ~m.free
    assert occ[:2].all() and occ[-2:].all() and occ[:, :2].all() and occ[:, -2:].all()
    assert not occ[2:-2, 2:-2].all(axis=0).any()    # no interior wall runs wall to wall
    assert 0.55 < m.n_free / m.free.size < 0.97


# ----------------------------------------------------------------------------- sweeps
@pytest.mark.parametrize("kind", sorted(GEN))
def test_sweep_connected_small(kind: str) -> None:
    for seed in range(40):
        _check_body_connected(GEN[kind](seed, **SMALL[kind]))


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(GEN))
def test_sweep_connected_300_seeds(kind: str) -> None:
    digests = set()
    for seed in range(40, 340):
        m = GEN[kind](seed, **SMALL[kind])
        _check_body_connected(m)
        digests.add(_digest(m))
    assert len(digests) == 300
    for seed in range(40, 60):                      # regenerated: the same bytes
        assert _digest(GEN[kind](seed, **SMALL[kind])) in digests


# ----------------------------------------------------------------------------- splits
def test_map_seed_streams_disjoint() -> None:
    train = [map_seed("train", i) for i in range(2000)]
    test = [map_seed("test", i) for i in range(2000)]
    assert all(s % 2 == 0 for s in train) and all(s % 2 == 1 for s in test)
    assert len(set(train)) == len(set(test)) == 2000
    assert all(0 <= s < 2 ** 128 for s in train + test)
    assert map_seed("train", 3) == map_seed("train", np.int64(3))


def _split_digests(kind: str, n: int) -> None:
    train = {_digest(procedural_map(kind, i, "train", **SMALL[kind])) for i in range(n)}
    test = {_digest(procedural_map(kind, i, "test", **SMALL[kind])) for i in range(n)}
    assert len(train) == len(test) == n
    assert not train & test


@pytest.mark.parametrize("kind", sorted(GEN))
def test_split_maps_disjoint(kind: str) -> None:
    _split_digests(kind, 25)


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(GEN))
def test_split_maps_disjoint_200_each(kind: str) -> None:
    _split_digests(kind, 200)


def test_procedural_map_is_the_generator_on_the_split_seed() -> None:
    m = procedural_map("office", 4, split="test", **SMALL["office"])
    ref = office_map(map_seed("test", 4), **SMALL["office"])
    assert m.free.tobytes() == ref.free.tobytes() and m.name == "office-test-4"
    assert procedural_map("obstacles", 0).shape == (200, 200)


@pytest.mark.parametrize("call, match", [
    (lambda: map_seed("val", 0), "split"),
    (lambda: map_seed("train", -1), "index"),
    (lambda: map_seed("train", 1.0), "index"),
    (lambda: procedural_map("maze", 0), "kind"),
    (lambda: procedural_map("office", 0, split="dev"), "split"),
    (lambda: procedural_map("office", 0, colour="red"), "colour"),
])
def test_split_errors(call, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        call()


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("params, name", [
    (dict(door_width=0.3), "door_width"),                  # narrower than the body
    (dict(corridor_width=0.4), "corridor_width"),
    (dict(min_room_size=0.3), "min_room_size"),            # a room smaller than the body
    (dict(min_room_size=1.0), "min_room_size"),            # no room for a door and frames
    (dict(max_room_size=2.0), "max_room_size"),
    (dict(size=(2.0, 2.0)), "size"),                       # not one room
    (dict(size=(6.0, 5.0)), "size"),                       # no corridor between two rooms
    (dict(size=(8.0, 5.5), n_corridors=2), "n_corridors=2"),
    (dict(size=(8.0,)), "size"),
    (dict(size=(-8.0, 6.0)), "size"),
    (dict(n_corridors=3), "n_corridors"),
    (dict(resolution=0.0), "resolution"),
    (dict(resolution=0.2, wall_thickness=0.2), "resolution"),   # coarser than the body
    (dict(wall_thickness=0.01), "wall_thickness"),
    (dict(extra_door_prob=1.5), "extra_door_prob"),
    (dict(furniture_per_room=(2, 1)), "furniture_per_room"),
    (dict(furniture_per_room=(0, 1.5)), "furniture_per_room"),
    (dict(furniture_size=(0.0, 1.0)), "furniture_size"),
    (dict(furniture_depth=(1.0,)), "furniture_depth"),
    (dict(body_radius=-0.1), "body_radius"),
    (dict(clearance=float("nan")), "clearance"),
])
def test_office_bad_input(params: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        office_map(0, **params)


@pytest.mark.parametrize("params, name", [
    (dict(min_gap=0.3), "min_gap"),                        # narrower than the body
    (dict(n_obstacles=40), "n_obstacles"),                 # more than fit
    (dict(n_obstacles=-1), "n_obstacles"),
    (dict(n_obstacles=2.0), "n_obstacles"),
    (dict(box_size=(9.0, 12.0)), "box_size"),
    (dict(disc_radius=(4.5, 5.0)), "disc_radius"),
    (dict(disc_radius=(0.5, 0.2)), "disc_radius"),
    (dict(round_fraction=-0.1), "round_fraction"),
    (dict(size=(1.0, 1.0)), "size"),
    (dict(resolution=-0.05), "resolution"),
    (dict(wall_thickness=0.0), "wall_thickness"),
])
def test_obstacles_bad_input(params: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        obstacles_map(0, **params)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3", None])
def test_bad_seed(seed) -> None:
    for gen in GEN.values():
        with pytest.raises(ValueError, match="seed"):
            gen(seed)


def test_office_layout_retries_are_capped(monkeypatch) -> None:
    monkeypatch.setattr(P, "_wall_between", lambda a, b, t: None)     # no door fits anywhere
    with pytest.raises(ValueError, match="no room layout .* in 100 tries"):
        office_map(0, **SMALL["office"])


def test_obstacle_retries_are_capped(monkeypatch) -> None:
    monkeypatch.setattr(P, "_OBSTACLE_FILL", 10.0)       # let the request past the area check
    with pytest.raises(ValueError, match="in 20 attempts .* n_obstacles=30"):
        obstacles_map(0, size=(6.0, 6.0), resolution=0.1, n_obstacles=30)
