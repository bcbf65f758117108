"""Matrix ports back from their row sockets (imp/matrices.py), for exp/unmap.py.

A matrix33/matrix44 port was imported as one Vector socket per row (``<port>``, ``<port>.r1``, ...) and, for a
matrix44, a Float per row for its 4th entry; none of those sockets is a port of its own. An input whose row 0 is
linked exports that link as its connection; an unlinked one exports the value its rows hold, keeping the text as
read while it still means the same numbers. An input the import folded from a constant subgraph
(``mtlx_matrix_folded``) keeps its connection while its rows still hold the folded value.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping

from ...mtlx_core.values import MtlxValueError, Value, format_value, parse_value
from ..imp.matrices import FOLDED
from ..table.types import MATRIX_SIZES, is_companion, is_matrix, is_matrix_row, matrix_sockets
from .records import GNode, GSocket, GTree, SocketValue

TOLERANCE = 1e-6  # rows within this (relative) of the text read keep its spelling: float32 sockets


def is_part(name: str) -> bool:
    """A socket that is part of another port (a 4th channel or a matrix row), never a port of its own."""
    return is_companion(name) or is_matrix_row(name)


def _joined(mtype: str, held: Iterable[tuple[str, SocketValue]]) -> Value | None:
    """One matrix value from its row sockets' values, in matrix_sockets order (None: a value is missing)."""
    flat: list[float] = []
    for stype, value in held:
        if value is None or isinstance(value, str):
            return None
        if stype == "vector3":
            flat.extend(float(v) for v in tuple(value)[:3])
        else:
            flat.append(float(value))
    return tuple(flat) if len(flat) == MATRIX_SIZES[mtype] ** 2 else None


def held_matrix(node: GNode, inputs: Mapping[str, str], name: str, mtype: str) -> Value | None:
    """The matrix an input's row sockets hold (None when a row socket is missing)."""
    sockets = [(stype, node.input(inputs[sock]) if sock in inputs else None)
               for sock, stype in matrix_sockets(name, mtype)]
    return _joined(mtype, ((stype, gs.value if gs is not None else None) for stype, gs in sockets))


def edited(node: GNode, inputs: Mapping[str, str], name: str, mtype: str, default: str | None) -> bool:
    """An input the document left unset whose rows no longer hold the nodedef's ``default``."""
    held = held_matrix(node, inputs, name, mtype)
    return held is not None and not _same(mtype, default, held)


def interface_value(attrs: dict[str, str], tree: GTree, instance: GNode | None) -> None:
    """An unlinked nodegraph matrix input's value from its rows: the instance's sockets (per use) or the
    interface defaults, in place; kept as read while it means the same numbers, left unset while it is unset and
    zero (what an input read without a value holds in Blender)."""
    name, mtype = attrs.get("name", ""), attrs.get("type", "")
    held: list[tuple[str, SocketValue]] = []
    for sock, stype in matrix_sockets(name, mtype):
        item = tree.input_named(sock)
        if item is None:
            return
        socket = instance.input(item.identifier) if instance is not None else None
        held.append((stype, socket.value if socket is not None else item.default))
    value = _joined(mtype, held)
    if value is None or _same(mtype, attrs.get("value"), value) or ("value" not in attrs and not any(value)):
        return
    attrs["value"] = format_value(mtype, value)


def _same(mtype: str, text: str | None, value: Value) -> bool:
    """A matrix text and what the rows hold agree to float32 (relative ``TOLERANCE``)."""
    if text is None:
        return False
    try:
        read = parse_value(mtype, text)
    except MtlxValueError:
        return False
    return all(abs(a - b) <= TOLERANCE * max(1.0, abs(a), abs(b)) for a, b in zip(read, value, strict=True))


def input_attrs(node: GNode, inputs: Mapping[str, str], d: dict[str, str],
                connection: Callable[[tuple[str, str]], dict[str, str]],
                replace: Callable[[dict[str, str], dict[str, str]], None], kept: bool = False) -> dict[str, str]:
    """A node's matrix input ``d`` (its attributes as read) with what Blender holds: ``connection`` turns a link
    into connection attributes, ``replace`` swaps them in (unmap.py's own, so spelling rules stay in one place);
    ``kept``: the import couldn't draw its link, so an unlinked row 0 is no edit."""
    name, mtype = d.get("name", ""), d.get("type", "")
    if not is_matrix(mtype) or name not in inputs:
        return d
    row0: GSocket | None = node.input(inputs[name])
    if row0 is None:
        return d
    if row0.links:
        replace(d, connection(row0.links[0]))
        return d
    held = held_matrix(node, inputs, name, mtype)
    if held is None or kept:
        return d
    folded = json.loads(node.custom.get(FOLDED, "{}") or "{}").get(name)
    if _same(mtype, folded, held) or _same(mtype, d.get("value"), held):
        return d  # as read: the folded connection, or the value's own spelling
    replace(d, {"value": format_value(mtype, held)})
    return d
