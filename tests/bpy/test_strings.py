"""String and filename nodes (constant, dot, geompropvalueuniform, UsdPrimvarReader) and string graph ports
(imp/strings.py): each string is resolved when the document is planned, so an image loads the file a constant, a
dot, a graph interface or a primvar reader's fallback names, and nothing is a placeholder; the round trip gives
the document back. The CLI runs as a subprocess; the saved .blend is reopened and rendered."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.bpy.harness import ReopenedGroups, bridge, render_output, reopen
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

# Four 2 x 2 textures of one colour each, in tex/ beside the document: which one an image loaded shows in its render.
COLOURS = {"red": (0.8, 0.1, 0.1), "green": (0.1, 0.8, 0.1), "blue": (0.1, 0.1, 0.8), "grey": (0.5, 0.5, 0.5)}

STRINGS = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G" fileprefix="tex/">
    <input name="file" type="filename" value="red.png" colorspace="srgb_texture" />
    <input name="attr" type="string" value="heat" />
    <constant name="name" type="filename">
      <input name="value" type="filename" value="green.png" />
    </constant>
    <dot name="pass" type="filename">
      <input name="in" type="filename" nodename="name" />
    </dot>
    <image name="img_constant" type="color3">
      <input name="file" type="filename" nodename="pass" />
    </image>
    <nodegraph name="inner">
      <input name="file" type="filename" interfacename="file" />
      <image name="img_interface" type="color3">
        <input name="file" type="filename" interfacename="file" />
      </image>
      <output name="c" type="color3" nodename="img_interface" />
      <output name="name" type="filename" interfacename="file" />
    </nodegraph>
    <UsdPrimvarReader name="primvar" type="filename">
      <input name="varname" type="string" value="albedo" />
      <input name="fallback" type="filename" value="blue.png" />
    </UsdPrimvarReader>
    <image name="img_primvar" type="color3">
      <input name="file" type="filename" nodename="primvar" />
    </image>
    <geompropvalueuniform name="uniform" type="filename">
      <input name="geomprop" type="string" value="albedo_map" />
      <input name="default" type="filename" value="grey.png" />
    </geompropvalueuniform>
    <image name="img_uniform" type="color3">
      <input name="file" type="filename" nodename="uniform" />
    </image>
    <constant name="attrname" type="string">
      <input name="value" type="string" interfacename="attr" />
    </constant>
    <geompropvalue name="attr_value" type="float">
      <input name="geomprop" type="string" nodename="attrname" />
    </geompropvalue>
    <output name="from_constant" type="color3" nodename="img_constant" />
    <output name="from_interface" type="color3" nodegraph="inner" output="c" />
    <output name="from_primvar" type="color3" nodename="img_primvar" />
    <output name="from_uniform" type="color3" nodename="img_uniform" />
    <output name="from_attr" type="float" nodename="attr_value" />
    <output name="file_name" type="filename" nodename="pass" />
    <output name="inner_name" type="filename" nodegraph="inner" output="name" />
  </nodegraph>
</materialx>
"""
# Graph output -> (image node, the group holding it, the texture it must load).
LOADS = {"from_constant": ("img_constant", "G", "green"), "from_interface": ("img_interface", "G/inner", "red"),
         "from_primvar": ("img_primvar", "G", "blue"), "from_uniform": ("img_uniform", "G", "grey")}

MATERIAL = """<?xml version="1.0"?>
<materialx version="1.39" fileprefix="tex/">
  <constant name="albedo_file" type="filename">
    <input name="value" type="filename" value="blue.png" />
  </constant>
  <image name="albedo" type="color3">
    <input name="file" type="filename" nodename="albedo_file" />
  </image>
  <standard_surface name="SR" type="surfaceshader">
    <input name="base_color" type="color3" nodename="albedo" />
  </standard_surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
  <constant name="finish" type="string">
    <input name="value" type="string" value="brushed" />
  </constant>
  <output name="finish_name" type="string" nodename="finish" />
</materialx>
"""


def _textures(folder: Path) -> None:
    import bpy

    (folder / "tex").mkdir(parents=True, exist_ok=True)
    for name, rgb in COLOURS.items():
        image = bpy.data.images.new(name, 2, 2, alpha=True)
        image.pixels.foreach_set([*rgb, 1.0] * 4)
        image.filepath_raw = str(folder / "tex" / f"{name}.png")
        image.file_format = "PNG"
        image.save()
        bpy.data.images.remove(image)


def _document(folder: Path, text: str, name: str) -> Path:
    _textures(folder)
    doc = folder / name
    doc.write_text(text)
    return doc


def _import(doc: Path) -> dict:
    blend, report = doc.with_suffix(".blend"), doc.with_suffix(".json")
    proc = run_addon_cli("import", doc, "-o", blend, "--report", report, cwd=doc.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(report.read_text())


def _export_beside(doc: Path) -> str:
    """Export the imported .blend beside the document (its relative file names stay as written) and read it."""
    exported = doc.with_name(doc.stem + ".export.mtlx")
    proc = run_addon_cli("export", doc.with_suffix(".blend"), "-o", exported, cwd=doc.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return exported.read_text()


def _dominant(rgb, colour: str) -> bool:
    """The rendered colour is the texture's: its strong channel well above the others (grey: all equal)."""
    if colour == "grey":
        return max(rgb) - min(rgb) < 1e-6 and min(rgb) > 0.1
    strong = "rgb".index(colour[0])
    return all(rgb[strong] > 3 * rgb[i] for i in range(3) if i != strong)


def test_strings_resolve_at_import_and_images_load_the_folded_files(tmp_path):
    doc = _document(tmp_path, STRINGS, "strings.mtlx")
    report = _import(doc)
    assert report["unsupported"] == [] and report["warnings"] == [], report
    notes = [line for line in report["info"] if "string geometric property" in line]
    assert len(notes) == 2 and any("(G/uniform)" in n for n in notes) and any("(G/primvar)" in n for n in notes)

    bpy = reopen(doc.with_suffix(".blend"))
    groups = {g.get("mtlx_name_path", g.name): g for g in bpy.data.node_groups}
    for output, (node_name, group, colour) in LOADS.items():
        image = groups[group].nodes[node_name].image
        assert image is not None, node_name
        assert os.path.samefile(bpy.path.abspath(image.filepath), tmp_path / "tex" / f"{colour}.png"), node_name
        assert tuple(image.size) == (2, 2), node_name  # the file really loaded
        pixels = render_output(ReopenedGroups(bpy), "G", output, size=2)
        assert _dominant(pixels.pixel(0, 0)[:3], colour), (output, pixels.pixel(0, 0))
    # The colour space of the filename input (on the graph's interface) is the image's.
    assert groups["G/inner"].nodes["img_interface"].image.colorspace_settings.name == "sRGB"
    # A string constant fed from the interface names the attribute a geompropvalue reads.
    assert groups["G"].nodes["attr_value"].attribute_name == "heat"
    # The string nodes are labelled with what they pass on, none is a placeholder.
    labels = {n.name: n.label for n in groups["G"].nodes if n.name in ("name", "pass", "uniform", "attrname")}
    assert labels == {"name": "tex/green.png", "pass": "tex/green.png", "uniform": "tex/grey.png",
                      "attrname": "heat"}
    assert not [g.name for g in bpy.data.node_groups if g.get("mtlx_placeholder")]


def test_strings_round_trip_gives_the_document_back(tmp_path):
    doc = _document(tmp_path, STRINGS, "strings.mtlx")
    _import(doc)
    assert _export_beside(doc) == STRINGS  # string outputs and interface inputs included


def test_document_level_string_constant_feeds_a_material(tmp_path):
    doc = _document(tmp_path, MATERIAL, "material.mtlx")
    report = _import(doc)
    assert report["unsupported"] == [] and report["warnings"] == [], report
    bpy = reopen(doc.with_suffix(".blend"))
    tree = bpy.data.materials["M"].node_tree
    image = tree.nodes["albedo"].image
    assert os.path.samefile(bpy.path.abspath(image.filepath), tmp_path / "tex" / "blue.png")
    assert tuple(image.size) == (2, 2)
    document = next(g for g in bpy.data.node_groups if g.get("mtlx_document"))
    assert document.nodes["finish"].label == "brushed"  # a loose string constant, in the document's group
    assert _export_beside(doc) == MATERIAL


def _has_string_sockets() -> bool:
    import bpy

    group = bpy.data.node_groups.new(".string probe", "ShaderNodeTree")
    try:
        group.interface.new_socket("s", in_out="INPUT", socket_type="NodeSocketString")
        return True
    except TypeError:
        return False
    finally:
        bpy.data.node_groups.remove(group)


def test_string_sockets_where_blender_has_them(tmp_path):
    """Planned with ``string_sockets`` (Blender 5.3: group interfaces take String sockets), string ports of groups
    are String sockets holding their values, linked as the document links them, and export gives the document
    back from them."""
    import bpy

    bridge()
    if not _has_string_sockets():
        pytest.skip("this Blender's shader group interfaces have no String sockets")
    from mtlx_bridge.addon.context import ImportContext, ImportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.builder import build_plan
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    doc_path = _document(tmp_path, STRINGS, "strings.mtlx")
    ctx = ImportContext(str(doc_path), ImportOptions())
    ctx.document = read_file(str(doc_path))
    plan = plan_document(ctx.document, load_library(ctx.library_folders), string_sockets=True)
    result = build_plan(plan, ctx)
    assert result.warnings == [] and plan.unsupported == []
    group = result.groups["G"]
    strings = {(s.in_out, s.name): s.default_value for s in group.interface.items_tree
               if s.bl_socket_idname == "NodeSocketString"}
    assert strings == {("INPUT", "file"): "red.png", ("INPUT", "attr"): "heat", ("OUTPUT", "file_name"): "",
                       ("OUTPUT", "inner_name"): ""}
    assert group.nodes["name"].inputs["value"].default_value == "green.png"
    assert group.nodes["primvar"].inputs["fallback"].default_value == "blue.png"
    out = next(n for n in group.nodes if n.bl_idname == "NodeGroupOutput")
    assert out.inputs["file_name"].links[0].from_node.name == "pass"
    assert out.inputs["inner_name"].links[0].from_node.name == "inner"
    assert group.nodes["pass"].inputs["in"].links[0].from_node.name == "name"
    image = group.nodes["img_constant"].image
    assert os.path.samefile(bpy.path.abspath(image.filepath), tmp_path / "tex" / "green.png")
    exported = tmp_path / "sockets.export.mtlx"
    export_materialx(str(exported), node_groups=[group])
    assert exported.read_text() == STRINGS


COMPUTED = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodedef name="ND_pick_filename" node="pick">
    <input name="index" type="integer" value="0" />
    <output name="out" type="filename" />
  </nodedef>
  <nodegraph name="G">
    <pick name="chooser" type="filename" />
    <image name="img" type="color3">
      <input name="file" type="filename" nodename="chooser" />
    </image>
    <output name="c" type="color3" nodename="img" />
  </nodegraph>
</materialx>
"""


def test_a_string_computed_by_a_node_is_said_and_left_unset(tmp_path):
    bridge()
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_string

    plan = plan_document(read_string(COMPUTED, str(tmp_path / "computed.mtlx")), load_library())
    said = [i for i in plan.issues if "can't be known before rendering" in i.message]
    assert [(i.name_path, i.line) for i in said] == [("G/img/file", 10)]
    image = next(n for n in plan.tree("G").nodes if n.name == "img")
    assert "file" not in image.props.get("mtlx_strings", {})
