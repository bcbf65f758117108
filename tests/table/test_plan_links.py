"""Connections the planner turns into links (no bpy): an input reading a document-level <output> by name."""

from __future__ import annotations

import json

DOCUMENT = """<?xml version="1.0"?>
<materialx version="1.39">
  <constant name="c" type="color3"><input name="value" type="color3" value="0.2, 0.4, 0.6" /></constant>
  <output name="c_out" type="color3" nodename="c" />
  <standard_surface name="S" type="surfaceshader">
    <input name="base_color" type="color3" output="c_out" />
  </standard_surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="S" />
  </surfacematerial>
</materialx>
"""


def test_an_input_reading_a_document_output_links_to_what_it_reads():
    from mtlx_bridge.addon.context import VIA_OUTPUTS
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_string

    plan = plan_document(read_string(DOCUMENT, "via.mtlx"), load_library())
    assert not plan.unsupported and not [i for i in plan.issues if i.severity.value == "error"]
    material = plan.tree("material:M")
    assert {n.name for n in material.nodes} >= {"c", "S"}  # the constant is upstream of the material
    assert ("c", "out", "S", "base_color") in {(lk.from_node, lk.from_port, lk.to_node, lk.to_port)
                                               for lk in material.links}
    surface = next(n for n in material.nodes if n.name == "S")
    assert json.loads(surface.props[VIA_OUTPUTS]) == {"base_color": ["c_out", "c", "out"]}
