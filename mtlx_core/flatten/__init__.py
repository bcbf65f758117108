"""Flatten nested nodegraphs (and, on request, functional nodegraphs) into an equivalent flat document.

Today's tools (MaterialX 1.39.5 included) reject or mis-generate a nodegraph inside a nodegraph, so this pass
rewrites a document so that every nodegraph is a direct child of the document. The input is never modified.

Rules
-----
- Every top-level nodegraph keeps its element, attributes, interface inputs, outputs and tokens. Each node of a
  nested child graph is hoisted into it, named by its path below the top-level graph joined with ``__``
  (``childNG__multiplyNode``, ``midNG__leafNG__scaled``). Names already used by the top-level graph's own children
  are reserved first; a hoisted name that is taken gets ``_2``, ``_3``… (first free), in document order.
- Connections are rewired through ``Resolver.step`` (the scoping rules live there). A chain is followed until it
  reaches a node (``nodename=`` + ``output=`` when one was selected), an interface input of the top-level graph
  (``interfacename=``; this is where ``Resolver.source`` would keep going, so the walk stops itself), a nested
  interface input holding a value (that literal), or an empty graph port (its type's zero, identity or ``""``:
  what MaterialX's zero uniform and the evaluator read there; for a closure the reading input is removed).
  Ports are rewritten only when the answer differs.
- MaterialX refuses ``interfacename`` and ``value`` on outputs, so an output that now ends at the top-level
  interface reads a new ``dot`` node, and one that ends at a literal reads a new ``constant`` node, each named by
  the nested port it stands for (``childNG__childNGInput``).
- Inherited attributes are made explicit: a hoisted node whose enclosing child graphs set ``colorspace``,
  ``namespace``, ``target`` or ``geomprefix`` to something else than the top-level graph gets the attribute itself.
  A filename value whose ``fileprefix`` would change is rewritten to ``resolve.resolved_filename``'s answer (plus
  ``fileprefix=""`` when the new place would prefix it again), and ``[token]`` references to tokens of the nested
  graphs are substituted. Literals moved from a nested interface input carry their colorspace and unit.
- Node attributes (``nodedef``, ``xpos``/``ypos``, ``uiname``, unknown ones) and children are kept. The nested
  graph elements themselves, with their own attributes (``uiname``, ``xpos``…), are dropped: flattening is lossy
  by design. Comments are all kept, in document order among the hoisted nodes; backdrops are hoisted like nodes
  with their ``contains`` list renamed.
- Included documents are left as they are (the ``xi:include`` stays).

``expand_definitions`` also inlines every node whose nodedef is implemented by a nodegraph (of the document or
the library) in the document and in every top-level graph: the implementation is flattened itself, its nodes are
hoisted as ``node__innerNode``, each ``interfacename`` becomes the instance's connection or value, else the
graph's or nodedef's default (inherited nodedefs included; a ``defaultgeomprop`` becomes the geometric node it
names, e.g. ``texcoord``; no default at all is the type's zero), and
readers of the instance are rewired to the implementation's outputs. Inlined nodes are inlined in turn; a
definition that reaches itself raises ``MtlxReferenceError``. Comments of implementation graphs are not copied.

Everything is iterative and memoised: depth costs nothing, time is linear in the number of ports.
"""

from __future__ import annotations

from ..library import Library
from ..model import Comment, Document, NodeGraph
from ..resolve import Resolver
from . import definitions
from .common import MAX_EXPANSION_DEPTH, SEPARATOR, clone, copy_element
from .graphs import GraphFlattener

__all__ = ["MAX_EXPANSION_DEPTH", "SEPARATOR", "flatten_document"]


def flatten_document(doc: Document, library: Library | None = None, expand_definitions: bool = False) -> Document:
    """A new document equivalent to ``doc`` in which no nodegraph is nested inside another (see module doc)."""
    out, includes = clone(doc), {}
    out.filename, out.xml_declaration, out.read_issues = doc.filename, doc.xml_declaration, list(doc.read_issues)
    out.prolog = [Comment(c.text, c.line) for c in doc.prolog]
    out.epilog = [Comment(c.text, c.line) for c in doc.epilog]
    resolver = Resolver(library)
    for child in doc.children:
        if isinstance(child, NodeGraph):
            GraphFlattener(child, resolver, out.get("colorspace")).run(out, includes)
        else:
            out.add(copy_element(child, includes))
    out.included = [(includes.get(id(inc), inc), d) for inc, d in doc.included]
    if expand_definitions:
        definitions.expand_definitions(out, library)
    return out


