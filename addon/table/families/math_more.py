"""Math, continued: conditionals, logic, mix, dot, rotations, normal maps and space transforms.

Conditionals select with a Mix node whose factor is exactly 0 or 1 (Blender's Mix returns A or B bit-exactly
there, measured). The comparisons are strict: Math COMPARE treats values within about 1.2e-7 as equal, so
``ifequal`` tests ``!(a < b) && !(a > b)`` instead. Booleans are Bool sockets, which Cycles carries as 0/1 and
fills from a float by ``x > 0``; integers are Int sockets, which truncate a float. Both hold the float results
of Math nodes exactly.

Left to the standard library's nodegraphs (exact once their nodes map): ``switch``, ``safepower``,
``trianglewave``, ``place2d``, ``UsdTransform2d``, ``reflect`` and ``refract`` (Blender's Vector Math versions
normalise the normal; MaterialX's don't). Matrices (``creatematrix``, ``determinant``, ``invertmatrix``,
``transformmatrix``, ``transpose`` and the matrix variants of the arithmetic nodes) are matrix.py's, on rows of
sockets.
"""

from __future__ import annotations

from collections.abc import Callable

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, SocketRef, port_types, register
from ..recipe_builder import Operand, RecipeBuilder
from ..surface_exprs import I
from ..types import SCALAR_TYPES
from .math import CHANNELS, CLAMPED_NOTE, SHADER_CLOSURES, finish


# -- conditionals -------------------------------------------------------------------------------------------
def _selector(b: RecipeBuilder, category: str) -> tuple[SocketRef, bool]:
    """(0/1 factor, whether 1 means in1)."""
    v1, v2 = I("value1"), I("value2")
    if category == "ifgreater":
        return b.math("GREATER_THAN", v1, v2), True
    if category == "ifgreatereq":
        return b.math("LESS_THAN", v1, v2), False
    return b.math("ADD", b.math("LESS_THAN", v1, v2), b.math("GREATER_THAN", v1, v2)), False  # 1: not equal


def _conditional(category: str) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        out = outs.get("out")
        if any(ins.get(v) not in SCALAR_TYPES for v in ("value1", "value2")):
            return None
        b = RecipeBuilder(nd)
        factor, picks_in1 = _selector(b, category)
        if out == "boolean" and "in1" not in ins:  # the comparison itself is the output
            return finish(b, factor if picks_in1 else b.math("SUBTRACT", 1.0, factor), out)
        if out not in SCALAR_TYPES and out not in CHANNELS:
            return None
        a, c = (I("in2"), I("in1")) if picks_in1 else (I("in1"), I("in2"))
        return finish(b, b.mix(out, factor, a, c), out)

    return recipe


# -- logic (booleans arrive as 0/1) ------------------------------------------------------------------------
def _logic(build: Callable[[RecipeBuilder], SocketRef]) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        if outs.get("out") != "boolean" or any(t != "boolean" for t in ins.values()):
            return None
        b = RecipeBuilder(nd)
        return finish(b, build(b), "boolean")

    return recipe


# -- mix ----------------------------------------------------------------------------------------------------
DISPLACEMENT_NOTE = ("MaterialX mixes a displacement's offset and scale separately; Blender mixes the displacement "
                     "vectors (offset times scale), which differs when both the offsets and the scales differ")


def _mix(nd: NodeDef) -> Recipe | None:
    """MaterialX mix(fg, bg, mix) = bg*(1-mix) + fg*mix: bg is Blender's A, fg its B."""
    ins, outs = port_types(nd)
    out = outs.get("out")
    b = RecipeBuilder(nd)
    if out in SHADER_CLOSURES and ins.get("mix") == "float":
        key = b.node("ShaderNodeMixShader", Fac=I("mix"), Shader=I("bg"), Shader_001=I("fg"))
        return b.recipe({"out": (key, "Shader")}, exact=False, note=CLAMPED_NOTE)
    if out == "displacementshader" and ins.get("mix") == "float":
        # The shading family's displacement is the Displacement node's vector (offset times scale).
        return b.recipe({"out": b.mix("vector3", I("mix"), I("bg"), I("fg"))}, exact=False,
                        note=DISPLACEMENT_NOTE)
    if out not in CHANNELS and out != "float":
        return None
    per_channel = ins.get("mix") != "float"
    return finish(b, b.mix(out, I("mix"), I("bg"), I("fg"), per_channel=per_channel), out)


# -- dot: an organisational pass-through ----------------------------------------------------------------------
def _dot(nd: NodeDef) -> Recipe | None:
    """Closures pass through a Shader Reroute. Data passes through an Add of 0 labelled "dot": a Reroute holds no
    value (an unlinked one passes 0, measured), and it retypes itself to whatever is linked into it, which leaves
    the builder's handle on its output socket stale, so the link out of it is silently lost (measured; e.g. a
    Vector output into a color3 dot)."""
    _, outs = port_types(nd)
    out = outs.get("out", "")
    b = RecipeBuilder(nd)
    if out in SHADER_CLOSURES or out == "lightshader":
        key = b.node("NodeReroute", {"socket_idname": "NodeSocketShader"}, Input=I("in"))
        return b.recipe({"out": (key, "Output")})
    if out in SCALAR_TYPES:
        ref = b.math("ADD", I("in"), 0.0)
    elif out in CHANNELS or out == "displacementshader":  # displacement: the Displacement node's vector
        ref = b.vmath("ADD", I("in"), (0.0, 0.0, 0.0))
    else:
        return None  # strings, filenames and matrices are not sockets
    b.label(ref, "dot")
    return finish(b, ref, out)


# -- rotations ----------------------------------------------------------------------------------------------
def _rotation(nd: NodeDef, rotation_type: str, **axis: Operand) -> Recipe:
    """Vector Rotate, inverted, by ``amount`` degrees."""
    b = RecipeBuilder(nd)
    angle = b.math("RADIANS", I("amount"))
    key = b.node("ShaderNodeVectorRotate", {"rotation_type": rotation_type, "invert": True}, Vector=I("in"), **axis,
                 Angle=angle)
    return finish(b, (key, "Vector"), b.outs["out"])


def _rotate2d(nd: NodeDef) -> Recipe | None:
    ins, _ = port_types(nd)
    if ins.get("in") != "vector2" or ins.get("amount") != "float":
        return None
    # MaterialX turns clockwise by `amount` degrees: Blender's Z rotation inverted. z stays 0.
    return _rotation(nd, "Z_AXIS")


def _rotate3d(nd: NodeDef) -> Recipe | None:
    ins, _ = port_types(nd)
    if ins.get("in") != "vector3" or ins.get("axis") != "vector3":
        return None
    # mx_rotate_vector3 uses cross(v, axis), i.e. Rodrigues' formula for -amount: Blender's rotation inverted.
    return _rotation(nd, "AXIS_ANGLE", Axis=I("axis"))


# -- normal map ---------------------------------------------------------------------------------------------
def _normalmap(nd: NodeDef) -> Recipe | None:
    """mx_normalmap: decode (a zero input reads as flat), scale x and y, then rebuild the vector in the
    (tangent, bitangent, normal) frame the inputs give and normalise. The planner feeds unset normal, tangent
    and bitangent from the geometry their defaultgeomprops name (Nworld, Tworld, Bworld), so this is exact
    where Blender's Normal Map node isn't: its Strength blends normals rather than scaling x and y, it ignores
    connected frames, and Cycles bends its result to keep reflections valid."""
    ins, _ = port_types(nd)
    if ins.get("in") != "vector3" or ins.get("scale") not in ("float", "vector2"):
        return None
    b = RecipeBuilder(nd)
    decoded = b.vmath("MULTIPLY_ADD", I("in"), (2.0, 2.0, 2.0), (-1.0, -1.0, -1.0))
    nonzero = b.math("GREATER_THAN", b.vmath("DOT_PRODUCT", I("in"), I("in"), output="Value"), 0.0)
    x, y, z = b.separate(b.mix("vector3", nonzero, (0.0, 0.0, 1.0), decoded), 3)
    sx, sy = (I("scale"), I("scale")) if ins["scale"] == "float" else b.separate(I("scale"), 2)
    along_t = b.vmath("SCALE", I("tangent"), Scale=b.math("MULTIPLY", x, sx))
    along_b = b.vmath("SCALE", I("bitangent"), Scale=b.math("MULTIPLY", y, sy))
    along_n = b.vmath("SCALE", I("normal"), Scale=z)
    total = b.vmath("ADD", b.vmath("ADD", along_t, along_b), along_n)
    return finish(b, b.vmath("NORMALIZE", total), "vector3")


# -- space transforms ---------------------------------------------------------------------------------------
# fromspace/tospace are strings known per instance: the transform_spaces build hook sets them.
TRANSFORM_HOOK = "mtlx_math_transform_spaces"


def _transform(vector_type: str) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        if ins.get("in") != "vector3":
            return None
        b = RecipeBuilder(nd)
        key = b.node("ShaderNodeVectorTransform", {"vector_type": vector_type, "convert_from": "WORLD",
                                                   "convert_to": "WORLD"}, Vector=I("in"))
        return finish(b, (key, "Vector"), outs["out"], hook=TRANSFORM_HOOK)

    return recipe


def _expand(nd: NodeDef) -> Recipe | None:
    return None  # the standard library's nodegraph implements it exactly with mapped nodes


ENTRIES = (
    Entry("ifgreater", _conditional("ifgreater"), doc="Greater Than selects in1 or in2 through a Mix"),
    Entry("ifgreatereq", _conditional("ifgreatereq"), doc="Less Than selects in2 or in1 through a Mix"),
    Entry("ifequal", _conditional("ifequal"), doc="strict equality: not less and not greater"),
    Entry("and", _logic(lambda b: b.math("MULTIPLY", I("in1"), I("in2"))), doc="Math Multiply of 0/1"),
    Entry("or", _logic(lambda b: b.math("MAXIMUM", I("in1"), I("in2"))), doc="Math Maximum of 0/1"),
    Entry("not", _logic(lambda b: b.math("SUBTRACT", 1.0, I("in"))), doc="1 - in"),
    Entry("xor", _logic(lambda b: b.math("ABSOLUTE", b.math("SUBTRACT", I("in1"), I("in2")))), doc="|a - b|"),
    Entry("mix", _mix, doc="Mix (bg = A, fg = B), Mix Shader for closures"),
    Entry("dot", _dot, doc="Add 0 labelled dot; a Reroute for closures"),
    Entry("rotate2d", _rotate2d, doc="Vector Rotate about Z, inverted"),
    Entry("rotate3d", _rotate3d, doc="Vector Rotate about an axis, inverted"),
    Entry("normalmap", _normalmap, doc="the tangent frame rebuilt from Vector Math (exact)"),
    Entry("transformpoint", _transform("POINT"), doc="Vector Transform (point)"),
    Entry("transformvector", _transform("VECTOR"), doc="Vector Transform (vector)"),
    Entry("transformnormal", _transform("NORMAL"), doc="Vector Transform (normal)"),
    *(Entry(c, _expand, doc="expanded from its stdlib nodegraph")
      for c in ("switch", "safepower", "trianglewave", "place2d", "UsdTransform2d", "reflect", "refract")),
)


def register_family() -> None:
    register(*(Entry(e.category, e.recipe, doc=e.doc, family="math") for e in ENTRIES))
