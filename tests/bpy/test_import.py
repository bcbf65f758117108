"""Blender import: the structure contract, and renders that agree with the core's evaluation."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.bpy.harness import ROOT, bridge, render_output, reset_blender

pytestmark = pytest.mark.bpy
SAMPLES = ROOT / "samples"


@pytest.fixture()
def imported():
    """Import a sample into a fresh Blender; returns (report, result)."""
    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    def run(name: str):
        reset_blender()
        report, result = import_materialx(str(SAMPLES / name))
        assert result is not None, report.errors
        return report, result

    return run


def _sockets(group, in_out: str) -> list:
    return [i for i in group.interface.items_tree if i.item_type == "SOCKET" and i.in_out == in_out]


def test_nested_graph_becomes_nested_groups(imported):
    import bpy

    imported("nested_seed.mtlx")
    parent = bpy.data.node_groups["parentNG"]
    child = bpy.data.node_groups["parentNG/childNG"]
    assert parent.bl_idname == child.bl_idname == "ShaderNodeTree"
    group_node = parent.nodes["childNG"]
    assert group_node.bl_idname == "ShaderNodeGroup"
    assert group_node.node_tree == child
    assert [s.name for s in _sockets(parent, "INPUT")] == ["parentNGInput"]
    assert tuple(_sockets(parent, "INPUT")[0].default_value)[:3] == pytest.approx((1, 1, 0.2))
    assert [s.name for s in _sockets(parent, "OUTPUT")] == ["parentNGOutput"]
    assert [s.name for s in _sockets(child, "INPUT")] == ["childNGInput"]
    # interfacename on the child's input goes through the parent's Group Input node.
    link = next(lk for lk in parent.links if lk.to_node == group_node)
    assert link.from_node.bl_idname == "NodeGroupInput" and link.from_socket.name == "parentNGInput"
    # The parent's output reads the child group node's output socket.
    out_link = next(lk for lk in parent.links if lk.to_node.bl_idname == "NodeGroupOutput")
    assert out_link.from_node == group_node and out_link.from_socket.name == "childNGOutput"
    multiply = child.nodes["multiplyNode"]
    assert multiply["mtlx_category"] == "multiply"
    assert multiply["mtlx_name_path"] == "parentNG/childNG/multiplyNode"
    assert child["mtlx_name_path"] == "parentNG/childNG"


def test_sibling_to_child_link_and_multi_output(imported):
    import bpy

    _, _ = imported("nested_three_level.mtlx")
    top = bpy.data.node_groups["topNG"]
    mid_node = top.nodes["midNG"]
    # Configuration 1: the sibling node 'base' feeds the child group node's input.
    link = next(lk for lk in top.links if lk.to_node == mid_node and lk.to_socket.name == "midIn")
    assert link.from_node.name == "base"
    mid = bpy.data.node_groups["topNG/midNG"]
    leaf_node = mid.nodes["leafNG"]
    assert [s.name for s in leaf_node.outputs if s.identifier != "__extend__"] == ["scaledOut", "offsetOut"]
    # Configuration 2: a node reads the child's second output.
    link = next(lk for lk in mid.links if lk.to_node.name == "mixed")
    assert link.from_node == leaf_node and link.from_socket.name == "offsetOut"


def test_taken_name_gets_suffixed(imported):
    import bpy

    reset_blender()
    bpy.data.node_groups.new("parentNG", "ShaderNodeTree")
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    _, result = import_materialx(str(SAMPLES / "nested_seed.mtlx"))
    assert result.groups["parentNG"].name.startswith("parentNG.")
    assert result.groups["parentNG"].nodes["childNG"].node_tree == result.groups["parentNG/childNG"]


@pytest.mark.parametrize(("sample", "graph", "output", "expected"), [
    ("nested_seed.mtlx", "parentNG", "parentNGOutput", (0.2, 1.0, 0.2)),
    ("nested_three_level.mtlx", "topNG", "topOut", (0.0625, 0.05625, 0.325)),
    ("nested_three_level.mtlx", "topNG", "topPass", (0.2, 0.4, 0.6)),
    ("nested_material.mtlx", "shadingNG", "baseColorOut", (0.64, 0.32, 0.16)),
    ("nested_material.mtlx", "shadingNG", "roughnessOut", (0.35, 0.35, 0.35)),
])
def test_render_matches_documented_value(imported, sample, graph, output, expected):
    _, result = imported(sample)
    pixel = render_output(result, graph, output).pixel(1, 1)
    assert pixel[:3] == pytest.approx(expected, abs=1e-4)


def _graph_outputs(doc):
    for graph in doc.nodegraphs():
        if not graph.is_functional:
            for out in graph.outputs():
                yield graph, out


@pytest.mark.parametrize("sample", sorted(p.name for p in SAMPLES.glob("*.mtlx")))
def test_render_matches_core_eval(imported, sample):
    """Every constant-evaluable output of every sample renders as the core evaluates it (1e-4)."""
    evaluate = pytest.importorskip("mtlx_bridge.mtlx_core.evaluate")
    from mtlx_bridge.mtlx_core.errors import MtlxEvalError
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    _, result = imported(sample)
    doc = read_file(SAMPLES / sample)
    evaluator = evaluate.Evaluator(doc, load_library())
    compared = 0
    for graph, out in _graph_outputs(doc):
        try:
            value = evaluator.evaluate_path(out.name_path).value
        except MtlxEvalError:
            continue
        expected = tuple(value) if isinstance(value, tuple) else (float(value),) * 3
        pixel = render_output(result, graph.name_path, out.name).pixel(1, 1)
        assert pixel[:3] == pytest.approx(expected[:3], abs=1e-4), out.name_path
        compared += 1
    if sample != "nested_inherited_image.mtlx":
        assert compared > 0


def test_headless_cli_import(tmp_path):
    out = tmp_path / "seed.blend"
    report = tmp_path / "report.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "addon" / "cli.py"), "import", str(SAMPLES / "nested_seed.mtlx"),
         "-o", str(out), "--report", str(report)],
        capture_output=True, text=True, check=False, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert out.is_file()
    data = json.loads(report.read_text())
    for key in ("materials", "node_groups", "nodes", "max_depth", "unsupported", "warnings", "errors"):
        assert key in data
    assert data["node_groups"] == ["parentNG/childNG", "parentNG"]
    assert data["max_depth"] == 2
    assert data["unsupported"] == []


def test_headless_cli_reports_document_errors(tmp_path):
    bad = tmp_path / "bad.mtlx"
    bad.write_text('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="g">\n'
                   '    <output name="o" type="float" nodename="missing" />\n  </nodegraph>\n</materialx>\n')
    proc = subprocess.run([sys.executable, str(ROOT / "addon" / "cli.py"), "import", str(bad), "-o",
                           str(tmp_path / "x.blend")], capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert f"{bad}:4: error:" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x.blend").exists()


def test_an_import_leaves_nothing_for_the_cycle_collector(imported):
    """What an import allocates goes when it ends (the pipeline releases the document, the readers unset their
    parsers' handlers): a cycle left behind would cost a full collector pass over every object in Blender later."""
    import gc

    from mtlx_bridge.addon.imp.pipeline import import_materialx  # (the fixture loaded the package)
    from mtlx_bridge.mtlx_core.model import paused_collection

    imported("nested_material.mtlx")  # once first: lazily imported modules and caches are not the import's
    reset_blender()
    gc.collect()
    with paused_collection():
        report, result = import_materialx(str(SAMPLES / "nested_three_level.mtlx"))
        assert result is not None, report.errors
        del report, result
        assert gc.collect() == 0


def test_nodes_are_placed_where_the_document_says_or_in_columns(tmp_path):
    """xpos/ypos become locations (times LOCATION_SCALE, y down); nodes without them go in columns by depth, and
    the group's input and output nodes sit at either end (layout.py writes them all in one foreach_set)."""
    import bpy

    bridge()
    from mtlx_bridge.addon.imp.layout import COLUMN_WIDTH
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.imp.plan_data import LOCATION_SCALE

    path = tmp_path / "placed.mtlx"
    path.write_text("""<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="g">
    <input name="x" type="float" value="0.5" />
    <multiply name="a" type="float" xpos="1.5" ypos="2"><input name="in1" type="float" interfacename="x" /></multiply>
    <add name="b" type="float"><input name="in1" type="float" nodename="a" /></add>
    <add name="c" type="float"><input name="in1" type="float" nodename="b" /></add>
    <multiply name="d" type="float" xpos="-3" ypos="0.25"><input name="in1" type="float" nodename="c" /></multiply>
    <output name="y" type="float" nodename="d" />
  </nodegraph>
</materialx>
""")
    reset_blender()
    report, result = import_materialx(str(path))
    assert result is not None, report.errors
    nodes = bpy.data.node_groups["g"].nodes
    assert tuple(nodes["a"].location) == pytest.approx((1.5 * LOCATION_SCALE, -2 * LOCATION_SCALE))
    assert tuple(nodes["d"].location) == pytest.approx((-3 * LOCATION_SCALE, -0.25 * LOCATION_SCALE))
    # Columns count from the graph's first nodes (a, in column 1, though placed itself): b in 2, c in 3.
    assert tuple(nodes["b"].location) == pytest.approx((2 * COLUMN_WIDTH, 0.0))
    assert tuple(nodes["c"].location) == pytest.approx((3 * COLUMN_WIDTH, 0.0))
    group_input = next(n for n in nodes if n.bl_idname == "NodeGroupInput")
    group_output = next(n for n in nodes if n.bl_idname == "NodeGroupOutput")
    assert tuple(group_input.location) == pytest.approx((0.0, 0.0))
    assert tuple(group_output.location) == pytest.approx((4 * COLUMN_WIDTH, 0.0))
