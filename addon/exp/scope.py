"""Names in the document scope, which every material's tree shares (no bpy).

Each material's group nodes become top-level nodegraphs and its other nodes document-level nodes, so a name one
material uses can't be used by another for something else: the writer keeps the first element of a name and
drops the second (pipeline._put). ``separate_top_level`` renames a material's group node whose name another
material already gives a node, unless that node is the same use (a group node of the same group with the same
inputs: written once and shared); a baked use's group is a copy of its own (bake.substitute), so it is always
renamed.
"""

from __future__ import annotations

import json

from ..table.tint import GENERATED_MARK as TINT_MARK
from ..table.tint import SOURCE_PROP as TINT_SOURCE
from .records import GNode, GTree, Trees, fresh_name
from .unmap import mtlx_name, valid_name


def separate_top_level(trees: Trees) -> list[tuple[str, str]]:
    """Rename the group nodes of material trees whose MaterialX name a node of an earlier material has (other
    than the same use); returns (material/node, new name) for each."""
    seen: dict[str, tuple[GTree, GNode]] = {}  # name -> the first material's node of that name, and its tree
    materials = [t for t in trees.values() if t.kind == "material"]
    taken = {mtlx_name(n) for t in materials for n in t.nodes}
    renamed = []
    for tree in materials:
        mine: dict[str, tuple[GTree, GNode]] = {}
        for node in tree.nodes:
            name = mtlx_name(node)
            first = seen.get(name)
            if node.bl_idname == "ShaderNodeGroup" and first is not None and not _same_use(*first, tree, node):
                new = fresh_name(f"{name}_{valid_name(tree.name)}", taken)
                renamed.append((f"{tree.name}/{node.name}", new))
                rename_node(tree, node, new)
                name = new
            mine.setdefault(name, (tree, node))
        for name, use in mine.items():
            seen.setdefault(name, use)
    return renamed


def _same_use(tree_a: GTree, a: GNode, tree_b: GTree, b: GNode) -> bool:
    return (a.bl_idname == b.bl_idname == "ShaderNodeGroup" and a.group == b.group and a.custom == b.custom
            and _inputs(tree_a, a) == _inputs(tree_b, b))


def _inputs(tree: GTree, node: GNode) -> list[tuple]:
    """A node's inputs as (identifier, value, links), an input a closure tint was pushed into (imp/tint.py) as it
    was before: the same node tinted in one material and not in another is still one use."""
    out = []
    for s in node.inputs:
        value, links, hops = s.value, s.links, 0
        while links and hops <= len(tree.nodes):
            src = tree.node(links[0][0])
            held = src.input(src.custom.get(TINT_SOURCE, "")) if src is not None and \
                src.custom.get("mtlx_generated") == TINT_MARK else None
            if held is None:
                break
            value, links, hops = held.value, held.links, hops + 1
        value = value if not links else s.value
        # A colour socket holds RGBA, the generated multiply's Vector socket three floats: compare the three.
        out.append((s.identifier, value[:3] if isinstance(value, tuple) and len(value) == 4 else value, links))
    return out


def rename_node(tree: GTree, node: GNode, new: str) -> None:
    """Rename a gathered node and the links from it; an imported node keeps the name it was read with in its
    record, which changes too."""
    old = node.name
    node.name = new
    if node.custom.get("mtlx_attrs"):
        attrs = [[k, new if k == "name" else v] for k, v in json.loads(node.custom["mtlx_attrs"])]
        node.custom["mtlx_attrs"] = json.dumps(attrs)
    for n in tree.nodes:
        for s in n.inputs:
            s.links = [(new, ident) if src == old else (src, ident) for src, ident in s.links]
