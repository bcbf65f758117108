"""The mapping table read backwards: which MaterialX nodes a native Blender node is, when it never was one.

Every one-node recipe of the table is indexed by its Blender node type and RNA properties; a native node
matches the recipes whose properties it has, whose fixed socket values it has, and that leave none of its
linked sockets out; the nodedef whose port types best fit its sockets wins. Nodes the table can't read back
(reverse_nodes.SPECIAL; below: the Principled BSDF, Material Output, Math comparisons, rounding, logarithms and
clamps, Vector Math Scale and Multiply Add, Mapping and Vector Rotate; reverse_math.py: the other Math and Vector
Math operations; reverse_shaders.py: the BSDFs, Emission and the Add / Mix Shader, typed as closures by the
tree they are in) have their own expansions into standard-library (and pbrlib) nodes.

``expansion`` gives all the nodes a native node is, which the export passes (exp/passes.py, for export and
publish alike) write with ``record``; ``reverse_node`` one record (like the importer's ``mtlx_*`` properties)
for what they leave native. ``selecting_props`` (reverse_index.py): the RNA properties gather records for all this.

The Principled BSDF is ``open_pbr_surface`` (or ``standard_surface``): unlinked inputs become the values
surfaces.from_principled gives, linked ones carry their link where the conversion is the identity or a
constant factor (a multiply node), or a type conversion; others are written as values with a warning.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable

from ...mtlx_core.library import Library
from ...mtlx_core.model import Input, Node, NodeDef
from ...mtlx_core.values import CLOSURE_TYPES, MtlxValueError, Value, close_values, format_value, parse_value
from ..exp.records import GNode, GSocket, GTree, Record, SocketValue
from . import reverse_color, reverse_textures
from .recipe import Recipe, nodedef_default, ports_of
from .reverse_index import candidates, selecting_props  # noqa: F401  (selecting_props: exp/ imports it here)
from .reverse_math import MATH_OPS, VECTOR_OPS, math_node, vector_math_node
from .reverse_nodes import (
    NO_EQUIVALENT,
    SPECIAL,
    Expansion,
    Feed,
    Part,
    linked,
    part,
    sock,
    triple,
    val,
    value_of,
)
from .reverse_principled import principled_expansion
from .reverse_shaders import SHADER_NODES, shader_expansion
from .types import MTLX_TYPE_OF_SOCKET, from_socket_value, is_property_only

# The native nodes whose mappings are whole graphs (reverse_color.py, reverse_textures.py), beside SPECIAL.
_GRAPHS = {**reverse_color.SPECIAL, **reverse_textures.SPECIAL}
# Categories that compute the same as a plainer one on the same Blender node: the plainer wins a tie.
_ROUNDABOUT = frozenset({"inside", "invert", "not", "or", "and", "blur", "dot", "convert", "constant", "plus"})


def _score(node: GNode, nd: NodeDef, recipe: Recipe) -> float:
    """How well a nodedef's port types fit a node's sockets (linked sockets count more)."""
    ins, outs = ports_of(nd)
    score = -0.5 if nd.node in _ROUNDABOUT else 0.0
    # Blender's vector sockets carry colours and vectors alike, so what counts is what the links carry: a
    # linked input should take the type it reads, a linked output the type it feeds. Unlinked sockets only
    # break ties.
    for name, refs in recipe.inputs.items():
        s = node.input(refs[0][1])
        if s is not None and ins.get(name) == MTLX_TYPE_OF_SOCKET.get(s.from_kind or s.kind):
            score += 4 if s.links else 1
    for name, ref in recipe.outputs.items():
        s = node.output(ref[1])
        if s is not None and outs.get(name) == MTLX_TYPE_OF_SOCKET.get(s.from_kind or s.kind):
            score += 4 if s.from_kind else 1
    return score


def _same(a: SocketValue | Value, b: SocketValue | Value) -> bool:
    xs, ys = (tuple(v) if isinstance(v, (tuple, list)) else (v,) for v in (a, b))
    n = min(len(xs), len(ys), 3)
    return all(abs(float(x) - float(y)) <= 1e-6 for x, y in zip(xs[:n], ys[:n], strict=True))


def _faithful(node: GNode, recipe: Recipe) -> bool:
    """The recipe computes what the node does: the sockets it fixes hold those values here, unlinked, and no
    linked socket of the node is left out."""
    mapped = {refs[0][1] for refs in recipe.inputs.values()}
    for ident, fixed in recipe.nodes[0].defaults.items():
        s = node.input(ident)
        if ident not in mapped and s is not None and (s.links or s.value is None or not _same(s.value, fixed)):
            return False
    return not any(s.links and s.enabled and s.identifier not in mapped for s in node.inputs)


def table_expansion(node: GNode, library: Library) -> Expansion | None:
    """The best faithful one-node recipe of the table, as an expansion; a Math node's Clamp is a clamp after."""
    props = dict(node.props)
    clamped = props.get("use_clamp") is True
    if clamped:
        props["use_clamp"] = False
    best: tuple[float, NodeDef, Recipe] | None = None
    for nd, recipe in candidates(library, node.bl_idname):
        if any(props.get(k) != v for k, v in recipe.nodes[0].props.items()) or not _faithful(node, recipe):
            continue
        score = _score(node, nd, recipe)
        if best is None or score > best[0]:
            best = (score, nd, recipe)
    if best is None:
        return None
    _, nd, recipe = best
    core = Part("core" if clamped else "", nd.name, {n: sock(refs[0][1]) for n, refs in recipe.inputs.items()})
    if not clamped:
        return Expansion([core], {ref[1]: ("", n) for n, ref in recipe.outputs.items()})
    return Expansion([core, Part("", "ND_clamp_float", {"in": part("core")})],
                     {ref[1]: ("", "out") for ref in recipe.outputs.values()})


def _math(node: GNode, library: Library) -> Expansion | None:
    """Comparisons give 0/1 floats (the table's boolean ifgreater would not connect to a float); ROUND is
    floor(x + 0.5) in Blender, not MaterialX's round; Multiply Add a multiply and an add; a logarithm to another
    base than e is ln(x) / ln(base)."""
    op = node.props.get("operation")
    if op in ("GREATER_THAN", "LESS_THAN"):
        a, b = (sock("Value"), sock("Value_001")) if op == "GREATER_THAN" else (sock("Value_001"), sock("Value"))
        parts = [Part("", "ND_ifgreater_float", {"value1": a, "value2": b, "in1": val(1.0), "in2": val(0.0)})]
    elif op == "ROUND":
        parts = [Part("half", "ND_add_float", {"in1": sock("Value"), "in2": val(0.5)}),
                 Part("", "ND_floor_float", {"in": part("half")})]
    elif op == "MULTIPLY_ADD":  # a * b + c as Blender computes it: the table's plus, bg + mix * fg, is written
        # mix * (bg + fg) + (1 - mix) * bg, whose two products cancel in float for a large multiplier (measured
        # 0.03 of Blackbody fed by t * 24000 - 6150 through MaterialX's OSL)
        parts = [Part("mul", "ND_multiply_float", {"in1": sock("Value"), "in2": sock("Value_001")}),
                 Part("", "ND_add_float", {"in1": part("mul"), "in2": sock("Value_002")})]
    elif op in MATH_OPS:
        return math_node(node)
    elif op == "LOGARITHM" and (linked(node, "Value_001") or not _same(node.input("Value_001").value, math.e)):
        parts = [Part("num", "ND_ln_float", {"in": sock("Value")}),
                 Part("den", "ND_ln_float", {"in": sock("Value_001")}),
                 Part("", "ND_divide_float", {"in1": part("num"), "in2": part("den")})]
    else:
        return table_expansion(node, library)
    if node.props.get("use_clamp"):
        parts[-1].key = "core"
        parts.append(Part("", "ND_clamp_float", {"in": part("core")}))
    return Expansion(parts, {"Value": ("", "out")})


def _vector_math(node: GNode, library: Library) -> Expansion | None:
    op = node.props.get("operation")
    if op in VECTOR_OPS:
        return vector_math_node(node)
    if op == "SCALE":
        return Expansion([Part("", "ND_multiply_vector3FA", {"in1": sock("Vector"), "in2": sock("Scale")})],
                         {"Vector": ("", "out")})
    if op == "MULTIPLY_ADD":
        return Expansion([Part("mul", "ND_multiply_vector3", {"in1": sock("Vector"), "in2": sock("Vector_001")}),
                          Part("", "ND_add_vector3", {"in1": part("mul"), "in2": sock("Vector_002")})],
                         {"Vector": ("", "out")})
    return table_expansion(node, library)


_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _mapping(node: GNode) -> Expansion | None:
    kind = node.props.get("vector_type", "POINT")
    if linked(node, "Rotation") or kind not in ("POINT", "VECTOR", "TEXTURE", "NORMAL"):
        return None
    parts: list[Part] = []

    def add(nodedef: str, inputs: dict[str, Feed]) -> Feed:
        parts.append(Part(f"m{len(parts)}", nodedef, inputs))
        return part(parts[-1].key)

    def trivial(ident: str, neutral: float) -> bool:
        return not linked(node, ident) and all(c == neutral for c in triple(value_of(node, ident, (neutral,) * 3)))

    turns = [(axis, float(a)) for axis, a in zip(_AXES, value_of(node, "Rotation", (0.0,) * 3), strict=False) if a]
    cur = sock("Vector")
    # MaterialX rotate3d turns by -amount degrees (mx_rotate_vector3 crosses v with the axis): Blender's +a.
    if kind in ("POINT", "VECTOR"):
        if not trivial("Scale", 1.0):
            cur = add("ND_multiply_vector3", {"in1": cur, "in2": sock("Scale")})
        for axis, angle in turns:
            cur = add("ND_rotate3d_vector3", {"in": cur, "amount": val(-math.degrees(angle)), "axis": val(axis)})
        if kind == "POINT" and not trivial("Location", 0.0):
            cur = add("ND_add_vector3", {"in1": cur, "in2": sock("Location")})
    else:
        if kind == "TEXTURE" and not trivial("Location", 0.0):
            cur = add("ND_subtract_vector3", {"in1": cur, "in2": sock("Location")})
        if kind == "NORMAL" and not trivial("Scale", 1.0):
            cur = add("ND_divide_vector3", {"in1": cur, "in2": sock("Scale")})
        for axis, angle in (reversed(turns) if kind == "TEXTURE" else turns):
            amount = math.degrees(angle) if kind == "TEXTURE" else -math.degrees(angle)
            cur = add("ND_rotate3d_vector3", {"in": cur, "amount": val(amount), "axis": val(axis)})
        if kind == "TEXTURE" and not trivial("Scale", 1.0):
            cur = add("ND_divide_vector3", {"in1": cur, "in2": sock("Scale")})
        if kind == "NORMAL":
            cur = add("ND_normalize_vector3", {"in": cur})
    if not parts:
        add("ND_dot_vector3", {"in": cur})  # an identity mapping still is a node others connect to
    parts[-1].key = ""
    warnings = ["Mapping: Blender divides safely (0 where Scale is 0)"] if kind in ("TEXTURE", "NORMAL") and \
        0.0 in triple(value_of(node, "Scale", (1.0,))) else []
    return Expansion(parts, {"Vector": ("", "out")}, warnings)


def _vector_rotate(node: GNode) -> Expansion | None:
    """rotate3d about the axis (MaterialX turns by -amount: Blender's angle negated, or not when inverted),
    around Center by subtracting and adding it back."""
    kind = node.props.get("rotation_type")
    warnings = []
    if kind is None:  # not gathered: the enabled sockets tell axis-angle from Euler, not X/Y/Z from each other
        axis_in = node.input("Axis")
        if axis_in is None or not axis_in.enabled:
            return None
        kind = "AXIS_ANGLE"
    if "invert" not in node.props:
        warnings.append("Vector Rotate: Invert was not gathered; assumed off")
    axis = {"X_AXIS": val((1.0, 0.0, 0.0)), "Y_AXIS": val((0.0, 1.0, 0.0)), "Z_AXIS": val((0.0, 0.0, 1.0)),
            "AXIS_ANGLE": sock("Axis")}.get(kind)
    if axis is None:
        return None  # Euler rotation: a linked rotation vector can't be split into angles exactly
    parts: list[Part] = []
    centred = linked(node, "Center") or any(triple(value_of(node, "Center", (0.0,))))
    vec = sock("Vector")
    if centred:
        parts.append(Part("local", "ND_subtract_vector3", {"in1": vec, "in2": sock("Center")}))
        vec = part("local")
    sign = 1.0 if node.props.get("invert") else -1.0
    if linked(node, "Angle"):
        parts.append(Part("deg", "ND_multiply_float", {"in1": sock("Angle"), "in2": val(sign * 180.0 / math.pi)}))
        amount = part("deg")
    else:
        amount = val(sign * math.degrees(float(value_of(node, "Angle", 0.0))))
    parts.append(Part("turn" if centred else "", "ND_rotate3d_vector3", {"in": vec, "amount": amount, "axis": axis}))
    if centred:
        parts.append(Part("", "ND_add_vector3", {"in1": part("turn"), "in2": sock("Center")}))
    return Expansion(parts, {"Vector": ("", "out")}, warnings)


def _material_output(node: GNode, library: Library) -> Expansion | None:
    warnings = [] if not linked(node, "Volume") else ["Material Output Volume is not exported with the surface"]
    return Expansion([Part("", "ND_surfacematerial", {"surfaceshader": sock("Surface"),
                                                     "displacementshader": sock("Displacement")})], {}, warnings)


# -- the way in: one node -> an expansion ---------------------------------------------------------------------
def expansion(node: GNode, library: Library, surface: str = "open_pbr", tree: GTree | None = None
              ) -> Expansion | None:
    """The MaterialX nodes a native Blender node is, or None when it has no exact equivalent. ``tree``, the
    node's gathered tree, types the shader nodes' closures (reverse_shaders.py): without it they are all
    surface shaders."""
    if node.bl_idname in SHADER_NODES:
        return shader_expansion(node, tree)
    if node.bl_idname == "ShaderNodeBsdfPrincipled":
        return principled_expansion(node, library, surface)
    if node.bl_idname == "ShaderNodeOutputMaterial":
        return _material_output(node, library)
    if node.bl_idname == "ShaderNodeMath":
        return _math(node, library)
    if node.bl_idname == "ShaderNodeVectorMath":
        return _vector_math(node, library)
    if node.bl_idname == "ShaderNodeMapping":
        return _mapping(node)
    if node.bl_idname == "ShaderNodeVectorRotate":
        return _vector_rotate(node)
    special = SPECIAL.get(node.bl_idname) or _GRAPHS.get(node.bl_idname)
    if special is not None:
        return special(node)
    if node.bl_idname in NO_EQUIVALENT:
        return None
    return table_expansion(node, library)


def _is_default(library: Library, nd: NodeDef, mtype: str, name: str, text: str) -> bool:
    """``values_equal`` of the written value and the input's default, with the default parsed once."""
    default, parsed = nodedef_default(library, nd, mtype, name)
    if default is None or text == default:
        return default is not None
    if parsed is None:
        return False
    try:
        return close_values(parsed, parse_value(mtype, text))
    except (MtlxValueError, ValueError):
        return False


# (id(library), nodedef name, node type, written inputs' names and types) -> (library, whether the inputs alone
# would pick another variant, so that the record must name its nodedef)
_NAMES_NODEDEF: dict[tuple, tuple[Library, bool]] = {}


def _needs_nodedef(library: Library, nd: NodeDef, node_type: str, children: list[list]) -> bool:
    ports = tuple((payload[0][1], payload[1][1]) for _kind, payload in children)
    key = (id(library), nd.name, node_type, ports)
    hit = _NAMES_NODEDEF.get(key)
    if hit is None or hit[0] is not library:
        probe = Node(nd.node, {"name": "probe", "type": node_type})
        for name, mtype in ports:
            probe.add(Input("input", {"name": name, "type": mtype}))
        hit = _NAMES_NODEDEF[key] = (library, library.match(probe) is not nd)
    return hit[1]


SocketOf = Callable[[str, Feed], tuple[str, GSocket] | None]


def record(p: Part, name: str, library: Library, socket_of: SocketOf, outputs: dict[str, str]) -> Record:
    """A node record for one part. ``socket_of(input name, feed) -> (identifier, GSocket) | None`` finds the
    socket holding a socket or part feed; unlinked sockets at the nodedef's default are left unwritten."""
    nd = library.nodedefs[p.nodedef]
    ins, outs = ports_of(nd)
    children: list[list] = []  # [kind, [[attribute, value], ...]], as the importer stores mtlx_children
    sockets: dict[str, str] = {}
    for iname, feed in p.inputs.items():
        mtype = ins.get(iname)
        if mtype is None:
            continue
        if feed.kind == "value":
            text = format_value(mtype, feed.value)
            if not feed.attrs and _is_default(library, nd, mtype, iname, text):
                continue
            children.append(["input", [["name", iname], ["type", mtype], ["value", text], *map(list, feed.attrs)]])
            continue
        found = socket_of(iname, feed)
        if found is None:
            continue
        ident, gs = found
        if not gs.links:
            if gs.value is None or mtype in CLOSURE_TYPES or is_property_only(mtype):
                continue
            text = format_value(mtype, from_socket_value(mtype, gs.value))
            if _is_default(library, nd, mtype, iname, text):
                continue
        children.append(["input", [["name", iname], ["type", mtype]]])
        sockets[iname] = ident
    node_type = "multioutput" if len(outs) > 1 else next(iter(outs.values()))
    attrs = [["name", name], ["type", node_type]]
    if _needs_nodedef(library, nd, node_type, children):
        attrs.append(["nodedef", nd.name])  # the written inputs alone would pick another variant
    return {"mtlx_category": nd.node, "mtlx_nodedef": "", "mtlx_attrs": json.dumps(attrs),
            "mtlx_children": json.dumps(children), "mtlx_socket_inputs": sockets, "mtlx_socket_outputs": outputs}


Memo = dict[tuple[int, str], tuple[GNode, Record | None]]  # (id(node), surface) -> (node, its record)


def reverse_node(node: GNode, library: Library, surface: str = "open_pbr", memo: Memo | None = None
                 ) -> Record | None:
    """A MaterialX record for a native Blender node, or None when it maps to nothing this one node can say.

    Only one element can come back: a part feeding the main one is written as its fallback value, or the node
    is unsupported. The export passes (exp/natives.expand_natives) write every part. ``memo`` keeps the records
    of one export (its ExportContext.cache holds it, see exp/passes.py): unmap asks again for every link."""
    key = (id(node), surface)
    hit = memo.get(key) if memo is not None else None
    if hit is not None and hit[0] is node:  # holding the node keeps its id from being reused
        return hit[1]
    exp = expansion(node, library, surface)
    rec = None
    main = next((p for p in exp.parts if p.key == ""), None) if exp is not None else None
    # Links from outputs other parts carry would land on the main node: then the node can't be one record.
    elsewhere = exp is not None and any(k and node.output(b) is not None and node.output(b).from_kind
                                        for b, (k, _m) in exp.outputs.items())
    if main is not None and not elsewhere and all(f.kind != "part" or f.value is not None
                                                  for f in main.inputs.values()):
        inputs = {n: (val(f.value) if f.kind == "part" else f) for n, f in main.inputs.items()}
        outputs = {m: b for b, (k, m) in exp.outputs.items() if k == ""}
        rec = record(Part("", main.nodedef, inputs), node.name, library,
                     lambda _n, f: (f.ref, node.input(f.ref)) if node.input(f.ref) is not None else None, outputs)
    if memo is not None:
        memo[key] = (node, rec)
    return rec
