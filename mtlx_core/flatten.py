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

import re
from dataclasses import dataclass, field

from .errors import MtlxReferenceError
from .library import Library
from .model import INHERITED_ATTRIBUTES, Comment, Document, Element, Include, Input, Node, NodeDef, NodeGraph, Port
from .resolve import Resolver, resolved_filename
from .values import STRING_TYPES, VECTOR_SIZES

SEPARATOR = "__"
MAX_EXPANSION_DEPTH = 64
_CONNECTION = Port.CONNECTION_ATTRS
# fileprefix is handled per filename value: it means nothing on nodes that read no files.
_SCOPED = tuple(a for a in INHERITED_ATTRIBUTES if a != "fileprefix")
_COLOR_TYPES = frozenset({"color3", "color4", "filename"})
_TOKEN_RE = re.compile(r"\[([^\[\]]+)\]")


def flatten_document(doc: Document, library: Library | None = None, expand_definitions: bool = False) -> Document:
    """A new document equivalent to ``doc`` in which no nodegraph is nested inside another (see module doc)."""
    out, includes = _clone(doc), {}
    out.filename, out.xml_declaration, out.read_issues = doc.filename, doc.xml_declaration, list(doc.read_issues)
    out.prolog = [Comment(c.text, c.line) for c in doc.prolog]
    out.epilog = [Comment(c.text, c.line) for c in doc.epilog]
    resolver = Resolver(library)
    for child in doc.children:
        if isinstance(child, NodeGraph):
            _GraphFlattener(child, resolver, out.get("colorspace")).run(out, includes)
        else:
            out.add(_copy(child, includes))
    out.included = [(includes.get(id(inc), inc), d) for inc, d in doc.included]
    if expand_definitions:
        from .expand import expand_definitions as expand  # the second pass lives in its own module

        expand(out, library)
    return out


# -- copying ----------------------------------------------------------------------------------------------------
def _clone(el: Element) -> Element:
    new = type(el)(el.tag, el.attrs, el.line)
    new.nsdecls, new.text = dict(el.nsdecls), el.text
    return new


def _copy(el: Element | Comment, includes: dict | None = None) -> Element | Comment:
    """A deep copy, without recursion; ``includes`` collects old Include id -> its copy."""
    if isinstance(el, Comment):
        return Comment(el.text, el.line)
    root = _clone(el)
    stack = [(el, root)]
    while stack:
        src, dst = stack.pop()
        if includes is not None and isinstance(src, Include):
            includes[id(src)] = dst
        for c in src.children:
            if isinstance(c, Comment):
                dst.add(Comment(c.text, c.line))
            else:
                n = dst.add(_clone(c))
                stack.append((c, n))
    return root


def _unique(used: set[str], base: str) -> str:
    name, i = base, 2
    while name in used:
        name, i = f"{base}_{i}", i + 1
    used.add(name)
    return name


def _set_connection(port: Port, desired: dict[str, str], replace_value: bool = False) -> None:
    """Replace a port's connection attributes in place, keeping the position and order of everything else."""
    attrs: dict[str, str] = {}
    placed = False
    for key, value in port.attrs.items():
        if key in _CONNECTION or (replace_value and key == "value"):
            if not placed:
                attrs.update(desired)
                placed = True
            continue
        attrs[key] = value
    if not placed:
        attrs.update(desired)
    port.attrs = attrs


def _connection(port: Port) -> dict[str, str]:
    return {k: port.attrs[k] for k in _CONNECTION if k in port.attrs}


# -- literals ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Literal:
    """A value moved away from the port that held it, with what its old place meant for it."""

    value: str
    type: str
    prefix: str | None = None
    colorspace: str | None = None
    extra: tuple[tuple[str, str], ...] = ()  # unit, unittype: not inherited, copied as they are
    tokens: dict[str, str] = field(default_factory=dict)
    holder: Port | None = None  # where it was, to name a synthesized constant


def _literal(src: Port, lookup=None, tokens: dict[str, str] | None = None) -> _Literal | None:
    """The value a port holds; an empty port holds its type's zero (MaterialX emits a zero uniform there):
    zero, identity, false or "". None for closures and unknown types, which have no literal."""
    lookup = lookup or src.inherited
    text = src.attrs.get("value")
    if text is None:
        if src.type in ("matrix33", "matrix44"):
            n = 3 if src.type == "matrix33" else 4
            text = ", ".join("1" if i % (n + 1) == 0 else "0" for i in range(n * n))
        elif src.type in VECTOR_SIZES:
            text = ", ".join(["0"] * VECTOR_SIZES[src.type])
        else:
            text = {"integer": "0", "boolean": "false"}.get(src.type, "" if src.type in STRING_TYPES else None)
        if text is None:
            return None
    extra = tuple((k, src.attrs[k]) for k in ("unit", "unittype") if k in src.attrs)
    return _Literal(text, src.type, lookup("fileprefix"), lookup("colorspace"), extra, tokens or {}, src)


def _place(port: Input, lit: _Literal, root_colorspace: str | None) -> None:
    """Write a literal on a port attached at its new place, so that it means what it meant at the old one."""
    value, moved_prefix = lit.value, False
    if lit.type == "filename" or port.type == "filename":
        value = _TOKEN_RE.sub(lambda m: lit.tokens.get(m.group(1), m.group(0)), value) if lit.tokens else value
        if (lit.prefix or "") != (port.inherited("fileprefix") or ""):
            # resolved_filename on a detached probe: the old prefix applied by the spec's rule.
            probe = Input("input", {"value": value, "fileprefix": lit.prefix or ""})
            value, moved_prefix = resolved_filename(probe) or value, True
    port.set("value", value)
    if moved_prefix and resolved_filename(port) != value:
        port.set("fileprefix", "")  # the new place must not prefix it again
    if not port.type and lit.type:
        port.set("type", lit.type)
    if (port.type or lit.type) in _COLOR_TYPES:
        # An unset colorspace means the document's working space, wherever the value came from.
        old = lit.colorspace if lit.colorspace is not None else root_colorspace
        new = port.inherited("colorspace")
        if old != (new if new is not None else root_colorspace):
            port.set("colorspace", old or "")
    for key, val in lit.extra:
        port.attrs.setdefault(key, val)


def _stand_in(scope: Element, used: set[str], output: Port, hint: str, literal: _Literal | None, iface: str | None,
              root_colorspace: str | None) -> str:
    """MaterialX refuses ``value`` and ``interfacename`` on outputs: a ``constant`` or a ``dot`` node stands in,
    placed before the output."""
    kind = "constant" if literal is not None else "dot"
    type_ = output.type or (literal.type if literal is not None else "")
    node = Node(kind, {"name": _unique(used, hint or f"{output.name}{SEPARATOR}{kind}"), "type": type_})
    port = node.add(Input("input", {"name": "value" if literal is not None else "in", "type": type_}))
    scope.add(node, scope.children.index(output))
    if literal is not None:
        _place(port, literal, root_colorspace)
    else:
        port.set("interfacename", iface or "")
    return node.name


@dataclass(frozen=True, slots=True)
class _Outcome:
    """Where a port's chain ends: ``node``, ``iface`` (top-level interface), ``value`` or ``none``."""

    kind: str
    name: str = ""
    output: str | None = None
    literal: _Literal | None = None
    via: Port | None = None  # the nested port just before the interface, to name a dot node


def _value_outcome(literal: _Literal | None) -> _Outcome:
    return _Outcome("value", literal=literal) if literal is not None else _Outcome("none")


# -- nested graphs ----------------------------------------------------------------------------------------------
class _GraphFlattener:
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
        self.memo: dict[int, _Outcome] = {}
        self.synthesized: dict[tuple, str] = {}

    def run(self, parent: Element, includes: dict | None = None) -> NodeGraph:
        top = self.top
        new = parent.add(_clone(top))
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
            copy = _copy(child, includes)
            if nested and isinstance(copy, Element) and copy.name:
                copy.attrs["name"] = _unique(self.used, self._prefix(graph) + copy.name)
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

    def _literal_of(self, port: Port) -> _Literal | None:
        lookup, tokens = self._lookup(port)
        return _literal(port, lookup, tokens)

    def _rewire_node(self, orig: Node, copy: Node, graph: NodeGraph) -> None:
        nested = graph is not self.top
        if nested:
            inner, outer = self.ctx[id(graph)], self.ctx[id(self.top)]
            for attr in _SCOPED:
                if attr not in copy.attrs and inner.get(attr) != outer.get(attr):
                    copy.set(attr, inner.get(attr) or "")
        drop: list[Input] = []
        for o_in, c_in in zip(orig.inputs(), copy.inputs(), strict=True):
            if not o_in.is_connected:
                if nested and o_in.type == "filename" and "value" in o_in.attrs:
                    _place(c_in, self._literal_of(o_in), self.root_colorspace)
                continue
            outcome = self._trace(o_in)
            if outcome.kind == "none":
                drop.append(c_in)
            elif outcome.kind == "value":
                _set_connection(c_in, {}, replace_value=True)
                _place(c_in, outcome.literal, self.root_colorspace)
            else:
                desired = self._desired(outcome)
                if desired != _connection(o_in):
                    _set_connection(c_in, desired)
        for c_in in drop:
            copy.remove(c_in)

    def _rewire_output(self, orig: Port, copy: Port, new: NodeGraph) -> None:
        if not _connection(orig):
            return
        outcome = self._trace(orig)
        desired = self._desired(outcome)
        if desired == _connection(orig):
            return
        if outcome.kind in ("value", "iface"):
            key = id(outcome.literal) if outcome.literal else outcome.name
            if key not in self.synthesized:
                # Named by the nested port it stands for, like hoisted nodes: childNG__childNGInput.
                holder = outcome.literal.holder if outcome.literal else outcome.via
                nested = holder is not None and isinstance(holder.parent, NodeGraph)
                hint = holder.name_path.split("/", 1)[-1].replace("/", SEPARATOR) if nested else ""
                self.synthesized[key] = _stand_in(new, self.used, copy, hint, outcome.literal, outcome.name,
                                                  self.root_colorspace)
            desired = {"nodename": self.synthesized[key]}
        _set_connection(copy, desired)

    @staticmethod
    def _desired(outcome: _Outcome) -> dict[str, str]:
        if outcome.kind == "node":
            return {"nodename": outcome.name, **({"output": outcome.output} if outcome.output else {})}
        if outcome.kind == "iface":
            return {"interfacename": outcome.name}
        return {}

    def _trace(self, port: Port) -> _Outcome:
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
                result = _Outcome("iface", current.name, via=visited[-1] if visited else None)
                break
            if id(current) in seen:
                raise MtlxReferenceError("connection cycle through graph ports", port.source_file, port.line,
                                         port.name_path)
            seen.add(id(current))
            visited.append(current)
            hop = self.resolver.step(current)
            if hop is None:
                result = _value_outcome(self._literal_of(current))
                break
            target = hop.element
            if isinstance(target, Node):
                if id(target) not in self.names:
                    raise MtlxReferenceError(f"'{target.name_path}' is outside nodegraph '{self.top.name}'",
                                             port.source_file, port.line, port.name_path)
                result = _Outcome("node", self.names[id(target)], hop.output)
                break
            if isinstance(target.parent, NodeDef):
                own = isinstance(target.parent, NodeDef)  # the graph's interface, possibly inherited
                result = _Outcome("iface", target.name) if own else _value_outcome(_literal(target))
                break
            current = target
        for p in visited:
            self.memo[id(p)] = result
        return result
