"""What export needs from Blender beside the node trees: the texture spaces of the exported materials' users
(for exp/generated.py, which writes Generated coordinates as object-space position), the scene camera (for
exp/camera_coords.py, which writes Camera and Window coordinates through its matrices) and the imported light
objects (for exp/light_edits.py, which writes what was edited on them)."""

from __future__ import annotations

from collections.abc import Iterable

from ..context import SOURCE_KEY
from .camera_coords import CameraView, camera_rows, window_rows
from .generated import Space
from .light_edits import LightState


def texture_spaces(materials: Iterable) -> tuple[dict[str, list[Space]], list[str]]:
    """The texture spaces of each material's users (objects with the material in a slot and a texture space),
    by material name, in object order; and warnings for users whose Generated coordinates ``position`` can't
    follow (deformed by modifiers or shape keys)."""
    import bpy

    wanted = {m.name for m in materials}
    spaces: dict[str, list[Space]] = {name: [] for name in wanted}
    warnings: list[str] = []
    for obj in bpy.data.objects:
        data = obj.data
        if data is None or not hasattr(data, "texspace_location"):
            continue
        used = {slot.material.name for slot in obj.material_slots if slot.material is not None} & wanted
        if not used:
            continue
        space = (tuple(map(float, data.texspace_location)), tuple(map(float, data.texspace_size)))
        for name in sorted(used):
            if space not in spaces[name]:
                spaces[name].append(space)
        keys = getattr(data, "shape_keys", None)
        if len(obj.modifiers) or (keys is not None and len(keys.key_blocks) > 1):
            warnings.append(f"object '{obj.name}': Generated coordinates follow its undeformed mesh, MaterialX's "
                            "position the deformed one (modifiers or shape keys): they differ where it deforms")
    return spaces, warnings




def scene_camera() -> CameraView | None:
    """The scene camera as it stands (evaluated: constraints and animation at the scene's current frame): the
    current scene's, or when it has none the camera of the one other scene that has one (a file whose render
    scene isn't the one open); None when there is no such camera."""
    import bpy

    scene = bpy.context.scene
    if scene is None or scene.camera is None:
        others = [s for s in bpy.data.scenes if s.camera is not None]
        if len(others) != 1:
            return None
        scene = others[0]
    cam = scene.camera
    if scene is bpy.context.scene:
        depsgraph = bpy.context.evaluated_depsgraph_get()
    else:  # another scene's depsgraph is evaluated only when asked (its objects' matrices are stale till then)
        scene.view_layers[0].update()
        depsgraph = scene.view_layers[0].depsgraph
    evaluated = cam.evaluated_get(depsgraph)
    view = evaluated.matrix_world.inverted()
    render = scene.render
    projection = evaluated.calc_matrix_camera(depsgraph, x=render.resolution_x, y=render.resolution_y,
                                              scale_x=render.pixel_aspect_x, scale_y=render.pixel_aspect_y)
    panoramic = getattr(cam.data, "type", "") == "PANO"
    name = cam.name if scene is bpy.context.scene else f"{cam.name}' of scene '{scene.name}"
    return CameraView(name, scene.frame_current, (render.resolution_x, render.resolution_y),
                      camera_rows([list(row) for row in view]),
                      None if panoramic else window_rows([list(row) for row in projection @ view]))


def light_states(source: str | None) -> dict[str, LightState]:
    """The light objects an import made from the source record ``source``, by the name path of their MaterialX
    light. Objects are read as their location, rotation, scale and parents make them, from ``matrix_basis`` (a
    file saved right after a scripted move can still hold the old ``matrix_world``); constraints and drivers are
    not evaluated."""
    import bpy
    from mathutils import Vector

    states: dict[str, LightState] = {}
    if not source:
        return states
    for obj in bpy.data.objects:
        path = obj.get("mtlx_name_path")
        if obj.type != "LIGHT" or obj.get(SOURCE_KEY) != source or not path:
            continue
        world, holder = obj.matrix_basis.copy(), obj
        while holder.parent is not None:
            world = holder.parent.matrix_basis @ holder.matrix_parent_inverse @ world
            holder = holder.parent
        data = obj.data
        tree = getattr(data, "node_tree", None)
        decay = tree.nodes.get("decay_rate") if tree is not None else None
        states[path] = LightState(
            obj.name, tuple(map(float, world.translation)),
            tuple(map(float, (world.to_3x3() @ Vector((0.0, 0.0, -1.0))).normalized())),
            tuple(map(float, data.color)), float(data.energy),
            float(decay.inputs[1].default_value) if decay is not None else None,
            float(getattr(data, "spot_size", 0.0)), float(getattr(data, "spot_blend", 0.0)))
    return states
