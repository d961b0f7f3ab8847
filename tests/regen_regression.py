"""Regenerate the pinned final-H values of tests/data/regression.json (tests/test_regression.py).

    python tests/regen_regression.py            # rerun every case, rewrite the pinned values
    python tests/regen_regression.py --measure  # also re-measure the noise spread and the
                                                # planted faults (a few minutes) and record them

The cases, tolerances and the tolerance rationale stay as they are in the file; only the
``value`` fields (and, with ``--measure``, the ``measured`` section) are rewritten.  Changing
the pinned values is a visible, explained commit: run this after an intended behaviour change
of the env or the reference policy, and say in the commit why the numbers moved.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "regression.json"
sys.path.insert(0, str(ROOT))

from baselines.evaluate import run_episode  # noqa: E402

QUANTITIES = ("final_H", "H_over_H0", "explored_fraction")
#: behaviour changes the tolerance must catch (policy keyword arguments / scenario overrides)
PLANTED = {
    "gain 0.5": {"policy_kwargs": {"gain": 0.5}},
    "tau 0.12": {"overrides": {"tau": 0.12}},
}


def run_case(case: dict, **kw) -> dict:
    rec = run_episode(case["scenario"], case["policy"], case["seed"], case["max_cycles"], **kw)
    return {q: rec["metrics"][q] for q in QUANTITIES}


def rel_dev(a: dict, b: dict) -> dict:
    return {q: abs(a[q] - b[q]) / max(abs(b[q]), 1e-12) for q in QUANTITIES}


def measure(cases: list[dict], noise: float, n_noise: int) -> dict:
    out = {"pose_noise_m": noise, "noise_runs": n_noise, "cases": []}
    for c in cases:
        base = run_case(c)
        rep = run_case(c)
        spread = {q: 0.0 for q in QUANTITIES}
        for s in range(n_noise):
            d = rel_dev(run_case(c, pose_noise=noise, noise_seed=s), base)
            spread = {q: max(spread[q], d[q]) for q in QUANTITIES}
        planted = {name: rel_dev(run_case(c, **kw), base) for name, kw in PLANTED.items()}
        entry = {"id": c["id"], "repeat_identical": rep == base, "noise_max_rel": spread,
                 "planted_rel": planted}
        print(json.dumps(entry), flush=True)
        out["cases"].append(entry)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--measure", action="store_true", help="re-measure spread and planted faults")
    ap.add_argument("--noise", type=float, default=1e-6, help="start-pose perturbation (m) for --measure")
    ap.add_argument("--noise-runs", type=int, default=4)
    args = ap.parse_args(argv)
    data = json.loads(DATA.read_text())
    t0 = time.perf_counter()
    for c in data["cases"]:
        vals = run_case(c)
        c["value"] = {q: vals[q] for q in QUANTITIES}
        print(c["id"], c["value"], flush=True)
    if args.measure:
        data["measured"] = measure(data["cases"], args.noise, args.noise_runs)
    DATA.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {DATA} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
