"""The layers of ``coverage_env/__init__.py``, read off every module's imports.

Each sub-package may import only the ones below it in the layer order (and the package's
base modules), never one above; no module outside ``coverage_env.geometry`` reads another
object's private attribute (``x._name`` with ``x`` not ``self`` / ``cls``), the geometry
package sharing its spaces' internals between its own modules by design."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "coverage_env"
#: lowest first, as coverage_env/__init__.py lists them
LAYERS = ("geometry", "exploration", "maps", "tasks", "policies", "sim", "render", "envs")
BASE = ("_assets",)  # imported by any layer, importing none
#: private reads of another object that are the same class's (comparison of two planners)
SAME_CLASS = {("coverage_env/tasks/team.py", "other", "_key")}
#: the standard library's public names that start with an underscore
STDLIB = {("os", "_exit")}


def _modules(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def _imports(path: Path) -> set[str]:
    """Top-level sub-packages of coverage_env a module imports (absolute or relative)."""
    rel = path.relative_to(ROOT).with_suffix("").parts  # ('coverage_env', 'tasks', 'team')
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                here = list(rel[:-1]) if path.name != "__init__.py" else list(rel[:-1])
                base = here[: len(here) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
                names = [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
        else:
            continue
        for n in names:
            parts = n.split(".")
            if parts[0] == "coverage_env" and len(parts) > 1:
                out.add(parts[1])
    return out


def test_the_layer_order_is_the_packages_own():
    doc = (PKG / "__init__.py").read_text()
    listed = [name for name in LAYERS if f"- :mod:`coverage_env.{name}`" in doc]
    assert listed == list(LAYERS)
    positions = [doc.index(f"- :mod:`coverage_env.{name}`") for name in LAYERS]
    assert positions == sorted(positions)


@pytest.mark.parametrize("layer", LAYERS)
def test_no_import_runs_upward(layer):
    allowed = set(LAYERS[: LAYERS.index(layer) + 1]) | set(BASE)
    bad = {}
    for path in _modules(PKG / layer):
        up = {m for m in _imports(path) if m in LAYERS or m in BASE} - allowed
        if up:
            bad[str(path.relative_to(ROOT))] = sorted(up)
    assert not bad, f"imports against the layer order {LAYERS}: {bad}"


def test_base_modules_import_no_layer():
    for name in BASE:
        assert not (_imports(PKG / f"{name}.py") & set(LAYERS))


def test_the_import_reader_sees_relative_and_absolute_imports(tmp_path):
    """The reader itself: a planted upward import is found, in both spellings."""
    fake = PKG / "geometry" / "_layer_probe_tmp.py"
    fake.write_text("from ..envs import multi_robot\nimport coverage_env.sim.world\n")
    try:
        assert _imports(fake) == {"envs", "sim"}
    finally:
        fake.unlink()


def _private_reads(path: Path) -> set[tuple[str, str, str]]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            v = node.value
            owner = v.id if isinstance(v, ast.Name) else type(v).__name__
            if owner not in ("self", "cls"):
                out.add((str(path.relative_to(ROOT)), owner, node.attr))
    return out


def test_no_module_reads_another_packages_private_attributes():
    paths = [p for p in _modules(PKG) if "geometry" not in p.relative_to(PKG).parts[:1]]
    paths += _modules(ROOT / "baselines")
    found = {r for r in set().union(*(_private_reads(p) for p in paths)) - SAME_CLASS if r[1:] not in STDLIB}
    assert not found, f"private attributes read across objects: {sorted(found)}"
