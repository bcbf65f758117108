"""Camera and Window texture coordinates on export: written through the scene camera's matrices.

A material whose nested group reads Texture Coordinate's Camera and Window outputs is rendered through a
perspective camera that is moved, rotated and shifted, at a non-square resolution with a pixel aspect; saved,
exported by the CLI, imported again and rendered by the same camera: every pixel agrees, and the export says
which camera the coordinates were written for. The same with an orthographic camera. Without a scene camera
both outputs are lost with their reason; a panoramic camera loses Window only.
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import reimported_pixels, reset_blender, scene_pixels
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy


def _camera_material():
    import bpy
    from mtlx_bridge.addon.tools.render import emission_material

    inner = bpy.data.node_groups.new("screen_coords", "ShaderNodeTree")
    inner.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
    coord = inner.nodes.new("ShaderNodeTexCoord")
    scaled = inner.nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    scaled.inputs["Scale"].default_value = 0.2
    inner.links.new(coord.outputs["Camera"], scaled.inputs[0])
    mix = inner.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "ADD"
    mix.inputs["Factor"].default_value = 1.0
    inner.links.new(scaled.outputs[0], mix.inputs["A"])
    inner.links.new(coord.outputs["Window"], mix.inputs["B"])
    inner.links.new(mix.outputs["Result"], inner.nodes.new("NodeGroupOutput").inputs["Color"])

    mat, emission = emission_material("camera_mat")
    group = mat.node_tree.nodes.new("ShaderNodeGroup")
    group.node_tree = inner
    mat.node_tree.links.new(group.outputs["Color"], emission.inputs["Color"])
    return mat


def _scene(kind: str):
    import bpy
    from mtlx_bridge.addon.tools.render import setup_recipe_scene

    scene = setup_recipe_scene(_camera_material(), size=16, samples=1)
    scene.render.resolution_x, scene.render.resolution_y = 24, 16
    scene.render.pixel_aspect_x = 1.3
    cam = scene.camera
    cam.data.type, cam.data.lens, cam.data.ortho_scale = kind, 30.0, 5.0
    cam.data.shift_x, cam.data.shift_y = 0.1, -0.05
    cam.location, cam.rotation_euler = (0.4, -0.7, 5.0), (0.15, -0.1, 0.3)
    plane = next(o for o in scene.objects if o.type == "MESH")
    plane.rotation_euler, plane.scale = (0.2, 0.0, 0.0), (6.0, 6.0, 1.0)  # tilted, and filling the view
    for other in [s for s in bpy.data.scenes if s != scene]:  # the saved file's scene is the one rendered
        bpy.data.scenes.remove(other)
    return scene, plane


def _export(blend, out, *args: str) -> str:
    proc = run_addon_cli("export", str(blend), "-o", str(out), *args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout + proc.stderr


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
def test_camera_and_window_export_through_the_scene_camera(tmp_path, kind):
    import bpy
    import numpy as np

    reset_blender()
    scene, plane = _scene(kind)
    original = scene_pixels(scene)
    assert original[..., 0].std() > 0.05 and original[..., 1].std() > 0.05  # both vary over the frame
    blend = tmp_path / "camera.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))

    out = tmp_path / "camera.mtlx"
    said = _export(blend, out, "--material", "camera_mat")
    assert "is lost" not in said, said
    assert "Camera and Window coordinates written for camera 'mtlx_camera'" in said, said

    assert float(np.abs(reimported_pixels(out, plane, scene) - original).max()) <= 1e-4


def test_without_a_camera_they_are_lost_with_the_reason(tmp_path):
    import bpy

    reset_blender()
    scene, _plane = _scene("PERSP")
    bpy.data.objects.remove(scene.camera)
    blend = tmp_path / "nocam.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    said = _export(blend, tmp_path / "nocam.mtlx", "--material", "camera_mat")
    for output in ("Camera", "Window"):
        assert f"'{output}': MaterialX has no camera or screen space, and the scene has no camera" in said, said


def test_a_panoramic_camera_loses_window_only(tmp_path):
    import bpy

    reset_blender()
    _scene("PANO")
    blend = tmp_path / "pano.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    said = _export(blend, tmp_path / "pano.mtlx", "--material", "camera_mat")
    assert "output 'Window' is lost" in said and "output 'Camera' is lost" not in said, said
    assert "Camera coordinates written for camera 'mtlx_camera'" in said, said
