"""Team occupancy belief (clamped log-odds per cell), entropy, and the fields of eq. 10.

The model, its defaults and the reasons for them are documented in
:mod:`coverage_env.exploration`. Everything here is numpy + numba; scans arrive as arrays (or
any object with ``origins``, ``angles``, ``ranges`` and ``hit`` attributes, such as
``coverage_env.sim.LidarScan``); nothing imports MuJoCo or ``coverage_env.sim``.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from .raycast import hit_cell, max_cells, point_cell, ray_extent, walk_segment

__all__ = [
    "OccupancyBelief", "exploration_fields", "explored_fraction", "observed_fields", "binary_entropy",
    "power_offsets", "logit",
    "P_HIT", "P_MISS", "CLAMP", "TAU", "TAU_PRIME", "OCCUPIED_THRESHOLD", "EPS_PHI",
    "EPS_ZETA", "SURFACE_MARGIN",
]

#: Inverse sensor model: p(occupied | the ray ended in the cell) (OctoMap's value).
P_HIT = 0.7
#: Inverse sensor model: p(occupied | the ray crossed the cell) (OctoMap's value).
P_MISS = 0.4
#: Log-odds clamp (nats). Not OctoMap's [-2.0, 3.5] (p 0.12 / 0.97): there a free cell's
#: entropy never drops below 0.37 nats, so no cell ever reaches ``e < TAU``.
CLAMP = (-5.0, 5.0)
#: Entropy (nats) below which a cell counts as explored (eq. 10's threshold).
TAU = 0.1
#: Entropy (nats) below which a cell is frozen (no later scan changes it); < ``TAU``.
TAU_PRIME = 0.05
#: A cell with ``p`` above this is believed occupied (it leaves the planning graph).
OCCUPIED_THRESHOLD = 0.8
#: Eq. 10 density in explored cells (entropy units: 1e-3 of the unknown cells' ln 2 scale).
EPS_PHI = 1e-3
#: Eq. 10 metric weight in explored cells (distances there shrink by sqrt(EPS_ZETA) = 0.1).
EPS_ZETA = 1e-2
#: Hit rays: free walk stops, and the hit cell is taken, this many cells before / beyond the
#: measured range (a wall surface lies on a cell edge).
SURFACE_MARGIN = 0.25


def logit(p: float) -> float:
    """``ln(p / (1 - p))`` for ``0 < p < 1``."""
    return math.log(p / (1.0 - p))


def binary_entropy(p: Any) -> np.ndarray:
    """Entropy in nats of a Bernoulli(p): ``-(p ln p + (1 - p) ln(1 - p))``.

    Exactly 0 at ``p = 0`` and ``p = 1`` (no NaN), ``ln 2`` at ``p = 0.5``, symmetric.

    Parameters
    ----------
    p : array_like of float in [0, 1]

    Returns
    -------
    numpy.ndarray of float64 (a 0-d array for scalar input)

    Raises
    ------
    ValueError
        ``p`` outside [0, 1] or NaN.

    Examples
    --------
    >>> from coverage_env.exploration import binary_entropy
    >>> binary_entropy([0.0, 0.5, 1.0]).round(6).tolist()
    [0.0, 0.693147, 0.0]
    """
    p = np.asarray(p, dtype=np.float64)
    if not np.all((p >= 0.0) & (p <= 1.0)):          # NaN fails both comparisons
        raise ValueError("p: probabilities must lie in [0, 1] (no NaN)")
    q = 1.0 - p
    with np.errstate(divide="ignore", invalid="ignore"):
        e = -(np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0)
              + np.where(q > 0, q * np.log(np.where(q > 0, q, 1.0)), 0.0))
    return e + 0.0                                   # -0.0 -> 0.0


@numba.njit(cache=True, nogil=True, inline="always")
def _entropy_of_logodds(v):  # pragma: no cover - jit
    # e(p) with p = sigmoid(v), from u = exp(-|v|): e = ln(1 + u) + |v| u / (1 + u)
    a = abs(v)
    u = math.exp(-a)
    return math.log1p(u) + a * u / (1.0 + u)


#: Stamp of a frozen cell: larger than any robot-scan stamp, so the one stamp test skips it.
_FROZEN = 2**31 - 1

#: Slots of the entropy memo (direct-mapped on the log-odds value; exact: a slot returns the
#: entropy of exactly the value it holds, a miss computes it).
_MEMO = 4096


@numba.njit(cache=True, nogil=True, inline="always")
def _entropy_memo(v, lo, scale, mkey, mval):  # pragma: no cover - jit
    h = int((v - lo) * scale)
    if h < 0:
        h = 0
    elif h >= mkey.shape[0]:
        h = mkey.shape[0] - 1
    if mkey[h] == v:
        return mval[h]
    e = _entropy_of_logodds(v)
    mkey[h] = v
    mval[h] = e
    return e


@numba.njit(cache=True, nogil=True)
def _apply_scans(L, ent, frozen, stamp, cstamp, sid0, call_id, changed,
                 ox, oy, ang, rng, ishit, start, nx, ny, inv_res, cyaw, syaw, yaw,
                 margin, l_hit, l_miss, lo, hi, tau_prime, buf, mkey, mval, hdx, hdy):  # pragma: no cover - jit
    """Apply each robot's rays in order; return the number of distinct cells changed (their
    flat indices are written to ``changed``).  ``hdx, hdy``: per ray, a point inside what it
    hit, world metres from the grid's origin like ``ox, oy`` (NaN: ``margin`` beyond the end
    along the ray), or empty arrays."""
    nchanged = 0
    scale = (mkey.shape[0] - 1) / (hi - lo)
    most = 0
    for k in range(start.shape[0] - 1):
        most = max(most, start[k + 1] - start[k])
    cs = np.empty((most, 2))
    for k in range(start.shape[0] - 1):
        sid = sid0 + k
        # robot k in grid units
        dxw = ox[k]
        dyw = oy[k]
        px = (cyaw * dxw + syaw * dyw) * inv_res
        py = (-syaw * dxw + cyaw * dyw) * inv_res
        a, b = start[k], start[k + 1]
        # pass 1: the hit cells (a cell crossed and hit in one scan counts as hit)
        for j in range(a, b):
            th = ang[j] - yaw
            cs[j - a, 0] = math.cos(th)
            cs[j - a, 1] = math.sin(th)
            if not ishit[j]:
                continue
            if hdx.shape[0] > 0 and hdx[j] == hdx[j]:  # a point inside the obstacle it hit
                f = point_cell((cyaw * hdx[j] + syaw * hdy[j]) * inv_res,
                               (-syaw * hdx[j] + cyaw * hdy[j]) * inv_res, nx, ny)
            else:
                f = hit_cell(px, py, cs[j - a, 0], cs[j - a, 1], rng[j] * inv_res, margin, nx, ny)
            if f < 0 or stamp[f] >= sid:     # this scan's already, or frozen (_FROZEN)
                continue
            stamp[f] = sid
            v = min(max(L[f] + l_hit, lo), hi)
            if v != L[f]:
                L[f] = v
                e = _entropy_memo(v, lo, scale, mkey, mval)
                ent[f] = e
                if e < tau_prime:
                    frozen[f] = True
                    stamp[f] = _FROZEN
                if cstamp[f] != call_id:
                    cstamp[f] = call_id
                    changed[nchanged] = f
                    nchanged += 1
        # pass 2: the cells each ray crossed, each at most once per scan.  The cell update is
        # written out in both passes on purpose: an inlined helper taking the eight arrays
        # made the whole update 2.2x slower (numba's reference counting; measured A/B)
        for j in range(a, b):
            c = cs[j - a, 0]
            s = cs[j - a, 1]
            d = ray_extent(rng[j] * inv_res, ishit[j], margin)
            n = walk_segment(px, py, px + c * d, py + s * d, nx, ny, buf)
            for i in range(n):
                f = buf[i]
                if stamp[f] >= sid:
                    continue
                stamp[f] = sid
                v = min(max(L[f] + l_miss, lo), hi)
                if v != L[f]:
                    L[f] = v
                    e = _entropy_memo(v, lo, scale, mkey, mval)
                    ent[f] = e
                    if e < tau_prime:
                        frozen[f] = True
                        stamp[f] = _FROZEN
                    if cstamp[f] != call_id:
                        cstamp[f] = call_id
                        changed[nchanged] = f
                        nchanged += 1
    return nchanged


@numba.njit(cache=True, nogil=True)
def _entropy_ok(e):  # pragma: no cover - jit
    # branch-free reduction (vectorises); NaN fails v >= 0
    ok = True
    for i in range(e.shape[0]):
        ok &= e[i] >= 0.0
    return ok


def _check_entropy(e: np.ndarray) -> None:
    if not _entropy_ok(e):
        if np.isnan(e).any():
            raise ValueError("entropy must not contain NaN")
        raise ValueError("entropy must be >= 0")


@numba.njit(cache=True, nogil=True, inline="always")
def _eq10(v, tau, eps_phi, eps_zeta, phi, zeta, i):  # pragma: no cover - jit
    """Eq. 10 at one cell: ``phi[i], zeta[i]`` from the entropy ``v`` (the one place the rule
    is written; every pass below calls it)."""
    low = v < tau
    phi[i] = eps_phi if low else v
    zeta[i] = eps_zeta if low else v


@numba.njit(cache=True, nogil=True)
def _fields_all(e, tau, eps_phi, eps_zeta, phi, zeta):  # pragma: no cover - jit
    for i in range(e.shape[0]):
        _eq10(e[i], tau, eps_phi, eps_zeta, phi, zeta, i)


@numba.njit(cache=True, nogil=True)
def _fields_at(e, cells, tau, eps_phi, eps_zeta, phi, zeta):  # pragma: no cover - jit
    for k in range(cells.shape[0]):
        i = cells[k]
        _eq10(e[i], tau, eps_phi, eps_zeta, phi, zeta, i)


def _positive(name: str, v: Any) -> float:
    v = float(v)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return v


def _per_robot(name: str, value: Any, n: int, ndim: int = 2) -> list[np.ndarray]:
    """Rows of a per-robot argument: a sequence, one entry per robot, or an array stacking
    them (``ndim``: 2 for one value per ray, 3 for points)."""
    if isinstance(value, np.ndarray) and value.ndim == ndim:
        rows = list(value)
    elif isinstance(value, np.ndarray) and ndim == 2:
        raise ValueError(f"{name} must be a sequence of 1-D arrays, one per robot, or an "
                         f"(n_robots, n_rays) array; got shape {value.shape}")
    else:
        try:
            rows = list(value)
        except TypeError:
            raise ValueError(f"{name} must be a sequence of arrays, one per robot") from None
    if len(rows) != n:
        raise ValueError(f"{name} has {len(rows)} entries for {n} robots (origins)")
    return rows


class OccupancyBelief:
    """One team's occupancy belief on a planning grid: clamped log-odds per cell.

    Parameters
    ----------
    grid : tuple of int or OccupancyMap
        ``(nx, ny)``, or any object with ``shape``, ``resolution`` and ``origin`` (an
        :class:`~coverage_env.maps.OccupancyMap`; only its geometry is used, not its walls).
    resolution : float, optional
        Cell edge in metres for a shape (default 1.0); must be omitted with a map.
    origin : (x, y, yaw), optional
        World pose of the grid's lower-left corner for a shape (default ``(0, 0, 0)``);
        must be omitted with a map.
    p_hit, p_miss : float
        Inverse sensor model, in ``(0.5, 1)`` and ``(0, 0.5)`` (defaults 0.7, 0.4).
    clamp : (float, float)
        Log-odds bounds ``(low, high)`` in nats, ``low < 0 < high`` (default ``(-5, 5)``). The
        low bound must let a free cell's entropy fall below ``tau`` (else nothing is ever
        explored); ValueError otherwise.
    tau : float
        Entropy (nats) below which a cell counts as explored (default 0.1); used by
        :attr:`explored` and :meth:`fields`.
    tau_prime : float
        Freezing threshold (nats), ``0 <= tau_prime < tau`` (default 0.05; 0 never freezes).
    occupied_threshold : float
        :attr:`believed_occupied` is ``p > occupied_threshold`` (default 0.8), in ``(0.5, 1)``.
    surface_margin : float
        Cells (grid units) a hit ray's free walk stops short of the range, and its hit point
        is pushed beyond it where no ``hit_points`` are given (default 0.25), in ``[0, 0.5]``.

    Attributes
    ----------
    shape, resolution, origin, p_hit, p_miss, clamp, tau, tau_prime, occupied_threshold,
    surface_margin
        As given (``l_hit``, ``l_miss`` are the log-odds increments).
    n_updates : int
        Robot scans applied since construction or :meth:`reset`.

    Examples
    --------
    One ray along row 1 of a 6 x 3 grid of 1 m cells, from x = 0.5 to a wall at x = 4:

    >>> import numpy as np
    >>> from coverage_env.exploration import OccupancyBelief
    >>> b = OccupancyBelief((6, 3))
    >>> b.update(origins=[[0.5, 1.5]], angles=[[0.0]], ranges=[[3.5]], hit=[[True]])
    5
    >>> b.probability[:, 1].round(2).tolist()          # free, free, free, free, wall, unseen
    [0.4, 0.4, 0.4, 0.4, 0.7, 0.5]
    >>> bool(b.entropy[5, 1] == np.log(2))
    True
    """

    def __init__(self, grid: Any, resolution: float | None = None,
                 origin: tuple[float, float, float] | None = None, *,
                 p_hit: float = P_HIT, p_miss: float = P_MISS,
                 clamp: tuple[float, float] = CLAMP, tau: float = TAU,
                 tau_prime: float = TAU_PRIME, occupied_threshold: float = OCCUPIED_THRESHOLD,
                 surface_margin: float = SURFACE_MARGIN) -> None:
        if hasattr(grid, "resolution") and hasattr(grid, "origin") and hasattr(grid, "shape"):
            if resolution is not None or origin is not None:
                raise ValueError("resolution/origin come from the map; do not pass them too")
            shape, resolution, origin = tuple(grid.shape), grid.resolution, grid.origin
        else:
            try:
                shape = tuple(int(v) for v in grid)
            except (TypeError, ValueError):
                raise ValueError(f"grid must be (nx, ny) or an OccupancyMap, got {grid!r}") from None
            if resolution is None:
                resolution = 1.0
            if origin is None:
                origin = (0.0, 0.0, 0.0)
        if len(shape) != 2 or min(shape) < 1:
            raise ValueError(f"grid: shape must be two positive ints, got {shape!r}")
        self.shape: tuple[int, int] = (int(shape[0]), int(shape[1]))
        self.resolution = _positive("resolution", resolution)
        org = tuple(float(v) for v in origin)
        if len(org) != 3 or not all(math.isfinite(v) for v in org):
            raise ValueError(f"origin must be 3 finite numbers (x, y, yaw), got {origin!r}")
        self.origin: tuple[float, float, float] = org  # type: ignore[assignment]

        p_hit, p_miss = float(p_hit), float(p_miss)
        if not 0.5 < p_hit < 1.0:
            raise ValueError(f"p_hit must be in (0.5, 1), got {p_hit!r}")
        if not 0.0 < p_miss < 0.5:
            raise ValueError(f"p_miss must be in (0, 0.5), got {p_miss!r}")
        try:
            lo, hi = (float(v) for v in clamp)
        except (TypeError, ValueError):
            raise ValueError(f"clamp must be two numbers (low, high), got {clamp!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi):
            raise ValueError(f"clamp must be finite log-odds with low < 0 < high, got {clamp!r}")
        tau, tau_prime = float(tau), float(tau_prime)
        if not (math.isfinite(tau) and 0.0 < tau < math.log(2.0)):
            raise ValueError(f"tau must be in (0, ln 2), got {tau!r}")
        if not (math.isfinite(tau_prime) and tau_prime >= 0.0):
            raise ValueError(f"tau_prime must be >= 0, got {tau_prime!r}")
        if tau_prime >= tau:
            raise ValueError(f"tau_prime ({tau_prime}) must be < tau ({tau})")
        e_lo = _entropy_of_logodds(lo)
        if not e_lo < tau:
            raise ValueError(f"clamp: a free cell's entropy cannot fall below tau = {tau} with the "
                             f"low clamp {lo} (entropy there {e_lo:.3f} nats); widen the clamp")
        thr = float(occupied_threshold)
        if not 0.5 < thr < 1.0:
            raise ValueError(f"occupied_threshold must be in (0.5, 1), got {thr!r}")
        margin = float(surface_margin)
        if not 0.0 <= margin <= 0.5:
            raise ValueError(f"surface_margin must be in [0, 0.5], got {margin!r}")
        self.p_hit, self.p_miss, self.clamp = p_hit, p_miss, (lo, hi)
        self.l_hit, self.l_miss = logit(p_hit), logit(p_miss)
        self.tau, self.tau_prime, self.occupied_threshold = tau, tau_prime, thr
        self.surface_margin = margin
        self._l_occ = logit(thr)
        nx, ny = self.shape
        n = nx * ny
        self._L = np.zeros(n, np.float64)
        self._ent = np.full(n, math.log(2.0))
        self._frozen = np.zeros(n, np.bool_)
        self._stamp = np.full(n, -1, np.int32)      # last robot scan that touched a cell
        self._cstamp = np.full(n, -1, np.int32)     # last update() call that changed it
        self._sid = 0                               # next robot-scan stamp
        self._changed = np.empty(n, np.int64)
        self._n_changed = 0
        self._buf = np.empty(max_cells(self.shape), np.int64)
        self._mkey = np.full(_MEMO, np.nan)
        self._mval = np.zeros(_MEMO)
        self._calls = 0
        self.n_updates = 0

    # ------------------------------------------------------------------ state
    def _view(self, a: np.ndarray) -> np.ndarray:
        v = a.reshape(self.shape).view()
        v.flags.writeable = False
        return v

    @property
    def log_odds(self) -> np.ndarray:
        """Log-odds ``ln(p / (1 - p))`` per cell (read-only view, live: copy to keep)."""
        return self._view(self._L)

    @property
    def probability(self) -> np.ndarray:
        """``p(occupied)`` per cell, float64 grid (a new array)."""
        return self.probability_at(slice(None)).reshape(self.shape)

    def probability_at(self, cells) -> np.ndarray:
        """``p(occupied)`` at flat cell indices (``ix * ny + iy``, e.g. :attr:`changed`) or a
        slice of them, float64 (a new array; the same values as :attr:`probability` there)."""
        return 1.0 / (1.0 + np.exp(-self._L[cells]))

    @property
    def entropy(self) -> np.ndarray:
        """Entropy per cell in nats, kept up to date by :meth:`update` (read-only view, live).

        ``ln 2`` for unseen cells; equal to ``binary_entropy(probability)`` to rounding.
        """
        return self._view(self._ent)

    @property
    def frozen(self) -> np.ndarray:
        """Cells whose entropy fell below ``tau_prime``: no later scan changes them
        (bool grid, read-only view, live)."""
        return self._view(self._frozen)

    @property
    def believed_occupied(self) -> np.ndarray:
        """``p > occupied_threshold`` per cell (bool grid, a new array): the cells that leave
        the planning graph. Unknown cells (p = 0.5) are not in it."""
        return (self._L > self._l_occ).reshape(self.shape)

    @property
    def explored(self) -> np.ndarray:
        """``entropy < tau`` per cell (bool grid, a new array)."""
        return (self._ent < self.tau).reshape(self.shape)

    @property
    def changed(self) -> np.ndarray:
        """Flat indices (``ix * ny + iy``) of the cells the last :meth:`update` changed, each
        once (read-only view; for :func:`exploration_fields` with ``cells=``)."""
        v = self._changed[:self._n_changed].view()
        v.flags.writeable = False
        return v

    def reset(self) -> None:
        """Back to ``p = 0.5`` everywhere, nothing frozen."""
        self._L[:] = 0.0
        self._ent[:] = math.log(2.0)
        self._frozen[:] = False
        self._stamp[:] = -1
        self._n_changed = 0
        self.n_updates = 0

    def copy(self) -> "OccupancyBelief":
        """An independent belief with the same parameters and state."""
        new = object.__new__(OccupancyBelief)
        new.__dict__.update(self.__dict__)
        for name in ("_L", "_ent", "_frozen", "_stamp", "_cstamp", "_changed", "_buf", "_mkey", "_mval"):
            setattr(new, name, getattr(self, name).copy())
        return new

    def fields(self, eps_phi: float = EPS_PHI, eps_zeta: float = EPS_ZETA,
               out: tuple[np.ndarray, np.ndarray] | None = None,
               incremental: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 10 on this belief's entropy with its ``tau``: see :func:`exploration_fields`.

        ``incremental=True`` (with ``out`` from earlier calls with the same parameters)
        rewrites only the cells the last :meth:`update` changed.
        """
        cells = self.changed if incremental else None
        return exploration_fields(self.entropy, tau=self.tau, eps_phi=eps_phi,
                                  eps_zeta=eps_zeta, out=out, cells=cells)

    # ------------------------------------------------------------------ update
    def update(self, scan: Any = None, *, origins: Any = None, angles: Any = None,
               ranges: Any = None, hit: Any = None, miss_only: Any = None,
               hit_points: Any = None) -> int:
        """Fuse one scan per robot into the belief (robots in index order).

        Per ray (the inverse sensor model): the cells it crossed get a miss
        (``l_miss`` added), the cell it ended on gets a hit (``l_hit``) if it hit something
        (not the range limit, not a ``miss_only`` ray): the cell holding the ray's
        ``hit_points`` entry where one is given (a point inside the obstacle hit), else the
        cell ``surface_margin`` beyond the measured range along the ray. Within one robot's scan each cell is
        updated at most once and a cell both crossed and hit counts as hit; frozen cells never
        change. Everything is validated first: after a ValueError the belief is unchanged.

        Parameters
        ----------
        scan : LidarScan-like, optional
            Anything with ``origins``, ``angles``, ``ranges``, ``hit`` (e.g.
            ``coverage_env.sim.LidarScan``), and optionally ``inside`` (taken as
            ``hit_points``); or give the arrays below instead.
        origins : array_like, shape (n_robots, 2) or (n_robots, 3)
            World position of each lidar (a third column is ignored). Origins outside the
            grid are allowed: rays are clipped to it.
        angles, ranges, hit : sequences of 1-D arrays, one per robot (or 2-D arrays)
            World ray angles (radians), measured distances (metres, finite, >= 0), and whether
            each ray hit something within range (bool, or 0/1).
        miss_only : sequence of 1-D bool arrays, optional
            Rays to treat as not hitting anything (a ray that hit another robot: the cells up
            to it are free, the robot's cell is not a wall).
        hit_points : sequence of (rays, 2) float arrays, optional
            Per ray, a world ``(x, y)`` point inside what it hit (NaN: none known).  The
            point a little beyond the hit along the ray leaves a wall where the ray grazes
            the wall's end or corner, and its cell may be free.

        Returns
        -------
        int
            The number of distinct cells whose log-odds changed (their flat indices:
            :attr:`changed`).

        Raises
        ------
        ValueError
            Naming the argument: wrong shapes or lengths, NaN / infinite origins, angles or
            ranges, negative ranges, non-boolean hits, a scan and arrays both given.
        """
        if scan is not None:
            if any(v is not None for v in (origins, angles, ranges, hit)):
                raise ValueError("scan: give a scan or origins/angles/ranges/hit, not both")
            try:
                origins, angles, ranges, hit = scan.origins, scan.angles, scan.ranges, scan.hit
            except AttributeError:
                raise ValueError("scan must have origins, angles, ranges and hit attributes") from None
            if hit_points is None:
                hit_points = getattr(scan, "inside", None)
        elif any(v is None for v in (origins, angles, ranges, hit)):
            raise ValueError("update needs a scan, or all of origins, angles, ranges and hit")
        try:
            org = np.asarray(origins, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("origins must be a numeric (n_robots, 2 or 3) array") from None
        if org.ndim != 2 or org.shape[1] not in (2, 3):
            raise ValueError(f"origins must have shape (n_robots, 2) or (n_robots, 3), got {org.shape}")
        if not np.isfinite(org[:, :2]).all():
            raise ValueError("origins must be finite (NaN or inf found)")
        n = org.shape[0]
        arrs = []
        for name, val in (("angles", angles), ("ranges", ranges), ("hit", hit),
                          ("miss_only", miss_only)):
            if val is None:
                arrs.append(None)
                continue
            rows = _per_robot(name, val, n)
            out = []
            for k, r in enumerate(rows):
                a = np.asarray(r)
                if a.ndim != 1:
                    raise ValueError(f"{name}[{k}] must be 1-D, got shape {a.shape}")
                out.append(a)
            arrs.append(out)
        ang_l, rng_l, hit_l, mo_l = arrs
        counts = np.array([a.shape[0] for a in ang_l], np.int64)
        for name, rows in (("ranges", rng_l), ("hit", hit_l), ("miss_only", mo_l)):
            if rows is None:
                continue
            for k, r in enumerate(rows):
                if r.shape[0] != counts[k]:
                    raise ValueError(f"{name}[{k}] has {r.shape[0]} rays, angles[{k}] has "
                                     f"{counts[k]}")
        if n == 0:
            self._n_changed = 0
            return 0
        try:
            ang = np.ascontiguousarray(np.concatenate(ang_l), np.float64)
            rng = np.ascontiguousarray(np.concatenate(rng_l), np.float64)
        except (TypeError, ValueError):
            raise ValueError("angles and ranges must be numeric") from None
        if not np.isfinite(ang).all():
            raise ValueError("angles must be finite (NaN or inf found)")
        if not np.isfinite(rng).all():
            raise ValueError("ranges must be finite (NaN or inf found)")
        if (rng < 0.0).any():
            raise ValueError("ranges must be >= 0")
        ishit = self._bools("hit", hit_l, n)
        if mo_l is not None:
            ishit = ishit & ~self._bools("miss_only", mo_l, n)
        hpts = self._hit_points(hit_points, n, counts)
        start = np.zeros(n + 1, np.int64)
        np.cumsum(counts, out=start[1:])
        # --------------------------------------------------------- validated: now write
        x0, y0, yaw = self.origin
        if self._sid + n >= _FROZEN - 1 or self._calls + 1 >= _FROZEN - 1:   # int32 stamps wrap
            self._stamp[:] = np.where(self._frozen, _FROZEN, -1)
            self._cstamp[:] = -1
            self._sid = self._calls = 0
        self._calls += 1
        nx, ny = self.shape
        self._n_changed = _apply_scans(
            self._L, self._ent, self._frozen, self._stamp, self._cstamp,
            self._sid, self._calls, self._changed,
            np.ascontiguousarray(org[:, 0] - x0), np.ascontiguousarray(org[:, 1] - y0),
            ang, rng, ishit, start, nx, ny, 1.0 / self.resolution, math.cos(yaw),
            math.sin(yaw), yaw, self.surface_margin, self.l_hit, self.l_miss,
            self.clamp[0], self.clamp[1], self.tau_prime, self._buf, self._mkey, self._mval,
            *((np.zeros(0), np.zeros(0)) if hpts is None else
              (np.ascontiguousarray(hpts[:, 0] - x0), np.ascontiguousarray(hpts[:, 1] - y0))))
        self.n_updates += n
        self._sid += n
        return int(self._n_changed)

    @staticmethod
    def _hit_points(points: Any, n: int, counts: np.ndarray) -> np.ndarray | None:
        """``hit_points`` checked and concatenated, shape (rays, 2), or None."""
        if points is None:
            return None
        rows = _per_robot("hit_points", points, n, ndim=3)
        out = []
        for k, r in enumerate(rows):
            try:
                a = np.asarray(r, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"hit_points[{k}] must be numeric") from None
            if a.shape != (counts[k], 2):
                raise ValueError(f"hit_points[{k}] must have shape ({counts[k]}, 2), got {a.shape}")
            if np.isinf(a).any():
                raise ValueError(f"hit_points[{k}] must be finite or NaN (inf found)")
            if (np.isnan(a[:, 0]) != np.isnan(a[:, 1])).any():
                raise ValueError(f"hit_points[{k}]: x and y must be NaN together")
            out.append(a)
        return np.concatenate(out) if out else np.zeros((0, 2))

    @staticmethod
    def _bools(name: str, rows: list[np.ndarray], n: int) -> np.ndarray:
        a = np.concatenate(rows)
        if a.dtype != np.bool_:
            if a.size and not (np.issubdtype(a.dtype, np.number) and np.isin(a, (0, 1)).all()):
                raise ValueError(f"{name} must be boolean (or 0/1) per ray")
            a = a.astype(np.bool_)
        return np.ascontiguousarray(a)

    def __repr__(self) -> str:
        return (f"OccupancyBelief(shape={self.shape}, resolution={self.resolution}, "
                f"n_updates={self.n_updates}, frozen={int(self._frozen.sum())})")


def exploration_fields(entropy: Any, tau: float = TAU, eps_phi: float = EPS_PHI,
                       eps_zeta: float = EPS_ZETA,
                       out: tuple[np.ndarray, np.ndarray] | None = None,
                       cells: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 10: the density ``phi`` and the isotropic metric weight ``zeta`` from the entropy.

    ``phi = eps_phi`` where ``e < tau``, else ``e``; ``zeta = eps_zeta`` where ``e < tau``,
    else ``e`` (the metric is ``zeta * I``).

    Parameters
    ----------
    entropy : array_like of float
        Entropy per cell in nats (any shape; >= 0, no NaN), e.g. ``belief.entropy``.
    tau : float
        Explored threshold, nats (default 0.1: 10 misses on an unseen cell with the default
        sensor model).
    eps_phi : float
        Density in explored cells (default 1e-3, ``> 0``): small next to the unexplored cells'
        ``>= tau``, but positive so explored space still pulls a little.
    eps_zeta : float
        Metric weight in explored cells (default 1e-2, ``> 0``): distances through explored
        space shrink by ``sqrt(eps_zeta) = 0.1``.
    out : (phi, zeta), optional
        float64 arrays of ``entropy``'s shape (C-contiguous) to write into.
    cells : array_like of int, optional
        Only rewrite these flat indices of ``out`` (incremental update after
        :meth:`OccupancyBelief.update`: ``cells=belief.changed``); needs ``out``.

    Returns
    -------
    phi, zeta : numpy.ndarray of float64

    Raises
    ------
    ValueError
        NaN or negative entropy, bad ``tau`` / ``eps``, ``out`` of the wrong shape or dtype,
        ``cells`` out of range or without ``out``.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.exploration import exploration_fields
    >>> e = np.array([[0.0, 0.05], [0.3, np.log(2)]])
    >>> phi, zeta = exploration_fields(e, tau=0.1, eps_phi=1e-3, eps_zeta=1e-2)
    >>> phi.tolist(), zeta.round(4).tolist()
    ([[0.001, 0.001], [0.3, 0.6931471805599453]], [[0.01, 0.01], [0.3, 0.6931]])
    """
    e = np.asarray(entropy)
    if not np.issubdtype(e.dtype, np.floating) and not np.issubdtype(e.dtype, np.integer):
        raise ValueError(f"entropy must be a float array, got dtype {e.dtype}")
    e = np.ascontiguousarray(e, np.float64)
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0.0):
        raise ValueError(f"tau must be a finite number > 0, got {tau!r}")
    eps_phi = _positive("eps_phi", eps_phi)
    eps_zeta = _positive("eps_zeta", eps_zeta)
    flat = e.reshape(-1)
    if cells is not None:
        if out is None:
            raise ValueError("cells: an incremental update needs out=(phi, zeta)")
        idx = np.ascontiguousarray(cells, np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= flat.size):
            raise ValueError(f"cells must be flat indices in [0, {flat.size})")
        _check_entropy(flat[idx])
    else:
        _check_entropy(flat)
    if out is None:
        phi = np.empty(e.shape, np.float64)
        zeta = np.empty(e.shape, np.float64)
    else:
        try:
            phi, zeta = out
        except (TypeError, ValueError):
            raise ValueError("out must be a pair (phi, zeta)") from None
        for name, a in (("phi", phi), ("zeta", zeta)):
            if (not isinstance(a, np.ndarray) or a.shape != e.shape or a.dtype != np.float64
                    or not a.flags.c_contiguous or not a.flags.writeable):
                raise ValueError(f"out: {name} must be a writeable C-contiguous float64 array "
                                 f"of shape {e.shape}")
    if cells is not None:
        _fields_at(flat, idx, tau, eps_phi, eps_zeta, phi.reshape(-1), zeta.reshape(-1))
    else:
        _fields_all(flat, tau, eps_phi, eps_zeta, phi.reshape(-1), zeta.reshape(-1))
    return phi, zeta


@numba.njit(cache=True, nogil=True)
def _observed(ent, occ, scale, tau, eps_phi, eps_zeta, thr, e, phi, zeta, blocked):  # pragma: no cover - jit
    nx, ny = ent.shape
    for i in range(nx):
        for j in range(ny):
            x = ent[i, j]
            if not x >= 0.0:  # negative or NaN
                return i * ny + j
            v = np.float64(x) * scale
            f = i * ny + j
            e[f] = v
            _eq10(v, tau, eps_phi, eps_zeta, phi, zeta, f)
            blocked[f] = occ[i, j] > thr
    return -1


def observed_fields(entropy: np.ndarray, occupancy: np.ndarray, tau: float = TAU,
                    eps_phi: float = EPS_PHI, eps_zeta: float = EPS_ZETA,
                    occupied_threshold: float = OCCUPIED_THRESHOLD,
                    entropy_scale: float = math.log(2.0)):
    """Eq. 10 and the blocking rule from the maps as the team observes them, in one pass.

    ``entropy`` is a grid of entropy in units of ``entropy_scale`` nats (the observation's
    ``entropy / ln 2``), ``occupancy`` a grid of ``p(occupied)``: float32 or float64 grids of
    one shape, any strides (e.g. channels of a channel-last image).  Returns flat
    (row-major) arrays: the entropy in nats ``e = entropy * entropy_scale`` (float64),
    ``phi`` and ``zeta`` of :func:`exploration_fields` for it, and ``blocked = occupancy >
    occupied_threshold`` (compared in the maps' own precision, as numpy compares an array
    with a Python float).  The same values as those functions give, bit for bit.

    Raises
    ------
    ValueError
        Maps of different shapes, not 2-D, not float32 / float64, or a negative or NaN
        entropy; bad ``tau`` / ``eps``.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.exploration import observed_fields
    >>> ent = np.array([[0.0, 1.0]], np.float32); occ = np.array([[0.1, 0.9]], np.float32)
    >>> e, phi, zeta, blocked = observed_fields(ent, occ, tau=0.1, eps_phi=1e-3, eps_zeta=1e-2)
    >>> phi.tolist(), blocked.tolist()
    ([0.001, 0.6931471805599453], [False, True])
    """
    ent, occ = np.asarray(entropy), np.asarray(occupancy)
    if ent.ndim != 2 or ent.shape != occ.shape:
        raise ValueError(f"entropy and occupancy must be grids of one shape, got {ent.shape} and {occ.shape}")
    if ent.dtype not in (np.float32, np.float64) or occ.dtype not in (np.float32, np.float64):
        raise ValueError(f"entropy and occupancy must be float32 or float64 arrays, got {ent.dtype} and {occ.dtype}")
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0.0):
        raise ValueError(f"tau must be a finite number > 0, got {tau!r}")
    eps_phi = _positive("eps_phi", eps_phi)
    eps_zeta = _positive("eps_zeta", eps_zeta)
    n = ent.size
    e, phi, zeta = np.empty(n), np.empty(n), np.empty(n)
    blocked = np.empty(n, dtype=bool)
    bad = _observed(ent, occ, float(entropy_scale), tau, eps_phi, eps_zeta,
                    occ.dtype.type(occupied_threshold), e, phi, zeta, blocked)
    if bad >= 0:
        value = float(ent.reshape(-1)[bad])
        raise ValueError("entropy must not contain NaN" if value != value else "entropy must be >= 0")
    return e, phi, zeta, blocked


def explored_fraction(entropy: Any, truth_free: Any, tau: float = TAU) -> float:
    """Fraction of the truly free (reachable) cells whose entropy is below ``tau``.

    Parameters
    ----------
    entropy : array_like of float
        Entropy per cell, nats (no NaN).
    truth_free : array_like of bool
        Ground truth (the caller's, e.g. the env's): the free, reachable cells to score;
        same shape as ``entropy``.
    tau : float
        Explored threshold (default 0.1).

    Returns
    -------
    float
        In [0, 1]; 0.0 if ``truth_free`` has no cell.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.exploration import explored_fraction
    >>> explored_fraction([[0.0, 0.5], [0.01, 0.0]], [[True, True], [True, False]], tau=0.1)
    0.6666666666666666
    """
    e = np.asarray(entropy, dtype=np.float64)
    t = np.asarray(truth_free)
    if t.dtype != np.bool_:
        raise ValueError(f"truth_free must be a bool array, got dtype {t.dtype}")
    if t.shape != e.shape:
        raise ValueError(f"truth_free has shape {t.shape}, entropy {e.shape}")
    if np.isnan(e).any():
        raise ValueError("entropy must not contain NaN")
    if (e < 0).any():
        raise ValueError("entropy must be >= 0")
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0.0):
        raise ValueError(f"tau must be a finite number > 0, got {tau!r}")
    n = int(t.sum())
    if n == 0:
        return 0.0
    return int((t & (e < tau)).sum()) / n


def power_offsets(radii: Any, zeta_scale: float = EPS_ZETA) -> np.ndarray:
    """Power-cell offsets ``c_k = zeta_scale * (R_max**2 - R_k**2)`` for a heterogeneous team.

    The geodesic power distance is ``d(x, p_k)**2 + c_k`` with ``d`` measured in the
    ``zeta``-weighted metric, where explored space has ``zeta = eps_zeta``: a sensor radius
    ``R_k`` (metres of floor) is ``sqrt(eps_zeta) * R_k`` long in that metric, so the offsets
    are squared metric lengths, the paper's ``-R_k**2`` scaled by ``zeta_scale`` (default
    ``EPS_ZETA``; 1 for the unweighted plane).  They are shifted by ``zeta_scale * R_max**2``
    so that every ``c_k >= 0`` and ``H > 0`` (a common shift changes no cell and no
    gradient; rewards divide by ``H_0``).

    Parameters
    ----------
    radii : array_like of float
        Sensor radii ``R_k`` (metres, finite, >= 0), one per robot.
    zeta_scale : float
        The metric weight the radii are measured in (> 0).

    Returns
    -------
    numpy.ndarray of float64, shape (n_robots,)

    Examples
    --------
    >>> from coverage_env.exploration import power_offsets
    >>> power_offsets([1.0, 2.0], zeta_scale=0.01).tolist()
    [0.03, 0.0]
    """
    r = np.asarray(radii, dtype=np.float64)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"radii must be 1-D (one per robot), got shape {r.shape}")
    if not np.isfinite(r).all() or (r < 0).any():
        raise ValueError("radii must be finite and >= 0")
    zeta_scale = _positive("zeta_scale", zeta_scale)
    return zeta_scale * (r.max() ** 2 - r * r)
