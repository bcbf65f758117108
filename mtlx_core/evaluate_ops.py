"""The operator table of the constant evaluator: one Python function per node category implemented in code.

Only categories whose nodedefs MaterialX implements in shading-language source (genglsl/genosl) need an entry:
nodes with a functional nodegraph (``stdlib_ng.mtlx``) are evaluated through that graph by ``evaluate.py``.
A few graph-implemented categories (contrast, range, safepower, smoothstep on vectors, place2d, …) have an entry
too, used only when no implementation graph is loaded for the matched nodedef (a document-local nodedef, or a
library without ``stdlib_ng.mtlx``).

Formulas follow ``libraries/stdlib/genglsl`` (and genosl where GLSL is undefined):

* ``modulo`` is GLSL ``mod``: ``x - y*floor(x/y)``; ``round`` rounds halves away from zero (C/OSL ``round``);
  ``sign(0) = 0``; ``power`` follows C ``pow`` (OSL), ``pow(0, -1) = inf``.
* Domain errors give IEEE results, as on a GPU: ``x/0 = ±inf``, ``0/0 = nan``, ``sqrt(-1) = nan``,
  ``ln(0) = -inf``.
* Matrices are flat row-major tuples with MaterialX's row-vector convention: ``transformmatrix`` is ``v * M``,
  ``multiply`` is ``in1 * in2``, ``divide`` is ``in1 * inverse(in2)``, ``extract`` on a matrix returns a row,
  ``creatematrix`` takes rows.
* ``splitlr``/``splittb`` use ``aastep`` with a zero filter width (a single point has no footprint), which is a
  step: ``texcoord >= center`` selects the right/top value.
* ``luminance``/``saturate`` use the ``lumacoeffs`` input (default: ACEScg), as the nodedef says.
* The noises (``noise*``, ``fractal*``, ``cellnoise*``, ``worleynoise*``) are mtlx_core/noise.py's float32 port
  of MaterialX's: cell noise bit for bit, the others within 1e-6 of MaterialX's generated OSL.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass

from .noise import NOISE_OPS
from .values import VECTOR_SIZES, Value


class OpError(Exception):
    """An operator can't produce a value for these inputs; the evaluator adds the node's location."""


@dataclass(frozen=True)
class Args:
    """What an operator sees: input values by name, their types, the output type and the output names."""

    values: dict[str, Value]
    types: dict[str, str]
    out: str
    outputs: tuple[str, ...] = ("out",)

    def __getitem__(self, name: str) -> Value:
        try:
            return self.values[name]
        except KeyError:
            raise OpError(f"input '{name}' has no value and no default") from None


Op = Callable[[Args], "Value | dict[str, Value]"]


# -- IEEE-style scalar helpers ------------------------------------------------------------------------------
def _div(a: float, b: float) -> float:
    try:
        return a / b
    except ZeroDivisionError:
        if a == 0 or a != a:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _finite(f: Callable[[float], float]) -> Callable[[float], float]:
    """A float-valued rounding function that passes inf and nan through instead of raising."""
    return lambda x: float(f(x)) if math.isfinite(x) else x


_floor, _ceil = _finite(math.floor), _finite(math.ceil)
_round = _finite(lambda x: math.copysign(math.floor(abs(x) + 0.5), x))  # halves away from zero, as C round


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


def _mod(a: float, b: float) -> float:
    return a - b * _floor(_div(a, b))


def _pow(a: float, b: float) -> float:
    if a == 0 and b < 0:
        return math.inf
    try:
        return math.pow(a, b)
    except ValueError:
        return math.nan
    except OverflowError:
        return math.inf


def _safe(f: Callable[[float], float], overflow: float = math.inf) -> Callable[[float], float]:
    """Wrap a math function so domain errors give nan (and log(0) gives -inf) instead of raising."""
    def g(x: float) -> float:
        try:
            return f(x)
        except ValueError:
            return -math.inf if f is math.log and x == 0 else math.nan
        except OverflowError:
            return overflow
    return g


def _smoothstep(x: float, low: float, high: float) -> float:
    # mx_smoothstep_float: the edges are tested first, so low == high is a step, not 0/0.
    if x >= high:
        return 1.0
    if x <= low:
        return 0.0
    t = min(max(_div(x - low, high - low), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def _mix(bg: float, fg: float, m: float) -> float:
    return bg * (1.0 - m) + fg * m  # GLSL mix(x, y, a) = x*(1-a) + y*a


def _remap(x: float, inlow: float, inhigh: float, outlow: float, outhigh: float) -> float:
    return outlow + _div((x - inlow) * (outhigh - outlow), inhigh - inlow)


# -- element-wise application with float broadcast (the ...FA nodedef variants) ------------------------------
def ew(f: Callable[..., Value], *xs: Value) -> Value:
    """Apply f per channel; scalar arguments are broadcast to the length of the tuple arguments."""
    n = max((len(x) for x in xs if isinstance(x, tuple)), default=0)
    if n == 0:
        return f(*xs)
    cols = [x if isinstance(x, tuple) else (x,) * n for x in xs]
    return tuple(f(*t) for t in zip(*cols, strict=True))


def _unary(f: Callable[[float], Value], name: str = "in") -> Op:
    return lambda a: ew(f, a[name])


def _binary(f: Callable[[float, float], Value]) -> Op:
    return lambda a: ew(f, a["in1"], a["in2"])


def _channels(v: Value) -> tuple:
    return v if isinstance(v, tuple) else (v,)


# -- vectors and matrices -----------------------------------------------------------------------------------
def _dot(x: tuple, y: tuple) -> float:
    return sum(p * q for p, q in zip(x, y, strict=True))


def _length(x: tuple) -> float:
    return math.sqrt(_dot(x, x))


def _normalize(x: tuple) -> tuple:
    n = _length(x)
    return tuple(_div(c, n) for c in x)


def _cross(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dim(m: tuple) -> int:
    return 3 if len(m) == 9 else 4


def _matmul(a: tuple, b: tuple) -> tuple:
    n = _dim(a)
    return tuple(sum(a[i * n + k] * b[k * n + j] for k in range(n)) for i in range(n) for j in range(n))


def _transpose(m: tuple) -> tuple:
    n = _dim(m)
    return tuple(m[j * n + i] for i in range(n) for j in range(n))


def _vecmat(v: tuple, m: tuple) -> tuple:
    n = _dim(m)
    return tuple(sum(v[i] * m[i * n + j] for i in range(n)) for j in range(n))


def _gauss_jordan(m: tuple) -> tuple[float, tuple | None]:
    """Determinant and inverse (None when singular) by Gauss-Jordan elimination with partial pivoting."""
    n = _dim(m)
    rows = [list(m[i * n:(i + 1) * n]) + [1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    det = 1.0
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(rows[r][col]))
        if rows[pivot][col] == 0:
            return 0.0, None
        if pivot != col:
            rows[col], rows[pivot] = rows[pivot], rows[col]
            det = -det
        p = rows[col][col]
        det *= p
        rows[col] = [x / p for x in rows[col]]
        for r in range(n):
            if r != col and rows[r][col] != 0:
                f = rows[r][col]
                rows[r] = [x - f * y for x, y in zip(rows[r], rows[col], strict=True)]
    return det, tuple(x for row in rows for x in row[n:])


def _inverse(m: tuple) -> tuple:
    inverse = _gauss_jordan(m)[1]
    if inverse is None:
        raise OpError("the matrix is singular and has no inverse")
    return inverse


def _is_matrix(type_name: str) -> bool:
    return type_name.startswith("matrix")


def _matrix_or(per_channel: Callable[[float, float], float], matrices: Callable[[tuple, tuple], tuple]) -> Op:
    """multiply/divide: a matrix product when both operands are matrices, else per channel."""
    def op(a: Args) -> Value:
        if _is_matrix(a.out) and _is_matrix(a.types.get("in2", "")):
            return matrices(a["in1"], a["in2"])
        return ew(per_channel, a["in1"], a["in2"])
    return op


def _transformmatrix(a: Args) -> Value:
    v, m = a["in"], a["mat"]
    padded = v + (1.0,) * (_dim(m) - len(v))  # vector2 by matrix33 and vector3 by matrix44 are homogeneous
    return _vecmat(padded, m)[: len(v)]


def _creatematrix(a: Args) -> Value:
    rows = [a[f"in{i}"] for i in range(1, 5) if f"in{i}" in a.values]
    if a.out == "matrix44" and len(rows[0]) == 3:
        rows = [(*r, 1.0 if i == 3 else 0.0) for i, r in enumerate(rows)]
    return tuple(x for r in rows for x in r)


def _extract(a: Args) -> Value:
    v, i = a["in"], a["index"]
    n = _dim(v) if _is_matrix(a.types.get("in", "")) else len(v)
    if not 0 <= i < n:
        raise OpError(f"extract index {i} is outside 0..{n - 1}")
    return v[i] if n == len(v) else v[i * n:(i + 1) * n]  # a matrix gives its row i


def _rotate2d(a: Args) -> Value:
    (x, y), r = a["in"], math.radians(a["amount"])
    sa, ca = math.sin(r), math.cos(r)
    return (ca * x + sa * y, -sa * x + ca * y)  # mx_rotate_vector2, sign convention as implemented


def _rotate3d(a: Args) -> Value:
    v, axis, r = a["in"], _normalize(a["axis"]), math.radians(a["amount"])
    s, c = math.sin(r), math.cos(r)
    cr, d = _cross(v, axis), _dot(axis, v)
    return tuple(v[i] * c + cr[i] * s + axis[i] * d * (1.0 - c) for i in range(3))


def _place2d(a: Args) -> Value:
    def rotate(v: Value) -> Value:
        return _rotate2d(Args({"in": v, "amount": a["rotate"]}, {}, "vector2"))
    centered = ew(operator.sub, a["texcoord"], a["pivot"])
    if a["operationorder"] == 0:  # SRT: -pivot, scale, rotate, translate, +pivot
        out = ew(operator.sub, rotate(ew(_div, centered, a["scale"])), a["offset"])
    else:  # TRS: -pivot, translate, rotate, scale, +pivot
        out = ew(_div, rotate(ew(operator.sub, centered, a["offset"])), a["scale"])
    return ew(operator.add, out, a["pivot"])


# -- colour -------------------------------------------------------------------------------------------------
def _hsvtorgb3(c: tuple) -> tuple:
    h, s, v = c
    if s < 0.0001:
        return (v, v, v)
    if not math.isfinite(h):
        return (math.nan,) * 3
    h = 6.0 * (h - _floor(h))
    hi = int(h)
    f = h - hi
    p, q, t = v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f))
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v)][hi] if hi < 5 else (v, p, q)


def _rgbtohsv3(c: tuple) -> tuple:
    r, g, b = c
    mn, mx = min(r, g, b), max(r, g, b)
    delta = mx - mn
    s = delta / mx if mx > 0.0 else 0.0
    if s <= 0.0:
        return (0.0, s, mx)
    if r >= mx:
        h = (g - b) / delta
    elif g >= mx:
        h = 2.0 + (b - r) / delta
    else:
        h = 4.0 + (r - g) / delta
    h *= 1.0 / 6.0
    return (h + 1.0 if h < 0.0 else h, s, mx)


def _rgb(f: Callable[[tuple], tuple]) -> Op:
    """Apply a colour function to RGB and keep alpha, as the color4 variants do."""
    return lambda a: f(a["in"][:3]) + a["in"][3:]


def _luminance(a: Args) -> Value:
    c = a["in"]
    y = _dot(c[:3], a["lumacoeffs"])
    return (y, y, y, *c[3:])


def _saturate(a: Args) -> Value:
    return ew(_mix, _luminance(a), a["in"], a["amount"])


def _hsvadjust(a: Args) -> Value:
    c, (dh, ds, dv) = a["in"], a["amount"]
    h, s, v = _rgbtohsv3(c[:3])
    return _hsvtorgb3((h + dh, s * ds, v * dv)) + c[3:]


def _range(a: Args) -> Value:
    def one(x: float, inlow: float, inhigh: float, gamma: float, outlow: float, outhigh: float) -> float:
        t = _remap(x, inlow, inhigh, 0.0, 1.0)
        t = _pow(abs(t), _div(1.0, gamma)) * _sign(t)
        t = _remap(t, 0.0, 1.0, outlow, outhigh)
        return min(max(t, outlow), outhigh) if a["doclamp"] else t
    return ew(one, a["in"], a["inlow"], a["inhigh"], a["gamma"], a["outlow"], a["outhigh"])


# -- compositing --------------------------------------------------------------------------------------------
def _blend(f: Callable[[float, float], float | None]) -> Op:
    """plus/minus/…: ``mix*f(fg, bg) + (1-mix)*bg`` per channel; f returns None where burn/dodge give 0."""
    def channel(m: float, fg: float, bg: float) -> float:
        r = f(fg, bg)
        return 0.0 if r is None else m * r + (1.0 - m) * bg
    return lambda a: ew(lambda fg, bg: channel(a["mix"], fg, bg), a["fg"], a["bg"])


def _merge(f: Callable[[tuple, tuple], tuple]) -> Op:
    """Merge nodes on color4: ``f(fg, bg) * mix + bg * (1-mix)``."""
    return lambda a: ew(lambda r, b: r * a["mix"] + b * (1.0 - a["mix"]), f(a["fg"], a["bg"]), a["bg"])


def _disjointover(fg: tuple, bg: tuple) -> tuple:
    summed = fg[3] + bg[3]
    if summed <= 1.0:
        rgb = tuple(f + b for f, b in zip(fg[:3], bg[:3], strict=True))
    elif abs(bg[3]) < 1e-8:
        rgb = (0.0, 0.0, 0.0)
    else:
        x = (1.0 - fg[3]) / bg[3]
        rgb = tuple(f + b * x for f, b in zip(fg[:3], bg[:3], strict=True))
    return (*rgb, min(summed, 1.0))


# -- channels, conversion -----------------------------------------------------------------------------------
def convert_value(value: Value, to_type: str) -> Value:
    """MaterialX's unambiguous conversions: scalar to N channels by copying; N to M channels by dropping or
    padding (a missing 3rd channel is 0, a missing 4th is 1); boolean/integer to float, integer <-> boolean."""
    if to_type == "boolean":
        return bool(value)
    if to_type == "integer":
        return int(value)
    size = VECTOR_SIZES.get(to_type)
    if size is None:
        raise OpError(f"can't convert to {to_type}")
    if not isinstance(value, tuple):
        return float(value) if size == 1 else (float(value),) * size
    if size == 1:
        raise OpError("can't convert a multi-channel value to float")
    pad = (0.0, 0.0, 0.0, 1.0)
    return tuple(value[:size]) + pad[len(value):size]


def _combine(a: Args) -> Value:
    parts = [a[f"in{i}"] for i in range(1, 5) if f"in{i}" in a.values]
    return tuple(float(x) for p in parts for x in _channels(p))


def _separate(a: Args) -> dict[str, Value]:
    return dict(zip(a.outputs, _channels(a["in"]), strict=False))


OPS: dict[str, Op] = {
    # math
    "add": _binary(operator.add),
    "subtract": _binary(operator.sub),
    "multiply": _matrix_or(operator.mul, _matmul),
    "divide": _matrix_or(_div, lambda m1, m2: _matmul(m1, _inverse(m2))),
    "modulo": _binary(_mod),
    "fract": _unary(lambda x: x - _floor(x)),
    "invert": lambda a: ew(operator.sub, a["amount"], a["in"]),
    "absval": _unary(abs),
    "sign": _unary(_sign),
    "floor": lambda a: math.floor(a["in"]) if a.out == "integer" else ew(_floor, a["in"]),
    "ceil": lambda a: math.ceil(a["in"]) if a.out == "integer" else ew(_ceil, a["in"]),
    "round": lambda a: int(_round(a["in"])) if a.out == "integer" else ew(_round, a["in"]),
    "power": _binary(_pow),
    "safepower": _binary(lambda x, y: _sign(x) * _pow(abs(x), y)),
    "sin": _unary(_safe(math.sin, math.nan)),
    "cos": _unary(_safe(math.cos, math.nan)),
    "tan": _unary(_safe(math.tan, math.nan)),
    "asin": _unary(_safe(math.asin)),
    "acos": _unary(_safe(math.acos)),
    "atan2": lambda a: ew(math.atan2, a["iny"], a["inx"]),
    "sqrt": _unary(_safe(math.sqrt)),
    "ln": _unary(_safe(math.log)),
    "exp": _unary(_safe(math.exp)),
    "clamp": lambda a: ew(lambda x, lo, hi: min(max(x, lo), hi), a["in"], a["low"], a["high"]),
    "min": _binary(min),
    "max": _binary(max),
    "normalize": lambda a: _normalize(a["in"]),
    "magnitude": lambda a: _length(a["in"]),
    "distance": lambda a: _length(ew(operator.sub, a["in1"], a["in2"])),
    "dotproduct": lambda a: _dot(a["in1"], a["in2"]),
    "crossproduct": lambda a: _cross(a["in1"], a["in2"]),
    "transformmatrix": _transformmatrix,
    "transpose": lambda a: _transpose(a["in"]),
    "determinant": lambda a: _gauss_jordan(a["in"])[0],
    "invertmatrix": lambda a: _inverse(a["in"]),
    "creatematrix": _creatematrix,
    "rotate2d": _rotate2d,
    "rotate3d": _rotate3d,
    "place2d": _place2d,
    "trianglewave": lambda a: 0.5 - abs(_mod(abs(a["in"]), 1.0) - 0.5),
    "dot": lambda a: a["in"],
    "constant": lambda a: a["value"],
    # adjustment
    "remap": lambda a: ew(_remap, a["in"], a["inlow"], a["inhigh"], a["outlow"], a["outhigh"]),
    "range": _range,
    "smoothstep": lambda a: ew(_smoothstep, a["in"], a["low"], a["high"]),
    "contrast": lambda a: ew(lambda x, amt, p: (x - p) * amt + p, a["in"], a["amount"], a["pivot"]),
    "luminance": _luminance,
    "rgbtohsv": _rgb(_rgbtohsv3),
    "hsvtorgb": _rgb(_hsvtorgb3),
    "hsvadjust": _hsvadjust,
    "saturate": _saturate,
    # compositing
    "mix": lambda a: ew(_mix, a["bg"], a["fg"], a["mix"]),
    "plus": _blend(operator.add),
    "minus": _blend(lambda f, b: b - f),
    "difference": _blend(lambda f, b: abs(b - f)),
    "screen": _blend(lambda f, b: 1.0 - (1.0 - f) * (1.0 - b)),
    "overlay": _blend(lambda f, b: 2.0 * f * b if b < 0.5 else 1.0 - 2.0 * (1.0 - f) * (1.0 - b)),
    "burn": _blend(lambda f, b: None if abs(f) < 1e-8 else 1.0 - (1.0 - b) / f),  # M_FLOAT_EPS guards
    "dodge": _blend(lambda f, b: None if abs(1.0 - f) < 1e-8 else b / (1.0 - f)),
    "premult": lambda a: tuple(c * a["in"][3] for c in a["in"][:3]) + a["in"][3:],
    "unpremult": lambda a: tuple(_div(c, a["in"][3]) for c in a["in"][:3]) + a["in"][3:],
    "over": _merge(lambda f, b: tuple(x + y * (1.0 - f[3]) for x, y in zip(f, b, strict=True))),
    "disjointover": _merge(_disjointover),
    "in": _merge(lambda f, b: tuple(x * b[3] for x in f)),
    "mask": _merge(lambda f, b: tuple(y * f[3] for y in b)),
    "matte": _merge(lambda f, b: (*(x * f[3] + y * (1.0 - f[3]) for x, y in zip(f[:3], b[:3], strict=True)),
                                  f[3] + b[3] * (1.0 - f[3]))),
    "out": _merge(lambda f, b: tuple(x * (1.0 - b[3]) for x in f)),
    "inside": lambda a: ew(lambda x: x * a["mask"], a["in"]),
    "outside": lambda a: ew(lambda x: x * (1.0 - a["mask"]), a["in"]),
    # conditional, when no selector applies (the boolean-output variants)
    "ifgreater": lambda a: a["value1"] > a["value2"],
    "ifgreatereq": lambda a: a["value1"] >= a["value2"],
    "ifequal": lambda a: a["value1"] == a["value2"],
    # logic
    "and": lambda a: bool(a["in1"]) and bool(a["in2"]),
    "or": lambda a: bool(a["in1"]) or bool(a["in2"]),
    "xor": lambda a: bool(a["in1"]) != bool(a["in2"]),
    "not": lambda a: not a["in"],
    # channel
    "convert": lambda a: convert_value(a["in"], a.out),
    "extract": _extract,
    "combine2": _combine,
    "combine3": _combine,
    "combine4": _combine,
    "separate2": _separate,
    "separate3": _separate,
    "separate4": _separate,
    # procedural and geometric
    "ramplr": lambda a: ew(_mix, a["valuel"], a["valuer"], min(max(a["texcoord"][0], 0.0), 1.0)),
    "ramptb": lambda a: ew(_mix, a["valueb"], a["valuet"], min(max(a["texcoord"][1], 0.0), 1.0)),
    "splitlr": lambda a: ew(_mix, a["valuel"], a["valuer"], 1.0 if a["texcoord"][0] >= a["center"] else 0.0),
    "splittb": lambda a: ew(_mix, a["valueb"], a["valuet"], 1.0 if a["texcoord"][1] >= a["center"] else 0.0),
    "ramp4": lambda a: ew(_mix, ew(_mix, a["valuebl"], a["valuebr"], min(max(a["texcoord"][0], 0.0), 1.0)),
                          ew(_mix, a["valuetl"], a["valuetr"], min(max(a["texcoord"][0], 0.0), 1.0)),
                          min(max(a["texcoord"][1], 0.0), 1.0)),
    **NOISE_OPS,  # Perlin, fractal, cell and Worley noise: mtlx_core/noise.py
}


# Conditionals evaluate their selector inputs first and then only the branch they pass through, so an image in
# the branch not taken doesn't block evaluation. A bool picks in1 (True) or in2; a string names the input.
SELECTORS: dict[str, tuple[tuple[str, ...], Callable[[dict[str, Value]], bool | str]]] = {
    "ifgreater": (("value1", "value2"), lambda v: v["value1"] > v["value2"]),
    "ifgreatereq": (("value1", "value2"), lambda v: v["value1"] >= v["value2"]),
    "ifequal": (("value1", "value2"), lambda v: v["value1"] == v["value2"]),
    # "the output comes from input floor(which)+1, clamped to the 1-10 range"
    "switch": (("which",), lambda v: f"in{min(max(math.floor(v['which']), 0), 9) + 1}"),
}
