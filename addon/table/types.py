"""MaterialX types as Blender sockets, and MaterialX values as socket defaults.

Blender shader trees have Float, Int, Bool, Vector, Color and Shader sockets (see shared FACTS): strings,
filenames and matrices can't be sockets, so those ports live in custom properties instead. Blender colours
are RGBA and vectors are 3D: color3 gains alpha 1, vector2 gains z = 0; both are dropped again on export.
Cycles links carry 3 floats, so a color4/vector4 port is two sockets: the Colour/Vector socket and a Float
companion named ``<port>.w`` (``FOURTH``) for alpha or w (imp/channels.py expands them, exp/unmap.py joins them).
"""

from __future__ import annotations

from collections.abc import Sequence

from ...mtlx_core.values import CLOSURE_TYPES, STRING_TYPES, Value

SOCKET_TYPES: dict[str, str] = {
    "float": "NodeSocketFloat",
    "integer": "NodeSocketInt",
    "boolean": "NodeSocketBool",
    "color3": "NodeSocketColor",
    "color4": "NodeSocketColor",
    "vector2": "NodeSocketVector",
    "vector3": "NodeSocketVector",
    "vector4": "NodeSocketVector",
}
SHADER_SOCKET = "NodeSocketShader"
FOUR_CHANNEL_TYPES = frozenset({"color4", "vector4"})
# The name suffix of a 4-channel port's companion socket; a dot is never part of a MaterialX name.
FOURTH = ".w"


def companion(name: str) -> str:
    """The companion socket (the 4th channel) of a color4/vector4 port."""
    return name + FOURTH


def is_companion(name: str) -> bool:
    return name.endswith(FOURTH)


# A matrix is carried as its rows (imp/matrices.py, families/matrix.py): row 0 on a Vector socket named like the
# port, row i on ``<port>.r<i>`` (``ROW``); a matrix44 row is a vector4, so each row also has its 4th-channel
# companion (``<port>.w``, ``<port>.r1.w``, ...). A dot is never part of a MaterialX name, and ``.r<i>`` never
# ends in ``.w``, so a row is neither a port nor mistaken for a 4th channel.
MATRIX_SIZES = {"matrix33": 3, "matrix44": 4}
ROW = ".r"


def is_matrix(mtype: str) -> bool:
    return mtype in MATRIX_SIZES


def matrix_row(name: str, index: int) -> str:
    """The socket holding the first three entries of row ``index`` of a matrix port."""
    return name if index == 0 else f"{name}{ROW}{index}"


def matrix_sockets(name: str, mtype: str) -> list[tuple[str, str]]:
    """The sockets of a matrix port in interface order, each with the MaterialX type it holds: a vector3 per
    row, and for a matrix44 a float after each row (its 4th entry)."""
    out: list[tuple[str, str]] = []
    for i in range(MATRIX_SIZES[mtype]):
        out.append((matrix_row(name, i), "vector3"))
        if mtype == "matrix44":
            out.append((companion(matrix_row(name, i)), "float"))
    return out


def is_matrix_row(name: str) -> bool:
    """A socket holding row 1, 2 or 3 of a matrix port (or its 4th entry): never a port of its own."""
    base = name[: -len(FOURTH)] if name.endswith(FOURTH) else name
    head, sep, index = base.rpartition(ROW)
    return bool(sep and head and index in ("1", "2", "3"))


def matrix_rows(mtype: str, value: Sequence[float]) -> list[tuple[float, ...]]:
    """A matrix value (flat, row-major) as its rows."""
    n = MATRIX_SIZES[mtype]
    return [tuple(float(v) for v in value[i * n:(i + 1) * n]) for i in range(n)]


SCALAR_TYPES = frozenset({"float", "integer", "boolean"})  # one-float sockets (Float, Int, Bool)
# Blender socket kind (socket.type) -> the MaterialX type it reads back as on export.
MTLX_TYPE_OF_SOCKET: dict[str, str] = {
    "VALUE": "float",
    "INT": "integer",
    "BOOLEAN": "boolean",
    "RGBA": "color3",
    "VECTOR": "vector3",
    "SHADER": "surfaceshader",
}
# Interface socket type (a group's sockets) -> the socket kind (socket.type) its sockets have.
SOCKET_KINDS: dict[str, str] = {
    "NodeSocketFloat": "VALUE",
    "NodeSocketColor": "RGBA",
    "NodeSocketVector": "VECTOR",
    "NodeSocketInt": "INT",
    "NodeSocketBool": "BOOLEAN",
    "NodeSocketShader": "SHADER",
}


def interface_type(socket_type: str) -> str | None:
    """The MaterialX type a group interface socket reads back as on export (None: a type it can't be)."""
    return MTLX_TYPE_OF_SOCKET.get(SOCKET_KINDS.get(socket_type, ""))


def socket_type(mtlx_type: str) -> str | None:
    """The interface socket type for a MaterialX type, or None when Blender can't hold it as a socket."""
    if mtlx_type in SOCKET_TYPES:
        return SOCKET_TYPES[mtlx_type]
    if mtlx_type in CLOSURE_TYPES and mtlx_type not in ("multioutput", "none"):
        return SHADER_SOCKET
    return None


def is_property_only(mtlx_type: str) -> bool:
    """Ports Blender can't put on a socket: kept as custom properties so export gives them back."""
    return mtlx_type in STRING_TYPES or mtlx_type.startswith("matrix") or mtlx_type.endswith("array")


def to_socket_value(mtlx_type: str, value: Value) -> Value:
    """A MaterialX value as a socket default_value (RGBA colours, 3D vectors)."""
    if mtlx_type == "color3":
        return (*value, 1.0)
    if mtlx_type == "color4":
        return tuple(value)
    if mtlx_type == "vector2":
        return (*value, 0.0)
    if mtlx_type == "vector4":
        return tuple(value[:3])
    if mtlx_type == "integer":
        return int(value)
    if mtlx_type == "boolean":
        return bool(value)
    return value


def from_socket_value(mtlx_type: str, value: float | int | bool | Sequence[float]) -> Value:
    """A socket default_value back as a MaterialX value of the given type."""
    if mtlx_type == "color3":
        return tuple(float(v) for v in tuple(value)[:3])
    if mtlx_type == "color4":
        return tuple(float(v) for v in tuple(value)[:4])
    if mtlx_type == "vector2":
        return tuple(float(v) for v in tuple(value)[:2])
    if mtlx_type == "vector3":
        return tuple(float(v) for v in tuple(value)[:3])
    if mtlx_type == "vector4":  # 3 floats from a Vector socket, 4 with its companion's
        return tuple(float(v) for v in tuple(value)[:4])
    if mtlx_type == "integer":
        return int(value)
    if mtlx_type == "boolean":
        return bool(value)
    return float(value)
