"""A fast 2-D coverage view drawn with numpy: map, scalar field, tessellation, robots, tracks.

:class:`OverlayRenderer` precomputes, once per map, which map cell and which planning-grid
cell every output pixel shows; a frame is then a handful of gathers and small patch writes
(about a millisecond at 480 x 480), fast enough to record every control step.

Image layout: the map is drawn in its own grid frame (the map's +x to the right, +y up; a
rotated ``origin`` yaw is undone), scaled to fit a ``size x size`` square and centred (the
letterbox margin is white). Pixel row 0 is the top edge (largest y).

Layers, bottom to top:

1. the map: free floor light grey, obstacles dark;
2. ``field``: a scalar per planning-grid cell (entropy, density, ...) in a viridis-like
   colour map on free cells (``NaN`` = not drawn);
3. ``owner``: an integer per planning-grid cell (robot index, ``-1`` = none); each region is
   tinted with its robot's colour (over the field, when one is drawn, so whose cell is whose
   reads at a glance), and boundaries between different owners are drawn 2 px wide in black
   over light pixels and in white over dark ones (a contrast with both explored and
   unexplored cells);
   ``walls``: with it, the cells drawn as obstacles are these (what the team believes, on
   exploration tasks) instead of the map's truth, and the field covers everything else;
4. ``trajectories``: one polyline per robot (world coordinates);
5. sensor footprints (``radii``: circles around the robots) and the robots (discs with a
   heading tick) at ``poses``;
6. a caption.

Example
-------
>>> import numpy as np
>>> from coverage_env.maps import load_map
>>> from coverage_env.render import OverlayRenderer
>>> m = load_map("office")
>>> ov = OverlayRenderer(m, size=240)
>>> img = ov.draw(field=np.random.default_rng(0).random(m.shape), poses=[(3, 3, 0.5)],
...               caption="step 0")
>>> img.shape, img.dtype
((240, 240, 3), dtype('uint8'))
"""

from __future__ import annotations

import sys
from typing import Sequence

import numpy as np

from ..maps import OccupancyMap
from ..sim.robot import PALETTE
from .text import caption as _caption

__all__ = ["OverlayRenderer", "colormap", "robot_color"]

# viridis anchor colours (matplotlib's, sampled at 9 points) -> 256-entry LUT
_VIRIDIS = np.array([
    [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
    [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], np.float64)
_LUT = np.stack([np.interp(np.linspace(0, 8, 256), np.arange(9), _VIRIDIS[:, c])
                 for c in range(3)], axis=1).astype(np.uint8)

_LUT32 = None  # set below, after _pack is defined
FREE_RGB = np.array([236, 236, 230], np.uint8)
OBST_RGB = np.array([58, 60, 68], np.uint8)
PAD_RGB = np.array([255, 255, 255], np.uint8)


def _pack(rgb: np.ndarray) -> np.ndarray:
    """uint8 RGB ``(..., 3)`` -> packed uint32 ``(...)`` with alpha 255 (native byte order)."""
    rgb = np.asarray(rgb, np.uint8)
    rgba = np.empty(rgb.shape[:-1] + (4,), np.uint8)
    rgba[..., :3] = rgb
    rgba[..., 3] = 255
    return np.ascontiguousarray(rgba).view(np.uint32)[..., 0]


def _unpack(c: np.ndarray) -> np.ndarray:
    """Packed uint32 ``(H, W)`` -> contiguous uint8 RGB ``(H, W, 3)``."""
    if sys.byteorder != "little":  # pragma: no cover
        return np.ascontiguousarray(c.view(np.uint8).reshape(c.shape + (4,))[..., :3])
    out = np.empty(c.shape + (3,), np.uint8)
    out[..., 0] = c            # assignment keeps the low byte
    out[..., 1] = c >> 8
    out[..., 2] = c >> 16
    return out


def _lut_index(v: np.ndarray, lo: float | None, hi: float | None) -> np.ndarray:
    lo = 0.0 if lo is None else lo
    hi = 1.0 if hi is None else hi
    scale = 255.0 / (hi - lo) if hi > lo else 0.0
    with np.errstate(invalid="ignore"):
        x = (v - lo) * scale
    x = np.nan_to_num(x, nan=0.0, posinf=255.0, neginf=0.0)
    return np.clip(x, 0, 255).astype(np.uint8)


def colormap(values: np.ndarray, vmin: float | None = None, vmax: float | None = None) -> np.ndarray:
    """Map floats to viridis-like uint8 RGB, shape ``values.shape + (3,)`` (NaN -> index 0).

    Examples
    --------
    >>> from coverage_env.render import colormap
    >>> colormap([0.0, 1.0]).tolist()
    [[68, 1, 84], [253, 231, 37]]
    """
    v = np.asarray(values, np.float64)
    finite = np.isfinite(v)
    lo = float(v[finite].min()) if vmin is None and finite.any() else vmin
    hi = float(v[finite].max()) if vmax is None and finite.any() else vmax
    return _LUT[_lut_index(v, lo, hi)]


_LUT32 = _pack(_LUT)
#: the entropy map's colours: explored (0) the light floor, unexplored (1) a dark amber, so a
#: robot's tint reads on both and the belief's walls (dark grey) stand apart
_ENTROPY = np.array([[236, 236, 230], [226, 196, 140], [196, 140, 60], [130, 84, 24]], np.float64)
_LUT_ENTROPY = np.stack([np.interp(np.linspace(0, 3, 256), np.arange(4), _ENTROPY[:, c])
                         for c in range(3)], axis=1).astype(np.uint8)
_LUTS32 = {"viridis": _LUT32, "entropy": _pack(_LUT_ENTROPY)}


def robot_color(i: int) -> np.ndarray:
    """uint8 RGB of robot ``i`` (the same palette as the MuJoCo markers)."""
    return (np.asarray(PALETTE[i % len(PALETTE)][:3]) * 255).astype(np.uint8)


class OverlayRenderer:
    """Draw coverage state over a map as a ``(size, size, 3)`` uint8 image.

    Parameters
    ----------
    occ : OccupancyMap
        The map drawn underneath (usually the full-resolution map).
    size : int
        Output width and height in pixels.
    grid : OccupancyMap, optional
        The planning grid on which ``field`` and ``owner`` live (for instance
        ``occ.resample(0.1)``); default ``occ`` itself. It must share ``occ``'s origin.
    body_radius : float
        Robot radius in metres; discs are drawn at least 4 px wide.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.maps import load_map
    >>> from coverage_env.render import OverlayRenderer
    >>> m = load_map("lshape"); g = m.resample(0.25)
    >>> owner = np.where(g.free, (np.arange(g.shape[0]) >= 20)[:, None].astype(int), -1)
    >>> img = OverlayRenderer(m, 200, grid=g).draw(owner=owner, poses=[(2, 8, 0), (8, 8, 3)])
    >>> img.shape
    (200, 200, 3)
    """

    def __init__(self, occ: OccupancyMap, size: int = 480, *, grid: OccupancyMap | None = None,
                 body_radius: float = 0.17) -> None:
        self.map = occ
        self.grid = grid if grid is not None else occ
        if not np.allclose(self.grid.origin, occ.origin):
            raise ValueError("grid and map must share the same origin")
        self.size = int(size)
        self.body_radius = float(body_radius)
        w_m, h_m = occ.size_m
        self.scale = self.size / max(w_m, h_m)  # pixels per metre
        used_w, used_h = w_m * self.scale, h_m * self.scale
        self._off = ((self.size - used_w) / 2.0, (self.size - used_h) / 2.0)  # (col, row) margin
        cols = np.arange(self.size) + 0.5
        rows = np.arange(self.size) + 0.5
        x = (cols - self._off[0]) / self.scale                 # local metres per column
        y = (self.size - self._off[1] - rows) / self.scale     # local metres per row (up = +y)
        self._mx, self._inx = self._index(x, occ.resolution, occ.shape[0])
        self._my, self._iny = self._index(y, occ.resolution, occ.shape[1])
        self._gx, _ = self._index(x, self.grid.resolution, self.grid.shape[0])
        self._gy, _ = self._index(y, self.grid.resolution, self.grid.shape[1])
        inside = self._iny[:, None] & self._inx[None, :]
        free = occ.free[self._mx[None, :], self._my[:, None]] & inside
        self._inside = inside
        self._free_px = free
        base = np.empty((self.size, self.size, 3), np.uint8)
        base[:] = PAD_RGB
        base[inside] = OBST_RGB
        base[free] = FREE_RGB
        self._base = base
        self._base32 = _pack(base)

    def _up(self, a: np.ndarray) -> np.ndarray:
        """Grid array ``[ix, iy, ...]`` -> per-pixel ``[row, col, ...]`` (separable gather)."""
        return np.swapaxes(a[self._gx][:, self._gy], 0, 1)

    @staticmethod
    def _index(coord: np.ndarray, res: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        i = np.floor(coord / res).astype(np.int64)
        ok = (i >= 0) & (i < n)
        return np.clip(i, 0, n - 1), ok

    # ------------------------------------------------------------------ coordinates
    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """World ``(..., 2)`` metres -> float pixel ``(..., 2)`` as (col, row)."""
        loc = self.map.world_to_local(np.asarray(xy, float))
        col = self._off[0] + loc[..., 0] * self.scale
        row = self.size - self._off[1] - loc[..., 1] * self.scale
        return np.stack([col, row], axis=-1)

    # ------------------------------------------------------------------ drawing
    def base(self) -> np.ndarray:
        """The map alone (a copy)."""
        return self._base.copy()

    def draw(self, *, field: np.ndarray | None = None, field_range: tuple[float, float] | None = None,
             owner: np.ndarray | None = None, poses: np.ndarray | Sequence | None = None,
             trajectories: Sequence[np.ndarray] | None = None, radii: Sequence[float] | None = None,
             caption: str | None = None, colors: Sequence[Sequence[int]] | None = None,
             walls: np.ndarray | None = None, tint: float = 0.35, cmap: str = "viridis") -> np.ndarray:
        """Compose one frame.

        Parameters
        ----------
        field : numpy.ndarray, optional
            Float per grid cell, shape ``grid.shape`` (``[ix, iy]``); NaN cells not drawn.
        field_range : (float, float), optional
            Colour-map limits (default: the field's finite min and max) -- fix them for videos.
        owner : numpy.ndarray of int, optional
            Owner per grid cell, shape ``grid.shape``; ``-1`` = unowned.
        poses : array_like, shape (n, 3), optional
            World ``(x, y, yaw)`` per robot.
        trajectories : sequence of array_like (T_i, 2), optional
            World positions per robot, oldest first.
        radii : sequence of float, optional
            Sensor footprint radius (m) per robot, drawn as a thin circle.
        caption : str, optional
        colors : sequence of RGB, optional
            Per-robot colours (default: the robot palette).
        walls : numpy.ndarray of bool, optional
            Obstacle cells to draw, shape ``grid.shape``: the team's belief instead of the
            map's truth (the field is then drawn on every other cell).
        tint : float
            Weight of a robot's colour in its cell over the field (0: no tint).
        cmap : {"viridis", "entropy"}
            The field's colours; ``"entropy"`` runs from the light floor (0, explored) to a
            dark amber (1, unexplored).

        Returns
        -------
        numpy.ndarray
            ``(size, size, 3)`` uint8.
        """
        gshape = self.grid.shape
        # Layers on a packed-RGBA uint32 canvas: one element per pixel keeps gathers cheap.
        canvas = self._base32.copy()
        free = self._free_px
        if walls is not None:
            wl = np.asarray(walls, bool)
            if wl.shape != gshape:
                raise ValueError(f"walls shape {wl.shape} != grid shape {gshape}")
            wpx = self._up(wl) & self._inside
            free = self._inside & ~wpx
            canvas = np.where(self._inside, np.where(wpx, _pack(OBST_RGB), _pack(FREE_RGB)), _pack(PAD_RGB))
        if field is not None:
            f = np.asarray(field, np.float64)
            if f.shape != gshape:
                raise ValueError(f"field shape {f.shape} != grid shape {gshape}")
            lo, hi = field_range if field_range is not None else (None, None)
            finite = np.isfinite(f)
            if lo is None and finite.any():
                lo, hi = float(f[finite].min()), float(f[finite].max())
            if cmap not in _LUTS32:
                raise ValueError(f"cmap must be one of {sorted(_LUTS32)}, got {cmap!r}")
            cells = _LUTS32[cmap][_lut_index(f, lo, hi)]
            cells[~finite] = 0                               # 0 = transparent
            px = self._up(cells)
            np.copyto(canvas, px, where=free & (px != 0))
        if owner is not None:
            o = np.asarray(owner)
            if o.shape != gshape:
                raise ValueError(f"owner shape {o.shape} != grid shape {gshape}")
            op = np.where(self._inside, self._up(o.astype(np.int32)), -1)
            own = op >= 0
            n_own = int(o.max(initial=-1)) + 1
            img = _unpack(canvas)
            if n_own > 0:
                cols = np.array([self._color(k, colors) for k in range(n_own)], np.float32)
                w = 0.4 if field is None else float(tint)
                sel = free & own
                if w > 0 and sel.any():
                    under = img[sel].astype(np.float32)
                    img[sel] = ((1 - w) * under + w * cols[op[sel]]).astype(np.uint8)
            edge = np.zeros(op.shape, bool)
            edge[:, 1:] = (op[:, 1:] != op[:, :-1]) & own[:, 1:] & own[:, :-1]
            edge[1:, :] |= (op[1:, :] != op[:-1, :]) & own[1:, :] & own[:-1, :]
            edge[:, :-1] |= edge[:, 1:]                      # 2 px wide
            edge[:-1, :] |= edge[1:, :]
            edge &= free
            if edge.any():
                lum = img[edge].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
                img[edge] = np.where((lum > 110)[:, None], np.uint8(0), np.uint8(255))
        else:
            img = _unpack(canvas) if (field is not None or walls is not None) else self._base.copy()
        if trajectories is not None:
            for k, tr in enumerate(trajectories):
                tr = np.asarray(tr, float)
                if tr.ndim == 2 and len(tr) >= 2:
                    self._polyline(img, self.world_to_pixel(tr[:, :2]), self._color(k, colors))
        if poses is not None:
            P = np.asarray(poses, float).reshape(-1, 3)
            px = self.world_to_pixel(P[:, :2])
            yaw_img = P[:, 2] - self.map.origin[2]
            r_px = max(2.0, self.body_radius * self.scale)
            for k in range(len(P)):
                c = self._color(k, colors)
                if radii is not None and k < len(radii) and radii[k] > 0:
                    self._circle(img, px[k], radii[k] * self.scale, c)
                self._disc(img, px[k], r_px + 1.0, (0, 0, 0))
                self._disc(img, px[k], r_px, c)
                tip = px[k] + max(r_px * 1.6, 4.0) * np.array([np.cos(yaw_img[k]), -np.sin(yaw_img[k])])
                self._polyline(img, np.stack([px[k], tip]), (0, 0, 0), thick=True)
        if caption:
            _caption(img, caption, copy=False)
        return img

    # ------------------------------------------------------------------ primitives
    @staticmethod
    def _color(k: int, colors: Sequence[Sequence[int]] | None) -> tuple[int, int, int]:
        if colors is not None and k < len(colors):
            return tuple(int(v) for v in colors[k][:3])  # type: ignore[return-value]
        return tuple(int(v) for v in robot_color(k))  # type: ignore[return-value]

    def _disc(self, img: np.ndarray, c: np.ndarray, r: float, color) -> None:
        r0, r1 = int(np.floor(c[1] - r)), int(np.ceil(c[1] + r)) + 1
        c0, c1 = int(np.floor(c[0] - r)), int(np.ceil(c[0] + r)) + 1
        r0, c0 = max(r0, 0), max(c0, 0)
        r1, c1 = min(r1, img.shape[0]), min(c1, img.shape[1])
        if r1 <= r0 or c1 <= c0:
            return
        yy, xx = np.mgrid[r0:r1, c0:c1]
        m = (xx + 0.5 - c[0]) ** 2 + (yy + 0.5 - c[1]) ** 2 <= r * r
        img[r0:r1, c0:c1][m] = color

    def _circle(self, img: np.ndarray, c: np.ndarray, r: float, color) -> None:
        n = max(16, int(2 * np.pi * r))
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        pts = np.stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)], axis=-1)
        self._points(img, pts, color)

    def _polyline(self, img: np.ndarray, pts: np.ndarray, color, thick: bool = False) -> None:
        d = np.diff(pts, axis=0)
        seg = np.maximum(np.ceil(np.abs(d).max(axis=1) * 1.5).astype(int), 1)
        total = int(seg.sum())
        if total > 200_000:  # absurdly long track: subsample
            seg = np.maximum(seg * 200_000 // total, 1)
        idx = np.repeat(np.arange(len(d)), seg)
        starts = np.cumsum(seg) - seg
        frac = (np.arange(int(seg.sum())) - np.repeat(starts, seg)) / np.repeat(seg, seg)
        p = pts[idx] + d[idx] * frac[:, None]
        p = np.concatenate([p, pts[-1:]], axis=0)
        self._points(img, p, color)
        if thick:
            self._points(img, p + [0.6, 0.0], color)
            self._points(img, p + [0.0, 0.6], color)

    @staticmethod
    def _points(img: np.ndarray, pts: np.ndarray, color) -> None:
        ij = np.floor(pts).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < img.shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < img.shape[0])
        img[ij[ok, 1], ij[ok, 0]] = color
