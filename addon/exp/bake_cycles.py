"""The bake fallback's Cycles part: bake.py's targets baked to EXR images, and the passes around it.

Nothing the user has is edited. Per material, a scratch scene holds a copy of one object using it (its mesh
copied too) whose slots show a copy of the material; the groups on the way down to a baked node are copied per
use, each given a temporary output carrying the node's value up to an Emission on a new Material Output, and
Cycles bakes the emission over the object's default (active render) UV map. Every copy, image and the scene
are removed afterwards, in a ``finally``: the .blend is left as it was (tests/bpy/test_export_bake.py checks).

Near texel centres: Blender's bake rasterizer samples texel (i, j) at UV ((i + 0.501) / w, (j + 0.502) / h)
(measured: a baked UV gradient is off by exactly 0.001 and 0.002 texels), a tie-break for texel centres on the
edge two triangles share (the diagonal of an axis-aligned quad crosses them: measured, such a texel is then
skipped and filled from its neighbour). The bake rasterizes a copy of the UV map shifted back by that offset
but what float precision needs to still break the tie (``raster_residual``: a tenth of it up to 100 texels,
growing to all of it at about 1000), so the first sample of a texel lands that close to its centre (later
samples are jittered over the texel). Measured on the test's Script at 32 texels: the re-imported render is
within 3.2e-5 of the original's at texel centres, 3.2e-4 without the shift.

Data (floats, vectors) goes into Non-Color float images, colours into the working space (the texels are written
as they are, the colour space is the image node's in the document); a 32-bit EXR keeps the floats, negative
values included, and an Image Texture read with linear filtering at a texel centre returns the texel.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import bpy

from ..context import ExportContext
from ..table.colorspaces import NON_COLOR
from .bake import (
    Baked,
    Target,
    bake_file,
    baked_lines,
    find_targets,
    is_lost,
    output_name,
    samples_for,
    standalone_lines,
    substitute,
    uses_script,
)
from .passes import Unmapped, unmap_trees
from .unmap import Unmapper

BAKE_UV = "mtlx_bake_uv"
RASTER_OFFSET = (0.001, 0.002)  # texels: where Blender's bake rasterizer samples past each texel's centre
MAX_UV_MAPS = 8  # a mesh holds at most eight UV maps: with eight, the bake samples 0.002 texels off centre
BAKE_MARGIN = 16  # texels the bake extends past each UV island (Blender's default), so filtering sees no gap
_SOCKET_TYPE = {"VALUE": "NodeSocketFloat", "VECTOR": "NodeSocketVector", "RGBA": "NodeSocketColor"}
_GEOMETRY = frozenset({"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD", "VOLUME"})


def bake_passes(ctx: ExportContext, materials: Sequence, node_groups: Sequence) -> Unmapped:
    """passes.unmap_trees with the bake between gather and the natives pass: each material's lost outputs
    baked and replaced by Image Textures (bake.substitute); what can't be baked stays lost, with the reason."""
    library, options, report = ctx.library, ctx.options, ctx.report

    def lost(node, tree) -> bool:
        return is_lost(node, tree, library, options.surface)

    def prepare(trees) -> None:
        nested = Unmapper(trees, library).is_nested_graph
        baked: list[Baked] = []
        how: dict[str, str] = {}  # material -> how its bakes were made, for the warnings
        taken: set[str] = set()  # image file names given out
        for mat in materials:
            if f"material:{mat.name}" in trees:
                targets, unbakeable = find_targets(trees, mat.name, lost, nested)
                report.warnings.extend(unbakeable)
                if targets:
                    baked += _bake_material_targets(ctx, trees, mat, targets, taken, how)
        report.warnings.extend(standalone_lines(trees, [g.name for g in node_groups], lost, nested))
        dropped, notes = substitute(trees, baked, [*(f"material:{m.name}" for m in materials),
                                                   *(g.name for g in node_groups)])
        report.warnings.extend(baked_lines(baked, dropped, how) + notes)

    return unmap_trees(ctx, materials, node_groups, prepare)


def _bake_material_targets(ctx: ExportContext, trees, mat, targets: list[Target], taken: set[str],
                           how: dict[str, str]) -> list[Baked]:
    options, report = ctx.options, ctx.report
    files = {t: bake_file(ctx.path, t, output_name(trees, t), taken) for t in targets}
    samples = max(samples_for(trees, t, options.bake_samples) for t in targets)
    osl = uses_script(trees, f"material:{mat.name}")
    done = bake_material(mat, targets, files, options.bake_size, samples, osl)
    report.warnings += [f"{mat.name}: {line}; its lost nodes stay lost" for line in done.errors]
    how[mat.name] = (f"{options.bake_size}x{options.bake_size}, {samples} sample(s), over UV map '{done.uv_map}' "
                     f"of object '{done.object}'")
    report.baked += [{"material": mat.name, "node": b.target.where, "output": output_name(trees, b.target),
                      "file": b.file, "object": done.object, "uv_map": done.uv_map} for b in done.baked]
    return done.baked


# -- one material's bake ----------------------------------------------------------------------------------------
@dataclass
class MaterialBake:
    object: str = ""
    uv_map: str = ""
    baked: list[Baked] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


def bake_object(mat: bpy.types.Material) -> tuple[bpy.types.Object | None, str]:
    """The mesh object to bake ``mat`` over (the first by name using it and having a UV map), or the reason."""
    users = sorted((o for o in bpy.data.objects if any(s.material == mat for s in o.material_slots)),
                   key=lambda o: o.name)
    meshes = [o for o in users if o.type == "MESH"]
    with_uv = [o for o in meshes if o.data.uv_layers]
    if with_uv:
        return with_uv[0], ""
    if meshes:
        return None, f"no UV map on {', '.join(repr(o.name) for o in meshes)} to bake over"
    if users:
        return None, f"it is on no mesh object (only {', '.join(repr(o.name) for o in users)}) to bake over"
    return None, "no object uses it, so there is no surface to bake over"


def bake_material(mat: bpy.types.Material, targets: list[Target], files: dict[Target, str], size: int,
                  samples: int, osl: bool) -> MaterialBake:
    """Bake each target's value over an object using ``mat`` into the file named for it (EXR, 32-bit float)."""
    obj, reason = bake_object(mat)
    if obj is None:
        return MaterialBake(errors=[reason])
    done = MaterialBake(object=obj.name, uv_map=_default_uv(obj.data).name)
    scratch = _Scratch()
    try:
        scene, tmp, copy, bake_uv = _bake_scene(obj, mat, scratch, size, samples, osl)
        tree = copy.node_tree
        emission, image_node = _bake_output(tree)
        copies: dict = {}
        for t in targets:
            image = scratch.add(bpy.data.images.new(f"mtlx_bake_{t.node}", size, size, alpha=False,
                                                    float_buffer=True))
            # A new float image is in the working space: colours are read back in it. Saved as data, so that
            # Blender writes the texels as they are (a colour image would be written encoded).
            colorspace = image.colorspace_settings.name if t.kind == "RGBA" else NON_COLOR
            image.colorspace_settings.name = NON_COLOR
            tree.links.new(_route(tree, t, copies, scratch), emission.inputs["Color"])
            image_node.image = image
            tree.nodes.active = image_node
            error = _bake(scene, tmp, bake_uv) or _save(image, files[t], scene)
            if error:
                done.errors.append(f"'{t.where}' could not be baked ({error})")
                continue
            done.baked.append(Baked(t, files[t], colorspace))
    finally:
        scratch.remove()
    return done


class _Scratch:
    """Every datablock one bake makes, removed together (scenes first, so objects have no users left)."""

    def __init__(self) -> None:
        self.blocks: list = []

    def add(self, block):
        self.blocks.append(block)
        return block

    def remove(self) -> None:
        kinds = ((bpy.types.Scene, bpy.data.scenes), (bpy.types.Object, bpy.data.objects),
                 (bpy.types.Mesh, bpy.data.meshes), (bpy.types.Material, bpy.data.materials),
                 (bpy.types.ShaderNodeTree, bpy.data.node_groups), (bpy.types.Image, bpy.data.images))
        for kind, collection in kinds:
            for block in [b for b in self.blocks if isinstance(b, kind)]:
                collection.remove(block)
        self.blocks.clear()


def _bake_scene(obj, mat, scratch: _Scratch, size: int, samples: int, osl: bool):
    """A scene of its own: a copy of ``obj`` showing a copy of ``mat`` (other slots a blank material), the
    source scene's other renderable objects (they occlude, for AO) and world, and Cycles set for the bake."""
    source = obj.users_scene[0] if obj.users_scene else bpy.context.scene
    scene = scratch.add(bpy.data.scenes.new("mtlx_bake"))
    mesh = scratch.add(obj.data.copy())
    tmp = scratch.add(obj.copy())
    tmp.data = mesh
    tmp.parent = None
    tmp.matrix_world = obj.matrix_world.copy()
    tmp.animation_data_clear()
    tmp.hide_render = False
    copy = scratch.add(mat.copy())
    blank = None
    for slot in tmp.material_slots:
        if slot.material == mat:
            slot.material = copy
        else:
            if blank is None:
                blank = _blank_material(scratch)
            slot.material = blank
    scene.collection.objects.link(tmp)
    view = next((v for v in source.view_layers if v.use), source.view_layers[0])
    for other in view.objects:  # what the source scene renders (excluded collections left out)
        if other is not obj and other.type in _GEOMETRY and not other.hide_render:
            scene.collection.objects.link(other)
    scene.world = source.world
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.seed = 0
    cycles.use_animated_seed = False
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.shading_system = osl
    layer = scene.view_layers[0]
    tmp.select_set(True, view_layer=layer)
    layer.objects.active = tmp
    return scene, tmp, copy, _shifted_uv(mesh, size)


def _shifted_uv(mesh, size: int) -> str:
    """A copy of the default UV map shifted by RASTER_OFFSET texels, for the bake to rasterize; its name."""
    source = _default_uv(mesh)
    if len(mesh.uv_layers) >= MAX_UV_MAPS:
        return source.name
    import numpy as np  # Blender's own; loaded only when baking

    name = source.name
    uvs = np.empty((len(source.data), 2), dtype=np.float32)
    source.data.foreach_get("uv", uvs.ravel())
    uvs += (1.0 - raster_residual(size)) * np.array(RASTER_OFFSET, dtype=np.float32) / size
    shifted = mesh.uv_layers.new(name=BAKE_UV, do_init=False)
    shifted.data.foreach_set("uv", uvs.ravel())
    mesh.uv_layers[name].active_render = True  # what the material reads stays the default UV map
    return shifted.name


def _default_uv(mesh):
    """The UV map a material reads by default (the one rendered), by each map's flag: every Blender we support
    has that, not all have ``uv_layers.active_render``."""
    return next((u for u in mesh.uv_layers if u.active_render), mesh.uv_layers.active)


def raster_residual(size: int) -> float:
    """The fraction of Blender's sampling offset to keep at ``size`` texels: at least eight float32 steps of a
    texel coordinate (which reaches ``size``), so samples on a shared edge still fall to one side; at most all."""
    return min(1.0, max(0.1, 8.0 * size * 2.0**-23 / RASTER_OFFSET[0]))


def _blank_material(scratch: _Scratch):
    """For the object's other slots: the bake needs an image in every material; this one's takes their texels."""
    blank = scratch.add(bpy.data.materials.new("mtlx_bake_blank"))
    tree = blank.node_tree if blank.node_tree is not None else _init_tree(blank)
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = scratch.add(bpy.data.images.new("mtlx_bake_blank", 1, 1))
    tree.nodes.active = node
    return blank


def _init_tree(mat):
    mat.use_nodes = True  # Blender before 5.0: a new material has no node tree until asked
    return mat.node_tree


def _bake_output(tree):
    """A new active Material Output showing an Emission (strength 1), and the Image Texture to bake into."""
    active = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output), None)
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    out.target = "ALL"
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    tree.links.new(emission.outputs["Emission"], out.inputs["Surface"])
    if active is not None and active.inputs["Displacement"].is_linked:  # displacement moves the bake's normals
        tree.links.new(active.inputs["Displacement"].links[0].from_socket, out.inputs["Displacement"])
    out.is_active_output = True
    return emission, tree.nodes.new("ShaderNodeTexImage")


def _route(tree, t: Target, copies: dict, scratch: _Scratch):
    """The output socket, in the material copy's tree, carrying the target's value: through a copy of every group
    on the way down (one per use prefix, ``copies``), each with a temporary output for it."""
    chain = []
    for i, (_key, group_node) in enumerate(t.frames):
        node = tree.nodes[group_node]
        prefix = t.frames[: i + 1]
        if prefix not in copies:
            copies[prefix] = scratch.add(node.node_tree.copy())
            node.node_tree = copies[prefix]
        chain.append(node)
        tree = copies[prefix]
    sock = _by_id(tree.nodes[t.node].outputs, t.socket)
    for node in reversed(chain):
        inner = node.node_tree
        item = inner.interface.new_socket(name="mtlx_bake", in_out="OUTPUT", socket_type=_SOCKET_TYPE[t.kind])
        outs = [n for n in inner.nodes if n.bl_idname == "NodeGroupOutput"]
        out = next((n for n in outs if n.is_active_output), None) or (outs[0] if outs else
                                                                       inner.nodes.new("NodeGroupOutput"))
        inner.links.new(sock, _by_id(out.inputs, item.identifier))
        sock = _by_id(node.outputs, item.identifier)
    return sock


def _by_id(sockets, identifier: str):
    return next(s for s in sockets if s.identifier == identifier)


def _bake(scene, obj, uv_map: str) -> str:
    """Bake the emission into the active Image Texture; an error message, or "" when it baked."""
    layer = scene.view_layers[0]
    try:
        with bpy.context.temp_override(scene=scene, view_layer=layer, active_object=obj, object=obj,
                                       selected_objects=[obj], selected_editable_objects=[obj]):
            bpy.ops.object.bake(type="EMIT", uv_layer=uv_map, margin=BAKE_MARGIN, margin_type="EXTEND",
                                use_clear=True, use_selected_to_active=False, target="IMAGE_TEXTURES",
                                save_mode="INTERNAL")
    except RuntimeError as exc:  # Blender's own message: no UV map, a circular dependency, ...
        return str(exc).strip().removeprefix("Error: ").strip()
    return ""


def _save(image, path: str, scene) -> str:
    """Write the baked image as a 32-bit float RGB EXR, ZIP-compressed (lossless: measured a third of the size or less
    of Image.save's uncompressed file, same texels); an error message, or ""."""
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_mode = "RGB"
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        image.save_render(path, scene=scene)
    except (OSError, RuntimeError) as exc:
        return f"{path}: {exc}"
    return ""
