"""Publish a node group as a definition: a ``<nodedef>`` plus a functional ``<nodegraph>`` implementing it.

The nodedef's interface is the group's sockets (names, types, defaults); the implementation is the group's
contents exported as a nodegraph by the export's own passes (passes.py), so a native node publishes as the
same MaterialX nodes it exports as; nested groups included (MaterialX graphs can nest; tools that can't read
nesting get the flattened form, which PyMaterialX validates). A document using the new node instantiates the
published group when imported: the importer builds a definition group from the implementation.

This is also how a group used many times can become one definition instead of one nodegraph per use.
"""

from __future__ import annotations

import re
from pathlib import Path

from ...mtlx_core.errors import Issue, Severity
from ...mtlx_core.library import load_library
from ...mtlx_core.model import Document, Input, Output, make_element
from ...mtlx_core.write import write_file
from ..context import ExportContext, ExportOptions
from .passes import unmap_trees

_NAME_RE = re.compile(r"[^A-Za-z0-9_]")


def definition_names(group_name: str) -> tuple[str, str, str]:
    """(category, nodedef name, nodegraph name) for a group: MaterialX names allow letters, digits and _."""
    base = _NAME_RE.sub("_", group_name.rsplit("/", 1)[-1]) or "published"
    if base[0].isdigit():
        base = "_" + base
    return base, f"ND_{base}", f"NG_{base}"


def publish_document(group, category: str | None = None, nodegroup: str = "procedural",
                     options: ExportOptions | None = None) -> Document:
    """The definition document for a node group: nodedef first, then its functional nodegraph. Warnings (the
    natives' first, then unmap's) are the document's ``read_issues``."""
    options = options or ExportOptions()
    ctx = ExportContext(group.name, options, load_library(options.search_paths))
    passes = unmap_trees(ctx, (), (group,))
    trees, unmapper = passes.trees, passes.unmapper
    cat, nd_name, ng_name = definition_names(category or group.name)
    doc = Document("materialx", {"version": "1.39"})
    nodedef = make_element("nodedef", {"name": nd_name, "node": cat, "nodegroup": nodegroup}, doc)
    graph = unmapper.graph_element(trees[group.name], ng_name, doc)
    graph.attrs = {"name": ng_name, "nodedef": nd_name}
    for port in [c for c in graph.children if isinstance(c, Input)]:
        # The interface moves to the nodedef; inside, interfacename now names the nodedef's inputs.
        graph.remove(port)
        attrs = {k: v for k, v in port.attrs.items() if k not in ("nodename", "nodegraph", "output",
                                                                     "interfacename")}
        make_element("input", attrs, nodedef)
    for out in [c for c in graph.children if isinstance(c, Output)]:
        make_element("output", {"name": out.name, "type": out.type}, nodedef)
    doc.read_issues += [Issue(Severity.WARNING, w) for w in passes.natives.warnings]
    for issue in unmapper.report.issues:
        doc.read_issues.append(issue)
    return doc


def publish(group, path: str | Path, category: str | None = None) -> Path:
    return write_file(publish_document(group, category), path)

