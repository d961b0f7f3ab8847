"""The reference policy's parameters: :class:`LloydConfig`, one frozen record.

``GeodesicLloydPolicy(env, config=LloydConfig(gain=0.5))`` or, the same,
``GeodesicLloydPolicy(env, gain=0.5)``: keyword overrides replace fields of the config given
(default :class:`LloydConfig()`); an unknown key is an error.

Examples
--------
>>> from coverage_env.policies import LloydConfig
>>> c = LloydConfig()
>>> c.stuck_steps, c.view_reach
(40, 3.0)
>>> c.replace(gain=0.5).gain
0.5
>>> c.replace(gian=0.5)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
TypeError: unknown LloydConfig field(s) 'gian'; known: gain, u_min, ...
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["LloydConfig"]

#: options that restored behaviour from before 2026-12-17 and are gone (CHANGELOG.md)
REMOVED = ("view_always", "view_strict", "own_checked", "view_pockets", "view_last")


@dataclass(frozen=True)
class LloydConfig:
    """Parameters of :class:`~coverage_env.policies.GeodesicLloydPolicy`, each documented
    here once.  The defaults are the measured ones (``docs/policy.md``, CHANGELOG.md).

    Parameters
    ----------
    gain : float
        The law: velocity per metre of the eq. 9 step ``u`` (1/s), capped at the robot's
        top speed.
    u_min : float
        ``|u|`` (m) below which the law counts as vanished (exploration: a robot whose cell
        still holds unexplored cells then falls back).
    stuck_steps : int
        Steps of position history a robot keeps; it is stuck when it moved less than
        ``stuck_distance`` over that window (a full window).
    stuck_distance : float
        See ``stuck_steps`` (m).
    pressed_ratio : float
        The law counts as pressing into a wall on a step where the wall guard leaves less
        than this fraction of its speed ...
    pressed_speed : float
        ... and it asks for more than this speed (m/s).
    pressed_steps : int
        Steps in a row of pressing after which the robot falls back (exploration: a target;
        coverage: ``goto:wall``), or, with nothing to go to, stands.
    commit_steps : int
        Least length (steps) of a fallback commitment.
    travel_slack : float
        An exploration commitment also lasts ``travel_slack`` times the planned path's
        driving time at top speed ...
    view_steps : int
        ... plus this many steps (a commitment shorter than the way there makes the law
        pull the robot back half way: swings of hundreds of steps).
    retry_steps : int
        A target not seen when its commitment ends is no target for this many steps (one a
        stuck robot or a walled-off path gave up on: for good).
    refresh_steps : int
        Exploration: a target's path is planned again when it is older than this many steps
        (walls seen since).
    claim_radius : float
        Frontier cells within this distance (m) of a teammate's target cost extra: they are
        taken only when nothing else is left.
    blacklist_radius : float
        A banned target bans every vertex within this distance (m) of it.
    view_reach : float
        How far (m) from a frontier cell the configuration space excludes (a slot narrower
        than the body, a free pocket no robot's part holds) a robot may stand to see it
        (1.5 m left a wedge between diagonal walls unseen on a real map: CHANGELOG.md).
    sight_limit : float
        A view stand's straight line of sight is blocked by a cell whose occupancy exceeds
        this (0.49: a never-seen cell, 0.5, blocks; it may be wall).
    last_reach : float
        The last resort's stands lie within this fraction of the team's shortest sensor
        range of the cell they watch.
    last_every : int
        The last resort's stands are made for the team every this many steps (between,
        cells explored since are dropped).
    field_slack : float
        A target's distance field is swept from the target until the robot and this far (m)
        beyond: enough for the look-ahead as the robot moves (swept again when it leaves).
    margin : float
        Clearance (m) added to the body radius in the configuration space.
    lookahead : float
        Radius (m) of the disc in which the carrot on a distance field is looked for.
    wall_reached : float
        Coverage: a ``goto:wall`` robot this close (m) to its target hands back to the law.
    wall_refresh_steps : int
        Coverage: a ``goto:wall`` path is planned again when older than this many steps.
    """

    gain: float = 1.0
    u_min: float = 0.15
    stuck_steps: int = 40
    stuck_distance: float = 0.1
    pressed_ratio: float = 0.3
    pressed_speed: float = 0.05
    pressed_steps: int = 10
    commit_steps: int = 150
    travel_slack: float = 1.5
    view_steps: int = 30
    retry_steps: int = 600
    refresh_steps: int = 40
    claim_radius: float = 1.5
    blacklist_radius: float = 0.5
    view_reach: float = 3.0
    sight_limit: float = 0.49
    last_reach: float = 0.9
    last_every: int = 20
    field_slack: float = 1.0
    margin: float = 0.05
    lookahead: float = 0.35
    wall_reached: float = 0.2
    wall_refresh_steps: int = 25

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            cast = int if f.type in ("int", int) else float
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
                raise TypeError(f"LloydConfig.{f.name} must be a number, got {value!r}")
            if cast is int and int(value) != value:
                raise TypeError(f"LloydConfig.{f.name} must be an integer, got {value!r}")
            value = cast(value)
            low = 1 if f.name in ("stuck_steps", "last_every") else 0
            if value < low:
                raise ValueError(f"LloydConfig.{f.name} must be at least {low}, got {value!r}")
            object.__setattr__(self, f.name, value)

    def replace(self, **changes) -> "LloydConfig":
        """A copy with ``changes`` (field names) replaced; an unknown name is a ``TypeError``
        that names the known ones (and says so where it is an option that was removed)."""
        names = [f.name for f in dataclasses.fields(self)]
        bad = [k for k in changes if k not in names]
        if bad:
            gone = [k for k in bad if k in REMOVED]
            why = (f" ({', '.join(gone)}: removed; its default behaviour is the only one now, "
                   f"see CHANGELOG.md)") if gone else ""
            raise TypeError(f"unknown LloydConfig field(s) {', '.join(map(repr, bad))}{why}; "
                            f"known: {', '.join(names)}")
        return dataclasses.replace(self, **changes) if changes else self
