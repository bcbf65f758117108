"""Helpers of the validator: type compatibility, value strings, version skew, memoised nodedef matching and the
cycle search over the dependency graph."""

from __future__ import annotations

import re

from .library import Library
from .model import Document, Element, Input, Node, NodeDef, NodeGraph, Output
from .resolve import Step
from .values import STRING_TYPES, VECTOR_SIZES, MtlxValueError, parse_value

# The MaterialX version the libraries we load describe. Older documents are read by MaterialX through its upgrade
# step, which renames definitions; a nodedef they name may legitimately be missing from a current library.
CURRENT_VERSION = (1, 39)
_VERSION_RE = re.compile(r"^\s*(\d+)\.(\d+)")
_SEPARATORS_RE = re.compile(r"[,\s]+")


def compatible_types(port_type: str, source_type: str) -> bool:
    """Whether a port of ``port_type`` may read a ``source_type`` value: the same type, or a string read by a
    filename port (spec, "Inputs": allowed that way round, not the other)."""
    return port_type == source_type or (port_type == "filename" and source_type == "string")


def invalid_value(type_name: str, text: str) -> str | None:
    """Why a value string does not fit its type, or None when it does (or the type carries free text)."""
    try:
        parse_value(type_name, text)
        return None
    except MtlxValueError as exc:
        reason = exc.message
    except ValueError as exc:  # int() inside array parsing raises the builtin error
        reason = str(exc)
    # MaterialX splits vector, matrix and array values on commas *and* spaces ("1 1,1" is a valid color3, and the
    # corpus has it); values.parse_value splits on commas only. Accept what MaterialX accepts.
    base = type_name[: -len("array")] if type_name.endswith("array") else type_name
    if base not in STRING_TYPES and (VECTOR_SIZES.get(base, 1) > 1 or base != type_name):
        tokens = [t for t in _SEPARATORS_RE.split(text) if t]
        try:
            parse_value(type_name, ", ".join(tokens))
            return None
        except (MtlxValueError, ValueError):
            pass
    return reason


def is_legacy_version(version: str) -> bool:
    """A document older than the current libraries (no or unreadable version: treated as current)."""
    match = _VERSION_RE.match(version or "")
    return bool(match) and (int(match.group(1)), int(match.group(2))) < CURRENT_VERSION


def describe_target(step: Step) -> str:
    """What a connection reads, for messages: "node 'n'", "output 'o' of nodegraph 'a/b'", …"""
    el = step.element
    if isinstance(el, Node):
        return f"output '{step.output}' of node '{el.name}'" if step.output else f"node '{el.name}'"
    owner = el.parent
    kind = "input" if isinstance(el, Input) else "output"
    if isinstance(owner, NodeGraph):
        return f"{kind} '{el.name}' of nodegraph '{owner.name_path}'"
    if isinstance(owner, NodeDef):
        return f"{kind} '{el.name}' of nodedef '{owner.name}'"
    if isinstance(owner, Document):
        return f"document {kind} '{el.name}'"
    return f"{kind} '{el.name}'"


class CachedLibrary:
    """A library view whose ``match`` is memoised per node signature.

    Matching scans every nodedef of a category; a document of 20,000 nodes has a few dozen distinct signatures, so
    the validator asks the library once per signature. The signature holds everything ``Library.match`` reads:
    the (namespace-qualified) category, the node's type, version and nodedef attributes, its input names and types
    and its output names. ``Library.match`` memoises too, but its key walks every ancestor for the inherited
    namespace: O(depth) per node, quadratic in a document nested 5,000 levels. Here inherited namespaces are
    memoised per element. Anything else is delegated to the wrapped library, so this stands in for it wherever a
    Library is expected (the Resolver).
    """

    def __init__(self, library: Library):
        self.library = library
        self.nodedefs = library.nodedefs
        self._matches: dict[tuple, NodeDef | None] = {}
        self._namespaces: dict[int, str | None] = {}

    def __getattr__(self, name: str) -> object:
        if name == "library":  # not set yet (copy, pickle): don't recurse
            raise AttributeError(name)
        return getattr(self.library, name)

    def nodedefs_for(self, category: str) -> list[NodeDef]:
        return self.library.nodedefs_for(category)

    def category_of(self, node: Node) -> str:
        """As ``Library.category_of``, with the inherited namespace memoised."""
        tag = node.tag
        if ":" in tag or node.parent is None:
            return tag
        ns = self._namespace(node.parent)
        if ns and self.library.nodedefs_for(f"{ns}:{tag}"):
            return f"{ns}:{tag}"
        return tag

    def match(self, node: Node) -> NodeDef | None:
        attrs = node.attrs
        inputs = tuple((c.attrs.get("name"), c.attrs.get("type")) for c in node.children if isinstance(c, Input))
        outputs = tuple(c.attrs.get("name") for c in node.children if isinstance(c, Output))
        key = (self.category_of(node), attrs.get("type"), attrs.get("version"), attrs.get("nodedef"), inputs, outputs)
        try:
            return self._matches[key]
        except KeyError:
            found = self._matches[key] = self.library.match(node)
            return found

    def _namespace(self, el: Element) -> str | None:
        """The inherited ``namespace`` of an element; every element passed on the way up is memoised too."""
        memo = self._namespaces
        passed: list[int] = []
        current: Element | None = el
        ns: str | None = None
        while current is not None:
            key = id(current)
            if key in memo:
                ns = memo[key]
                break
            passed.append(key)
            ns = current.attrs.get("namespace")
            if ns is not None:
                break
            current = current.parent
        for key in passed:
            memo[key] = ns
        return ns


# -- cycles -----------------------------------------------------------------------------------------------------
def strongly_connected(edges: list[list[int]]) -> list[list[int]]:
    """The components of a directed graph that hold a cycle (several vertices, or one with a self-loop).

    Tarjan's algorithm with an explicit stack: linear, and no recursion however long the dependency chains.
    """
    n = len(edges)
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    found: list[list[int]] = []
    counter = 0
    for root in range(n):
        if index[root] != -1:
            continue
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        work = [(root, 0)]
        while work:
            v, i = work[-1]
            successors = edges[v]
            if i < len(successors):
                work[-1] = (v, i + 1)
                w = successors[i]
                if index[w] == -1:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, 0))
                elif on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
                continue
            work.pop()
            if work and low[v] < low[work[-1][0]]:
                low[work[-1][0]] = low[v]
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1 or v in successors:
                    found.append(component)
    return found


def cycle_through(start: int, members: set[int], edges: list[list[int]]) -> list[int]:
    """A shortest cycle from ``start`` back to itself inside one strongly connected component (breadth first)."""
    parent: dict[int, int] = {start: start}
    queue = [start]
    for u in queue:  # the list grows while it is read: a queue without deque's overhead
        for w in edges[u]:
            if w == start:
                path = [u]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if w in members and w not in parent:
                parent[w] = u
                queue.append(w)
    return [start, start]  # unreachable for a real component; keeps the caller total


def format_cycle(path: list[Element], limit: int = 12) -> str:
    """``cycle: a -> b -> a``, each element reading the next; long cycles keep their ends."""
    names = [el.name_path or el.tag for el in (path if len(path) <= limit else path[: limit - 2])]
    if len(path) > limit:
        names += [f"... {len(path) - limit + 1} more ...", path[-1].name_path]
    return "cycle: " + " -> ".join(names)
