"""The compiled sweeps never index outside their arrays.

numba does not check bounds by default, so an out-of-range write corrupts memory
silently (an earlier version of the power sweep wrote path-average accumulators one row
past each label).  This test recompiles the kernels with ``NUMBA_BOUNDSCHECK=1`` in a
subprocess (its own cache folder, so the normal cache is untouched) and runs both sweeps,
both direction modes, on every kind of space and on reweighted views (the compiled seeds
and weight lookups with them), including the retry after overflow.
"""

import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from coverage_env.geometry import GridSpace, geodesic_voronoi, coverage_gradient
    rng = np.random.default_rng(0)
    free = np.ones((30, 36), bool)
    free[8:22, 14:17] = False
    spaces = [
        GridSpace.plane(free, 0.1),
        GridSpace.plane(free, 0.1, connectivity=16),
        GridSpace.sphere((40, 80)),
        GridSpace.sphere_patch(shape=(30, 30)),
        GridSpace.torus(3.0, 1.0, (30, 60)),
        GridSpace.from_metric([[1.0, 0.3], [0.3, 2.0]], (0, 0), (1, 1), (24, 24), periodic=(True, False)),
    ]
    for s in spaces[:2] + spaces[4:5]:  # reweighted views (compiled seeds and zeta on planes)
        spaces.append(s.reweighted(rng.uniform(1e-3, 1.0, s.n_vertices), rng.random(s.n_vertices) < 0.2))
    runs = 0
    for s in spaces:
        for k in (1, 3, 6):
            sites = s.coords[rng.choice(s.n_vertices, k, replace=False)]
            sites = sites + rng.uniform(-0.3, 0.3, (k, 2)) * s.spacing
            sites = np.clip(sites, s.lower + 1e-9, s.upper - 1e-9)
            if not s.is_free(sites).all():
                continue
            scale = float(np.mean(s.upper - s.lower)) ** 2
            for offsets in (None, -rng.uniform(0.0, 0.3, k) * scale):
                for mode in ("first_edge", "path_average"):
                    sc = s._scratch
                    if sc:  # force the overflow-and-retry path now and then
                        sc["bcap"] = 1
                        sc["bq"] = np.empty((sc["bq"].shape[0], 1), dtype=np.int32)
                    t = geodesic_voronoi(s, sites, offsets, direction=mode)
                    coverage_gradient(s, t)
                    runs += 1
    print("runs", runs)
    """
)


def test_kernels_stay_in_bounds(tmp_path):
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    runs = int(out.stdout.split()[-1])
    assert runs >= 50, out.stdout
