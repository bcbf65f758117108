"""The passes export and publish share (addon/exp/passes.py): a native node that is several MaterialX nodes
publishes as the same nodes it exports as; reverse_node remembers per export (ExportContext.cache), so two
exports with different surface models in one process each get their own; the RNA properties gather records
come from the table (a recipe's property such as Volume Coefficients' phase is gathered and comes back)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, import_text, reset_blender

pytestmark = pytest.mark.bpy


def _group(name, inputs, outputs):
    import bpy

    g = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for n, t in outputs:
        g.interface.new_socket(n, in_out="OUTPUT", socket_type=t)
    for n, t in inputs:
        g.interface.new_socket(n, in_out="INPUT", socket_type=t)
    return g, g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")


def _in(node, ident):
    return next(s for s in node.inputs if s.identifier == ident)


def _out(node, ident):
    return next(s for s in node.outputs if s.identifier == ident)


def _graph_nodes(graph) -> list[tuple]:
    """The nodes inside a nodegraph as (category, attributes, inputs with theirs), in document order."""
    from mtlx_bridge.mtlx_core.model import Input, Node, NodeGraph, Output

    out = []
    for el in graph.children:
        if isinstance(el, NodeGraph):  # a native node of several MaterialX nodes: a child graph named after it
            out += [(el.tag, tuple(el.attrs.items()), tuple((c.tag, tuple(c.attrs.items())) for c in el.children
                                                            if isinstance(c, (Input, Output))))]
            out += _graph_nodes(el)
        elif isinstance(el, Node) and not isinstance(el, (Input, Output)):
            out.append((el.tag, tuple(el.attrs.items()), tuple((c.tag, tuple(c.attrs.items())) for c in el.children)))
    return out


def build_expanding_group():
    """x (float), c (colour) -> Map Range smoothstep (smoothstep + remap), Mix Multiply with Clamp Result
    (multiply + mix + clamp), and a colour linked into a Math float socket (the implicit luminance: convert +
    dotproduct)."""
    f, c = "NodeSocketFloat", "NodeSocketColor"
    g, gin, gout = _group("blend", [("x", f), ("c", c)], [("color", c), ("value", f)])
    remap = g.nodes.new("ShaderNodeMapRange")
    remap.name, remap.interpolation_type = "remap", "SMOOTHSTEP"
    _in(remap, "From Max").default_value = 0.8
    g.links.new(gin.outputs["x"], _in(remap, "Value"))
    tint = g.nodes.new("ShaderNodeMix")
    tint.name, tint.data_type, tint.blend_type, tint.clamp_result = "tint", "RGBA", "MULTIPLY", True
    _in(tint, "B_Color").default_value = (0.9, 0.2, 0.4, 1.0)
    g.links.new(_out(remap, "Result"), _in(tint, "Factor_Float"))
    g.links.new(gin.outputs["c"], _in(tint, "A_Color"))
    g.links.new(_out(tint, "Result_Color"), gout.inputs["color"])
    luma = g.nodes.new("ShaderNodeMath")
    luma.name, luma.operation = "luma", "SUBTRACT"
    _in(luma, "Value_001").default_value = 0.25
    g.links.new(_out(tint, "Result_Color"), _in(luma, "Value"))
    g.links.new(luma.outputs[0], gout.inputs["value"])
    return g


def test_publish_and_export_give_the_same_materialx_for_the_same_native_node(tmp_path):
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.exp.publish import publish
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    group = build_expanding_group()
    report = export_materialx(tmp_path / "export.mtlx", node_groups=[group])
    assert report.unsupported == []
    exported = _graph_nodes(read_file(tmp_path / "export.mtlx").child("blend"))
    published_doc = read_file(publish(group, tmp_path / "publish.mtlx"))
    published = _graph_nodes(published_doc.child("NG_blend"))
    assert published == exported
    categories = [n[0] for n in exported]
    # Each native node is several MaterialX nodes, nested in a graph named after it: none is left out of either.
    assert [n[1][0][1] for n in exported if n[0] == "nodegraph"] == ["remap", "tint"], exported
    for expected in ("smoothstep", "remap", "multiply", "mix", "clamp", "convert", "dotproduct", "subtract"):
        assert expected in categories, (expected, categories)
    assert [o.name for o in published_doc.child("ND_blend").outputs()] == ["color", "value"]


def test_reverse_node_memo_is_per_export(tmp_path):
    """The same Principled node, exported twice in one process with different surface models, is each time the
    model asked for; reverse_node's memo lives in each export's context, not in the module."""
    import bpy
    from mtlx_bridge.addon.context import ExportContext, ExportOptions
    from mtlx_bridge.addon.exp import passes
    from mtlx_bridge.addon.exp.gather import gather
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.table import reverse
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mat = bpy.data.materials.new("shiny")
    if mat.node_tree is None:
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    bsdf, out = tree.nodes.new("ShaderNodeBsdfPrincipled"), tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    for surface, category in (("open_pbr", "open_pbr_surface"), ("standard", "standard_surface"),
                              ("open_pbr", "open_pbr_surface")):
        export_materialx(tmp_path / f"{surface}.mtlx", [mat], options=ExportOptions(surface=surface))
        doc = read_file(tmp_path / f"{surface}.mtlx")
        assert [el.tag for el in doc.children if el.tag.endswith("_surface")] == [category]

    assert not hasattr(reverse, "_MEMO")
    library = load_library()
    node = next(n for n in gather([mat])[f"material:{mat.name}"].nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    contexts = [ExportContext("a.mtlx", ExportOptions(surface=s), library) for s in ("open_pbr", "standard")]
    first, second = (passes.reverser(ctx) for ctx in contexts)
    assert first(node)["mtlx_category"] == "open_pbr_surface"
    assert second(node)["mtlx_category"] == "standard_surface"
    assert first(node) is first(node)  # remembered within one export
    assert [len(ctx.cache[passes.REVERSE_MEMO]) for ctx in contexts] == [1, 1]
    assert passes.reverser(ExportContext("b.mtlx"))(node)["mtlx_category"] == "open_pbr_surface"  # a new export


def test_selecting_props_come_from_the_table():
    """Every RNA property a recipe sets (phase for ND_anisotropic_vdf among them) and every one the reverse
    mappings read is gathered; nothing else names them."""
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.addon.table.reverse import selecting_props
    from mtlx_bridge.addon.table.reverse_nodes import PROPS_READ
    from mtlx_bridge.mtlx_core.library import load_library

    library = load_library()
    props = selecting_props(library)
    assert "phase" in props
    recipe = recipe_for(library.nodedefs["ND_anisotropic_vdf"])
    assert dict(recipe.nodes[0].props) == {"phase": "HENYEY_GREENSTEIN"}
    assert props >= PROPS_READ
    # Every property the reverse mappings read by name is one of them.
    read = set()
    for module in ("reverse.py", "reverse_nodes.py"):
        text = (ROOT / "addon" / "table" / module).read_text()
        read |= set(re.findall(r"props\.get\(\"(\w+)\"", text)) | set(re.findall(r"props\[\"(\w+)\"\]", text))
        read |= set(re.findall(r"\"(\w+)\" (?:not )?in node\.props", text))
    read |= {"convert_from", "convert_to"}  # Vector Transform reads these through a loop over the names
    assert read and read <= props, sorted(read - props)


@pytest.mark.parametrize(("idname", "prop", "value", "category"), [
    ("ShaderNodeVolumeCoefficients", "phase", "HENYEY_GREENSTEIN", "anisotropic_vdf"),
    ("ShaderNodeVectorMath", "operation", "CROSS_PRODUCT", "crossproduct"),
])
def test_a_property_a_recipe_sets_round_trips(tmp_path, idname, prop, value, category):
    """A native node whose MaterialX node a recipe's RNA property selects: gathered with it, exported as that
    node, and imported back as the same Blender node with the same property."""
    import bpy
    from mtlx_bridge.addon.exp.gather import gather
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    shader = idname == "ShaderNodeVolumeCoefficients"
    g, gin, gout = _group("probe", [] if shader else [("v", "NodeSocketVector")],
                          [("out", "NodeSocketShader" if shader else "NodeSocketVector")])
    node = g.nodes.new(idname)
    node.name = "probe_node"
    setattr(node, prop, value)
    if shader:
        _in(node, "Scatter Coefficients").default_value = (0.3, 0.2, 0.1)  # not absorption_vdf's zero
    else:
        g.links.new(gin.outputs["v"], _in(node, "Vector"))
        _in(node, "Vector_001").default_value = (0.0, 0.0, 1.0)
    g.links.new(node.outputs[0], gout.inputs["out"])
    gathered = gather((), (g,))["probe"].node("probe_node")
    assert gathered.props[prop] == value

    path = tmp_path / "probe.mtlx"
    report = export_materialx(path, node_groups=[g])
    assert report.unsupported == []
    graph = read_file(path).child("probe")
    assert [el.tag for el in graph.children if el.name == "probe_node"] == [category]
    text = path.read_text()
    if shader:
        # The group's Shader output is written as a surfaceshader whatever closure feeds it; a VDF output is
        # what this document means (a known export limit, separate from the property).
        text = text.replace('<output name="out" type="surfaceshader"', '<output name="out" type="VDF"')
    bpy.data.node_groups.remove(g)
    imported, result = import_text(text, folder=str(tmp_path))
    assert imported.errors == [], imported.errors
    back = [n for n in result.groups["probe"].nodes if n.bl_idname == idname]
    assert [getattr(n, prop) for n in back] == [value]


def test_records_need_no_bpy():
    """The record dataclasses the reverse table reads live apart from the bpy-walking gatherer."""
    text = Path(ROOT / "addon" / "exp" / "records.py").read_text()
    assert "bpy" not in re.sub(r'""".*?"""', "", text, flags=re.S)
    for module in ("reverse.py", "reverse_nodes.py"):
        assert "exp.gather" not in (ROOT / "addon" / "table" / module).read_text()
