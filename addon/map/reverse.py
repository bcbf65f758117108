"""The mapping table read backwards: which MaterialX node a native Blender node is, when it never was one.

Every one-node recipe of the table is indexed by its Blender node type and RNA properties; a native node
matches the recipes whose properties it has, and the nodedef whose port types best fit its sockets wins. The
record returned looks like what the importer stores on a node (``mtlx_category``, ``mtlx_nodedef``,
``mtlx_attrs``), so unmap treats both alike. Material Output is the ``surfacematerial``.
"""

from __future__ import annotations

import json
from typing import Any

from ...mtlx_core.library import Library
from ...mtlx_core.model import NodeDef
from ..gather import GNode
from .recipe import Recipe, port_types, recipe_for
from .types import MTLX_TYPE_OF_SOCKET

_INDEX: dict[int, dict[str, list[tuple[NodeDef, Recipe]]]] = {}


def _index(library: Library) -> dict[str, list[tuple[NodeDef, Recipe]]]:
    index = _INDEX.get(id(library))
    if index is None:
        index = {}
        for nd in library.nodedefs.values():
            try:
                recipe = recipe_for(nd)
            except (KeyError, ValueError, TypeError):
                continue  # an entry that can't build this variant simply doesn't map it
            if recipe is not None and recipe.is_single:
                index.setdefault(recipe.nodes[0].bl_idname, []).append((nd, recipe))
        _INDEX[id(library)] = index
    return index


def _score(node: GNode, nd: NodeDef, recipe: Recipe) -> int:
    """How well a nodedef's port types fit a node's sockets (linked sockets count double)."""
    ins, outs = port_types(nd)
    score = 0
    # Blender's vector sockets carry colours and vectors alike, so what counts is what the links carry: a
    # linked input should take the type it reads, a linked output the type it feeds. Unlinked sockets only
    # break ties.
    for name, refs in recipe.inputs.items():
        sock = node.input(refs[0][1])
        if sock is not None and ins.get(name) == MTLX_TYPE_OF_SOCKET.get(sock.from_kind or sock.kind):
            score += 4 if sock.links else 1
    for name, ref in recipe.outputs.items():
        sock = node.output(ref[1])
        if sock is not None and outs.get(name) == MTLX_TYPE_OF_SOCKET.get(sock.from_kind or sock.kind):
            score += 4 if sock.from_kind else 1
    return score


def reverse_node(node: GNode, library: Library, surface: str = "open_pbr") -> dict[str, Any] | None:
    """A MaterialX record for a native Blender node, or None when nothing in the table maps it."""
    if node.bl_idname == "ShaderNodeOutputMaterial":
        nd = library.nodedefs.get("ND_surfacematerial")
        return _record("surfacematerial", nd, node.name, "material")
    best: tuple[int, NodeDef] | None = None
    for nd, recipe in _index(library).get(node.bl_idname, []):
        spec = recipe.nodes[0]
        if any(node.props.get(k) != v for k, v in spec.props.items()):
            continue
        score = _score(node, nd, recipe)
        if best is None or score > best[0]:
            best = (score, nd)
    if best is None:
        return None
    nd = best[1]
    outputs = nd.outputs()
    return _record(nd.node, nd, node.name, "multioutput" if len(outputs) > 1 else outputs[0].type)


def _record(category: str, nd: NodeDef | None, name: str, node_type: str) -> dict[str, Any]:
    return {
        "mtlx_category": category,
        "mtlx_nodedef": nd.name if nd is not None else "",
        "mtlx_attrs": json.dumps([["name", name], ["type", node_type]]),
        "mtlx_children": "[]",
    }
