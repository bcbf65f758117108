"""Expand functional nodegraphs in a flattened document: the ``--expand-definitions`` pass of flatten.

A node whose nodedef is implemented by a nodegraph (in the document or the library) is replaced by that graph's
nodes, flattened first and hoisted as ``node__inner``; inner inputs take the instance's connection or value, else
the nodedef default (``defaultgeomprop`` becomes a geometric node). Readers of the instance are rewired to the
implementation's outputs. This runs breadth first until nothing is left; a definition that reaches itself is a
MtlxReferenceError.
"""

from __future__ import annotations

from collections import deque

from ..errors import MtlxReferenceError
from ..library import Library
from ..model import Document, Element, Input, Node, NodeDef, NodeGraph, Port
from ..resolve import Resolver
from .common import (
    MAX_EXPANSION_DEPTH,
    SCOPED,
    SEPARATOR,
    connection_attrs,
    copy_element,
    literal_of,
    place_literal,
    set_connection,
    stand_in,
    unique_name,
)
from .graphs import GraphFlattener


def expand_definitions(doc: Document, library: Library | None) -> None:
    """Inline every functionally defined node of `doc` in place."""
    _Expander(doc, library).run()


# -- functional graphs ------------------------------------------------------------------------------------------
class _Expander:
    """Inlines nodes implemented by functional nodegraphs, scope by scope, breadth first."""

    def __init__(self, doc: Document, library: Library | None):
        self.doc = doc
        self.library = (library or Library()).with_document(doc)
        self.resolver = Resolver(self.library)
        self.flat: dict[tuple[int, str], NodeGraph] = {}
        self.geomprops: dict[str, Element] | None = None
        self.root_colorspace = doc.get("colorspace")

    def run(self) -> None:
        for scope in [self.doc, *self.doc.nodegraphs()]:
            self._expand_scope(scope)

    def _expand_scope(self, scope: Document | NodeGraph) -> None:
        used = {c.name for c in scope.elements() if c.name}
        aliases: dict[str, tuple[dict[str, tuple], str]] = {}
        replaced: dict[int, list[Node]] = {}
        queue = deque((n, ()) for n in scope.nodes())
        while queue:
            node, chain = queue.popleft()
            nodedef = self.library.match(node)
            graph = self.library.implementation_graph(nodedef) if nodedef is not None else None
            if graph is None:
                continue
            if nodedef.name in chain or len(chain) >= MAX_EXPANSION_DEPTH:
                raise MtlxReferenceError(f"recursive definition: {' -> '.join([*chain, nodedef.name])}",
                                         node.source_file, node.line, node.name_path)
            new_nodes = self._expand(scope, node, nodedef, graph, used, aliases)
            replaced[id(node)] = new_nodes
            queue.extend((n, (*chain, nodedef.name)) for n in new_nodes if isinstance(n, Node))
        if not replaced:
            return
        children: list = []
        stack = list(reversed(scope.children))
        while stack:
            c = stack.pop()
            if id(c) in replaced:
                stack.extend(reversed(replaced[id(c)]))
            else:
                children.append(c)
        scope.children = []
        for c in children:
            scope.add(c)
        self._rewire_readers(scope, aliases, used)

    def _flat_impl(self, graph: NodeGraph, nodedef: NodeDef) -> NodeGraph:
        key = (id(graph), nodedef.name)
        if key not in self.flat:
            src_doc = graph.document or Document()
            # Attached to a stand-in of its own document, so inherited attributes read as they did there.
            scratch = Document(src_doc.tag, src_doc.attrs)
            self.flat[key] = GraphFlattener(graph, self.resolver, src_doc.get("colorspace")).run(scratch)
        return self.flat[key]

    def _expand(self, scope, node: Node, nodedef: NodeDef, graph: NodeGraph, used: set[str], aliases) -> list:
        flat = self._flat_impl(graph, nodedef)
        inner = [c for c in flat.children if isinstance(c, Node)]
        names = {m.name: unique_name(used, node.name + SEPARATOR + m.name) for m in inner}
        created: list[Node] = []
        geoms: dict[str, str] = {}

        def binding(name: str) -> tuple:
            found = self._binding(node, name, graph, nodedef)
            return self._geom(found, scope, used, created, geoms) if found[0] == "geom" else found

        for m in inner:
            copy = copy_element(m)
            copy.attrs["name"] = names[m.name]
            copy.parent = scope  # inserted for real when the scope's children are rebuilt
            for attr in SCOPED:
                old = graph.inherited(attr)
                if attr not in copy.attrs and old is not None and old != scope.inherited(attr):
                    copy.set(attr, old)
            drop = []
            for p, src in zip(copy.inputs(), m.inputs(), strict=True):
                if "interfacename" in p.attrs:
                    if not self._bind(p, binding(p.interfacename)):
                        drop.append(p)
                elif "nodename" in p.attrs:
                    p.set("nodename", names.get(p.nodename, p.nodename))
                elif p.type == "filename" and "value" in p.attrs:
                    place_literal(p, literal_of(src), self.root_colorspace)
            for p in drop:
                copy.remove(p)
            created.append(copy)
        outputs: dict[str, tuple] = {}
        for out in flat.outputs():
            if "nodename" in out.attrs:
                outputs[out.name] = ("conn", {"nodename": names[out.nodename],
                                              **({"output": out.output} if out.output else {})})
            elif "interfacename" in out.attrs:
                outputs[out.name] = binding(out.interfacename)
            else:
                outputs[out.name] = ("none",)
        nd_outputs = nodedef.outputs()
        aliases[node.name] = (outputs, nd_outputs[0].name if nd_outputs else "out")
        return created

    def _binding(self, node: Node, name: str, graph: NodeGraph, nodedef: NodeDef) -> tuple:
        """What an ``interfacename`` inside the implementation reads for this instance."""
        inp = node.input(name)
        if inp is not None:
            conn = connection_attrs(inp)
            if conn:
                return ("conn", conn)
            if "value" in inp.attrs:
                return ("value", literal_of(inp))
        default = graph.input(name) or self.library.nodedef_input(nodedef, name)
        if default is None:
            return ("none",)
        if "value" not in default.attrs and default.get("defaultgeomprop"):
            return ("geom", default.get("defaultgeomprop"), default.type, f"{node.name}{SEPARATOR}{name}")
        literal = literal_of(default)  # its value, else its type's zero
        return ("value", literal) if literal is not None else ("none",)

    def _bind(self, port: Port, binding: tuple) -> bool:
        """Apply a binding to a port; False when nothing is bound (the port should go: its default applies)."""
        if binding[0] == "conn":
            set_connection(port, binding[1])
        elif binding[0] == "value":
            set_connection(port, {}, replace_value=True)
            place_literal(port, binding[1], self.root_colorspace)
        else:
            set_connection(port, {})
            return False
        return True

    def _geom(self, binding: tuple, scope, used: set[str], created: list, geoms: dict[str, str]) -> tuple:
        """A ``defaultgeomprop`` becomes the geometric node its geompropdef names (``UV0``: ``texcoord`` index 0)."""
        _, prop, type_, hint = binding
        if hint not in geoms:
            if self.geomprops is None:
                self.geomprops = {el.name: el for d in self.library.documents for el in d.elements("geompropdef")}
            gdef = self.geomprops.get(prop)
            if gdef is None:
                return ("none",)
            node = Node(gdef.get("geomprop", prop), {"name": unique_name(used, hint), "type": type_})
            for attr, kind in (("space", "string"), ("index", "integer")):
                if gdef.get(attr):
                    node.add(Input("input", {"name": attr, "type": kind, "value": gdef.get(attr)}))
            node.parent = scope
            created.append(node)
            geoms[hint] = node.name
        return ("conn", {"nodename": geoms[hint]})

    def _rewire_readers(self, scope, aliases, used: set[str]) -> None:
        ports: list[Port] = [p for n in scope.nodes() for p in n.inputs()] + scope.outputs()
        if isinstance(scope, Document):
            ports += [p for g in scope.nodegraphs() for p in g.inputs()]
        for port in ports:
            for _ in range(len(aliases) + 1):
                name = port.attrs.get("nodename")
                if name not in aliases or "interfacename" in port.attrs or "nodegraph" in port.attrs:
                    break
                outputs, default = aliases[name]
                binding = outputs.get(port.attrs.get("output") or default, ("none",))
                if port.tag == "output" and (binding[0] == "value" or (
                        binding[0] == "conn" and "interfacename" in binding[1])):
                    literal = binding[1] if binding[0] == "value" else None
                    iface = None if literal is not None else binding[1]["interfacename"]
                    binding = ("conn", {"nodename": stand_in(scope, used, port, "", literal, iface,
                                                              self.root_colorspace)})
                if not self._bind(port, binding) and isinstance(port.parent, Node):
                    port.parent.remove(port)
                    break
            else:
                raise MtlxReferenceError("connection cycle through inlined definitions", port.source_file, port.line,
                                         port.name_path)
