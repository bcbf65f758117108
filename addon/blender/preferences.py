"""Add-on preferences (search paths, export defaults) and the typed options built from them and an operator.

Preferences belong to the extension's root package (``bl_ext.<repository>.<id>`` in Blender, ``mtlx_bridge`` in
the tests), so ``bl_idname`` is derived from this module's package rather than written out.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, TypeVar

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, IntProperty, StringProperty

from ..context import ImportOptions

T = TypeVar("T")

ROOT_PACKAGE = __package__.rpartition(".")[0]  # this module lives in <root>.addon
# ExportOptions.surface values, spelled as the export operator spells them.
SURFACE_MODELS = ("open_pbr", "standard")
_PATH_KINDS = (("LIBRARY", "Library", "MaterialX library folders"), ("TEXTURE", "Texture", "Texture folders"))
# The import option ``approximate`` (imp/osl_plan.py), for the preference and the import dialog alike.
APPROXIMATE_ITEMS = (
    ("native", "Native Approximation", "Blender's closest nodes, labelled approximate with their measured error; "
                                       "they render in Eevee and every Cycles device"),
    ("osl", "Exact (OSL)", "A Script node running MaterialX's own OSL, embedded in the file: exact, but rendered "
                           "only by Cycles on the CPU or OptiX with Open Shading Language on (never by Eevee)"))


class MATERIALX_PG_path(bpy.types.PropertyGroup):  # noqa: N801 (Blender's naming rule)
    path: StringProperty(name="Folder", subtype="DIR_PATH")  # type: ignore[valid-type]


def _collection(prefs: MaterialXPreferences, kind: str):
    return prefs.library_paths if kind == "LIBRARY" else prefs.texture_paths


class MATERIALX_OT_path_add(bpy.types.Operator):  # noqa: N801
    """Add a search folder"""

    bl_idname = "materialx.path_add"
    bl_label = "Add Folder"
    bl_options = {"INTERNAL"}  # noqa: RUF012 (Blender reads a set here)

    kind: EnumProperty(items=_PATH_KINDS)  # type: ignore[valid-type]

    def execute(self, context):
        prefs = preferences(context)
        if prefs is None:
            return {"CANCELLED"}
        _collection(prefs, self.kind).add()
        context.preferences.is_dirty = True
        return {"FINISHED"}


class MATERIALX_OT_path_remove(bpy.types.Operator):  # noqa: N801
    """Remove this search folder"""

    bl_idname = "materialx.path_remove"
    bl_label = "Remove Folder"
    bl_options = {"INTERNAL"}  # noqa: RUF012

    kind: EnumProperty(items=_PATH_KINDS)  # type: ignore[valid-type]
    index: IntProperty(min=0)  # type: ignore[valid-type]

    def execute(self, context):
        prefs = preferences(context)
        items = None if prefs is None else _collection(prefs, self.kind)
        if items is None or self.index >= len(items):
            return {"CANCELLED"}
        items.remove(self.index)
        context.preferences.is_dirty = True
        return {"FINISHED"}


class MaterialXPreferences(bpy.types.AddonPreferences):
    bl_idname = ROOT_PACKAGE

    library_paths: CollectionProperty(  # type: ignore[valid-type]
        type=MATERIALX_PG_path, name="Library Folders",
        description="Extra folders searched for MaterialX definitions and includes (before the standard libraries)")
    texture_paths: CollectionProperty(  # type: ignore[valid-type]
        type=MATERIALX_PG_path, name="Texture Folders",
        description="Extra folders searched for textures a document names but that are not beside it")
    image_filtering: EnumProperty(  # type: ignore[valid-type]
        name="Image Filtering", default="blender",
        description="How imported Linear image lookups filter (the import dialog's Exact Image Filtering starts "
                    "from this)",
        items=(("blender", "Blender", "One Image Texture node, filtered by the renderer; Eevee's Linear filter "
                                      "differs from Cycles' and MaterialX's"),
               ("exact", "Exact", "Bilinear filtering and the colour decode in nodes (four Closest lookups): the "
                                  "same in Cycles, Eevee and MaterialX")))
    approximate: EnumProperty(  # type: ignore[valid-type]
        name="Inexact Nodes", default="native",
        description="What a MaterialX node Blender has no exact node for becomes (cell and Worley noise, the "
                    "vector noises' 2nd and 3rd channels, ...); the import dialog starts from this",
        items=APPROXIMATE_ITEMS)
    export_surface: EnumProperty(  # type: ignore[valid-type]
        name="Surface Model", default="open_pbr",
        description="MaterialX surface shader a Principled BSDF is exported as",
        items=(("open_pbr", "OpenPBR Surface", "open_pbr_surface (MaterialX 1.39's default)"),
               ("standard", "Standard Surface", "standard_surface, for tools that predate OpenPBR")))
    export_flatten: BoolProperty(  # type: ignore[valid-type]
        name="Flatten on Export", default=False,
        description="Export one flat nodegraph per material, for tools that cannot read nested nodegraphs")

    def draw(self, context) -> None:
        layout = self.layout
        for kind, label, items in (("LIBRARY", "MaterialX Library Folders", self.library_paths),
                                   ("TEXTURE", "Texture Folders", self.texture_paths)):
            box = layout.box()
            header = box.row()
            header.label(text=label)
            header.operator(MATERIALX_OT_path_add.bl_idname, text="", icon="ADD").kind = kind
            for index, item in enumerate(items):
                row = box.row(align=True)
                row.prop(item, "path", text="")
                op = row.operator(MATERIALX_OT_path_remove.bl_idname, text="", icon="X")
                op.kind, op.index = kind, index
        col = layout.column(heading="Import Defaults")
        col.prop(self, "image_filtering")
        col.prop(self, "approximate")
        col = layout.column(heading="Export Defaults")
        col.prop(self, "export_surface")
        col.prop(self, "export_flatten")


def preferences(context) -> MaterialXPreferences | None:
    """This extension's preferences, or None when it is not enabled as an add-on (e.g. classes registered
    directly by a script)."""
    addon = context.preferences.addons.get(ROOT_PACKAGE)
    return addon.preferences if addon is not None else None


def _folders(items) -> tuple[str, ...]:
    """Absolute folders (``//`` is relative to the .blend), blanks dropped, first occurrence kept."""
    paths = (os.path.normpath(bpy.path.abspath(item.path)) for item in items if item.path.strip())
    return tuple(dict.fromkeys(paths))


def import_options_from(operator: bpy.types.Operator, context: bpy.types.Context) -> ImportOptions:
    """The import options of one operator run: the operator's own settings plus the preferences' folders."""
    prefs = preferences(context)
    return ImportOptions(
        search_paths=_folders(prefs.library_paths) if prefs else (),
        texture_paths=_folders(prefs.texture_paths) if prefs else (),
        strict=bool(getattr(operator, "strict", False)),
        image_filtering=image_filtering(operator, prefs),
        approximate=approximate_choice(operator, prefs),
    )


def image_filtering(operator: bpy.types.Operator, prefs: MaterialXPreferences | None) -> str:
    """The operator's Exact Image Filtering where it was set (the dialog, a script), else the preference."""
    props = getattr(operator, "properties", None)
    if props is not None and props.is_property_set("exact_image_filtering"):
        return "exact" if operator.exact_image_filtering else "blender"
    return prefs.image_filtering if prefs is not None else "blender"


def approximate_choice(operator: bpy.types.Operator, prefs: MaterialXPreferences | None) -> str:
    """The operator's Inexact Nodes where it was set (the dialog, a script), else the preference."""
    props = getattr(operator, "properties", None)
    if props is not None and props.is_property_set("approximate"):
        return operator.approximate
    return prefs.approximate if prefs is not None else "native"


@dataclass(frozen=True)
class ExportDefaults:
    """What the preferences say about export; an export operator overrides them with what it sets."""

    surface: str = SURFACE_MODELS[0]
    flatten: bool = False
    search_paths: tuple[str, ...] = ()


def export_defaults(context) -> ExportDefaults:
    prefs = preferences(context)
    if prefs is None:
        return ExportDefaults()
    return ExportDefaults(surface=prefs.export_surface, flatten=prefs.export_flatten,
                          search_paths=_folders(prefs.library_paths))


def export_options_from(operator: bpy.types.Operator, context: bpy.types.Context, options_type: type[T]) -> T:
    """Build the exporter's options dataclass (`options_type`, e.g. ``exporter.ExportOptions``): the preference
    defaults, and for every other field, or one the user set on the operator, the operator's property."""
    defaults = dataclasses.asdict(export_defaults(context))
    props = getattr(operator, "properties", None)
    rna = props.bl_rna.properties if props is not None else {}
    values: dict[str, Any] = {}
    for f in dataclasses.fields(options_type):
        from_operator = f.name in rna and (f.name not in defaults or props.is_property_set(f.name))
        if from_operator:
            values[f.name] = getattr(operator, f.name)
        elif f.name in defaults:
            values[f.name] = defaults[f.name]
    return options_type(**values)


classes = (MATERIALX_PG_path, MATERIALX_OT_path_add, MATERIALX_OT_path_remove, MaterialXPreferences)
