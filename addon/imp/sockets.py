"""Reading and writing Blender sockets the way every build step needs: by identifier, and with MaterialX values.

Socket names repeat on a node (two "Value" inputs), identifiers don't (shared FACTS), so lookups go by
identifier; the virtual ``__extend__`` socket of group inputs and outputs is skipped.
"""

from __future__ import annotations

from typing import Any

from ..table.types import to_socket_value

_SKIP_IDENTIFIERS = frozenset({"__extend__"})


def by_identifier(sockets) -> dict[str, Any]:
    return {s.identifier: s for s in sockets if s.identifier not in _SKIP_IDENTIFIERS}


def set_socket_value(sock, mtype: str, value) -> None:
    """Write a MaterialX value into a socket, broadcasting a scalar into a vector or colour socket as a
    link into that socket would (the float-operand ``FA`` nodedefs rely on it)."""
    if not hasattr(sock, "default_value"):
        return
    converted = to_socket_value(mtype, value)
    current = sock.default_value
    width = len(current) if hasattr(current, "__len__") else 0
    if width and not isinstance(converted, tuple):
        converted = (float(converted),) * 3 + ((1.0,) if width == 4 else ())
    elif width and len(converted) != width:
        converted = (tuple(converted) + (0.0, 0.0, 0.0, 1.0)[len(converted):])[:width]
    elif not width and isinstance(converted, tuple):
        converted = converted[0]
    sock.default_value = converted
