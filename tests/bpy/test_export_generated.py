"""Generated texture coordinates on export: written as object-space position with the users' texture space.

A material whose nested group reads Generated twice (a Noise Texture with its Vector unlinked, inside a child
group, and a Checker fed by Texture Coordinate's Generated output) is rendered on a plane with a manual texture
space, saved, exported by the CLI, imported again and rendered on the same plane: every pixel agrees. Exported
alone (no object tells the texture space) the group's Generated stays lost, named in the warning.
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import reimported_pixels, reset_blender, scene_pixels
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy
LOCATION, SIZE = (0.3, -0.2, 0.1), (2.0, 0.5, 1.5)


def _generated_material():
    import bpy
    from mtlx_bridge.addon.tools.render import emission_material

    inner = bpy.data.node_groups.new("noise_unlinked", "ShaderNodeTree")
    inner.interface.new_socket("Fac", in_out="OUTPUT", socket_type="NodeSocketFloat")
    noise = inner.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 2.5
    noise.inputs["Detail"].default_value = 3.0
    inner.links.new(noise.outputs["Fac"], inner.nodes.new("NodeGroupOutput").inputs["Fac"])

    outer = bpy.data.node_groups.new("generated_outer", "ShaderNodeTree")
    outer.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
    child = outer.nodes.new("ShaderNodeGroup")
    child.node_tree = inner
    coord = outer.nodes.new("ShaderNodeTexCoord")
    checker = outer.nodes.new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 3.0
    outer.links.new(coord.outputs["Generated"], checker.inputs["Vector"])
    mix = outer.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
    mix.inputs["Factor"].default_value = 1.0
    outer.links.new(checker.outputs["Color"], mix.inputs["A"])
    outer.links.new(child.outputs["Fac"], mix.inputs["B"])
    outer.links.new(mix.outputs["Result"], outer.nodes.new("NodeGroupOutput").inputs["Color"])

    mat, emission = emission_material("generated_mat")
    group = mat.node_tree.nodes.new("ShaderNodeGroup")
    group.node_tree = outer
    mat.node_tree.links.new(group.outputs["Color"], emission.inputs["Color"])
    return mat


def test_generated_coordinates_export_with_the_texture_space(tmp_path):
    import bpy
    import numpy as np
    from mtlx_bridge.addon.tools.render import setup_recipe_scene
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mat = _generated_material()
    scene = setup_recipe_scene(mat, size=16, samples=1)
    plane = next(o for o in scene.objects if o.type == "MESH")
    plane.data.use_auto_texspace = False
    plane.data.texspace_location, plane.data.texspace_size = LOCATION, SIZE
    original = scene_pixels(scene)
    assert original.std() > 0.05  # a flat render would prove nothing
    blend = tmp_path / "generated.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))

    out = tmp_path / "generated.mtlx"
    proc = run_addon_cli("export", str(blend), "-o", str(out), "--material", "generated_mat")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Generated" not in proc.stdout + proc.stderr, proc.stdout + proc.stderr  # nothing lost
    doc = read_file(out)
    positions = [n for n in doc.walk() if n.tag == "position"]
    # object space: MaterialX's default for position, so the export leaves the input out
    assert positions and all(n.input("space") is None or n.input("space").value == "object" for n in positions)

    assert float(np.abs(reimported_pixels(out, plane, scene) - original).max()) <= 1e-4


def test_generated_without_users_is_lost_with_its_reason(tmp_path):
    import bpy

    reset_blender()
    _generated_material()
    blend = tmp_path / "alone.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "alone.mtlx"
    proc = run_addon_cli("export", str(blend), "-o", str(out), "--node-group", "generated_outer")
    assert proc.returncode == 0, proc.stderr[-3000:]
    said = proc.stdout + proc.stderr
    assert "Generated coordinates" in said and "bounding box" in said, said
