"""Exploration core: the team's occupancy belief from lidar and the fields of eq. 10.

Section 5.2 of Bhattacharya, Ghrist & Kumar (2012) explores by covering the *uncertainty*
of a map: robots share one occupancy belief, its per-cell entropy is the density, and the
metric shrinks space that is already known so it is cheap to cross. This package holds that
model, made precise; it is numpy + numba only (it never imports MuJoCo or
:mod:`coverage_env.sim`; scans come in as arrays or as any object with ``origins``, ``angles``,
``ranges`` and ``hit``, such as ``coverage_env.sim.LidarScan``).

The model
---------
**Belief.** For every cell ``q`` of the planning grid, ``p(q)`` = probability that it is
occupied, kept as log-odds ``L = ln(p / (1 - p))``, starting at ``L = 0`` (``p = 0.5``) and
clamped to ``[-5, 5]``. :class:`OccupancyBelief` takes the grid's geometry (resolution,
origin, yaw) from an :class:`~coverage_env.maps.OccupancyMap` or a shape.

**Inverse sensor model** (per ray, grid units, cells are unit squares, a point belongs to
cell ``floor``): a ray that hit something at range ``r`` is free up to ``r - 1/4`` cell: every
cell the segment from the lidar to there crosses gets a *miss*, ``L += ln(0.4/0.6) = -0.405``;
the cell containing the ray's ``hit_points`` entry (a point inside the obstacle it hit:
``LidarScan.inside``, the hit point clamped into the wall box) gets a *hit*,
``L += ln(0.7/0.3) = +0.847``; without one, the cell containing the point ``r + 1/4`` cell
along the ray (the quarter-cell nudges: a wall surface lies on a cell edge, and ``floor``
alone would give the free cell in front of a wall for rays travelling in -x or -y; but a ray
grazing a wall's end or corner leaves the wall within the quarter cell, and the cell past it
is free: 4 % of the wall hits on a 0.2 m grid of the Intel map, 0.3 % on the office's). A ray at the range limit, or one the caller marks ``miss_only`` (the env: a ray that hit
another robot, which is not a wall), is a miss all the way to ``r`` and has no hit. Rays are
clipped to the grid (origins outside it are allowed). The traversal is exact
(:func:`~coverage_env.exploration.raycast.walk_segment`, Amanatides-Woo): the 4-connected
chain of cells whose interior the segment crosses, plus its end cells; the project's only ray
walker (:func:`coverage_env.sim.mark_scan` uses it too).

**One team belief, deterministic.** :meth:`OccupancyBelief.update` takes every robot's scan of
a step and applies them in robot index order. Within one robot's scan each cell is updated
at most once, and a cell that is both crossed and hit counts as hit (as OctoMap does); two
robots seeing a cell in one step give two updates. Same input, same output, bit for bit.

**Entropy.** ``e(q) = -(p ln p + (1 - p) ln(1 - p))`` nats: ``ln 2`` at ``p = 0.5``, exactly 0 at
``p = 0`` and ``1`` (:func:`binary_entropy`; no NaN), symmetric in ``p <-> 1 - p``. The belief
keeps it per cell, updated with the cells that change.

**Freezing.** A cell whose entropy falls below ``tau_prime = 0.05`` (< ``tau``) is frozen: no
later scan changes it (:attr:`OccupancyBelief.frozen`).

**Believed occupied** (the cells that leave the planning graph): ``p > 0.8``, i.e. ``L > ln 4``:
two hits on an unseen cell, never one stray hit. Unknown cells (``p = 0.5``) stay in the graph
(they may be free), as do cells believed free.

**Eq. 10** (:func:`exploration_fields`): density ``phi = eps_phi`` where ``e < tau``, else ``e``;
metric ``zeta * I`` with ``zeta = eps_zeta`` where ``e < tau``, else ``e``. The coverage
functional ``H`` integrates ``phi`` against the floor's own area element (the cell area), not
against the ``zeta`` volume element; ``zeta`` shapes distances only.

**Explored** (for metrics, :func:`explored_fraction`): the fraction of the map's truly free,
reachable cells (ground truth the caller knows, the belief does not) with ``e < tau``.

**Heterogeneous teams** (:func:`power_offsets`): sensor radii ``R_k`` give power offsets
``c_k = eps_zeta * (R_max**2 - R_k**2)``, a squared length in the metric of explored space
(where a metre of floor is ``sqrt(eps_zeta)`` long), so they stay commensurate with the
distances the weighted tessellation measures; ``zeta_scale = 1`` gives the paper's
``-R_k**2``, shifted by ``R_max**2`` so that every offset and ``H`` are non-negative (a
common shift changes no cell and no gradient).

Defaults and why
----------------
=====================  ===========  ===========================================================
parameter              default      why
=====================  ===========  ===========================================================
``p_hit, p_miss``      0.7, 0.4     OctoMap's sensor model (+0.847 / -0.405 nats per update).
``clamp``              (-5, 5)      Not OctoMap's (-2.0, 3.5) (p 0.12 / 0.97): there a free
                                    cell's entropy never drops below 0.37 nats, so nothing is
                                    ever explored (measured by the prototype: 0 % after 300
                                    steps). At -5 the floor is e = 0.040 nats, below ``tau``
                                    and ``tau_prime``; the constructor refuses a clamp that
                                    cannot reach ``e < tau``.
``tau``                0.1 nats     An unseen free cell counts as explored after **10** misses
                                    (e = 0.086; 9 give 0.118). A cell hit 5 times (p = 0.986,
                                    e = 0.075) counts too. Worked in the prototype.
``tau_prime``          0.05 nats    Free cells freeze after **12** misses (e = 0.045; 11 give
                                    0.062), walls after 6 hits (e = 0.040): two scans after
                                    "explored", so one stray ray cannot freeze a cell, and
                                    freezing happens before the free-side clamp binds.
``occupied_threshold`` 0.8          Two hits (p = 0.845), not one (p = 0.7): a single stray
                                    hit does not remove a cell from the graph.
``eps_phi``            1e-3         Explored space keeps a small positive density (the
                                    unexplored cells carry >= 0.1): 1e-3 is 1/700 of an
                                    unseen cell's ln 2.
``eps_zeta``           1e-2         Explored space is sqrt(1e-2) = 0.1 times as long to cross;
                                    the prototype explored the office no faster at 1e-3.
``surface_margin``     0.25 cell    As :func:`coverage_env.sim.mark_scan` always did.
=====================  ===========  ===========================================================

Each robot scan is 180 rays over 2 pi: 14 cm apart at 4 m, wider than a 5 cm cell, so far
cells are seen in stripes; the near field (within ~1.4 m) is seen every scan.

Speed (``python -m coverage_env.bench exploration``): on the office map (284 x 333, 0.05 m),
one update with 4 real scans of 180 rays (4 m range) plus the eq. 10 fields took a median
0.30 ms (p90 0.40 ms) over 300 control steps on the 2-core development machine, 0.24 ms
with the incremental fields. The update keeps the entropy per changed cell
(an exact memo of the entropy by log-odds value avoids most ``exp`` / ``log``), and
:attr:`OccupancyBelief.changed` lets :func:`exploration_fields` rewrite only those cells
(``cells=``) instead of the whole grid.

Examples
--------
>>> import numpy as np
>>> from coverage_env.exploration import OccupancyBelief, exploration_fields
>>> b = OccupancyBelief((40, 20), resolution=0.1)        # a 4 m x 2 m grid
>>> scan = dict(origins=[[0.55, 1.05]], angles=[np.linspace(-0.3, 0.3, 31)],
...             ranges=[np.full(31, 3.0)], hit=[np.zeros(31, bool)])
>>> for _ in range(10):
...     _ = b.update(**scan)
>>> bool(b.explored[5:30, 10].all()), bool(b.frozen.any())   # 10 misses: explored, not frozen
(True, False)
>>> _ = b.update(**scan); _ = b.update(**scan)
>>> bool(b.frozen[5:30, 10].all())                            # 12: frozen
True
>>> phi, zeta = exploration_fields(b.entropy, tau=b.tau)
>>> float(zeta[10, 10]), float(zeta[10, 0]) == float(np.log(2))
(0.01, True)
"""

from .belief import (CLAMP, EPS_PHI, EPS_ZETA, OCCUPIED_THRESHOLD, P_HIT, P_MISS,
                     SURFACE_MARGIN, TAU, TAU_PRIME, OccupancyBelief, binary_entropy,
                     exploration_fields, explored_fraction, logit, observed_fields, power_offsets)
from .raycast import ray_cells, walk_segment

__all__ = [
    "OccupancyBelief", "exploration_fields", "explored_fraction", "observed_fields",
    "binary_entropy", "power_offsets", "logit", "ray_cells", "walk_segment",
    "P_HIT", "P_MISS", "CLAMP", "TAU", "TAU_PRIME", "OCCUPIED_THRESHOLD", "EPS_PHI",
    "EPS_ZETA", "SURFACE_MARGIN",
]
