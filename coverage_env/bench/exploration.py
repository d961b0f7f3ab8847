"""Exploration benchmark: one team belief update from real lidar scans plus the eq. 10 fields.

``python -m coverage_env.bench exploration [--quick] [--steps N]``

The office map (284 x 333 cells at 0.05 m) with 4 robots (``MultiRobotSim(load_map("office"),
n_robots=4, seed=0)``, 180 rays each, 4 m range) drives under random commands; each control
step's scan is fused into an :class:`~coverage_env.exploration.OccupancyBelief` on the map's
own grid and the fields of eq. 10 are computed, full grid and incrementally (only the cells
the update changed). Only the belief calls are timed, not the physics. Printed, not asserted
(budget: update + fields under 0.5 ms).

Example
-------
>>> from coverage_env.bench.exploration import run
>>> r = run(quick=True)  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import time
from typing import Callable

import numpy as np

__all__ = ["main", "run"]


def run(quick: bool = False, steps: int | None = None, seed: int = 0,
        out: Callable[[str], None] = print) -> dict:
    """Run the benchmark, print a table through ``out``, return the numbers (microseconds).

    Parameters
    ----------
    quick : bool
        Fewer control steps (60 instead of 300).
    steps : int, optional
        Control steps (overrides ``quick``).
    seed : int
        Seed of the commands (the spawn uses ``seed=0`` as the issue specifies).
    out : callable
        Where lines go.

    Returns
    -------
    dict
        ``update``, ``fields_full``, ``fields_incremental``, ``total_full``,
        ``total_incremental``: each ``{"median": us, "p90": us, "max": us}``; ``changed``:
        median cells changed per update; ``explored``: explored fraction at the end;
        ``mark_scan_us``: the same scan through :func:`coverage_env.sim.mark_scan`.
    """
    from ..exploration import OccupancyBelief, explored_fraction
    from ..maps import load_map
    from ..sim import MultiRobotSim, mark_scan

    n_steps = steps if steps is not None else (60 if quick else 300)
    occ = load_map("office")
    sim = MultiRobotSim(occ, n_robots=4, seed=0)
    belief = OccupancyBelief(sim.map)
    rng = np.random.default_rng(seed)

    # warm-up: compile (or load the numba cache) on a throwaway belief
    warm = belief.copy()
    scan = sim.lidar()
    warm.update(scan)
    phi, zeta = warm.fields()
    warm.fields(out=(phi, zeta), incremental=True)
    phi_i, zeta_i = belief.fields()            # persistent arrays for the incremental path

    rows = {k: [] for k in ("update", "fields_full", "fields_incremental")}
    changed = []
    cmd = np.zeros((4, 2))
    t_mark = float("inf")
    for k in range(n_steps):
        if k % 10 == 0:
            cmd = np.column_stack([rng.uniform(-0.1, 0.5, 4), rng.uniform(-1.5, 1.5, 4)])
        sim.step(cmd)
        scan = sim.lidar()
        t0 = time.perf_counter()
        n = belief.update(scan)
        t1 = time.perf_counter()
        belief.fields(out=(phi, zeta))
        t2 = time.perf_counter()
        belief.fields(out=(phi_i, zeta_i), incremental=True)
        t3 = time.perf_counter()
        rows["update"].append(t1 - t0)
        rows["fields_full"].append(t2 - t1)
        rows["fields_incremental"].append(t3 - t2)
        changed.append(n)
        if k % 20 == 0:
            t = time.perf_counter()
            mark_scan(scan, sim.map)
            t_mark = min(t_mark, time.perf_counter() - t)
    if not (np.array_equal(phi, phi_i) and np.array_equal(zeta, zeta_i)):
        out("  WARNING: incremental fields differ from the full pass")

    def stats(v) -> dict:
        a = 1e6 * np.asarray(v)
        return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)),
                "max": float(a.max())}

    res = {name: stats(v) for name, v in rows.items()}
    res["total_full"] = stats(np.add(rows["update"], rows["fields_full"]))
    res["total_incremental"] = stats(np.add(rows["update"], rows["fields_incremental"]))
    res["changed"] = float(np.median(changed))
    truth = sim.map.free
    res["explored"] = explored_fraction(belief.entropy, truth, belief.tau)
    res["mark_scan_us"] = 1e6 * t_mark
    rays = sum(len(a) for a in scan.angles)
    out(f"exploration: office {belief.shape[0]} x {belief.shape[1]} at {belief.resolution} m, "
        f"4 robots x {rays // 4} rays, {n_steps} control steps (us per step)")
    out(f"  {'':<34} {'median':>8} {'p90':>8} {'max':>8}")
    labels = {"update": "belief.update(scan)", "fields_full": "eq. 10 fields, full grid",
              "fields_incremental": "eq. 10 fields, changed cells",
              "total_full": "update + full fields (budget 500)",
              "total_incremental": "update + incremental fields"}
    for key, label in labels.items():
        s = res[key]
        out(f"  {label:<34} {s['median']:8.0f} {s['p90']:8.0f} {s['max']:8.0f}")
    out(f"  cells changed per update (median) {res['changed']:8.0f}; explored after "
        f"{n_steps} steps: {100 * res['explored']:.1f} % of the free cells; frozen "
        f"{int(belief.frozen.sum())}")
    out(f"  mark_scan on the same grid (best)  {res['mark_scan_us']:8.0f}")
    return res


def main(argv: list[str] | None = None) -> dict:
    """Command-line entry point; returns the results of :func:`run`."""
    p = argparse.ArgumentParser(prog="python -m coverage_env.bench exploration",
                                description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="60 control steps instead of 300")
    p.add_argument("--steps", type=int, default=None, help="control steps")
    a, _unknown = p.parse_known_args(argv)
    return run(quick=a.quick, steps=a.steps)


if __name__ == "__main__":
    main()
