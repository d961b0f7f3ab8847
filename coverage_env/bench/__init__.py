"""Benchmarks: ``python -m coverage_env.bench [geometry|sim|all]``.

They print comparisons measured in one run; they assert nothing (speed claims live here,
never in timed unit tests).
"""
