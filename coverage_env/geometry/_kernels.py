"""Compiled kernels of the geometry layer (numba).

Two sweeps over a fixed-degree neighbour table with a circular bucket queue (Dial's
algorithm): :func:`voronoi_sweep`, the multi-source Dijkstra for equal offsets (one label
per vertex), and :func:`power_voronoi_sweep`, its multi-label form for exact power cells;
and :func:`cell_sums`, the per-cell integrals of the coverage functional; and the per-call
helpers of planes and their views, which would otherwise be a few dozen small numpy calls
(:func:`plane_seeds`, :func:`cells_of`, :func:`zeta_points`, :func:`first_duplicate`, and
the view's :func:`fill_weights`); ``cells_of`` and ``zeta_points`` serve every chart (the
caller wraps the points first), ``plane_seeds`` planes and their views.  The two sweeps
repeat the shape of their bucket loop and relaxation on purpose: each is specialised to its
own per-vertex layout, and a shared helper taking arrays in the hot loop costs numba its
reference counting there.

Why the pieces are as they are
------------------------------
* **Implicit grid.**  Vertices live in a padded flat array (two ghost cells each side);
  neighbours are ``v + offset[j]`` (through ``remap`` only where an axis wraps: the
  wrapped cell for periodic ghosts); ``emask[v]`` holds one bit per existing edge (no
  corner cutting, no edge into an obstacle), and edge costs come from a deduplicated table
  ``ctab[crow[v], j]`` (one per grid row for the sphere and torus; where every vertex's
  costs agree, as on the plane, a single row and no ``crow``: one load less per vertex,
  4 % of an office sweep, measured).
  On 8 neighbours without extra edges the equal-offset sweep relaxes the axial slots in a
  loop of their own and then the diagonal ones (the general loop serves the rest): the
  same edges in the same order, bit for bit, and each group's branches get their own
  prediction history (reweighted office views 3-14 % faster, measured; the loop written
  out per slot measured the same, a helper per slot 7-20x slower -- numba's call or
  inlining -- and costs formed for all slots at the pop, a branch-free settled mask, a
  branch-free push, flat tables, merged or aligned records and software prefetch of the
  next entries measured slower or within the noise).
  What a relaxation touches per vertex is a few bytes, which is what makes the sweep fast:
  the big per-vertex tables of a general graph miss the cache once per vertex.  Hot indices
  are cast to unsigned integers: numba then emits no negative-index wraparound test per
  access (13-18 % of a sweep, measured).
* **Bucket queue.**  With a bucket width ``W`` no larger than the smallest edge cost, a
  label popped from bucket ``b`` cannot be improved by any label of bucket ``b`` (every
  edge adds at least ``W``), so buckets may be emptied in any order and distances are
  exact.  ``B = floor(max_edge / W) + 2`` circular buckets suffice because a relaxation
  moves a label at most ``max_edge`` ahead.  Each bucket is a plain array of entries read
  front to back (no linked list: no dependent loads); buckets grow on demand (the kernel
  reports overflow and the caller retries with more room).
* **Exact power cells.**  Robot ``k`` owns vertex ``q`` if it minimises
  ``d_k(q)^2 + c_k`` (ties: lowest ``k``).  A single label per vertex keyed on that power
  is wrong (a cell can swallow its neighbours' sites); so labels are per (vertex, robot)
  and keyed on the distance ``d``: one slot per (vertex, robot) holds that robot's shortest
  label there (``kd[k, v]``: its distance, negative once popped; ``kc``: its first-edge
  code; ``ka``: its accumulators), and a bucket entry is the slot's number ``v << s | k``.
  An entry left behind by a shorter label of the same slot finds the slot popped and is
  skipped.  The slots are robot-major (``kd[k]`` is one robot's row over the grid): a
  cell's labels lie side by side, as the equal-offset sweep's do.  (A pool of label
  records, allocated and recycled per push, cost 1.8x the equal-offset sweep for about one
  label per vertex on the office map; vertex-major slots 1.6x; robot-major slots 1.5x.
  Office power cells with the gradient, old and new alternating: 4.43-4.61 -> 3.65-3.83
  ms, first edges 4.1-4.2 -> 3.2.  Within a bucket the pool expanded a label where its
  last entry came up, the slots where its first does, so ties within the sweep's tolerance
  may go the other way: bit for bit the same on 91 of 96 random cases -- planes, 16
  neighbours, views, sphere -- the others on a small torus, with distances within 1e-15
  and first edges at exact ties between the two ways round; the office scenarios' episodes
  are unchanged.)  A label ``(v, k, d)`` is *dominated* by a label ``(v, j, d_j)`` with
  ``d_j <= d`` and ``d_j^2 + c_j <= d^2 + c_k`` (ties to the lower index): extending both
  by any path of length ``L >= 0`` keeps the order, so ``k`` can own nothing through
  ``v``.  Only dominated labels are dropped; everything else is propagated.  Without
  offsets this reduces to plain multi-source Dijkstra.
* **Directions.**  Each label carries the direction ``z`` in which its path leaves the
  robot (metric-unit first-edge vectors at the robot).  With ``average=True``, the
  direction is the path-count-weighted mean over *all* shortest paths: counts and summed
  directions are accumulated along tight edges (``|d_u + w_uv - d_v| <= tol d_v``) into the
  vertex's tentative label (equal offsets) or into that robot's slot at the vertex (power
  cells); all tight predecessors are settled in earlier buckets, so the sum is complete
  when the label pops.  Counts are kept as mantissa and power-of-two exponent, so they
  neither overflow nor underflow on large grids.
* **Records left clean** (power cells).  The per-vertex records (``vs``, ``kd``: 64 bytes a
  vertex with 4 robots) are put back to their initial state by the output pass, which reads
  them anyway, for the vertices a label reached; the next sweep fills them only when they
  are dirty (the first sweep, an overflow, more robots than were reset).  Filling them
  first was a separate pass over 6 MB on the office map (office power cells 4.45 -> 4.31
  ms with the gradient, with the label pool of the time).  The equal-offset sweep's ``vd``
  (8 bytes a vertex) is still filled first: resetting it in its output pass measured 2-3 %
  slower.
* **Early stop** (equal offsets).  Buckets come up in order of distance, so the sweep may
  end once the next bucket starts beyond a ``cutoff``: every vertex nearer than that
  bucket's start is settled exactly, the rest stay unsettled.  Flagged ``stop`` vertices
  lower the cutoff to their distance plus a slack when they settle (a goal-directed
  search: "until the nearest goal, and a band beyond it").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["cells_of", "check_values", "fill_weights", "first_duplicate", "plane_seeds", "power_voronoi_sweep",
           "voronoi_sweep", "zeta_points"]

_TWO64 = 18446744073709551616.0  # 2**64


# per-vertex record of the power sweep, 32 bytes (what a relaxation reads of its target):
# settled owner's distance, pending label's distance, owner, pending robot.  Path-average
# accumulators: count, summed direction (x, y), count exponent -- per vertex in the
# equal-offset sweep's ``av``, per (vertex, robot) slot in the power sweep's ``ka`` (the
# same layout).  A first-edge code indexes ``dirs``: ``s * (K + 1) + j`` for slot j out of
# seed s, then ``S * (K + 1) + s`` for seed s itself (a root label).
_OD, _SD, _OW, _SK = 0, 1, 2, 3
_AC, _AX, _AY, _AE = 0, 1, 2, 3


@njit(cache=True, nogil=True, inline="always")
def _accumulate(rec, w, base, cc, ce, csx, csy):
    """Add a shortest path's count and direction to the pending label of ``w``, whose
    accumulators are ``rec[w, base:base + 4]`` = (count, x, y, count exponent)."""
    se = rec[w, base + 3]
    if ce == se:
        rec[w, base] += cc
        rec[w, base + 1] += csx
        rec[w, base + 2] += csy
    elif ce > se:
        f = math.ldexp(1.0, np.int64(se - ce))
        rec[w, base] = rec[w, base] * f + cc
        rec[w, base + 1] = rec[w, base + 1] * f + csx
        rec[w, base + 2] = rec[w, base + 2] * f + csy
        rec[w, base + 3] = ce
    else:
        f = math.ldexp(1.0, np.int64(ce - se))
        rec[w, base] += cc * f
        rec[w, base + 1] += csx * f
        rec[w, base + 2] += csy * f


@njit(cache=True, nogil=True, inline="always")
def _write_unit(site_metric, k, sx, sy, c, i, direction, coherence):
    """Output ``i``: the averaged direction ``(sx, sy) / c`` (a path count ``c`` and summed
    directions) scaled to unit length in robot ``k``'s metric, and that length as its
    coherence (left at zero when it vanishes).  The unit vector is ``s / |s|``, whatever
    ``c``: one square root and two divisions a vertex, not four (the final pass is 5-8 %
    of a path-averaged sweep, measured)."""
    q = (site_metric[k, 0, 0] * sx * sx + 2.0 * site_metric[k, 0, 1] * sx * sy
         + site_metric[k, 1, 1] * sy * sy)
    if q > 0.0:
        r = math.sqrt(q)
        coherence[i] = r / c
        inv = 1.0 / r
        direction[i, 0] = sx * inv
        direction[i, 1] = sy * inv


@njit(cache=True, nogil=True, inline="always")
def _reset_records(vs, kd, v, n_rob):
    """The power sweep's records of vertex ``v`` in their initial state: no owner, no
    pending label, no label of robots ``0 .. n_rob - 1``."""
    vs[v, _OD] = np.inf
    vs[v, _SD] = np.inf
    vs[v, _SK] = -1.0
    vs[v, _OW] = -1.0
    for r in range(n_rob):
        kd[r, v] = np.inf


@njit(cache=True, nogil=True, error_model="numpy")
def power_voronoi_sweep(
    remap,  # (Np,) int32 padded index -> padded index of the vertex there, -1 = none, where an
    # axis wraps (periodic ghosts); None on other spaces (numba prunes the lookup: v + poff[j])
    emask,  # (Np,) int8/16/32 bit j: edge slot j exists (bit K: the extra edge)
    poff,  # (K,) int64 padded-index offset of each slot
    crow,  # (Np,) int32 row of ctab for each vertex; None where ctab has one row (pruned)
    ctab,  # (R, K) float64 edge costs
    xdst,  # (Np,) int32 extra-edge target (padded index), read where bit K is set
    xcost,  # (Np,) float64 extra-edge cost
    zw,  # (Np,) float64 per-cell weight zeta, inf where blocked or no vertex (ghosts wrap);
    # None on a plain space: numba prunes the ``zw is not None`` branches at compile time, so
    # plain spaces get a specialisation without the weighted relaxation in its loop
    zoff,  # (K, 4) int64 padded offsets of the cells averaged at each slot's edge midpoint:
    # (0, slot, 0, slot) axial, (0, slot, corner, corner) diagonal, (c1, c2, c1, c2) knight
    seed_v,  # (S,) int64 padded index of each seed label
    seed_k,  # (S,) int64 robot of each seed label
    seed_d,  # (S,) float64 initial distance
    dirs,  # (S * (K + 1) + S, 2) float64 first-edge directions, then seed directions
    offsets,  # (n,) float64 power offsets c_k
    width,  # float64 bucket width (<= min edge cost)
    nbuckets,  # int64, a power of two
    pidx,  # (N,) int64 padded index of each vertex (output order)
    vs,  # scratch (Np, 4) float64 per-vertex records
    pdir,  # scratch (Np, 2) float64
    bq,  # scratch (nbuckets, bucket capacity) int32 label slots (v << shift | k) in each bucket
    bn,  # scratch (nbuckets,) int64 bucket lengths
    kd,  # scratch (M, Np) float64, M a power of two >= n: robot k's label at each vertex
    # (robot-major: a cell's labels lie side by side): inf none, its distance d >= 0
    # (queued), -d - 1 (popped)
    kc,  # scratch (M, Np) int32 that label's first-edge code
    ka,  # scratch (M * Np, 4) float64 that label's path count, direction x, y, count
    # exponent (row k * Np + v, the layout ``_accumulate`` adds to); None for first edges
    # (numba prunes the averaging)
    clean,  # in/out (1,) int64: how many rows of ``kd`` (and ``vs``, where > 0) are in their
    # initial state at every vertex; the sweep leaves them so when it completes
    site_metric,  # (n, 2, 2) float64 metric at each robot
    owner,  # out (N,) int32
    dist,  # out (N,) float64
    direction,  # out (N, 2) float64 unit in the owner's metric (zero where undefined)
    coherence,  # out (N,) float64 length of the averaged metric-unit vector
):
    """Run the sweep; return the number of labels that propagated, or -1 if a bucket
    overflowed (the caller grows the buckets and retries)."""
    n_k = poff.shape[0]
    n_slots = n_k + 1  # first-edge codes always reserve the extra slot
    n_loop = n_k + 1 if xdst.shape[0] > 1 else n_k
    bcap = bq.shape[1]
    n_seed = seed_v.shape[0]
    root0 = n_seed * n_slots
    tol = 1e-10
    inv_w = 1.0 / width
    mask = nbuckets - 1
    n_rob = offsets.shape[0]
    n_pad = np.uint64(kd.shape[1])
    kmask = np.int64(kd.shape[0] - 1)
    shift = np.int64(0)
    while (np.int64(1) << shift) < kd.shape[0]:
        shift += 1
    was_clean = clean[0]
    clean[0] = 0  # an early return (overflow) leaves the records dirty
    if was_clean < n_rob:
        for i in range(pidx.shape[0]):
            _reset_records(vs, kd, pidx[i], n_rob)
        was_clean = n_rob
    bn[:] = 0
    live = 0
    cur = np.int64(1) << 62

    # ---- seeds (not hot): the same push rule as the relaxation below
    for s in range(seed_v.shape[0]):
        w = seed_v[s]
        ks = seed_k[s]
        kf = np.float64(ks)
        nd = seed_d[s]
        npw = nd * nd + offsets[ks]
        if nd >= kd[ks, w]:
            continue  # robot already seeded here no farther
        sk = vs[w, _SK]
        replace = True
        if sk >= 0:
            sd = vs[w, _SD]
            sp = sd * sd + offsets[np.uint64(sk)]
            if sd <= nd and (sp < npw or (sp == npw and sk <= kf)):
                continue
            replace = nd <= sd and (npw < sp or (npw == sp and kf < sk))
        kd[ks, w] = nd
        kc[ks, w] = root0 + s
        if ka is not None:
            row = ks * np.int64(n_pad) + w
            ka[row, _AC] = 1.0
            ka[row, _AX] = dirs[root0 + s, 0]
            ka[row, _AY] = dirs[root0 + s, 1]
            ka[row, _AE] = 0.0
        b = np.int64(nd * inv_w)
        if b < cur:
            cur = b
        pos = b & mask
        if bn[pos] == bcap:
            return -1
        bq[pos, bn[pos]] = (w << shift) | ks
        bn[pos] += 1
        live += 1
        if replace:
            vs[w, _SK] = kf
            vs[w, _SD] = nd

    pops = 0
    while live > 0:
        pos = np.uint64(cur & mask)
        cnt = bn[pos]
        cur += 1
        if cnt == 0:
            continue
        bn[pos] = 0  # relaxations land in later buckets: this one is not appended to
        live -= cnt
        for t in range(cnt):
            slot = np.int64(bq[pos, t])
            vi = slot >> shift
            v = np.uint64(vi)  # unsigned indices: numba emits no negative-index wraparound
            k = np.uint64(slot & kmask)
            kb = k * n_pad  # robot k's first row in ``ka``
            d = kd[k, v]
            if d < 0.0:
                continue  # popped already (an entry left behind by a shorter label)
            kd[k, v] = -d - 1.0
            kf = np.float64(k)
            code = np.int64(kc[k, v])
            root = code - root0
            ck = offsets[k]
            p = d * d + ck
            # a label the vertex's pending label dominates propagates nothing: the pending
            # one (queued, or already propagated) covers everything it could reach
            sk = vs[v, _SK]
            if sk == kf:
                pass
            elif sk >= 0:
                sd = vs[v, _SD]
                sp = sd * sd + offsets[np.uint64(sk)]
                if sd <= d and (sp < p or (sp == p and sk < kf)):
                    continue
            pops += 1
            if ka is not None:  # every tight path of this robot has been added to its label
                c = ka[kb + v, _AC]
                e = ka[kb + v, _AE]
                sx = ka[kb + v, _AX]
                sy = ka[kb + v, _AY]
            else:
                c = 1.0
                e = 0.0
                sx = dirs[code, 0]
                sy = dirs[code, 1]

            o = vs[v, _OW]
            if o >= 0:
                od = vs[v, _OD]
                op = od * od + offsets[np.uint64(o)]
                if not (p < op or (p == op and kf < o)):
                    if od <= d:
                        continue  # dominated by the owner: propagates nothing
                    o = -2.0  # keeps its owner but must propagate
            if o != -2.0:
                vs[v, _OW] = kf
                vs[v, _OD] = d
                pdir[v, 0] = sx / c
                pdir[v, 1] = sy / c
            if ka is not None and c >= _TWO64:
                c *= 1.0 / _TWO64
                sx *= 1.0 / _TWO64
                sy *= 1.0 / _TWO64
                e += 64.0
            m = np.int64(emask[v])
            row = np.uint64(0) if crow is None else np.uint64(crow[v])
            zv = 0.0
            if zw is not None:
                zv = zw[v]
            for j in range(n_loop):
                if not (m >> j) & 1:
                    continue
                if j < n_k:
                    w = vi + poff[j]
                    if remap is not None:
                        w = np.int64(remap[w])
                    w = np.uint64(w)
                    if vs[w, _OW] == kf:
                        # owned by this robot: its owner label popped at a distance below
                        # this bucket's end, so below d + W <= nd -- the owner test further
                        # down would drop it; skipping the cost first is 7 % of a sweep
                        continue
                    if zw is not None:
                        # base * sqrt(zeta at the edge midpoint), written out here (a
                        # helper taking arrays costs numba reference counting per edge):
                        # the mean of both ends (axial), of the four cells round the
                        # corner (diagonal), of the two cells crossed (knight move)
                        zt = zw[w]
                        if j < 4:
                            zs = 2.0 * (zv + zt)
                        elif j < 8:
                            zs = zv + zt + zw[np.uint64(vi + zoff[j, 2])] + zw[np.uint64(vi + zoff[j, 3])]
                        else:
                            zs = 2.0 * (zw[np.uint64(vi + zoff[j, 0])] + zw[np.uint64(vi + zoff[j, 1])]) + 0.0 * zt
                        if not zs < np.inf:
                            continue  # into or across a blocked cell (0 * inf is NaN)
                        nd = d + ctab[row, j] * math.sqrt(0.25 * zs)
                    else:
                        nd = d + ctab[row, j]
                else:
                    w = np.uint64(xdst[v])
                    if zw is not None:
                        zs = zw[v] + zw[w]
                        if not zs < np.inf:
                            continue
                        nd = d + xcost[v] * math.sqrt(0.5 * zs)
                    else:
                        nd = d + xcost[v]
                ow = vs[w, _OW]
                if ow >= 0:
                    wd = vs[w, _OD]
                    if wd <= nd:
                        if ow == kf:
                            continue
                        op = wd * wd + offsets[np.uint64(ow)]
                        npw = nd * nd + ck
                        if op < npw or (op == npw and ow <= kf):
                            continue
                # one label per (vertex, robot): a robot's label no shorter than its own
                # label at w (queued, or popped: then negative) propagates nothing new
                # (without this, a robot that is neither w's owner nor its pending label
                # would push one label per path: billions where offsets are large against d)
                kw = kd[k, w]
                if nd >= kw - tol * nd:
                    # a tie: one more shortest path to this robot's queued label at w
                    # (every tight predecessor lies in an earlier bucket)
                    if ka is not None and abs(nd - kw) <= tol * nd:
                        if root >= 0:
                            _accumulate(ka, kb + w, 0, 1.0, 0.0, dirs[root * n_slots + j, 0],
                                        dirs[root * n_slots + j, 1])
                        else:
                            _accumulate(ka, kb + w, 0, c, e, sx, sy)
                    continue
                replace = True
                sk = vs[w, _SK]
                if sk == kf:
                    pass
                elif sk >= 0:
                    sd = vs[w, _SD]
                    sp = sd * sd + offsets[np.uint64(sk)]
                    npw = nd * nd + ck
                    if sd <= nd and (sp < npw or (sp == npw and sk <= kf)):
                        continue
                    replace = nd <= sd and (npw < sp or (npw == sp and kf < sk))
                kd[k, w] = nd
                if root >= 0:  # the first edge out of a seed
                    ccode = root * n_slots + j
                    kc[k, w] = ccode
                    if ka is not None:
                        ka[kb + w, _AC] = 1.0
                        ka[kb + w, _AX] = dirs[ccode, 0]
                        ka[kb + w, _AY] = dirs[ccode, 1]
                        ka[kb + w, _AE] = 0.0
                else:
                    kc[k, w] = code
                    if ka is not None:
                        ka[kb + w, _AC] = c
                        ka[kb + w, _AX] = sx
                        ka[kb + w, _AY] = sy
                        ka[kb + w, _AE] = e
                bpos = np.uint64(np.int64(nd * inv_w) & mask)
                if bn[bpos] == bcap:
                    return -1
                bq[bpos, bn[bpos]] = (np.int64(w) << shift) | np.int64(k)
                bn[bpos] += 1
                live += 1
                if replace:
                    vs[w, _SK] = kf
                    vs[w, _SD] = nd
    for i in range(pidx.shape[0]):  # the output, and every record back to its initial state
        v = pidx[i]
        o = vs[v, _OW]
        owner[i] = np.int32(o)
        direction[i, 0] = 0.0
        direction[i, 1] = 0.0
        coherence[i] = 0.0
        if o >= 0:
            dist[i] = vs[v, _OD]
            zx = pdir[v, 0]
            zy = pdir[v, 1]
            _write_unit(site_metric, np.int64(o), zx, zy, 1.0, i, direction, coherence)
        else:
            dist[i] = np.inf
        if vs[v, _SK] >= 0.0:  # a vertex no label reached is still in its initial state
            _reset_records(vs, kd, v, n_rob)
    clean[0] = was_clean
    return pops


# Equal offsets: the plain geodesic Voronoi, with the few bytes per vertex of a textbook
# Dial's algorithm.  ``vd`` holds inf (new), the tentative distance d >= 0 (queued) or
# -d - 1 (settled), so one comparison prunes longer and settled targets alike; ``vk`` the
# robot and ``vf`` the first-edge code of the tentative (then final) label; ``av`` the
# path-average accumulators (count, direction x, y, count exponent), ``None`` for first
# edges.  A bucket is a plain array of vertex indices (``bq[b, :bn[b]]``): a vertex
# is queued each time its distance improves and settled by its first entry to come up
# (later ones see it settled), so an entry needs no fields of its own and a bucket is read
# front to back.  A lower robot index that ties a queued vertex takes it over in place.


@njit(cache=True, nogil=True, error_model="numpy")
def voronoi_sweep(
    remap,  # (Np,) int32 padded index -> padded index of the vertex there, -1 = none, where an
    # axis wraps (periodic ghosts); None on other spaces (numba prunes the lookup: v + poff[j])
    emask,  # (Np,) int8/16/32 bit j: edge slot j exists (bit K: the extra edge)
    poff,  # (K,) int64 padded-index offset of each slot
    crow,  # (Np,) int32 row of ctab for each vertex; None where ctab has one row (pruned)
    ctab,  # (R, K) float64 edge costs
    xdst,  # (Np,) int32 extra-edge target (padded index), read where bit K is set
    xcost,  # (Np,) float64 extra-edge cost
    zw,  # (Np,) float64 per-cell weight zeta, inf where blocked or no vertex (ghosts wrap);
    # None on a plain space: numba prunes the ``zw is not None`` branches at compile time, so
    # plain spaces get a specialisation without the weighted relaxation in its loop
    zoff,  # (K, 4) int64 padded offsets of the cells averaged at each slot's edge midpoint:
    # (0, slot, 0, slot) axial, (0, slot, corner, corner) diagonal, (c1, c2, c1, c2) knight
    seed_v,  # (S,) int64 padded index of each seed
    seed_k,  # (S,) int64 robot of each seed
    seed_d,  # (S,) float64 initial distance
    dirs,  # (S * (K + 1) + S, 2) float64 first-edge directions, then seed directions
    width,  # float64 bucket width (<= min edge cost)
    nbuckets,  # int64, a power of two
    cutoff,  # float64: stop once every label left is farther (inf: run to the end)
    stop,  # (Np,) bool per padded vertex, or None (pruned): settling one lowers the cutoff to
    # its distance + stop_slack (the sweep ends a band beyond the nearest flagged vertex)
    stop_slack,  # float64
    reach,  # out (1,) float64: every vertex nearer than this is settled (inf: all reachable)
    pidx,  # (N,) int64 padded index of each vertex (output order)
    vd,  # scratch (Np,) float64
    vk,  # scratch (Np,) int32
    vf,  # scratch (Np,) int32
    av,  # scratch (Np, 4) float64 path averages; None for first edges (numba prunes the averaging)
    bq,  # scratch (nbuckets, capacity) int32 bucket entries
    bn,  # scratch (nbuckets,) int64 bucket lengths
    site_metric,  # (n, 2, 2) float64 metric at each robot
    owner,  # out (N,) int32
    dist,  # out (N,) float64
    direction,  # out (N, 2) float64 unit in the owner's metric (zero where undefined)
    coherence,  # out (N,) float64 length of the averaged metric-unit vector
):
    """Multi-source Dijkstra for equal power offsets; returns the vertices settled, or -1
    if a bucket overflowed (the caller grows the buckets and retries)."""
    n_k = poff.shape[0]
    n_slots = n_k + 1
    n_loop = n_k + 1 if xdst.shape[0] > 1 else n_k
    root0 = seed_v.shape[0] * n_slots
    capacity = bq.shape[1]
    tol = 1e-10
    inv_w = 1.0 / width
    mask = nbuckets - 1
    vd[:] = np.inf
    bn[:] = 0
    cur = np.int64(1) << 62
    live = 0
    for s in range(seed_v.shape[0]):
        v = seed_v[s]
        nd = seed_d[s]
        k = seed_k[s]
        sd = vd[v]
        if nd > sd + tol * nd or (nd >= sd - tol * nd and not k < vk[v]):
            continue
        b = np.int64(nd * inv_w)
        pos = b & mask
        if bn[pos] == capacity:
            return -1
        bq[pos, bn[pos]] = v
        bn[pos] += 1
        live += 1
        if b < cur:
            cur = b
        vd[v] = nd
        vk[v] = k
        vf[v] = root0 + s
        if av is not None:
            av[v, _AC] = 1.0
            av[v, _AX] = dirs[root0 + s, 0]
            av[v, _AY] = dirs[root0 + s, 1]
            av[v, _AE] = 0.0

    settled = 0
    reach[0] = np.inf
    while live > 0:
        if cur * width > cutoff:  # every label left is farther: stop (they stay unsettled)
            reach[0] = cur * width
            break
        pos = np.uint64(cur & mask)
        cnt = bn[pos]
        cur += 1
        if cnt == 0:
            continue
        bn[pos] = 0  # relaxations land in later buckets: this one is not appended to
        live -= cnt
        for t in range(cnt):
            vi = np.int64(bq[pos, t])
            v = np.uint64(vi)  # unsigned indices: numba emits no negative-index wraparound
            d = vd[v]
            if d < 0.0:
                continue  # settled by an earlier entry
            k = np.int64(vk[v])
            code = np.int64(vf[v])
            settled += 1
            vd[v] = -d - 1.0
            if stop is not None:
                if stop[v] and d + stop_slack < cutoff:
                    cutoff = d + stop_slack
            root = code - root0
            c = 1.0
            e = 0.0
            sx = 0.0
            sy = 0.0
            if av is not None:
                c = av[v, _AC]
                sx = av[v, _AX]
                sy = av[v, _AY]
                e = av[v, _AE]
                if c >= _TWO64:
                    c *= 1.0 / _TWO64
                    sx *= 1.0 / _TWO64
                    sy *= 1.0 / _TWO64
                    e += 64.0
            m = np.int64(emask[v])
            row = np.uint64(0) if crow is None else np.uint64(crow[v])
            zv = 0.0
            if zw is not None:
                zv = zw[v]
            if n_loop == 8:
                # 8 neighbours, no extra edge: the relaxation below, written out for the
                # axial slots and then for the diagonal ones (the same edges in the same
                # order, so the same results; each group's branches get their own
                # prediction history and lose the slot-kind tests: 7-15 % of a reweighted
                # view's sweep, measured).  Edit the three copies together
                for j in range(4):  # axial: the mean weight of both ends
                    if not (m >> j) & 1:
                        continue
                    w = vi + poff[j]
                    if remap is not None:
                        w = np.int64(remap[w])
                    w = np.uint64(w)
                    sd = vd[w]
                    if sd < 0.0:
                        continue  # settled (most neighbours behind the front)
                    if zw is not None:
                        zs = 2.0 * (zv + zw[w])
                        if not zs < np.inf:
                            continue  # into or across a blocked cell
                        nd = d + ctab[row, j] * math.sqrt(0.25 * zs)
                    else:
                        nd = d + ctab[row, j]
                    slack = tol * nd
                    if nd > sd + slack:
                        continue  # longer, or settled
                    if root >= 0:  # the first edge out of a seed
                        ccode = root * n_slots + j
                    else:
                        ccode = code
                    if nd >= sd - slack:  # a tie with w's tentative label
                        if k == vk[w]:
                            if av is not None:
                                if root >= 0:
                                    _accumulate(av, w, _AC, 1.0, 0.0, dirs[ccode, 0], dirs[ccode, 1])
                                else:
                                    _accumulate(av, w, _AC, c, e, sx, sy)
                            continue
                        if not k < vk[w]:
                            continue  # lowest index wins ties
                        vk[w] = k  # the lower index takes it over, queued as it is
                        vf[w] = ccode
                    else:
                        bp = np.uint64(np.int64(nd * inv_w) & mask)
                        nb = bn[bp]
                        if nb == capacity:
                            return -1
                        bq[bp, nb] = w
                        bn[bp] = nb + 1
                        live += 1
                        vd[w] = nd
                        vk[w] = k
                        vf[w] = ccode
                    if av is not None:
                        if root >= 0:
                            av[w, _AC] = 1.0
                            av[w, _AX] = dirs[ccode, 0]
                            av[w, _AY] = dirs[ccode, 1]
                            av[w, _AE] = 0.0
                        else:
                            av[w, _AC] = c
                            av[w, _AX] = sx
                            av[w, _AY] = sy
                            av[w, _AE] = e
                for j in range(4, 8):  # diagonal: of the four cells round the corner
                    if not (m >> j) & 1:
                        continue
                    w = vi + poff[j]
                    if remap is not None:
                        w = np.int64(remap[w])
                    w = np.uint64(w)
                    sd = vd[w]
                    if sd < 0.0:
                        continue  # settled (most neighbours behind the front)
                    if zw is not None:
                        zs = zv + zw[w] + zw[np.uint64(vi + zoff[j, 2])] + zw[np.uint64(vi + zoff[j, 3])]
                        if not zs < np.inf:
                            continue  # into or across a blocked cell
                        nd = d + ctab[row, j] * math.sqrt(0.25 * zs)
                    else:
                        nd = d + ctab[row, j]
                    slack = tol * nd
                    if nd > sd + slack:
                        continue  # longer, or settled
                    if root >= 0:  # the first edge out of a seed
                        ccode = root * n_slots + j
                    else:
                        ccode = code
                    if nd >= sd - slack:  # a tie with w's tentative label
                        if k == vk[w]:
                            if av is not None:
                                if root >= 0:
                                    _accumulate(av, w, _AC, 1.0, 0.0, dirs[ccode, 0], dirs[ccode, 1])
                                else:
                                    _accumulate(av, w, _AC, c, e, sx, sy)
                            continue
                        if not k < vk[w]:
                            continue  # lowest index wins ties
                        vk[w] = k  # the lower index takes it over, queued as it is
                        vf[w] = ccode
                    else:
                        bp = np.uint64(np.int64(nd * inv_w) & mask)
                        nb = bn[bp]
                        if nb == capacity:
                            return -1
                        bq[bp, nb] = w
                        bn[bp] = nb + 1
                        live += 1
                        vd[w] = nd
                        vk[w] = k
                        vf[w] = ccode
                    if av is not None:
                        if root >= 0:
                            av[w, _AC] = 1.0
                            av[w, _AX] = dirs[ccode, 0]
                            av[w, _AY] = dirs[ccode, 1]
                            av[w, _AE] = 0.0
                        else:
                            av[w, _AC] = c
                            av[w, _AX] = sx
                            av[w, _AY] = sy
                            av[w, _AE] = e
                continue
            for j in range(n_loop):
                if not (m >> j) & 1:
                    continue
                if j < n_k:
                    w = vi + poff[j]
                    if remap is not None:
                        w = np.int64(remap[w])
                    w = np.uint64(w)
                    sd = vd[w]
                    if sd < 0.0:
                        continue  # settled (most neighbours behind the front)
                    if zw is not None:
                        # base * sqrt(zeta at the edge midpoint), written out here (a
                        # helper taking arrays costs numba reference counting per edge):
                        # the mean of both ends (axial), of the four cells round the
                        # corner (diagonal), of the two cells crossed (knight move)
                        zt = zw[w]
                        if j < 4:
                            zs = 2.0 * (zv + zt)
                        elif j < 8:
                            zs = zv + zt + zw[np.uint64(vi + zoff[j, 2])] + zw[np.uint64(vi + zoff[j, 3])]
                        else:
                            zs = 2.0 * (zw[np.uint64(vi + zoff[j, 0])] + zw[np.uint64(vi + zoff[j, 1])]) + 0.0 * zt
                        if not zs < np.inf:
                            continue  # into or across a blocked cell (0 * inf is NaN)
                        nd = d + ctab[row, j] * math.sqrt(0.25 * zs)
                    else:
                        nd = d + ctab[row, j]
                else:
                    w = np.uint64(xdst[v])
                    sd = vd[w]
                    if zw is not None:
                        zs = zw[v] + zw[w]
                        if not zs < np.inf:
                            continue
                        nd = d + xcost[v] * math.sqrt(0.5 * zs)
                    else:
                        nd = d + xcost[v]
                slack = tol * nd
                if nd > sd + slack:
                    continue  # longer, or settled
                if root >= 0:  # the first edge out of a seed
                    ccode = root * n_slots + j
                else:
                    ccode = code
                if nd >= sd - slack:  # a tie with w's tentative label
                    if k == vk[w]:
                        if av is not None:
                            if root >= 0:
                                _accumulate(av, w, _AC, 1.0, 0.0, dirs[ccode, 0], dirs[ccode, 1])
                            else:
                                _accumulate(av, w, _AC, c, e, sx, sy)
                        continue
                    if not k < vk[w]:
                        continue  # lowest index wins ties
                    vk[w] = k  # the lower index takes it over, queued as it is
                    vf[w] = ccode
                else:
                    bp = np.uint64(np.int64(nd * inv_w) & mask)
                    nb = bn[bp]
                    if nb == capacity:
                        return -1
                    bq[bp, nb] = w
                    bn[bp] = nb + 1
                    live += 1
                    vd[w] = nd
                    vk[w] = k
                    vf[w] = ccode
                if av is not None:
                    if root >= 0:
                        av[w, _AC] = 1.0
                        av[w, _AX] = dirs[ccode, 0]
                        av[w, _AY] = dirs[ccode, 1]
                        av[w, _AE] = 0.0
                    else:
                        av[w, _AC] = c
                        av[w, _AX] = sx
                        av[w, _AY] = sy
                        av[w, _AE] = e

    for i in range(pidx.shape[0]):
        v = pidx[i]
        direction[i, 0] = 0.0
        direction[i, 1] = 0.0
        coherence[i] = 0.0
        dv = vd[v]
        if not dv < 0.0:
            owner[i] = -1
            dist[i] = np.inf
            continue
        ko = np.int64(vk[v])
        owner[i] = ko
        dist[i] = -dv - 1.0
        if av is None:  # first edges are metric-unit already (zero at a robot's own point)
            code = vf[v]
            direction[i, 0] = dirs[code, 0]
            direction[i, 1] = dirs[code, 1]
            coherence[i] = 1.0 if dirs[code, 0] != 0.0 or dirs[code, 1] != 0.0 else 0.0
            continue
        _write_unit(site_metric, ko, av[v, _AX], av[v, _AY], av[v, _AC], i, direction, coherence)
    return settled


@njit(cache=True, nogil=True, error_model="numpy")
def cell_sums(owner, dist, direction, phi, volume, area, offsets, mass, moment, cost):
    """Per-robot sums over the cells in one pass (outputs zeroed here): ``mass`` =
    sum phi dA, ``moment`` = sum d z phi dA, ``cost`` = sum (d^2 + c_k) phi dA.

    ``phi`` None is a density of 1, ``volume`` None a uniform area element ``area`` (the
    plane's): numba prunes the loads, and the pass reads 28 bytes a vertex instead of 44
    (it runs at memory speed).  Sums run in registers along each run of vertices with one
    owner (cells are contiguous in the grid's order) and are flushed when the owner
    changes, so no add waits on the store of the one before."""
    for k in range(mass.shape[0]):
        mass[k] = 0.0
        moment[k, 0] = 0.0
        moment[k, 1] = 0.0
        cost[k] = 0.0
    cur = -1
    sm = 0.0
    sx = 0.0
    sy = 0.0
    s2 = 0.0
    for i in range(owner.shape[0]):
        k = owner[i]
        if k != cur:
            if cur >= 0:
                mass[cur] += sm
                moment[cur, 0] += sx
                moment[cur, 1] += sy
                cost[cur] += s2
            sm = 0.0
            sx = 0.0
            sy = 0.0
            s2 = 0.0
            cur = k
        if k < 0:
            continue
        if phi is None:
            w = area if volume is None else volume[i]
        else:
            w = phi[i] * (area if volume is None else volume[i])
        d = dist[i]
        dw = d * w
        sm += w
        sx += dw * direction[i, 0]
        sy += dw * direction[i, 1]
        s2 += d * dw
    if cur >= 0:
        mass[cur] += sm
        moment[cur, 0] += sx
        moment[cur, 1] += sy
        cost[cur] += s2
    for k in range(mass.shape[0]):
        cost[k] += offsets[k] * mass[k]


@njit(cache=True, nogil=True)
def fill_weights(zeta, z_grid, blocked, b_grid, flat, pidx, zw, zv, bv, ext):
    """One pass for ``GridSpace.reweighted``: per-vertex weights ``zv`` and blocked flags
    ``bv`` (read from a raveled grid at the vertices' flat cell indices ``flat`` where
    ``*_grid``, else per vertex), and the padded weight array ``zw`` (arrives filled with
    ``inf``, which blocked vertices keep); ``ext`` gets the smallest and largest weight of
    an unblocked vertex and their count.  Returns the first vertex whose weight is not
    finite and positive, else -1."""
    lo = np.inf
    hi = 0.0
    live = 0
    for v in range(pidx.shape[0]):
        z = zeta[flat[v]] if z_grid else zeta[v]
        if not (z > 0.0 and z < np.inf):
            return v
        b = blocked[flat[v]] if b_grid else blocked[v]
        zv[v] = z
        bv[v] = b
        if not b:
            zw[pidx[v]] = z
            lo = min(lo, z)
            hi = max(hi, z)
            live += 1
    ext[0] = lo
    ext[1] = hi
    ext[2] = live
    return -1


@njit(cache=True, nogil=True, inline="always")
def _bilinear_point(zw, stride, nx, ny, fx, fy):
    """Bilinear sums of the padded weights ``zw`` at one point ``(fx, fy)`` (cell units
    from the first cell centre), skipping cells whose weight is not finite: the weighted
    sum of the usable corners and their weight (the caller divides)."""
    pad = 2
    i0 = np.int64(math.floor(fx))
    j0 = np.int64(math.floor(fy))
    ax = fx - i0
    ay = fy - j0
    sn = 0.0
    sd = 0.0
    for a in range(2):
        wa = ax if a else 1.0 - ax
        ci = min(max(i0 + a, -pad), nx + pad - 1) + pad
        for b in range(2):
            wgt = wa * (ay if b else 1.0 - ay)
            cj = min(max(j0 + b, -pad), ny + pad - 1) + pad
            z = zw[ci * stride + cj]
            w_ok = wgt if z < np.inf else 0.0
            sn += w_ok * z if w_ok > 0.0 else 0.0
            sd += w_ok
    return sn, sd


@njit(cache=True, nogil=True, inline="always")
def _cell(x, lower, spacing, upper, n):
    """Cell index of coordinate ``x`` along an axis of ``n`` cells (a point on the upper
    boundary belongs to the last cell); ``-1`` or ``n`` outside."""
    f = (x - lower) / spacing
    if not (f >= 0.0 and f < n + 1.0):
        return -1  # outside (and no float-to-int conversion out of range)
    i = np.int64(math.floor(f))
    if i == n and x <= upper * (1 + 1e-12):
        i = n - 1
    return i


@njit(cache=True, nogil=True)
def cells_of(points, lower, spacing, upper, nx, ny, out):
    """``GridSpace.cell_of`` for points already wrapped into the chart: grid indices of the
    cells containing ``points`` into ``out`` (M, 2); returns the first point not finite (as
    ``-2 - m``) or outside the chart (``m``), else -1."""
    for m in range(points.shape[0]):
        x = points[m, 0]
        y = points[m, 1]
        if not (abs(x) < np.inf and abs(y) < np.inf):
            return -2 - m
    for m in range(points.shape[0]):
        i = _cell(points[m, 0], lower[0], spacing[0], upper[0], nx)
        j = _cell(points[m, 1], lower[1], spacing[1], upper[1], ny)
        if i < 0 or i >= nx or j < 0 or j >= ny:
            return m
        out[m, 0] = i
        out[m, 1] = j
    return -1


@njit(cache=True, nogil=True, inline="always")
def _zeta_point(zw, stride, lower, spacing, upper, index, zeta, x, y):
    """``ReweightedSpace.zeta_at`` at one chart point (wrapped into the chart): the bilinear
    weight over the usable cells, else the point's own cell's (1 on an obstacle, NaN off
    the chart)."""
    nx, ny = index.shape
    num, den = _bilinear_point(zw, stride, nx, ny, (x - lower[0]) / spacing[0] - 0.5,
                               (y - lower[1]) / spacing[1] - 0.5)
    if den > 0.0:
        return num / den
    ci = _cell(x, lower[0], spacing[0], upper[0], nx)
    cj = _cell(y, lower[1], spacing[1], upper[1], ny)
    if not (ci >= 0 and ci < nx and cj >= 0 and cj < ny):
        return np.nan  # off the chart (the caller raises)
    own = index[ci, cj]
    return zeta[own] if own >= 0 else 1.0


@njit(cache=True, nogil=True)
def zeta_points(zw, stride, lower, spacing, upper, index, zeta, points, out):
    """:func:`_zeta_point` at each of ``points`` (M, 2) into ``out`` (NaN where a point off
    the chart has no usable cell round it)."""
    for m in range(points.shape[0]):
        out[m] = _zeta_point(zw, stride, lower, spacing, upper, index, zeta, points[m, 0], points[m, 1])


@njit(cache=True, nogil=True)
def plane_seeds(sites, lower, spacing, upper, site_v, slot_of, neighbors, coords, index, zw, zeta,
                pidx, zoff, stride, g_site, slot_vectors, seed_w, seed_r, seed_d, seed_self, seed_edge):
    """``voronoi._seeds`` on a plane whose metric is ``s(p) I``: ``s = 1`` (``zw`` None) or
    the weight ``zeta`` of a reweighted view, interpolated as ``ReweightedSpace.zeta_at``
    does (bilinear over the usable cells, else the point's own cell).  Fills the seed
    arrays (capacity ``4 n``) and returns how many seeds there are."""
    n_k = neighbors.shape[1]
    n_s = slot_vectors.shape[0]
    m = 0
    for r in range(sites.shape[0]):
        px = sites[r, 0]
        py = sites[r, 1]
        fx = (px - lower[0]) / spacing[0]
        fy = (py - lower[1]) / spacing[1]
        si = 1 if fx - math.floor(fx) >= 0.5 else -1
        sj = 1 if fy - math.floor(fy) >= 0.5 else -1
        v0 = site_v[r]
        g00 = g_site[r, 0, 0]
        g01 = g_site[r, 0, 1]
        g11 = g_site[r, 1, 1]
        for c in range(4):
            di = si if c == 1 or c == 3 else 0
            dj = sj if c >= 2 else 0
            slot = slot_of[di + 2, dj + 2]
            w = v0
            if slot >= 0:
                w = neighbors[v0, slot] if slot < n_k else -1
                if w < 0:
                    continue  # no edge (an obstacle, or a cut corner)
                if zw is not None:  # nor into or across a blocked cell
                    base = pidx[v0]
                    zs = (zw[base + zoff[slot, 0]] + zw[base + zoff[slot, 1]]
                          + zw[base + zoff[slot, 2]] + zw[base + zoff[slot, 3]])
                    if not zs < np.inf:
                        continue
            dx = coords[w, 0] - px
            dy = coords[w, 1] - py
            s = 1.0
            if zw is not None:  # the weight at the segment's midpoint
                s = _zeta_point(zw, stride, lower, spacing, upper, index, zeta, px + 0.5 * dx, py + 0.5 * dy)
            seed_w[m] = w
            seed_r[m] = r
            seed_d[m] = math.sqrt(s * (dx * dx + dy * dy))
            dn = math.sqrt(g00 * dx * dx + 2.0 * g01 * dx * dy + g11 * dy * dy)
            seed_self[m, 0] = dx / dn if dn > 0.0 else 0.0
            seed_self[m, 1] = dy / dn if dn > 0.0 else 0.0
            for j in range(n_s):
                ex = slot_vectors[j, 0]
                ey = slot_vectors[j, 1]
                en = math.sqrt(g00 * ex * ex + 2.0 * g01 * ex * ey + g11 * ey * ey)
                seed_edge[m, j, 0] = ex / en
                seed_edge[m, j, 1] = ey / en
            m += 1
    return m


@njit(cache=True, nogil=True)
def first_duplicate(p):
    """Index of a row of ``p`` (M, 2) equal to an earlier row, else -1 (pairwise: for the
    few rows of a team's positions)."""
    for a in range(1, p.shape[0]):
        for b in range(a):
            if p[a, 0] == p[b, 0] and p[a, 1] == p[b, 1]:
                return a
    return -1


@njit(cache=True, nogil=True)
def check_values(a):
    """0 if every value of ``a`` is finite and >= 0, 1 if one is not finite, else 2 (one
    pass, no temporaries)."""
    bad = 0
    for i in range(a.shape[0]):
        x = a[i]
        if not (x >= 0.0 and x < np.inf):
            if not (x > -np.inf and x < np.inf):
                return 1
            bad = 2
    return bad
