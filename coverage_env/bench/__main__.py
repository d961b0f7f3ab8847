"""``python -m coverage_env.bench [geometry|sim|exploration|env|all] [options]``: run the benchmarks."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    which = argv.pop(0) if argv and argv[0] in ("geometry", "sim", "exploration", "env", "all") else "all"
    if which in ("geometry", "all"):
        from . import geometry

        geometry.main(argv)
    if which in ("sim", "all"):
        from . import sim

        sim.main(argv if which == "sim" else [])
    if which in ("exploration", "all"):
        from . import exploration

        exploration.main(argv if which == "exploration" else [])
    if which in ("env", "all"):
        from . import env

        env.main(argv if which == "env" else [])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
