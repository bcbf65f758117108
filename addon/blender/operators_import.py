"""The import operator and its menu entry: the only import code that talks to the user.

One run is one undo step (``UNDO``); a file that fails leaves ``bpy.data`` as it was (the importer creates
nothing for a document with errors and rolls back a build that raises). Each run reports ONE line; the full
list of warnings and unsupported nodes goes to a text datablock ``"<file> import log"``, named on every group
and material the import made (``materialx_import_log``) so the shader editor's MaterialX panel can show it.
Imported materials and top-level groups carry a fake user (``keep_imported``), so they survive saving and
reopening the file before any object uses them; a name the file already held is kept, and the import's copy
gets Blender's ``.001`` suffix, said in the run's line (and listed in the log when there is one).

Progress: the window manager's cursor progress and the status bar are updated between files and, once the
importer takes a ``progress`` callback, between its stages. An operator's ``execute`` blocks Blender's event
loop, so Esc cannot interrupt it in the UI; in a terminal (``blender --background``) Ctrl+C raises
KeyboardInterrupt, the importer rolls back the file being built and the run stops with what was finished.
"""

from __future__ import annotations

import inspect
import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatVectorProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..context import DOCUMENT_KEY, ImportOptions, ImportReport, is_top_level
from .preferences import APPROXIMATE_ITEMS, approximate_choice, image_filtering, import_options_from, preferences

if TYPE_CHECKING:  # the builder loads the whole table: not at registration
    from ..imp.builder import BuildResult

LOG_PROP = "materialx_import_log"  # custom property on imported datablocks: name of their import log text
LOG_SUFFIX = " import log"
WARNINGS_HEADER = "warnings:"
_TREE_OWNERS = ("material", "world", "group")
CANCELLED = "cancelled"

ProgressFn = Callable[[float, str], None]


# -- progress ---------------------------------------------------------------------------------------------------
class Progress:
    """Cursor progress and status-bar text for one run; both are harmless without a window (background)."""

    def __init__(self, context, files: int):
        self.wm = context.window_manager
        self.workspace = context.workspace
        self.files = max(files, 1)
        self.last: tuple[float, str] = (0.0, "")

    def __enter__(self) -> Progress:
        self.wm.progress_begin(0.0, 1.0)
        return self

    def __exit__(self, *exc: object) -> bool:
        self.wm.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)
        return False

    def for_file(self, index: int, name: str) -> ProgressFn:
        def update(fraction: float, message: str) -> None:
            value = (index + min(max(float(fraction), 0.0), 1.0)) / self.files
            self.last = (value, message)
            self.wm.progress_update(value)
            if self.workspace is not None:
                self.workspace.status_text_set(f"MaterialX import {index + 1}/{self.files}: {name}: {message}")

        return update


def run_importer(path: str, options: ImportOptions, progress: ProgressFn
                 ) -> tuple[ImportReport, BuildResult | None]:
    """``import_materialx``, passing `progress` on when the importer accepts it (see the module docstring)."""
    from ..imp.pipeline import import_materialx

    if "progress" in inspect.signature(import_materialx).parameters:
        return import_materialx(path, options, progress=progress)
    progress(0.0, "reading, validating and building")
    outcome = import_materialx(path, options)
    progress(1.0, "done")
    return outcome


# -- the import log ---------------------------------------------------------------------------------------------
def log_name(path: str) -> str:
    return f"{Path(path).name}{LOG_SUFFIX}"


def log_text(report: ImportReport) -> str:
    lines = [f"MaterialX import of {report.file}",
             f"{len(report.materials)} material(s), {len(report.node_groups)} node group(s), {report.nodes} nodes, "
             f"nesting depth {report.max_depth}", ""]
    renamed = report.renamed
    if renamed:  # before the warnings: the panel reads everything after the warnings header as warnings
        lines.append(f"names the file already held, imported under Blender's new name ({len(renamed)}):")
        lines += [f"  {old} -> {new}" for old, new in renamed.items()]
        lines.append("")
    if report.unsupported:
        lines.append(f"unsupported nodes, kept as labelled placeholder groups ({len(report.unsupported)}):")
        lines += ["  - " + ", ".join(f"{k}={v}" for k, v in item.items()) for item in report.unsupported]
        lines.append("")
    lines.append(f"{WARNINGS_HEADER} {len(report.warnings)}")
    lines += [f"  - {w}" for w in report.warnings]
    return "\n".join(lines) + "\n"


def log_warnings(text) -> list[str]:
    """The warning lines of an import log text datablock (what the panel lists)."""
    lines = text.as_string().splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(WARNINGS_HEADER)), len(lines))
    return [line[4:] for line in lines[start + 1:] if line.startswith("  - ")]


def write_log(report: ImportReport) -> str:
    """Write (or refresh) the file's log when there is something to say; returns its name or ''."""
    name = log_name(report.file)
    text = bpy.data.texts.get(name)
    if text is None and not (report.warnings or report.unsupported):
        return ""  # renames alone are said in the run's one line
    if text is None:
        text = bpy.data.texts.new(name)
    text.from_string(log_text(report))
    for block in imported_datablocks(report):
        block[LOG_PROP] = name
    return name


def imported_datablocks(report: ImportReport) -> list:
    found = [bpy.data.materials.get(n) for n in report.materials]
    found += [bpy.data.node_groups.get(n) for n in report.node_groups]
    return [b for b in found if b is not None]


# -- where an import lands: objects and shader trees ------------------------------------------------------------
def assign_material(obj, material) -> str:
    """Put `material` in the object's active slot (adding a slot when it has none); '' or why not."""
    if obj is None:
        return "no such object"
    if not hasattr(obj.data, "materials"):
        return f"{obj.name} ({obj.type.lower()}) cannot hold materials"
    obj.active_material = material
    return ""


def tree_reference(space) -> str:
    """'material:NAME', 'world:NAME' or 'group:NAME' for the shader tree a node editor is editing, or ''."""
    tree = getattr(space, "edit_tree", None)
    if tree is None or tree.bl_idname != "ShaderNodeTree":
        return ""
    if not tree.is_embedded_data:
        return f"group:{tree.name}"
    owner = getattr(space, "id", None)
    if isinstance(owner, bpy.types.Material):
        return f"material:{owner.name}"
    if isinstance(owner, bpy.types.World):
        return f"world:{owner.name}"
    return ""


def resolve_tree(reference: str):
    kind, _, name = reference.partition(":")
    if kind not in _TREE_OWNERS:
        return None
    block = {"material": bpy.data.materials, "world": bpy.data.worlds, "group": bpy.data.node_groups}[kind].get(name)
    if block is None:
        return None
    return block if kind == "group" else block.node_tree


def placeable_groups(result) -> list:
    """The groups a drop places: the document group when there is one (it holds the rest), else every
    top-level graph; never the shared definition groups (``mx/...``)."""
    groups = getattr(result, "groups", {}) or {}
    if DOCUMENT_KEY in groups:
        return [groups[DOCUMENT_KEY]]
    return [g for key, g in groups.items() if is_top_level(key)]


def place_groups(tree, groups: Sequence, location: Sequence[float]) -> list:
    for node in tree.nodes:
        node.select = False
    placed = []
    for i, group in enumerate(groups):
        node = tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        node.location = (location[0], location[1] - 250.0 * i)
        placed.append(node)
    if placed:
        tree.nodes.active = placed[-1]
    return placed


def object_under_cursor(context, event):
    """The object a drop in the 3D viewport lands on, by a scene ray cast through the cursor."""
    from bpy_extras import view3d_utils

    region, rv3d = context.region, context.region_data
    if region is None or rv3d is None or region.type != "WINDOW":
        return None
    coord = (event.mouse_region_x, event.mouse_region_y)
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, coord)
    direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, coord)
    hit, _loc, _normal, _index, obj, _matrix = context.scene.ray_cast(context.evaluated_depsgraph_get(), origin,
                                                                      direction)
    return getattr(obj, "original", obj) if hit else None


# -- one run ----------------------------------------------------------------------------------------------------
@dataclass
class FileOutcome:
    path: str
    report: ImportReport | None = None
    result: BuildResult | None = None
    failure: str = ""  # an unexpected exception, already rolled back by the importer
    log: str = ""

    @property
    def imported(self) -> bool:
        return self.result is not None


@dataclass
class RunSummary:
    outcomes: list[FileOutcome] = field(default_factory=list)
    cancelled: bool = False
    notes: list[str] = field(default_factory=list)  # what happened to the drop target
    pack_images: bool = False  # a zip was extracted into a temporary folder: its textures go into the .blend

    def line(self) -> tuple[str, str]:
        """(report level, the one line) for the whole run."""
        ok = [o for o in self.outcomes if o.imported]
        bad = [o for o in self.outcomes if not o.imported]
        reports = [o.report for o in ok]
        warnings = sum(len(r.warnings) for r in reports)
        unsupported = sum(len(r.unsupported) for r in reports)
        what = Path(ok[0].path).name if len(self.outcomes) == 1 and ok else f"{len(ok)} of {len(self.outcomes)} files"
        parts = []
        if ok:
            parts.append(f"Imported {what}: {sum(len(r.materials) for r in reports)} material(s), "
                         f"{sum(len(r.node_groups) for r in reports)} node group(s), {sum(r.nodes for r in reports)} "
                         f"nodes, depth {max(r.max_depth for r in reports)}")
        lights = sum(len(r.lights) for r in reports)
        if lights:
            parts.append(f"{lights} light(s) as objects")
        if unsupported:
            parts.append(f"{unsupported} unsupported node(s) kept as placeholders")
        renamed = [item for o in ok for item in o.report.renamed.items()]
        if renamed:
            shown = ", ".join(f"'{old}' as '{new}'" for old, new in renamed[:3])
            more = f" and {len(renamed) - 3} more" if len(renamed) > 3 else ""
            parts.append(f"names already in the file, imported under new ones: {shown}{more}")
        if warnings:
            parts.append(f"{warnings} warning(s)")
        logs = [o.log for o in ok if o.log]
        if logs:
            parts.append("see text " + ", ".join(f"'{n}'" for n in logs))
        for o in bad:
            parts.append(f"{Path(o.path).name} not imported: {_failure_text(o)}")
        if self.cancelled:
            parts.append("cancelled before the remaining files")
        parts += self.notes
        level = "ERROR" if not ok else ("WARNING" if warnings or unsupported or bad or self.notes else "INFO")
        return level, "; ".join(parts) or "Nothing to import"


def _failure_text(outcome: FileOutcome) -> str:
    if outcome.failure == CANCELLED:
        return "cancelled, nothing kept from it"
    if outcome.failure:
        return f"unexpected error ({outcome.failure}), see the system console"
    errors = outcome.report.errors if outcome.report else []
    if not errors:
        return "nothing was imported"
    more = f" (+{len(errors) - 1} more, listed in the system console)" if len(errors) > 1 else ""
    return f"{errors[0]}{more}"


class IMPORT_SCENE_OT_materialx(bpy.types.Operator, ImportHelper):  # noqa: N801 (Blender's naming rule)
    """Import MaterialX documents; nested nodegraphs become nested node groups"""

    bl_idname = "import_scene.materialx"
    bl_label = "Import MaterialX"
    bl_options = {"REGISTER", "UNDO", "PRESET"}  # noqa: RUF012 (Blender reads a set here)

    filename_ext = ".mtlx"
    filter_glob: StringProperty(default="*.mtlx;*.zip", options={"HIDDEN"})  # type: ignore[valid-type]
    files: CollectionProperty(  # type: ignore[valid-type]
        type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})  # type: ignore[valid-type]
    strict: BoolProperty(  # type: ignore[valid-type]
        name="Strict", default=False,
        description="Refuse not-quite-XML that MaterialX's own reader accepts and values that don't parse, "
                    "instead of reading them with a warning (a bad value leaves its input at the default)")
    exact_image_filtering: BoolProperty(  # type: ignore[valid-type]
        name="Exact Image Filtering", default=False, options={"SKIP_SAVE"},
        description="Filter Linear images in nodes (four Closest lookups, the colour decode after the blend), "
                    "the same in Cycles, Eevee and MaterialX, instead of one editable Image Texture node "
                    "(starts from the add-on preference)")
    approximate: EnumProperty(  # type: ignore[valid-type]
        name="Inexact Nodes", default="native", items=APPROXIMATE_ITEMS, options={"SKIP_SAVE"},
        description="What a node Blender has no exact node for becomes (starts from the add-on preference); "
                    "with Exact (OSL), enable Open Shading Language in Cycles' render properties to see it")
    assign_to_object: StringProperty(  # type: ignore[valid-type]
        name="Assign to Object", default="", options={"SKIP_SAVE"},
        description="Object that gets the first imported material in its active slot "
                    "(dropping a file on an object sets it)")
    target_tree: StringProperty(  # type: ignore[valid-type]
        default="", options={"HIDDEN", "SKIP_SAVE"},
        description="Shader tree that gets a group node per imported graph: 'material:NAME', 'world:NAME' or "
                    "'group:NAME' (dropping a file on a shader editor sets it)")
    drop_location: FloatVectorProperty(size=2, options={"HIDDEN", "SKIP_SAVE"})  # type: ignore[valid-type]

    def draw(self, context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "strict")
        layout.prop(self, "exact_image_filtering")
        layout.prop(self, "approximate")
        layout.prop_search(self, "assign_to_object", bpy.data, "objects")

    def invoke(self, context, event):
        props = self.properties
        if not props.is_property_set("exact_image_filtering"):  # the dialog's checkbox shows the preference
            self.exact_image_filtering = image_filtering(self, preferences(context)) == "exact"
        if not props.is_property_set("approximate"):
            self.approximate = approximate_choice(self, preferences(context))
        if props.is_property_set("filepath") or props.is_property_set("directory"):
            # Drag and drop (the FileHandler) or a script passing a file: aim at what is under the cursor.
            self.aim_drop(context, event)
            return self.invoke_popup(context)
        return ImportHelper.invoke(self, context, event)

    def aim_drop(self, context, event) -> None:
        area = context.area
        if area is None:
            return
        if area.type == "VIEW_3D" and not self.assign_to_object:
            obj = object_under_cursor(context, event) or context.active_object
            if obj is not None and hasattr(obj.data, "materials"):
                self.assign_to_object = obj.name
        elif area.type == "NODE_EDITOR" and not self.target_tree:
            self.target_tree = tree_reference(context.space_data)
            self.drop_location = tuple(context.space_data.cursor_location)

    def paths(self) -> list[str]:
        names = [f.name for f in self.files if f.name.lower().endswith((".mtlx", ".zip"))]
        if names:
            folder = self.directory or os.path.dirname(self.filepath)
            return [os.path.join(folder, n) for n in names]
        return [self.filepath] if self.filepath else []

    def execute(self, context):
        summary = RunSummary()
        try:
            self.run(context, summary)
        except Exception as exc:  # a bug here must never take Blender down
            traceback.print_exc()
            summary.notes.append(f"unexpected error ({type(exc).__name__}: {exc}), see the system console")
        level, line = summary.line()
        self.report({level}, line)
        # FINISHED pushes the undo step, so whatever was imported can be undone even after a late error.
        return {"FINISHED"} if any(o.imported for o in summary.outcomes) else {"CANCELLED"}

    def run(self, context, summary: RunSummary) -> None:
        from ..imp.pipeline import keep_imported

        paths = expand_packages(self.paths(), summary)
        options = import_options_from(self, context)
        with Progress(context, len(paths)) as progress:
            for index, path in enumerate(paths):
                outcome = FileOutcome(path)
                summary.outcomes.append(outcome)
                try:
                    outcome.report, outcome.result = run_importer(path, options,
                                                                  progress.for_file(index, Path(path).name))
                except KeyboardInterrupt:  # Ctrl+C in a terminal; the importer rolled the file back
                    outcome.failure = CANCELLED
                    summary.cancelled = index + 1 < len(paths)
                    break
                except Exception as exc:  # the importer rolled back what it built
                    traceback.print_exc()
                    outcome.failure = f"{type(exc).__name__}: {exc}"
                    continue
                if not outcome.imported:
                    for line in outcome.report.errors if outcome.report else ():
                        print(f"MaterialX: {line}")
                    continue
                keep_imported(outcome.result)
                try:
                    outcome.log = write_log(outcome.report)
                except Exception as exc:
                    traceback.print_exc()
                    summary.notes.append(f"import log not written ({type(exc).__name__}: {exc})")
        if summary.pack_images and any(o.imported for o in summary.outcomes):
            bpy.ops.file.pack_all()
        try:
            self.land(summary)
        except Exception as exc:
            traceback.print_exc()
            summary.notes.append(f"could not assign or place the import ({type(exc).__name__}: {exc})")

    def land(self, summary: RunSummary) -> None:
        """Give the first imported material to the target object and place the graphs in the target tree."""
        ok = [o for o in summary.outcomes if o.imported]
        if not ok:
            return
        if self.assign_to_object:
            materials = [m for o in ok for m in (bpy.data.materials.get(n) for n in o.report.materials) if m]
            obj = bpy.data.objects.get(self.assign_to_object)
            if not materials:
                summary.notes.append(f"no material to assign to {self.assign_to_object}")
            elif why := assign_material(obj, materials[0]):
                summary.notes.append(f"material not assigned to {self.assign_to_object}: {why}")
        if self.target_tree:
            tree = resolve_tree(self.target_tree)
            groups = [g for o in ok for g in placeable_groups(o.result)]
            if tree is None:
                summary.notes.append(f"no shader tree {self.target_tree} to place the graphs in")
            elif groups:
                place_groups(tree, groups, self.drop_location)


def expand_packages(paths: list[str], summary: RunSummary) -> list[str]:
    """Each .zip package replaced by its .mtlx documents, extracted (safely) into ``<blend>_files/<zip name>/``
    beside the saved .blend; an unsaved file extracts into Blender's temporary folder and packs the textures
    into the .blend on import, so nothing points into a folder that goes away."""
    from ..tools.packages import PackageError, extract_documents

    out: list[str] = []
    for path in paths:
        if not path.lower().endswith(".zip"):
            out.append(path)
            continue
        blend = bpy.data.filepath
        root = Path(blend).with_name(f"{Path(blend).stem}_files") if blend else Path(bpy.app.tempdir) / "materialx"
        try:
            documents = extract_documents(path, root / Path(path).stem)
        except PackageError as exc:
            summary.notes.append(str(exc))
            continue
        out += [str(d) for d in documents]
        if not blend:
            summary.pack_images = True
            summary.notes.append(f"{Path(path).name}: the file is not saved yet, so its textures are packed")
    return out


def menu_import(self, context) -> None:
    self.layout.operator(IMPORT_SCENE_OT_materialx.bl_idname, text="MaterialX (.mtlx, .zip)")


classes = (IMPORT_SCENE_OT_materialx,)
menus = ((bpy.types.TOPBAR_MT_file_import, menu_import),)
