"""Blender glue: maps the core's MaterialX model onto native node groups and back.

Flow on import: read (mtlx_core) -> resolve (mtlx_core) -> map (addon.map) -> build (addon.build);
export walks the same steps back. Only operators talk to the user (``self.report``). bpy-heavy modules are
imported inside register(), so enabling the add-on stays cheap.
"""


def register() -> None:
    import bpy

    from . import operators

    for cls in operators.classes:
        bpy.utils.register_class(cls)
    for menu, func in operators.menus:
        menu.append(func)


def unregister() -> None:
    import bpy

    from . import operators

    for menu, func in operators.menus:
        menu.remove(func)
    for cls in reversed(operators.classes):
        bpy.utils.unregister_class(cls)
