"""Blender glue: maps the core's MaterialX model onto native node groups and back.

Flow on import: read (mtlx_core) -> resolve (mtlx_core) -> map (addon.map) -> build (addon.builder);
export walks the same steps back. Only operators talk to the user (``self.report``).

Registration stays cheap: nothing here imports bpy or the core at module level, and the modules registered
below load neither lxml nor the mapping table until an operator runs. Optional modules (the export operators,
the USD hook) are registered only when present, each with its classes and menu entries, or its own
``register()``; one failing never keeps the import operator from registering.
"""

from __future__ import annotations

import importlib
import importlib.util

# Always there: preferences first (operators read them), then the import operator, then the panel that
# draws the operators.
_MODULES = ("blender.preferences", "blender.operators_import", "blender.operators_library", "blender.operators_export",
            "blender.ui")
_OPTIONAL = ("blender.usd_hook",)
_registered: list = []


def _optional(name: str):
    try:
        found = importlib.util.find_spec(f".{name}", __package__) is not None
    except (ImportError, ValueError):
        found = False
    return importlib.import_module(f".{name}", __package__) if found else None


def _register_module(module) -> None:
    import bpy

    if hasattr(module, "register"):
        module.register()
    else:
        for cls in getattr(module, "classes", ()):
            bpy.utils.register_class(cls)
        for menu, func in getattr(module, "menus", ()):
            menu.append(func)
    _registered.append(module)


def _unregister_module(module) -> None:
    import bpy

    if hasattr(module, "unregister"):
        module.unregister()
        return
    for menu, func in getattr(module, "menus", ()):
        menu.remove(func)
    for cls in reversed(getattr(module, "classes", ())):
        if getattr(cls, "is_registered", True):
            bpy.utils.unregister_class(cls)


def register() -> None:
    for name in _MODULES:
        _register_module(importlib.import_module(f".{name}", __package__))
    for name in _OPTIONAL:
        try:
            module = _optional(name)
            if module is not None:
                _register_module(module)
        except Exception as exc:  # an optional feature must not take the import operator down with it
            print(f"MaterialX: {name} not registered: {type(exc).__name__}: {exc}")


def unregister() -> None:
    while _registered:
        module = _registered.pop()
        try:
            _unregister_module(module)
        except Exception as exc:
            print(f"MaterialX: {module.__name__} not unregistered cleanly: {type(exc).__name__}: {exc}")
