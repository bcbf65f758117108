"""The OSL fallback (import option approximate="osl"): a node Blender has no exact node for becomes a Cycles
Script node running MaterialX's own OSL, embedded in the .blend. Each test imports with the CLI as a subprocess,
reopens the saved .blend and renders it with Cycles (OSL on), against the core's evaluation of the document."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.bpy.harness import bridge
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy
SIZE = 8

# The point each noise reads is built from texcoord, so the 8 x 8 pixels span several cells of the noise.
CELL3D = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <texcoord name="tc" type="vector2" />
    <multiply name="s" type="vector2">
      <input name="in1" type="vector2" nodename="tc" />
      <input name="in2" type="float" value="6.1" />
    </multiply>
    <separate2 name="xy" type="multioutput">
      <input name="in" type="vector2" nodename="s" />
    </separate2>
    <combine3 name="p" type="vector3">
      <input name="in1" type="float" nodename="xy" output="outx" />
      <input name="in2" type="float" nodename="xy" output="outy" />
      <input name="in3" type="float" value="-1.37" />
    </combine3>
    <cellnoise3d name="cell" type="float">
      <input name="position" type="vector3" nodename="p" />
    </cellnoise3d>
    <output name="out" type="float" nodename="cell" />
  </nodegraph>
</materialx>
"""

# texcoord left to its defaultgeomprop (UV0): the plan feeds the Script node as it feeds the native recipe.
WORLEY2D = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <worleynoise2d name="w" type="vector2">
      <input name="jitter" type="float" value="0.8" />
    </worleynoise2d>
    <output name="out" type="vector2" nodename="w" />
  </nodegraph>
</materialx>
"""


def _import(tmp_path: Path, name: str, text: str, *options: str) -> tuple[Path, dict, str]:
    doc = tmp_path / f"{name}.mtlx"
    doc.write_text(text)
    blend, report = tmp_path / f"{name}.blend", tmp_path / f"{name}.json"
    done = run_addon_cli("import", doc, "-o", blend, "--report", report, *options, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    return blend, json.loads(report.read_text()), done.stdout


def _reopen(blend: Path):
    import bpy

    bridge()
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    return bpy


def _render_osl(bpy, group_name: str, output: str):
    from mtlx_bridge.addon.tools.preview import group_output_material
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    scene = setup_recipe_scene(group_output_material(bpy.data.node_groups[group_name], output), size=SIZE)
    scene.cycles.shading_system = True
    return render(scene)


def _evaluated(doc: Path, path: str, u: float, v: float):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    return Evaluator(read_file(doc), load_library()).evaluate_path(path, at=(u, v)).value


def _script_nodes(bpy) -> list:
    return [n for t in bpy.data.node_groups for n in t.nodes if n.bl_idname == "ShaderNodeScript"]


@pytest.mark.parametrize(("name", "text", "nodedef", "channels"), [
    ("cell3d", CELL3D, "ND_cellnoise3d_float", 1),
    ("worley2d", WORLEY2D, "ND_worleynoise2d_vector2", 2),
])
def test_osl_import_is_self_contained_and_renders_materialx(tmp_path, name, text, nodedef, channels):
    blend, report, stdout = _import(tmp_path, name, text, "--approximate", "osl")
    node_name = "cell" if name == "cell3d" else "w"
    assert report["osl_nodes"] == [{"name_path": f"G/{node_name}", "nodedef": nodedef, "text": f"{nodedef}.osl"}]
    assert f"G/{node_name}: imported as OSL" in stdout
    assert any("renders only in Cycles on the CPU or with OptiX" in line for line in report["info"])
    assert not any("approximately" in line for line in report["info"]), report["info"]
    # The source document is gone; what renders must come from inside the .blend.
    (tmp_path / f"{name}.mtlx").rename(tmp_path / f"{name}.kept")
    bpy = _reopen(blend)
    assert bpy.context.scene.cycles.shading_system, "the CLI's scene renders the OSL nodes"
    (script,) = _script_nodes(bpy)
    assert script.mode == "INTERNAL" and script.script is not None and script.script.library is None
    assert script.script.name == f"{nodedef}.osl" and not script.script.filepath
    source = script.script.as_string()
    assert f"shader mx_{nodedef}(" in source and "#include" not in source
    assert script.bytecode.startswith("OpenShadingLanguage") and script.bytecode_hash
    result = _render_osl(bpy, "G", "out")
    doc = tmp_path / f"{name}.kept"
    worst = 0.0
    values = set()
    for y, x in ((0, 0), (1, 6), (3, 3), (4, 7), (6, 1), (7, 7), (5, 2), (2, 5)):
        u, v = result.uv_of_pixel(x, y)
        expected = _evaluated(doc, "G/out", u, v)
        expected = (expected,) if channels == 1 else tuple(expected)
        got = result.pixel(x, y)[:channels]
        values.add(round(got[0], 4))
        worst = max(worst, *(abs(g - e) for g, e in zip(got, expected, strict=True)))
    assert worst < 1e-5, worst
    assert len(values) > 3, "the pixels span several cells"


def test_native_is_the_default(tmp_path):
    blend, report, _ = _import(tmp_path, "cell3d", CELL3D)
    assert report["osl_nodes"] == []
    assert any("'cellnoise3d' maps to Blender approximately" in line for line in report["info"])
    bpy = _reopen(blend)
    assert _script_nodes(bpy) == [] and not bpy.context.scene.cycles.shading_system
    assert not [t for t in bpy.data.texts if t.name.endswith(".osl")]


def test_placeholder_becomes_osl_and_exports_back(tmp_path):
    """worleynoise3d vector3 is approximate natively (MaterialX's cell search on another hash) and exact as a
    Script node with "osl"; export gives the node back."""
    text = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <worleynoise3d name="w3" type="vector3">
      <input name="jitter" type="float" value="0.6" />
    </worleynoise3d>
    <output name="out" type="vector3" nodename="w3" />
  </nodegraph>
</materialx>
"""
    blend, report, _ = _import(tmp_path, "w3", text, "--approximate", "osl")
    assert report["unsupported"] == [] and [r["nodedef"] for r in report["osl_nodes"]] == ["ND_worleynoise3d_vector3"]
    assert not any("not supported" in w for w in report["warnings"]), report["warnings"]
    exported = tmp_path / "w3.export.mtlx"
    done = run_addon_cli("export", blend, "-o", exported, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    out = exported.read_text()
    assert '<worleynoise3d name="w3" type="vector3">' in out
    assert '<input name="jitter" type="float" value="0.6" />' in out


def test_every_fallback_shader_compiles_with_cycles_compiler():
    """Every nodedef the option converts, composed and compiled by the OSL compiler Blender ships (the same call
    the import makes): the list is the README's."""
    bridge()
    from mtlx_bridge.addon.imp.osl_fallback import compile_source
    from mtlx_bridge.addon.imp.osl_plan import fallback_nodedefs
    from mtlx_bridge.addon.table.osl_source import compose, unsupported_reason
    from mtlx_bridge.mtlx_core.library import load_library

    library = load_library()
    nodedefs = fallback_nodedefs(library)
    names = {nd.name for nd in nodedefs}
    assert {"ND_cellnoise2d_float", "ND_cellnoise3d_float", "ND_worleynoise2d_float", "ND_worleynoise3d_vector3",
            "ND_noise3d_vector3", "ND_fractal2d_vector4", "ND_noise2d_color3"} <= names, sorted(names)
    direct = [nd for nd in nodedefs if unsupported_reason(nd) is None]
    # The others (the colour noises) are planned as their nodegraph implementations around direct ones.
    assert all(library.implementation_graph(nd) is not None for nd in nodedefs if nd not in direct)
    for nd in direct:
        shader = compose(nd)
        assert compile_source(shader.source, shader.name).startswith("OpenShadingLanguage"), nd.name


def test_cli_rejects_an_unknown_choice(tmp_path):
    doc = tmp_path / "cell3d.mtlx"
    doc.write_text(CELL3D)
    done = run_addon_cli("import", doc, "-o", tmp_path / "x.blend", "--approximate", "exact")
    assert done.returncode == 2 and "--approximate" in done.stderr


@pytest.fixture()
def prefs(addon):
    """The add-on's preferences as Blender holds them for an enabled add-on, in an empty file."""
    import bpy
    from mtlx_bridge.addon.blender.preferences import ROOT_PACKAGE, preferences

    from tests.bpy.harness import reset_blender

    reset_blender()
    entry = bpy.context.preferences.addons.new()
    entry.module = ROOT_PACKAGE
    yield preferences(bpy.context)
    bpy.context.preferences.addons.remove(entry)


@pytest.mark.parametrize("choice", ["native", "osl", None])
def test_import_dialog_choice_and_preference(addon, prefs, tmp_path, choice):
    """The dialog's Inexact Nodes decides; left unset, the preference does (set to "osl" here). The operator
    leaves the user's render settings alone."""
    import bpy

    prefs.approximate = "osl"
    path = tmp_path / "cell3d.mtlx"
    path.write_text(CELL3D)
    kwargs = {} if choice is None else {"approximate": choice}
    assert bpy.ops.import_scene.materialx(filepath=str(path), **kwargs) == {"FINISHED"}
    node = bpy.data.node_groups["G"].nodes["cell"]
    assert node.bl_idname == ("ShaderNodeGroup" if choice == "native" else "ShaderNodeScript")
    assert not bpy.context.scene.cycles.shading_system
