"""Exact references for the geometry tests (closed forms and fine quadrature).

Nothing here uses the graph: these are the answers the grid approximates.
"""

from __future__ import annotations

import numpy as np


def sphere_xyz(p: np.ndarray) -> np.ndarray:
    """Unit vectors of chart points ``(polar angle, longitude)``."""
    p = np.asarray(p, dtype=float)
    x, y = p[..., 0], p[..., 1]
    return np.stack([np.sin(x) * np.cos(y), np.sin(x) * np.sin(y), np.cos(x)], axis=-1)


def great_circle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle distance on the unit sphere between chart points (broadcasting)."""
    dot = np.sum(sphere_xyz(a) * sphere_xyz(b), axis=-1)
    return np.arccos(np.clip(dot, -1.0, 1.0))


def pairwise_angles_deg(p: np.ndarray) -> np.ndarray:
    """Sorted pairwise great-circle angles (degrees) between chart points."""
    v = sphere_xyz(p)
    g = np.clip(v @ v.T, -1.0, 1.0)
    iu = np.triu_indices(len(p), 1)
    return np.sort(np.degrees(np.arccos(g[iu])))


def exact_H_const(coords, volume, sites, eta, offsets=None, density=None) -> float:
    """Coverage functional with exact distances for a constant metric ``eta``."""
    d2 = np.stack([np.einsum("mi,ij,mj->m", coords - s, eta, coords - s) for s in sites])
    if offsets is not None:
        d2 = d2 + np.asarray(offsets)[:, None]
    w = volume if density is None else volume * density
    return float((d2.min(axis=0) * w).sum())


def exact_H_sphere(coords, volume, sites, offsets=None) -> float:
    """Coverage functional with exact great-circle distances on the unit sphere."""
    d = great_circle(coords[None, :, :], np.asarray(sites)[:, None, :])
    p = d**2 if offsets is None else d**2 + np.asarray(offsets)[:, None]
    return float((p.min(axis=0) * volume).sum())
