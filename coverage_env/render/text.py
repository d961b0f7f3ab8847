"""Small captions on uint8 frames (Pillow's built-in default font; no font files needed).

Example
-------
>>> import numpy as np
>>> from coverage_env.render import caption, format_caption
>>> img = np.zeros((60, 200, 3), np.uint8)
>>> out = caption(img, format_caption(step=12, H=0.53, explored=0.4))
>>> out.shape, bool(out.any())
((60, 200, 3), True)
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["caption", "caption_bar", "format_caption", "put_text"]


@lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: fixed-size bitmap font
        return ImageFont.load_default()


def put_text(img: np.ndarray, text: str, xy: tuple[int, int] = (4, 2), *, size: int = 12,
             color: tuple[int, int, int] = (255, 255, 255),
             background: tuple[int, int, int] | None = (0, 0, 0), alpha: float = 0.6) -> np.ndarray:
    """Draw ``text`` onto ``img`` (H, W, 3) uint8 in place, on a translucent box; returns ``img``.

    Parameters
    ----------
    img : numpy.ndarray
    text : str
        May contain newlines.
    xy : (int, int)
        Top-left corner (x = column, y = row) of the text box.
    size : int
        Font height in pixels.
    color, background : RGB tuples; ``background=None`` draws no box.
    alpha : float
        Opacity of the background box.
    """
    from PIL import Image, ImageDraw

    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {img.shape} {img.dtype}")
    font = _font(int(size))
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox(xy, text, font=font)
    pad = 2
    r0, r1 = max(0, min(xy[1], y0) - pad), min(img.shape[0], y1 + pad)
    c0, c1 = max(0, min(xy[0], x0) - pad), min(img.shape[1], x1 + pad)
    if r1 <= r0 or c1 <= c0:
        return img
    patch = img[r0:r1, c0:c1]
    if background is not None:
        bg = np.asarray(background, np.float32)
        patch[:] = (patch * (1 - alpha) + bg * alpha).astype(np.uint8)
    mask = Image.new("L", (c1 - c0, r1 - r0), 0)
    ImageDraw.Draw(mask).multiline_text((xy[0] - c0, xy[1] - r0), text, fill=255, font=font)
    a = np.asarray(mask, np.float32)[..., None] / 255.0
    patch[:] = (patch * (1 - a) + np.asarray(color, np.float32) * a).astype(np.uint8)
    return img


def format_caption(step: int | None = None, H: float | None = None, explored: float | None = None,
                   **extra: float | int | str) -> str:
    """``"step 12  H 0.530  explored 40.0%"``; missing values are left out.

    Parameters
    ----------
    step : int, optional
    H : float, optional
        The coverage functional.
    explored : float, optional
        Explored fraction in [0, 1], shown as a percentage.
    **extra
        More ``name value`` pairs.

    Examples
    --------
    >>> from coverage_env.render import format_caption
    >>> format_caption(step=3, H=12.5, explored=0.257)
    'step 3  H 12.5  explored 25.7%'
    """
    parts = []
    if step is not None:
        parts.append(f"step {int(step)}")
    if H is not None:
        parts.append(f"H {H:.4g}")
    if explored is not None:
        parts.append(f"explored {100 * explored:.1f}%")
    for k, v in extra.items():
        parts.append(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}")
    return "  ".join(parts)


def caption(img: np.ndarray, text: str, *, size: int = 12, copy: bool = True) -> np.ndarray:
    """Put a one-line caption in the top-left corner; returns a new image unless ``copy=False``.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.render import caption
    >>> img = np.full((40, 120, 3), 255, np.uint8)
    >>> bool((caption(img, "step 1")[:14, :40] < 128).any())
    True
    """
    out = img.copy() if copy else img
    if text:
        put_text(out, text, (4, 2), size=size)
    return out


def caption_bar(img: np.ndarray, text: str, *, size: int | None = None,
                background: tuple[int, int, int] = (32, 34, 40),
                color: tuple[int, int, int] = (255, 255, 255), reserve: str | None = None) -> np.ndarray:
    """A new image: ``img`` below a bar that holds ``text`` (lines split on newlines), so the
    caption covers nothing of the picture.  ``size`` (font height, px) defaults to the
    image's width / 48, at least 14: legible in a video at its own size.  Lines too long
    for the width are wrapped; ``reserve`` (the longest text the caller will show) fixes the
    bar's height, so every frame of a video has one size.

    Examples
    --------
    >>> import numpy as np
    >>> from coverage_env.render import caption_bar
    >>> out = caption_bar(np.zeros((100, 480, 3), np.uint8), "step 1  H 3.2")
    >>> out.shape[0] > 100 and out.shape[1] == 480, bool((out[100:] == 0).all())
    (True, True)
    """
    size = int(size) if size is not None else max(14, img.shape[1] // 48)
    width = img.shape[1] - 2 * max(4, size // 2)
    text = _wrap(text, size, width)
    lines = max(1, text.count("\n") + 1)
    if reserve is not None:
        lines = max(lines, _wrap(reserve, size, width).count("\n") + 1)
    h = int(round(lines * size * 1.25 + size * 0.5))
    bar = np.empty((h, img.shape[1], 3), np.uint8)
    bar[:] = background
    put_text(bar, text, (max(4, size // 2), max(2, size // 4)), size=size, color=color, background=None)
    return np.concatenate([bar, img], axis=0)


def _wrap(text: str, size: int, width: int) -> str:
    """``text`` with its lines broken at spaces so that each fits ``width`` pixels."""
    from PIL import Image, ImageDraw

    draw = ImageDraw.Draw(Image.new("L", (1, 1)))
    font = _font(int(size))
    out = []
    for line in text.split("\n"):
        words, cur = line.split(" "), ""
        for w in words:
            trial = w if not cur else f"{cur} {w}"
            if cur and draw.textlength(trial, font=font) > width:
                out.append(cur)
                cur = w
            else:
                cur = trial
        out.append(cur)
    return "\n".join(out)
