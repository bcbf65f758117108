"""The attributes of one port as unmap (unmap.py) writes them: its connection swapped for Blender's, keeping the
document's spelling and attribute order where they still say the same (``replace_connection``), and its value
written only where it no longer means what was read (``set_value``, ``keep_number``).
"""

from __future__ import annotations

from ...mtlx_core.values import CLOSURE_TYPES, MtlxValueError, format_value, parse_value, values_equal
from ..table.types import from_socket_value, is_property_only
from .records import SocketValue

CONNECTION = ("nodename", "nodegraph", "output", "interfacename", "value")  # the attributes a port connects by


def drop_links(attrs: dict[str, str]) -> None:
    """Remove a port's connection attributes, keeping its value."""
    for key in CONNECTION[:4]:
        attrs.pop(key, None)


def replace_connection(attrs: dict[str, str], connection: dict[str, str]) -> None:
    """Swap an input's connection for a new one, keeping the attribute order where names survive."""
    if attrs.keys().isdisjoint(CONNECTION):
        attrs.update(connection)  # nothing to keep or drop (a new port, most of an export): what the rest gives
        return
    old = dict(attrs)
    same_target = any(k in connection and connection[k] == old.get(k) for k in ("nodename", "nodegraph"))
    if same_target and "output" in old and "output" not in connection:
        connection = {**connection, "output": old["output"]}  # output= on a one-output node is legal: keep it
    elif same_target and "output" not in old and "output" in connection:
        # Omitted as it was: the reader resolved it to the target's only output, so it still names the same one.
        connection = {k: v for k, v in connection.items() if k != "output"}
    if "nodegraph" in connection and old.get("nodename") == connection["nodegraph"] and "nodegraph" not in old:
        # MaterialX 1.38 named nodegraphs with nodename=; keep the document's spelling.
        connection = {("nodename" if k == "nodegraph" else k): v for k, v in connection.items()}
    # A value the document wrote beside its connection (Houdini writes both; the connection wins) stays while
    # Blender still links the input: it is the document's, not Blender's.
    keep_value = bool(connection) and "value" not in connection and "value" in old and any(
        k in old for k in CONNECTION[:4])
    for key in CONNECTION:
        if not (keep_value and key == "value"):
            attrs.pop(key, None)
    attrs.update(connection)
    ordered = {k: attrs[k] for k in old if k in attrs}
    ordered.update({k: v for k, v in attrs.items() if k not in ordered})
    attrs.clear()
    attrs.update(ordered)


def set_value(attrs: dict[str, str], mtype: str, value: SocketValue) -> None:
    """Write a socket value, keeping the original spelling when it still means the same number."""
    if value is None or not mtype or mtype in CLOSURE_TYPES or is_property_only(mtype):
        return
    old = attrs.get("value")
    try:
        held = from_socket_value(mtype, value)
        if mtype in ("color4", "vector4") and len(held) == 3:
            # A 4-float value in a 3-float socket: its 4th component is the one read (else 1 for alpha, 0).
            held = (*held, fourth_component(mtype, old))
        text = format_value(mtype, held)
    except (TypeError, ValueError):
        return
    if old is not None and values_equal(mtype, old, text, tolerance=1e-6):
        return
    attrs["value"] = text


def fourth_component(mtype: str, text: str | None) -> float:
    """The 4th component of a color4/vector4 value as read (``text``), else alpha 1 / w 0."""
    try:
        return float(parse_value(mtype, text)[3]) if text else float(mtype == "color4")
    except MtlxValueError:
        return float(mtype == "color4")


def is_zero(value: SocketValue) -> bool:
    """A socket value that is its type's zero (what Blender holds for an input read without a value)."""
    if value is None:
        return True
    values = value if isinstance(value, tuple) else (value,)
    return all(abs(float(v)) < 1e-12 for v in values[:3])


def keep_number(old: str, new: float) -> str:
    """A number as the document spelled it while Blender still holds it (a node position), else Blender's."""
    try:
        if abs(float(old) - new) <= 1e-6 * max(1.0, abs(new)):
            return old
    except ValueError:
        pass
    return format_value("float", new)
