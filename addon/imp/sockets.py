"""Reading and writing Blender sockets the way every build step needs: by identifier, and with MaterialX values.

Socket names repeat on a node (two "Value" inputs), identifiers don't (shared FACTS), so lookups go by
identifier; the virtual ``__extend__`` socket of group inputs and outputs is skipped.

Every ``default_value`` write updates the whole tree (shared FACTS), while ``inputs.foreach_set`` writes all of
a node's input values in one call without an update (measured on bpy 5.3.1: 6 us against 25-600 us per write,
and it clamps as the single write does). A node's values are therefore gathered and written at once
(``write_inputs``) wherever its input layout allows it (``SocketLayout.bulk``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..table.types import to_socket_value

_SKIP_IDENTIFIERS = frozenset({"__extend__"})


def by_identifier(sockets) -> dict[str, Any]:
    return {s.identifier: s for s in sockets if s.identifier not in _SKIP_IDENTIFIERS}


def fit_value(mtype: str | None, value, width: int):
    """A MaterialX value as a socket of ``width`` channels holds it (0: a scalar socket), broadcasting a scalar
    into a vector or colour socket as a link into that socket would (the float-operand ``FA`` nodedefs rely on
    it). ``mtype`` None: ``value`` is a socket value already (a recipe's fixed default)."""
    if mtype is not None:
        converted = to_socket_value(mtype, value)
    else:
        converted = tuple(value) if isinstance(value, (list, tuple)) else value
    if width and not isinstance(converted, tuple):
        return (float(converted),) * 3 + ((1.0,) if width == 4 else ())
    if width and len(converted) != width:
        return (tuple(converted) + (0.0, 0.0, 0.0, 1.0)[len(converted):])[:width]
    if not width and isinstance(converted, tuple):
        return converted[0]
    return converted


def _width(current) -> int:
    return len(current) if hasattr(current, "__len__") and not isinstance(current, str) else 0


def set_socket_value(sock, mtype: str, value) -> None:
    """Write a MaterialX value into one socket (see ``fit_value``)."""
    if not hasattr(sock, "default_value"):
        return
    sock.default_value = fit_value(mtype, value, _width(sock.default_value))


@dataclass(frozen=True)
class SocketLayout:
    """A node's sockets by identifier (their indices), and where each input's value sits in the flat list
    ``inputs.foreach_get/foreach_set("default_value")`` read and write; ``bulk`` is False when that list can't
    hold them (an input without a value, such as a Shader input, or a first input that isn't a float: the call
    takes its number type from the first input, and a float written into an integer list fails half-way)."""

    inputs: dict[str, int]
    outputs: dict[str, int]
    widths: tuple[int, ...]  # per input: 0 for a scalar, else its channels
    offsets: tuple[int, ...]
    size: int
    bulk: bool


def socket_layout(node) -> SocketLayout:
    """Read a node's layout (one pass over its sockets); the builder keeps one per node type and group."""
    inputs: dict[str, int] = {}
    widths: list[int] = []
    offsets: list[int] = []
    size = 0
    bulk = True
    for index, sock in enumerate(node.inputs):
        if sock.identifier not in _SKIP_IDENTIFIERS:
            inputs[sock.identifier] = index
        current = getattr(sock, "default_value", None)
        width = _width(current)
        numbers = tuple(current) if width else (current,)
        if current is None or not all(isinstance(v, (int, float)) for v in numbers) or (
                index == 0 and not isinstance(numbers[0], float)):
            bulk = False
        widths.append(width)
        offsets.append(size)
        size += max(width, 1)
    outputs = {s.identifier: i for i, s in enumerate(node.outputs) if s.identifier not in _SKIP_IDENTIFIERS}
    return SocketLayout(inputs, outputs, tuple(widths), tuple(offsets), size, bulk and bool(widths))


def read_inputs(node, layout: SocketLayout) -> list[float]:
    """A node's input values as the flat list ``write_inputs`` writes (a bulk layout only)."""
    flat = [0.0] * layout.size
    node.inputs.foreach_get("default_value", flat)
    return flat


def write_inputs(node, layout: SocketLayout, values: dict[int, tuple[str | None, Any]],
                 current: list[float] | None = None) -> None:
    """Write MaterialX values (input index -> (type or None, value)) into a node's inputs: in one ``foreach_set`` when
    the layout allows it, else one socket at a time. ``current``: the node's values as ``read_inputs`` gives them,
    when the caller knows them already (a fresh node has its type's defaults); read from the node otherwise."""
    if not values:
        return
    if not layout.bulk:
        sockets = node.inputs
        for index, (mtype, value) in values.items():
            set_socket_value(sockets[index], mtype, value)
        return
    flat = read_inputs(node, layout) if current is None else list(current)
    for index, (mtype, value) in values.items():
        width, at = layout.widths[index], layout.offsets[index]
        fitted = fit_value(mtype, value, width)
        if width:
            flat[at:at + width] = [float(v) for v in fitted]
        else:
            flat[at] = float(fitted)
    node.inputs.foreach_set("default_value", flat)
