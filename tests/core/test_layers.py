"""The direction of data is enforced: the core imports nothing of the add-on, and the table imports neither
bpy nor the glue that does (the builder, the gatherer, the UI, the tools).

ruff's TID251 bans bpy by name everywhere outside the glue (pyproject.toml); relative imports of glue modules
are checked here, because ruff names a relative import after the checkout's folder.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

GLUE = ("addon.imp", "addon.blender", "addon.tools", "addon.exp")
ALLOWED_FROM_TABLE = ("addon.exp.records",)  # plain records of gathered Blender trees, no bpy


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in a file, relative ones resolved against the repository root."""
    module = _module(path)
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            target = ".".join([*base, *([node.module] if node.module else [])])
            found.append((node.lineno, target))
            found += [(node.lineno, f"{target}.{alias.name}") for alias in node.names]
    return found


def _files(folder: str) -> list[Path]:
    return sorted(p for p in (ROOT / folder).rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("folder", ["mtlx_core", "addon/table"])
def test_core_and_table_import_no_blender_and_no_glue(folder):
    bad = []
    for path in _files(folder):
        for line, target in _imports(path):
            top = target.split(".")[0]
            if top in ("bpy", "bpy_extras", "mathutils", "_bpy"):
                bad.append(f"{path.relative_to(ROOT)}:{line}: imports {target}")
            elif folder == "mtlx_core" and top == "addon":
                bad.append(f"{path.relative_to(ROOT)}:{line}: the core imports the add-on ({target})")
            elif target.startswith(GLUE) and not target.startswith(ALLOWED_FROM_TABLE):
                bad.append(f"{path.relative_to(ROOT)}:{line}: the table imports the glue ({target})")
    assert not bad, "\n".join(bad)


def test_the_scan_sees_relative_imports():
    """The check above would pass vacuously if relative imports were not resolved: prove it resolves one."""
    targets = {t for _, t in _imports(ROOT / "addon" / "table" / "recipe.py")}
    assert "mtlx_core.model" in targets


def test_ruff_bans_bpy_in_the_table():
    """The TID251 configuration really fires for a table module (a probe file, removed again)."""
    probe = ROOT / "addon" / "table" / "_probe_banned_import.py"
    code = "import bpy\n"
    try:
        probe.write_text(code)
        proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise",
                               str(probe)], cwd=ROOT, capture_output=True, text=True, check=False)
    finally:
        probe.unlink(missing_ok=True)
    assert proc.returncode == 1 and "TID251" in proc.stdout, proc.stdout + proc.stderr
