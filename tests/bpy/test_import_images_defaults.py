"""Import semantics MaterialX defines and Blender lacks: a missing image renders its ``default``; a nodegraph
input's ``defaultgeomprop`` reads the geometry; a top-level graph rendered alone reads the inputs the document
wires into it. Each runs the CLI as a subprocess, reopens the saved .blend and renders it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from tests.bpy.harness import ReopenedGroups, bridge, render_output, reopen
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

MISSING = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <image name="img" type="color3">
      <input name="file" type="filename" value="textures/nothere.png" />
      <input name="default" type="color3" value="0.2, 0.4, 0.6" />
    </image>
    <image name="imgf" type="float">
      <input name="file" type="filename" value="nothere_f.png" />
      <input name="default" type="float" value="0.3" />
    </image>
    <tiledimage name="tiled" type="color3">
      <input name="file" type="filename" value="nothere_t.png" />
      <input name="default" type="color3" value="0.1, 0.5, 0.9" />
      <input name="uvtiling" type="vector2" value="2, 2" />
    </tiledimage>
    <image name="plain" type="color3">
      <input name="file" type="filename" value="nothere_p.png" />
    </image>
    <output name="c" type="color3" nodename="img" />
    <output name="f" type="float" nodename="imgf" />
    <output name="t" type="color3" nodename="tiled" />
    <output name="p" type="color3" nodename="plain" />
  </nodegraph>
</materialx>
"""


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return run_addon_cli(*args, cwd=cwd)


def test_missing_image_renders_default_and_export_keeps_file(tmp_path):
    doc = tmp_path / "missing.mtlx"
    doc.write_text(MISSING)
    blend = tmp_path / "missing.blend"
    proc = _cli("import", str(doc), "-o", str(blend), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # One warning per image, naming the element and the file.
    for where, name in (("G/img", "textures/nothere.png"), ("G/imgf", "nothere_f.png"),
                        ("G/plain", "nothere_p.png"), ("G/tiled", "nothere_t.png")):
        line = next((ln for ln in proc.stderr.splitlines() if where in ln and f"'{name}' not found" in ln), None)
        assert line is not None and "`default`" in line, proc.stderr

    bpy = reopen(blend)
    result = ReopenedGroups(bpy)
    for output, expected in (("c", (0.2, 0.4, 0.6)), ("f", (0.3, 0.3, 0.3)), ("t", (0.1, 0.5, 0.9)),
                             ("p", (0.0, 0.0, 0.0))):
        pixels = render_output(result, "G", output, size=4)
        for y in range(4):
            for x in range(4):
                assert pixels.pixel(x, y)[:3] == pytest.approx(expected, abs=1e-6), (output, x, y)
    # Nothing magenta-prone is left: no file image points at a path that isn't there.
    assert not [i for i in bpy.data.images if i.source == "FILE"]

    out = tmp_path / "out"
    out.mkdir()
    exported = out / "missing.mtlx"
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    from mtlx_bridge.mtlx_core.read import read_file

    written = read_file(exported)
    files = {el.parent.name: el.value for el in written.walk() if getattr(el, "type", "") == "filename"}
    # The written file names still name the same files (rebased onto the export's folder), defaults kept.
    assert files == {"img": "../textures/nothere.png", "imgf": "../nothere_f.png", "tiled": "../nothere_t.png",
                     "plain": "../nothere_p.png"}
    graph = written.child("G")
    assert graph.child("img").input("default").value == "0.2, 0.4, 0.6"
    assert graph.child("tiled").input("default").value == "0.1, 0.5, 0.9"


GEOMPROP = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="outer">
    <nodegraph name="inner">
      <input name="uv" type="vector2" defaultgeomprop="UV0" />
      <output name="o" type="vector2" interfacename="uv" />
    </nodegraph>
    <output name="o" type="vector2" nodegraph="inner" output="o" />
  </nodegraph>
</materialx>
"""


def test_nodegraph_input_defaultgeomprop_reads_texcoord(tmp_path):
    doc = tmp_path / "geomprop.mtlx"
    doc.write_text(GEOMPROP)
    blend = tmp_path / "geomprop.blend"
    proc = _cli("import", str(doc), "-o", str(blend), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    bpy = reopen(blend)
    pixels = render_output(ReopenedGroups(bpy), "outer", "o", size=4)
    for y in range(4):
        for x in range(4):
            u, v = pixels.uv_of_pixel(x, y)
            assert pixels.pixel(x, y)[:3] == pytest.approx((u, v, 0.0), abs=1e-5), (x, y)
    # The helper reading UV0 is the importer's: the export leaves the input as the document wrote it.
    exported = tmp_path / "geomprop.export.mtlx"
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert exported.read_text() == GEOMPROP


TOP_GEOMPROP = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="uvgraph">
    <input name="uv" type="vector2" defaultgeomprop="UV0" />
    <convert name="c" type="color3">
      <input name="in" type="vector2" interfacename="uv" />
    </convert>
    <output name="o" type="color3" nodename="c" />
  </nodegraph>
</materialx>
"""


def test_top_level_graph_input_defaultgeomprop_renders_texcoord(tmp_path):
    """A top-level graph rendered alone: its unconnected input reads UV0 where the document uses it."""
    doc = tmp_path / "top.mtlx"
    doc.write_text(TOP_GEOMPROP)
    exr = tmp_path / "top.exr"
    blend = tmp_path / "top.blend"
    proc = _cli("import", str(doc), "-o", str(blend), "--render", str(exr), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    bpy = reopen(blend)
    image = bpy.data.images.load(str(exr))
    try:
        width, pixels = image.size[0], list(image.pixels)
    finally:
        bpy.data.images.remove(image)
    for x, y in ((0, 0), (width - 1, 0), (5, width - 3)):
        u, v = 0.25 + 0.5 * (x + 0.5) / width, 0.25 + 0.5 * (y + 0.5) / width  # the recipe plane's UVs
        i = (y * width + x) * 4
        assert pixels[i : i + 3] == pytest.approx((u, v, 0.0), abs=1e-5), (x, y)
    exported = tmp_path / "top.export.mtlx"
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert exported.read_text() == TOP_GEOMPROP


WIRED = """<?xml version="1.0"?>
<materialx version="1.39">
  <constant name="tint" type="color3">
    <input name="value" type="color3" value="0.25, 0.5, 0.75" />
  </constant>
  <nodegraph name="shade">
    <input name="base" type="color3" value="1, 0, 0" nodename="tint" />
    <input name="gain" type="float" value="0.5" />
    <multiply name="m" type="color3">
      <input name="in1" type="color3" interfacename="base" />
      <input name="in2" type="float" interfacename="gain" />
    </multiply>
    <output name="out" type="color3" nodename="m" />
  </nodegraph>
</materialx>
"""


def test_graph_rendered_alone_reads_document_wired_inputs(tmp_path):
    doc = tmp_path / "wired.mtlx"
    doc.write_text(WIRED)
    bridge()
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    expected = Evaluator(read_file(doc), load_library()).evaluate_path("shade/out").value
    assert tuple(expected) == pytest.approx((0.125, 0.25, 0.375))
    exr = tmp_path / "wired.exr"
    proc = _cli("import", str(doc), "-o", str(tmp_path / "wired.blend"), "--render", str(exr), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import bpy

    image = bpy.data.images.load(str(exr))
    try:
        pixels = list(image.pixels)
    finally:
        bpy.data.images.remove(image)
    assert pixels[:3] == pytest.approx(expected, abs=1e-5)
    # The render's scratch copy of the document group and its material are not left in the saved file.
    reopen(tmp_path / "wired.blend")
    assert not [m.name for m in bpy.data.materials]
    assert sorted(g.name for g in bpy.data.node_groups) == ["shade", "wired (document)"]


def test_import_report_names_the_library_version_of_an_older_document(tmp_path):
    doc = tmp_path / "old.mtlx"
    doc.write_text(WIRED.replace('version="1.39"', 'version="1.38"'))
    report = tmp_path / "report.json"
    proc = _cli("import", str(doc), "-o", str(tmp_path / "old.blend"), "--report", str(report), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads(report.read_text())
    assert [(u["category"], u["version"]) for u in data["library_versions"]] == [("constant", "1.39"),
                                                                                 ("multiply", "1.39")]
    assert any("library MaterialX 1.39" in ln and "of this 1.38 document: constant, multiply" in ln
               for ln in data["info"]), data["info"]
