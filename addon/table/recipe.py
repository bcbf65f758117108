"""The declarative table: one Entry per MaterialX category, turning a nodedef into a Blender recipe.

A Recipe is a tiny template graph of native Blender nodes: which nodes (with which RNA properties and fixed
input values), how they link to each other, which Blender input sockets each MaterialX input feeds, and which
Blender output socket each MaterialX output reads. A one-node recipe is built as that native node; a larger
one is built once per nodedef as a node group (``mx/<nodedef>``) and instanced, so a MaterialX node is always
exactly one Blender node and export can read it back.

Sockets are named by identifier (``Value_001``, ``A_Color``), never by display name, because names repeat.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from ...mtlx_core.library import Library
from ...mtlx_core.model import NodeDef
from ...mtlx_core.values import MtlxValueError, Value, parse_value
from .types import SHADER_SOCKET, socket_type, to_socket_value

SocketRef = tuple[str, str]  # (node key inside the recipe, socket identifier)
PropValue = str | float | int | bool  # an RNA property of a recipe node (operation, data_type, label, …)
_EMPTY: Mapping = MappingProxyType({})


@dataclass(frozen=True)
class BNode:
    """One native Blender node in a recipe."""

    key: str
    bl_idname: str
    props: Mapping[str, PropValue] = field(default_factory=dict)  # RNA properties set before linking (operation, …)
    defaults: Mapping[str, Value] = field(default_factory=dict)  # input socket identifier -> fixed default_value


@dataclass(frozen=True)
class Recipe:
    nodes: tuple[BNode, ...]
    inputs: Mapping[str, tuple[SocketRef, ...]]  # MaterialX input -> Blender input sockets it feeds
    outputs: Mapping[str, SocketRef]  # MaterialX output -> Blender output socket
    links: tuple[tuple[SocketRef, SocketRef], ...] = ()  # (from output, to input) inside the recipe
    exact: bool = True  # False: Blender's node differs from MaterialX's by design (said in `note`)
    note: str = ""
    hook: str = ""  # name of a build hook (addon/imp/hooks.py: HOOKS) for what a table can't say: image loading

    @property
    def is_single(self) -> bool:
        return len(self.nodes) == 1 and all(len(v) == 1 for v in self.inputs.values())


def single(bl_idname: str, inputs: Mapping[str, str], outputs: Mapping[str, str],
           props: Mapping[str, PropValue] = _EMPTY, defaults: Mapping[str, Value] = _EMPTY, exact: bool = True,
           note: str = "", hook: str = "") -> Recipe:
    """A recipe made of one native node: the common case."""
    return Recipe(
        nodes=(BNode("n", bl_idname, MappingProxyType(dict(props)), MappingProxyType(dict(defaults))),),
        inputs=MappingProxyType({k: (("n", v),) for k, v in inputs.items()}),
        outputs=MappingProxyType({k: ("n", v) for k, v in outputs.items()}),
        exact=exact,
        note=note,
        hook=hook,
    )


def _ref(ref: str | SocketRef) -> SocketRef:
    if isinstance(ref, tuple):
        return ref
    key, _, socket = ref.partition(".")
    return key, socket


def recipe(nodes: Iterable[BNode], inputs: Mapping[str, Iterable[str | SocketRef]],
           outputs: Mapping[str, str | SocketRef], links: Iterable[tuple[str | SocketRef, str | SocketRef]] = (),
           exact: bool = True, note: str = "", hook: str = "") -> Recipe:
    """A multi-node recipe. Sockets are written ``"key.Identifier"`` (identifiers contain no dots) or as
    ``(key, identifier)`` pairs; everything is frozen here, so table entries stay immutable."""
    return Recipe(
        nodes=tuple(nodes),
        inputs=MappingProxyType({name: tuple(_ref(r) for r in refs) for name, refs in inputs.items()}),
        outputs=MappingProxyType({name: _ref(r) for name, r in outputs.items()}),
        links=tuple((_ref(a), _ref(b)) for a, b in links),
        exact=exact,
        note=note,
        hook=hook,
    )


def bnode(key: str, bl_idname: str, defaults: Mapping[str, Value] | None = None, **props: PropValue) -> BNode:
    """A recipe node: RNA properties as keywords, fixed socket defaults by identifier."""
    return BNode(key, bl_idname, MappingProxyType(props), MappingProxyType(dict(defaults or {})))


def math(key: str, op: str, defaults: Mapping[str, Value] | None = None) -> BNode:
    """A Math node; clamping off, since MaterialX never clamps implicitly."""
    return bnode(key, "ShaderNodeMath", defaults, operation=op, use_clamp=False)


def vmath(key: str, op: str, defaults: Mapping[str, Value] | None = None) -> BNode:
    return bnode(key, "ShaderNodeVectorMath", defaults, operation=op)


def mix(key: str, data_type: str, blend: str = "MIX", defaults: Mapping[str, Value] | None = None,
        factor_mode: str = "") -> BNode:
    """A Mix node with both clamps off: MaterialX's mix factor is not clamped. ``factor_mode`` (UNIFORM or
    NON_UNIFORM, a per-channel factor) for the VECTOR data type."""
    props: dict[str, PropValue] = {"data_type": data_type}
    if factor_mode:
        props["factor_mode"] = factor_mode
    props["clamp_factor"] = False
    if data_type == "RGBA":
        props.update(blend_type=blend, clamp_result=False)
    return bnode(key, "ShaderNodeMix", defaults, **props)


@dataclass(frozen=True)
class Entry:
    """How one MaterialX category maps. ``recipe`` picks a Recipe for a given nodedef (or None: not mapped)."""

    category: str
    recipe: Callable[[NodeDef], Recipe | None]
    doc: str = ""
    family: str = ""
    tags: frozenset[str] = field(default_factory=frozenset)


def port_types(nd: NodeDef) -> tuple[dict[str, str], dict[str, str]]:
    """A nodedef's input and output types by name, the usual key for choosing a recipe variant. A versioned
    nodedef that ``inherit``s another (standard_surface 1.0.1) has its base's ports too, its own first."""
    ins: dict[str, str] = {}
    outs: dict[str, str] = {}
    current: NodeDef | None = nd
    seen: set[str] = set()
    while isinstance(current, NodeDef) and current.name not in seen:
        seen.add(current.name)
        for i in current.inputs():
            ins.setdefault(i.name, i.type)
        for o in current.outputs():
            outs.setdefault(o.name, o.type)
        base = current.get("inherit")
        doc = current.document
        current = doc.find(base) if base and doc is not None else None
    return ins, outs


_PORTS: dict[int, tuple[NodeDef, tuple[dict[str, str], dict[str, str]]]] = {}


def ports_of(nd: NodeDef) -> tuple[dict[str, str], dict[str, str]]:
    """port_types, kept per nodedef (the library is kept per process: every node of every export asks for
    its nodedef's ports). Read only: the dicts are shared."""
    hit = _PORTS.get(id(nd))
    if hit is None or hit[0] is not nd:
        hit = _PORTS[id(nd)] = (nd, port_types(nd))  # holding the nodedef keeps its id from being reused
    return hit[1]


_DEFAULTS: dict[tuple[int, str], tuple[NodeDef, str | None, Value | None]] = {}


def nodedef_default(library: Library, nd: NodeDef, mtype: str, name: str) -> tuple[str | None, Value | None]:
    """An input's default as written in its nodedef (or the one it inherits), and parsed (None where it doesn't
    parse), kept per nodedef and input: every unlinked socket of every export asks. Holding the nodedef keeps
    its id from being reused."""
    hit = _DEFAULTS.get((id(nd), name))
    if hit is None or hit[0] is not nd:
        port = library.nodedef_input(nd, name)
        text = port.get("value") if port is not None else None
        try:
            parsed = parse_value(mtype, text) if text is not None else None
        except (MtlxValueError, ValueError):
            parsed = None
        hit = _DEFAULTS[(id(nd), name)] = (nd, text, parsed)
    return hit[1], hit[2]


_TABLE: dict[str, Entry] = {}
# Functions tried before a category's entry: recipes that take every color4/vector4 port as a socket and its
# companion (families/channel4.py), built from the entries of the 3-channel and float variants.
_LIFTS: list[Callable[[NodeDef], Recipe | None]] = []


def register(*entries: Entry) -> None:
    for entry in entries:
        if entry.category in _TABLE:
            raise ValueError(f"two mapping entries for category '{entry.category}'")
        _TABLE[entry.category] = entry


def table() -> Mapping[str, Entry]:
    """The whole table, families loaded."""
    _load_families()
    return MappingProxyType(_TABLE)


_RECIPES: dict[int, tuple[NodeDef, Recipe | None]] = {}


def recipe_for(nodedef: NodeDef) -> Recipe | None:
    """The recipe of a nodedef, made once per nodedef (the entry is a pure function of it)."""
    cached = _RECIPES.get(id(nodedef))
    if cached is not None and cached[0] is nodedef:  # holding the nodedef keeps its id from being reused
        return cached[1]
    entry = table().get(nodedef.node)
    # A color4/vector4 nodedef first gets the recipe that carries its 4th channel (families/channel4.py).
    recipe = next((r for lift in _LIFTS if (r := lift(nodedef)) is not None), None)
    if recipe is None and entry is not None:
        recipe = entry.recipe(nodedef)
    if recipe is not None and recipe.is_single and not recipe.hook:
        recipe = _with_nodedef_defaults(recipe, nodedef)
    _RECIPES[id(nodedef)] = (nodedef, recipe)
    return recipe


def _with_nodedef_defaults(recipe: Recipe, nd: NodeDef) -> Recipe:
    """A one-node recipe is a bare Blender node, whose inputs the document leaves unset keep the socket's own
    default; that must be the nodedef's (plus's ``mix`` defaults to 1, the Vector Math socket it feeds to 0). So
    every mapped input the recipe doesn't fix is fixed to its nodedef default (tests/bpy/test_recipe_defaults.py
    checks them all against Blender's sockets)."""
    node = recipe.nodes[0]
    extra: dict[str, Value] = {}
    for name, ((_, ident),) in recipe.inputs.items():
        port = nd.input(name)
        if ident in node.defaults or port is None or "value" not in port.attrs or port.get("defaultgeomprop"):
            continue
        if socket_type(port.type) in (None, SHADER_SOCKET):
            continue
        try:
            extra[ident] = to_socket_value(port.type, parse_value(port.type, port.attrs["value"]))
        except MtlxValueError:
            continue
    if not extra:
        return recipe
    return replace(recipe, nodes=(replace(node, defaults=MappingProxyType({**node.defaults, **extra})),))


_loaded = False


def _load_families() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from .families import channel4, load_all

    load_all()
    _LIFTS.append(channel4.four_channel)  # reads the other families' entries, so it comes after them
