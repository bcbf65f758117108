"""Build a multi-node recipe programmatically: the one builder every family uses for graphs too big to list.

Two ways in, one graph:

* By hand: ``node()``, ``math()``, ``vmath()``, ``mix()``, ``separate()``, ``combine()`` wire named sockets
  to operands and return the output they make. An operand is a MaterialX input (``I("name")``), the SocketRef of
  another node's output, a constant or any expression.
* By expression: ``feed(expr, key, socket, kind)`` compiles a surface_exprs.Expr tree (the conversions of
  surfaces.py) into Math / Vector Math / Mix / Separate / Combine XYZ nodes and links its value to a socket.

Either way the nodes are the ones recipe.py's helpers make (``math``, ``vmath``, ``mix``, ``bnode``) and the
result is frozen by ``recipe.recipe()``, so a builder recipe is a plain Recipe like any listed one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import count

from ...mtlx_core.model import NodeDef
from ...mtlx_core.values import MtlxValueError, Value, parse_value
from . import recipe as rc
from .recipe import BNode, PropValue, Recipe, SocketRef, port_types
from .surface_exprs import E, Expr, expr_kind
from .types import SCALAR_TYPES, SHADER_SOCKET, socket_type

# What an operand can be: an Expr (I("name") reads a MaterialX input), a (node key, output identifier) SocketRef,
# or a constant (a float or a tuple of floats).
Operand = Expr | SocketRef | tuple[float, ...] | float | int | bool

# How a socket holds a value: "f" float, "v" 3D vector, "c" RGBA colour, "s" shader (holds none).
# Sockets wired by hand are known by identifier; the ones below are vectors or colours, every other a float.
_VECTOR_SOCKETS = frozenset({"Vector", "Vector_001", "Vector_002", "A_Vector", "B_Vector", "Factor_Vector",
                             "Center", "Axis", "Rotation"})
_COLOR_SOCKETS = frozenset({"A_Color", "B_Color", "Color"})
_NO_DEFAULT_NODES = frozenset({"NodeReroute"})  # its socket retypes itself; it holds no value anyway

_MATH = {"add": "ADD", "sub": "SUBTRACT", "mul": "MULTIPLY", "div": "DIVIDE", "pow": "POWER", "min": "MINIMUM",
         "max": "MAXIMUM", "lt": "LESS_THAN", "gt": "GREATER_THAN"}
_MATH_UNARY = {"sqrt": "SQRT", "ln": "LOGARITHM", "exp": "EXPONENT", "abs": "ABSOLUTE", "acos": "ARCCOSINE",
               "degrees": "DEGREES"}
_VECTOR = {"add": "ADD", "sub": "SUBTRACT", "mul": "MULTIPLY", "div": "DIVIDE", "pow": "POWER", "min": "MINIMUM",
           "max": "MAXIMUM"}
_GEOMETRY = {"geo_normal": "Normal", "geo_incoming": "Incoming", "geo_tangent": "Tangent"}


def _socket_kind(identifier: str) -> str:
    """The value kind of a socket wired by hand, from its identifier."""
    if identifier in _COLOR_SOCKETS:
        return "c"
    return "v" if identifier in _VECTOR_SOCKETS else "f"


def _shape(value: Value, kind: str) -> Value:
    """A MaterialX value (or constant) as the default_value of a socket of this kind: a float, a 3D vector or
    RGBA. A float broadcasts, as a link does; a short vector gains zeros, a colour alpha 1."""
    if kind == "f":
        return float(value[0]) if isinstance(value, tuple) else float(value)
    if not isinstance(value, tuple):
        return (float(value),) * 3 + ((1.0,) if kind == "c" else ())
    vec = tuple(float(v) for v in value[:3]) + (0.0,) * (3 - min(len(value), 3))
    return vec + ((float(value[3]) if len(value) > 3 else 1.0,) if kind == "c" else ())


def input_default(nd: NodeDef, name: str, kind: str) -> Value | None:
    """A nodedef input's default as a socket value of ``kind`` (None: no value, or not a socket type)."""
    port = nd.input(name)
    if port is None or "value" not in port.attrs or socket_type(port.type) in (None, SHADER_SOCKET):
        return None
    try:
        return _shape(parse_value(port.type, port.attrs["value"]), kind)
    except MtlxValueError:
        return None


def _is_ref(x: object) -> bool:
    return isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str)


@dataclass
class _Draft:
    """A node while its sockets are still being wired."""

    bl_idname: str
    props: dict[str, PropValue] = field(default_factory=dict)
    defaults: dict[str, Value] = field(default_factory=dict)


class RecipeBuilder:
    """Collects the nodes, links and input hook-ups of one recipe for a nodedef.

    ``input_defaults``: write a MaterialX input's nodedef default into every socket it feeds. A one-node recipe
    needs that (it is built as the native node, whose own defaults differ: Math's second value is 0.5); in a
    group the interface carries the defaults (plan.py), so expression recipes leave it off.
    A vector is never fed to a float socket: Blender would average it, which is not MaterialX's meaning.
    """

    def __init__(self, nd: NodeDef, input_defaults: bool = True):
        self.nd = nd
        self.ins, self.outs = port_types(nd)
        self.input_defaults = input_defaults
        self._nodes: dict[str, _Draft] = {}
        self._links: list[tuple[SocketRef, SocketRef]] = []
        self._inputs: dict[str, list[SocketRef]] = {}
        self._memo: dict[int, tuple[Expr, SocketRef]] = {}  # by identity (see Expr); the Expr kept alive
        self._kinds: dict[int, tuple[Expr, str]] = {}
        # Automatic keys, the node names inside a built group: n0, n1, … placed by hand, e1, e2, … compiled.
        self._serials = {"n": count(0), "e": count(1)}

    # -- nodes ----------------------------------------------------------------------------------------------
    def place(self, node: BNode, **wires: Operand | None) -> str:
        """Add a node made by recipe.py's helpers (``math``, ``vmath``, ``mix``, ``bnode``) and wire its sockets
        (a None operand leaves the socket alone)."""
        if node.key in self._nodes:
            raise ValueError(f"two recipe nodes keyed '{node.key}' for {self.nd.name}")
        self._nodes[node.key] = _Draft(node.bl_idname, dict(node.props), dict(node.defaults))
        for ident, src in wires.items():
            if src is not None:
                self.feed(src, node.key, ident)
        return node.key

    def node(self, bl_idname: str, props: Mapping[str, PropValue] | None = None,
             defaults: Mapping[str, Value] | None = None, key: str | None = None, **wires: Operand | None) -> str:
        """Add any node; returns its key (automatic unless given)."""
        return self.place(rc.bnode(key or self._key("n"), bl_idname, defaults, **(props or {})), **wires)

    def math(self, op: str, a: Operand, b: Operand | None = None, c: Operand | None = None) -> SocketRef:
        return self.place(rc.math(self._key("n"), op), Value=a, Value_001=b, Value_002=c), "Value"

    def vmath(self, op: str, a: Operand, b: Operand | None = None, c: Operand | None = None,
              output: str = "Vector", **more: Operand) -> SocketRef:
        """Vector Math on up to three vectors; ``more`` wires its other sockets (SCALE's Scale)."""
        return self.place(rc.vmath(self._key("n"), op), Vector=a, Vector_001=b, Vector_002=c, **more), output

    def mix(self, mtype: str, factor: Operand, a: Operand, b: Operand, per_channel: bool = False) -> SocketRef:
        """Blender Mix of MaterialX type ``mtype``: ``a`` at factor 0, ``b`` at factor 1, unclamped (measured
        exact at 0 and 1). Colours mix as vectors: Color sockets clamp constants to >= 0, Vector sockets don't
        (and have a per-channel factor)."""
        if mtype in SCALAR_TYPES:
            node, suffix = rc.mix(self._key("n"), "FLOAT"), "Float"
        else:
            node = rc.mix(self._key("n"), "VECTOR", factor_mode="NON_UNIFORM" if per_channel else "UNIFORM")
            suffix = "Vector"
        fac = "Factor_Vector" if per_channel else "Factor_Float"
        return self.place(node, **{fac: factor, f"A_{suffix}": a, f"B_{suffix}": b}), f"Result_{suffix}"

    def separate(self, src: Operand, channels: int) -> list[SocketRef]:
        key = self.node("ShaderNodeSeparateXYZ", Vector=src)
        return [(key, s) for s in ("X", "Y", "Z")[:channels]]

    def combine(self, parts: list[Operand]) -> SocketRef:
        return self.node("ShaderNodeCombineXYZ", **dict(zip(("X", "Y", "Z"), parts, strict=False))), "Vector"

    def zero_z(self, ref: SocketRef) -> SocketRef:
        """Keep the vector2 convention (z = 0) after an operation that would set z."""
        return self.vmath("MULTIPLY", ref, (1.0, 1.0, 0.0))

    def label(self, ref: SocketRef, text: str) -> None:
        """Give a recipe node a header label (an RNA property, set like the others)."""
        self._nodes[ref[0]].props["label"] = text

    def default(self, key: str, socket: str, value: Value) -> None:
        self._nodes[key].defaults[socket] = value

    def link(self, src: SocketRef, dst: SocketRef) -> None:
        self._links.append((src, dst))

    # -- wiring -----------------------------------------------------------------------------------------------
    def kind(self, e: Expr) -> str:
        """'v' or 'f': how many components an expression has, given the nodedef's input types."""
        return expr_kind(E(e), self.ins, self._kinds)

    def feed(self, src: Operand, key: str, socket: str, kind: str | None = None) -> None:
        """Make an operand's value arrive at a node input. ``kind`` is the socket's ("f", "v", "c" or "s");
        by default it follows from the identifier (sockets wired by hand)."""
        kind = kind or _socket_kind(socket)
        if _is_ref(src):
            self.link(src, (key, socket))
            return
        e = E(src)
        if kind == "f" and self.kind(e) == "v":
            raise ValueError(f"a 3-component value can't feed float socket {key}.{socket}: {e}")
        if e.op == "in":
            name = e.args[0]
            self._inputs.setdefault(name, []).append((key, socket))
            value = input_default(self.nd, name, kind) if self.input_defaults else None
            if value is not None and self._nodes[key].bl_idname not in _NO_DEFAULT_NODES:
                self.default(key, socket, value)
        elif e.op == "const":
            self.default(key, socket, _shape(e.args[0], kind))
        else:
            self.link(self.emit(e), (key, socket))

    # -- expressions --------------------------------------------------------------------------------------------
    def emit(self, e: Expr) -> SocketRef:
        """The output socket carrying an expression's value (nodes made once per distinct expression)."""
        if id(e) not in self._memo:
            self._memo[id(e)] = (e, self._emit(e))
        return self._memo[id(e)][1]

    def _compiled(self, node: BNode, output: str, *feeds: tuple[Expr, str, str]) -> SocketRef:
        self.place(node)
        for expr, socket, kind in feeds:
            self.feed(expr, node.key, socket, kind)
        return node.key, output

    def _emit(self, e: Expr) -> SocketRef:
        k, args = self.kind(e), e.args
        if e.op in ("in", "const"):  # a pass-through: only when a recipe output is an input or a constant
            return self._binary("add", (e, E(0.0)), k)
        if e.op in _GEOMETRY:
            if "geometry" not in self._nodes:
                self.place(rc.bnode("geometry", "ShaderNodeNewGeometry"))
            return ("geometry", _GEOMETRY[e.op])
        if e.op in ("x", "y", "z"):
            src = self.emit(args[0]) if args[0].op != "in" else None
            sep = f"sep_{args[0].args[0]}" if src is None else f"sep_{src[0]}_{src[1]}"
            if sep not in self._nodes:
                self._compiled(rc.bnode(sep, "ShaderNodeSeparateXYZ"), "", (args[0], "Vector", "v"))
            return (sep, e.op.upper())
        key = self._key("e")
        if e.op == "vec":
            return self._compiled(rc.bnode(key, "ShaderNodeCombineXYZ"), "Vector",
                                  *((a, s, "f") for a, s in zip(args, ("X", "Y", "Z"), strict=True)))
        if e.op in ("dot", "length"):
            node = rc.vmath(key, "DOT_PRODUCT" if e.op == "dot" else "LENGTH")
            sockets = ("Vector", "Vector_001")[:len(args)]
            return self._compiled(node, "Value", *((a, s, "v") for a, s in zip(args, sockets, strict=True)))
        if e.op == "normalmap":
            node = rc.bnode(key, "ShaderNodeNormalMap", {"Strength": 1.0}, space="TANGENT")
            return self._compiled(node, "Normal", (args[0], "Color", "c"))
        if e.op == "lerp":
            per_channel = self.kind(args[2]) == "v"  # a colour factor mixes each channel by its own amount
            suffix = "Vector" if k == "v" else "Float"
            node = rc.mix(key, suffix.upper(), factor_mode="NON_UNIFORM" if per_channel else "UNIFORM")
            factor = ("Factor_Vector", "v") if per_channel else ("Factor_Float", "f")
            return self._compiled(node, f"Result_{suffix}", (args[0], f"A_{suffix}", k),
                                  (args[1], f"B_{suffix}", k), (args[2], *factor))
        if e.op in _MATH_UNARY:
            out = self._compiled(rc.math(key, _MATH_UNARY[e.op]), "Value", (args[0], "Value", "f"))
            if e.op == "ln":  # Math's LOGARITHM takes a base (Blender's default is 0.5)
                self.default(key, "Value_001", 2.718281828459045)
            return out
        return self._binary(e.op, args, k, key)

    def _binary(self, name: str, args: tuple[Expr, ...], k: str, key: str | None = None) -> SocketRef:
        key = key or self._key("e")
        if k == "f":
            return self._compiled(rc.math(key, _MATH[name]), "Value", (args[0], "Value", "f"),
                                  (args[1], "Value_001", "f"))
        return self._compiled(rc.vmath(key, _VECTOR[name]), "Vector", (args[0], "Vector", "v"),
                              (args[1], "Vector_001", "v"))

    # -- the result -----------------------------------------------------------------------------------------------
    def recipe(self, outputs: Mapping[str, SocketRef | Expr], exact: bool = True, note: str = "",
               hook: str = "") -> Recipe:
        """Freeze into a Recipe. ``outputs`` maps MaterialX outputs to a SocketRef or an Expr."""
        if not exact and not note:
            raise ValueError("an inexact recipe needs a note saying why")
        outs = {name: (ref if _is_ref(ref) else self.emit(E(ref))) for name, ref in outputs.items()}
        nodes = [rc.bnode(key, d.bl_idname, d.defaults, **d.props) for key, d in self._nodes.items()]
        return rc.recipe(nodes, self._inputs, outs, self._links, exact=exact, note=note, hook=hook)

    def _key(self, prefix: str) -> str:
        return f"{prefix}{next(self._serials[prefix])}"
