"""Editing primitives for the version upgrade (``upgrade.py``), with MaterialX's semantics.

The rules (``upgrade_rules_legacy.py``, ``upgrade_rules.py``, ``upgrade_rules_139.py``) are written against these
helpers so that each reads like the MaterialX upgrade step it mirrors: generated names follow
``createValidChildName`` (``swizzle``, ``swizzle2``, ...), copied inputs keep their bindings
(``copyInputWithBindings``), and a connection is followed the way ``Input::getConnectedNode`` follows it. Every
change is recorded as an INFO issue by ``note``.
"""

from __future__ import annotations

import re

from .errors import Issue, Severity
from .library import Library
from .model import Document, Element, Input, Node, NodeDef, NodeGraph, Output, Port, element_class

CODE = "upgrade"
_INVALID_NAME_CHAR = re.compile(r"[^A-Za-z0-9_:]")
_TRAILING_DIGITS = re.compile(r"(\d+)$")


class Editor:
    """One document being upgraded: its issues, and the tree edits the rules use."""

    def __init__(self, doc: Document, library: Library | None = None):
        self.doc = doc
        self.issues: list[Issue] = []
        # None: the standard libraries, loaded only if a legacy shaderref's nodedef is not in the document.
        self._library = library
        self.step = ""  # the version whose syntax is being upgraded, e.g. "1.37"
        self._name_memo: dict[tuple[int, str], tuple[str, int]] = {}
        # Renames and removals per parent (by id): either may free a name valid_child_name skipped.
        self._names_freed: dict[int, int] = {}
        # Children by name of the scopes looked up, kept current by new_element/detach/rename. Element.child
        # rebuilds its index after every add, so a graph gaining a thousand swizzles would be indexed a thousand
        # times; this cache is updated in place instead. parent id -> (parent, name -> first child of that name)
        self._lookup: dict[int, tuple[Element, dict[str, Element]]] = {}
        self._last_index: dict[int, int] = {}  # parent id -> where index_of last found a child

    # -- definitions the document does not hold ------------------------------------------------------------------
    def _lib(self) -> Library:
        if self._library is None:
            from .library import load_library

            self._library = load_library()
        return self._library

    def library_nodedef(self, name: str) -> NodeDef | None:
        return self._lib().nodedefs.get(name) if name else None

    def library_nodedefs_for(self, category: str) -> list[NodeDef]:
        return self._lib().nodedefs_for(category) if category else []

    # -- reporting ----------------------------------------------------------------------------------------------
    def note(self, el: Element, message: str, line: int | None = None) -> None:
        """Record one change. ``line`` overrides the element's own (for elements that were just removed)."""
        self.issues.append(Issue(Severity.INFO, f"{self.step} {message}", self.doc.filename,
                                 line if line is not None else el.line, el.name_path or None, CODE))

    def warn(self, el: Element, message: str) -> None:
        self.issues.append(Issue(Severity.WARNING, f"{self.step} {message}", self.doc.filename, el.line,
                                 el.name_path or None, CODE))

    # -- traversal ---------------------------------------------------------------------------------------------
    def nodes(self) -> list[Node]:
        """Every node in the document, in document order, taken as a snapshot (rules may add nodes)."""
        return [el for el in self.doc.walk() if isinstance(el, Node)]

    def ports(self) -> list[Port]:
        return [el for el in self.doc.walk() if isinstance(el, Port)]

    # -- names -------------------------------------------------------------------------------------------------
    @staticmethod
    def increment_name(name: str) -> str:
        """``name`` with its trailing number raised by one, or ``2`` appended (MaterialX's ``incrementName``)."""
        match = _TRAILING_DIGITS.search(name)
        if match:
            return name[: match.start()] + str(int(match.group(1)) + 1)
        return name + "2"

    def valid_child_name(self, parent: Element, name: str) -> str:
        """A name no child of ``parent`` has yet, derived from ``name`` (``createValidChildName``): the first free
        one of ``name``, ``name2``, ``name3``..."""
        name = _INVALID_NAME_CHAR.sub("_", name) if name else "_"
        # Probing restarts where the last search for this name ended, unless a name was freed since: the
        # thousandth swizzle of a graph would otherwise probe a thousand names.
        key = (id(parent), name)
        memo = self._name_memo.get(key)
        freed = self._names_freed.get(id(parent), 0)
        candidate = memo[0] if memo is not None and memo[1] == freed else name
        while self.lookup(parent, candidate) is not None:
            candidate = self.increment_name(candidate)
        self._name_memo[key] = (candidate, freed)
        return candidate

    def _freed(self, parent: Element | None) -> None:
        if parent is not None:
            self._names_freed[id(parent)] = self._names_freed.get(id(parent), 0) + 1

    def rename(self, el: Element, name: str) -> None:
        self._freed(el.parent)
        self._forget(el.parent)
        el.set("name", name)

    def lookup(self, parent: Element, name: str) -> Element | None:
        """``parent.child(name)``, from an index this editor keeps up to date as it adds and removes children."""
        entry = self._lookup.get(id(parent))
        if entry is None or entry[0] is not parent:
            index: dict[str, Element] = {}
            for c in parent.children:
                if isinstance(c, Element) and "name" in c.attrs:
                    index.setdefault(c.attrs["name"], c)
            entry = self._lookup[id(parent)] = (parent, index)
        return entry[1].get(name)

    def _forget(self, parent: Element | None) -> None:
        if parent is not None:
            self._lookup.pop(id(parent), None)

    # -- building ----------------------------------------------------------------------------------------------
    def new_element(self, tag: str, attrs: dict[str, str], parent: Element, line: int | None,
                    before: Element | None = None, after: Element | None = None) -> Element:
        """A new child of the right model class, placed before or after a sibling (default: at the end)."""
        el = element_class(tag, parent.tag)(tag, attrs, line)
        if before is not None and before.parent is parent:
            parent.add(el, self.index_of(before))
        elif after is not None and after.parent is parent:
            parent.add(el, self.index_of(after) + 1)
        else:
            parent.add(el)
        entry = self._lookup.get(id(parent))
        if entry is not None and entry[0] is parent and "name" in attrs:
            if attrs["name"] in entry[1]:
                self._forget(parent)  # a second child of that name: which one comes first depends on position
            else:
                entry[1][attrs["name"]] = el
        return el

    def index_of(self, el: Element) -> int:
        """Where an element sits among its parent's children, by identity: elements compare equal by content,
        so ``list.index`` would compare whole subtrees and could find a twin. Rules work through a graph in
        order, so the search starts just before where the last one in this parent ended."""
        parent = el.parent
        assert parent is not None
        kids = parent.children
        hint = self._last_index.get(id(parent), 0)
        for i in range(max(0, hint - 2), min(len(kids), hint + 16)):
            if kids[i] is el:
                self._last_index[id(parent)] = i
                return i
        i = list(map(id, kids)).index(id(el))
        self._last_index[id(parent)] = i
        return i

    def detach(self, el: Element) -> None:
        """Remove an element from its parent, by identity (``Element.remove`` goes by equality, so it would
        take out an identical twin first, and it compares whole subtrees to find it)."""
        parent = el.parent
        if parent is None:
            return
        del parent.children[self.index_of(el)]
        el.parent = None
        parent._index = None  # the name index Element.add/remove reset; the child is gone
        self._freed(parent)
        self._forget(parent)

    def add_node(self, scope: Element, category: str, name: str, type_name: str, line: int | None,
                 before: Element | None = None, after: Element | None = None) -> Node:
        node = self.new_element(category, {"name": name, "type": type_name}, scope, line, before, after)
        assert isinstance(node, Node)
        return node

    def add_input(self, owner: Element, name: str, type_name: str, value: str | None = None,
                  nodename: str | None = None, output: str | None = None) -> Input:
        attrs = {"name": name, "type": type_name}
        if value is not None:
            attrs["value"] = value
        if nodename is not None:
            attrs["nodename"] = nodename
        if output is not None:
            attrs["output"] = output
        port = self.new_element("input", attrs, owner, owner.line)
        assert isinstance(port, Input)
        return port

    def change_tag(self, el: Element, tag: str) -> Element:
        """Give an element a new tag in place (``changeChildCategory``): same attributes, children, line and
        position, and the model class the new tag calls for (``parameter`` -> ``input`` is an Input)."""
        el.tag = tag
        self.fit_classes(el)
        return el

    @staticmethod
    def fit_classes(root: Element) -> None:
        """Make an element and its descendants instances of the classes their tags now call for (an ``opgraph``
        that became a ``nodegraph`` holds nodes). Every model class below Document shares Element's slots, so
        the class is swapped in place and references the rules hold stay valid."""
        for el in root.walk():
            if isinstance(el, Document):
                continue
            cls = element_class(el.tag, el.parent.tag if el.parent is not None else None)
            if type(el) is not cls:
                el.__class__ = cls

    @staticmethod
    def set_connected_node(port: Port, node: Element) -> None:
        """Connect a port to a node (``PortElement::setConnectedNode``): any value or other binding goes."""
        port.set("nodename", node.name)
        for attr in ("value", "nodegraph", "interfacename"):
            port.remove_attr(attr)

    def copy_input(self, src: Element, src_name: str, dst: Element, dst_name: str) -> Input | None:
        """Copy an input with all its bindings to another (or the same) node (``copyInputWithBindings``)."""
        source = src.child(src_name) if isinstance(src, Node) else None
        if not isinstance(source, Input):
            return None
        dest = dst.child(dst_name)
        if not isinstance(dest, Input):
            dest = self.add_input(dst, dst_name, source.type)
        attrs = {"name": dst_name, **{k: v for k, v in source.attrs.items() if k != "name"}}
        dest.attrs.clear()
        dest.attrs.update(attrs)
        return dest

    def remove_child(self, parent: Element, name: str, kind: type[Element] = Input) -> Element | None:
        child = parent.child(name)
        if isinstance(child, kind):
            self.detach(child)
            return child
        return None

    # -- connections -------------------------------------------------------------------------------------------
    @staticmethod
    def graph_of(el: Element) -> Element:
        """The nearest enclosing nodegraph or document, the element itself included (``getAncestorOfType``)."""
        current: Element | None = el
        while current is not None:
            if isinstance(current, (NodeGraph, Document)):
                return current
            current = current.parent
        return el.document or el

    def node_in(self, scope: Element | None, name: str | None) -> Node | None:
        if scope is None or not name:
            return None
        found = self.lookup(scope, name)
        return found if isinstance(found, Node) else None

    def connected_output(self, port: Port) -> Output | None:
        """The output element a port's ``nodegraph``/``nodename`` + ``output`` names (``getConnectedOutput``)."""
        out_name = port.get("output") or ""
        scope = port.parent.parent if port.parent is not None else None
        owner: Element | None = None
        if port.get("nodegraph"):
            owner = self._named(scope, port.get("nodegraph") or "", NodeGraph)
        elif port.get("nodename"):
            owner = self._named(scope, port.get("nodename") or "", Node)
        result: Output | None = None
        if owner is not None:
            outputs = [c for c in owner.children if isinstance(c, Output)]
            if outputs:
                found = owner.child(out_name) if out_name else outputs[0]
                result = found if isinstance(found, Output) else None
        if result is None and out_name:
            found = self.lookup(self.doc, out_name)
            result = found if isinstance(found, Output) else None
        return result

    def _named(self, scope: Element | None, name: str, kind: type[Element]) -> Element | None:
        for where in (scope, self.doc):
            found = self.lookup(where, name) if where is not None else None
            if isinstance(found, kind):
                return found
        return None

    def connected_node(self, port: Port | None) -> Node | None:
        """The node upstream of a port, as ``Input::getConnectedNode`` finds it: through an interface input that
        is itself connected, a compound graph's input, or a nodegraph output; else the node ``nodename`` names."""
        for _ in range(64):  # interface inputs chain; a cycle of them must not loop forever
            if port is None:
                return None
            if isinstance(port, Input) and port.get("interfacename"):
                graph_input = self.lookup(self.graph_of(port), port.get("interfacename") or "")
                if isinstance(graph_input, Input) and (graph_input.get("nodename") or graph_input.get("nodegraph")):
                    port = graph_input
                    continue
            break
        if port is None:
            return None
        if isinstance(port, Input):
            if isinstance(port.parent, NodeGraph):
                root_node = self.node_in(self.doc, port.get("nodename"))
                if root_node is not None:
                    return root_node
            output = self.connected_output(port)
            if output is not None:
                node = self.node_in(self.graph_of(output), output.get("nodename"))
                if node is not None:
                    return node
        return self.node_in(self.graph_of(port), port.get("nodename"))

    def ports_by_nodename(self) -> dict[str, list[Port]]:
        """Every port with a ``nodename``, by that name: build once for a pass that doesn't rewire anything."""
        index: dict[str, list[Port]] = {}
        for port in self.ports():
            if port.get("nodename"):
                index.setdefault(port.attrs["nodename"], []).append(port)
        return index

    def downstream_ports(self, node: Node, index: dict[str, list[Port]] | None = None) -> list[Port]:
        """Ports anywhere in the document connected to ``node`` by name, ordered by name descending as MaterialX
        orders them. ``index`` (``ports_by_nodename``) saves a walk of the document per call."""
        candidates = (index if index is not None else self.ports_by_nodename()).get(node.name, [])
        found = [p for p in candidates if p.get("nodename") == node.name and self.connected_node(p) is node]
        return sorted(found, key=lambda p: p.name, reverse=True)
