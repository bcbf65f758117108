"""Load the extension package as `mtlx_bridge` before any bpy test module is collected, and the fixtures the
bpy test modules share."""

import pytest

from tests.bpy.harness import bridge, reset_blender

bridge()


@pytest.fixture(scope="module")
def addon():
    """The extension registered the way Blender registers it (root package register/unregister); after the
    module's tests it is unregistered: the import operator is gone and no class of ours is still registered."""
    import sys

    import bpy

    pkg = bridge()
    reset_blender()
    pkg.register()
    yield pkg
    pkg.unregister()
    assert not hasattr(bpy.types, "IMPORT_SCENE_OT_materialx")
    ours = [cls for name, module in list(sys.modules.items()) if name.startswith(pkg.__name__ + ".")
            for cls in getattr(module, "classes", ())]
    assert ours and not any(getattr(cls, "is_registered", False) for cls in ours)
