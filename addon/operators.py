"""Blender operators and menu entries. The only place that talks to the user (``self.report``)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from .options import ImportOptions


class IMPORT_SCENE_OT_materialx(bpy.types.Operator, ImportHelper):  # noqa: N801 (Blender's naming rule)
    """Import a MaterialX document; nested nodegraphs become nested node groups"""

    bl_idname = "import_scene.materialx"
    bl_label = "Import MaterialX"
    bl_options = {"REGISTER", "UNDO", "PRESET"}  # noqa: RUF012 (Blender reads a set here)

    filename_ext = ".mtlx"
    filter_glob: StringProperty(default="*.mtlx", options={"HIDDEN"})  # type: ignore[valid-type]
    strict: BoolProperty(  # type: ignore[valid-type]
        name="Strict XML", default=False,
        description="Refuse not-quite-XML that MaterialX's own reader accepts, instead of reading it with a warning")

    def execute(self, context):
        from .importer import import_materialx

        options = ImportOptions(strict=self.strict)
        try:
            report, result = import_materialx(self.filepath, options)
        except Exception as exc:  # a bug must never take Blender down; the importer already rolled back
            self.report({"ERROR"}, f"MaterialX import failed: {exc}")
            return {"CANCELLED"}
        for line in report.errors[:20]:
            self.report({"ERROR"}, line)
        if result is None:
            self.report({"ERROR"}, f"{len(report.errors)} error(s): nothing was imported")
            return {"CANCELLED"}
        summary = (f"Imported {len(report.materials)} material(s), {len(report.node_groups)} node group(s), "
                   f"{report.nodes} nodes, depth {report.max_depth}")
        if report.unsupported:
            summary += f"; {len(report.unsupported)} unsupported node(s) kept as placeholders"
        if report.warnings:
            summary += f"; {len(report.warnings)} warning(s)"
            for line in report.warnings[:10]:
                self.report({"WARNING"}, line)
        self.report({"INFO"}, summary)
        return {"FINISHED"}


def menu_import(self, context) -> None:
    self.layout.operator(IMPORT_SCENE_OT_materialx.bl_idname, text="MaterialX (.mtlx)")


classes = (IMPORT_SCENE_OT_materialx,)
menus = ((bpy.types.TOPBAR_MT_file_import, menu_import),)
