"""What export needs from Blender beside the node trees: the texture spaces of the exported materials' users
(for exp/generated.py, which writes Generated coordinates as object-space position)."""

from __future__ import annotations

from collections.abc import Iterable

from .generated import Space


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


