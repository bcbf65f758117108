"""The export pipeline: the passes (passes.unmap_trees: gather -> expand_natives -> unmap) -> rebase_filenames
(the document's relative file names, for the export's folder: rebase.py) -> optional flatten -> finish_filenames
-> atomic write. With the ``bake`` option the passes are bake_cycles.bake_passes: what MaterialX can't express is
baked with Cycles to images beside the document between gather and the natives pass (exp/bake.py).

An import records its source document in a text datablock (``<file> (MaterialX source)``) and names it on every
material and node group it made. Exporting those starts from that document, so what Blender doesn't hold (node
definitions, looks, comments, includes, document attributes) comes back in place; each top-level element
Blender does hold is replaced by its export. Anything else starts a new MaterialX 1.39 document.
"""

from __future__ import annotations

import gc
from pathlib import Path

import bpy

from ...mtlx_core.errors import MtlxError
from ...mtlx_core.library import load_library
from ...mtlx_core.model import Document, Element, Node, NodeGraph, Output, paused_collection
from ...mtlx_core.read import read_string
from ...mtlx_core.write import write_file
from ..context import SOURCE_KEY, ExportContext, ExportOptions, ExportReport
from .filenames import finish_filenames
from .gather_spaces import light_states
from .light_edits import write_light_edits
from .passes import unmap_trees
from .rebase import rebase_filenames
from .records import GTree
from .unmap import GROUP_OUT, Unmapper, mtlx_name


def imported_from(source: str) -> tuple[list, list]:
    """The materials and top-level node groups one import made (by the name of its source record)."""
    materials = [m for m in bpy.data.materials if m.get(SOURCE_KEY) == source]
    groups = [g for g in bpy.data.node_groups if g.get(SOURCE_KEY) == source]
    return materials, groups


def _base_document(datablocks, source: str | None) -> tuple[Document, str | None]:
    """The document an export starts from, and the name of the source record it was read from (None: new)."""
    sources = {source} if source else {db.get(SOURCE_KEY) for db in datablocks}
    if len(sources) == 1 and None not in sources:
        name = next(iter(sources))
        block = bpy.data.texts.get(name)
        if block is not None:
            try:
                return read_string(block.as_string(), block.get("mtlx_filename")), name
            except MtlxError:
                pass  # the recorded source was edited into something unreadable: start afresh
    return Document("materialx", {"version": "1.39"}), None


def _put(doc: Document, element: Element, placed: set[str], report: ExportReport) -> None:
    """Replace the top-level element of the same name in place, or append. A name already exported this time
    (a node group selected and also used by a selected material) is written once."""
    element.parent.remove(element)
    old = doc.child(element.name)
    if element.name in placed:
        if old is not None and old != element:
            report.warnings.append(f"'{element.name}' is used with different values in two places; the first "
                                   "use is exported (MaterialX needs distinct names for distinct nodegraphs)")
        return
    if old is not None:
        index = doc.children.index(old)
        doc.remove(old)
        doc.add(element, index)
    else:
        doc.add(element)
    placed.add(element.name)


def export_materialx(path: str | Path, materials=(), node_groups=(), options: ExportOptions | None = None,
                     source: str | None = None) -> ExportReport:
    """Export materials and node groups to one MaterialX document at `path` (written atomically).

    ``source``: the name of an import's source record (see ``imported_from``) to start from; by default the
    record the datablocks share, if they share one.
    """
    # Nearly all an export allocates ends as cyclic garbage (documents, and the elements it moves between them,
    # refer to their parents). With the cycle collector paused meanwhile it all stays young, and one young pass at
    # the end frees it, touching only what the export made (5,000 nodes: 60k objects in 15 ms). Collected as it
    # went, it would be promoted and wait for a full pass over every object in Blender (50-75 ms).
    try:
        with paused_collection():
            return _export(path, materials, node_groups, options, source)
    finally:
        gc.collect(0)


def _export(path: str | Path, materials, node_groups, options: ExportOptions | None, source: str | None
            ) -> ExportReport:
    options = options or ExportOptions()
    ctx = ExportContext(str(path), options, load_library(options.search_paths))
    report = ctx.report
    if options.bake:
        from .bake_cycles import bake_passes

        passes = bake_passes(ctx, list(materials), list(node_groups))
    else:
        passes = unmap_trees(ctx, materials, node_groups)
    trees, unmapper, natives = passes.trees, passes.unmapper, passes.natives
    doc, recorded = _base_document([*materials, *node_groups], source)
    # an edited light object: its inputs (light_edits.py)
    write_light_edits(doc, light_states(recorded), ctx.library, report)
    scratch = Document()
    placed: set[str] = set()
    for mat in materials:
        tree = trees.get(f"material:{mat.name}")
        if tree is not None:
            _export_scope_tree(unmapper, tree, doc, scratch, placed, report, mat)
            report.materials.append(mat.name)
    # Scope trees first: their group nodes carry the links into top-level graphs' inputs, which a graph
    # exported on its own doesn't have.
    for group in node_groups:
        if group.get("mtlx_document"):
            _export_scope_tree(unmapper, trees[group.name], doc, scratch, placed, report)
    # A graph a scope tree wrote is there as the document uses it: the same tree, with its inputs' wiring from
    # that scope. Written again on its own it would differ only by that wiring, which is no loss to warn about.
    scoped = {name for name in placed if isinstance(doc.child(name), NodeGraph)}
    for group in node_groups:
        tree = trees[group.name]
        if group.get("mtlx_document"):
            continue
        name = group.get("mtlx_name_path", group.name).rsplit("/", 1)[-1]
        if name not in scoped:
            _put(doc, unmapper.graph_element(tree, name, scratch), placed, report)
        report.nodegraphs.append(name)
    report.unsupported = unmapper.report.unsupported
    report.warnings += natives.warnings + [str(i) for i in unmapper.report.issues]
    # Before flattening: the document's own folder (its filename) says what its relative names are relative to.
    report.info += rebase_filenames(doc, str(path))
    if options.flatten:
        from ...mtlx_core.flatten import flatten_document

        doc = flatten_document(doc, ctx.library)
    finish_filenames(doc, str(path), options.texture_paths, natives.files)
    write_file(doc, path, backup=options.backup)
    return report


def _export_scope_tree(unmapper: Unmapper, tree: GTree, doc: Document, scratch: Document, placed: set[str],
                       report: ExportReport, mat=None) -> None:
    """A tree standing for the document scope: a material's (its Material Output is the surfacematerial), or the
    document group holding loose document-level nodes and outputs. Its nodes become document-level nodes, its
    group nodes top-level nodegraphs."""
    for node in tree.nodes:
        if node.bl_idname in ("NodeReroute", "NodeFrame", "NodeGroupInput", GROUP_OUT) or unmapper.generated(node):
            continue
        if unmapper.is_nested_graph(node):
            el = unmapper.graph_element(unmapper.trees[node.group], mtlx_name(node), scratch, node, tree)
        else:
            el = unmapper.node_element(tree, node, scratch)
        if el is None:
            continue
        if mat is not None and isinstance(el, Node) and el.tag == "surfacematerial" and not node.custom.get(
                "mtlx_attrs"):
            el.set("name", mat.name)
        _put(doc, el, placed, report)
    if mat is None:
        for sock in tree.outputs():
            old = doc.child(sock.name)
            attrs = dict(old.attrs) if isinstance(old, Output) else {"name": sock.name}
            _put(doc, unmapper.graph_output_element(scratch, tree, attrs), placed, report)
