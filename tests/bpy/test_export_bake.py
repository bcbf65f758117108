"""The export's bake fallback (issue #14): what MaterialX can't express is baked with Cycles to an image.

The .blend (built in a child process: compiling OSL needs Blender's own ``oslquery`` and ``cycles`` add-on on
sys.path, which must not leak into this session): a Script node computing a colour, a float and a vector of the
UV map (negative values included) sits in group "Inner" nested in group "Outer"; a Light Path feeds it through a
Math node (both feed only the Script, so they are baked with it). Materials M1 and M2 use "Outer" with different
scales on two UV-mapped planes: one bake per use. M3 has a Light Path on an object with no UV map: it can't be
baked and stays lost, with the reason.

Bound: a baked texel is the value at its centre to within Blender's bake sampling offset that bake_cycles keeps
(a tenth of (0.001, 0.002) texels at 32 texels, ``raster_residual``) times the graph's gradient (here at most 5
per unit of UV): under 5e-5. The re-imported image read at texel centres returns the texels exactly (32-bit EXR,
linear filtering), so the re-imported document's render matches the original's at texel centres within 1e-4.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

from tests.bpy.harness import bridge, reset_blender
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

BAKE_SIZE = 32
RENDER_SIZE = BAKE_SIZE // 2  # pixel i of the recipe plane sees UV (i + 8.5) / 32: a texel centre
BOUND = 1e-4

BUILD = '''
import sys
from pathlib import Path

import bpy

local = Path(bpy.utils.resource_path("LOCAL"))
python = "python{}.{}".format(*sys.version_info[:2])
sys.path += [str(local / "python" / "lib" / python / "site-packages"), str(local / "scripts" / "addons_core")]
import cycles.osl

bpy.ops.wm.read_factory_settings(use_empty=True)
text = bpy.data.texts.new("probe.osl")
text.write("""
shader probe(point UV = point(0, 0, 0), float Scale = 1.0,
             output color Col = 0, output float Val = 0, output vector Dir = 0)
{
    Col = color(UV[0] * UV[0] * Scale, sin(6.0 * UV[1]) * 0.5 + 0.5, UV[0] * UV[1]);
    Val = cos(5.0 * UV[0]) * UV[1] * Scale - 0.25;
    Dir = vector(UV[0] - 0.5, -2.0 * UV[1], Scale);
}
""")
SOCKETS = (("Color", "NodeSocketColor"), ("Value", "NodeSocketFloat"), ("Vector", "NodeSocketVector"))


def group(name):
    tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    tree.interface.new_socket("Scale", in_out="INPUT", socket_type="NodeSocketFloat")
    for sock, kind in SOCKETS:
        tree.interface.new_socket(sock, in_out="OUTPUT", socket_type=kind)
    return tree, tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")


inner, gin, gout = group("Inner")
script = inner.nodes.new("ShaderNodeScript")
script.name = "Script"
script.mode = "INTERNAL"
script.script = text
messages = []
if not cycles.osl.update_script_node(script, lambda _kind, msg: messages.append(msg)):
    sys.exit("OSL did not compile: " + str(messages))
uv = inner.nodes.new("ShaderNodeUVMap")
path = inner.nodes.new("ShaderNodeLightPath")
path.name = "Light Path"
camera = inner.nodes.new("ShaderNodeMath")
camera.name = "Camera Scale"
camera.operation = "MULTIPLY"
inner.links.new(path.outputs["Is Camera Ray"], camera.inputs[0])
inner.links.new(gin.outputs[0], camera.inputs[1])
inner.links.new(camera.outputs[0], script.inputs["Scale"])
inner.links.new(uv.outputs["UV"], script.inputs["UV"])
for i, name in enumerate(("Col", "Val", "Dir")):
    inner.links.new(script.outputs[name], gout.inputs[i])

outer, gin, gout = group("Outer")
use = outer.nodes.new("ShaderNodeGroup")
use.name = "InnerUse"
use.node_tree = inner
add = outer.nodes.new("ShaderNodeMath")
add.inputs[1].default_value = 0.1
outer.links.new(gin.outputs[0], use.inputs[0])
outer.links.new(use.outputs[0], gout.inputs[0])
outer.links.new(use.outputs[1], add.inputs[0])
outer.links.new(add.outputs[0], gout.inputs[1])
outer.links.new(use.outputs[2], gout.inputs[2])


def plane(name, material, x, uv=True):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [], [(0, 1, 2, 3)])
    if uv:
        layer = mesh.uv_layers.new(name="UVMap")
        for loop, co in zip(layer.data, [(0, 0), (1, 0), (1, 1), (0, 1)]):
            loop.uv = co
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = (x, 0, 0)
    bpy.context.scene.collection.objects.link(obj)


def material(name):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True  # Blender 4.5: a new material has no node tree until asked
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs[0], out.inputs["Surface"])
    return mat, tree, emission


for name, scale, x in (("M1", 1.0, 0.0), ("M2", 0.5, 10.0)):
    mat, tree, emission = material(name)
    use = tree.nodes.new("ShaderNodeGroup")
    use.name = "OuterUse"
    use.node_tree = outer
    use.inputs[0].default_value = scale
    total = tree.nodes.new("ShaderNodeVectorMath")
    scaled = tree.nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    scaled.inputs["Scale"].default_value = 0.25
    summed = tree.nodes.new("ShaderNodeVectorMath")
    tree.links.new(use.outputs[0], total.inputs[0])
    tree.links.new(use.outputs[1], total.inputs[1])
    tree.links.new(use.outputs[2], scaled.inputs[0])
    tree.links.new(total.outputs[0], summed.inputs[0])
    tree.links.new(scaled.outputs[0], summed.inputs[1])
    tree.links.new(summed.outputs[0], emission.inputs["Color"])
    plane(name + "_plane", mat, x)

mat, tree, emission = material("M3")
path = tree.nodes.new("ShaderNodeLightPath")
path.name = "Ray Length"
tree.links.new(path.outputs["Ray Length"], emission.inputs["Strength"])
plane("NoUV_plane", mat, 20.0, uv=False)
bpy.context.scene.cycles.shading_system = True
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
'''


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def blend(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bake")
    script, out = folder / "build.py", folder / "probe.blend"
    script.write_text(BUILD)
    proc = subprocess.run([sys.executable, str(script), str(out)], capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0 and out.is_file(), proc.stdout[-2000:] + proc.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def baked(blend, tmp_path_factory):
    """``addon/cli.py export --bake`` in a real process: (process, written document, the .blend's hash before)."""
    before = _sha(blend)
    out = tmp_path_factory.mktemp("baked") / "probe.mtlx"
    proc = run_addon_cli("export", blend, "-o", out, "--bake", "--bake-size", BAKE_SIZE)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return proc, out, before


def _read(path: Path):
    bridge()
    from mtlx_bridge.mtlx_core.read import read_file

    return read_file(str(path))


def _nodes(element, category: str) -> list:
    return [e for e in element.walk() if getattr(e, "tag", "") == category]


def test_bake_puts_image_nodes_where_the_script_was(baked):
    proc, out, _ = baked
    doc = _read(out)
    for material in ("M1", "M2"):
        # each use its own top-level nodegraph: the second material's is renamed (scope.separate_top_level)
        graph = doc.child("OuterUse" if material == "M1" else f"OuterUse_{material}")
        inner = graph.child("InnerUse")
        images = {e.name: e for e in _nodes(inner, "image")}
        assert set(images) == {"Script_Col", "Script_Val", "Script_Dir"}
        assert images["Script_Col"].type == "color3" and images["Script_Dir"].type == "vector3"
        for name, image in images.items():
            file = image.child("file")
            assert file.value == f"probe_{material}_OuterUse_InnerUse_{name}.exr"  # beside the document
            assert (out.parent / file.value).is_file()
            assert image.child("texcoord").get("nodename")  # read through the UV map
            # Colours in the working space; data read raw.
            assert file.get("colorspace") == ("lin_rec709" if name == "Script_Col" else None)
        # The Light Path and the Math node fed only the Script: baked with it, not written.
        assert not [e for e in inner.walk() if getattr(e, "name", "") in ("Light_Path", "Camera_Scale")]
    err = proc.stderr
    for material in ("M1", "M2"):
        line = next(x for x in err.splitlines() if x.startswith(f"{material}/OuterUse/InnerUse/Script: "))
        assert "baked with Cycles to" in line and f"probe_{material}_OuterUse_InnerUse_Script_Col.exr" in line
        assert "32x32, 1 sample(s)" in line and f"of object '{material}_plane'" in line
        assert "baked with it, as they fed only it:" in line and "Light Path" in line and "Camera Scale" in line
    assert "group 'Inner' holds a baked node and is used 2 times: each use is exported as its own nodegraph" in err
    assert "ShaderNodeScript" not in err  # nothing of the Script was lost


def test_a_material_with_no_uv_map_keeps_its_node_lost_with_the_reason(baked):
    proc, out, _ = baked
    err = proc.stderr
    assert "M3: no UV map on 'NoUV_plane' to bake over; its lost nodes stay lost" in err
    assert "M3/Ray Length: no exact MaterialX equivalent; links from it are dropped" in err
    assert "unsupported: ShaderNodeLightPath (M3/Ray Length)" in err
    assert "Traceback" not in err
    assert not list(out.parent.glob("probe_M3_*"))


def test_without_bake_the_lost_node_is_reported_with_its_reason(blend, tmp_path):
    out = tmp_path / "plain.mtlx"
    proc = run_addon_cli("export", blend, "-o", out)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "Inner/Script: no exact MaterialX equivalent; links from it are dropped" in proc.stderr
    assert "unsupported: ShaderNodeScript (Inner/Script)" in proc.stderr
    assert "baked" not in proc.stderr
    assert not list(tmp_path.glob("*.exr"))
    assert not _nodes(_read(out), "image")


def _render(material, osl: bool = False):
    import numpy as np
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    scene = setup_recipe_scene(material, size=RENDER_SIZE)
    scene.cycles.shading_system = osl
    result = render(scene)
    return np.array(result.pixels).reshape(RENDER_SIZE, RENDER_SIZE, 4)[..., :3]


def test_the_baked_document_renders_like_the_original_at_texel_centres(blend, baked):
    import bpy
    import numpy as np

    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    bpy.ops.wm.open_mainfile(filepath=str(blend))
    original = {m: _render(bpy.data.materials[m], osl=True) for m in ("M1", "M2")}
    reset_blender()
    report, result = import_materialx(str(baked[1]))
    assert result is not None and not report.errors, report.errors
    for material in ("M1", "M2"):
        got = _render(bpy.data.materials[material])
        assert np.abs(got - original[material]).max() < BOUND, material
        assert np.ptp(original[material]) > 0.5 and original[material].min() < 0  # a varied, signed value
    assert np.abs(original["M1"] - original["M2"]).max() > 0.1  # two uses, two bakes


def _snapshot() -> dict:
    """What the user's file holds, as plain data: every datablock by name (with its user count), every node
    tree's nodes, sockets, links and interface, the objects' slots, selection and placement, the meshes' UV maps,
    the scenes' objects and render settings."""
    import bpy

    def value(v):
        return tuple(v) if hasattr(v, "__len__") and not isinstance(v, str) else v

    def tree(t) -> dict:
        if t is None:
            return {}
        nodes = {n.name: (n.bl_idname, tuple(n.location), getattr(getattr(n, "node_tree", None), "name", None),
                          getattr(n, "is_active_output", None), getattr(n, "operation", None),
                          [(s.identifier, value(getattr(s, "default_value", None))) for s in n.inputs],
                          [s.identifier for s in n.outputs]) for n in t.nodes}
        links = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name, lk.to_socket.identifier)
                       for lk in t.links)
        iface = [(i.item_type, getattr(i, "identifier", ""), i.name, getattr(i, "in_out", ""))
                 for i in getattr(getattr(t, "interface", None), "items_tree", [])]
        return {"nodes": nodes, "links": links, "interface": iface, "active": getattr(t.nodes.active, "name", None)}

    data = {kind: sorted((b.name, b.users) for b in getattr(bpy.data, kind))
            for kind in ("materials", "node_groups", "objects", "meshes", "images", "scenes", "texts", "worlds",
                         "collections", "cameras", "lights")}
    data["trees"] = {m.name: tree(m.node_tree) for m in bpy.data.materials}
    data["trees"].update({g.name: tree(g) for g in bpy.data.node_groups})
    data["objects_state"] = {
        o.name: (getattr(o.data, "name", None), [(s.link, getattr(s.material, "name", None)) for s in o.material_slots],
                 o.select_get(), tuple(map(tuple, o.matrix_world)), getattr(o.parent, "name", None))
        for o in bpy.data.objects}
    data["uv"] = {m.name: [(u.name, u.active, u.active_render) for u in m.uv_layers] for m in bpy.data.meshes}
    data["scenes_state"] = {s.name: (sorted(o.name for o in s.objects), s.render.engine, s.cycles.samples,
                                     s.cycles.shading_system, getattr(s.view_layers[0].objects.active, "name", None))
                            for s in bpy.data.scenes}
    return data


def test_the_export_operator_bakes_and_leaves_the_blend_as_it_was(addon, blend, tmp_path, baked):
    import bpy

    assert _sha(blend) == baked[2]  # the CLI never writes the .blend
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    before = _snapshot()
    out = tmp_path / "op.mtlx"
    assert bpy.ops.export_scene.materialx(filepath=str(out), selection="ALL_MATERIALS", bake=True,
                                          bake_size=8) == {"FINISHED"}
    assert _snapshot() == before
    assert sorted(p.name for p in tmp_path.glob("*.exr")) == sorted(
        f"op_{m}_OuterUse_InnerUse_Script_{s}.exr" for m in ("M1", "M2") for s in ("Col", "Val", "Dir"))
    assert {e.name for e in _nodes(_read(out), "image")} == {"Script_Col", "Script_Val", "Script_Dir"}


def _records():
    """A material whose lost Add Shader (no image holds a shader) reads a BSDF fed by group "Grp", where lost L2
    reads lost L1 through a Math node, and lost L3 feeds nothing."""
    bridge()
    from mtlx_bridge.addon.exp.records import GNode, GSocket, GTree

    def node(name, kind, links=(), out="Value", out_kind="VALUE", group=None, into="In"):
        inputs = [GSocket(f"{into}{i}", f"{into}{i}", "VALUE", None, True, [link]) for i, link in enumerate(links)]
        return GNode(name, kind, inputs=inputs, outputs=[GSocket(out, out, out_kind, from_kind="VALUE")],
                     group=group)

    material = GTree("M", "material", nodes=[
        node("Output", "ShaderNodeOutputMaterial", [("Add", "Shader")]),
        node("Add", "Lost", [("BSDF", "BSDF")], "Shader", "SHADER"),
        node("BSDF", "ShaderNodeBsdfDiffuse", [("G", "Socket_0")], "BSDF", "SHADER"),
        node("G", "ShaderNodeGroup", out="Socket_0", group="Grp")])
    group = GTree("Grp", "group", nodes=[
        node("Group Output", "NodeGroupOutput", [("L2", "Value")], into="Socket_"),
        node("L2", "Lost", [("Math", "Value")]),
        node("Math", "ShaderNodeMath", [("L1", "Value")]), node("L1", "Lost"), node("L3", "Lost")])
    return {"material:M": material, "Grp": group}


def test_the_plan_bakes_the_most_downstream_lost_node_per_use():
    from mtlx_bridge.addon.exp.bake import Baked, find_targets, substitute

    trees = _records()
    targets, unbakeable = find_targets(trees, "M", lambda n, _tree: n.bl_idname == "Lost",
                                       lambda n: n.bl_idname == "ShaderNodeGroup")
    assert unbakeable == ["M/Add: its output 'Shader' (shader) is not a colour, vector or float an image can hold; "
                          "not baked"]
    assert [(t.where, t.tree, t.socket, t.kind) for t in targets] == [("M/G/L2", "Grp", "Value", "VALUE")]
    dropped, notes = substitute(trees, [Baked(targets[0], "/x/a.exr", "Non-Color")], ["material:M"])
    assert dropped == {("M", (("material:M", "G"),), "L2"): ["Math", "L1"]} and notes == []
    use = trees["material:M"].node("G").group
    assert sorted(trees) == sorted(["material:M", use])  # the original group: no use left
    inner = trees[use]
    assert [n.name for n in inner.nodes] == ["Group Output", "L3", "L2_uv", "L2", "L2_red"]  # L3: still lost
    assert inner.node("Group Output").inputs[0].links == [("L2_red", "Red")]
    assert inner.node("L2").image["abspath"] == "/x/a.exr" and inner.node("L2").inputs[0].links == [("L2_uv", "UV")]


def test_a_group_exported_on_its_own_keeps_its_original():
    from mtlx_bridge.addon.exp.bake import Baked, find_targets, substitute

    trees = _records()
    targets, _ = find_targets(trees, "M", lambda n, _tree: n.bl_idname == "Lost",
                              lambda n: n.bl_idname == "ShaderNodeGroup")
    substitute(trees, [Baked(targets[0], "/x/a.exr", "Non-Color")], ["material:M", "Grp"])
    assert [n.name for n in trees["Grp"].nodes] == ["Group Output", "L2", "Math", "L1", "L3"]
    assert trees["material:M"].node("G").group != "Grp"
