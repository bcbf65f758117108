"""Blender extension root: MaterialX import/export that keeps nested nodegraphs as nested node groups.

Blender loads this package as ``bl_ext.<repository>.<id>``; everything below is imported relatively, so the
extension never edits sys.path. Nothing heavy is imported until Blender calls ``register``.
"""


def register() -> None:
    from .addon import register as _register

    _register()


def unregister() -> None:
    from .addon import unregister as _unregister

    _unregister()
