"""Locate the project's data files (robot MJCF, built-in maps).

In an installed wheel they live in ``coverage_env/assets``; in a source checkout or an
editable install they live in the repository's top-level ``assets/``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["assets_dir"]


def assets_dir() -> Path:
    """Return the directory holding the package's assets.

    Raises
    ------
    FileNotFoundError
        If neither the installed nor the source-checkout location exists.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "assets", here.parent / "assets"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"coverage_env assets not found (looked in {here / 'assets'} and {here.parent / 'assets'})"
    )
