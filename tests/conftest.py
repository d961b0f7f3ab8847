"""Suite-wide settings: what CI (``CI`` set, as ``.ci/run`` runs it) requires of the tests.

* Hypothesis: the ``ci`` profile is derandomised (a fixed seed, so a CI run is repeatable)
  and prints the reproduction blob of a failing example; elsewhere the ``dev`` profile
  keeps Hypothesis's random search and prints the blob and seed too.  Choose one with
  ``HYPOTHESIS_PROFILE=ci`` (or ``dev``) to override.
* Real maps (``../shared/maps`` beside the checkout): :func:`shared_map` skips a test where
  the folder is absent, but fails it where ``CI`` is set (CI has ``../shared``).
* OpenGL: :data:`IN_CI` is what the render tests read to fail, not skip, without a backend.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")

SHARED_MAPS = Path(__file__).resolve().parents[1].parent / "shared" / "maps"

settings.register_profile(
    "ci", derandomize=True, print_blob=True, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", print_blob=True, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if IN_CI else "dev"))


def shared_map(name: str) -> Path:
    """Folder of the real map ``name``; skip without it, fail where ``CI`` is set."""
    folder = SHARED_MAPS / name
    if not folder.is_dir():
        msg = f"{folder} not present (the real maps live in ../shared/maps beside the checkout)"
        if IN_CI:
            pytest.fail(msg + "; CI must have them", pytrace=False)
        pytest.skip(msg)
    return folder
