"""The PettingZoo environments: thin glue over the simulation, the exploration core and the
team geometry (see :mod:`coverage_env.envs.multi_robot`, whose docstring is the docs page)."""

from .multi_robot import INFO_KEYS, CoverageParallelEnv

__all__ = ["CoverageParallelEnv", "INFO_KEYS", "parallel_env", "env"]


def parallel_env(scenario="office_exploration", render_mode=None, **overrides) -> CoverageParallelEnv:
    """A :class:`CoverageParallelEnv` of a registered scenario with ``overrides``."""
    return CoverageParallelEnv(scenario, render_mode=render_mode, **overrides)


def env(scenario="office_exploration", render_mode=None, **overrides):
    """The AEC version (PettingZoo's ``parallel_to_aec`` around :func:`parallel_env`, with
    each agent's action checked when it is given, so a bad one is refused at once and leaves
    nothing behind; PettingZoo's own wrapper stores it and fails every later step)."""
    from pettingzoo.utils import OrderEnforcingWrapper
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    class _CheckedAEC(parallel_to_aec_wrapper):
        def step(self, action):
            agent = self.agent_selection
            if not (self.terminations.get(agent) or self.truncations.get(agent)):
                self.env.validate_action(agent, action)
            super().step(action)

    return OrderEnforcingWrapper(_CheckedAEC(parallel_env(scenario, render_mode=render_mode, **overrides)))
