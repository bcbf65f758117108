"""The shader editor's MaterialX sidebar panel, and drag and drop of .mtlx files (a FileHandler).

The panel shows, for the selected group node, else the group being edited, else the material: its MaterialX
name path and definition, the active node's name path, and the warnings of the import that made it (from its
import log text). Its export and publish buttons exist only when the export operators are registered
(``addon/operators_export.py`` is optional), so the panel never offers an operator that isn't there.
"""

from __future__ import annotations

from typing import Any

import bpy

from .operators_import import LOG_PROP, log_warnings

IMPORT_OPERATOR = "import_scene.materialx"
EXPORT_OPERATOR = "export_scene.materialx"
PUBLISH_OPERATOR = "node.materialx_publish_definition"
MAX_WARNING_LINES = 8


def operator_available(idname: str) -> bool:
    """Is the operator `module.name` registered? (``bpy.types`` holds ``MODULE_OT_name`` while it is.)"""
    module, _, name = idname.partition(".")
    return hasattr(bpy.types, f"{module.upper()}_OT_{name}")


def drop_target_ok(context) -> bool:
    """Drops go to the main region of a 3D viewport or of a node editor showing a shader tree."""
    area = context.area
    region = context.region
    if area is None or (region is not None and region.type != "WINDOW"):
        return False
    if area.type == "VIEW_3D":
        return True
    return area.type == "NODE_EDITOR" and getattr(context.space_data, "tree_type", "") == "ShaderNodeTree"


class MATERIALX_FH_mtlx(bpy.types.FileHandler):  # noqa: N801 (Blender's naming rule)
    bl_idname = "MATERIALX_FH_mtlx"
    bl_label = "MaterialX"
    bl_import_operator = IMPORT_OPERATOR
    bl_file_extensions = ".mtlx;.zip"

    @classmethod
    def poll_drop(cls, context) -> bool:
        return drop_target_ok(context)


def panel_target(context: bpy.types.Context) -> tuple[str, bpy.types.ShaderNodeTree | bpy.types.Material] | None:
    """('group', node group) or ('material', material) the panel describes, or None."""
    space = context.space_data
    tree = getattr(space, "edit_tree", None)
    if tree is None:
        return None
    node = tree.nodes.active
    if node is not None and node.select and node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None:
        return "group", node.node_tree
    if not tree.is_embedded_data:
        return "group", tree
    owner = getattr(space, "id", None)
    if isinstance(owner, bpy.types.Material):
        return "material", owner
    return None


def _set_known(op, **values: Any) -> None:
    """Set the operator properties that exist (the export operators' names are theirs to choose)."""
    rna = getattr(op, "bl_rna", None)
    for key, value in values.items():
        if rna is not None and key in rna.properties:
            setattr(op, key, value)


def draw_panel(layout, context) -> None:
    target = panel_target(context)
    if target is None:
        layout.label(text="No material or group")
        return
    kind, block = target
    col = layout.column(align=True)
    col.label(text=f"{kind.title()}: {block.name}", icon="NODETREE" if kind == "group" else "MATERIAL")
    path = block.get("mtlx_name_path")
    col.label(text=f"Name path: {path}" if path else "Not imported from MaterialX")
    if nodedef := block.get("mtlx_nodedef"):
        col.label(text=f"Definition: {nodedef}")
    if source := block.get("mtlx_source"):
        col.label(text=f"Source: {source}", icon="TEXT")
    node = context.space_data.edit_tree.nodes.active
    if node is not None and node.get("mtlx_name_path"):
        col.label(text=f"Active node: {node['mtlx_name_path']} ({node.get('mtlx_category', '?')})")

    log = bpy.data.texts.get(block.get(LOG_PROP, ""))
    if log is not None:
        warnings = log_warnings(log)
        box = layout.box()
        box.label(text=f"{len(warnings)} warning(s) in '{log.name}'", icon="ERROR" if warnings else "CHECKMARK")
        for line in warnings[:MAX_WARNING_LINES]:
            box.label(text=line)
        if len(warnings) > MAX_WARNING_LINES:
            box.label(text=f"... {len(warnings) - MAX_WARNING_LINES} more in the text")

    # The export operator picks what to export with `selection`; `node_group`/`material` name it exactly
    # where the operator offers them.
    if kind == "group":
        names = {"selection": "SELECTED_GROUP", "node_group": block.name}
    else:
        names = {"selection": "ACTIVE_MATERIAL", "material": block.name}
    if operator_available(EXPORT_OPERATOR):
        text = "Export Group as Nodegraph" if kind == "group" else "Export Material"
        _set_known(layout.operator(EXPORT_OPERATOR, text=text, icon="EXPORT"), **names)
    if kind == "group" and operator_available(PUBLISH_OPERATOR):
        _set_known(layout.operator(PUBLISH_OPERATOR, text="Publish as Definition", icon="NODE"),
                   node_group=block.name)


class NODE_PT_materialx(bpy.types.Panel):  # noqa: N801
    bl_space_type = "NODE_EDITOR"
    bl_region_type = "UI"
    bl_category = "MaterialX"
    bl_label = "MaterialX"

    @classmethod
    def poll(cls, context) -> bool:
        space = context.space_data
        return space is not None and space.type == "NODE_EDITOR" and space.tree_type == "ShaderNodeTree"

    def draw(self, context) -> None:
        draw_panel(self.layout, context)


classes = (MATERIALX_FH_mtlx, NODE_PT_materialx)
