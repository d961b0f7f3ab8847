"""Write frames to MP4 (imageio + imageio-ffmpeg's bundled ffmpeg) with a GIF fallback.

Example
-------
>>> import numpy as np, tempfile, pathlib
>>> from coverage_env.render import VideoWriter
>>> out = pathlib.Path(tempfile.mkdtemp()) / "demo.mp4"
>>> with VideoWriter(out, fps=5) as vw:
...     for k in range(3):
...         vw.append(np.full((64, 64, 3), 80 * k, np.uint8))
>>> vw.path.suffix in (".mp4", ".gif"), vw.frames
(True, 3)
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Iterable

import numpy as np

__all__ = ["VideoWriter", "write_video"]


class VideoWriter:
    """Append uint8 RGB frames; MP4 (H.264) when possible, else an animated GIF.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file. ``.mp4`` tries ffmpeg (from imageio-ffmpeg) and falls back to a ``.gif``
        next to it if ffmpeg is unavailable or fails to open; ``.gif`` writes a GIF directly.
    fps : float
        Frames per second.
    quality : int
        imageio-ffmpeg quality 0-10 (MP4 only).

    Attributes
    ----------
    path : pathlib.Path
        The file actually written (its suffix tells which format was used).
    frames : int
        Frames written so far.

    Notes
    -----
    MP4 frame sizes are padded up to a multiple of 16 pixels (codec macro blocks); all frames
    must have the size of the first.
    """

    def __init__(self, path: str | Path, fps: float = 10.0, quality: int = 7) -> None:
        self.requested = Path(path)
        self.fps = float(fps)
        self.quality = int(quality)
        self.frames = 0
        self._writer = None
        self._shape: tuple[int, ...] | None = None
        self._gif_frames: list[np.ndarray] | None = None
        self.path = self.requested
        self.fallback_reason: str | None = None
        self.requested.parent.mkdir(parents=True, exist_ok=True)
        if self.requested.suffix.lower() == ".gif":
            self._gif_frames = []
        else:
            try:
                import imageio.v2 as iio
                import imageio_ffmpeg  # noqa: F401  (provides the ffmpeg binary)

                self._writer = iio.get_writer(str(self.requested), fps=self.fps, codec="libx264",
                                              quality=self.quality, macro_block_size=16,
                                              ffmpeg_log_level="error", pixelformat="yuv420p")
            except Exception as e:  # ImportError, RuntimeError (no ffmpeg), OSError
                self._fallback(f"{type(e).__name__}: {e}")

    def _fallback(self, why: str) -> None:
        self.fallback_reason = why
        self.path = self.requested.with_suffix(".gif")
        warnings.warn(f"MP4 writing unavailable ({why}); writing GIF {self.path} instead",
                      RuntimeWarning, stacklevel=3)
        self._writer = None
        self._gif_frames = []

    @staticmethod
    def _pad16(frame: np.ndarray) -> np.ndarray:
        h, w = frame.shape[:2]
        ph, pw = (-h) % 16, (-w) % 16
        if ph or pw:
            frame = np.pad(frame, ((0, ph), (0, pw), (0, 0)), mode="edge")
        return frame

    def append(self, frame: np.ndarray) -> None:
        """Add one ``(H, W, 3)`` uint8 frame."""
        f = np.asarray(frame)
        if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
            raise ValueError(f"frames must be (H, W, 3) uint8, got {f.shape} {f.dtype}")
        if self._shape is None:
            self._shape = f.shape
        elif f.shape != self._shape:
            raise ValueError(f"frame size {f.shape} differs from the first frame {self._shape}")
        if self._writer is not None:
            try:
                self._writer.append_data(self._pad16(f))
            except Exception as e:  # ffmpeg died: keep what we can as a GIF
                try:
                    self._writer.close()
                except Exception:
                    pass
                self._fallback(f"{type(e).__name__}: {e}")
                self._gif_frames.append(f.copy())  # type: ignore[union-attr]
        else:
            self._gif_frames.append(f.copy())  # type: ignore[union-attr]
        self.frames += 1

    def close(self) -> Path:
        """Finish the file; returns its path."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        elif self._gif_frames is not None:
            if self._gif_frames:
                import imageio.v2 as iio

                iio.mimsave(str(self.path), self._gif_frames, duration=1.0 / self.fps, loop=0)
            self._gif_frames = None
        return self.path

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float = 10.0) -> Path:
    """Write all ``frames`` to ``path`` (MP4 or GIF fallback); returns the path written.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from coverage_env.render import write_video
    >>> p = write_video(pathlib.Path(tempfile.mkdtemp()) / "a.gif",
    ...                 [np.zeros((8, 8, 3), np.uint8)] * 2, fps=2)
    >>> p.suffix
    '.gif'
    """
    with VideoWriter(path, fps=fps) as vw:
        for f in frames:
            vw.append(f)
    return vw.path
