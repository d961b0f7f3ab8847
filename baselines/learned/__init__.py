"""Learned baselines: one shared-parameter network for the team, trained by imitation of the
reference policy (behaviour cloning with DAgger relabelling) or by independent PPO from the
team reward, with ``python -m baselines.train`` (see :mod:`baselines.train` and
``docs/learned.md``).

Registry names (``baselines.make_policy``): ``imitation`` and ``ppo`` load the checkpoints
shipped in ``baselines/learned/checkpoints/`` for the env's task (each with a JSON beside it:
the exact command, the hardware, the budget); ``learned`` is the better of the two on the
held-out maps (``BEST``, per task).  They
need torch (``pip install -e ".[learn]"``); this package imports without it, and building a
policy without it is an ``ImportError`` that says what to install.
"""

from .policy import (ACTIONS, BEST, CHECKPOINT_DIR, BestLearnedPolicy, ImitationPolicy, LearnedPolicy, PPOPolicy,
                     check_compatible, drive_intents, load_checkpoint, shipped_checkpoint)

__all__ = ["LearnedPolicy", "BestLearnedPolicy", "ImitationPolicy", "PPOPolicy", "BEST", "CHECKPOINT_DIR",
           "ACTIONS", "check_compatible", "drive_intents", "load_checkpoint", "shipped_checkpoint"]
