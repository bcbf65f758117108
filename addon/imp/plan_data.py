"""What an import plan is made of (no bpy): trees, nodes, sockets and links, and the element record export reads.

plan.py makes these from a document; builder.py, layout.py and the hooks read them. The record of an element
(``element_props``) is written for every node of a document, so it is written as JSON text directly: the same
text ``json.dumps`` gives for it, without its per-call set-up (measured: about a third of the time).
"""

from __future__ import annotations

import json
import json.encoder
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ...mtlx_core.errors import Issue
from ...mtlx_core.model import Comment, Element, Input, Node, NodeGraph, Output
from ...mtlx_core.values import Value
from ...mtlx_core.write import to_string
from ..table.recipe import Recipe

GROUP_INPUT = "__group_input__"
GROUP_OUTPUT = "__group_output__"
LOCATION_SCALE = 200.0  # Blender units per MaterialX xpos/ypos unit; export divides by the same factor
MATERIAL_CATEGORIES = frozenset({"surfacematerial", "volumematerial"})
CONNECTING = ("nodename", "nodegraph", "interfacename", "output")  # the attributes that connect a port

# A JSON string literal exactly as json.dumps writes it by default (ASCII, escapes and all).
_quote = json.encoder.encode_basestring_ascii


@dataclass
class SocketPlan:
    name: str
    mtlx_type: str
    socket_type: str | None  # None: Blender can't hold this type as a socket; kept as a property
    default: Value | None = None
    attrs: dict[str, str] = field(default_factory=dict)


@dataclass
class NodePlan:
    name: str
    kind: str  # "recipe" | "group" | "placeholder" | "output"
    category: str
    recipe: Recipe | None = None
    group: str | None = None  # key of the TreePlan a group node instances
    values: dict[str, tuple[str, Value]] = field(default_factory=dict)
    location: tuple[float, float] | None = None
    props: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    # Port types of the nodedef, by name: a multi-node recipe's group interface is made from them.
    interface: tuple[dict[str, str], dict[str, str]] | None = None
    # The nodedef's defaults: a multi-node recipe's group interface starts from them (unset inputs read these).
    interface_defaults: dict[str, Value] = field(default_factory=dict)


@dataclass
class LinkPlan:
    from_node: str
    from_port: str
    to_node: str
    to_port: str


@dataclass
class TreePlan:
    key: str
    kind: str  # "group" | "material"
    name: str
    inputs: list[SocketPlan] = field(default_factory=list)
    outputs: list[SocketPlan] = field(default_factory=list)
    nodes: list[NodePlan] = field(default_factory=list)
    links: list[LinkPlan] = field(default_factory=list)
    props: dict[str, Any] = field(default_factory=dict)
    depth: int = 0


@dataclass
class ImportPlan:
    trees: list[TreePlan]
    issues: list[Issue]
    unsupported: list[dict[str, str]]

    def tree(self, key: str) -> TreePlan:
        return next(t for t in self.trees if t.key == key)


def _pairs(attrs: dict[str, str]) -> str:
    """``json.dumps(list(attrs.items()))``. Attribute values are strings (the reader makes them); anything else
    a caller may have set goes through json.dumps itself."""
    try:
        return "[" + ", ".join([f"[{_quote(k)}, {_quote(v)}]" for k, v in attrs.items()]) + "]"
    except TypeError:
        return json.dumps(list(attrs.items()))


def element_props(el: Element, name_path: str | None = None, as_read: Callable[[Element], bool] | None = None,
                  ports: dict[tuple, str] | None = None) -> dict[str, Any]:
    """What export needs back and Blender can't hold: the element's attributes in order, and the layout of its
    children in order: ports with their attributes, markers for child nodes and graphs (Blender holds those),
    comments, and any other element (tokens, backdrops, unknown kinds) as its XML. ``name_path``: the element's,
    when the caller knows it already (it costs a walk to the document otherwise). ``as_read``: ports to keep as
    their XML too (export writes those back as they were: a string output no socket holds, strings.py).
    ``ports``: a memo of port records by tag and attributes, for a caller writing many records (a document repeats
    a few port spellings, the inputs of one kind of node, thousands of times).

    Both lists are stored as JSON text (``json.dumps`` of ``[[key, value], ...]`` and ``[[kind, data], ...]``)."""
    layout: list[str] = []
    for c in el.children:
        if isinstance(c, (Input, Output)) and not (as_read is not None and as_read(c)):
            if ports is None:
                layout.append(f"[{_quote(c.tag)}, {_pairs(c.attrs)}]")
                continue
            key = (c.tag, *c.attrs.items())
            record = ports.get(key)
            if record is None:
                record = ports[key] = f"[{_quote(c.tag)}, {_pairs(c.attrs)}]"
            layout.append(record)
        elif isinstance(c, Comment):
            layout.append(f'["comment", {_quote(c.text)}]')
        elif isinstance(c, (Node, NodeGraph)):
            layout.append(f'["ref", {_quote(c.attrs.get("name", ""))}]')
        else:
            layout.append(f'["xml", {_quote(to_string(c))}]')
    return {
        "mtlx_category": el.tag,
        "mtlx_name_path": el.name_path if name_path is None else name_path,
        "mtlx_attrs": _pairs(el.attrs),
        "mtlx_children": "[" + ", ".join(layout) + "]",
    }
