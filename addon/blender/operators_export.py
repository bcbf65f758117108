"""Export operators: File > Export > MaterialX, and "publish as definition" for a node group."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper


def _active_group(context):
    """The node group being edited in the shader editor, else the active group node's tree."""
    space = context.space_data
    tree = getattr(space, "edit_tree", None) if space is not None else None
    if tree is not None and tree.bl_idname == "ShaderNodeTree" and tree in bpy.data.node_groups.values():
        return tree
    node = getattr(tree, "nodes", None) and tree.nodes.active
    if node is not None and node.bl_idname == "ShaderNodeGroup":
        return node.node_tree
    return None


class EXPORT_SCENE_OT_materialx(bpy.types.Operator, ExportHelper):  # noqa: N801 (Blender's naming rule)
    """Export materials or a node group to MaterialX; node groups become nested nodegraphs"""

    bl_idname = "export_scene.materialx"
    bl_label = "Export MaterialX"
    bl_options = {"REGISTER", "PRESET"}  # noqa: RUF012 (Blender reads a set here)

    filename_ext = ".mtlx"
    filter_glob: StringProperty(default="*.mtlx", options={"HIDDEN"})  # type: ignore[valid-type]
    selection: EnumProperty(  # type: ignore[valid-type]
        name="Export", default="ACTIVE_MATERIAL",
        items=(("ACTIVE_MATERIAL", "Active Material", "The active object's active material"),
               ("ALL_MATERIALS", "All Materials", "Every material with a node tree"),
               ("SELECTED_GROUP", "Selected Node Group", "The node group edited or selected in the shader editor")))
    surface: EnumProperty(  # type: ignore[valid-type]
        name="Surface", default="open_pbr",
        items=(("open_pbr", "OpenPBR", "Principled BSDF becomes open_pbr_surface"),
               ("standard", "Standard Surface", "Principled BSDF becomes standard_surface")))
    flatten: BoolProperty(name="Flatten", default=False,  # type: ignore[valid-type]
                          description="Write no nested nodegraphs, for tools that can't read nesting")
    texture_paths: EnumProperty(  # type: ignore[valid-type]
        name="Texture Paths", default="relative",
        items=(("relative", "Relative", "Relative to the exported file"), ("absolute", "Absolute", "Full paths")))
    backup: BoolProperty(name="Keep Backup", default=False,  # type: ignore[valid-type]
                         description="Keep the file being replaced as <file>.bak")
    node_group: StringProperty(name="Node Group", default="",  # type: ignore[valid-type]
                               description="The group to export with Selected Node Group (default: the active one)")
    bake: BoolProperty(name="Bake Unexportable Nodes", default=False,  # type: ignore[valid-type]
                       description="Bake nodes with no MaterialX equivalent (Light Path, AO, Bevel, Script, ...) with "
                                   "Cycles over the object's UV map to EXR images beside the file, read by image "
                                   "nodes in their place")
    bake_size: IntProperty(name="Bake Size", default=1024, min=1, max=16384,  # type: ignore[valid-type]
                           subtype="PIXEL", description="Width and height of each baked image")

    def invoke(self, context, event):
        from .preferences import export_defaults

        defaults = export_defaults(context)
        if not self.properties.is_property_set("surface"):
            self.surface = defaults.surface
        if not self.properties.is_property_set("flatten"):
            self.flatten = defaults.flatten
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        from ..context import ExportOptions
        from ..exp.pipeline import export_materialx

        materials, groups = [], []
        if self.selection == "ACTIVE_MATERIAL":
            obj = context.active_object
            mat = obj.active_material if obj is not None else None
            if mat is None:
                self.report({"ERROR"}, "No active material to export")
                return {"CANCELLED"}
            materials = [mat]
        elif self.selection == "ALL_MATERIALS":
            materials = [m for m in bpy.data.materials if m.node_tree is not None and m.users]
        else:
            group = bpy.data.node_groups.get(self.node_group) if self.node_group else _active_group(context)
            if group is None:
                self.report({"ERROR"}, "No node group is being edited or selected")
                return {"CANCELLED"}
            groups = [group]
        from .preferences import export_options_from

        options = export_options_from(self, context, ExportOptions)
        try:
            report = export_materialx(self.filepath, materials, groups, options)
        except Exception as exc:  # the write is atomic: the destination is untouched
            self.report({"ERROR"}, f"MaterialX export failed: {exc}")
            return {"CANCELLED"}
        for line in report.warnings[:10]:
            self.report({"WARNING"}, line)
        for line in report.info[:5]:  # what export changed on purpose, e.g. file names rebased to the new folder
            self.report({"INFO"}, line)
        summary = f"Exported {len(report.materials)} material(s), {len(report.nodegraphs)} nodegraph(s)"
        if report.baked:
            summary += f"; {len(report.baked)} output(s) baked to images beside the file"
        if report.unsupported:
            names = ", ".join(item["name"] for item in report.unsupported[:5])
            summary += f"; {len(report.unsupported)} unsupported node(s) left out: {names}"
        self.report({"INFO"}, summary)
        return {"FINISHED"}


class NODE_OT_materialx_publish_definition(bpy.types.Operator, ExportHelper):  # noqa: N801
    """Publish the node group as a MaterialX definition: a nodedef plus its functional nodegraph"""

    bl_idname = "node.materialx_publish_definition"
    bl_label = "Publish as MaterialX Definition"
    bl_options = {"REGISTER"}  # noqa: RUF012 (Blender reads a set here)

    filename_ext = ".mtlx"
    filter_glob: StringProperty(default="*.mtlx", options={"HIDDEN"})  # type: ignore[valid-type]
    node_group: StringProperty(name="Node Group", default="")  # type: ignore[valid-type]

    def execute(self, context):
        from ..exp.publish import publish

        group = bpy.data.node_groups.get(self.node_group) if self.node_group else _active_group(context)
        if group is None:
            self.report({"ERROR"}, "No node group to publish")
            return {"CANCELLED"}
        try:
            path = publish(group, self.filepath)
        except Exception as exc:
            self.report({"ERROR"}, f"Publishing failed: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Published '{group.name}' to {path}")
        return {"FINISHED"}


def menu_export(self, context) -> None:
    self.layout.operator(EXPORT_SCENE_OT_materialx.bl_idname, text="MaterialX (.mtlx)")


classes = (EXPORT_SCENE_OT_materialx, NODE_OT_materialx_publish_definition)
menus = ((bpy.types.TOPBAR_MT_file_export, menu_export),)
