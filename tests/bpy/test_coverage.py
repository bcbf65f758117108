"""Mapping coverage: every nodedef of stdlib, pbrlib and bxdf, instantiated alone, maps without a placeholder.

Planning is pure Python, so the whole library is checked in seconds; the build step is exercised by the other
bpy tests. The printed fraction is the figure the issue asks for; the assertion is a ratchet that only moves up.

The ratchet is measured on one library on every Blender: MaterialX 1.39.5's (the ``materialx`` package every
test venv pins, whose libraries/ the built extension carries and the core prefers; addon/build.py). The work
tree's default search would take the copy the running Blender bundles (1.39.2 in 4.5, 1.39.3 in 5.0, 1.39.4 in
5.3), whose nodedef counts differ (753, 759, 775 in these folders against 1.39.5's 779), so the same mapping
table gave 76.9%, 77.1% and 75.7%: a threshold that meant something different per version. That figure is
printed too, for information.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tests.bpy.harness import bridge

pytestmark = pytest.mark.bpy
FOLDERS = ("stdlib", "pbrlib", "bxdf")
SHIPPED_MATERIALX = "1.39.5"
# Measured on MaterialX 1.39.5's libraries (779 nodedefs in 204 categories in these folders): all 779 and 204 since
# pbrlib's light is a light object (imp/lights.py); 778 and 203 since worleynoise2d/3d vector3 build MaterialX's
# cell search and flake2d/3d are Voronoi flakes (approximate: families/noise.py, families/flake.py); 774 and 201
# since heighttonormal reads Bump in the UV tangent frame (approximate, as bump); 773 and 200 since a closure
# times a colour is weighted by the colour's luminance (approximate: multiply_bsdfC/edfC/vdfC, and lama_conductor /
# lama_generalized_schlick through them); 768 and 198 since string and filename values resolve at plan time
# (imp/strings.py: constant, dot, geompropvalueuniform and UsdPrimvarReader string/filename); 760 and 197 since
# matrices travel as rows of sockets (all 49 matrix nodedefs) and hextiledimage/hextilednormalmap map;
# 708 and 190 since the 4th channel's companion sockets; 627 and 178 since the noise family; 587 and 166 before.
# Raise these as mapping families land; never lower them.
MIN_MAPPED_NODEDEFS = 779
MIN_MAPPED_CATEGORIES = 204
MIN_NODEDEF_COVERAGE = 0.97
MIN_CATEGORY_COVERAGE = 0.95


def shipped_libraries() -> Path:
    """The ``libraries`` folder of the installed MaterialX package, checked to be the version the extension
    ships (found without importing it: the package is only a data source here)."""
    spec = importlib.util.find_spec("MaterialX")
    assert spec is not None and spec.origin, "the materialx package (requirements/common.txt) is not installed"
    root = Path(spec.origin).parent / "libraries"
    dist = next(Path(spec.origin).parent.parent.glob("materialx-*.dist-info"), None)
    assert dist is not None and dist.name == f"materialx-{SHIPPED_MATERIALX}.dist-info", dist
    return root


def _library_nodedefs(search_paths=()):
    bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    lib = load_library(search_paths)
    # With a root given, only its own nodedefs count (other standard libraries found fill in what it lacks).
    roots = [Path(p).resolve() for p in search_paths]
    out = []
    for nd in lib.nodedefs.values():
        source = Path(nd.source_file or "").resolve()
        if nd.outputs() and any(part in FOLDERS for part in source.parts) and (
                not roots or any(source.is_relative_to(r) for r in roots)):
            out.append(nd)
    return lib, out


def _one_node(nd) -> str:
    outputs = nd.outputs()
    node_type = "multioutput" if len(outputs) > 1 else outputs[0].type
    out_attr = f' output="{outputs[0].name}"' if len(outputs) > 1 else ""
    return (f'<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            f'    <{nd.qualified_node} name="n" type="{node_type}" nodedef="{nd.name}" />\n'
            f'    <output name="out" type="{outputs[0].type}" nodename="n"{out_attr} />\n'
            "  </nodegraph>\n</materialx>\n")


def _measure(search_paths=()) -> dict:
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.read import read_string

    lib, nodedefs = _library_nodedefs(search_paths)
    missing: dict[str, list[str]] = {}
    mapped: set[str] = set()
    for nd in nodedefs:
        plan = plan_document(read_string(_one_node(nd), "coverage.mtlx"), lib)
        if plan.unsupported:
            missing.setdefault(nd.node, []).append(nd.name)
        else:
            mapped.add(nd.node)
    categories = {nd.node for nd in nodedefs}
    placeholders = sorted(n for v in missing.values() for n in v)
    return {"nodedefs": len(nodedefs), "mapped": len(nodedefs) - len(placeholders), "placeholders": placeholders,
            "categories": categories, "mapped_categories": mapped, "full": categories - set(missing)}


def _line(m: dict) -> str:
    return (f"{m['mapped'] / m['nodedefs']:.1%} of {m['nodedefs']} nodedefs ({m['mapped']}) without a placeholder; "
            f"{len(m['mapped_categories'])}/{len(m['categories'])} categories "
            f"({len(m['mapped_categories']) / len(m['categories']):.1%}) with at least one mapped nodedef, "
            f"{len(m['full'])} with all of them")


def test_every_library_nodedef_maps_without_placeholder(capsys):
    m = _measure([shipped_libraries()])
    assert m["nodedefs"] > 500
    default = _measure()
    with capsys.disabled():
        print(f"\nmapping coverage, MaterialX {SHIPPED_MATERIALX} libraries: {_line(m)}")
        print(f"  (this test venv's default library search: {_line(default)})")
        print("  categories with no mapped nodedef: " + ", ".join(sorted(m["categories"] - m["mapped_categories"])))
        print("  nodedefs still placeholders: " + ", ".join(m["placeholders"]))
    assert m["mapped"] >= MIN_MAPPED_NODEDEFS
    assert len(m["mapped_categories"]) >= MIN_MAPPED_CATEGORIES
    assert m["mapped"] / m["nodedefs"] >= MIN_NODEDEF_COVERAGE
    assert len(m["mapped_categories"]) / len(m["categories"]) >= MIN_CATEGORY_COVERAGE
