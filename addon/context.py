"""One context object per import and per export: options, folders, issues and progress for every step.

The operator or the command line builds typed options (never a loose dict); the pipeline makes the context
from them and hands it to the plan, the builder and every build hook, like glTF-Blender-IO's ``gltf`` object.
Nothing reads options from module-level state or walks stack frames to find the document being imported.

This module imports neither bpy nor the core, so the operators can use it while they register.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

DOCUMENT_KEY = "__document__"  # plan key of the group holding a document's loose top-level nodes and outputs
SOURCE_KEY = "mtlx_source"  # custom property on imported datablocks: the text datablock holding the source
VIA_OUTPUTS = "mtlx_via_outputs"  # on an imported node: {input: [document-level output, node, output]} it read
DEFINITION_PREFIX = "mx/"  # plan keys (and group names) of shared recipe, definition and placeholder groups

Progress = Callable[[float, str], None]


def _no_progress(fraction: float, message: str) -> None:
    """The progress callback when nobody listens."""


def is_top_level(key: str) -> bool:
    """Whether a plan key names a top-level group: a top-level nodegraph (its name path has no '/') or the
    document group. Recipe and definition groups (``mx/...``) and nested graphs (``parent/child``) are not."""
    return key == DOCUMENT_KEY or "/" not in key


def is_shared_group(name: str) -> bool:
    """Whether a node group is one of the importer's shared recipe, definition or placeholder groups."""
    return name.startswith(DEFINITION_PREFIX)


@dataclass(frozen=True)
class ImportOptions:
    search_paths: tuple[str, ...] = ()  # extra MaterialX library folders (definitions, includes)
    texture_paths: tuple[str, ...] = ()  # extra folders to look for textures in
    strict: bool = False  # refuse not-quite-XML instead of reading it with a warning
    # Linear image lookups: "blender", one Image Texture node filtered by the renderer (Eevee's filter differs
    # from Cycles'), or "exact", bilinear filtering and colour decode in nodes, alike in Cycles, Eevee and
    # MaterialX (imp/filtering.py, table/image_exact.py).
    image_filtering: str = "blender"
    # What a node without an exact native recipe becomes: "native", Blender's closest nodes (labelled approximate,
    # rendered by every engine), or "osl", a Script node running MaterialX's own OSL for it, exact but rendered only
    # by Cycles on the CPU or OptiX with Open Shading Language on (imp/osl_plan.py).
    approximate: str = "native"
    # MaterialX lights (point, directional, spot) become light objects in a collection named after the document
    # (imp/lights.py); off for callers that import materials only (the USD hook's scratch copies).
    lights: bool = True


@dataclass
class ImportReport:
    """What an import did; its fields are the headless report's contract."""

    file: str
    materials: list[str] = field(default_factory=list)
    node_groups: list[str] = field(default_factory=list)
    nodes: int = 0
    max_depth: int = 0
    unsupported: list[dict[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    source: str = ""  # the text datablock recording the source document (export starts from it)
    info: list[str] = field(default_factory=list)  # what the import changed on purpose (the version upgrade)
    # Names Blender changed because the file already held a material or group of that name: planned -> actual.
    renamed: dict[str, str] = field(default_factory=dict)
    # Per category whose library nodedef comes from a file of another version than the document's (as read):
    # {category, version, release, file} (mtlx_core.library_versions); ``info`` says the same in lines.
    library_versions: list[dict[str, str]] = field(default_factory=list)
    # Nodes imported as OSL Script nodes (the approximate="osl" option): {name_path, nodedef, text}.
    osl_nodes: list[dict[str, str]] = field(default_factory=list)
    # MaterialX lights imported as light objects: {name (its name path), type (its category), blender_object}.
    lights: list[dict[str, str]] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "file": self.file, "source": self.source, "materials": self.materials, "node_groups": self.node_groups,
            "nodes": self.nodes, "max_depth": self.max_depth, "unsupported": self.unsupported,
            "warnings": self.warnings,
            "errors": self.errors,
            "info": self.info,
            "renamed": self.renamed,
            "library_versions": self.library_versions,
            "osl_nodes": self.osl_nodes,
            "lights": self.lights,
        }


@dataclass
class ImportContext:
    """Everything one import's steps share. ``warnings`` collects what the build says (text, each naming the
    element); the core's structured issues stay in the plan until the pipeline reports them."""

    path: str
    options: ImportOptions = field(default_factory=ImportOptions)
    progress: Progress = _no_progress
    warnings: list[str] = field(default_factory=list)
    # Per-import caches that need bpy (filled lazily by the build hooks), e.g. Blender's colour space names.
    cache: dict[str, Any] = field(default_factory=dict)
    # The document being built (mtlx_core Document, set by the pipeline once read and released when the import
    # ends): read-only, for a hook that needs what one plan node doesn't carry (the instance a per-instance
    # definition group stands for).
    document: Any = None

    @property
    def document_folder(self) -> str:
        return os.path.dirname(os.path.abspath(self.path)) if self.path else os.getcwd()

    @property
    def library_folders(self) -> tuple[str, ...]:
        return self.options.search_paths

    @property
    def texture_folders(self) -> tuple[str, ...]:
        """Where a relative texture name is looked for after its document's own folder, in order."""
        return self.options.texture_paths

    def warn(self, message: str) -> None:
        self.warnings.append(message)


@dataclass(frozen=True)
class ExportOptions:
    surface: str = "open_pbr"  # Principled BSDF exports as open_pbr_surface, or standard_surface
    flatten: bool = False  # pass the result through the core flattener, for tools that can't read nesting
    search_paths: tuple[str, ...] = ()
    texture_paths: str = "relative"  # "relative" to the exported file, or "absolute"
    backup: bool = False
    # Bake what MaterialX can't express (exp/bake.py) to images beside the document, instead of losing it.
    bake: bool = False
    bake_size: int = 1024  # width and height of each baked image, in texels
    bake_samples: int = 0  # Cycles samples per texel; 0: one (exact for deterministic nodes), 64 with AO or Bevel


@dataclass
class ExportReport:
    file: str
    nodegraphs: list[str] = field(default_factory=list)
    materials: list[str] = field(default_factory=list)
    unsupported: list[dict[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    info: list[str] = field(default_factory=list)  # what export changed on purpose (file names rebased)
    # One per baked output (the bake option): material, node (its use's path), output, file, object, uv_map.
    baked: list[dict[str, str]] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"file": self.file, "nodegraphs": self.nodegraphs, "materials": self.materials,
                "unsupported": self.unsupported, "warnings": self.warnings, "errors": self.errors,
                "info": self.info, "baked": self.baked}


@dataclass
class ExportContext:
    """Everything one export's passes share (the export pipeline and publish alike): the options, the library
    the table is read against, the report, and the reverse table's per-export cache."""

    path: str
    options: ExportOptions = field(default_factory=ExportOptions)
    library: Any = None  # mtlx_core.library.Library, loaded by the pipeline (typed loosely: no core import here)
    report: ExportReport | None = None
    cache: dict[Any, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.report is None:
            self.report = ExportReport(file=str(self.path))

    def warn(self, message: str) -> None:
        self.report.warnings.append(message)
