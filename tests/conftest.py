"""Suite-wide settings: what CI (``CI`` set, as ``.ci/run`` runs it) requires of the tests.

* Hypothesis: the ``ci`` profile is derandomised (a fixed seed, so a CI run is repeatable)
  and prints the reproduction blob of a failing example; elsewhere the ``dev`` profile
  keeps Hypothesis's random search and prints the blob and seed too.  Choose one with
  ``HYPOTHESIS_PROFILE=ci`` (or ``dev``) to override.
* Real maps: :func:`shared_map` returns the folder of a real floor plan shipped with the
  package (``assets/maps/<name>``); they used to live in ``../shared/maps`` beside the
  checkout, hence the name. A missing folder is a packaging error and fails the test.
* OpenGL: :data:`IN_CI` is what the render tests read to fail, not skip, without a backend.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from coverage_env._assets import assets_dir

IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")

#: The packaged real maps' parent folder (each real map is a subfolder holding one YAML).
SHARED_MAPS = assets_dir() / "maps"

settings.register_profile(
    "ci", derandomize=True, print_blob=True, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", print_blob=True, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if IN_CI else "dev"))


def shared_map(name: str) -> Path:
    """Folder of the packaged real map ``name`` (``willow``, ``intel``, ``levine``, ``stata``).

    It holds one ``map_server`` YAML under the source's file name (e.g.
    ``willow-2010-02-18-0.10.yaml``), so ``load_map(folder)`` and ``folder / "<name>.yaml"``
    both work. Fails the test where the folder is missing.
    """
    folder = SHARED_MAPS / name
    if not folder.is_dir():
        pytest.fail(f"{folder} not present: the real maps ship in assets/maps/<name>",
                    pytrace=False)
    return folder
