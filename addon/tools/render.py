"""Cycles as a measuring instrument: the exact-colour recipe, and a preview scene.

The recipe (measured exact to 3e-9, see shared FACTS): CPU, one sample (it lands on the pixel centre, so
spatial graphs are exact too), no denoising, no adaptive sampling, a 4x4 plane facing +Z seen by an orthographic
camera (ortho_scale 2) at (0, 0, 5), Emission strength 1, OPEN_EXR 32-bit with no codec. EXR stays linear
under any view transform. The plane is UV-mapped so pixel
(i, j) of an N x N render sees texcoord ((i + 0.5) / N * 0.5 + 0.25, …): the camera covers the plane's middle.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import bpy

RECIPE_SIZE = 32


@dataclass(frozen=True)
class RenderResult:
    path: str
    width: int
    height: int
    pixels: list  # flat RGBA floats, row-major from the bottom row (Blender's order)

    def pixel(self, x: int, y: int) -> tuple[float, float, float, float]:
        i = (y * self.width + x) * 4
        return tuple(self.pixels[i : i + 4])

    def uv_of_pixel(self, x: int, y: int) -> tuple[float, float]:
        """The plane's UV seen at a pixel centre (camera sees the middle half of the 4-unit plane)."""
        return (0.25 + 0.5 * (x + 0.5) / self.width, 0.25 + 0.5 * (y + 0.5) / self.height)


def _clear_scene(scene: bpy.types.Scene) -> None:
    for obj in list(scene.objects):
        bpy.data.objects.remove(obj, do_unlink=True)


def setup_recipe_scene(material: bpy.types.Material, size: int = RECIPE_SIZE, samples: int = 1,
                       shape: str = "PLANE") -> bpy.types.Scene:
    """A scene that renders `material` with the exact-colour recipe (PLANE) or as a lit preview (SPHERE)."""
    scene = bpy.data.scenes.get("mtlx_measure") or bpy.data.scenes.new("mtlx_measure")
    _clear_scene(scene)
    if shape == "PLANE":
        mesh = bpy.data.meshes.new("mtlx_plane")
        mesh.from_pydata([(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [], [(0, 1, 2, 3)])
        uv = mesh.uv_layers.new(name="UVMap")
        for loop, co in zip(uv.data, [(0, 0), (1, 0), (1, 1), (0, 1)], strict=True):
            loop.uv = co
    else:
        mesh = _uv_sphere()
    obj = bpy.data.objects.new("mtlx_preview", mesh)
    mesh.materials.append(material)
    scene.collection.objects.link(obj)
    cam_data = bpy.data.cameras.new("mtlx_camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 2.0 if shape == "PLANE" else 2.4
    cam = bpy.data.objects.new("mtlx_camera", cam_data)
    cam.location = (0.0, 0.0, 5.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    if shape != "PLANE":
        # A grey world lights the side the sun misses (and shows glass and metal something to reflect).
        world = bpy.data.worlds.get("mtlx_preview_world") or bpy.data.worlds.new("mtlx_preview_world")
        world.color = (0.18, 0.18, 0.18)
        scene.world = world
        light_data = bpy.data.lights.new("mtlx_sun", type="SUN")
        light_data.energy = 3.0
        light = bpy.data.objects.new("mtlx_sun", light_data)
        light.rotation_euler = (0.6, 0.3, 0.0)
        scene.collection.objects.link(light)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    # A near-zero pixel filter makes every sample land at the pixel centre, so spatial graphs are exact too.
    scene.cycles.filter_width = 0.01
    scene.render.resolution_x = size
    scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.exr_codec = "NONE"
    return scene


def _uv_sphere() -> bpy.types.Mesh:
    import bmesh

    mesh = bpy.data.meshes.new("mtlx_sphere")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=48, v_segments=24, radius=1.0, calc_uvs=True)
    for face in bm.faces:
        face.smooth = True
    bm.to_mesh(mesh)
    bm.free()
    return mesh


def render(scene: bpy.types.Scene, path: str | None = None) -> RenderResult:
    """Render a scene to an EXR file and read its linear pixels back."""
    if path is None:
        fd, path = tempfile.mkstemp(suffix=".exr")
        os.close(fd)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=scene.name)
    image = bpy.data.images.load(path, check_existing=False)
    try:
        width, height = image.size
        import numpy as np

        buf = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(buf)
        return RenderResult(path, width, height, buf.tolist())
    finally:
        bpy.data.images.remove(image)


def emission_material(name: str) -> tuple[bpy.types.Material, bpy.types.Node]:
    """A material whose surface is Emission (strength 1) -> Material Output; returns it and the Emission node."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree if mat.node_tree is not None else _init_tree(mat)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    tree.links.new(emission.outputs["Emission"], out.inputs["Surface"])
    return mat, emission


def _init_tree(mat: bpy.types.Material):
    mat.use_nodes = True  # deprecated in 5.0 but still how an empty material gets its tree
    return mat.node_tree
