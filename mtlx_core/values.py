"""MaterialX value strings: parse them by type, and format them canonically.

The model keeps every value as the string the file had; these helpers are used only where a number is needed
(evaluation, canonical writing), so an unmodified document is written back with its own spelling.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

from .errors import MtlxError

# Number of float components per MaterialX type.
VECTOR_SIZES: dict[str, int] = {
    "float": 1,
    "color3": 3,
    "color4": 4,
    "vector2": 2,
    "vector3": 3,
    "vector4": 4,
    "matrix33": 9,
    "matrix44": 16,
}
STRING_TYPES = frozenset({"string", "filename", "geomname"})
# Types that carry no value: they exist only as connections.
CLOSURE_TYPES = frozenset(
    {"surfaceshader", "displacementshader", "volumeshader", "lightshader", "material", "BSDF", "EDF", "VDF",
     "multioutput", "none"}
)

Value = float | int | bool | str | tuple
_SEPARATORS_RE = re.compile(r"[,\s]+")


class MtlxValueError(MtlxError):
    """A value string does not fit its declared type."""


# MaterialX reads float values as 32-bit and integers as 32-bit signed: beyond these it reads no value at all.
FLOAT32_MAX = 3.4028234663852886e38
INT32_RANGE = (-(2**31), 2**31 - 1)


def shorten(text: str, limit: int = 60) -> str:
    """A value as a message quotes it: whole when short, else its start and its length."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _parse_float(text: str) -> float:
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        raise MtlxValueError(f"'{shorten(text)}' is not a number") from None
    if not abs(value) <= FLOAT32_MAX:  # also true for nan
        raise MtlxValueError(f"'{shorten(text)}' is not a finite 32-bit float (MaterialX reads it as no value)")
    return value


def _parse_int(text: str) -> int:
    try:
        value = int(text.strip())
    except ValueError:
        raise MtlxValueError(f"'{shorten(text)}' is not an integer") from None
    if not INT32_RANGE[0] <= value <= INT32_RANGE[1]:
        raise MtlxValueError(f"'{shorten(text)}' is outside the 32-bit integer range MaterialX reads")
    return value


def _numbers(text: str) -> list[str]:
    # MaterialX splits vector, matrix and array values on commas and on spaces: "1 1,1" is a valid color3, and
    # real documents (the corpus's hair examples) use it.
    return [p for p in _SEPARATORS_RE.split(text.strip()) if p]


def parse_value(type_name: str, text: str) -> Value:
    """Turn a MaterialX value string into a Python value: float, int, bool, str or a tuple of floats."""
    if type_name in VECTOR_SIZES:
        size = VECTOR_SIZES[type_name]
        if size == 1:
            return _parse_float(text)
        parts = _numbers(text)
        if len(parts) != size:
            raise MtlxValueError(f"'{shorten(text)}' has {len(parts)} components; {type_name} needs {size}")
        return tuple(_parse_float(p) for p in parts)
    if type_name == "integer":
        return _parse_int(text)
    if type_name == "boolean":
        lowered = text.strip().lower()
        if lowered in ("true", "1"):
            return True
        if lowered in ("false", "0"):
            return False
        raise MtlxValueError(f"'{shorten(text)}' is not a boolean")
    if type_name.endswith("array"):
        base = type_name[: -len("array")]
        if base in STRING_TYPES:
            return tuple(p.strip() for p in text.split(",")) if text.strip() else ()
        if base == "integer":
            return tuple(_parse_int(p) for p in _numbers(text))
        size = VECTOR_SIZES.get(base, 1)
        nums = [_parse_float(p) for p in _numbers(text)]
        if size == 1:
            return tuple(nums)
        if len(nums) % size:
            raise MtlxValueError(f"'{shorten(text)}' is not a whole number of {base} values")
        return tuple(tuple(nums[i : i + size]) for i in range(0, len(nums), size))
    return text


def format_float(x: float) -> str:
    """Six significant digits, as MaterialX's own value strings; no '-0', no trailing zeros."""
    if math.isnan(x) or math.isinf(x):
        raise MtlxValueError(f"{x} can't be written as a MaterialX value")
    text = f"{x:.6g}"
    if text in ("-0", "-0.0"):
        text = "0"
    return text


def format_value(type_name: str, value: Value) -> str:
    """The canonical MaterialX spelling of a value: '0.2, 1, 0.2', 'true', '3'."""
    if isinstance(value, bool) or type_name == "boolean":
        return "true" if value else "false"
    if type_name == "integer":
        return str(int(value))
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return format_float(float(value))
    flat: list = []
    for item in value:
        if isinstance(item, Sequence) and not isinstance(item, str):
            flat.extend(item)
        else:
            flat.append(item)
    if type_name.startswith("integer"):
        return ", ".join(str(int(v)) for v in flat)
    if type_name.split("array")[0] in STRING_TYPES:
        return ", ".join(str(v) for v in flat)
    return ", ".join(format_float(float(v)) for v in flat)


def canonical(type_name: str, text: str) -> str:
    """Re-spell a value string canonically; a string that doesn't parse is returned unchanged."""
    if type_name in STRING_TYPES or type_name in CLOSURE_TYPES:
        return text
    try:
        return format_value(type_name, parse_value(type_name, text))
    except (MtlxValueError, ValueError):
        return text


def values_equal(type_name: str, a: str, b: str, tolerance: float = 1e-6) -> bool:
    """Compare two value strings numerically where the type is numeric, as text otherwise."""
    if a == b:
        return True
    try:
        va, vb = parse_value(type_name, a), parse_value(type_name, b)
    except (MtlxValueError, ValueError):
        return False
    return close_values(va, vb, tolerance)


def close_values(a: Value, b: Value, tolerance: float = 1e-6) -> bool:
    """Parsed values equal within ``tolerance`` (relative above 1), component by component."""
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(close_values(x, y, tolerance) for x, y in zip(a, b, strict=True))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return abs(float(a) - float(b)) <= tolerance * max(1.0, abs(float(a)), abs(float(b)))
    return a == b
