"""The bake fallback's plan, on the gathered records (no bpy): which outputs to bake, and the records in their place.

A node is lost when the reverse table has no expansion for it (natives.expand_natives then drops its links and
unmap reports it). With the export's ``bake`` option, ``find_targets`` walks each material upstream from its
Material Output, into nested groups through their Group Output and back out through their Group Input, and stops
at the first lost node on every path: those outputs are baked (bake_cycles.py), so the most downstream lost node
of a chain covers the lost nodes above it (a lost shader, which no image holds, is walked through).
``substitute`` then puts an Image Texture reading the baked file through the default UV map where the lost node
was, before the natives pass, which writes it like any Image Texture (``image`` with a ``texcoord`` input). The
nodes that fed only the baked one go with it.

Per use: the groups on the way down to a baked node are copied for each path of group nodes from a material to
it, so two materials, or two group nodes, using one group each get their own bake and their own nested nodegraph.
The original group stays for a node group exported on its own, whose lost nodes stay lost: with no material
there is no object to bake over.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from ..table.reverse import expansion
from .natives import is_native
from .records import GNode, GSocket, GTree, Trees, fresh_name
from .unmap import GROUP_IN, GROUP_OUT

MATERIAL_OUT = "ShaderNodeOutputMaterial"
BAKEABLE = frozenset({"VALUE", "RGBA", "VECTOR"})  # socket kinds an image holds (a shader is not a value)
# Nodes whose value Cycles estimates by tracing rays: one sample per texel would bake their noise.
NOISY = frozenset({"ShaderNodeAmbientOcclusion", "ShaderNodeBevel"})
NOISY_SAMPLES = 64
_STRUCTURE = frozenset({GROUP_IN, GROUP_OUT, "NodeFrame", MATERIAL_OUT})  # never dropped with a baked node
_FILE_PART = re.compile(r"[^A-Za-z0-9_.-]+")
MAX_FILE_STEM = 200  # file names hold 255 bytes: room for a counter and ".exr"

Frames = tuple[tuple[str, str], ...]  # (tree key, group node name) for each group node from a material's tree down


@dataclass(frozen=True)
class Target:
    """One linked output of one lost node, in one use of it by a material."""

    material: str
    frames: Frames
    tree: str  # key of the gathered tree holding the node
    node: str
    socket: str  # output identifier
    kind: str  # VALUE | RGBA | VECTOR

    @property
    def where(self) -> str:
        """The use's path: the material, the group nodes down to the node, the node."""
        return "/".join((self.material, *(g for _k, g in self.frames), self.node))


@dataclass
class Baked:
    target: Target
    file: str  # absolute path of the image written
    colorspace: str  # the Blender colour space it is read in: Non-Color for data, the working space for colours


def is_lost(node: GNode, tree: GTree, library, surface: str) -> bool:
    """A native node the natives pass can't write: no expansion (the same test natives.expand_natives makes; the
    tree types a shader node's closure)."""
    return is_native(node) and expansion(node, library, surface, tree) is None


def find_targets(trees: Trees, material: str, lost: Callable[[GNode, GTree], bool], nested: Callable[[GNode], bool]
                 ) -> tuple[list[Target], list[str]]:
    """The lost outputs the material's output reads, and a warning for each lost output that can't be baked.

    ``nested``: whether a group node is a nested graph to walk into (Unmapper.is_nested_graph); other group
    nodes are MaterialX nodes, whose inputs are walked like any node's."""
    root = f"material:{material}"
    start = [n for n in trees[root].nodes if n.bl_idname == MATERIAL_OUT]
    work: list[tuple[Frames, str, tuple[str, str]]] = [((), root, link) for n in start for link in _links(n)]
    seen: set[tuple] = set()
    verdicts: dict[int, bool] = {}  # id(node) -> lost (a node is met once per link into it)
    found: dict[Target, None] = {}  # in the order met
    unbakeable: list[str] = []
    while work:
        frames, key, (name, ident) = work.pop()
        node = trees[key].node(name)
        if node is None:
            continue
        # A group node's outputs lead to different nodes inside, a lost node's outputs are baked one by one.
        lost_here = verdicts.get(id(node))
        if lost_here is None:
            lost_here = verdicts[id(node)] = lost(node, trees[key])
        per_output = lost_here or node.bl_idname in ("ShaderNodeGroup", GROUP_IN)
        mark = (frames, key, name, ident if per_output else "")
        if mark in seen:
            continue
        seen.add(mark)
        if node.bl_idname == GROUP_IN:
            if frames:  # back out to the group node using this tree
                parent, group_node = frames[-1][0], trees[frames[-1][0]].node(frames[-1][1])
                sock = group_node.input(ident) if group_node is not None else None
                work += [(frames[:-1], parent, link) for link in (sock.links if sock and sock.enabled else [])]
        elif nested(node):
            out = next((n for n in trees[node.group].nodes if n.bl_idname == GROUP_OUT), None)
            sock = out.input(ident) if out is not None else None
            work += [((*frames, (key, name)), node.group, link) for link in (sock.links if sock else [])]
        elif lost_here:
            out = node.output(ident)
            target = Target(material, frames, key, name, ident, out.kind if out is not None else "")
            if target.kind in BAKEABLE:
                found[target] = None
            else:  # what feeds it is still baked where it can be (it may be written around this node)
                unbakeable.append(f"{target.where}: its output '{out.name if out else ident}' "
                                  f"({(target.kind or 'missing').lower()}) is not a colour, vector or float an "
                                  "image can hold; not baked")
                work += [(frames, key, link) for link in _links(node)]
        else:
            work += [(frames, key, link) for link in _links(node)]
    return list(found), unbakeable


def _links(node: GNode) -> list[tuple[str, str]]:
    return [link for s in node.inputs if s.enabled for link in s.links]


def samples_for(trees: Trees, target: Target, wanted: int) -> int:
    """Cycles samples per texel: ``wanted``, or when 0, one (it lands on the texel centre: exact for a
    deterministic value) unless a tree on the way down holds a ray-traced node (AO, Bevel)."""
    if wanted > 0:
        return wanted
    keys = [k for k, _g in target.frames] + [target.tree]
    return NOISY_SAMPLES if any(n.bl_idname in NOISY for k in keys for n in trees[k].nodes) else 1


def uses_script(trees: Trees, root: str) -> bool:
    """Whether a Script node is in the tree or a group it uses (then Cycles must bake with OSL)."""
    return any(n.bl_idname == "ShaderNodeScript" for t in _walk(trees, [root]) for n in t.nodes)


def _walk(trees: Trees, roots: Iterable[str], into: Callable[[GNode], bool] = lambda n: True) -> Iterator[GTree]:
    """The trees ``roots`` name and those their group nodes use (each once), entering group nodes ``into`` says."""
    work, seen = list(roots), set()
    while work:
        key = work.pop()
        if key in seen or key not in trees:
            continue
        seen.add(key)
        yield trees[key]
        work += [n.group for n in trees[key].nodes if n.group and into(n)]


def output_name(trees: Trees, target: Target) -> str:
    out = trees[target.tree].node(target.node).output(target.socket)
    return out.name if out is not None else target.socket


def standalone_lines(trees: Trees, groups: Iterable[str], lost: Callable[[GNode, GTree], bool],
                     nested: Callable[[GNode], bool]) -> list[str]:
    """A warning for each node group exported on its own that holds lost nodes (in it or a group nested in it):
    they stay lost there, as there is no object to bake over."""
    lines = []
    for root in groups:
        found = [f"'{t.name}/{n.name}'" for t in _walk(trees, [root], nested) for n in t.nodes
                 if not nested(n) and lost(n, t)]
        if found:
            lines.append(f"node group '{root}' exported on its own keeps {', '.join(found)} lost: a bake needs a "
                         "material on an object (the uses in exported materials are baked)")
    return lines


def baked_lines(baked: list[Baked], dropped: dict[tuple, list[str]], how: dict[str, str]) -> list[str]:
    """A warning per baked node: its use, the files, how it was baked, and the nodes baked with it."""
    lines = []
    for (material, frames, node), also in dropped.items():
        files = ", ".join(os.path.basename(b.file) for b in baked
                          if (b.target.material, b.target.frames, b.target.node) == (material, frames, node))
        where = "/".join((material, *(g for _k, g in frames), node))
        with_it = f"; baked with it, as they fed only it: {', '.join(also)}" if also else ""
        lines.append(f"{where}: no MaterialX equivalent; baked with Cycles to {files} ({how[material]}){with_it}")
    return lines


def bake_file(document: str, target: Target, socket_name: str, taken: set[str]) -> str:
    """The image's path: beside the document, named after it and the use (``doc_Material_Group_Node_Output.exr``)."""
    folder, stem = os.path.split(os.path.abspath(document))
    parts = [os.path.splitext(stem)[0], target.material, *(g for _k, g in target.frames), target.node, socket_name]
    base = "_".join(_FILE_PART.sub("_", p).strip("_") or "_" for p in parts)[:MAX_FILE_STEM]
    name, i = f"{base}.exr", 1
    while name.lower() in taken:
        name, i = f"{base}_{i}.exr", i + 1
    taken.add(name.lower())
    return os.path.join(folder, name)


# -- the records in place of the baked nodes ---------------------------------------------------------------------
def substitute(trees: Trees, baked: list[Baked], roots: Iterable[str]) -> tuple[dict[tuple, list[str]], list[str]]:
    """Put an Image Texture for each baked output where its node was, in a copy of every group on the way down
    per use; drop what fed only the baked nodes and the trees no root reaches any more. Returns, per baked node
    (material, frames, node), the names of the nodes dropped with it, and a line per group exported once per use.
    A baked use's top-level group node keeps its name here; the passes then give it one no other material's node
    has (scope.separate_top_level)."""
    memo: dict[Frames, str] = {}
    per_node: dict[tuple, list[Baked]] = {}
    for b in baked:
        t = b.target
        per_node.setdefault((t.material, t.frames, t.node), []).append(b)
    dropped: dict[tuple, list[str]] = {}
    for (material, frames, name), items in per_node.items():
        key = _use_tree(trees, f"material:{material}", frames, memo) if frames else items[0].target.tree
        dropped[(material, frames, name)] = _replace(trees[key], name, items)
    copies: dict[str, int] = {}
    for key in memo.values():
        copies[trees[key].name] = copies.get(trees[key].name, 0) + 1
    lines = [f"group '{g}' holds a baked node and is used {n} times: each use is exported as its own nodegraph "
             "with its own bake" for g, n in copies.items() if n > 1]
    _keep_reachable(trees, roots)
    return dropped, lines


def _use_tree(trees: Trees, root: str, frames: Frames, memo: dict[Frames, str]) -> str:
    """The key of this use's copy of the tree at the end of ``frames``, copying the groups on the way once per
    use prefix and pointing each copy's group node at the next copy."""
    key = root
    for i, (_parent, group_node) in enumerate(frames):
        prefix = frames[: i + 1]
        if prefix not in memo:
            node = trees[key].node(group_node)
            new = f"{node.group}@{'/'.join([root, *(g for _k, g in prefix)])}"
            trees[new] = copy.deepcopy(trees[node.group])
            node.group = new
            memo[prefix] = new
        key = memo[prefix]
    return key


def _replace(tree: GTree, name: str, items: list[Baked]) -> list[str]:
    """Replace node ``name`` by Image Textures reading its baked outputs (a float through Separate Color's red,
    exactly the value baked into all three channels); returns the nodes dropped with it."""
    node = tree.node(name)
    before = _live(tree)
    taken = {n.name for n in tree.nodes} - {name}
    uv = GNode(fresh_name(f"{name}_uv", taken), "ShaderNodeUVMap", location=node.location, props={"uv_map": ""},
               outputs=[GSocket("UV", "UV", "VECTOR", from_kind="VECTOR")])
    new, rewire = [uv], {}
    for b in items:
        out = node.output(b.target.socket)
        img_name = fresh_name(name if len(items) == 1 else f"{name}_{out.name}", taken)
        vector = b.target.kind == "VECTOR"
        img = GNode(img_name, "ShaderNodeTexImage", label=node.label, location=node.location,
                    props={"interpolation": "Linear", "extension": "EXTEND", "projection": "FLAT"},
                    image={"filepath": b.file, "abspath": b.file, "colorspace": b.colorspace, "source": "FILE"},
                    inputs=[GSocket("Vector", "Vector", "VECTOR", None, True, [(uv.name, "UV")], "VECTOR")],
                    outputs=[GSocket("Color", "Color", "VECTOR" if vector else "RGBA",
                                     from_kind="VECTOR" if vector else out.from_kind or "RGBA"),
                             GSocket("Alpha", "Alpha", "VALUE")])
        new.append(img)
        rewire[(name, out.identifier)] = (img_name, "Color")
        if b.target.kind == "VALUE":
            red = GNode(fresh_name(f"{img_name}_red", taken), "ShaderNodeSeparateColor", location=node.location,
                        props={"mode": "RGB"},
                        inputs=[GSocket("Color", "Color", "RGBA", None, True, [(img_name, "Color")], "RGBA")],
                        outputs=[GSocket("Red", "Red", "VALUE", from_kind=out.from_kind),
                                 GSocket("Green", "Green", "VALUE"), GSocket("Blue", "Blue", "VALUE")])
            new.append(red)
            img.outputs[0].from_kind = "RGBA"
            rewire[(name, out.identifier)] = (red.name, "Red")
    for n in tree.nodes:
        for s in n.inputs:
            s.links = [rewire.get(link, link) for link in s.links if link[0] != name or link in rewire]
    tree.nodes[:] = [n for n in tree.nodes if n is not node] + new
    gone = before - _live(tree) - {name}
    drop = [n.name for n in tree.nodes if n.name in gone and n.bl_idname not in _STRUCTURE]
    tree.nodes[:] = [n for n in tree.nodes if n.name not in drop]
    return drop


def _live(tree: GTree) -> set[str]:
    """Names of the nodes the tree's outputs read (Group Output, Material Output), within the tree."""
    work = [n.name for n in tree.nodes if n.bl_idname in (GROUP_OUT, MATERIAL_OUT)]
    seen: set[str] = set()
    while work:
        name = work.pop()
        node = tree.node(name) if name not in seen else None
        if node is None:
            continue
        seen.add(name)
        work += [link[0] for link in _links(node)]
    return seen


def _keep_reachable(trees: Trees, roots: Iterable[str]) -> None:
    """Drop trees nothing exported reaches (a group every use of which now has its own copy)."""
    live = {id(t) for t in _walk(trees, roots)}
    for key in [k for k, t in trees.items() if id(t) not in live]:
        del trees[key]
