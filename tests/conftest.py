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


#: The long tests (over ~10 s on a 2-core machine): marked ``slow`` here, in one list, so
#: ``python -m pytest -m "not slow"`` is the quick subset the README times.  The default run
#: (and CI) runs them all.
SLOW = (
    "tests/test_geometry_bounds.py::test_kernels_stay_in_bounds",
    "tests/test_geometry_reweighted.py::test_weighted_sweeps_stay_in_bounds",
    "tests/test_geometry_reweighted.py::test_view_matches_from_metric",
    "tests/test_geometry_voronoi.py::test_power_cells_match_an_independent_reference",
    "tests/test_geometry_voronoi.py::test_early_stop_is_exact_up_to_its_reach",
    "tests/test_geometry_coverage.py::test_gradient_matches_finite_difference_of_H",
    "tests/test_geometry_coverage.py::test_H_includes_power_offsets_and_density",
    "tests/test_geometry_coverage.py::test_H_of_one_robot_in_the_unit_square",
    "tests/test_geometry_lloyd.py::test_known_trap_first_edge_bias_squashes_the_tetrahedron",
    "tests/test_exploration.py::test_walker_against_brute_force",
    "tests/test_figures.py::",
    "tests/test_env.py::test_determinism_300_steps_bit_identical",
    "tests/test_policies.py::test_office_exploration_converges_within_the_episode",
    "tests/test_policies.py::test_external_robot_gets_no_action_and_the_room_keeper_stays_in_its_room",
    "tests/test_evaluate.py::test_serial_workers_and_ray_agree",
    "tests/test_evaluate_faults.py::test_workers_exit_when_the_sweep_is_killed",
    "tests/test_baselines.py::test_interface_and_observations_only",
) + tuple(f"tests/test_env.py::test_pettingzoo_{t}[{s}" for t in ("parallel_and_aec_api", "max_cycles_and_state")
          for s in ("procedural_", "willow", "intel", "levine", "stata", "office_exploration_heterogeneous"))


def pytest_collection_modifyitems(config, items):
    slow = pytest.mark.slow
    for item in items:
        if item.nodeid.startswith(SLOW):
            item.add_marker(slow)
