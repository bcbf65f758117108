"""Blender's Generated texture coordinates on the way out, as the object-space position they are made from.

Cycles computes Generated from the mesh's texture space: ``(P_object - location) / size / 2 + 1/2`` per axis
(measured: on a plane with a manual texture space the Texture Coordinate node's Generated output equals that
within float precision), and the procedural textures (Noise, Voronoi, Wave, Magic, Gradient, Checker, Brick,
Gabor) read it when their Vector input is unlinked (measured: linking Generated changes none of their renders).
MaterialX has no texture space, but it has ``position`` in object space. So where the exported materials' users
tell the texture space, this pass rewrites the gathered trees before anything maps them: each use of Generated
becomes Texture Coordinate's Object output through a Vector Math Multiply Add with that space's scale and
offset, and an unlinked Vector of those textures is linked to one. The reverse table then writes it as
``position`` * scale + offset, exactly, with nothing to special-case.

Exact for the objects whose texture space it was made from: one per tree is written, so a material (or a group
shared by materials) whose users' spaces differ is exported for the first and warned about. Generated follows
the undeformed mesh, ``position`` the deformed one: an object with modifiers or shape keys is warned about.
Without users (a node group exported alone, a material no object uses) nothing is rewritten, and Generated is
lost with its reason as before.
"""

from __future__ import annotations

from collections.abc import Callable

from .records import GNode, GSocket, GTree, Trees, fresh_name

Space = tuple[tuple[float, float, float], tuple[float, float, float]]  # texture space location, size

# The textures whose unlinked Vector reads Generated (measured in Cycles, see above).
READ_GENERATED = frozenset({"ShaderNodeTexNoise", "ShaderNodeTexVoronoi", "ShaderNodeTexWave", "ShaderNodeTexMagic",
                            "ShaderNodeTexGradient", "ShaderNodeTexChecker", "ShaderNodeTexBrick",
                            "ShaderNodeTexGabor"})
TEXCOORD = "ShaderNodeTexCoord"
_TEXCOORD_OUTPUTS = ("Generated", "Normal", "UV", "Object", "Camera", "Window", "Reflection")


def rewrite_generated(trees: Trees, spaces_of: Callable[[], tuple[dict[str, list[Space]], list[str]]]
                      ) -> list[str]:
    """Replace Generated coordinates in ``trees`` by object-space position with the texture space of the trees'
    materials, in place; the warnings. ``spaces_of()`` gives the spaces by material and the deformed-user
    warnings (gather_spaces.texture_spaces: a walk over the file's objects, so it is asked only when some tree
    reads Generated). Trees with no known space are left as they are."""
    if not any(_reads_generated(tree) for tree in trees.values()):
        return []
    spaces, deformed = spaces_of()
    warnings: list[str] = []
    rewritten = False
    for key, space_list in _tree_spaces(trees, spaces).items():
        tree = trees[key]
        if not space_list or not _reads_generated(tree):
            continue
        if len(space_list) > 1:
            warnings.append(f"{tree.where()}: its users' texture spaces differ; Generated coordinates are written "
                            f"for the first (location {_fmt(space_list[0][0])}, size {_fmt(space_list[0][1])})")
        _rewrite(tree, space_list[0])
        rewritten = True
    return warnings + deformed if rewritten else warnings


def _tree_spaces(trees: Trees, spaces: dict[str, list[Space]]) -> dict[str, list[Space]]:
    """Each tree's texture spaces: a material's own, a group's those of every material reaching it."""
    found: dict[str, list[Space]] = {key: [] for key in trees}

    def visit(key: str, space_list: list[Space], path: tuple[str, ...]) -> None:
        for space in space_list:
            if space not in found[key]:
                found[key].append(space)
        for node in trees[key].nodes:
            if node.group in trees and node.group not in path:
                visit(node.group, space_list, (*path, node.group))

    for key, tree in trees.items():
        if tree.kind == "material":
            visit(key, spaces.get(key.split(":", 1)[1], []), (key,))
    return found


def _reads_generated(tree: GTree) -> bool:
    return any(_generated_links(tree)) or any(_unlinked_vector(n) for n in tree.nodes)


def _generated_links(tree: GTree):
    for node in tree.nodes:
        for sock in node.inputs:
            for i, (src, ident) in enumerate(sock.links):
                source = tree.node(src)
                if ident == "Generated" and source is not None and source.bl_idname == TEXCOORD:
                    yield sock, i, source


def _unlinked_vector(node: GNode) -> GSocket | None:
    if node.bl_idname not in READ_GENERATED:
        return None
    sock = node.input("Vector")
    return sock if sock is not None and sock.enabled and not sock.links else None


def _rewrite(tree: GTree, space: Space) -> None:
    location, size = space
    # Generated = P / (2 size) + (1/2 - location / (2 size)); a zero size (only a manual texture space has
    # one: Blender makes an automatic one's flat axis 1) is taken as 1
    scale = tuple(0.5 / s if s else 0.5 for s in size)
    offset = tuple(0.5 - loc * k for loc, k in zip(location, scale, strict=True))
    taken = {n.name for n in tree.nodes}
    made: dict[str, str] = {}  # Texture Coordinate node -> its Multiply Add

    def generated_of(coord: GNode) -> str:
        if coord.name not in made:
            obj = coord.output("Object")
            obj.from_kind = obj.from_kind or "VECTOR"
            name = fresh_name(f"{coord.name}_generated", taken)
            tree.nodes.append(_multiply_add(name, coord, scale, offset))
            made[coord.name] = name
        return made[coord.name]

    for sock, i, coord in list(_generated_links(tree)):
        sock.links[i] = (generated_of(coord), "Vector")
    for node in [n for n in tree.nodes if n.bl_idname == TEXCOORD]:
        gen = node.output("Generated")
        if gen is not None and node.name in made:
            gen.from_kind = ""  # nothing reads it any more
    shared: GNode | None = None
    for node in list(tree.nodes):
        sock = _unlinked_vector(node)
        if sock is None:
            continue
        if shared is None:
            shared = _texcoord(fresh_name("Generated", taken), node.location)
            tree.nodes.append(shared)
        sock.links, sock.from_kind = [(generated_of(shared), "Vector")], "VECTOR"


def _multiply_add(name: str, coord: GNode, scale, offset) -> GNode:
    """Vector Math Multiply Add: Object * scale + offset (the sockets as gathered from Blender)."""
    return GNode(name, "ShaderNodeVectorMath", label="Generated", location=coord.location,
                 props={"operation": "MULTIPLY_ADD"},
                 inputs=[GSocket("Vector", "Vector", "VECTOR", (0.0, 0.0, 0.0), True, [(coord.name, "Object")],
                                 "VECTOR"),
                         GSocket("Vector_001", "Vector", "VECTOR", scale),
                         GSocket("Vector_002", "Vector", "VECTOR", offset),
                         GSocket("Scale", "Scale", "VALUE", 1.0, False)],
                 outputs=[GSocket("Vector", "Vector", "VECTOR", from_kind="VECTOR"),
                          GSocket("Value", "Value", "VALUE", enabled=False)])


def _texcoord(name: str, location: tuple[float, float]) -> GNode:
    return GNode(name, TEXCOORD, location=(location[0] - 200.0, location[1]),
                 props={"object": None, "from_instancer": False},
                 outputs=[GSocket(o, o, "VECTOR") for o in _TEXCOORD_OUTPUTS])


def _fmt(v: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{c:g}" for c in v) + ")"
