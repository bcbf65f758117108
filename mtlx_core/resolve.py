"""Resolve connections through nested nodegraph scopes. The one place that decides what a port reads.

A port is an ``<input>`` or ``<output>``. Its *scope* is where names it mentions are looked up, and its
*interface graph* is whose inputs ``interfacename`` names:

==============================  ==========================  =================================
port                            scope (nodename, nodegraph)  interface graph (interfacename)
==============================  ==========================  =================================
input of a node                 the node's parent           the node's parent graph
input of a nodegraph G          G's parent                  G's parent graph (configuration 3)
output of a nodegraph G         G itself                    G itself (a pass-through)
output of the document          the document                none
==============================  ==========================  =================================

Precedence, when a port carries several connection attributes: ``interfacename``, then ``nodegraph``
(+ ``output``), then ``nodename`` (+ ``output``), then a lone ``output`` naming an output element of the scope,
then ``value``. ``output=`` may be omitted when the referenced nodegraph has exactly one output.

Inside a functional nodegraph (``nodedef=``), ``interfacename`` names an input of the nodedef, unless the graph
declares that input itself. Following a chain stops there: what that input reads depends on the node instance,
which only the evaluator or flattener knows.

MaterialX 1.39.5's ``getConnectedNode`` looks one scope too high for a nodegraph input's ``nodegraph=`` and one
too low for ``interfacename`` on a child graph's input; the table above is the spec's reading for nesting.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from .errors import MtlxReferenceError
from .library import Library
from .model import Document, Element, Input, Node, NodeDef, NodeGraph, Output, Port

_ABSOLUTE_RE = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*:|/|\\)")


@dataclass(frozen=True, slots=True)
class Step:
    """One connection hop. ``element`` is a Node (with ``output`` selecting one of several outputs), a graph's
    Output, or an interface Input (of a nodegraph or of a nodedef)."""

    element: Element
    output: str | None = None


@dataclass(frozen=True, slots=True)
class Source:
    """Where a chain of connections ends.

    kind: ``node`` (a node's output), ``value`` (a port with a literal value), ``unconnected`` (a port with neither
    connection nor value: the nodedef default applies), ``interface`` (an input of a functional graph's
    nodedef: the node instance decides), or ``graph_input`` (see ``Resolver.source``'s ``stop_at``).
    """

    kind: str
    element: Element
    output: str | None = None


def scope_of(port: Port) -> Element | None:
    owner = port.parent
    if isinstance(owner, NodeGraph):
        return owner if isinstance(port, Output) else owner.parent
    if isinstance(owner, (Node, Document)):
        return owner.parent if isinstance(owner, Node) else owner
    return None


def interface_graph_of(port: Port) -> NodeGraph | None:
    owner = port.parent
    if isinstance(owner, NodeGraph) and isinstance(port, Output):
        return owner
    if isinstance(owner, (Node, NodeGraph)) and isinstance(owner.parent, NodeGraph):
        return owner.parent
    return None


class Resolver:
    """Resolves ports of one document. A library, when given, supplies nodedefs of functional graphs."""

    def __init__(self, library: Library | None = None):
        self.library = library

    # -- one hop ----------------------------------------------------------------------------------------------
    def step(self, port: Port) -> Step | None:
        """The element a port reads directly, or None when it holds a value or nothing.

        Raises MtlxReferenceError naming the port and its line when a reference dangles.
        """
        attrs = port.attrs
        if "interfacename" in attrs:
            return Step(self._interface_input(port, attrs["interfacename"]))
        if "nodegraph" in attrs:
            return Step(self._graph_output(port, attrs["nodegraph"], attrs.get("output")))
        if "nodename" in attrs:
            return self._node_output(port, attrs["nodename"], attrs.get("output"))
        if "output" in attrs and isinstance(port, Input):
            scope = self._scope(port)
            target = _lookup(scope, attrs["output"])
            if not isinstance(target, Output):
                raise self._dangling(port, f"output '{attrs['output']}' not found in {_describe(scope)}")
            return Step(target)
        return None

    def _scope(self, port: Port) -> Element:
        scope = scope_of(port)
        if scope is None:
            raise self._dangling(port, "a connection on this element has no scope to resolve in")
        return scope

    def _interface_input(self, port: Port, name: str) -> Input:
        graph = interface_graph_of(port)
        if graph is None:
            # MaterialX also lets document-level nodes read inputs declared on the document itself.
            scope = scope_of(port)
            found = scope.input(name) if isinstance(scope, Document) else None
            if found is not None:
                return found
            raise self._dangling(port, f"interfacename '{name}' used outside a nodegraph")
        own = graph.input(name)
        if own is not None:
            return own
        nodedef = self.nodedef_of_graph(graph)
        if nodedef is not None:
            nd_input = self.library.nodedef_input(nodedef, name) if self.library else nodedef.input(name)
            if nd_input is not None:
                return nd_input
        if nodedef is not None:
            raise self._dangling(port, f"interfacename '{name}': nodedef '{nodedef.name}' of functional nodegraph "
                                 f"'{graph.name}' has no input '{name}'")
        raise self._dangling(port, f"interfacename '{name}': nodegraph '{graph.name}' has no input '{name}'")

    def _graph_output(self, port: Port, graph_name: str, output_name: str | None) -> Output:
        scope = self._scope(port)
        graph = _lookup(scope, graph_name)
        if not isinstance(graph, NodeGraph):
            raise self._dangling(port, f"nodegraph '{graph_name}' not found in {_describe(scope)}")
        if graph is port.parent:
            raise self._dangling(port, f"nodegraph '{graph_name}' is the input's own graph")
        outputs = graph.outputs()
        if output_name is None:
            if len(outputs) != 1:
                raise self._dangling(
                    port, f"nodegraph '{graph_name}' has {len(outputs)} outputs; output= must name one")
            return outputs[0]
        out = graph.output_port(output_name)
        if out is None:
            raise self._dangling(port, f"nodegraph '{graph_name}' has no output '{output_name}'")
        return out

    def _node_output(self, port: Port, node_name: str, output_name: str | None) -> Step:
        scope = self._scope(port)
        node = _lookup(scope, node_name)
        if isinstance(node, NodeGraph):
            # MaterialX 1.38 wrote nodegraph references as nodename; read them the same way.
            return Step(self._graph_output(port, node_name, output_name))
        if not isinstance(node, Node):
            raise self._dangling(port, f"node '{node_name}' not found in {_describe(scope)}")
        if output_name is not None:
            declared = [o.name for o in node.outputs()]
            if not declared and self.library is not None:
                nd = self.library.match(node)
                declared = [o.name for o in nd.outputs()] if nd is not None else []
            if declared and output_name not in declared:
                raise self._dangling(port, f"node '{node_name}' has no output '{output_name}'")
        return Step(node, output_name)

    def is_functional(self, graph: NodeGraph) -> bool:
        """A graph implementing a nodedef: by its own ``nodedef=`` or through an ``<implementation>``."""
        return graph.is_functional or (isinstance(graph.parent, Document) and self.nodedef_of_graph(graph) is not None)

    def nodedef_of_graph(self, graph: NodeGraph) -> NodeDef | None:
        name = graph.nodedef_name
        if name:
            doc = graph.document
            found = doc.find(name) if doc is not None else None
            if isinstance(found, NodeDef):
                return found
        # Also finds graphs linked only by an <implementation nodegraph=...> element.
        return self.library.nodedef_for_graph(graph) if self.library is not None else None

    @staticmethod
    def _dangling(port: Port, message: str) -> MtlxReferenceError:
        return MtlxReferenceError(message, port.source_file, port.line, port.name_path)

    # -- the whole chain --------------------------------------------------------------------------------------
    def source(self, port: Port, stop_at: NodeGraph | None = None) -> Source:
        """Follow a port's connections, across any number of graph boundaries, to a real source.

        ``stop_at``: a functional graph being evaluated for one node instance; its own declared inputs end the
        chain as kind ``graph_input``, because the instance may override them.
        """
        seen: set[int] = set()
        current: Port = port
        while True:
            if id(current) in seen:
                raise MtlxReferenceError("connection cycle through graph ports", port.source_file, port.line,
                                         port.name_path)
            seen.add(id(current))
            hop = self.step(current)
            if hop is None:
                return Source("value" if "value" in current.attrs else "unconnected", current)
            target = hop.element
            if isinstance(target, Node):
                return Source("node", target, hop.output)
            if isinstance(target.parent, NodeDef):
                return Source("interface", target)
            if stop_at is not None and isinstance(target, Input) and target.parent is stop_at:
                return Source("graph_input", target)
            current = target  # a graph output or a graph interface input: keep following


def resolved_filename(port: Port) -> str | None:
    """A filename value with the nearest ``fileprefix`` applied when the value is relative (spec rule)."""
    value = port.value
    if value is None:
        return None
    prefix = port.inherited("fileprefix")
    if not prefix or _ABSOLUTE_RE.match(value) or os.path.isabs(value):
        return value
    # MaterialX concatenates prefix and value as strings; the prefix carries its own trailing slash.
    return prefix + value


def _lookup(scope: Element, name: str) -> Element | None:
    """A name in a scope; the document scope also holds the top-level elements of included documents."""
    found = scope.child(name)
    if found is None and isinstance(scope, Document):
        found = scope.find(name)
    return found


def _describe(scope: Element) -> str:
    if isinstance(scope, Document):
        return "the document"
    return f"nodegraph '{scope.name_path}'"
