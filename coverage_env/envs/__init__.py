"""The PettingZoo environments: thin glue over the simulation, the exploration core and the
team geometry (see :mod:`coverage_env.envs.multi_robot`, whose docstring is the docs page)."""

from .multi_robot import INFO_KEYS, CoverageParallelEnv

__all__ = ["CoverageParallelEnv", "INFO_KEYS", "parallel_env", "env"]


def parallel_env(scenario="office_exploration", render_mode=None, **overrides) -> CoverageParallelEnv:
    """A :class:`CoverageParallelEnv` of a registered scenario with ``overrides``."""
    return CoverageParallelEnv(scenario, render_mode=render_mode, **overrides)


def env(scenario="office_exploration", render_mode=None, **overrides):
    """The AEC version (PettingZoo's ``parallel_to_aec`` around :func:`parallel_env`)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(scenario, render_mode=render_mode, **overrides))
