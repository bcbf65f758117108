"""Blender -> MaterialX -> Blender for every exact row of the export cases (tests/bpy/export_cases.py): the group
of every node and mode the reverse mappings cover is rendered by Cycles (one mosaic, a tile per output), exported,
imported again by our importer into an empty Blender and rendered the same way; every pixel of every exact row
agrees within 1e-4. The export writes each native node of more than one MaterialX node as a child nodegraph
named after it, so the import builds small groups instead of one tree of thousands of nodes.
"""

from __future__ import annotations

import pytest

from tests.bpy.export_cases import APPROXIMATE, EXACT, case_group, round_trip
from tests.bpy.harness import reset_blender

pytestmark = pytest.mark.bpy


def test_blender_nodes_round_trip(tmp_path):
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    group, names = case_group()
    worst, report = round_trip(group, names, tmp_path / "nodes.mtlx")
    assert report.unsupported == [], report.as_dict()
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if k not in APPROXIMATE and v > EXACT} == {}
    # The nesting the import gets: child graphs named after the Blender nodes, so the group's own graph holds a
    # node or a child graph per Blender node and conversion (it held 3,409 nodes written flat).
    graph = read_file(tmp_path / "nodes.mtlx").child("blender_nodes")
    children = [el for el in graph.children if el.tag == "nodegraph"]
    assert {"Color_Ramp", "Noise_Texture", "Mix"} <= {el.name for el in children}
    assert len([el for el in graph.children if el.tag not in ("input", "output")]) < 200


def test_same_named_groups_in_two_materials(tmp_path):
    """Two materials each using a different group through a group node of the same name: each material's
    nodegraph keeps its own contents (the second is renamed), and both re-import as they were."""
    import bpy
    from mtlx_bridge.addon.blender.compat import material_tree
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mats = []
    for tag, value in (("a", 0.25), ("b", 0.75)):
        group = bpy.data.node_groups.new(f"grey_{tag}", "ShaderNodeTree")
        group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
        rgb = group.nodes.new("ShaderNodeRGB")
        rgb.outputs[0].default_value = (value, value, value, 1.0)
        group.links.new(rgb.outputs[0], group.nodes.new("NodeGroupOutput").inputs["Color"])
        mat = bpy.data.materials.new(f"mat_{tag}")
        t = material_tree(mat)
        t.nodes.clear()
        out = t.nodes.new("ShaderNodeOutputMaterial")
        emission = t.nodes.new("ShaderNodeEmission")
        node = t.nodes.new("ShaderNodeGroup")
        node.node_tree, node.name = group, "Group"
        t.links.new(node.outputs[0], emission.inputs["Color"])
        t.links.new(emission.outputs[0], out.inputs["Surface"])
        mats.append(mat)
    path = tmp_path / "two.mtlx"
    report = export_materialx(path, mats)
    assert not [w for w in report.warnings if "used with different values" in w], report.warnings
    doc = read_file(path)
    graphs = [el for el in doc.children if el.tag == "nodegraph"]
    assert len(graphs) == 2, [g.name for g in graphs]
    ev = Evaluator(doc, load_library())
    got = sorted(round(ev.evaluate_path(f"{g.name}/Color").value[0], 6) for g in graphs)
    assert got == [0.25, 0.75]
