"""Cycles as a measuring instrument: the exact-colour recipe, and the preview ball.

The recipe (measured exact to 3e-9, see shared FACTS): CPU, one sample (it lands on the pixel centre, so
spatial graphs are exact too), no denoising, no adaptive sampling, a 4x4 plane facing +Z seen by an orthographic
camera (ortho_scale 2) at (0, 0, 5), Emission strength 1, OPEN_EXR 32-bit with no codec. EXR stays linear
under any view transform. The plane is UV-mapped so pixel
(i, j) of an N x N render sees texcoord ((i + 0.5) / N * 0.5 + 0.25, …): the camera covers the plane's middle.

The preview ball (``setup_preview_scene``; ``setup_recipe_scene(shape="SPHERE")`` is the same on a transparent
film): a UV sphere, pole up, seam at the back, lit by a grey gradient environment and a key light, so textured
and UV-driven materials look like themselves. Default 192 x 192 at 16 samples: about 1.5 s of CPU time per
render (under a second on two idle cores). Every render here uses RENDER_SEED and no adaptive sampling or
denoising, so the same scene renders the same pixels (measured: bit-identical, see tools/roundtrip.py).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import bpy

RECIPE_SIZE = 32
RENDER_SEED = 0  # every render uses this seed: same scene, same samples -> same pixels
PREVIEW_SIZE = 192
PREVIEW_SAMPLES = 16
PREVIEW_LENS = 85.0  # mm on a 36 mm sensor: a mild perspective
PREVIEW_DISTANCE = 6.0  # camera to ball centre: the ball (radius 1) spans about 80% of the frame's width
PREVIEW_KEY_STRENGTH = 5.0  # sun, W/m^2
PREVIEW_WORLD = (0.015, 0.25)  # environment radiance straight down, straight up
PREVIEW_BACKDROP = (0.03, 0.12)  # what the camera sees behind the ball, bottom to top of the frame
_WORLD_VERSION = 1  # bump when _preview_world changes, so a saved scene's world is rebuilt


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
    """Remove the scene's objects, and the meshes, cameras and lights only they used (no orphans pile up)."""
    for obj in list(scene.objects):
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            collection = {"MESH": bpy.data.meshes, "CAMERA": bpy.data.cameras, "LIGHT": bpy.data.lights}
            owner = collection.get(getattr(data, "id_type", ""))
            if owner is not None:
                owner.remove(data)


def _measure_scene() -> bpy.types.Scene:
    scene = bpy.data.scenes.get("mtlx_measure") or bpy.data.scenes.new("mtlx_measure")
    _clear_scene(scene)
    return scene


def setup_recipe_scene(material: bpy.types.Material, size: int = RECIPE_SIZE, samples: int = 1,
                       shape: str = "PLANE") -> bpy.types.Scene:
    """A scene that renders `material` with the exact-colour recipe (PLANE), or the lit preview ball (SPHERE)
    on a transparent film (alpha 0 off the ball, so measurements see the material only; the environment
    still lights it). See ``setup_preview_scene``."""
    if shape != "PLANE":
        return setup_preview_scene(material, size=size, samples=samples, backdrop=False)
    scene = _measure_scene()
    mesh = bpy.data.meshes.new("mtlx_plane")
    mesh.from_pydata([(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, co in zip(uv.data, [(0, 0), (1, 0), (1, 1), (0, 1)], strict=True):
        loop.uv = co
    obj = bpy.data.objects.new("mtlx_preview", mesh)
    mesh.materials.append(material)
    scene.collection.objects.link(obj)
    cam_data = bpy.data.cameras.new("mtlx_camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 2.0
    cam = bpy.data.objects.new("mtlx_camera", cam_data)
    cam.location = (0.0, 0.0, 5.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.world = None
    _cycles(scene, size, samples)
    # A near-zero pixel filter makes every sample land at the pixel centre, so spatial graphs are exact too.
    scene.cycles.filter_width = 0.01
    return scene


def setup_preview_scene(material: bpy.types.Material, size: int = PREVIEW_SIZE, samples: int = PREVIEW_SAMPLES,
                        backdrop: bool = True) -> bpy.types.Scene:
    """The preview ball: `material` on a UV sphere of radius 1 at the origin, pole up (+Z), seen from the front.

    The camera looks along +Y at the equator, so texcoord v runs bottom (0) to top (1) and u left (about 0.28)
    to right (about 0.72) across what it sees, u = 0.5 facing the camera; the UV seam is at the back (+Y). The
    environment is a neutral vertical gradient (dark below, light above) and a soft white sun is the key light
    from the upper left, so a colour keeps its hue and the shading reads as form. `backdrop` shows the
    gradient behind the ball (previews); without it the film is transparent (measurements). Deterministic:
    fixed seed, fixed samples, no adaptive sampling, no denoising.
    """
    scene = _measure_scene()
    mesh = preview_ball_mesh()
    obj = bpy.data.objects.new("mtlx_preview", mesh)
    mesh.materials.append(material)
    scene.collection.objects.link(obj)
    cam_data = bpy.data.cameras.new("mtlx_camera")
    cam_data.type = "PERSP"
    cam_data.lens = PREVIEW_LENS
    cam_data.sensor_fit = "HORIZONTAL"
    cam = bpy.data.objects.new("mtlx_camera", cam_data)
    cam.location = (0.0, -PREVIEW_DISTANCE, 0.0)
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)  # looking along +Y, +Z up
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.world = _preview_world()
    light_data = bpy.data.lights.new("mtlx_key", type="SUN")
    light_data.energy = PREVIEW_KEY_STRENGTH
    light_data.angle = math.radians(12.0)
    light = bpy.data.objects.new("mtlx_key", light_data)
    # Light travels along the sun's local -Z: from the upper left, in front of the ball, towards it.
    light.rotation_euler = (math.radians(50.0), 0.0, math.radians(-35.0))
    scene.collection.objects.link(light)
    _cycles(scene, size, samples)
    scene.render.film_transparent = not backdrop
    return scene


def _cycles(scene: bpy.types.Scene, size: int, samples: int) -> None:
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.seed = RENDER_SEED
    scene.cycles.use_animated_seed = False
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.filter_width = 1.5
    scene.render.resolution_x = size
    scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "AgX"
    scene.view_settings.look = "None"
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.exr_codec = "NONE"


def _preview_world() -> bpy.types.World:
    """A neutral environment lighting the ball from every side: radiance PREVIEW_WORLD[0] straight down to
    PREVIEW_WORLD[1] straight up, by the ray's z. Camera rays (the backdrop, when the film isn't transparent)
    see their own vertical gradient, PREVIEW_BACKDROP from the bottom of the frame to the top."""
    world = bpy.data.worlds.get("mtlx_preview_world")
    if world is not None and world.get("mtlx_version") == _WORLD_VERSION:
        return world
    world = world or bpy.data.worlds.new("mtlx_preview_world")
    world["mtlx_version"] = _WORLD_VERSION
    world.color = (0.18, 0.18, 0.18)
    # A smooth gradient needs no importance map, and building one (1024 x 512 evaluations of the world
    # shader) would cost most of a small render.
    world.cycles.sampling_method = "NONE"
    if world.node_tree is None:
        world.use_nodes = True  # Blender before 5.0: a new world has no node tree until asked
    tree = world.node_tree
    tree.nodes.clear()
    coords = tree.nodes.new("ShaderNodeTexCoord")
    light = _grey_ramp(tree, coords.outputs["Generated"], "Z", -1.0, PREVIEW_WORLD)
    backdrop = _grey_ramp(tree, coords.outputs["Window"], "Y", 0.0, PREVIEW_BACKDROP)
    path = tree.nodes.new("ShaderNodeLightPath")
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    tree.links.new(path.outputs["Is Camera Ray"], mix.inputs["Factor"])
    tree.links.new(light, mix.inputs["A"])
    tree.links.new(backdrop, mix.inputs["B"])
    background = tree.nodes.new("ShaderNodeBackground")
    out = tree.nodes.new("ShaderNodeOutputWorld")
    tree.links.new(mix.outputs["Result"], background.inputs["Color"])
    tree.links.new(background.outputs["Background"], out.inputs["Surface"])
    return world


def _grey_ramp(tree, vector, axis: str, low: float, grey: tuple[float, float]):
    """A grey from grey[0] at vector.axis = low to grey[1] at 1 (linear); returns the colour socket."""
    split = tree.nodes.new("ShaderNodeSeparateXYZ")
    ramp = tree.nodes.new("ShaderNodeMapRange")
    ramp.inputs["From Min"].default_value = low
    ramp.inputs["From Max"].default_value = 1.0
    ramp.inputs["To Min"].default_value = grey[0]
    ramp.inputs["To Max"].default_value = grey[1]
    combine = tree.nodes.new("ShaderNodeCombineXYZ")
    tree.links.new(vector, split.inputs["Vector"])
    tree.links.new(split.outputs[axis], ramp.inputs["Value"])
    for out_axis in "XYZ":
        tree.links.new(ramp.outputs["Result"], combine.inputs[out_axis])
    return combine.outputs["Vector"]


def preview_ball_mesh(segments: int = 64, rings: int = 32) -> bpy.types.Mesh:
    """A smooth UV sphere of radius 1, pole on +Z, with a UV map: u = 0.5 faces -Y (the camera), u grows to
    the right seen from there and wraps at the back (+Y); v = 0 at the bottom pole, 1 at the top."""
    verts = [(0.0, 0.0, -1.0)]
    for i in range(1, rings):
        z, s = -math.cos(math.pi * i / rings), math.sin(math.pi * i / rings)
        for j in range(segments):
            theta = 2.0 * math.pi * (j / segments - 0.5)
            verts.append((s * math.sin(theta), -s * math.cos(theta), z))
    verts.append((0.0, 0.0, 1.0))
    top = len(verts) - 1

    def ring(i: int, j: int) -> int:  # vertex of ring i (1..rings-1), column j (wraps)
        return 1 + (i - 1) * segments + j % segments

    faces, uvs = [], []
    for j in range(segments):
        faces.append((0, ring(1, j + 1), ring(1, j)))
        uvs += [((j + 0.5) / segments, 0.0), ((j + 1) / segments, 1 / rings), (j / segments, 1 / rings)]
    for i in range(1, rings - 1):
        for j in range(segments):
            faces.append((ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)))
            v0, v1 = i / rings, (i + 1) / rings
            uvs += [(j / segments, v0), ((j + 1) / segments, v0), ((j + 1) / segments, v1), (j / segments, v1)]
    for j in range(segments):
        faces.append((ring(rings - 1, j), ring(rings - 1, j + 1), top))
        v = (rings - 1) / rings
        uvs += [(j / segments, v), ((j + 1) / segments, v), ((j + 0.5) / segments, 1.0)]
    mesh = bpy.data.meshes.new("mtlx_ball")
    mesh.from_pydata(verts, [], faces)
    layer = mesh.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", [c for uv in uvs for c in uv])
    mesh.polygons.foreach_set("use_smooth", [True] * len(faces))
    mesh.update()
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
