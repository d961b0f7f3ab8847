"""Reproduce the paper's Figs. 4-7 (Bhattacharya, Ghrist, Kumar 2012) as PNG images.

Run ``python -m coverage_env.figures [--out DIR] [--quick]``.  It runs the generalised
(geodesic) Lloyd controller of :mod:`coverage_env.geometry` on the paper's four scenes,
draws one figure each and prints a short report of the numbers behind it:

- ``fig4_lshape.png`` -- the L-shaped obstacle (200 x 200 map, 3 robots): geodesic Lloyd
  next to the straight-line (Cortes et al.) Lloyd from the same start.  The straight-line
  centroid of a non-convex cell can fall inside the obstacle, and a robot driving towards it
  is stopped against the wall.
- ``fig5_sphere_patch.png`` -- a patch of the unit sphere in the chart ``x`` = polar angle,
  ``y`` = longitude, over the volume element ``sqrt(det eta) = sin x``: the symmetric
  (longitude) split and the latitude split of 2 robots, with the positions a flat-chart
  computation gives as hollow markers (the true centroids sit nearer the equator).
- ``fig6_sphere.png`` -- the whole sphere with 4 robots: the chart and a 3-D view; the
  converged robots form a regular tetrahedron (pairwise angles near 109.47 degrees).
- ``fig7_torus.png`` -- a torus with a disc obstacle and 5 robots: the chart and a 3-D view;
  one cell is not simply connected (Euler characteristic 0).

The scenes (start positions, grids, seeds) are those of ``tests/test_geometry_lloyd.py``.
``--quick`` uses smaller grids (a test runs it in a few seconds).  Figures are drawn with
matplotlib's Agg canvas only (no GUI, no global pyplot state); matplotlib is imported here
and nowhere in the geometry layer.

Examples
--------
>>> from coverage_env.figures import main
>>> report = main(["--quick", "--out", "/tmp/figs"])            # doctest: +SKIP
>>> report["fig6"]["max_angle_error_deg"] < 2                   # doctest: +SKIP
True
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from coverage_env.geometry import (
    GridSpace,
    coverage_functional,
    euclidean_lloyd,
    euclidean_voronoi,
    geodesic_voronoi,
    lloyd,
)
from coverage_env.geometry.topology import euler_characteristic

__all__ = ["main", "boundary_segments", "FULL", "QUICK", "Config"]

# ------------------------------------------------------------------ scenes (as in the tests)
LSHAPE_START = np.array([[1.0, 9.0], [2.0, 8.5], [1.5, 8.0]])
PATCH_LO, PATCH_HI = np.pi / 16, 3 * np.pi / 4
PATCH_STARTS = {
    "symmetric": np.array([[0.42, 0.40], [0.42, 0.50]]),  # splits by longitude
    "latitude": np.array([[0.42, 0.45], [0.45, 0.42]]),  # splits by latitude
}
SPHERE_START = np.array([[1.0, 0.5], [1.3, 1.0], [1.8, 0.7], [1.5, 1.6]])
TETRA_DEG = float(np.degrees(np.arccos(-1.0 / 3.0)))  # 109.47
TORUS_R, TORUS_r = 2.0, 1.0
TORUS_SEEDS = range(4)
TORUS_ROBOTS = 5
TORUS_OBSTACLE_RADIUS = 0.5  # chart radius of the disc at (x, y) = (0, pi): the outer equator

DPI = 150


@dataclass(frozen=True)
class Config:
    """Grid sizes of one run (cells along the chart's x and y)."""

    patch_shape: tuple[int, int]
    sphere_shape: tuple[int, int]
    torus_shape: tuple[int, int]
    surface_faces: int  # about this many faces along the long axis of a 3-D surface
    label: str


FULL = Config((200, 200), (300, 600), (200, 400), 300, "full")
QUICK = Config((100, 100), (150, 300), (100, 200), 120, "quick")


# ------------------------------------------------------------------ numerics helpers
def _sphere_xyz(p: np.ndarray, radius: float = 1.0) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    x, y = p[..., 0], p[..., 1]
    return radius * np.stack([np.sin(x) * np.cos(y), np.sin(x) * np.sin(y), np.cos(x)], axis=-1)


def _torus_xyz(p: np.ndarray, R: float = TORUS_R, r: float = TORUS_r, lift: float = 0.0) -> np.ndarray:
    """Embedding of the torus chart; ``lift`` moves the point along the outward normal."""
    p = np.asarray(p, dtype=float)
    x, y = p[..., 0], p[..., 1]
    rr = r + lift
    return np.stack([(R + rr * np.cos(x)) * np.cos(y), (R + rr * np.cos(x)) * np.sin(y), rr * np.sin(x)], -1)


def _torus_normal(p: np.ndarray) -> np.ndarray:
    x, y = p[..., 0], p[..., 1]
    return np.stack([np.cos(x) * np.cos(y), np.cos(x) * np.sin(y), np.sin(x)], -1)


def _pairwise_angles_deg(p: np.ndarray) -> np.ndarray:
    v = _sphere_xyz(p)
    g = np.clip(v @ v.T, -1.0, 1.0)
    iu = np.triu_indices(len(p), 1)
    return np.sort(np.degrees(np.arccos(g[iu])))


def _great_circle_cell_areas(sites: np.ndarray, m: int = 600) -> np.ndarray:
    """True areas of the exact great-circle Voronoi cells of the patch (midpoint quadrature)."""
    xs = PATCH_LO + (np.arange(m) + 0.5) * (PATCH_HI - PATCH_LO) / m
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    q = _sphere_xyz(np.stack([X, Y], -1))
    d = np.stack([np.arccos(np.clip(q @ _sphere_xyz(s), -1, 1)) for s in sites])
    dA = np.sin(X) * ((PATCH_HI - PATCH_LO) / m) ** 2
    own = d.argmin(axis=0)
    return np.array([dA[own == k].sum() for k in range(len(sites))])


def _torus_free(shape: tuple[int, int]) -> np.ndarray:
    x = (np.arange(shape[0]) + 0.5) * 2 * np.pi / shape[0]
    y = (np.arange(shape[1]) + 0.5) * 2 * np.pi / shape[1]
    X, Y = np.meshgrid(x, y, indexing="ij")
    dx = (X + np.pi) % (2 * np.pi) - np.pi
    return ~(dx**2 + (Y - np.pi) ** 2 < TORUS_OBSTACLE_RADIUS**2)


def _lshape_space() -> GridSpace:
    from coverage_env.maps import load_map

    m = load_map("lshape")
    return GridSpace.plane(m.free, cell_size=m.resolution, origin=m.origin[:2])


def _straight_line_H(space: GridSpace, sites: np.ndarray) -> float:
    """The straight-line Lloyd's own objective: sum over straight-line cells of |q - p|^2 dA."""
    own = euclidean_voronoi(space, sites)
    d2 = np.sum((space.coords - sites[own]) ** 2, axis=1)
    return float(np.sum(d2 * space.volume))


def boundary_segments(owner_grid: np.ndarray, lower, spacing) -> np.ndarray:
    """Cell-edge segments between grid cells owned by different robots, shape (M, 2, 2).

    ``owner_grid`` is ``space.to_grid(tess.owner, fill=-1)``; edges that touch a ``-1``
    cell (obstacle or unreachable) are left out, as are edges on the chart's border (the
    seam of a periodic axis).  Coordinates are chart ``(x, y)``.

    Examples
    --------
    >>> g = np.array([[0, 0], [1, 1]])
    >>> boundary_segments(g, (0, 0), (1, 1)).tolist()
    [[[1.0, 0.0], [1.0, 1.0]], [[1.0, 1.0], [1.0, 2.0]]]
    """
    g = np.asarray(owner_grid)
    lower = np.asarray(lower, float)
    h = np.asarray(spacing, float)
    segs = []
    # between (i, j) and (i + 1, j): the line x = lower_x + (i + 1) h_x
    a, b = g[:-1, :], g[1:, :]
    i, j = np.nonzero((a != b) & (a >= 0) & (b >= 0))
    x = lower[0] + (i + 1) * h[0]
    y0 = lower[1] + j * h[1]
    segs.append(np.stack([np.stack([x, y0], -1), np.stack([x, y0 + h[1]], -1)], 1))
    # between (i, j) and (i, j + 1): the line y = lower_y + (j + 1) h_y
    a, b = g[:, :-1], g[:, 1:]
    i, j = np.nonzero((a != b) & (a >= 0) & (b >= 0))
    y = lower[1] + (j + 1) * h[1]
    x0 = lower[0] + i * h[0]
    segs.append(np.stack([np.stack([x0, y], -1), np.stack([x0 + h[0], y], -1)], 1))
    return np.concatenate(segs, axis=0).astype(float)


def _unwrap_path(path: np.ndarray, space: GridSpace, n_sub: int = 1) -> list[np.ndarray]:
    """Split a chart trajectory into pieces that do not jump across a periodic seam.

    Consecutive points are joined along the short way round (``chart_delta``); a piece
    leaving the chart ends there and the next one starts on the opposite side.
    ``n_sub`` subdivides each step (for smooth curves on a 3-D surface).
    """
    path = np.asarray(path, float)
    if len(path) == 1:
        return [path]
    cur = path[0].copy()
    pts = [cur.copy()]
    for a, b in zip(path[:-1], path[1:]):
        d = space.chart_delta(a, b)
        for t in np.linspace(0, 1, n_sub + 1)[1:]:
            pts.append(cur + t * d)
        cur = cur + d
    pts = np.array(pts)
    # pts is continuous (may leave the chart); wrap and cut where the wrapped copy jumps
    wrapped = space.wrap(pts)
    pieces, cur = [], [wrapped[0]]
    for k in range(1, len(pts)):
        if np.allclose(wrapped[k] - wrapped[k - 1], pts[k] - pts[k - 1], atol=1e-9):
            cur.append(wrapped[k])
        else:
            # end this piece at the unwrapped point (outside the chart; clipped by the axes)
            cur.append(wrapped[k - 1] + (pts[k] - pts[k - 1]))
            pieces.append(np.array(cur))
            cur = [wrapped[k] - (pts[k] - pts[k - 1]), wrapped[k]]
    pieces.append(np.array(cur))
    return pieces


# ------------------------------------------------------------------ matplotlib helpers
def _mpl():
    """Import matplotlib lazily, Agg canvas only (never pyplot)."""
    import matplotlib

    from matplotlib.figure import Figure
    from matplotlib import colors as mcolors
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)

    return matplotlib, Figure, mcolors, LineCollection


def _robot_colors(n: int) -> list:
    matplotlib, _, mcolors, _ = _mpl()
    base = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
    return [mcolors.to_rgb(base[k % len(base)]) for k in range(n)]


def _volume_cmap(bad: str | None = None):
    """A pale warm-grey sequential colormap for the volume element (robot colours stay legible)."""
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list("volume", ["#fffef9", "#ece8db", "#c6bfad"])
    return cmap if bad is None else cmap.with_extremes(bad=bad)


def _light_from(view: np.ndarray):
    """A matplotlib LightSource shining along ``view`` (from the viewer, a little above)."""
    from matplotlib.colors import LightSource

    v = view / np.linalg.norm(view)
    return LightSource(azdeg=90.0 - np.degrees(np.arctan2(v[1], v[0])), altdeg=np.degrees(np.arcsin(v[2])))


def _pale(c, amount: float = 0.75):
    c = np.asarray(c, float)
    return tuple(c + (1 - c) * amount)


def _draw_boundaries(ax, owner_grid, space, swap=False, color="k", lw=1.2, zorder=3):
    _, _, _, LineCollection = _mpl()
    segs = boundary_segments(owner_grid, space.lower, space.spacing)
    if swap:
        segs = segs[..., ::-1]
    ax.add_collection(LineCollection(segs, colors=color, linewidths=lw, zorder=zorder, capstyle="projecting"))


def _draw_paths(ax, traj, space, colors, swap=False, lw=1.8, start_marker="s", zorder=5):
    """Trajectories (robot colour), start markers (hollow) and final markers (filled)."""
    sl = (slice(None, None, -1) if swap else slice(None))
    for k in range(traj.shape[1]):
        for piece in _unwrap_path(traj[:, k], space):
            pc = piece[:, sl]
            ax.plot(pc[:, 0], pc[:, 1], "-", color=colors[k], lw=lw, zorder=zorder, solid_capstyle="round")
        s = traj[0, k][sl]
        e = traj[-1, k][sl]
        ax.plot(*s, start_marker, ms=7, mfc="white", mec=colors[k], mew=1.8, zorder=zorder + 1)
        ax.plot(*e, "o", ms=9, mfc=colors[k], mec="k", mew=1.0, zorder=zorder + 2)


def _label_robots(ax, pts, colors, xlim, ylim, labels=None):
    """Number each robot next to its final marker, on the side facing the middle of the axes."""
    for k, (px, py) in enumerate(pts):
        text = str(k + 1) if labels is None else labels[k]
        right = px < xlim[0] + 0.85 * (xlim[1] - xlim[0])
        up = (py - ylim[0]) / (ylim[1] - ylim[0]) < 0.9
        a = ax.annotate(text, (px, py), xytext=(7 if right else -7, 5 if up else -5), textcoords="offset points",
                        ha="left" if right else "right", va="bottom" if up else "top", fontsize=10,
                        fontweight="bold", color=colors[k], zorder=9)
        a.set_in_layout(False)


def _legend_handles(entries):
    from matplotlib.lines import Line2D

    return [Line2D([], [], **kw, label=label) for label, kw in entries]


def _view_vector(elev: float, azim: float) -> np.ndarray:
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _elev_azim(v: np.ndarray) -> tuple[float, float]:
    v = v / np.linalg.norm(v)
    return float(np.degrees(np.arcsin(v[2]))), float(np.degrees(np.arctan2(v[1], v[0])))


def _subsample_owner(owner_grid: np.ndarray, target: int) -> tuple[np.ndarray, int]:
    stride = max(1, int(round(max(owner_grid.shape) / target)))
    return owner_grid[stride // 2 :: stride, stride // 2 :: stride], stride


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


# ------------------------------------------------------------------ Fig. 4: L-shape
def fig4_lshape(out: Path, cfg: Config, progress=None) -> dict:
    _, Figure, _, _ = _mpl()
    s = _lshape_space()
    start = LSHAPE_START
    geo = lloyd(s, start, progress=progress is not None)
    euc = euclidean_lloyd(s, start)
    H_geo = float(geo.H[-1])
    H_euc = coverage_functional(s, geodesic_voronoi(s, euc.positions))
    bad_centroid = ~euc.centroid_free  # (T, n)
    blocked_final = euc.blocked[-1] if len(euc.blocked) else np.zeros(len(start), bool)
    # robots in contact with an obstacle at the end: blocked on their last step
    rep = {
        "grid": list(s.shape),
        "geodesic": {
            "H_final": H_geo,
            "H_start": float(geo.H[0]),
            "iterations": int(geo.iterations),
            "polish_moves": int(geo.polish_moves),
            "reason": geo.reason,
            "converged": bool(geo.converged),
            "positions": geo.positions.round(4).tolist(),
            "always_in_free_space": bool(s.is_free(geo.trajectory.reshape(-1, 2)).all()),
        },
        "euclidean": {
            "H_final": float(H_euc),  # the coverage functional (geodesic distances) at its final positions
            "H_final_straight_line": _straight_line_H(s, euc.positions),
            "iterations": int(len(euc.trajectory) - 1),
            "converged": bool(euc.converged),
            "positions": euc.positions.round(4).tolist(),
            "centroid_in_obstacle": bool(bad_centroid.any()),
            "centroid_in_obstacle_robots": sorted({int(k) for k in np.nonzero(bad_centroid)[1]}),
            "centroid_in_obstacle_steps": int(bad_centroid.any(axis=1).sum()),
            "blocked": bool(euc.blocked.any()),
            "blocked_at_end_robots": [int(k) for k in np.flatnonzero(blocked_final)],
            "blocked_steps_per_robot": euc.blocked.sum(axis=0).astype(int).tolist(),
        },
    }
    rep["H_ratio_geodesic_over_euclidean"] = H_geo / H_euc

    colors = _robot_colors(len(start))
    fig = Figure(figsize=(12.4, 6.0), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    ext = (s.lower[0], s.upper[0], s.lower[1], s.upper[1])
    obst = np.where(s.free, np.nan, 1.0)
    owners = {
        "geo": s.to_grid(geo.tessellation.owner, fill=-1),
        "euc": s.to_grid(euclidean_voronoi(s, euc.positions), fill=-1),
    }
    from matplotlib.colors import ListedColormap

    for ax, key, traj, title in (
        (axes[0], "geo", geo.trajectory,
         f"geodesic Lloyd (geodesic Voronoi cells): H = {H_geo:.0f}\n"
         f"{geo.iterations} iterations + {geo.polish_moves} single-cell moves, every robot in free space"),
        (axes[1], "euc", euc.trajectory,
         f"Euclidean Lloyd (straight-line Voronoi cells): H = {H_euc:.0f}\n"
         f"{len(euc.trajectory) - 1} steps; " + (
             f"robot(s) {', '.join(str(k + 1) for k in np.flatnonzero(blocked_final))} stuck against the obstacle"
             if blocked_final.any() else "no robot stuck at the end")),
    ):
        g = owners[key]
        tint = np.where(g >= 0, g, np.nan)
        ax.imshow(tint.T, origin="lower", extent=ext, cmap=ListedColormap([_pale(c, 0.8) for c in colors]),
                  vmin=-0.5, vmax=len(colors) - 0.5, interpolation="nearest", zorder=0)
        ax.imshow(obst.T, origin="lower", extent=ext, cmap=ListedColormap(["#303030"]), interpolation="nearest",
                  zorder=1)
        _draw_boundaries(ax, g, s)
        _draw_paths(ax, traj, s, colors)
        _label_robots(ax, traj[-1], colors, ext[:2], ext[2:])
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_title(title, fontsize=11)
    axes[0].set_ylabel("y (m)")
    # the straight-line centroids that fell inside the obstacle, and the robots that got stuck
    ax = axes[1]
    for t, k in zip(*np.nonzero(bad_centroid)):
        c = euc.centroids[t, k]
        p = euc.trajectory[t, k]
        ax.plot([p[0], c[0]], [p[1], c[1]], ":", color=colors[k], lw=1.5, zorder=6)
        ax.plot(*c, "X", ms=11, mfc="yellow", mec="k", mew=1.0, zorder=8)
    for k in np.flatnonzero(blocked_final):
        ax.plot(*euc.positions[k], "o", ms=17, mfc="none", mec="gold", mew=2.2, zorder=7)
    if bad_centroid.any():
        t, k = [int(v[0]) for v in np.nonzero(bad_centroid)]
        c = euc.centroids[t, k]
        ax.annotate("centroid inside\nthe obstacle", xy=c, xytext=(c[0] + 1.1, c[1] + 0.4),
                    color="white", fontsize=10, ha="left", va="center", zorder=9,
                    arrowprops=dict(arrowstyle="->", color="white", lw=1.2))
    handles = _legend_handles([
        ("start", dict(marker="s", ls="", ms=7, mfc="white", mec="k", mew=1.5)),
        ("final", dict(marker="o", ls="", ms=9, mfc="0.5", mec="k")),
        ("trajectory", dict(color="0.3", lw=1.8)),
        ("cell boundary", dict(color="k", lw=1.2)),
        ("obstacle", dict(marker="s", ls="", ms=10, mfc="#303030", mec="#303030")),
        ("straight-line centroid inside the obstacle", dict(marker="X", ls="", ms=10, mfc="yellow", mec="k")),
        ("robot blocked by the obstacle", dict(marker="o", ls="", ms=13, mfc="none", mec="gold", mew=2)),
    ])
    fig.legend(handles=handles, loc="outside lower center", ncol=7, fontsize=9.5, frameon=False)
    fig.suptitle(f"Fig. 4  L-shaped obstacle ({s.shape[0]} x {s.shape[1]} grid, {100 * s.spacing[0]:g} cm cells), 3 robots from the "
                 "same start; H = coverage functional with geodesic distances", fontsize=12.5)
    _save(fig, out / "fig4_lshape.png")
    return rep


# ------------------------------------------------------------------ Fig. 5: sphere patch
def fig5_sphere_patch(out: Path, cfg: Config, progress=None) -> dict:
    _, Figure, _, _ = _mpl()
    shape = cfg.patch_shape
    curved = GridSpace.sphere_patch(shape=shape)
    flat = GridSpace.from_metric(np.eye(2), (PATCH_LO, PATCH_LO), (PATCH_HI, PATCH_HI), shape)
    rep = {"grid": list(shape)}
    runs = {}
    for name, start in PATCH_STARTS.items():
        res = lloyd(curved, start, progress=progress is not None)
        res_flat = lloyd(flat, start, progress=progress is not None)
        t = res.tessellation
        true_area = np.bincount(t.owner, weights=curved.volume, minlength=2)
        chart_area = np.bincount(t.owner, minlength=2) * float(np.prod(curved.spacing))
        rep[name] = {
            "H_final": float(res.H[-1]),
            "iterations": int(res.iterations),
            "polish_moves": int(res.polish_moves),
            "reason": res.reason,
            "positions": res.positions.round(4).tolist(),
            "flat_positions": res_flat.positions.round(4).tolist(),
            "flat_H_final": float(res_flat.H[-1]),
            "flat_iterations": int(res_flat.iterations),
            "true_area": true_area.round(5).tolist(),
            "chart_area": chart_area.round(5).tolist(),
            "great_circle_area": _great_circle_cell_areas(res.positions).round(5).tolist(),
            "equator_distance": np.abs(res.positions[:, 0] - np.pi / 2).round(4).tolist(),
            "flat_equator_distance": np.abs(res_flat.positions[:, 0] - np.pi / 2).round(4).tolist(),
        }
        runs[name] = (res, res_flat)
    rep["patch_true_area"] = float(curved.volume.sum())
    rep["patch_chart_area"] = float((PATCH_HI - PATCH_LO) ** 2)

    colors = _robot_colors(2)
    fig = Figure(figsize=(12.4, 5.9), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    ext = (curved.lower[0], curved.upper[0], curved.lower[1], curved.upper[1])
    vol = curved.to_grid(curved.volume / np.prod(curved.spacing))
    for ax, name in zip(axes, PATCH_STARTS):
        res, res_flat = runs[name]
        r = rep[name]
        im = ax.imshow(vol.T, origin="lower", extent=ext, cmap=_volume_cmap(), vmin=0.0, vmax=1.0,
                       interpolation="bilinear", zorder=0)
        ax.axvline(np.pi / 2, color="0.25", ls="--", lw=1.2, zorder=2)
        ax.text(np.pi / 2 + 0.02, ext[3] - 0.04, "equator  x = π/2", rotation=90, va="top", ha="left",
                fontsize=9, color="0.2", zorder=2)
        _draw_boundaries(ax, curved.to_grid(res.tessellation.owner, fill=-1), curved)
        _draw_paths(ax, res.trajectory, curved, colors)
        _label_robots(ax, res.positions, colors, ext[:2], ext[2:])
        for k in range(2):
            ax.plot(*res_flat.positions[k], "D", ms=10, mfc="none", mec=colors[k], mew=2.0, zorder=7)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x  (polar angle, rad)")
        label = "symmetric (longitude) split" if name == "symmetric" else "latitude split"
        ed, fd = r["equator_distance"], r["flat_equator_distance"]
        ax.set_title(
            f"{label}: H = {r['H_final']:.3f}\ntrue areas {r['true_area'][0]:.3f} / {r['true_area'][1]:.3f}, "
            f"chart areas {r['chart_area'][0]:.3f} / {r['chart_area'][1]:.3f}\n"
            f"distance to the equator {ed[0]:.2f} / {ed[1]:.2f} (flat chart {fd[0]:.2f} / {fd[1]:.2f})",
            fontsize=10.5)
    axes[0].set_ylabel("y  (longitude, rad)")
    handles = _legend_handles([
        ("start", dict(marker="s", ls="", ms=7, mfc="white", mec="k", mew=1.5)),
        ("final (true surface area)", dict(marker="o", ls="", ms=9, mfc="0.5", mec="k")),
        ("final of a flat-chart run (chart area)", dict(marker="D", ls="", ms=9, mfc="none", mec="0.3", mew=2)),
        ("trajectory", dict(color="0.3", lw=1.8)),
        ("cell boundary", dict(color="k", lw=1.2)),
        ("equator", dict(color="0.25", lw=1.2, ls="--")),
    ])
    fig.legend(handles=handles, loc="outside lower center", ncol=6, fontsize=9.5, frameon=False)
    cb = fig.colorbar(im, ax=axes, shrink=0.85, pad=0.01)
    cb.set_label("volume element  √det η = sin x")
    fig.suptitle(f"Fig. 5  Sphere patch [π/16, 3π/4]², metric diag(1, sin² x), 2 robots ({shape[0]} x {shape[1]} grid)",
                 fontsize=13)
    _save(fig, out / "fig5_sphere_patch.png")
    return rep


# ------------------------------------------------------------------ Fig. 6: whole sphere
def _sphere_surface(ax, owner_grid, space, colors, target, light=None):
    """Unit sphere coloured by owning robot (caps in grey), one face per subsampled cell."""
    sub, stride = _subsample_owner(owner_grid, target)
    nx, ny = sub.shape
    hx, hy = space.spacing * stride
    xe = np.linspace(0, nx * hx, nx + 1)
    xe[-1] = np.pi
    ye = np.linspace(0, ny * hy, ny + 1)
    ye[-1] = 2 * np.pi
    X, Y = np.meshgrid(xe, ye, indexing="ij")
    P = _sphere_xyz(np.stack([X, Y], -1))
    palette = np.array([_pale(c, 0.35) for c in colors] + [(0.75, 0.75, 0.75)])
    fc = palette[np.where(sub >= 0, sub, len(colors))]
    fc = np.concatenate([fc, np.ones(fc.shape[:2] + (1,))], -1)
    # transposed so that the faces' normals point outwards (the shading needs it)
    P, fc = P.transpose(1, 0, 2), fc.transpose(1, 0, 2)
    ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], facecolors=fc, rstride=1, cstride=1, linewidth=0,
                    antialiased=False, shade=True, lightsource=light, zorder=1)


def _visible_polyline(ax, pts, view, normals, **kw):
    """Plot a 3-D polyline, hiding the parts whose surface normal faces away from the viewer."""
    pts = np.array(pts, float)
    hide = normals @ view < 0.02
    pts[hide] = np.nan
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], **kw)


def fig6_sphere(out: Path, cfg: Config, progress=None) -> dict:
    _, Figure, _, _ = _mpl()
    shape = cfg.sphere_shape
    s = GridSpace.sphere(shape)
    res = lloyd(s, SPHERE_START, progress=progress is not None)
    angles = _pairwise_angles_deg(res.positions)
    rep = {
        "grid": list(shape),
        "connectivity": int(s.connectivity),
        "H_start": float(res.H[0]),
        "H_final": float(res.H[-1]),
        "iterations": int(res.iterations),
        "polish_moves": int(res.polish_moves),
        "reason": res.reason,
        "positions": res.positions.round(4).tolist(),
        "angles_deg": angles.round(3).tolist(),
        "max_angle_error_deg": float(np.abs(angles - TETRA_DEG).max()),
        "cell_true_areas": np.bincount(res.tessellation.owner[res.tessellation.owner >= 0],
                                       weights=s.volume[res.tessellation.owner >= 0], minlength=4).round(4).tolist(),
    }
    colors = _robot_colors(4)
    g = s.to_grid(res.tessellation.owner, fill=-1)
    fig = Figure(figsize=(14.0, 5.4), layout="constrained")
    gs = fig.add_gridspec(1, 2, width_ratios=[1.75, 1.0])
    ax = fig.add_subplot(gs[0, 0])
    # chart: longitude y across, polar angle x down (north pole on top)
    vol = s.to_grid(s.volume / np.prod(s.spacing))
    im = ax.imshow(vol, origin="upper", extent=(0, 2 * np.pi, np.pi, 0), cmap=_volume_cmap(bad="0.45"),
                   vmin=0.0, vmax=1.0, interpolation="bilinear", aspect="equal", zorder=0)
    _draw_boundaries(ax, g, s, swap=True)
    _draw_paths(ax, res.trajectory, s, colors, swap=True)
    _label_robots(ax, res.positions[:, ::-1], colors, (0, 2 * np.pi), (np.pi, 0))
    ax.set_xlim(0, 2 * np.pi)
    ax.set_ylim(np.pi, 0)
    ax.set_xticks(np.arange(5) * np.pi / 2, ["0", "π/2", "π", "3π/2", "2π"])
    ax.set_yticks(np.arange(5) * np.pi / 4, ["0", "π/4", "π/2", "3π/4", "π"])
    ax.set_xlabel("y  (longitude, rad)")
    ax.set_ylabel("x  (polar angle, rad)")
    ax.set_title(f"chart x = polar angle, y = longitude ({shape[0]} x {shape[1]}, {s.connectivity}-connected; "
                 f"dark bands: chopped polar caps)\nH {rep['H_start']:.2f} -> {rep['H_final']:.3f} in "
                 f"{rep['iterations']} iterations + {rep['polish_moves']} single-cell moves", fontsize=10.5)
    cb = fig.colorbar(im, ax=ax, shrink=0.8, pad=0.01)
    cb.set_label("volume element  √det η = sin x")
    handles = _legend_handles([
        ("start", dict(marker="s", ls="", ms=7, mfc="white", mec="k", mew=1.5)),
        ("final", dict(marker="o", ls="", ms=9, mfc="0.5", mec="k")),
        ("trajectory", dict(color="0.3", lw=1.8)),
        ("cell boundary", dict(color="k", lw=1.2)),
        ("tetrahedron edge (3-D)", dict(color="k", lw=0.9, ls="--")),
    ])
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=9.5, frameon=False)

    # 3-D view, looking at the three robots opposite the fourth (the centre of the view is the
    # Voronoi vertex where their three cells meet), tilted a little towards the north
    ax3 = fig.add_subplot(gs[0, 1], projection="3d", computed_zorder=False)
    xyz = _sphere_xyz(res.positions)
    view = -xyz[3] / np.linalg.norm(xyz[3]) + np.array([0.0, 0.0, 0.15])
    view /= np.linalg.norm(view)
    elev, azim = _elev_azim(view)
    ax3.view_init(elev=elev, azim=azim)
    ax3.set_proj_type("ortho")  # the visible half is then exactly the hemisphere facing `view`
    light = view + 0.5 * np.cross(view, [0.0, 0.0, 1.0]) + np.array([0.0, 0.0, 0.4])  # from upper left
    _sphere_surface(ax3, g, s, colors, cfg.surface_faces, _light_from(light))
    for k in range(4):
        for piece in _unwrap_path(res.trajectory[:, k], s, n_sub=8):
            p3 = _sphere_xyz(piece, 1.01)
            _visible_polyline(ax3, p3, view, p3 / np.linalg.norm(p3, axis=-1, keepdims=True), color=colors[k],
                              lw=2.0, zorder=5)
    # tetrahedron edges as great-circle arcs on the surface
    for a in range(4):
        for b in range(a + 1, 4):
            t = np.linspace(0, 1, 100)[:, None]
            arc = (1 - t) * xyz[a] + t * xyz[b]
            arc /= np.linalg.norm(arc, axis=1, keepdims=True)
            _visible_polyline(ax3, 1.01 * arc, view, arc, color="k", lw=1.0, ls="--", zorder=4)
    for k in range(4):
        if xyz[k] @ view > 0.02:
            ax3.scatter(*(1.02 * xyz[k]), s=80, color=colors[k], edgecolors="k", linewidths=1.0,
                        depthshade=False, zorder=7)
            ax3.text(*(1.12 * xyz[k]), str(k + 1), color=colors[k], fontsize=11, fontweight="bold", zorder=8,
                     ha="center", va="center")
    ax3.set_xlim(-1, 1)
    ax3.set_ylim(-1, 1)
    ax3.set_zlim(-1, 1)
    ax3.set_box_aspect((1, 1, 1), zoom=1.45)
    ax3.set_axis_off()
    ax3.set_title("3-D view: cells coloured by robot (robot 4 behind)", fontsize=10.5, y=0.97)
    a = rep["angles_deg"]
    fig.suptitle(f"Fig. 6  Whole sphere, 4 robots: pairwise great-circle angles {min(a):.2f}-{max(a):.2f}° "
                 f"(regular tetrahedron {TETRA_DEG:.2f}°)", fontsize=13)
    _save(fig, out / "fig6_sphere.png")
    return rep


# ------------------------------------------------------------------ Fig. 7: torus
def fig7_torus(out: Path, cfg: Config, progress=None) -> dict:
    _, Figure, _, _ = _mpl()
    shape = cfg.torus_shape
    free = _torus_free(shape)
    s = GridSpace.torus(TORUS_R, TORUS_r, shape, free=free)
    tried = {}
    chosen = None
    for seed in TORUS_SEEDS:
        start = s.coords[np.random.default_rng(seed).choice(s.n_vertices, TORUS_ROBOTS, replace=False)]
        res = lloyd(s, start, polish=False, progress=progress is not None)
        g = s.to_grid(res.tessellation.owner, fill=-1)
        chis = [euler_characteristic(g == k, periodic=s.periodic) for k in range(TORUS_ROBOTS)]
        tried[seed] = (res, g, chis)
        if any(c != 1 for c in chis):
            chosen = seed
            break
    if chosen is None:  # none of the seeds gives such a cell: show the first and say so
        chosen = TORUS_SEEDS[0]
    res, g, chis = tried[chosen]
    odd = [k for k, c in enumerate(chis) if c != 1]
    obst = ~free
    ring = (np.roll(obst, 1, 0) | np.roll(obst, -1, 0) | np.roll(obst, 1, 1) | np.roll(obst, -1, 1)) & free
    kinds = {}
    for k in odd:
        m = g == k
        if np.all(g[ring] == k):
            kinds[k] = "surrounds the obstacle"
        elif m.any(axis=1).all():
            kinds[k] = "a band around the tube"
        elif m.any(axis=0).all():
            kinds[k] = "a band around the axis"
        else:
            kinds[k] = "an annulus"
    rep = {
        "grid": list(shape),
        "seed": int(chosen),
        "seeds_tried": {int(sd): v[2] for sd, v in tried.items()},
        "H_start": float(res.H[0]),
        "H_final": float(res.H[-1]),
        "iterations": int(res.iterations),
        "reason": res.reason,
        "converged": bool(res.converged),
        "positions": res.positions.round(4).tolist(),
        "euler_characteristic": [int(c) for c in chis],
        "not_simply_connected": odd,
        "not_simply_connected_kind": {int(k): v for k, v in kinds.items()},
        "all_in_free_space": bool(s.is_free(res.positions).all()),
    }

    colors = _robot_colors(TORUS_ROBOTS)
    fig = Figure(figsize=(14.0, 6.4), layout="constrained")
    gsp = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.2])
    ax = fig.add_subplot(gsp[0, 0])
    # background: each cell in a pale tint of its robot's colour, darkened by the volume element
    vmax = TORUS_r * (TORUS_R + TORUS_r)
    vol = s.to_grid(s.volume / np.prod(s.spacing), fill=0.0)
    tints = np.array([_pale(c, 0.6) for c in colors] + [(0.19, 0.19, 0.19)])
    shade = 1.0 - 0.3 * vol / vmax
    rgb = tints[np.where(g >= 0, g, len(colors))] * np.where(obst, 1.0, shade)[..., None]
    ext = (0, 2 * np.pi, 0, 2 * np.pi)
    ax.imshow(np.clip(rgb, 0, 1).transpose(1, 0, 2), origin="lower", extent=ext, interpolation="nearest",
              zorder=0)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LinearSegmentedColormap, Normalize

    im = ScalarMappable(Normalize(0.0, vmax), LinearSegmentedColormap.from_list("shade", ["white", "0.7"]))
    _draw_boundaries(ax, g, s)
    _draw_paths(ax, res.trajectory, s, colors)
    _label_robots(ax, res.positions, colors, (0, 2 * np.pi), (0, 2 * np.pi),
                  labels=[f"{k + 1}" + (f" (χ = {c})" if c != 1 else "") for k, c in enumerate(chis)])
    ax.set_xlim(0, 2 * np.pi)
    ax.set_ylim(0, 2 * np.pi)
    ax.set_aspect("equal")
    ticks = np.arange(5) * np.pi / 2
    labels = ["0", "π/2", "π", "3π/2", "2π"]
    ax.set_xticks(ticks, labels)
    ax.set_yticks(ticks, labels)
    ax.set_xlabel("x  (angle around the tube; 0 = outer equator, π = inner)")
    ax.set_ylabel("y  (angle around the axis)")
    ax.set_title(f"chart ({shape[0]} x {shape[1]}, seed {chosen}): H {rep['H_start']:.0f} -> {rep['H_final']:.1f} "
                 f"in {rep['iterations']} iterations\nEuler characteristic per cell: "
                 + ", ".join(f"{k + 1}: {c}" for k, c in enumerate(chis)), fontsize=10.5)
    cb = fig.colorbar(im, ax=ax, shrink=0.8, pad=0.01)
    cb.set_label("volume element  √det η = r (R + r cos x)  (shading of the cells)")

    # 3-D view: look at the not simply connected cell's robot (from across the hole when it
    # sits on the inner side)
    ax3 = fig.add_subplot(gsp[0, 1], projection="3d", computed_zorder=False)
    sub, stride = _subsample_owner(g, cfg.surface_faces)
    nx, ny = sub.shape
    xe = np.linspace(0, 2 * np.pi, nx + 1)
    ye = np.linspace(0, 2 * np.pi, ny + 1)
    X, Y = np.meshgrid(xe, ye, indexing="ij")
    P = _torus_xyz(np.stack([X, Y], -1))
    palette = np.array([_pale(c, 0.35) for c in colors] + [(0.19, 0.19, 0.19)])
    obst_sub = obst[stride // 2 :: stride, stride // 2 :: stride]
    idx = np.where(sub >= 0, sub, len(colors))
    idx[obst_sub] = len(colors)
    fc = np.concatenate([palette[idx], np.ones(idx.shape + (1,))], -1)
    focus = res.positions[odd[0]] if odd else np.array([0.0, np.pi])
    azim = np.degrees(focus[1]) + (180.0 if np.cos(focus[0]) < 0 else 0.0)
    view = _view_vector(42.0, azim)
    ax3.view_init(elev=42.0, azim=azim)
    ax3.set_proj_type("ortho")
    light = view + 0.5 * np.cross(view, [0.0, 0.0, 1.0]) + np.array([0.0, 0.0, 0.6])
    ax3.plot_surface(P[..., 0], P[..., 1], P[..., 2], facecolors=fc, rstride=1, cstride=1, linewidth=0,
                     antialiased=False, shade=True, lightsource=_light_from(light), zorder=1)
    for k in range(TORUS_ROBOTS):
        for piece in _unwrap_path(res.trajectory[:, k], s, n_sub=6):
            p3 = _torus_xyz(piece, lift=0.02)
            _visible_polyline(ax3, p3, view, _torus_normal(piece), color=colors[k], lw=2.0, zorder=5)
        pk = res.positions[k]
        if _torus_normal(pk) @ view > 0.02:
            ax3.scatter(*_torus_xyz(pk, lift=0.04), s=80, color=colors[k], edgecolors="k", linewidths=1.0,
                        depthshade=False, zorder=7)
            ax3.text(*_torus_xyz(pk + np.array([0.0, 0.14]), lift=0.3), str(k + 1), color=colors[k], fontsize=11, fontweight="bold",
                     ha="center", va="center", zorder=8)
    lim = TORUS_R + TORUS_r
    ax3.set_xlim(-lim, lim)
    ax3.set_ylim(-lim, lim)
    ax3.set_zlim(-TORUS_r, TORUS_r)
    ax3.set_box_aspect((lim, lim, TORUS_r), zoom=1.3)
    ax3.set_axis_off()
    ax3.set_title(f"3-D view (R = {TORUS_R:g}, r = {TORUS_r:g}): cells coloured by robot, obstacle dark grey",
                  fontsize=10.5)
    for i, k in enumerate(odd):
        ax3.text2D(0.5, 0.06 + 0.08 * i, f"cell {k + 1}: χ = {chis[k]}, not simply connected ({kinds[k]})",
                   transform=ax3.transAxes, ha="center", fontsize=11, color="k",
                   bbox=dict(boxstyle="round", fc="white", ec=colors[k], lw=1.8))
    handles = _legend_handles([
        ("start", dict(marker="s", ls="", ms=7, mfc="white", mec="k", mew=1.5)),
        ("final", dict(marker="o", ls="", ms=9, mfc="0.5", mec="k")),
        ("trajectory", dict(color="0.3", lw=1.8)),
        ("cell boundary", dict(color="k", lw=1.2)),
        ("obstacle", dict(marker="s", ls="", ms=10, mfc="#303030", mec="#303030")),
    ])
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=9.5, frameon=False)
    fig.suptitle("Fig. 7  Torus with a disc obstacle on the outer equator, 5 robots: "
                 + (", ".join(f"cell {k + 1} is not simply connected (χ = {chis[k]})" for k in odd)
                    if odd else "every cell is a disc (no seed gave an annulus)"), fontsize=13)
    _save(fig, out / "fig7_torus.png")
    return rep


FIGURES = (
    ("fig4", "fig4_lshape.png", fig4_lshape),
    ("fig5", "fig5_sphere_patch.png", fig5_sphere_patch),
    ("fig6", "fig6_sphere.png", fig6_sphere),
    ("fig7", "fig7_torus.png", fig7_torus),
)


# ------------------------------------------------------------------ report
def _fmt(v, nd=4):
    return "[" + ", ".join(f"{x:.{nd}f}" for x in v) + "]"


def _report_lines(key: str, r: dict) -> list[str]:
    if key == "fig4":
        g, e = r["geodesic"], r["euclidean"]
        return [
            f"Fig 4  L-shape {r['grid'][0]} x {r['grid'][1]}, 3 robots",
            f"  geodesic Lloyd : H {g['H_start']:.1f} -> {g['H_final']:.1f} in {g['iterations']} iterations "
            f"(+{g['polish_moves']} polish moves, {g['reason']}); always in free space: {g['always_in_free_space']}",
            f"  Euclidean Lloyd: H = {e['H_final']:.1f} at its final positions after {e['iterations']} steps "
            f"(straight-line objective {e['H_final_straight_line']:.1f}); "
            f"H_geo / H_euc = {r['H_ratio_geodesic_over_euclidean']:.3f}",
            f"  Euclidean centroid fell inside the obstacle: {e['centroid_in_obstacle']} "
            f"(robots {[k + 1 for k in e['centroid_in_obstacle_robots']]}, {e['centroid_in_obstacle_steps']} step(s)); "
            f"robot blocked by the obstacle: {e['blocked']} "
            f"(blocked at the end: robots {[k + 1 for k in e['blocked_at_end_robots']]}, "
            f"blocked steps per robot {e['blocked_steps_per_robot']})",
        ]
    if key == "fig5":
        lines = [f"Fig 5  sphere patch {r['grid'][0]} x {r['grid'][1]}, 2 robots "
                 f"(patch: true area {r['patch_true_area']:.4f}, chart area {r['patch_chart_area']:.4f})"]
        for name in PATCH_STARTS:
            c = r[name]
            lines += [
                f"  {name:9s}: H = {c['H_final']:.4f} after {c['iterations']} iterations (+{c['polish_moves']} polish), "
                f"robots {c['positions']}",
                f"             true areas {_fmt(c['true_area'])} (great-circle cells {_fmt(c['great_circle_area'])}), "
                f"chart areas {_fmt(c['chart_area'])}",
                f"             distance to the equator {_fmt(c['equator_distance'], 3)} vs flat-chart run "
                f"{_fmt(c['flat_equator_distance'], 3)} (flat robots {c['flat_positions']})",
            ]
        return lines
    if key == "fig6":
        return [
            f"Fig 6  whole sphere {r['grid'][0]} x {r['grid'][1]} ({r['connectivity']}-connected), 4 robots",
            f"  H {r['H_start']:.4f} -> {r['H_final']:.4f} in {r['iterations']} iterations (+{r['polish_moves']} polish, "
            f"{r['reason']})",
            f"  pairwise great-circle angles {_fmt(r['angles_deg'], 2)} deg vs {TETRA_DEG:.2f} "
            f"(max error {r['max_angle_error_deg']:.2f} deg); cell areas {r['cell_true_areas']}",
        ]
    if key == "fig7":
        seeds = ", ".join(f"seed {k}: {v}" for k, v in r["seeds_tried"].items())
        odd = r["not_simply_connected"]
        return [
            f"Fig 7  torus {r['grid'][0]} x {r['grid'][1]} with a disc obstacle, 5 robots (seed {r['seed']})",
            f"  H {r['H_start']:.2f} -> {r['H_final']:.2f} in {r['iterations']} iterations ({r['reason']}); "
            f"robots in free space: {r['all_in_free_space']}",
            f"  Euler characteristic per cell {r['euler_characteristic']} (tried {seeds}); "
            + ("not simply connected: "
               + ", ".join(f"cell {k + 1} ({r['not_simply_connected_kind'][k]})" for k in odd)
               if odd else "every cell is simply connected"),
        ]
    return []


def main(argv: Sequence[str] | None = None) -> dict:
    """Draw Figs. 4-7 into ``--out`` (default ``./figures``), print and return the numbers.

    Returns
    -------
    dict
        ``{"fig4": ..., "fig5": ..., "fig6": ..., "fig7": ..., "files": {...}, "runtime_s": ...,
        "timings_s": {...}, "mode": "full" | "quick"}``; each figure's entry holds the numbers
        printed for it.  Robot and cell indices in the dict are 0-based; the figures and the
        printed report number robots from 1.
    """
    parser = argparse.ArgumentParser(prog="python -m coverage_env.figures", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="figures", help="output folder (default ./figures)")
    parser.add_argument("--quick", action="store_true", help="smaller grids (for tests)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = parser.parse_args(None if argv is None else [str(a) for a in argv])
    from tqdm.auto import tqdm

    cfg = QUICK if args.quick else FULL
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    report: dict = {"mode": cfg.label, "files": {}, "timings_s": {}}
    # disable=None: no bar where stderr is not a terminal (logs, CI)
    bar = tqdm(FIGURES, desc="figures", unit="fig", disable=True if args.no_progress else None, file=sys.stderr)
    for key, fname, fn in bar:
        bar.set_postfix_str(fname)
        t = time.perf_counter()
        inner = None if (args.no_progress or not sys.stderr.isatty()) else bar
        report[key] = fn(out, cfg, progress=inner)
        report["timings_s"][key] = round(time.perf_counter() - t, 2)
        report["files"][key] = str(out / fname)
        for line in _report_lines(key, report[key]):
            tqdm.write(line, file=sys.stdout)
    bar.close()
    report["runtime_s"] = round(time.perf_counter() - t0, 2)
    print(f"wrote {', '.join(Path(f).name for f in report['files'].values())} to {out}/ "
          f"({cfg.label} run, {report['runtime_s']:.1f} s)")
    return report


if __name__ == "__main__":  # pragma: no cover
    main()
