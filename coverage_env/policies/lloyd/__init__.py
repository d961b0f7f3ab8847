"""The reference policy: the paper's geodesic Lloyd law with its Section 5.2 greedy fallback.

:class:`GeodesicLloydPolicy` maps the team's observations to actions; its parameters are a
:class:`LloydConfig` (``GeodesicLloydPolicy(env, config=LloydConfig(...))``, or keyword
overrides of its fields).  What drives each robot on a step is in ``policy.modes``.

1. **The control law** (eq. 9; eq. 6 where the metric is anisotropic): each robot's desired
   velocity is ``u_k = sum_{q in V_k} d z phi dA / sum phi dA`` on the tessellation of the
   team's maps (:class:`~coverage_env.tasks.TeamPlanner`, the one the env's reward uses, so
   it is computed once per step), scaled by ``gain`` and capped at the robot's top speed.
   ``z`` has metric length 1, i.e. chart length ``1 / sqrt(zeta)``, which is large in
   explored space; only the cap bounds the speed there, on purpose.
2. **The greedy fallback** (exploration): a robot whose control vanishes (``|u| < u_min``)
   while its cell still holds density above ``eps_phi``, or that has moved less than
   ``stuck_distance`` in ``stuck_steps``, or whose law the wall guard has cancelled for
   ``pressed_steps`` (density behind a wall: wall interiors and the building's outside stay
   unexplored for ever and pull the law into walls), heads for the nearest frontier cell
   (entropy above ``tau`` next to explored free space; targets a teammate already claimed
   cost extra) along the shortest path on the team's map, and commits to it for
   ``commit_steps`` (re-targeting when the target has been seen; blacklisting it when the
   robot gets stuck), then returns to the law.  A prototype found that switching back after
   a short greedy spell makes robots swing between two places for 1000+ steps; committing
   fixed it.  The commitment lasts at least as long as the planned path takes to drive
   (``travel_slack``) plus ``view_steps``; a target not seen by then is left for
   ``retry_steps``.  Frontier cells the configuration space excludes (narrow gaps, next to
   walls) are served from view stands: a free configuration within ``view_reach`` that sees
   one across cells seen free, the nearest, else the nearest that sees it from a part of the
   configuration space a robot stands in; so are those of free pockets no robot's part
   holds; the stands compete with the reachable frontier cells, nearest first.  The
   robot's own-cell candidates are ranked by the tessellation's distance and checked for a
   way in.  A robot with none of these goes, as a last resort, to the nearest stand whose
   ray to any unexplored cell crosses no believed wall (never-seen cells included).  When
   there is nothing at all and the law presses into a wall, it stands instead of pushing.
3. **Safety and drive** (:class:`~coverage_env.policies.base.TeamPolicy`, shared with the
   baselines): the component of the velocity into the nearest wall the team has seen is
   dropped and the speed is capped by the clearance ahead
   (:class:`~coverage_env.policies.control.WallGuard`), then a turn-then-drive controller makes
   the differential-drive command (:func:`~coverage_env.policies.control.unicycle_command`).

The parts, by file:

- :mod:`~coverage_env.policies.lloyd.config` -- :class:`LloydConfig`, every parameter;
- :mod:`~coverage_env.policies.lloyd.policy` -- the step: the law, each robot's switch between
  the law and the fallback, the modes, the drive;
- :mod:`~coverage_env.policies.lloyd.targets` -- the fallback's targets (own cell, frontier,
  view stand, last resort), bans, the path and the commitment's length;
- :mod:`~coverage_env.policies.lloyd.stands` -- view stands and the last resort's stands;
- :mod:`~coverage_env.policies.lloyd.sight` -- line of sight (compiled kernels).

It reads observations only (the ``global`` layout's maps, positions and poses) plus the
env's static description (grid geometry, robot limits, the scenario's parameters), never
the simulator.  In the ``egocentric`` and ``flat`` layouts, whose observations lack the
whole-grid maps, it reads the same values from ``env.state()``: a centralised, privileged
reference, which gives the same actions as in the ``global`` layout for the same seed.  It
shares the env's :class:`~coverage_env.tasks.TeamPlanner` (``env.planner``), whose cache
then holds the step's tessellation the env computed for its reward.  Robots the scenario
marks ``external`` get no action from it.

Examples
--------
>>> import coverage_env
>>> from coverage_env.policies import GeodesicLloydPolicy, LloydConfig
>>> env = coverage_env.parallel_env("l_shape_coverage", max_cycles=20)
>>> policy = GeodesicLloydPolicy(env, config=LloydConfig(gain=1.0))
>>> obs, infos = env.reset(seed=0)
>>> H0 = infos["robot_0"]["H"]
>>> policy.reset()
>>> while env.agents:
...     obs, rewards, terms, truncs, infos = env.step(policy(obs))
>>> bool(infos["robot_0"]["H"] < 0.9 * H0)          # 2 s of Lloyd lowers H
True
>>> policy.modes
{'robot_0': 'law', 'robot_1': 'law', 'robot_2': 'law'}
"""

from .config import LloydConfig
from .policy import MODES, GeodesicLloydPolicy

__all__ = ["GeodesicLloydPolicy", "LloydConfig", "MODES"]
