"""One document of a material library: import it, mark what it made as assets, render previews, write a part.

``convert_document`` runs inside a library worker (or the library command itself with ``--jobs 1``): it clears
what the previous document left, imports through the ordinary pipeline (``import_materialx``), marks every
material and every top-level node group as an asset with its catalog, tags, description, source and licence,
optionally renders a preview of each, and writes them (with the document's source text record) to a part .blend
the merge appends from. Each document is alone in bpy.data while it is converted, so its names are the ones the
file gives, and the merge names things in the same order whatever the number of workers or shards.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import bpy

from ...mtlx_core.errors import MtlxError
from ...mtlx_core.library import load_library
from ...mtlx_core.model import Node
from ...mtlx_core.read import read_file
from ...mtlx_core.upgrade import upgrade_document
from ..context import DOCUMENT_KEY, ImportOptions, is_shared_group, is_top_level
from .packages import catalog_id

KEY_PROP = "mtlx_library_key"  # asset metadata: the document key the asset came from (merge and reruns use it)
SOURCE_PROP = "mtlx_source_path"  # asset metadata: where the document was read (a zip member as ZIP:MEMBER)


@dataclass
class DocumentFacts:
    """What a document says about itself, for tags and the report."""

    version: str = ""
    doc: str = ""
    categories: list[str] = field(default_factory=list)
    surfaces: list[str] = field(default_factory=list)  # the surface shader models it uses
    approximate: list[dict[str, str]] = field(default_factory=list)  # nodes Blender shows approximately


def document_facts(path: str, search_paths: tuple[str, ...] = ()) -> DocumentFacts:
    """Read the document (as the import did) for its version, `doc`, categories, surface models and the nodes
    whose Blender mapping is approximate (the import's plan says these as info, which its report leaves out)."""
    from ..table.recipe import recipe_for

    doc = read_file(path, search_paths=search_paths)
    facts = DocumentFacts(version=doc.version, doc=doc.get("doc") or "")
    library = _library(search_paths)
    upgrade_document(doc, library)
    categories: set[str] = set()
    surfaces: set[str] = set()
    for el in doc.walk():
        if not isinstance(el, Node):
            continue
        categories.add(el.category)
        if el.type == "surfaceshader":
            surfaces.add(el.category)
        nodedef = library.match(el)
        recipe = recipe_for(nodedef) if nodedef is not None else None
        if recipe is not None and not recipe.exact:
            facts.approximate.append({"category": el.category, "name_path": el.name_path, "note": recipe.note})
    facts.categories, facts.surfaces = sorted(categories), sorted(surfaces)
    return facts


def new_entry(key: str, source: str, error: str = "", **extra: Any) -> dict[str, Any]:
    """A document's report entry (library.LibraryReport describes the fields), empty but for what is given."""
    return {"key": key, "source": source, "materials": [], "groups": [], "warnings": [], "unsupported": [],
            "approximate": [], "seconds": 0.0, "error": error, "catalog": "", "licence": "", "tags": [],
            "previews": {}, "text": "", **extra}


@functools.cache
def _library(search_paths: tuple[str, ...]):
    """The definitions, loaded once per worker (load_library checks every definition file on each call)."""
    return load_library(search_paths)


COLLECTIONS = ("materials", "node_groups", "images", "texts")  # what an import makes
PARK = "\u00b7"  # marks a parked name: a document's datablocks carry "·N·name" until the merge names them


class Session:
    """The datablocks of the documents converted in one process, waiting to be written as a part .blend.

    Each document is built as if alone: once converted, every datablock it made is *parked* under a name no
    other document can make ("·N·name"), so the next document's import meets none of its names. The entry
    records each one as [collection, name in the document's own import, parked name, role] (role "asset",
    "text" or ""); the merge gives the names back in key order. A part is written, and bpy.data emptied, every
    `batch` documents and at the end: an import slows down as bpy.data fills (measured on 5.0: the 20th of 20
    documents kept in one session imports in about 1.7x the time of the first), and a part costs the merge one
    file read (about 35 ms)."""

    def __init__(self, parts_dir: str | Path, prefix: str, batch: int = 8):
        self.parts_dir, self.prefix, self.batch = Path(parts_dir), prefix, batch
        self.parts = 0
        self.serial = 0
        self.waiting: list[Any] = []  # datablocks to write
        self.documents = 0
        self.shared: dict[tuple, Any] = {}  # signature -> the session's copy of a shared definition group

    @property
    def part(self) -> str:
        return str(self.parts_dir / f"{self.prefix}-{self.parts}.blend")

    def snapshot(self) -> dict[str, set[int]]:
        return {c: {b.as_pointer() for b in getattr(bpy.data, c)} for c in COLLECTIONS}

    def made_since(self, before: dict[str, set[int]]) -> list[tuple[str, Any]]:
        return [(c, b) for c in COLLECTIONS for b in getattr(bpy.data, c) if b.as_pointer() not in before[c]]

    def park(self, entry: dict[str, Any], made: list[tuple[str, Any]], roles: dict[int, str]) -> None:
        """Rename what one document made out of the way and queue it for the part (see the class)."""
        self.serial += 1
        pointers = [b.as_pointer() for _, b in made]  # before dedupe_shared removes any
        removed = dedupe_shared([b for c, b in made if c == "node_groups"], self.shared)
        made = [(c, b) for (c, b), p in zip(made, pointers, strict=True) if p not in removed]
        blocks = []
        for collection, block in made:
            original = block.name
            block.name = f"{PARK}{self.serial}{PARK}{original}"
            blocks.append([collection, original, block.name, roles.get(block.as_pointer(), "")])
            if roles.get(block.as_pointer()):
                self.waiting.append(block)
        entry["blocks"], entry["part"], entry["worker"] = blocks, self.part, self.prefix
        self.documents += 1
        if self.documents >= self.batch:
            self.flush()

    def flush(self) -> None:
        """Write the waiting datablocks (and what they use) to the part file, then clear bpy.data for the next."""
        if self.waiting:
            self.parts_dir.mkdir(parents=True, exist_ok=True)
            bpy.data.libraries.write(self.part, set(self.waiting), path_remap="ABSOLUTE", fake_user=True)
            self.parts += 1
        self.waiting, self.documents, self.shared = [], 0, {}
        bpy.data.batch_remove([b for c in COLLECTIONS for b in getattr(bpy.data, c)])


# -- shared definition groups ----------------------------------------------------------------------------------
def _hashable(value: Any) -> Any:
    if isinstance(value, bpy.types.ID):
        return ("ID", value.as_pointer())  # identity: nested groups are deduplicated first, so equal means same
    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, str) or value is None or isinstance(value, (int, bool)):
        return value
    try:
        return tuple(_hashable(v) for v in value)
    except TypeError:
        return repr(value)


@functools.cache
def _base_node_properties() -> frozenset[str]:
    """What every node has (position, size, colour, selection): no part of what a node computes."""
    return frozenset(p.identifier for p in bpy.types.ShaderNode.bl_rna.properties) - {"mute"}


def shared_signature(group: Any) -> tuple:
    """Everything a shared definition group computes with: its interface, its nodes (type, own properties,
    unlinked input values, the groups they use), its links and its custom properties."""
    base = _base_node_properties()
    interface = tuple((i.item_type, i.name, getattr(i, "in_out", ""), getattr(i, "socket_type", ""),
                       _hashable(getattr(i, "default_value", None))) for i in group.interface.items_tree)
    nodes = tuple((n.name, n.bl_idname,
                   tuple((p.identifier, _hashable(getattr(n, p.identifier))) for p in n.bl_rna.properties
                         if p.identifier not in base and not p.is_readonly),
                   tuple((i.identifier, _hashable(getattr(i, "default_value", None))) for i in n.inputs
                         if not i.is_linked)) for n in sorted(group.nodes, key=lambda n: n.name))
    links = tuple(sorted((lk.from_node.name, lk.from_socket.identifier, lk.to_node.name, lk.to_socket.identifier)
                         for lk in group.links))
    props = tuple(sorted((k, repr(v)) for k, v in group.items()))
    return interface, nodes, links, props


def dedupe_shared(groups: list[Any], known: dict[tuple, Any]) -> set[int]:
    """Replace each group of `groups` that is one of the importer's shared definition groups (mx/…) and
    computes exactly what a group in `known` does by that group (its users are remapped, it is removed); the
    others join `known`. Every document of a library builds its own copies; one copy is enough, and a smaller
    file makes every later import and append cheaper (both walk every node tree in the file). Returns the
    pointers of the removed groups."""
    removed: set[int] = set()
    pending = [g for g in groups if is_shared_group(g.name.rsplit(PARK, 1)[-1]) and g.get("mtlx_recipe")]
    changed = True
    while pending and changed:  # groups used by groups come right once what they use is deduplicated
        changed = False
        for group in list(pending):
            if any(n.bl_idname == "ShaderNodeGroup" and n.node_tree is not None
                   and n.node_tree.as_pointer() in {g.as_pointer() for g in pending if g is not group}
                   for n in group.nodes):
                continue  # uses a group not settled yet
            pending.remove(group)
            changed = True
            signature = shared_signature(group)
            kept = known.get(signature)
            if kept is None:
                known[signature] = group
                continue
            removed.add(group.as_pointer())
            group.user_remap(kept)
            bpy.data.node_groups.remove(group)
    return removed


def convert_document(task: dict[str, Any], options: dict[str, Any], session: Session) -> dict[str, Any]:
    """Convert one document (a task from library.py) into the session; returns its report entry. Never raises
    for a bad document: its error is in the entry."""
    from ..imp.pipeline import import_materialx, keep_imported

    start = time.perf_counter()
    entry = new_entry(task["key"], task["source"], catalog=task.get("catalog") or "",
                      licence=task.get("licence") or "")
    before = session.snapshot()
    search_paths = tuple(options.get("search_paths", ()))
    try:
        report, result = import_materialx(task["path"], ImportOptions(search_paths=search_paths))
    except (MtlxError, OSError, RuntimeError, ValueError) as exc:  # the pipeline reports; this is a last resort
        report, result = None, None
        entry["error"] = f"{task['source']}: error: {exc}"
    if report is not None:
        entry["warnings"], entry["unsupported"] = list(report.warnings), list(report.unsupported)
        if report.errors:
            entry["error"] = "\n".join(report.errors)
    if result is None or entry["error"]:
        bpy.data.batch_remove([b for _, b in session.made_since(before)])
        entry["seconds"] = round(time.perf_counter() - start, 4)
        return entry
    keep_imported(result)
    facts = document_facts(task["path"], search_paths)
    entry["approximate"] = facts.approximate
    entry["tags"] = _tags(facts)
    groups = [g for k, g in result.groups.items() if is_top_level(k) and not is_shared_group(k)
              and (k != DOCUMENT_KEY or len(g.nodes) > 2)]  # an empty document group (in/out only) is no asset
    assets = [*result.materials.values(), *groups]
    for block in assets:
        _mark(block, task, facts, entry["tags"])
    if options.get("pack_images"):
        for image in bpy.data.images:
            if image.source in {"FILE", "TILED"} and image.packed_file is None and Path(image.filepath_from_user()
                                                                                          ).is_file():
                image.pack()
    made = session.made_since(before)
    if options.get("previews"):
        entry["previews"] = _previews(assets, task, options, entry["warnings"])
        scratch = {b.as_pointer() for _, b in made}  # the previews' own materials are not the document's
        bpy.data.batch_remove([b for _, b in session.made_since(before) if b.as_pointer() not in scratch])
    entry["materials"] = [m.name for m in result.materials.values()]
    entry["groups"] = [g.name for g in groups]
    text = bpy.data.texts.get(report.source) if report.source else None
    entry["text"] = text.name if text is not None else ""
    roles = {b.as_pointer(): "asset" for b in assets}
    if text is not None:
        roles[text.as_pointer()] = "text"
    session.park(entry, made, roles)
    entry["seconds"] = round(time.perf_counter() - start, 4)
    return entry


def safe_convert(task: dict[str, Any], options: dict[str, Any], session: Session) -> dict[str, Any]:
    """``convert_document``, with any failure of one document turned into its entry's error: one bad document
    never stops the batch (nor the worker converting it)."""
    start = time.perf_counter()
    try:
        return convert_document(task, options, session)
    except Exception as exc:  # whatever broke, the next document still gets converted
        return new_entry(task["key"], task["source"],
                         f"{task['source']}: error: converting it failed ({type(exc).__name__}: {exc})",
                         catalog=task.get("catalog") or "", licence=task.get("licence") or "",
                         seconds=round(time.perf_counter() - start, 4))


def _tags(facts: DocumentFacts) -> list[str]:
    """The MaterialX categories used, the surface model(s) and the version, in a stable order."""
    tags = [*facts.surfaces, *(c for c in facts.categories if c not in facts.surfaces)]
    if facts.version:
        tags.append(f"MaterialX {facts.version}")
    return tags


def _mark(block: Any, task: dict[str, Any], facts: DocumentFacts, tags: list[str]) -> None:
    block.asset_mark()
    data = block.asset_data
    data.description = facts.doc
    for tag in tags:
        data.tags.new(tag, skip_if_exists=True)
    catalog = task.get("catalog")
    if catalog:
        data.catalog_id = catalog_id(catalog)  # the simple name is read-only: Blender takes it from the catalog file
    if task.get("licence"):
        data.license = task["licence"]
    data[KEY_PROP] = task["key"]
    data[SOURCE_PROP] = task["source"]


def _previews(assets: list, task: dict[str, Any], options: dict[str, Any], warnings: list[str]) -> dict[str, str]:
    """Render each asset (a material on the preview ball, a group's first output on the plane) to a PNG in the
    previews folder and load it as the asset's preview; returns asset name -> PNG path."""
    from .preview import render_preview

    folder = Path(task["previews_dir"])
    folder.mkdir(parents=True, exist_ok=True)
    size, samples = int(options.get("preview_size", 64)), int(options.get("preview_samples", 4))
    done = {}
    for index, block in enumerate(assets):
        png = folder / f"{task['slug']}-{index}.png"
        if isinstance(block, bpy.types.Material):
            what = SimpleNamespace(materials={block.name: block}, groups={})
        else:
            what = SimpleNamespace(materials={}, groups={block.name: block})
        try:
            render_preview(what, str(png), size=size, samples=samples)
        except (ValueError, RuntimeError) as exc:  # nothing to show (a group with only shader outputs)
            warnings.append(f"{task['source']}: warning: no preview for '{block.name}': {exc}")
            continue
        load_preview(block, png)
        done[block.name] = str(png)
    return done


def load_preview(block: Any, png: Path) -> None:
    """Make a PNG the datablock's preview image (the asset browser's thumbnail)."""
    import numpy as np

    image = bpy.data.images.load(str(png), check_existing=False)
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    preview = block.preview_ensure()
    preview.image_size = (width, height)
    preview.image_pixels_float.foreach_set(pixels)
