"""Env benchmark: steps per second of ``env.step`` with random actions and with the reference
policy, side by side, with a breakdown.

``python -m coverage_env.bench env [--quick] [--steps N]``

What a learner gets: every rate is on one core (compiled kernels on one thread), so a
vector of ``k`` env processes on ``k`` cores runs about ``k`` times the random-action rate.

The env's own methods are wrapped with timers (nothing is re-implemented here), so the
breakdown is the real code path: physics (``MultiRobotSim.step``), lidar
(``MultiRobotSim.lidar``), belief (``OccupancyBelief.update``), tessellation (the team
geometry: re-weighting, sweep, cell sums), observations, and the policy's own work (the
tessellation it shares with the env is found in the cache, so it is not counted twice).
Robots driven from outside the team (``office_exploration_heterogeneous``'s robot 0) get the
shipped scripted stand-in (:class:`~coverage_env.policies.RoomKeeper`), timed as policy.
The headline case runs three times and prints the median run's breakdown with the range of
the rates (one run with ``--quick``).  Then, side by side, random actions against the
reference policy on the office at the paper's grid and at 0.1 m, the coverage scenarios and
the four packaged real floor plans at 0.2 m (not with ``--quick``), with each reset's time;
then how the rate grows with the team (2 to 32 robots).  No rendering.  It prints; it asserts
nothing.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from . import one_core

__all__ = ["main", "measure"]


class _Timers:
    """Wall time per label of wrapped callables; a callable wrapped ``inside`` a label counts
    only while that label's callable runs.  :meth:`restore` puts the originals back."""

    def __init__(self) -> None:
        self.total = defaultdict(float)
        self._active: set[str] = set()
        self._patched: list[tuple] = []

    def wrap(self, obj, name: str, label: str, inside: str | None = None) -> None:
        fn = getattr(obj, name)
        total, active = self.total, self._active
        self._patched.append((obj, name, fn))

        def timed(*a, **k):
            counts = inside is None or inside in active
            active.add(label)
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                if counts:
                    total[label] += time.perf_counter() - t0
                active.discard(label)

        setattr(obj, name, timed)

    def restore(self) -> None:
        for obj, name, fn in reversed(self._patched):
            setattr(obj, name, fn)
        self._patched.clear()


def measure(scenario: str = "office_exploration", steps: int = 200, seed: int = 0, warmup: int = 20,
            policy: str = "reference", **overrides) -> dict:
    """Run ``steps`` steps (after ``warmup``) and return ms per step, in all and per part.

    ``policy``: ``"reference"`` (the geodesic-Lloyd policy) or ``"random"`` (uniform actions
    from a generator seeded with ``seed``: the env's own cost, what a learner's rollout pays)."""
    import numpy as np

    import coverage_env
    from coverage_env.episode import run_episode
    from coverage_env.policies import GeodesicLloydPolicy, RoomKeeper

    if policy not in ("reference", "random"):
        raise ValueError(f"policy must be 'reference' or 'random', got {policy!r}")
    overrides.setdefault("max_cycles", steps + warmup + 1)
    env = coverage_env.parallel_env(scenario, **overrides)
    if policy == "random":
        rng = np.random.default_rng(seed)

        def ref(o):
            return {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in o}
    else:
        ref = GeodesicLloydPolicy(env)
    # robots driven from outside the team (the heterogeneous scenario's robot 0): the shipped
    # scripted stand-in, timed with the policy
    keepers = [RoomKeeper(env, robot=k) for k in env.scenario.external]
    t_reset = time.perf_counter()
    obs, infos = env.reset(seed=seed)
    t_reset = time.perf_counter() - t_reset
    if policy == "reference":
        ref.reset()
    for kp in keepers:
        kp.reset(obs)

    warm = run_episode(env, ref, obs, infos, keepers=keepers, max_steps=warmup)
    tm = _Timers()
    tm.wrap(env.sim, "step", "physics")
    tm.wrap(env.sim, "lidar", "lidar")
    if env.belief is not None:
        tm.wrap(env.belief, "update", "belief")
    tm.wrap(env.planner, "_compute", "tessellation")
    tm.wrap(env, "_observations", "observations")
    from coverage_env.geometry import voronoi

    for name in ("voronoi_sweep", "power_voronoi_sweep"):  # the sweeps' share of the team's tessellation
        tm.wrap(voronoi, name, "  the sweep", inside="tessellation")
    t0 = time.perf_counter()
    ep = run_episode(env, ref, warm.last_obs, warm.last_infos, keepers=keepers, max_steps=steps)
    n = max(ep.steps, 1)
    t_policy = ep.policy_s
    wall = time.perf_counter() - t0
    tm.restore()
    parts = {k: 1e3 * v / n for k, v in tm.total.items()}
    parts["policy"] = 1e3 * t_policy / n
    parts["other env"] = 1e3 * wall / n - sum(v for k, v in parts.items() if k != "  the sweep")
    out = {"scenario": scenario, "steps": n, "ms_per_step": 1e3 * wall / n, "steps_per_s": n / wall,
           "parts": parts, "grid": env.grid.shape, "robots": env.n, "reset_s": t_reset}
    env.close()
    return out


def _cases(quick: bool) -> list[tuple[str, str, dict]]:
    """(label, scenario, overrides) of the side-by-side table."""
    cases = [("office_exploration (0.05 m, paper's grid)", "office_exploration", {}),
             ("office_exploration (0.1 m)", "office_exploration", {"cell_size": 0.1}),
             ("l_shape_coverage", "l_shape_coverage", {}),
             ("office_coverage", "office_coverage", {}),
             ("procedural_office_exploration", "procedural_office_exploration", {}),
             ("procedural_office_coverage", "procedural_office_coverage", {}),
             ("procedural_obstacles_coverage", "procedural_obstacles_coverage", {})]
    if quick:
        return cases
    # the real floor plans' scenarios carry their settings (0.2 m grid, Levine's free_thresh)
    from coverage_env.maps import REAL_MAPS

    cases += [(f"{name}_exploration (0.2 m)", f"{name}_exploration", {}) for name in REAL_MAPS]
    return cases


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m coverage_env.bench env", description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=200, help="timed steps per case")
    ap.add_argument("--quick", action="store_true", help="fewer steps, office only, teams up to 8")
    args = ap.parse_args(argv)
    one_core()
    steps = 60 if args.quick else args.steps
    order = ("physics", "lidar", "belief", "tessellation", "  the sweep", "observations", "policy", "other env")
    print("env: office_exploration, 4 robots, 284 x 333 grid, env.step + reference policy, no rendering")
    # the headline: the median of a few runs (the host's speed drifts between runs), with their range
    runs = sorted((measure("office_exploration", steps=steps) for _ in range(1 if args.quick else 3)),
                  key=lambda x: x["ms_per_step"])
    r = runs[len(runs) // 2]
    spread = (f", median of {len(runs)} runs: {runs[-1]['steps_per_s']:.0f}-{runs[0]['steps_per_s']:.0f}"
              if len(runs) > 1 else "")
    print(f"  {r['ms_per_step']:.2f} ms/step = {r['steps_per_s']:.0f} steps/s (budget >= 100{spread}; "
          "the paper's loop: 3-4 Hz)")
    for k in order:
        if k in r["parts"]:
            print(f"    {k:<13} {r['parts'][k]:6.2f} ms")
    h = measure("office_exploration_heterogeneous", steps=steps)
    print(f"  office_exploration_heterogeneous (power cells, robot 0 scripted): {h['ms_per_step']:.2f} ms/step "
          f"= {h['steps_per_s']:.0f} steps/s, tessellation {h['parts']['tessellation']:.2f} ms")
    print("\nrandom actions against the reference policy (steps/s on one core; reset in s):")
    print(f"  {'case':<40} {'grid':>9} {'random':>7} {'reference':>9} {'tess. ms':>8} {'reset':>6}")
    for label, name, kw in _cases(args.quick):
        try:
            rr = measure(name, steps=steps, policy="random", **kw)
            rp = measure(name, steps=steps, **kw)
        except Exception as exc:  # a benchmark must not die on a data problem
            print(f"  {label:<40} skipped: {exc}")
            continue
        g = f"{rp['grid'][0]}x{rp['grid'][1]}"
        print(f"  {label:<40} {g:>9} {rr['steps_per_s']:>7.0f} {rp['steps_per_s']:>9.0f} "
              f"{rp['parts']['tessellation']:>8.2f} {rr['reset_s']:>6.2f}")
    print("\nscaling with the team (office, 0.05 m):")
    print(f"  {'robots':>6} {'ms/step':>8} {'steps/s':>8} {'physics':>8} {'lidar':>6} {'belief':>7} {'tess.':>6} {'policy':>7}")
    for n in (2, 4, 8) if args.quick else (2, 4, 8, 16, 32):
        r = measure("office_exploration", steps=steps, n_robots=n)
        p = r["parts"]
        print(f"  {n:>6} {r['ms_per_step']:>8.2f} {r['steps_per_s']:>8.0f} {p['physics']:>8.2f} {p['lidar']:>6.2f} "
              f"{p['belief']:>7.2f} {p['tessellation']:>6.2f} {p['policy']:>7.2f}")


if __name__ == "__main__":
    main()
