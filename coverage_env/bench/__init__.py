"""Benchmarks: ``python -m coverage_env.bench [geometry|sim|exploration|env|all]``.

They print comparisons measured in one run; they assert nothing (speed claims live here,
never in timed unit tests).
"""

from pathlib import Path

__all__ = ["shared_maps_dir", "one_core"]


def shared_maps_dir() -> Path:
    """The packaged maps folder: ``<assets>/maps``, whose subfolders ``willow``, ``intel``,
    ``levine`` and ``stata`` hold the real floor plans (one YAML each, under the source's file
    name, e.g. ``willow/willow-2010-02-18-0.10.yaml``). They used to be read from
    ``../shared/maps`` beside the checkout, hence the name."""
    from .._assets import assets_dir

    return assets_dir() / "maps"


def one_core() -> None:
    """Time compiled kernels on one thread (numba's default uses every core)."""
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # a benchmark must not die on a threading-layer problem
        pass
