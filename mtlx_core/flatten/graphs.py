"""Pass one: hoist the nodes of nested compound graphs into their top-level graph (see the package doc)."""

from __future__ import annotations

from ..errors import MtlxReferenceError
from ..model import INHERITED_ATTRIBUTES, Element, Input, Node, NodeDef, NodeGraph, Port
from ..resolve import Resolver
from .common import (
    SCOPED,
    SEPARATOR,
    Literal,
    Outcome,
    clone,
    connection_attrs,
    copy_element,
    literal_of,
    place_literal,
    set_connection,
    stand_in,
    unique_name,
    value_outcome,
)


# -- nested graphs ----------------------------------------------------------------------------------------------
class GraphFlattener:
    """Flattens one top-level nodegraph."""

    def __init__(self, top: NodeGraph, resolver: Resolver, root_colorspace: str | None):
        self.top = top
        self.resolver = resolver
        self.root_colorspace = root_colorspace
        self.nodedef = resolver.nodedef_of_graph(top)
        self.names: dict[int, str] = {}
        self.used: set[str] = set()
        self.ctx: dict[int, dict[str, str | None]] = {id(top): {a: top.inherited(a) for a in INHERITED_ATTRIBUTES}}
        self.tokens: dict[int, dict[str, str]] = {id(top): {}}
        # Name prefixes are built only for graphs that hold something to hoist: a deep chain of pass-through
        # graphs would otherwise cost quadratic memory.
        self.parents: dict[int, NodeGraph] = {}
        self.prefixes: dict[int, str] = {id(top): ""}
        self.memo: dict[int, Outcome] = {}
        self.synthesized: dict[tuple, str] = {}

    def run(self, parent: Element, includes: dict | None = None) -> NodeGraph:
        top = self.top
        new = parent.add(clone(top))
        self.used = {c.name for c in top.elements() if c.name and not isinstance(c, NodeGraph)}
        nodes: list[tuple[Node, Node, NodeGraph]] = []
        backdrops: list[tuple[Element, Element, NodeGraph]] = []
        stack = [(top, iter(top.children))]
        while stack:
            graph, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                continue
            if isinstance(child, NodeGraph):
                self._enter(graph, child)
                stack.append((child, iter(child.children)))
                continue
            nested = graph is not top
            if nested and (isinstance(child, Port) or child.tag == "token"):
                continue  # a nested interface: its meaning moves into the rewired connections
            copy = copy_element(child, includes)
            if nested and isinstance(copy, Element) and copy.name:
                copy.attrs["name"] = unique_name(self.used, self._prefix(graph) + copy.name)
            if isinstance(child, Node):
                self.names[id(child)] = copy.name
                nodes.append((child, copy, graph))
            elif nested and child.tag == "backdrop":
                backdrops.append((child, copy, graph))
            new.add(copy)
        for orig, copy, graph in backdrops:
            members = [graph.child(n.strip()) for n in orig.get("contains", "").split(",")]
            copy.set("contains", ",".join(self.names[id(m)] for m in members if id(m) in self.names))
        for orig, copy, graph in nodes:
            self._rewire_node(orig, copy, graph)
        for orig, copy in zip(top.outputs(), new.outputs(), strict=True):
            self._rewire_output(orig, copy, new)
        return new

    def _enter(self, parent: NodeGraph, graph: NodeGraph) -> None:
        ctx = self.ctx[id(parent)]
        own = {a: graph.attrs[a] for a in INHERITED_ATTRIBUTES if a in graph.attrs}
        self.ctx[id(graph)] = {**ctx, **own} if own else ctx
        tokens = {t.name: t.get("value", "") for t in graph.tokens()}
        self.tokens[id(graph)] = {**self.tokens[id(parent)], **tokens} if tokens else self.tokens[id(parent)]
        self.parents[id(graph)] = parent

    def _prefix(self, graph: NodeGraph) -> str:
        key, names = id(graph), []
        while id(graph) not in self.prefixes:
            names.append(graph.name)
            graph = self.parents[id(graph)]
        if names:
            self.prefixes[key] = self.prefixes[id(graph)] + SEPARATOR.join(reversed(names)) + SEPARATOR
        return self.prefixes[key]

    def _lookup(self, port: Port):
        """Effective inherited attributes at a port's original place, in O(1) through the per-graph table."""
        owner = port.parent
        graph = owner if isinstance(owner, NodeGraph) else (owner.parent if owner is not None else None)

        def lookup(attr: str) -> str | None:
            for el in (port, owner):
                if el is not None and attr in el.attrs:
                    return el.attrs[attr]
            ctx = self.ctx.get(id(graph))
            return ctx.get(attr) if ctx is not None else (owner.inherited(attr) if owner is not None else None)
        return lookup, self.tokens.get(id(graph), {})

    def _literal_of(self, port: Port) -> Literal | None:
        lookup, tokens = self._lookup(port)
        return literal_of(port, lookup, tokens)

    def _rewire_node(self, orig: Node, copy: Node, graph: NodeGraph) -> None:
        nested = graph is not self.top
        if nested:
            inner, outer = self.ctx[id(graph)], self.ctx[id(self.top)]
            for attr in SCOPED:
                if attr not in copy.attrs and inner.get(attr) != outer.get(attr):
                    copy.set(attr, inner.get(attr) or "")
        drop: list[Input] = []
        for o_in, c_in in zip(orig.inputs(), copy.inputs(), strict=True):
            if not o_in.is_connected:
                if nested and o_in.type == "filename" and "value" in o_in.attrs:
                    place_literal(c_in, self._literal_of(o_in), self.root_colorspace)
                continue
            outcome = self._trace(o_in)
            if outcome.kind == "none":
                drop.append(c_in)
            elif outcome.kind == "value":
                set_connection(c_in, {}, replace_value=True)
                place_literal(c_in, outcome.literal, self.root_colorspace)
            else:
                desired = self._desired(outcome)
                if desired != connection_attrs(o_in):
                    set_connection(c_in, desired)
        for c_in in drop:
            copy.remove(c_in)

    def _rewire_output(self, orig: Port, copy: Port, new: NodeGraph) -> None:
        if not connection_attrs(orig):
            return
        outcome = self._trace(orig)
        desired = self._desired(outcome)
        if desired == connection_attrs(orig):
            return
        if outcome.kind in ("value", "iface"):
            key = id(outcome.literal) if outcome.literal else outcome.name
            if key not in self.synthesized:
                # Named by the nested port it stands for, like hoisted nodes: childNG__childNGInput.
                holder = outcome.literal.holder if outcome.literal else outcome.via
                nested = holder is not None and isinstance(holder.parent, NodeGraph)
                hint = holder.name_path.split("/", 1)[-1].replace("/", SEPARATOR) if nested else ""
                self.synthesized[key] = stand_in(new, self.used, copy, hint, outcome.literal, outcome.name,
                                                  self.root_colorspace)
            desired = {"nodename": self.synthesized[key]}
        set_connection(copy, desired)

    @staticmethod
    def _desired(outcome: Outcome) -> dict[str, str]:
        if outcome.kind == "node":
            return {"nodename": outcome.name, **({"output": outcome.output} if outcome.output else {})}
        if outcome.kind == "iface":
            return {"interfacename": outcome.name}
        return {}

    def _trace(self, port: Port) -> Outcome:
        """Follow a port hop by hop until a node, the top-level interface, a value or nothing; memoised."""
        visited: list[Port] = []
        seen: set[int] = set()
        current: Port = port
        while True:
            hit = self.memo.get(id(current))
            if hit is not None:
                result = hit
                break
            if isinstance(current, Input) and current.parent is self.top:
                result = Outcome("iface", current.name, via=visited[-1] if visited else None)
                break
            if id(current) in seen:
                raise MtlxReferenceError("connection cycle through graph ports", port.source_file, port.line,
                                         port.name_path)
            seen.add(id(current))
            visited.append(current)
            hop = self.resolver.step(current)
            if hop is None:
                result = value_outcome(self._literal_of(current))
                break
            target = hop.element
            if isinstance(target, Node):
                if id(target) not in self.names:
                    raise MtlxReferenceError(f"'{target.name_path}' is outside nodegraph '{self.top.name}'",
                                             port.source_file, port.line, port.name_path)
                result = Outcome("node", self.names[id(target)], hop.output)
                break
            if isinstance(target.parent, NodeDef):
                own = isinstance(target.parent, NodeDef)  # the graph's interface, possibly inherited
                result = Outcome("iface", target.name) if own else value_outcome(literal_of(target))
                break
            current = target
        for p in visited:
            self.memo[id(p)] = result
        return result
