"""The generalised (geodesic) Lloyd controller for point robots.

Each robot descends the coverage functional ``H`` along its steepest-descent direction
(the paper's eq. 7; eq. 9 in the isotropic case), normalised by its cell's mass:

.. math::  u_k = \\kappa \\, \\frac{\\sum_{q \\in V_k} d(q, p_k)\\, z_{q,p_k}\\, \\phi(q)\\, dA(q)}
                                 {\\sum_{q \\in V_k} \\phi(q)\\, dA(q)}
               = -\\kappa \\, \\frac{\\eta(p_k)^{-1} \\, \\partial H / \\partial p_k}{2 M_k},

so gain ``kappa = 1`` is exactly a Lloyd step (move to the centroid) in flat space.

Robots move continuously in the chart (wrapped across periodic axes and over sphere
poles); the graph search starts from their cells.  A step is accepted only if it lowers
``H`` (otherwise the step is halved, up to ``max_halvings`` times), so ``H`` decreases
strictly and the iteration cannot cycle between vertices; it stops when every robot's
step is shorter than ``tol``, or when no shorter step lowers ``H`` (a stall: the
gradient is below the grid's resolution).  ``polish=True`` then finishes with a small
local search that moves single robots by one cell while that lowers ``H``.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry import GridSpace, lloyd
>>> space = GridSpace.plane(np.ones((60, 60), bool), cell_size=1 / 60)
>>> res = lloyd(space, [[0.1, 0.1], [0.2, 0.15], [0.15, 0.3], [0.3, 0.2]])
>>> bool(res.converged and res.H[-1] < res.H[0])
True
>>> cvt = [0.25, 0.25, 0.75, 0.75]                     # the 2 x 2 centroidal grid
>>> bool(np.abs(np.sort(res.positions[:, 0]) - cvt).max() < 0.02)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .coverage import CellMoments, cell_moments, check_density
from .space import GridSpace
from .voronoi import Tessellation, geodesic_voronoi, validate_sites

__all__ = ["LloydResult", "lloyd", "lloyd_velocity", "move_robots"]


@dataclass(frozen=True)
class LloydResult:
    """Outcome of :func:`lloyd`.

    Attributes
    ----------
    positions : ndarray, shape (n, 2)
        Final robot positions (chart coordinates).
    H : ndarray, shape (T + 1,)
        Coverage functional after each accepted step (``H[0]`` at the start).
    trajectory : ndarray, shape (T + 1, n, 2)
        Positions after each accepted step.
    converged : bool
        True when the iteration stopped because steps fell below ``tol`` or could not lower
        ``H`` any more; False when it ran out of ``steps``.
    reason : str
        ``"tolerance"``, ``"stalled"`` or ``"max_steps"``.
    iterations : int
        Gradient steps attempted.
    polish_moves : int
        Single-cell moves accepted by the final local search.
    tessellation : Tessellation
        The tessellation at the final positions.
    """

    positions: np.ndarray
    H: np.ndarray
    trajectory: np.ndarray
    converged: bool
    reason: str
    iterations: int
    polish_moves: int
    tessellation: Tessellation


def lloyd_velocity(
    space: GridSpace, tess: Tessellation, density=None, gain: float = 1.0,
    moments: CellMoments | None = None,
) -> np.ndarray:
    """Mass-normalised steepest-descent velocity of each robot, shape (n, 2), chart units.

    ``gain * moment_k / mass_k``; zero for a robot whose cell has no mass.
    """
    m = moments if moments is not None else cell_moments(space, tess, density)
    u = np.zeros_like(m.moment)
    ok = m.mass > 0
    u[ok] = gain * m.moment[ok] / m.mass[ok, None]
    return u


def move_robots(space: GridSpace, positions: np.ndarray, steps: np.ndarray, max_halvings: int = 8) -> np.ndarray:
    """Move each robot by its chart step, halving a step that would leave free space."""
    out = positions.copy()
    for k in range(positions.shape[0]):
        s = steps[k].copy()
        for _ in range(max_halvings + 1):
            cand = space.wrap(positions[k] + s)
            if space.is_free(cand)[0]:
                out[k] = cand
                break
            s *= 0.5
    # robots must stay distinct points
    if np.unique(out, axis=0).shape[0] < out.shape[0]:
        return positions.copy()
    return out


def _metric_norm(tess: Tessellation, v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ki,kij,kj->k", v, tess.site_metric, v))


def lloyd(
    space: GridSpace,
    sites,
    density=None,
    offsets=None,
    steps: int = 500,
    gain: float = 1.0,
    tol: float | None = None,
    *,
    direction: str | None = None,
    polish: bool = True,
    max_halvings: int = 6,
    progress: bool = False,
) -> LloydResult:
    """Generalised continuous-time Lloyd descent of ``H`` for point robots.

    Parameters
    ----------
    space : GridSpace
    sites : array_like, shape (n, 2)
        Initial robot positions (chart coordinates, in free cells).
    density : array_like, optional
        ``phi`` per vertex (default 1).
    offsets : array_like, shape (n,), optional
        Power offsets ``c_k`` (heterogeneous sensors).
    steps : int
        Maximum number of gradient steps.
    gain : float
        ``kappa``; 1 is a Lloyd step in flat space.
    tol : float, optional
        Stop when every robot's step is shorter than this (metric length); default a tenth
        of the grid's typical edge length.
    direction : {"path_average", "first_edge"}, optional
        Direction mode of the tessellation (default the space's).
    polish : bool
        Finish with a single-cell local search on ``H``.
    max_halvings : int
        Step halvings tried before a step counts as stalled.
    progress : bool
        Show a progress bar.

    Returns
    -------
    LloydResult
    """
    if steps < 0:
        raise ValueError(f"steps must be non-negative, got {steps}")
    if not np.isfinite(gain) or gain <= 0:
        raise ValueError(f"gain must be positive, got {gain}")
    p = validate_sites(space, sites)
    phi = check_density(space, density)
    if tol is None:
        axis = space.costs[:, :4]
        tol = 0.1 * float(np.median(axis[np.isfinite(axis)]))

    def evaluate(pos):
        t = geodesic_voronoi(space, pos, offsets, direction=direction)
        return t, cell_moments(space, t, phi)

    tess, mom = evaluate(p)
    H = [mom.H]
    traj = [p.copy()]
    reason = "max_steps"
    it = 0
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, desc="lloyd", unit="step", leave=False)
    try:
        for it in range(1, steps + 1):
            u = lloyd_velocity(space, tess, gain=gain, moments=mom)
            if np.max(_metric_norm(tess, u)) < tol:
                reason = "tolerance"
                break
            alpha = 1.0
            accepted = False
            for _ in range(max_halvings + 1):
                cand = move_robots(space, p, alpha * u)
                if not np.array_equal(cand, p):
                    t2, m2 = evaluate(cand)
                    if m2.H < mom.H - 1e-13 * abs(mom.H):
                        accepted = True
                        break
                alpha *= 0.5
            if bar is not None:
                bar.update(1)
                bar.set_postfix(H=f"{mom.H:.6g}")
            if not accepted:
                reason = "stalled"
                break
            p, tess, mom = cand, t2, m2
            H.append(mom.H)
            traj.append(p.copy())
    finally:
        if bar is not None:
            bar.close()

    moves = 0
    if polish:
        h = space.spacing
        dirs = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)], float)
        for _ in range(50):
            improved = False
            for k in range(p.shape[0]):
                for dv in dirs:
                    step = np.zeros_like(p)
                    step[k] = dv * h
                    cand = move_robots(space, p, step, max_halvings=0)
                    if np.array_equal(cand, p):
                        continue
                    t2, m2 = evaluate(cand)
                    if m2.H < mom.H - 1e-13 * abs(mom.H):
                        p, tess, mom = cand, t2, m2
                        H.append(mom.H)
                        traj.append(p.copy())
                        moves += 1
                        improved = True
                        break
            if not improved:
                break

    return LloydResult(
        positions=p, H=np.asarray(H), trajectory=np.asarray(traj),
        converged=reason != "max_steps", reason=reason, iterations=it,
        polish_moves=moves, tessellation=tess,
    )
