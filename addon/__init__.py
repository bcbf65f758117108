"""Blender glue: maps the core's MaterialX model onto native node groups and back.

Flow on import: read (mtlx_core) -> resolve (mtlx_core) -> map (addon.mapping) -> build (addon.build);
export walks the same steps back. Only operators talk to the user (``self.report``).
"""

_classes: tuple = ()


def register() -> None:
    import bpy

    for cls in _classes:
        bpy.utils.register_class(cls)


def unregister() -> None:
    import bpy

    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
