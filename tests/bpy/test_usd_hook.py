"""The USD import hook: USD materials referencing .mtlx documents get our nested node groups.

The bpy module build keeps ``pxr`` outside ``sys.path``; Blender itself needs it importable for any registered
USDHook (it aborts otherwise, see addon/usd_hook.py), so these tests append bpy's bundled site-packages. Tests may
edit sys.path; the extension never does.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import pytest

from tests.bpy.harness import ROOT, bridge, reset_blender

pytestmark = pytest.mark.bpy
USD_DATA = ROOT / "tests" / "data" / "usd"
NESTED_MTLX = ROOT / "samples" / "nested_material.mtlx"


@pytest.fixture(scope="module")
def hook():
    """The hook module, registered for the tests of this module only (a registered hook with no pxr aborts
    Blender on USD import/export, so it must not outlive these tests)."""
    bridge()
    from mtlx_bridge.addon.blender import compat, usd_hook

    site = str(compat.bundled_site_packages())  # Blender's own Python: 3.11 in 4.5/5.0, 3.13 in 5.3
    if site not in sys.path:
        sys.path.append(site)  # appended: the venv's own MaterialX package keeps precedence
    pytest.importorskip("pxr.Usd")

    assert usd_hook.register() is True
    yield usd_hook
    usd_hook.unregister()
    assert not usd_hook.MaterialXUSDHook.is_registered


def _usd_import(name: str):
    import bpy

    result = bpy.ops.wm.usd_import(filepath=str(USD_DATA / name))
    assert result == {"FINISHED"}


def _group_nodes(tree) -> list:
    return [n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup"]


def _assert_nested_groups(material) -> None:
    outer = next(n for n in _group_nodes(material.node_tree) if n.node_tree and n.node_tree.name == "shadingNG")
    inner = [n.node_tree.name for n in _group_nodes(outer.node_tree)]
    assert inner == ["shadingNG/colorNG"]
    assert outer.node_tree.nodes["colorNG"].node_tree.nodes["darken"]["mtlx_category"] == "multiply"


def test_usd_material_gets_nested_groups(hook):
    import bpy

    reset_blender()
    hook.messages.clear()
    _usd_import("nested_material.usda")
    plane = bpy.data.objects["Plane"]
    material = plane.material_slots[0].material
    # The material on the mesh is the one Blender created for the USD prim, now holding our tree.
    assert material.name == "M_nested"
    _assert_nested_groups(material)
    assert {n.bl_idname for n in material.node_tree.nodes} >= {"ShaderNodeGroup", "ShaderNodeOutputMaterial"}
    assert material["mtlx_category"] == "surfacematerial"
    assert '"found_by": "prim-stack"' in material["mtlx_usd_source"]
    # The importer's own copy of the material is gone; only Blender's material is left.
    assert [m.name for m in bpy.data.materials] == ["M_nested"]
    assert hook.messages == []


def _signature(tree) -> tuple:
    """Everything a render depends on: nodes with their type, group (without Blender's .001 suffixes) and input
    values, and the links."""
    nodes = []
    for n in sorted(tree.nodes, key=lambda n: n.name):
        values = tuple((s.identifier, tuple(s.default_value) if hasattr(s.default_value, "__len__")
                        else s.default_value) for s in n.inputs if hasattr(s, "default_value"))
        group = re.sub(r"\.\d{3}", "", n.node_tree.name) if getattr(n, "node_tree", None) else ""
        nodes.append((n.name, n.bl_idname, group, values, tuple(sorted(n.keys()))))
    links = sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name, lk.to_socket.identifier)
                   for lk in tree.links)
    return tuple(nodes), tuple(links)


def test_copy_node_tree_keeps_every_kind_of_node(hook):
    """The copy is generic (RNA properties, sockets by identifier, custom properties, frames, links): native
    nodes with enums, images with their image user, value nodes' output defaults all survive it."""
    import bpy
    from mtlx_bridge.addon.blender import compat

    reset_blender()
    tree = compat.material_tree(bpy.data.materials.new("src"))  # 4.5's new material has no tree yet
    tree.nodes.clear()
    frame = tree.nodes.new("NodeFrame")
    frame.label = "kept"
    math = tree.nodes.new("ShaderNodeMath")
    math.operation, math.use_clamp = "POWER", True
    math.inputs[1].default_value = 3.5
    math.parent = frame
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "SCREEN"
    value = tree.nodes.new("ShaderNodeValue")
    value.outputs[0].default_value = 0.625
    image = tree.nodes.new("ShaderNodeTexImage")
    image.image = bpy.data.images.new("img", 2, 2)
    image.interpolation, image.extension = "Closest", "MIRROR"
    image.image_user.frame_offset = 3
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.vector_type = "TEXTURE"
    emission = tree.nodes.new("ShaderNodeEmission")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    math["mtlx_category"] = "power"
    tree.links.new(value.outputs[0], math.inputs[0])
    tree.links.new(math.outputs[0], next(s for s in mix.inputs if s.identifier == "Factor_Float"))
    tree.links.new(image.outputs["Color"], next(s for s in mix.inputs if s.identifier == "A_Color"))
    tree.links.new(next(s for s in mix.outputs if s.identifier == "Result_Color"), emission.inputs["Color"])
    tree.links.new(emission.outputs[0], out.inputs["Surface"])
    dst = bpy.data.materials.new("dst")
    assert hook.copy_node_tree(tree, compat.material_tree(dst)) == []
    copy = dst.node_tree
    assert _signature(copy) == _signature(tree)
    assert (copy.nodes[math.name].operation, copy.nodes[math.name].use_clamp) == ("POWER", True)
    assert copy.nodes[math.name].parent == copy.nodes[frame.name] and copy.nodes[frame.name].label == "kept"
    assert (copy.nodes[mix.name].data_type, copy.nodes[mix.name].blend_type) == ("RGBA", "SCREEN")
    assert copy.nodes[value.name].outputs[0].default_value == 0.625
    copied_image = copy.nodes[image.name]
    assert (copied_image.image, copied_image.interpolation, copied_image.extension) == (
        image.image, "Closest", "MIRROR")
    assert copied_image.image_user.frame_offset == 3
    assert copy.nodes[mapping.name].vector_type == "TEXTURE"
    assert copy.nodes[math.name]["mtlx_category"] == "power"
    assert [tuple(n.location) for n in copy.nodes] == [tuple(n.location) for n in tree.nodes]


def test_usd_override_is_reported_not_silently_dropped(hook):
    reset_blender()
    hook.messages.clear()
    _usd_import("usd_override.usda")
    assert any("USD-authored override(s)" in m and "/World/Looks/M_nested/SR_nested.inputs:base" in m
               for m in hook.messages), hook.messages


def test_without_the_hook_the_material_is_empty(hook):
    """The baseline the hook fixes: Blender 5.0.1 imports a MaterialX-referencing material with no nodes."""
    import bpy

    hook.unregister()
    try:
        reset_blender()
        _usd_import("nested_material.usda")
        material = bpy.data.objects["Plane"].material_slots[0].material
        assert material.node_tree is None or len(material.node_tree.nodes) == 0
    finally:
        assert hook.register()


def _render(material):
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    return render(setup_recipe_scene(material, size=16, samples=4, shape="SPHERE"))


def test_usd_import_renders_like_a_direct_import(hook):
    import bpy
    import numpy as np
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    _usd_import("nested_material.usda")
    via_usd = bpy.data.materials["M_nested"]
    report, result = import_materialx(str(NESTED_MTLX))
    assert result is not None, report.errors
    direct = result.materials["material:M_nested"]
    assert direct != via_usd
    assert _signature(via_usd.node_tree) == _signature(direct.node_tree)
    a = np.array(_render(via_usd).pixels)
    b = np.array(_render(direct).pixels)
    assert a.max() > 0.05, "the lit sphere rendered black: the comparison would prove nothing"
    assert np.abs(a - b).max() <= 1e-4
    # And the USD material really renders our graph: an empty material renders differently.
    empty = bpy.data.materials.new("empty")
    assert np.abs(np.array(_render(empty).pixels) - a).max() > 1e-2


def test_one_document_is_imported_once_for_two_materials(hook):
    import bpy

    reset_blender()
    _usd_import("two_materials.usda")
    first = bpy.data.objects["PlaneA"].material_slots[0].material
    second = bpy.data.objects["PlaneB"].material_slots[0].material
    assert {first.name, second.name} == {"First", "Second"}
    _assert_nested_groups(first)
    _assert_nested_groups(second)
    assert sorted(g.name for g in bpy.data.node_groups if not g.name.startswith("mx/")) == [
        "shadingNG", "shadingNG/colorNG"]
    assert sorted(m.name for m in bpy.data.materials) == ["First", "Second"]


def test_reference_on_an_ancestor_scope(hook):
    import bpy

    reset_blender()
    _usd_import("materials_scope.usda")
    material = bpy.data.objects["Plane"].material_slots[0].material
    _assert_nested_groups(material)


def test_missing_document_is_a_clear_message_and_blender_falls_back(hook):
    import bpy

    reset_blender()
    hook.messages.clear()
    _usd_import("missing_document.usda")
    assert any("no_such_document.mtlx: error: MaterialX document not found" in m for m in hook.messages)
    material = bpy.data.objects["Plane"].material_slots[0].material
    assert "mtlx_usd_source" not in material
    assert not any(m.get(hook.SCRATCH_PROP) for m in bpy.data.materials)


def test_unknown_material_name_is_a_clear_message(hook):
    import bpy

    reset_blender()
    hook.messages.clear()
    _usd_import("wrong_material.usda")
    assert any("no material 'M_missing' (materials: M_nested)" in m for m in hook.messages), hook.messages
    assert [m.name for m in bpy.data.materials] == ["M_nested"]  # the scratch import was removed


def test_preview_surface_materials_are_left_to_blender(hook):
    import bpy

    reset_blender()
    _usd_import("preview_surface.usda")
    material = bpy.data.objects["Plane"].material_slots[0].material
    kinds = {n.bl_idname for n in material.node_tree.nodes}
    assert "ShaderNodeBsdfPrincipled" in kinds and "ShaderNodeGroup" not in kinds
    assert "mtlx_usd_source" not in material


def test_authored_reference_is_found_when_usd_cannot_compose_the_mtlx_layer(hook):
    """Muting the .mtlx layer stands in for a build without the usdMtlx plugin: the prim stack then has no .mtlx
    spec, and the hook reads the authored reference list instead."""
    import bpy
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(str(USD_DATA / "nested_material.usda"))
    prim = stage.GetPrimAtPath("/World/Looks/M_nested")
    assert hook.find_materialx_source(prim).found_by == "prim-stack"
    stage.MuteLayer(str(NESTED_MTLX))
    prim = stage.GetPrimAtPath("/World/Looks/M_nested")
    assert not any(s.layer.identifier.endswith(".mtlx") for s in prim.GetPrimStack())
    source = hook.find_materialx_source(prim)
    assert source == hook.MaterialXSource(str(NESTED_MTLX), "M_nested", "authored-reference")

    class Context:
        def get_stage(self):
            return stage

    reset_blender()
    material = bpy.data.materials.new("from_usd")
    assert hook.MaterialXUSDHook.on_material_import(Context(), material, UsdShade.Material(prim)) is True
    _assert_nested_groups(material)
    assert hook.MaterialXUSDHook.on_import(Context()) is True
    assert [m.name for m in bpy.data.materials] == ["from_usd"]


def test_plain_prims_are_not_claimed(hook):
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(str(USD_DATA / "preview_surface.usda"))
    material = UsdShade.Material(stage.GetPrimAtPath("/World/Looks/Red"))
    assert hook.MaterialXUSDHook.material_import_poll(None, material) is False


def test_the_extension_registers_the_hook(hook):
    """The root package's register() (what Blender calls) registers the hook through usd_hook.register()."""
    hook.unregister()
    pkg = bridge()
    try:
        pkg.register()
        assert hook.MaterialXUSDHook.is_registered
    finally:
        pkg.unregister()
        assert not hook.MaterialXUSDHook.is_registered
        assert hook.register()


def test_register_is_refused_without_pxr_instead_of_aborting_blender():
    """With pxr not importable, registering any USDHook makes Blender 5.0.1 abort on USD import; the add-on's
    register() must then skip the hook, and the import must still work."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from tests.bpy.harness import bridge
        bridge()
        import bpy
        from mtlx_bridge.addon.blender import usd_hook
        assert usd_hook.pxr_available() is False
        assert usd_hook.register() is False
        bpy.ops.wm.read_factory_settings(use_empty=True)
        assert bpy.ops.wm.usd_import(filepath={str(USD_DATA / "nested_material.usda")!r}) == {{"FINISHED"}}
        usd_hook.unregister()
        print("survived")
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "survived" in proc.stdout


def test_a_script_that_never_unregisters_the_hook_still_exits(hook):
    """4.5's bpy module hangs at exit after a USD import while a hook is registered
    (compat.usd_hook_must_unregister_before_exit); register() then unregisters at exit, so the script ends."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from tests.bpy.harness import bridge
        bridge()
        import bpy
        from mtlx_bridge.addon.blender import compat, usd_hook
        sys.path.append(str(compat.bundled_site_packages()))
        assert usd_hook.register() is True
        bpy.ops.wm.read_factory_settings(use_empty=True)
        assert bpy.ops.wm.usd_import(filepath={str(USD_DATA / "nested_material.usda")!r}) == {{"FINISHED"}}
        print("groups:", len(bpy.data.node_groups))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "groups:" in proc.stdout and "groups: 0" not in proc.stdout
