"""color4/vector4 through Blender and back: the 4th channel travels on its companion Float socket (``<port>.w``,
imp/channels.py) through graph interfaces, nested graphs, links and values, renders as the core evaluates it,
and comes back as one 4-channel port on export, edits included."""

from __future__ import annotations

import pytest

from tests.bpy.harness import import_text, render_output, reset_blender

pytestmark = pytest.mark.bpy
SIZE = 4
DOC = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <input name="fg" type="color4" value="0.2, 0.4, 0.6, 0.5" />
    <input name="offset" type="vector4" value="0.1, 0.2, 0.3, 0.4" />
    <texcoord name="uv" type="vector2" />
    <separate2 name="uvs" type="multioutput">
      <input name="in" type="vector2" nodename="uv" />
    </separate2>
    <combine4 name="bgc" type="color4">
      <input name="in1" type="float" value="0.9" />
      <input name="in2" type="float" nodename="uvs" output="outy" />
      <input name="in3" type="float" value="0.3" />
      <input name="in4" type="float" nodename="uvs" output="outx" />
    </combine4>
    <over name="merge" type="color4">
      <input name="fg" type="color4" interfacename="fg" />
      <input name="bg" type="color4" nodename="bgc" />
    </over>
    <nodegraph name="inner">
      <input name="v" type="vector4" interfacename="offset" />
      <add name="shifted" type="vector4">
        <input name="in1" type="vector4" interfacename="v" />
        <input name="in2" type="float" value="0.5" />
      </add>
      <output name="o" type="vector4" nodename="shifted" />
    </nodegraph>
    <convert name="asColor" type="color4">
      <input name="in" type="vector4" nodegraph="inner" output="o" />
    </convert>
    <multiply name="prod" type="color4">
      <input name="in1" type="color4" nodename="merge" />
      <input name="in2" type="color4" nodename="asColor" />
    </multiply>
    <multiply name="final" type="color4">
      <input name="in1" type="color4" nodename="prod" />
      <input name="in2" type="color4" value="1, 0.5, 1, 0.8" />
    </multiply>
    <separate4 name="parts" type="multioutput">
      <input name="in" type="color4" nodename="final" />
    </separate4>
    <multiply name="scaled" type="float">
      <input name="in1" type="float" nodename="parts" output="outr" />
      <input name="in2" type="float" value="2" />
    </multiply>
    <output name="out" type="color4" nodename="final" />
    <output name="alpha" type="float" nodename="parts" output="outa" />
    <output name="red2" type="float" nodename="scaled" />
  </nodegraph>
</materialx>
"""


def _expected(path, output: str, uv: tuple[float, float]):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    return Evaluator(read_file(path), load_library()).evaluate_path(f"G/{output}", at=uv).value


def _check_renders(result, path) -> None:
    """Every pixel of G/out (colour and companion) and G/alpha against the evaluator."""
    colour = render_output(result, "G", "out", SIZE)
    fourth = render_output(result, "G", "out.w", SIZE)
    alpha = render_output(result, "G", "alpha", SIZE)
    for y in range(SIZE):
        for x in range(SIZE):
            uv = colour.uv_of_pixel(x, y)
            want = _expected(path, "out", uv)
            got = (*colour.pixel(x, y)[:3], fourth.pixel(x, y)[0])
            assert max(abs(a - b) for a, b in zip(got, want, strict=True)) < 1e-5, (uv, got, want)
            assert abs(alpha.pixel(x, y)[0] - _expected(path, "alpha", uv)) < 1e-5, uv


def _import(tmp_path):
    reset_blender()
    report, result = import_text(DOC, "four.mtlx", str(tmp_path))
    assert result is not None and not report.unsupported, report.errors
    return report, result, tmp_path / "four.mtlx"


def test_the_fourth_channel_renders_as_evaluated(tmp_path):
    report, result, path = _import(tmp_path)
    group = result.groups["G"]
    sockets = [(s.name, s.socket_type) for s in group.interface.items_tree if s.item_type == "SOCKET"]
    assert ("fg.w", "NodeSocketFloat") in sockets and ("out.w", "NodeSocketFloat") in sockets
    assert not [w for w in report.warnings if "has no Blender socket" in w]
    _check_renders(result, path)


def test_import_then_export_gives_the_document_back(tmp_path):
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    report, _result, path = _import(tmp_path)
    out = tmp_path / "out.mtlx"
    export = export_materialx(out, *imported_from(report.source), source=report.source)
    assert export.unsupported == []
    assert first_difference(read_file(path), read_file(out)) is None


def test_an_edited_fourth_channel_is_exported_and_renders(tmp_path):
    """Alpha edited on the companions (a graph input's default, a node's input) is the 4th component written."""
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    report, result, _path = _import(tmp_path)
    group = result.groups["G"]
    item = next(s for s in group.interface.items_tree if s.item_type == "SOCKET" and s.name == "fg.w")
    item.default_value = 0.125
    group.nodes["final"].inputs["in2.w"].default_value = 0.25
    out = tmp_path / "edited.mtlx"
    export_materialx(out, *imported_from(report.source), source=report.source)
    doc = read_file(out)
    graph = doc.child("G")
    assert graph.input("fg").get("value") == "0.2, 0.4, 0.6, 0.125"
    assert graph.child("final").input("in2").get("value") == "1, 0.5, 1, 0.25"
    reset_blender()
    report, again = import_materialx(str(out))
    assert again is not None and not report.unsupported
    _check_renders(again, out)


def test_a_link_from_the_fourth_channel_alone_is_reported_not_misspelled(tmp_path):
    """MaterialX connects whole ports: a float input linked to a companion output alone can't be written as a
    connection (it would name a color4 output, or an output that doesn't exist); export says so."""
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    report, result, _path = _import(tmp_path)
    group = result.groups["G"]
    ident = recipe_for(load_library().nodedefs["ND_multiply_float"]).inputs["in2"][0][1]  # a native Math node
    target = next(s for s in group.nodes["scaled"].inputs if s.identifier == ident)
    group.links.new(group.nodes["final"].outputs["out.w"], target)
    out = tmp_path / "alpha_link.mtlx"
    export = export_materialx(out, *imported_from(report.source), source=report.source)
    assert any("4th channel alone" in w for w in export.warnings), export.warnings
    attrs = read_file(out).child("G").child("scaled").input("in2").attrs
    assert "nodename" not in attrs and "output" not in attrs
