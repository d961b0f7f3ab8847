"""Benchmarks: ``python -m coverage_env.bench [geometry|sim|exploration|env|all]``.

They print comparisons measured in one run; they assert nothing (speed claims live here,
never in timed unit tests).
"""

from pathlib import Path

__all__ = ["shared_maps_dir", "one_core"]


def shared_maps_dir() -> Path:
    """``../shared/maps`` relative to the project root (exists next to checkouts here)."""
    return Path(__file__).resolve().parents[2].parent / "shared" / "maps"


def one_core() -> None:
    """Time compiled kernels on one thread (numba's default uses every core)."""
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # a benchmark must not die on a threading-layer problem
        pass
