"""Topology of cells on a grid chart.

Examples
--------
>>> import numpy as np
>>> from coverage_env.geometry.topology import euler_characteristic
>>> disc = np.zeros((8, 8), bool); disc[2:6, 2:6] = True
>>> ring = disc.copy(); ring[3:5, 3:5] = False
>>> euler_characteristic(disc), euler_characteristic(ring)
(1, 0)
>>> band = np.zeros((8, 8), bool); band[2:4, :] = True      # wraps round a periodic y axis
>>> euler_characteristic(band, periodic=(False, True))
0
"""

from __future__ import annotations

import numpy as np

__all__ = ["euler_characteristic"]


def euler_characteristic(mask: np.ndarray, periodic: tuple[bool, bool] = (False, False)) -> int:
    """Euler characteristic ``V - E + F`` of the union of the closed grid squares in ``mask``.

    A cell shaped like a disc has 1; one that wraps around a periodic axis or surrounds a
    hole (an obstacle) has 0 or less; so ``!= 1`` for a connected cell means it is not simply
    connected.

    Parameters
    ----------
    mask : ndarray of bool, shape (n_x, n_y)
        The squares of the cell (e.g. ``space.to_grid(tess.owner, fill=-1) == k``).
    periodic : (bool, bool)
        Whether each axis wraps (a torus has both).
    """
    m = np.asarray(mask, dtype=bool)
    pad = [(0, 0) if p else (1, 1) for p in periodic]
    m = np.pad(m, pad)  # a non-periodic axis gets an empty border, so rolls do not wrap

    def shift(a, axis):
        return np.roll(a, 1, axis=axis)

    faces = int(m.sum())
    edges = int((m | shift(m, 1)).sum() + (m | shift(m, 0)).sum())
    verts = int((m | shift(m, 0) | shift(m, 1) | shift(shift(m, 0), 1)).sum())
    return verts - edges + faces
