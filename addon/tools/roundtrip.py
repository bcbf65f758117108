"""The round trip as a command: import a document, export it, import the export, render both, compare.

Renders use the exact-colour recipe (addon/render.py): every output of every top-level nodegraph is shown through
Emission on the UV-mapped plane, and every material on a lit sphere (same seed, so identical trees give
identical pixels). The report holds the structural difference (None when the export equals the original under
the core model's equality) and the largest pixel difference; both must be clean to pass.
"""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from ...mtlx_core.model import first_difference
from ...mtlx_core.read import read_file
from ..exp.pipeline import export_materialx, imported_from
from ..imp.pipeline import import_materialx
from .preview import render_group_output
from .render import render, setup_recipe_scene

PIXEL_TOLERANCE = 1e-4


def _render_all(result, folder: Path, tag: str) -> dict[str, list[float]]:
    """Render every renderable output; returns flat pixel lists keyed by what was rendered."""
    out: dict[str, list[float]] = {}
    for key, group in result.groups.items():
        if "/" in key or key.startswith("__"):
            continue
        for item in group.interface.items_tree:
            if item.item_type == "SOCKET" and item.in_out == "OUTPUT" and item.socket_type != "NodeSocketShader":
                name = f"{key}.{item.name}"
                path = folder / f"{tag}_{_safe(name)}.exr"
                out[name] = render_group_output(group, item.name, size=16, path=str(path)).pixels
    for key, mat in result.materials.items():
        scene = setup_recipe_scene(mat, size=48, samples=8, shape="SPHERE")
        out[key] = render(scene, str(folder / f"{tag}_{_safe(key)}.exr")).pixels
    return out


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def roundtrip(path: str, out_dir: str) -> dict:
    folder = Path(out_dir).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    report: dict = {"file": str(path), "structural_diff": None, "max_pixel_difference": None, "renders": [],
                    "unsupported": [], "errors": [], "passed": False}
    bpy.ops.wm.read_factory_settings(use_empty=True)
    first, built = import_materialx(str(path))
    if built is None:
        report["errors"] = first.errors
        _write(folder, report)
        return report
    report["unsupported"] = first.unsupported
    before = _render_all(built, folder, "original")
    exported = folder / f"{Path(path).stem}.export.mtlx"
    materials, groups = imported_from(first.source)
    export = export_materialx(exported, materials, groups, source=first.source)
    report["export"] = str(exported)
    report["unsupported"] += export.unsupported
    diff = first_difference(read_file(path), read_file(exported, search_paths=[Path(path).parent]))
    report["structural_diff"] = diff
    bpy.ops.wm.read_factory_settings(use_empty=True)
    second, rebuilt = import_materialx(str(exported))
    if rebuilt is None:
        report["errors"] = second.errors
        _write(folder, report)
        return report
    after = _render_all(rebuilt, folder, "reimport")
    worst = 0.0
    for name, pixels in before.items():
        other = after.get(name)
        if other is None or len(other) != len(pixels):
            report["errors"].append(f"render '{name}' has no counterpart after re-import")
            worst = float("inf")
            continue
        worst = max(worst, max((abs(a - b) for a, b in zip(pixels, other, strict=True)), default=0.0))
    report["renders"] = sorted(str(p) for p in folder.glob("*.exr"))
    report["max_pixel_difference"] = worst
    report["passed"] = diff is None and worst <= PIXEL_TOLERANCE and not report["errors"]
    _write(folder, report)
    return report


def _write(folder: Path, report: dict) -> None:
    (folder / "report.json").write_text(json.dumps(report, indent=2, default=str))
