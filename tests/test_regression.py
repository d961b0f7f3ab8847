"""Regression: final H, H / H0 and explored fraction of short, fixed-seed episodes are pinned.

The values, their tolerance, why that tolerance, and the command that regenerates them
(``python tests/regen_regression.py``) live in ``tests/data/regression.json``.  A change of the
env or the reference policy that moves them fails here; an intended one is followed by a
regeneration in its own, explained commit.  About 25 s on 2 cores.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from regen_regression import DATA, PLANTED, QUANTITIES, run_case  # noqa: E402

SPEC = json.loads(DATA.read_text())
RTOL = SPEC["tolerance"]["rtol"]


def _within(got: dict, want: dict) -> dict:
    """Quantities outside the tolerance: {name: (got, pinned, relative deviation)}."""
    bad = {}
    for q in QUANTITIES:
        dev = abs(got[q] - want[q]) / max(abs(want[q]), 1e-12)
        if dev > RTOL[q]:
            bad[q] = (got[q], want[q], dev)
    return bad


def test_data_file_is_complete():
    assert "regen_regression.py" in SPEC["regenerate"] and SPEC["rationale"]
    scen = {c["scenario"] for c in SPEC["cases"] if c["policy"] == "geodesic_lloyd"}
    assert scen == {"l_shape_coverage", "office_coverage", "office_exploration",
                    "office_exploration_heterogeneous"}
    assert any(c["policy"] == "euclidean_lloyd" and c["scenario"] == "l_shape_coverage" for c in SPEC["cases"])
    assert all(c["value"] is not None and c["max_cycles"] <= 200 for c in SPEC["cases"])


@pytest.mark.parametrize("case", SPEC["cases"], ids=[c["id"] for c in SPEC["cases"]])
def test_pinned_final_H(case):
    got = run_case(case)
    bad = _within(got, case["value"])
    assert not bad, (f"{case['id']} moved beyond the tolerance {RTOL}: {bad}. If the change is "
                     f"intended, regenerate: {SPEC['regenerate']}")


@pytest.mark.parametrize("fault", ["gain 0.5"])
def test_tolerance_catches_a_planted_behaviour_change(fault):
    """The reference policy at half its gain (a behaviour change) fails the pinned values of
    the cheapest case: the tolerance is not so loose that it would pass."""
    case = next(c for c in SPEC["cases"] if c["id"] == "l_shape_coverage/geodesic_lloyd/seed0")
    got = run_case(case, **PLANTED[fault])
    assert _within(got, case["value"]), f"{fault} passed the tolerance {RTOL}"
