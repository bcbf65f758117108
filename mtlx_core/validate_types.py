"""Helpers of the validator: type compatibility, value strings, version skew and the cycle search over the
dependency graph."""

from __future__ import annotations

import re

from .model import Document, Element, Input, Node, NodeDef, NodeGraph
from .resolve import Step
from .values import MtlxValueError, parse_value

# The MaterialX version the libraries we load describe. Older documents are read by MaterialX through its upgrade
# step, which renames definitions; a nodedef they name may legitimately be missing from a current library.
CURRENT_VERSION = (1, 39)
_VERSION_RE = re.compile(r"^\s*(\d+)\.(\d+)")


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
