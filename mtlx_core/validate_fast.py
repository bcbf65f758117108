"""The validator's one-pass checks of the two commonest elements: a node, and a node's input.

A large document is nearly all nodes and their inputs, and nearly every one of them is fine: a valid name, one
binding (a value, ``interfacename`` naming an input of the enclosing graph, or ``nodename`` naming a sibling node),
and types that agree. For those, the general checks in ``validate.py`` amount to a dozen calls through the
Resolver and the port checks; here the same facts are read straight from the scope's name table
(``Element.child``), in one function per element.

These functions only ever confirm: each returns True when the element is certainly fine, having recorded exactly
what the general checks would record (the dependency edge and the interface input it uses, in the same order), and
False, having recorded nothing, as soon as anything is unusual. The general checks then look at the element from
scratch and word whatever is wrong, so no message, line or order depends on this module.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from .model import Input, Node, NodeGraph
from .validate_types import compatible_types

if TYPE_CHECKING:
    from .validate import _Validator

# Attributes that bind a node input; exactly one of them (and no ``output``) is the common case.
_NOT_WITH_VALUE = frozenset({"interfacename", "nodegraph", "nodename", "output"})
_NOT_WITH_INTERFACE = frozenset({"value", "nodegraph", "nodename", "output"})
_NOT_WITH_NODENAME = frozenset({"value", "nodegraph", "interfacename", "output"})
# MaterialX's isValidName: letters, digits, '_' and ':' (the namespace separator). Names that pass are remembered
# in the validator's valid_names, by the general check and here alike.
VALID_NAME_RE = re.compile(r"^[A-Za-z0-9_:]+$")


def _valid_name(v: _Validator, name: str | None) -> bool:
    if name in v.valid_names:
        return True
    if name is None or not VALID_NAME_RE.match(name):
        return False
    v.valid_names.add(name)
    return True


def fast_node(v: _Validator, node: Node) -> bool:
    """A node with a valid, unique name and a type that matches a nodedef (or no library to match against)."""
    attrs = node.attrs
    name = attrs.get("name")
    parent = node.parent
    if not attrs.get("type") or not _valid_name(v, name) or parent is None or parent.child(name) is not node:
        return False
    if not v.has_library:
        return True
    return "nodedef" not in attrs and v.match(node) is not None


def fast_node_input(v: _Validator, port: Input) -> bool:
    """An input of a node with a valid, unique name, a type and one binding that resolves and agrees."""
    owner = port.parent
    if owner.__class__ is not Node:
        return False
    attrs = port.attrs
    name = attrs.get("name")
    port_type = attrs.get("type")
    if not port_type or not _valid_name(v, name) or owner.child(name) is not port:
        return False
    if "value" in attrs:
        if not attrs.keys().isdisjoint(_NOT_WITH_VALUE):
            return False
        # None: known good; a problem, or "?" for a value not seen yet, goes to the general check.
        return v.value_problems.get((port_type, attrs["value"]), "?") is None
    if "interfacename" in attrs:
        if not attrs.keys().isdisjoint(_NOT_WITH_INTERFACE):
            return False
        graph = owner.parent
        if graph.__class__ is not NodeGraph:
            return False
        target = graph.child(attrs["interfacename"])
        if target.__class__ is not Input:
            return False
        source_type = target.attrs.get("type")
        if not _agrees(port_type, source_type, attrs):
            return False
        v.used_inputs.add(id(target))
    elif "nodename" in attrs:
        if not attrs.keys().isdisjoint(_NOT_WITH_NODENAME):
            return False
        scope = owner.parent
        target = scope.child(attrs["nodename"]) if scope is not None else None
        if target.__class__ is not Node:
            return False
        source_type = target.attrs.get("type")
        # A multi-output node read without output= has no one type to compare (as in the general check).
        if source_type != "multioutput" and not _agrees(port_type, source_type, attrs):
            return False
    else:
        return False
    # The dependency edge, as _Validator._add_edge adds it: the owner's vertex first, then the target's.
    vertex, elements, edges = v.vertex, v.elements, v.edges
    s = vertex.get(id(owner))
    if s is None:
        s = vertex[id(owner)] = len(elements)
        elements.append(owner)
        edges.append([])
    t = vertex.get(id(target))
    if t is None:
        t = vertex[id(target)] = len(elements)
        elements.append(target)
        edges.append([])
    edges[s].append(t)
    return True


def _agrees(port_type: str, source_type: str | None, attrs: dict[str, str]) -> bool:
    """The general check's type rule: a source without a type has none to compare, and 'channels' (the 1.37/1.38
    swizzle) changes the type legally."""
    return (port_type == source_type or not source_type or "channels" in attrs
            or compatible_types(port_type, source_type))
