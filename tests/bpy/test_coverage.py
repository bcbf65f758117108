"""Mapping coverage: every nodedef of stdlib, pbrlib and bxdf, instantiated alone, maps without a placeholder.

Planning is pure Python, so the whole library is checked in seconds; the build step is exercised by the other
bpy tests. The printed fraction is the figure the issue asks for; the assertion is a ratchet that only moves up.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bpy.harness import bridge

pytestmark = pytest.mark.bpy
FOLDERS = ("stdlib", "pbrlib", "bxdf")
# Raise these as mapping families land; never lower them.
MIN_NODEDEF_COVERAGE = 0.77
MIN_CATEGORY_COVERAGE = 0.83


def _library_nodedefs():
    bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    lib = load_library()
    out = []
    for nd in lib.nodedefs.values():
        source = Path(nd.source_file or "")
        if nd.outputs() and any(part in FOLDERS for part in source.parts):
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


def test_every_library_nodedef_maps_without_placeholder(capsys):
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.read import read_string

    lib, nodedefs = _library_nodedefs()
    assert len(nodedefs) > 500
    missing: dict[str, list[str]] = {}
    mapped: set[str] = set()
    for nd in nodedefs:
        plan = plan_document(read_string(_one_node(nd), "coverage.mtlx"), lib)
        if plan.unsupported:
            missing.setdefault(nd.node, []).append(nd.name)
        else:
            mapped.add(nd.node)
    categories = {nd.node for nd in nodedefs}
    full = categories - set(missing)
    nd_fraction = 1 - sum(len(v) for v in missing.values()) / len(nodedefs)
    cat_fraction = len(mapped) / len(categories)
    with capsys.disabled():
        print(f"\nmapping coverage: {nd_fraction:.1%} of {len(nodedefs)} nodedefs without a placeholder; "
              f"{len(mapped)}/{len(categories)} categories ({cat_fraction:.1%}) with at least one mapped nodedef, "
              f"{len(full)} with all of them")
        print("  categories with no mapped nodedef: " + ", ".join(sorted(categories - mapped)))
        print("  nodedefs still placeholders: " + ", ".join(sorted(n for v in missing.values() for n in v)))
    assert nd_fraction >= MIN_NODEDEF_COVERAGE
    assert cat_fraction >= MIN_CATEGORY_COVERAGE
