"""Load the extension package as `mtlx_bridge` before any bpy test module is collected."""

from tests.bpy.harness import bridge

bridge()
