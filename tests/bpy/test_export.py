"""Blender -> mtlx -> Blender: hand-built nested groups (three levels, two outputs, one group used twice) export
as nested nodegraphs, re-import with the same nesting, and render the same; publishing makes a definition."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.bpy.harness import ROOT, reset_blender

pytestmark = pytest.mark.bpy


def _group(name: str, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]):
    import bpy

    g = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for n, t in outputs:
        g.interface.new_socket(n, in_out="OUTPUT", socket_type=t)
    for n, t in inputs:
        g.interface.new_socket(n, in_out="INPUT", socket_type=t)
    return g, g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")


def build_nested():
    """leaf(a, b) -> (sum = a + 0.25, tinted = b * (0.5, 0.75, 1)); mid uses leaf twice; top uses mid."""
    leaf, gin, gout = _group("leaf", [("a", "NodeSocketFloat"), ("b", "NodeSocketColor")],
                             [("sum", "NodeSocketFloat"), ("tinted", "NodeSocketColor")])
    add = leaf.nodes.new("ShaderNodeMath")
    add.operation = "ADD"
    add.inputs[1].default_value = 0.25
    leaf.links.new(gin.outputs["a"], add.inputs[0])
    mul = leaf.nodes.new("ShaderNodeVectorMath")
    mul.operation = "MULTIPLY"
    mul.inputs[1].default_value = (0.5, 0.75, 1.0)
    leaf.links.new(gin.outputs["b"], mul.inputs[0])
    leaf.links.new(add.outputs[0], gout.inputs["sum"])
    leaf.links.new(mul.outputs[0], gout.inputs["tinted"])

    mid, gin, gout = _group("mid", [("x", "NodeSocketFloat")],
                            [("color", "NodeSocketColor"), ("value", "NodeSocketFloat")])
    first = mid.nodes.new("ShaderNodeGroup")
    first.node_tree, first.name = leaf, "leafA"
    second = mid.nodes.new("ShaderNodeGroup")
    second.node_tree, second.name = leaf, "leafB"
    first.inputs["b"].default_value = (0.2, 0.4, 0.6, 1.0)
    second.inputs["b"].default_value = (0.8, 0.1, 0.3, 1.0)
    second.inputs["a"].default_value = 0.5
    mid.links.new(gin.outputs["x"], first.inputs["a"])
    both = mid.nodes.new("ShaderNodeVectorMath")
    both.operation = "ADD"
    mid.links.new(first.outputs["tinted"], both.inputs[0])
    mid.links.new(second.outputs["tinted"], both.inputs[1])
    prod = mid.nodes.new("ShaderNodeMath")
    prod.operation = "MULTIPLY"
    mid.links.new(first.outputs["sum"], prod.inputs[0])
    mid.links.new(second.outputs["sum"], prod.inputs[1])
    mid.links.new(both.outputs[0], gout.inputs["color"])
    mid.links.new(prod.outputs[0], gout.inputs["value"])

    top, gin, gout = _group("top", [("x", "NodeSocketFloat")],
                            [("color", "NodeSocketColor"), ("value", "NodeSocketFloat")])
    top.use_fake_user = True  # nothing uses it, and Blender saves only used (or fake-user) data
    gin_x = next(i for i in top.interface.items_tree if i.item_type == "SOCKET" and i.name == "x")
    gin_x.default_value = 0.3
    inner = top.nodes.new("ShaderNodeGroup")
    inner.node_tree, inner.name = mid, "mid"
    top.links.new(gin.outputs["x"], inner.inputs["x"])
    top.links.new(inner.outputs["color"], gout.inputs["color"])
    top.links.new(inner.outputs["value"], gout.inputs["value"])
    return top


def _nesting(group) -> list[str]:
    """Group-node paths below a group, by MaterialX name where the importer recorded one."""
    out, stack = [], [(group, "")]
    while stack:
        g, prefix = stack.pop()
        for node in g.nodes:
            if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None:
                path = f"{prefix}/{node.name}"
                out.append(path)
                stack.append((node.node_tree, path))
    return sorted(out)


def _renders(group) -> dict[str, list[float]]:
    from mtlx_bridge.addon.tools.preview import render_group_output

    return {name: render_group_output(group, name, size=4).pixels for name in ("color", "value")}


def test_nested_groups_round_trip_through_materialx(tmp_path):
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    top = build_nested()
    before_nesting = _nesting(top)
    before = _renders(top)
    out = tmp_path / "top.mtlx"
    report = export_materialx(out, (), (top,))
    assert report.unsupported == []
    doc = read_file(out)
    graph = doc.child("top")
    assert graph is not None and graph.tag == "nodegraph"
    mid = graph.child("mid")
    assert mid is not None and mid.tag == "nodegraph"
    # A group used twice is written once per use, each with its own values.
    leaf_a, leaf_b = mid.child("leafA"), mid.child("leafB")
    assert leaf_a.tag == leaf_b.tag == "nodegraph"
    assert leaf_a.input("b").get("value") == "0.2, 0.4, 0.6"
    assert leaf_b.input("b").get("value") == "0.8, 0.1, 0.3"
    assert leaf_a.input("a").get("interfacename") == "x"
    assert mid.output_port("color").get("nodename") is not None
    assert graph.output_port("value").get("nodegraph") == "mid"

    reset_blender()
    again, result = import_materialx(str(out))
    assert result is not None, again.errors
    reimported = result.groups["top"]
    assert _nesting(reimported) == before_nesting
    after = _renders(reimported)
    for name, pixels in before.items():
        assert max(abs(a - b) for a, b in zip(pixels, after[name], strict=True)) <= 1e-4, name


def test_flatten_option_writes_no_nesting(tmp_path):
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    top = build_nested()
    out = tmp_path / "flat.mtlx"
    export_materialx(out, (), (top,), ExportOptions(flatten=True))
    doc = read_file(out)
    assert [g.name for g in doc.nodegraphs()] == ["top"]
    assert doc.child("top").nodegraphs() == []
    mx = pytest.importorskip("MaterialX")
    mdoc = mx.createDocument()
    mx.readFromXmlFile(mdoc, str(out))
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    mdoc.setDataLibrary(lib)
    valid, message = mdoc.validate()
    assert valid, message


def test_headless_export_and_publish(tmp_path):
    import bpy

    reset_blender()
    build_nested()
    blend = tmp_path / "nested.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "out.mtlx"
    proc = subprocess.run([sys.executable, str(ROOT / "addon" / "cli.py"), "export", str(blend), "-o", str(out),
                           "--node-group", "top"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "<nodegraph name=\"leafA\"" in out.read_text()
    lib = tmp_path / "lib.mtlx"
    proc = subprocess.run([sys.executable, str(ROOT / "addon" / "cli.py"), "publish", str(blend), "--node-group",
                           "mid", "-o", str(lib)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = subprocess.run([sys.executable, str(ROOT / "addon" / "cli.py"), "export", str(blend), "-o", str(out),
                           "--node-group", "missing"], capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and "no node group named 'missing'" in proc.stderr


def test_published_definition_instantiates_the_group(tmp_path):
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.exp.publish import publish
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output
    from mtlx_bridge.mtlx_core.library import Library, load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.validate import validate_document

    reset_blender()
    top = build_nested()
    mid = top.nodes["mid"].node_tree
    expected = render_group_output(top, "color", size=4).pixel(1, 1)
    lib_path = publish(mid, tmp_path / "lib" / "mid_def.mtlx") if (tmp_path / "lib").mkdir() is None else None
    lib_doc = read_file(lib_path)
    nodedef = lib_doc.child("ND_mid")
    assert nodedef is not None and nodedef.get("node") == "mid"
    assert [i.name for i in nodedef.inputs()] == ["x"]
    assert [o.name for o in nodedef.outputs()] == ["color", "value"]
    assert lib_doc.child("NG_mid").get("nodedef") == "ND_mid"
    library = load_library([str(tmp_path / "lib")])
    assert "ND_mid" in library.nodedefs
    assert [i for i in validate_document(lib_doc, library) if i.severity.value == "error"] == []
    use = tmp_path / "use.mtlx"
    use.write_text('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
                   '    <mid name="m" type="multioutput">\n      <input name="x" type="float" value="0.3" />\n'
                   '    </mid>\n    <output name="out" type="color3" nodename="m" output="color" />\n'
                   '  </nodegraph>\n</materialx>\n')
    reset_blender()
    report, result = import_materialx(str(use), ImportOptions(search_paths=(str(tmp_path / "lib"),)))
    assert result is not None, report.errors
    assert report.unsupported == []
    node = result.groups["G"].nodes["m"]
    assert node.node_tree.name.startswith("mx/ND_mid")
    got = render_group_output(result.groups["G"], "out", size=4).pixel(1, 1)
    assert got[:3] == pytest.approx(expected[:3], abs=1e-4)
    assert isinstance(library, Library)


def test_an_export_leaves_nothing_for_the_cycle_collector(tmp_path):
    """An export's documents and elements are cyclic garbage when it ends: it frees them itself, in one young
    pass, before they can wait for a full collector pass over every object in Blender."""
    import gc

    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.model import paused_collection

    reset_blender()
    report, result = import_materialx(str(ROOT / "samples" / "nested_three_level.mtlx"))  # a source record too
    assert result is not None, report.errors
    groups = [g for k, g in result.groups.items() if "/" not in k]
    export_materialx(tmp_path / "warm.mtlx", (), groups)  # lazily imported modules and caches are not the export's
    gc.collect()
    with paused_collection():
        export_materialx(tmp_path / "out.mtlx", (), groups)
        assert gc.collect() == 0
