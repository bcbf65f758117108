"""Math: arithmetic, rounding, trigonometry, powers, clamps and vector products, exact to MaterialX.

Blender's Math node computes what MaterialX's float nodes do, but its vector counterparts don't cover everything,
so most recipes here are built with the table's recipe builder (``recipe_builder.RecipeBuilder``), which makes
per-component and multi-node recipes readable. The traps this module guards against, each measured with
Cycles:

* Vector Math MODULO is truncated (fmod); MaterialX ``modulo`` is floored: ``x - y*floor(x/y)``.
* Math ROUND is ``floor(x + 0.5)``; MaterialX ``round`` rounds halves away from zero (OSL/C ``round``).
* Blender has no vector arcsine, arccosine, arctangent2, exponent, logarithm or square root: those run per
  component through Separate/Combine XYZ.
* A vector2 travels as a 3D vector with z = 0. Operations with ``f(0, …) != 0`` (cos, exp, pow(0, 0), adding a
  float, clamping to a float range, …) would make z non-zero, so their vector2 recipes multiply by (1, 1, 0).
* color4/vector4 carry their 4th channel on a companion Float socket: channel4.py lifts these recipes onto it
  (the 3-channel recipe beside the float one) before this module is asked. What reaches the code here with a
  4-channel port has no such siblings to lift (a library defining only a color4 variant): it computes the first
  three channels and is marked inexact.

Domain errors differ by design and are not counted as inexact: where MaterialX gives inf or nan (x/0, sqrt of a
negative, ln of a non-positive, asin outside [-1, 1], pow of a negative base to a fractional power, normalize of
a zero vector), Cycles' safe operators return 0 or a clamped value.

Blender leaves a node's unlinked sockets at Blender's own defaults (Math's second value is 0.5), and the planner
gives recipe nodes only the values their instance sets. So a one-node recipe writes the nodedef's defaults into
its sockets, and a multi-node recipe (a shared group) gets them as its interface defaults (plan.py).
"""

from __future__ import annotations

import math as pymath
from collections.abc import Callable

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, SocketRef, port_types, register
from ..recipe_builder import Operand, RecipeBuilder
from ..surface_exprs import I
from ..types import SCALAR_TYPES

# Channels Blender computes for each vector-like type (its sockets hold 3 floats).
CHANNELS = {"vector2": 2, "vector3": 3, "color3": 3, "color4": 3, "vector4": 3}
LOSSY_TYPES = frozenset({"color4", "vector4"})
LOSSY_NOTE = "Blender sockets carry three channels, so the 4th (alpha or w) is dropped"


def finish(b: RecipeBuilder, ref: SocketRef, out_type: str, hook: str = "") -> Recipe:
    """The recipe with output ``out``, marked inexact for 4-channel types."""
    lossy = out_type in LOSSY_TYPES or any(t in LOSSY_TYPES for t in b.ins.values())
    return b.recipe({"out": ref}, exact=not lossy, note=LOSSY_NOTE if lossy else "", hook=hook)


# -- component-wise operations ------------------------------------------------------------------------------
Scalar = Callable[[RecipeBuilder, dict[str, Operand]], SocketRef]
Vector = Callable[[RecipeBuilder, dict[str, Operand]], SocketRef]


def componentwise(b: RecipeBuilder, names: tuple[str, ...], channels: int, scalar: Scalar) -> SocketRef:
    """Separate every vector operand, apply the scalar recipe per channel, combine (z stays 0 for vector2)."""
    parts: dict[str, list[Operand]] = {}
    for name in names:
        if b.ins[name] in SCALAR_TYPES:
            parts[name] = [I(name)] * channels
        else:
            parts[name] = list(b.separate(I(name), channels))
    return b.combine([scalar(b, {n: parts[n][i] for n in names}) for i in range(channels)])


def elementwise(names: tuple[str, ...], scalar: Scalar, vector: Vector | None = None, z_fix: str = "never"
                ) -> Callable[[NodeDef], Recipe | None]:
    """A recipe function for an operation applied per channel, with float operands broadcast (``FA`` variants).

    ``vector`` builds the 3D version from Vector Math; without it the scalar recipe runs per component.
    ``z_fix``: when the vector2 result needs z forced back to 0: "never", "float" (a float operand, broadcast
    into z, makes it non-zero) or "always" (the operation maps 0 to non-zero).
    """

    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        out = outs.get("out")
        if len(outs) != 1 or any(n not in ins for n in names):
            return None
        b = RecipeBuilder(nd)
        operands: dict[str, Operand] = {n: I(n) for n in names}
        if out in SCALAR_TYPES:
            if any(ins[n] not in SCALAR_TYPES for n in names):
                return None
            return finish(b, scalar(b, operands), out)
        if out not in CHANNELS or any(ins[n] not in (out, "float") for n in names):
            return None
        if vector is None:
            return finish(b, componentwise(b, names, CHANNELS[out], scalar), out)
        ref = vector(b, operands)
        has_float = any(ins[n] == "float" for n in names)
        if out == "vector2" and (z_fix == "always" or (z_fix == "float" and has_float)):
            ref = b.zero_z(ref)
        return finish(b, ref, out)

    return recipe


def _math(op: str, *names: str) -> Scalar:
    return lambda b, o: b.math(op, *(o[n] for n in names))


def _vmath(op: str, *names: str) -> Vector:
    return lambda b, o: b.vmath(op, *(o[n] for n in names))


def _unary(float_op: str, vector_op: str | None = None, z_fix: str = "never") -> Callable[[NodeDef], Recipe | None]:
    return elementwise(("in",), _math(float_op, "in"), _vmath(vector_op, "in") if vector_op else None, z_fix)


def _binary(float_op: str, vector_op: str | None = None, z_fix: str = "never") -> Callable[[NodeDef], Recipe | None]:
    names = ("in1", "in2")
    return elementwise(names, _math(float_op, *names), _vmath(vector_op, *names) if vector_op else None, z_fix)


def _round_scalar(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    # trunc(x + 0.5*sign(x)): halves go away from zero, as OSL's round does (Blender's ROUND is floor(x + 0.5)).
    return b.math("TRUNC", b.math("MULTIPLY_ADD", b.math("SIGN", o["in"]), 0.5, o["in"]))


def _round_vector(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    # sign(x) * floor(|x| + 0.5): Vector Math has no trunc.
    floored = b.vmath("FLOOR", b.vmath("ADD", b.vmath("ABSOLUTE", o["in"]), (0.5, 0.5, 0.5)))
    return b.vmath("MULTIPLY", floored, b.vmath("SIGN", o["in"]))


def _modulo_vector(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    # x - y*floor(x/y), the floored modulo of GLSL mod(); Vector Math MODULO is truncated.
    quotient = b.vmath("FLOOR", b.vmath("DIVIDE", o["in1"], o["in2"]))
    return b.vmath("SUBTRACT", o["in1"], b.vmath("MULTIPLY", quotient, o["in2"]))


def _clamp_scalar(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    # MINMAX mode is min(max(x, low), high), also when low > high (measured), like GLSL clamp.
    return b.node("ShaderNodeClamp", {"clamp_type": "MINMAX"}, Value=o["in"], Min=o["low"], Max=o["high"]), "Result"


def _clamp_vector(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    return b.vmath("MINIMUM", b.vmath("MAXIMUM", o["in"], o["low"]), o["high"])


def _ln_scalar(b: RecipeBuilder, o: dict[str, Operand]) -> SocketRef:
    return b.math("LOGARITHM", o["in"], pymath.e)  # log(x)/log(e): within 1 ulp of log(x)


def _reduce(op: str, names: tuple[str, ...], output: str) -> Callable[[NodeDef], Recipe | None]:
    """Vector products and lengths. vector4 reduces over four components in channel4.py; one reaching here
    reduces over x, y, z (marked inexact)."""

    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        if any(ins.get(n) not in ("vector2", "vector3", "vector4") for n in names) or len(outs) != 1:
            return None
        b = RecipeBuilder(nd)
        return finish(b, b.vmath(op, *(I(n) for n in names), output=output), outs["out"])

    return recipe


# -- closures: MaterialX adds and weights BSDF/EDF/VDF and shaders too ----------------------------------------
SHADER_CLOSURES = frozenset({"BSDF", "EDF", "VDF", "surfaceshader", "volumeshader"})  # not displacement
CLAMPED_NOTE = "Blender's Mix Shader clamps the weight to [0, 1]"


def _closure_add(nd: NodeDef) -> Recipe | None:
    ins, outs = port_types(nd)
    if outs.get("out") not in SHADER_CLOSURES or ins.get("in1") != outs["out"] or ins.get("in2") != outs["out"]:
        return None
    b = RecipeBuilder(nd)
    key = b.node("ShaderNodeAddShader", Shader=I("in1"), Shader_001=I("in2"))
    return b.recipe({"out": (key, "Shader")})


# Rec. 709 luminance, the working space's: a colour weight's brightness
_LUMINANCE = (0.2126, 0.7152, 0.0722)
TINT_NOTE = ("Blender can't tint a closure by a colour (a Mix Shader factor is one float): the colour's luminance "
             "weights it, exact for grey weights in [0, 1]; a coloured one keeps its brightness, not its hue")


def _closure_multiply(nd: NodeDef) -> Recipe | None:
    """A closure times a float weight is a Mix Shader with nothing on the other side. A colour weight
    (multiply_bsdfC/edfC/vdfC) has no Blender equivalent: Cycles closures carry a colour weight, but no node sets
    it but a closure's own colour inputs; its luminance weights the Mix Shader instead (approximate), unless the
    import pushes the tint into the closures' colour inputs (imp/tint.py: exact where the closures are linear in
    them), which makes this node a pass-through (table/tint.py TINT_HOOK)."""
    ins, outs = port_types(nd)
    if outs.get("out") not in SHADER_CLOSURES or ins.get("in1") != outs["out"] or ins.get("in2") not in (
            "float", "color3"):
        return None
    b = RecipeBuilder(nd)
    weight = I("in2") if ins["in2"] == "float" else b.vmath("DOT_PRODUCT", I("in2"), _LUMINANCE, output="Value")
    key = b.node("ShaderNodeMixShader", Fac=weight, Shader_001=I("in1"))
    return b.recipe({"out": (key, "Shader")}, exact=False,
                    note=CLAMPED_NOTE if ins["in2"] == "float" else f"{TINT_NOTE}; {CLAMPED_NOTE}")


def first_of(*fns: Callable[[NodeDef], Recipe | None]) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        return next((r for r in (fn(nd) for fn in fns) if r is not None), None)

    return recipe


ENTRIES = (
    Entry("add", first_of(_closure_add, _binary("ADD", "ADD", z_fix="float")), doc="Math/Vector Math Add; Add Shader"),
    Entry("subtract", _binary("SUBTRACT", "SUBTRACT", z_fix="float"), doc="Math/Vector Math Subtract"),
    Entry("multiply", first_of(_closure_multiply, _binary("MULTIPLY", "MULTIPLY")),
          doc="Math/Vector Math Multiply; a closure by a float weight: Mix Shader (by a colour: pushed into the "
              "closures' colours where exact, imp/tint.py; else its luminance)"),
    Entry("divide", _binary("DIVIDE", "DIVIDE"), doc="Math/Vector Math Divide (x/0 gives 0)"),
    Entry("modulo", elementwise(("in1", "in2"), _math("FLOORED_MODULO", "in1", "in2"), _modulo_vector),
          doc="Math Floored Modulo; vectors x - y*floor(x/y)"),
    Entry("power", _binary("POWER", "POWER", z_fix="always"), doc="Math/Vector Math Power"),
    Entry("max", _binary("MAXIMUM", "MAXIMUM", z_fix="float"), doc="Math/Vector Math Maximum"),
    Entry("min", _binary("MINIMUM", "MINIMUM", z_fix="float"), doc="Math/Vector Math Minimum"),
    Entry("absval", _unary("ABSOLUTE", "ABSOLUTE"), doc="Math/Vector Math Absolute"),
    Entry("sign", _unary("SIGN", "SIGN"), doc="Math/Vector Math Sign"),
    Entry("floor", _unary("FLOOR", "FLOOR"), doc="Math/Vector Math Floor"),
    Entry("ceil", _unary("CEIL", "CEIL"), doc="Math/Vector Math Ceil"),
    Entry("fract", _unary("FRACT", "FRACTION"), doc="Math Fract / Vector Math Fraction"),
    Entry("round", elementwise(("in",), _round_scalar, _round_vector), doc="halves away from zero"),
    Entry("sin", _unary("SINE", "SINE"), doc="Math/Vector Math Sine"),
    Entry("cos", _unary("COSINE", "COSINE", z_fix="always"), doc="Math/Vector Math Cosine"),
    Entry("tan", _unary("TANGENT", "TANGENT"), doc="Math/Vector Math Tangent"),
    Entry("asin", _unary("ARCSINE"), doc="Math Arcsine, per component"),
    Entry("acos", _unary("ARCCOSINE"), doc="Math Arccosine, per component"),
    Entry("atan2", elementwise(("iny", "inx"), _math("ARCTAN2", "iny", "inx")), doc="Math Arctan2(iny, inx)"),
    Entry("sqrt", _unary("SQRT"), doc="Math Square Root, per component"),
    Entry("exp", _unary("EXPONENT"), doc="Math Exponent, per component"),
    Entry("ln", elementwise(("in",), _ln_scalar), doc="Math Logarithm base e, per component"),
    Entry("invert", elementwise(("amount", "in"), _math("SUBTRACT", "amount", "in"),
                                _vmath("SUBTRACT", "amount", "in"), z_fix="float"), doc="amount - in"),
    Entry("clamp", elementwise(("in", "low", "high"), _clamp_scalar, _clamp_vector, z_fix="float"),
          doc="Clamp (Min Max); vectors max then min"),
    Entry("magnitude", _reduce("LENGTH", ("in",), "Value"), doc="Vector Math Length"),
    Entry("normalize", _reduce("NORMALIZE", ("in",), "Vector"), doc="Vector Math Normalize"),
    Entry("distance", _reduce("DISTANCE", ("in1", "in2"), "Value"), doc="Vector Math Distance"),
    Entry("dotproduct", _reduce("DOT_PRODUCT", ("in1", "in2"), "Value"), doc="Vector Math Dot Product"),
    Entry("crossproduct", _reduce("CROSS_PRODUCT", ("in1", "in2"), "Vector"), doc="Vector Math Cross Product"),
)


def register_family() -> None:
    register(*(Entry(e.category, e.recipe, doc=e.doc, family="math") for e in ENTRIES))
