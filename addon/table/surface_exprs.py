"""A small expression language for parameter conversions: one tree, two readings.

``evaluate`` computes an Expr in Python exactly as Blender's math nodes would (safe division and power,
component-wise vectors, broadcast floats); ``recipe_builder.RecipeBuilder`` compiles the same tree into
those nodes. surfaces.py writes every conversion in it, so the documented formula, the tested Python function
and the Blender recipe are one object. Pure Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

Num = float | tuple[float, ...]
LUMA_REC709 = (0.2126, 0.7152, 0.0722)  # MaterialX default luma coefficients (lin_rec709)


@dataclass(frozen=True, eq=False)
class Expr:
    """A node of a small math DAG. ``op`` is "in" (a MaterialX input), "const", or an operation below.

    Identity, not structure, is equality: conversions reuse subexpressions (Newton steps use x three times), so
    every walk memoises by node and a structural hash would be exponential in the depth."""

    op: str
    args: tuple = ()

    def __add__(self, o: ExprLike) -> Expr:
        return Expr("add", (self, E(o)))

    def __radd__(self, o: ExprLike) -> Expr:
        return Expr("add", (E(o), self))

    def __sub__(self, o: ExprLike) -> Expr:
        return Expr("sub", (self, E(o)))

    def __rsub__(self, o: ExprLike) -> Expr:
        return Expr("sub", (E(o), self))

    def __mul__(self, o: ExprLike) -> Expr:
        return Expr("mul", (self, E(o)))

    def __rmul__(self, o: ExprLike) -> Expr:
        return Expr("mul", (E(o), self))

    def __truediv__(self, o: ExprLike) -> Expr:
        return Expr("div", (self, E(o)))

    def __rtruediv__(self, o: ExprLike) -> Expr:
        return Expr("div", (E(o), self))

    def __pow__(self, o: ExprLike) -> Expr:
        return Expr("pow", (self, E(o)))


# What E() wraps: an Expr, a number, or a vector of numbers (a tuple or list).
ExprLike = Expr | float | Sequence[float]
# Input values an Expr is evaluated on: numbers and vectors (vector2 gains z = 0).
InputValue = float | Sequence[float]


def E(v: ExprLike) -> Expr:  # noqa: N802  (short: it wraps every literal in the tables)
    """Wrap a constant (float or 3-tuple) as an Expr; Exprs pass through."""
    if isinstance(v, Expr):
        return v
    if isinstance(v, (tuple, list)):
        return Expr("const", (tuple(float(c) for c in v),))
    return Expr("const", (float(v),))


def I(name: str) -> Expr:  # noqa: E743, N802  (reads like the input it names)
    return Expr("in", (name,))


def op(name: str, *args: ExprLike) -> Expr:
    return Expr(name, tuple(E(a) for a in args))


def lerp(a: ExprLike, b: ExprLike, t: ExprLike) -> Expr:
    return op("lerp", a, b, t)


def minimum(a: ExprLike, b: ExprLike) -> Expr:
    return op("min", a, b)


def maximum(a: ExprLike, b: ExprLike) -> Expr:
    return op("max", a, b)


def clamp(a: ExprLike, lo: ExprLike = 0.0, hi: ExprLike = 1.0) -> Expr:
    return minimum(maximum(a, lo), hi)


def select(cond: ExprLike, if_true: ExprLike, if_false: ExprLike) -> Expr:
    """cond is 0 or 1 (from lt/gt): picks exactly one branch."""
    return lerp(if_false, if_true, cond)


def lt(a: ExprLike, b: ExprLike) -> Expr:
    return op("lt", a, b)


def gt(a: ExprLike, b: ExprLike) -> Expr:
    return op("gt", a, b)


def max3(a: ExprLike) -> Expr:
    return maximum(maximum(op("x", a), op("y", a)), op("z", a))


def luminance(a: ExprLike) -> Expr:
    return op("dot", a, LUMA_REC709)


VECTOR_TYPES = frozenset({"color3", "vector3", "vector2", "color4", "vector4"})
UNARY = frozenset({"sqrt", "ln", "exp", "abs", "acos", "degrees", "x", "y", "z", "normalmap"})
GEOMETRY_OPS = frozenset({"geo_normal", "geo_incoming", "geo_tangent"})  # values that need the surface


def expr_kind(e: Expr, input_types: Mapping[str, str], memo: dict[int, tuple[Expr, str]] | None = None) -> str:
    """'v' (three components) or 'f' (one), given the MaterialX types of the inputs. ``memo`` (by identity,
    holding each Expr so its id can't be reused) may be shared between calls on the same input types."""
    memo = {} if memo is None else memo
    hit = memo.get(id(e))
    if hit is not None:
        return hit[1]
    if e.op == "in":
        got = "v" if input_types.get(e.args[0], "float") in VECTOR_TYPES else "f"
    elif e.op == "const":
        got = "v" if isinstance(e.args[0], tuple) else "f"
    elif e.op in ("dot", "lt", "gt", "length") or e.op in UNARY - {"normalmap"}:
        got = "f"
    elif e.op in ("vec", "normalmap") or e.op in GEOMETRY_OPS:
        got = "v"
    else:
        got = "v" if any(expr_kind(a, input_types, memo) == "v" for a in e.args) else "f"
    memo[id(e)] = (e, got)
    return got


def _safe_pow(a: float, b: float) -> float:
    # Blender's safe_powf: a negative base with a non-integer exponent gives 0, never NaN.
    if a < 0.0 and b != float(int(b)):
        return 0.0
    try:
        return a**b
    except ZeroDivisionError:
        return 0.0


_FLOAT_OPS: dict[str, Callable[..., float]] = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b if b != 0.0 else 0.0,  # Blender's Math and Vector Math divide safely
    "pow": _safe_pow,
    "min": min,
    "max": max,
    "lt": lambda a, b: 1.0 if a < b else 0.0,
    "gt": lambda a, b: 1.0 if a > b else 0.0,
    "lerp": lambda a, b, t: (1.0 - t) * a + t * b,
    "sqrt": lambda a: math.sqrt(a) if a > 0.0 else 0.0,
    "ln": lambda a: math.log(a) if a > 0.0 else 0.0,
    "exp": math.exp,
    "abs": abs,
    "acos": lambda a: math.acos(min(max(a, -1.0), 1.0)),
    "degrees": math.degrees,
}


def evaluate(e: Expr, values: Mapping[str, InputValue | None], memo: dict[int, Num | None] | None = None
             ) -> Num | None:
    """The value of an expression, computed as Blender's nodes compute it (safe division, safe power, vectors
    component-wise, floats broadcast). None when it reads an input without a value or needs the geometry."""
    memo = {} if memo is None else memo
    if id(e) not in memo:
        memo[id(e)] = _evaluate(e, values, memo)
    return memo[id(e)]


def _evaluate(e: Expr, values: Mapping[str, InputValue | None], memo: dict[int, Num | None]) -> Num | None:
    if e.op == "in":
        v = values.get(e.args[0])
        if v is None:
            return None
        if isinstance(v, (tuple, list)):
            return tuple(float(c) for c in (*v, 0.0, 0.0)[:3])  # vector2 gains z = 0, as in Blender
        return float(v)
    if e.op == "const":
        return e.args[0]
    if e.op == "normalmap" or e.op in GEOMETRY_OPS:
        return None
    args = [evaluate(a, values, memo) for a in e.args]
    if any(a is None for a in args):
        return None
    if e.op == "dot":
        a, b = (_vec(x) for x in args)
        return sum(p * q for p, q in zip(a, b, strict=True))
    if e.op in ("x", "y", "z"):
        return _vec(args[0])["xyz".index(e.op)]
    if e.op == "length":
        return math.hypot(*_vec(args[0]))
    if e.op == "vec":
        return tuple(float(a) for a in args)
    fn = _FLOAT_OPS[e.op]
    if e.op == "lerp" and not isinstance(args[2], tuple):
        t = args[2]
        if not any(isinstance(a, tuple) for a in args[:2]):
            return fn(args[0], args[1], t)
        return tuple(fn(p, q, t) for p, q in zip(_vec(args[0]), _vec(args[1]), strict=True))
    if not any(isinstance(a, tuple) for a in args):
        return fn(*args)
    return tuple(fn(*parts) for parts in zip(*(_vec(a) for a in args), strict=True))


def _vec(v: Num) -> tuple[float, float, float]:
    return v if isinstance(v, tuple) else (v, v, v)


def expr_inputs(e: Expr, memo: dict[int, frozenset[str]] | None = None) -> frozenset[str]:
    """The MaterialX inputs an expression reads."""
    memo = {} if memo is None else memo
    got = memo.get(id(e))
    if got is None:
        if e.op == "in":
            got = frozenset({e.args[0]})
        elif e.op == "const" or not e.args:
            got = frozenset()
        else:
            got = frozenset().union(*(expr_inputs(a, memo) for a in e.args))
        memo[id(e)] = got
    return got
