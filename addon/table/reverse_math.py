"""The Math and Vector Math operations the table's one-node recipes don't read back (reverse.py sends them
here), as graphs of stdlib nodes computing Cycles' formulas (svm math_util.h; up to float rounding):

- Math: INVERSE_SQRT (0 for a <= 0), COMPARE (|a - b| <= max(c, 1e-5)), SMOOTH_MIN/MAX (Cycles' cubic smooth
  minimum), TRUNC, MODULO (truncated: a - b trunc(a / b), 0 for b = 0), WRAP, SNAP (0 for b = 0), PINGPONG,
  ARCTANGENT (atan2(a, 1)), SINH/COSH/TANH (through exp; TANH on a clamped to +-40, where it is +-1 in float),
  RADIANS/DEGREES; the Clamp flag is a clamp after.
- Vector Math: PROJECT, REFLECT, REFRACT (safe-normalised b, 0 under total internal reflection), FACEFORWARD,
  MODULO, WRAP, SNAP per component. Blender's per-component safe divisions give 0 where a divisor component
  is 0; MaterialX divides by it: warned where a divisor is 0 or linked.
"""

from __future__ import annotations

import math

from ..exp.records import GNode
from .reverse_graph import Graph
from .reverse_nodes import Expansion, Feed, linked, sock, triple, val, value_of


def _trunc(g: Graph, x: Feed, t: str) -> Feed:
    """sign(x) floor(|x|): truncation toward 0."""
    return g.add(f"ND_multiply_{t}", in1=g.add(f"ND_sign_{t}", **{"in": x}),
                 in2=g.add(f"ND_floor_{t}", **{"in": g.add(f"ND_absval_{t}", **{"in": x})}))


def _zero_divisor(g: Graph, node: GNode, ident: str, what: str) -> None:
    if linked(node, ident) or 0.0 in triple(value_of(node, ident, (1.0,))):
        g.warnings.append(f"{what}: Blender gives 0 where {ident} is 0; MaterialX divides by it")


def _fmod(g: Graph, a: Feed, b: Feed, t: str) -> Feed:
    return g.add(f"ND_subtract_{t}", in1=a, in2=g.add(f"ND_multiply_{t}", in1=b, in2=_trunc(
        g, g.add(f"ND_divide_{t}", in1=a, in2=b), t)))


def _wrap(g: Graph, v: Feed, hi: Feed, lo: Feed, t: str) -> Feed:
    span = g.add(f"ND_subtract_{t}", in1=hi, in2=lo)
    steps = g.add(f"ND_floor_{t}", **{"in": g.add(f"ND_divide_{t}", in1=g.add(f"ND_subtract_{t}", in1=v, in2=lo),
                                                  in2=span)})
    return g.add(f"ND_subtract_{t}", in1=v, in2=g.add(f"ND_multiply_{t}", in1=span, in2=steps))


def _snap(g: Graph, a: Feed, b: Feed, t: str) -> Feed:
    return g.add(f"ND_multiply_{t}", in1=g.add(f"ND_floor_{t}", **{"in": g.add(f"ND_divide_{t}", in1=a, in2=b)}),
                 in2=b)


def _exp(g: Graph, x: Feed) -> Feed:
    return g.add("ND_exp_float", **{"in": x})


def _neg(g: Graph, x: Feed) -> Feed:
    return g.add("ND_multiply_float", in1=x, in2=val(-1.0))


def _smooth_min(g: Graph, a: Feed, b: Feed, k: Feed) -> Feed:
    """min(a, b) - h^3 k / 6 with h = max(k - |a - b|, 0) / k; plain min for k = 0."""
    low = g.add("ND_min_float", in1=a, in2=b)
    h = g.add("ND_divide_float", in1=g.add("ND_max_float", in1=g.add("ND_subtract_float", in1=k, in2=g.add(
        "ND_absval_float", **{"in": g.add("ND_subtract_float", in1=a, in2=b)})), in2=val(0.0)), in2=k)
    h3 = g.add("ND_multiply_float", in1=g.add("ND_multiply_float", in1=h, in2=h), in2=h)
    smooth = g.add("ND_subtract_float", in1=low, in2=g.add("ND_multiply_float", in1=h3, in2=g.add(
        "ND_multiply_float", in1=k, in2=val(1.0 / 6.0))))
    return g.add("ND_ifequal_float", value1=k, value2=val(0.0), in1=low, in2=smooth)


def _math_op(g: Graph, node: GNode, op: str) -> Feed | None:
    a, b, c = sock("Value"), sock("Value_001"), sock("Value_002")
    if op == "INVERSE_SQRT":
        inv = g.add("ND_divide_float", in1=val(1.0), in2=g.add("ND_sqrt_float", **{"in": a}))
        return g.add("ND_ifgreater_float", value1=a, value2=val(0.0), in1=inv, in2=val(0.0))
    if op == "COMPARE":
        gap = g.add("ND_absval_float", **{"in": g.add("ND_subtract_float", in1=a, in2=b)})
        eps = g.add("ND_max_float", in1=c, in2=val(1e-5))
        return g.add("ND_ifgreater_float", value1=gap, value2=eps, in1=val(0.0), in2=val(1.0))
    if op == "SMOOTH_MIN":
        return _smooth_min(g, a, b, c)
    if op == "SMOOTH_MAX":
        return _neg(g, _smooth_min(g, _neg(g, a), _neg(g, b), c))
    if op == "TRUNC":
        return _trunc(g, a, "float")
    if op == "MODULO":
        return g.add("ND_ifequal_float", value1=b, value2=val(0.0), in1=val(0.0), in2=_fmod(g, a, b, "float"))
    if op == "WRAP":
        span = g.add("ND_subtract_float", in1=b, in2=c)
        return g.add("ND_ifequal_float", value1=span, value2=val(0.0), in1=c, in2=_wrap(g, a, b, c, "float"))
    if op == "SNAP":
        return g.add("ND_ifequal_float", value1=b, value2=val(0.0), in1=val(0.0), in2=_snap(g, a, b, "float"))
    if op == "PINGPONG":
        twice = g.add("ND_multiply_float", in1=b, in2=val(2.0))
        x = g.add("ND_divide_float", in1=g.add("ND_subtract_float", in1=a, in2=b), in2=twice)
        frac = g.add("ND_subtract_float", in1=x, in2=g.add("ND_floor_float", **{"in": x}))
        pp = g.add("ND_absval_float", **{"in": g.add("ND_subtract_float", in1=g.add(
            "ND_multiply_float", in1=frac, in2=twice), in2=b)})
        return g.add("ND_ifequal_float", value1=b, value2=val(0.0), in1=val(0.0), in2=pp)
    if op == "ARCTANGENT":
        return g.add("ND_atan2_float", iny=a, inx=val(1.0))
    if op in ("SINH", "COSH"):
        e, ne = _exp(g, a), _exp(g, _neg(g, a))
        both = g.add("ND_subtract_float" if op == "SINH" else "ND_add_float", in1=e, in2=ne)
        return g.add("ND_multiply_float", in1=both, in2=val(0.5))
    if op == "TANH":
        e2 = _exp(g, g.add("ND_multiply_float", in1=g.add("ND_clamp_float", **{"in": a, "low": val(-40.0),
                                                                              "high": val(40.0)}), in2=val(2.0)))
        return g.add("ND_divide_float", in1=g.add("ND_subtract_float", in1=e2, in2=val(1.0)),
                     in2=g.add("ND_add_float", in1=e2, in2=val(1.0)))
    if op in ("RADIANS", "DEGREES"):
        return g.add("ND_multiply_float", in1=a, in2=val(math.pi / 180.0 if op == "RADIANS" else 180.0 / math.pi))
    return None


MATH_OPS = frozenset({"INVERSE_SQRT", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "TRUNC", "MODULO", "WRAP", "SNAP",
                      "PINGPONG", "ARCTANGENT", "SINH", "COSH", "TANH", "RADIANS", "DEGREES"})


def math_node(node: GNode) -> Expansion | None:
    g = Graph(node)
    out = _math_op(g, node, str(node.props.get("operation")))
    if out is None:
        return None
    if node.props.get("use_clamp"):
        out = g.add("ND_clamp_float", **{"in": out})
    return g.expansion({"Value": out})


def _safe_normalize(g: Graph, v: Feed) -> Feed:
    length = g.add("ND_magnitude_vector3", **{"in": v})
    unit = g.add("ND_divide_vector3FA", in1=v, in2=length)
    return g.add("ND_ifequal_vector3", value1=length, value2=val(0.0), in1=val((0.0, 0.0, 0.0)), in2=unit)


def _vector_op(g: Graph, node: GNode, op: str) -> Feed | None:
    a, b, c = sock("Vector"), sock("Vector_001"), sock("Vector_002")
    t = "vector3"
    if op == "PROJECT":
        len2 = g.add("ND_dotproduct_vector3", in1=b, in2=b)
        proj = g.add("ND_multiply_vector3FA", in1=b, in2=g.add("ND_divide_float", in1=g.add(
            "ND_dotproduct_vector3", in1=a, in2=b), in2=len2))
        return g.add("ND_ifequal_vector3", value1=len2, value2=val(0.0), in1=val((0.0, 0.0, 0.0)), in2=proj)
    if op == "REFLECT":
        n = _safe_normalize(g, b)
        twice = g.add("ND_multiply_float", in1=g.add("ND_dotproduct_vector3", in1=n, in2=a), in2=val(2.0))
        return g.add("ND_subtract_vector3", in1=a, in2=g.add("ND_multiply_vector3FA", in1=n, in2=twice))
    if op == "REFRACT":
        n = _safe_normalize(g, b)
        eta = sock("Scale")
        d = g.add("ND_dotproduct_vector3", in1=n, in2=a)
        k = g.add("ND_subtract_float", in1=val(1.0), in2=g.add("ND_multiply_float", in1=g.add(
            "ND_multiply_float", in1=eta, in2=eta), in2=g.add("ND_subtract_float", in1=val(1.0), in2=g.add(
                "ND_multiply_float", in1=d, in2=d))))
        bend = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=eta, in2=d),
                     in2=g.add("ND_sqrt_float", **{"in": g.add("ND_max_float", in1=k, in2=val(0.0))}))
        r = g.add("ND_subtract_vector3", in1=g.add("ND_multiply_vector3FA", in1=a, in2=eta),
                  in2=g.add("ND_multiply_vector3FA", in1=n, in2=bend))
        return g.add("ND_ifgreatereq_vector3", value1=k, value2=val(0.0), in1=r, in2=val((0.0, 0.0, 0.0)))
    if op == "FACEFORWARD":
        flipped = g.add("ND_multiply_vector3FA", in1=a, in2=val(-1.0))
        return g.add("ND_ifgreatereq_vector3", value1=g.add("ND_dotproduct_vector3", in1=c, in2=b),
                      value2=val(0.0), in1=flipped, in2=a)
    if op == "MODULO":
        _zero_divisor(g, node, "Vector_001", "Vector Math Modulo")
        return _fmod(g, a, b, t)
    if op == "WRAP":
        if linked(node, "Vector_001") or linked(node, "Vector_002") or any(
                x == y for x, y in zip(triple(value_of(node, "Vector_001", (1.0,) * 3)),
                                       triple(value_of(node, "Vector_002", (0.0,) * 3)), strict=False)):
            g.warnings.append("Vector Math Wrap: Blender gives Min where Max = Min; MaterialX divides by 0")
        return _wrap(g, a, b, c, t)
    if op == "SNAP":
        _zero_divisor(g, node, "Vector_001", "Vector Math Snap")
        return _snap(g, a, b, t)
    return None


VECTOR_OPS = frozenset({"PROJECT", "REFLECT", "REFRACT", "FACEFORWARD", "MODULO", "WRAP", "SNAP"})


def vector_math_node(node: GNode) -> Expansion | None:
    g = Graph(node)
    out = _vector_op(g, node, str(node.props.get("operation")))
    return None if out is None else g.expansion({"Vector": out})
