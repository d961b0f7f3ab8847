"""The scenario registry: named, versioned tasks of the benchmark, in one table.

A :class:`Scenario` fixes everything an experiment depends on: the map, the team (size,
sensor radii, who is driven from outside), the task (coverage of a known map, or exploration
of an unknown one), the episode length, the planning grid and the exploration parameters of
eq. 10.  ``coverage_env.parallel_env(name, **overrides)`` builds one; an override replaces a
field (an unknown key is an error listing the valid ones).

======================================  ====  ======  =====  ==========================  ====
name                                    map   robots  task   sensor radius (m)           T
======================================  ====  ======  =====  ==========================  ====
``l_shape_coverage`` (v2)               lshape   3    cover  4.0                         300
``office_coverage`` (v2)                office   4    cover  4.0                         400
``office_exploration`` (v1)             office   4    expl.  4.0                         1500
``office_exploration_heterogeneous``    office   4    expl.  2.5, 4.0, 3.0, 5.0 (power)  1500
(v1)
``procedural_office_exploration`` (v0)  drawn    4    expl.  4.0                         1500
``procedural_office_coverage`` (v0)     drawn    4    cover  4.0                         400
``procedural_obstacles_coverage`` (v0)  drawn    3    cover  4.0                         300
``willow_exploration`` (v0)             willow   4    expl.  4.0 (0.2 m grid)            20000
``intel_exploration`` (v0)              intel    4    expl.  4.0 (0.2 m grid)            6000
``levine_exploration`` (v0)             levine   4    expl.  4.0 (0.2 m grid)            1500
``stata_exploration`` (v0)              stata    4    expl.  4.0 (0.2 m grid)            6000
======================================  ====  ======  =====  ==========================  ====

The procedural scenarios draw a new map at each ``reset(seed)`` (an office of rooms,
corridors and furniture, 16 m x 12 m; a hall of boxes and round obstacles, 10 m x 10 m:
:mod:`coverage_env.maps.procedural`) from the ``map_split`` (``"train"`` by default,
``"test"`` held out), or keep the one ``map_seed`` pins; the grid's shape is fixed per
scenario, so the spaces are too.  The real floor plans travel inside the package (``coverage_env/assets/maps``, each with its
licence and attribution); ``max_cycles`` is what the reference policy needs to finish each.

What ``H`` is: on coverage tasks the paper's eq. 1 with ``phi = 1`` on the known map's free
cells (m^4: squared metres times area); on exploration tasks eq. 1 with ``phi`` and the
metric ``zeta * I`` of eq. 10 from the team's entropy map (Figs. 8-10), integrated over the
observable floor (the paper's whole-grid value is the env's ``H_grid`` info).  The reward is
``H``'s decrease over ``H_0 - H_ref`` (see :mod:`coverage_env.envs.multi_robot`).  The
heterogeneous scenario's robot 0 is driven by the caller (Fig. 10): its action comes from
outside and the reference policy plans the others around it.

Version history
---------------
A scenario's version moves whenever its episodes, rewards or observations change
(``CHANGELOG.md`` has the measurements).

* ``l_shape_coverage`` -- v2: the reward is normalised by ``H_0 - H_ref`` (``H_ref`` the
  point-robot descent's functional from the starts), so the reference policy's return is
  close to 1 from every start; observations gain ``agent_id`` and ``teammates``, and the
  global ``maps``' channel 2 marks every robot's cell.  v1: the known-map coverage task.
* ``office_coverage`` -- v2: as ``l_shape_coverage`` v2.  v1: the known-map coverage task.
* ``office_exploration`` -- v1: ``H`` and the reward integrate over the observable floor
  only (cells that are not floor dominated the whole-grid ``H`` at the end, so a complete
  exploration could score a negative return); ``agent_id``, ``teammates``, channel 2 as
  above.  v0: the paper's whole-grid ``H``.
* ``office_exploration_heterogeneous`` -- v1: as ``office_exploration`` v1.  v0: as v0 above.
* ``procedural_office_exploration``, ``procedural_office_coverage``,
  ``procedural_obstacles_coverage`` -- v0: a map per reset from the train or test split.
* ``willow_exploration``, ``intel_exploration``, ``levine_exploration``,
  ``stata_exploration`` -- v0: the packaged real floor plans, with the settings the real-map
  runs used (0.2 m planning grid, Levine's ``free_thresh`` 0.1), the grid cut to the floor.

Examples
--------
>>> from coverage_env.tasks import get_scenario, scenario_names
>>> scenario_names()[:4]
['l_shape_coverage', 'office_coverage', 'office_exploration', 'office_exploration_heterogeneous']
>>> scenario_names()[4:7]
['procedural_office_exploration', 'procedural_office_coverage', 'procedural_obstacles_coverage']
>>> scenario_names()[7:]
['willow_exploration', 'intel_exploration', 'levine_exploration', 'stata_exploration']
>>> s = get_scenario("office_exploration", n_robots=2)
>>> s.n_robots, s.task, s.radii()
(2, 'exploration', (4.0, 4.0))
>>> get_scenario("office_exploration", n_robot=2)
Traceback (most recent call last):
...
ValueError: unknown scenario option 'n_robot'; valid options: cell_size, collision_penalty, eps_phi, eps_zeta, exclude_border, explore_done, external, free_thresh, lidar_rays, map, map_params, map_seed, map_split, max_cycles, n_robots, obs_layout, occupied_threshold, p_hit, p_miss, render_size, rest_steps, rest_tol, rest_wall, sensor_radius, tau, tau_prime, window
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Scenario", "SCENARIOS", "get_scenario", "scenario_names", "procedural_kind", "check_number",
           "MAX_SENSOR_RADIUS"]

_TASKS = ("coverage", "exploration")
#: the longest sensor range (m) a scenario may ask for: stencils grow with (range / cell)^2
MAX_SENSOR_RADIUS = 30.0
#: numeric fields: (integer, low, high, low excluded, high excluded)
_NUMBERS = {
    "n_robots": (True, 1, 64, False, False),
    "max_cycles": (True, 1, 10 ** 8, False, False),
    "window": (True, 8, 1024, False, False),
    "lidar_rays": (True, 4, 4096, False, False),
    "rest_steps": (True, 1, 10 ** 6, False, False),
    "render_size": (True, 64, 4096, False, False),
    "tau": (False, 0.0, math.log(2.0), True, True),
    "tau_prime": (False, 0.0, math.log(2.0), True, True),
    "eps_phi": (False, 0.0, 1.0, True, False),
    "eps_zeta": (False, 0.0, 1.0, True, False),
    "p_hit": (False, 0.0, 1.0, True, True),
    "p_miss": (False, 0.0, 1.0, True, True),
    "occupied_threshold": (False, 0.0, 1.0, True, True),
    "collision_penalty": (False, 0.0, 1e6, False, False),
    "rest_tol": (False, 0.0, 1e6, True, False),
    "rest_wall": (False, 0.0, 1e3, False, False),
    "explore_done": (False, 0.0, 1.0, True, False),
}


def check_number(name: str, value, *, integer: bool = False, lo=None, hi=None, lo_open: bool = False,
                 hi_open: bool = False):
    """``value`` as a finite number (an ``int`` with ``integer``) in ``[lo, hi]`` (ends
    excluded where ``lo_open`` / ``hi_open``); a ``ValueError`` naming ``name`` otherwise.
    Booleans and strings are not numbers here (``n_robots=True``, ``cell_size="0.1"``).

    >>> check_number("n_robots", 3, integer=True, lo=1)
    3
    >>> check_number("cell_size", "0.1", lo=0.0)
    Traceback (most recent call last):
    ...
    ValueError: cell_size must be a number, got '0.1' (str)
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be {'an integer' if integer else 'a number'}, got {value!r} "
                         f"({type(value).__name__})")
    if not math.isfinite(float(value)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if integer and float(value) != int(value):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value) if integer else float(value)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value!r}")
    return v
_SPLITS = ("train", "test")
_PROCEDURAL = ("office", "obstacles")


def procedural_kind(map_name) -> str | None:
    """``"office"`` / ``"obstacles"`` for ``map="procedural:<kind>"``, ``None`` for a map
    that is loaded (a name or a path); a ``ValueError`` for an unknown kind."""
    if not isinstance(map_name, str) or not map_name.startswith("procedural:"):
        return None
    kind = map_name.split(":", 1)[1]
    if kind not in _PROCEDURAL:
        raise ValueError(f"unknown procedural map {map_name!r}; use one of "
                         f"{', '.join('procedural:' + k for k in _PROCEDURAL)}")
    return kind
_LAYOUTS = ("global", "egocentric", "flat")


@dataclass(frozen=True)
class Scenario:
    """One benchmark task.  Fields after ``version`` may be overridden.

    Parameters
    ----------
    name, version, description : str, int, str
        Identity; ``name_v{version}`` is accepted wherever ``name`` is.
    task : {"coverage", "exploration"}
        ``coverage``: the map is known, ``phi = 1``; ``exploration``: the map is unknown,
        ``phi`` and the metric come from the team's occupancy belief (eq. 10).
    map : str
        A packaged map's name (``lshape``, ``office``, ``willow``, ``intel``, ``levine``,
        ``stata``), a path to a ROS ``map_server`` YAML, or ``procedural:office`` /
        ``procedural:obstacles`` (a new map each reset, see ``map_split``).
    n_robots : int
    sensor_radius : float or tuple of float
        Lidar range (m) of each robot, its sensor footprint; distinct values make the
        tessellation a power diagram (offsets ``eps_zeta * (R_max^2 - R_k^2)``, see
        :mod:`coverage_env.tasks.team`).
    max_cycles : int
        Episode length in control steps (0.1 s each); truncation comes exactly there.
    cell_size : float, optional
        Planning-grid cell (m); default the map's own resolution (the office: 284 x 333).
    external : tuple of int
        Robots whose actions come from outside the team (the reference policy leaves them).
    tau, tau_prime, eps_phi, eps_zeta, p_hit, p_miss, occupied_threshold : float
        Eq. 10 and the inverse sensor model (see :mod:`coverage_env.exploration`).
    obs_layout : {"global", "egocentric", "flat"}
        Whole-grid maps, a ``window`` x ``window`` crop around each robot, or one flat Box.
    window : int
        Egocentric crop side, cells.
    lidar_rays : int
        Rays per scan, over 360 degrees.
    collision_penalty : float
        Reward per robot in contact with a wall or another robot (default 0: the reward is
        the coverage term alone, so an episode's rewards sum to ``(H_0 - H_T) / G``, see
        :mod:`coverage_env.envs.multi_robot`).
    rest_tol, rest_steps, rest_wall : float, int, float
        The team is at rest when, for every robot, the mean of its reference velocity (the
        step to its cell's geodesic centroid, m) over the last ``rest_steps`` steps, less the
        push into a wall within ``rest_wall`` m, is shorter than ``rest_tol``
        (:class:`~coverage_env.tasks.walls.RestMonitor`: a push a wall stops and a law that
        chatters about a point move the robot nowhere).  Coverage tasks end there.
    explore_done : float
        Exploration is done (the episode terminates) when this fraction of the observable
        floor cells is explored (the truly free cells a robot's lidar can cross from where its
        body fits: :mod:`coverage_env.tasks.observable`; on the office all of them).  Not 1:
        a few cells beside walls may be crossed by no ray for a long time (CHANGELOG.md).
    free_thresh, exclude_border : float or None, bool
        Map loading (see :func:`coverage_env.maps.load_map`): override the YAML's
        ``free_thresh`` (Levine Hall needs 0.1: its outside is light grey), and ignore free
        space touching the map's edge when keeping the largest free component.
    render_size : int
        Height in pixels of each half of the ``rgb_array`` frame.
    map_split : {"train", "test"}
        Procedural maps (``map="procedural:office"`` or ``"procedural:obstacles"``): the
        split each ``reset`` draws its map from (:func:`coverage_env.maps.procedural.map_seed`:
        two disjoint streams, so no test map is ever trained on).
    map_seed : int, optional
        Procedural maps: pin the map of this index of the split for every episode (an
        evaluation on a fixed set); by default each ``reset(seed)`` draws an index from the
        env's generator, so the seed fixes the map too.
    map_params : tuple of (str, value) pairs
        Procedural maps: the generator's keyword arguments
        (:func:`~coverage_env.maps.procedural.office_map`,
        :func:`~coverage_env.maps.procedural.obstacles_map`); a ``dict`` is accepted.
    """

    name: str
    version: int
    description: str
    task: str
    map: str
    n_robots: int
    sensor_radius: float | tuple[float, ...] = 4.0
    max_cycles: int = 1000
    cell_size: float | None = None
    external: tuple[int, ...] = ()
    tau: float = 0.1
    tau_prime: float = 0.05
    eps_phi: float = 1e-3
    eps_zeta: float = 1e-2
    p_hit: float = 0.7
    p_miss: float = 0.4
    occupied_threshold: float = 0.8
    obs_layout: str = "global"
    window: int = 64
    lidar_rays: int = 180
    collision_penalty: float = 0.0
    rest_tol: float = 0.05
    rest_steps: int = 10
    rest_wall: float = 0.4
    explore_done: float = 0.999
    free_thresh: float | None = None
    exclude_border: bool = False
    render_size: int = 360
    map_split: str = "train"
    map_seed: int | None = None
    map_params: tuple = ()
    _fixed: tuple = field(default=("name", "version", "description", "task"), repr=False, compare=False)

    def __post_init__(self) -> None:
        """The one validation layer of scenario options: every field's type and range, so
        a bad override is an error naming the field, never a failure deep inside."""
        if self.task not in _TASKS:
            raise ValueError(f"task must be one of {_TASKS}, got {self.task!r}")
        for name, (integer, lo, hi, lo_open, hi_open) in _NUMBERS.items():
            check_number(name, getattr(self, name), integer=integer, lo=lo, hi=hi, lo_open=lo_open,
                         hi_open=hi_open)
        if self.cell_size is not None:
            check_number("cell_size", self.cell_size, lo=0.0, hi=5.0, lo_open=True)
        if self.free_thresh is not None:
            check_number("free_thresh", self.free_thresh, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        if not isinstance(self.map, (str, os.PathLike)) or not str(self.map):
            raise ValueError(f"map must be a map name, a path to a map YAML or 'procedural:<kind>', "
                             f"got {self.map!r}")
        if not isinstance(self.exclude_border, (bool, np.bool_)):
            raise ValueError(f"exclude_border must be True or False, got {self.exclude_border!r}")
        r = self.sensor_radius
        single = isinstance(r, (int, float, np.number)) and not isinstance(r, bool)
        if single:
            radii = (r,)
        elif isinstance(r, tuple):
            radii = r
        else:
            raise ValueError(f"sensor_radius must be a number or a tuple of one per robot, got {r!r}")
        for x in radii:
            check_number("sensor_radius", x, lo=0.0, hi=MAX_SENSOR_RADIUS, lo_open=True)
        if not single and len(radii) != self.n_robots:
            raise ValueError(f"sensor_radius has {len(radii)} values for {self.n_robots} robots")
        for k in self.external:
            check_number("external", k, integer=True, lo=0, hi=self.n_robots - 1)
        if self.obs_layout not in _LAYOUTS:
            raise ValueError(f"obs_layout must be one of {_LAYOUTS}, got {self.obs_layout!r}")
        if not (0 < self.tau_prime < self.tau < 0.6931):
            raise ValueError(f"need 0 < tau_prime < tau < ln 2, got tau={self.tau}, tau_prime={self.tau_prime}")
        if not self.p_miss < 0.5 < self.p_hit:
            raise ValueError(f"need p_miss < 0.5 < p_hit (a miss lowers, a hit raises the occupancy), "
                             f"got p_hit={self.p_hit}, p_miss={self.p_miss}")
        kind = procedural_kind(self.map)
        if self.map_split not in _SPLITS:
            raise ValueError(f"map_split must be one of {_SPLITS}, got {self.map_split!r}")
        if kind is None and (self.map_seed is not None or self.map_params):
            raise ValueError("map_seed and map_params apply to procedural maps only "
                             f"(map='procedural:office' or 'procedural:obstacles'), not map={self.map!r}")
        if self.map_seed is not None:
            check_number("map_seed", self.map_seed, integer=True, lo=0, hi=2 ** 31 - 1)

    @property
    def id(self) -> str:
        return f"{self.name}_v{self.version}"

    def radii(self) -> tuple[float, ...]:
        """Sensor radius of each robot."""
        r = self.sensor_radius
        if isinstance(r, (int, float)):
            return (float(r),) * int(self.n_robots)
        return tuple(float(x) for x in r)

    @classmethod
    def options(cls) -> list[str]:
        """The fields an override may set."""
        fixed = ("name", "version", "description", "task", "_fixed")
        return sorted(f.name for f in dataclasses.fields(cls) if f.name not in fixed)

    def replace(self, **overrides) -> "Scenario":
        """A copy with some fields replaced (validated; unknown keys are errors)."""
        valid = self.options()
        for k in overrides:
            if k not in valid:
                raise ValueError(f"unknown scenario option {k!r}; valid options: {', '.join(valid)}")
        o = dict(overrides)
        # sequences become tuples (the dataclass is frozen and hashable); types are checked
        # by the validation layer (__post_init__), so nothing is converted silently here
        r = o.get("sensor_radius")
        if r is not None and not isinstance(r, (int, float, str, bytes, np.number)) and hasattr(r, "__iter__"):
            o["sensor_radius"] = tuple(r)
        if "external" in o and hasattr(o["external"], "__iter__") and not isinstance(o["external"], str):
            o["external"] = tuple(o["external"])
        if isinstance(o.get("map_params"), dict):
            o["map_params"] = tuple(sorted(o["map_params"].items()))
        # a per-robot radius tuple follows a change of team size when it was uniform
        if "n_robots" in o and "sensor_radius" not in o and not isinstance(self.sensor_radius, (int, float)):
            raise ValueError("this scenario has one sensor radius per robot: pass sensor_radius "
                             "with n_robots")
        return dataclasses.replace(self, **o)


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            name="l_shape_coverage", version=2, task="coverage", map="lshape", n_robots=3,
            max_cycles=300,
            description="The paper's Fig. 4 room (10 m x 10 m, L-shaped obstacle), known map, "
                        "uniform density: geodesic cells that wrap around the obstacle.",
        ),
        Scenario(
            name="office_coverage", version=2, task="coverage", map="office", n_robots=4,
            max_cycles=400,
            description="The built-in office (14.2 m x 16.7 m, 284 x 333 cells), known map, "
                        "uniform density.",
        ),
        Scenario(
            name="office_exploration", version=1, task="exploration", map="office", n_robots=4,
            max_cycles=1500,
            description="The office, unknown map: the team's occupancy belief from its lidars "
                        "sets the density and metric of eq. 10 (the paper's Figs. 8-9).",
        ),
        Scenario(
            name="office_exploration_heterogeneous", version=1, task="exploration", map="office",
            n_robots=4, sensor_radius=(2.5, 4.0, 3.0, 5.0), external=(0,), max_cycles=1500,
            description="As office_exploration with four sensor radii (power cells) and robot 0 "
                        "driven from outside the team (the paper's Fig. 10).",
        ),
        Scenario(
            name="procedural_office_exploration", version=0, task="exploration", map="procedural:office",
            n_robots=4, max_cycles=1500,
            description="A procedural office (16 m x 12 m: rooms, corridors, doors, furniture; 320 x 240 "
                        "cells) drawn per reset from the split, unknown map.",
        ),
        Scenario(
            name="procedural_office_coverage", version=0, task="coverage", map="procedural:office",
            n_robots=4, max_cycles=400,
            description="A procedural office drawn per reset from the split, known map, uniform density.",
        ),
        Scenario(
            name="procedural_obstacles_coverage", version=0, task="coverage", map="procedural:obstacles",
            n_robots=3, max_cycles=300,
            description="A procedural hall (10 m x 10 m, boxes and round obstacles, like the paper's Fig. 4 "
                        "room; 200 x 200 cells) drawn per reset from the split, known map.",
        ),
        Scenario(
            name="willow_exploration", version=0, task="exploration", map="willow", n_robots=4,
            cell_size=0.2, max_cycles=20000,
            description="Willow Garage's floor plan (packaged, 0.2 m planning grid), unknown map.",
        ),
        Scenario(
            name="intel_exploration", version=0, task="exploration", map="intel", n_robots=4,
            cell_size=0.2, max_cycles=6000,
            description="The Intel Research lab's floor plan (packaged, 0.2 m planning grid), unknown map.",
        ),
        Scenario(
            name="levine_exploration", version=0, task="exploration", map="levine", n_robots=4,
            cell_size=0.2, max_cycles=1500, free_thresh=0.1,
            description="Levine Hall's floor plan (packaged, 0.2 m planning grid; its outside is light "
                        "grey, so free_thresh 0.1), unknown map.",
        ),
        Scenario(
            name="stata_exploration", version=0, task="exploration", map="stata", n_robots=4,
            cell_size=0.2, max_cycles=6000,
            description="MIT Stata Center's basement (packaged, 0.2 m planning grid), unknown map.",
        ),
    )
}


def scenario_names() -> list[str]:
    """Registered scenario names (without the version suffix)."""
    return list(SCENARIOS)


def get_scenario(name: str | Scenario, **overrides) -> Scenario:
    """The registered scenario ``name`` (or ``name_v{version}``) with ``overrides`` applied."""
    if isinstance(name, Scenario):
        return name.replace(**overrides) if overrides else name
    key = str(name)
    base = SCENARIOS.get(key)
    if base is None:
        for s in SCENARIOS.values():
            if key == s.id:
                base = s
                break
    if base is None:
        raise ValueError(f"unknown scenario {name!r}; registered: {', '.join(scenario_names())} "
                         f"(or with a version suffix, e.g. office_exploration_v1)")
    return base.replace(**overrides) if overrides else base

