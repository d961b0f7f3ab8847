"""Task logic of the benchmark, free of MuJoCo: the scenario registry and the team's
per-step geometry (tessellation, coverage functional, reference velocities).

- :mod:`coverage_env.tasks.scenarios` -- :class:`Scenario`, :data:`SCENARIOS`,
  :func:`get_scenario`: the named, versioned tasks (one table).
- :mod:`coverage_env.tasks.team` -- :class:`TeamPlanner` / :class:`TeamGeometry`: what the
  env's reward and the reference policy compute from the same observations.
- :mod:`coverage_env.tasks.observable` -- :class:`ObservableCells`: the floor cells a robot's
  lidar can cross from where its body fits, which exploration tasks are scored on.
- :mod:`coverage_env.tasks.walls` -- walls near a robot on the observed grid, the law's push
  into them removed (the policy's guard slides by it), and :class:`RestMonitor`, the rest
  criterion that ends coverage episodes.
"""

from .scenarios import SCENARIOS, Scenario, get_scenario, procedural_kind, scenario_names
from .team import GridFrame, TeamGeometry, TeamPlanner

__all__ = ["Scenario", "SCENARIOS", "get_scenario", "scenario_names", "procedural_kind", "GridFrame", "TeamGeometry",
           "TeamPlanner"]
