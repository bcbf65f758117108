"""Helpers of the validator: type compatibility, value strings, version skew and the cycle search over the
dependency graph."""

from __future__ import annotations

import os
import re
from pathlib import Path

from .library import Library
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


def rough_match(library: Library, node: Node) -> tuple[NodeDef, list[Input]] | None:
    """MaterialX's rough match (``Node::getNodeDef`` with ``allowRoughMatch``), for a node no nodedef matches
    exactly: a nodedef of its category and output type that declares the node's inputs with their types, except
    a few it does not declare at all (a 1.38 ``space`` on ``normalmap``). Returns it with those undeclared inputs,
    which MaterialX's validate reports ("Node interface error") and which are then ignored.

    Stricter than MaterialX, which takes any nodedef of the output type: an input the nodedef declares with
    another type rules it out, and the undeclared inputs may not outnumber the declared ones (one is always
    allowed), so ``atan2`` with the 1.37 ``in1``/``in2`` or a node with thousands of unknown inputs matches
    nothing rather than a nodedef that would ignore everything it says. None also when the node names its
    nodedef explicitly."""
    if node.get("nodedef"):
        return None
    found: list[tuple[NodeDef, list[Input]]] = []
    node_type = node.type
    for nd in library.nodedefs_for(library.category_of(node)):
        outputs = library.nodedef_outputs(nd)
        if node_type == "multioutput" or (not node_type and len(outputs) > 1):
            if len(outputs) < 2:
                continue
        elif not outputs or (node_type and outputs[0].type != node_type):
            continue
        undeclared: list[Input] = []
        for inp in node.inputs():
            declared = library.nodedef_input(nd, inp.name)
            if declared is None:
                undeclared.append(inp)
            elif inp.type and declared.type != inp.type:
                break
        else:
            declared_count = len(node.inputs()) - len(undeclared)
            if undeclared and len(undeclared) <= max(1, declared_count):
                found.append((nd, undeclared))
    if not found:
        return None
    version = node.get("version")
    for nd, undeclared in found:
        if version and nd.get("version") == version:
            return nd, undeclared
    for nd, undeclared in found:
        if nd.get("isdefaultversion") == "true":
            return nd, undeclared
    return found[0]


# Companion definitions are looked for beside the document, one folder down and one folder up, within bounds:
# a document saved in a big folder must not make validation read everything there.
_COMPANION_MAX_FILES = 400
_COMPANION_MAX_BYTES = 32_000_000
_NODEDEF_NAME_RE = re.compile(r"<nodedef\b[^>]*?\bname\s*=\s*([\"'])([^\"']+)\1")


def companion_definitions(doc: Document) -> dict[str, str]:
    """Nodedef names defined by .mtlx files near a document that it does not load (beside it, in its immediate
    subfolders, in its parent folder), each mapped to the first file defining it, as a path relative to the
    document's folder. A missing nodedef found there lives in a companion library nobody told the reader about."""
    if not doc.filename:
        return {}
    try:
        folder = Path(doc.filename).resolve().parent
        files = [*sorted(folder.glob("*.mtlx")), *sorted(folder.glob("*/*.mtlx")),
                 *sorted(folder.parent.glob("*.mtlx"))]
    except OSError:
        return {}
    loaded = {os.path.normcase(str(Path(d.filename).resolve())) for d in doc.all_documents() if d.filename}
    names: dict[str, str] = {}
    budget = _COMPANION_MAX_BYTES
    for path in files[:_COMPANION_MAX_FILES]:
        if budget <= 0:
            break
        if os.path.normcase(str(path.resolve())) in loaded:
            continue
        try:
            with path.open("rb") as fh:
                data = fh.read(budget)
        except OSError:
            continue
        budget -= len(data)
        for match in _NODEDEF_NAME_RE.finditer(data.decode("utf-8", "replace")):
            names.setdefault(match.group(2), os.path.relpath(path, folder).replace(os.sep, "/"))
    return names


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
