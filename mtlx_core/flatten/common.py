"""What both flattening passes share: copying elements, unique names, connection rewrites, moved literals."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..model import INHERITED_ATTRIBUTES, Comment, Element, Include, Input, Node, Port
from ..resolve import resolved_filename
from ..values import STRING_TYPES, VECTOR_SIZES

SEPARATOR = "__"
MAX_EXPANSION_DEPTH = 64
CONNECTION = Port.CONNECTION_ATTRS
# fileprefix is handled per filename value: it means nothing on nodes that read no files.
SCOPED = tuple(a for a in INHERITED_ATTRIBUTES if a != "fileprefix")
COLOR_TYPES = frozenset({"color3", "color4", "filename"})
TOKEN_RE = re.compile(r"\[([^\[\]]+)\]")



# -- copying ----------------------------------------------------------------------------------------------------
def clone(el: Element) -> Element:
    new = type(el)(el.tag, el.attrs, el.line)
    new.nsdecls, new.text = dict(el.nsdecls), el.text
    return new


def copy_element(el: Element | Comment, includes: dict | None = None) -> Element | Comment:
    """A deep copy, without recursion; ``includes`` collects old Include id -> its copy."""
    if isinstance(el, Comment):
        return Comment(el.text, el.line)
    root = clone(el)
    stack = [(el, root)]
    while stack:
        src, dst = stack.pop()
        if includes is not None and isinstance(src, Include):
            includes[id(src)] = dst
        for c in src.children:
            if isinstance(c, Comment):
                dst.add(Comment(c.text, c.line))
            else:
                n = dst.add(clone(c))
                stack.append((c, n))
    return root


def unique_name(used: set[str], base: str) -> str:
    name, i = base, 2
    while name in used:
        name, i = f"{base}_{i}", i + 1
    used.add(name)
    return name


def set_connection(port: Port, desired: dict[str, str], replace_value: bool = False) -> None:
    """Replace a port's connection attributes in place, keeping the position and order of everything else."""
    attrs: dict[str, str] = {}
    placed = False
    for key, value in port.attrs.items():
        if key in CONNECTION or (replace_value and key == "value"):
            if not placed:
                attrs.update(desired)
                placed = True
            continue
        attrs[key] = value
    if not placed:
        attrs.update(desired)
    port.attrs = attrs


def connection_attrs(port: Port) -> dict[str, str]:
    return {k: port.attrs[k] for k in CONNECTION if k in port.attrs}


# -- literals ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Literal:
    """A value moved away from the port that held it, with what its old place meant for it."""

    value: str
    type: str
    prefix: str | None = None
    colorspace: str | None = None
    extra: tuple[tuple[str, str], ...] = ()  # unit, unittype: not inherited, copied as they are
    tokens: dict[str, str] = field(default_factory=dict)
    holder: Port | None = None  # where it was, to name a synthesized constant


def literal_of(src: Port, lookup=None, tokens: dict[str, str] | None = None) -> Literal | None:
    """The value a port holds; an empty port holds its type's zero (MaterialX emits a zero uniform there):
    zero, identity, false or "". None for closures and unknown types, which have no literal."""
    lookup = lookup or src.inherited
    text = src.attrs.get("value")
    if text is None:
        if src.type in ("matrix33", "matrix44"):
            n = 3 if src.type == "matrix33" else 4
            text = ", ".join("1" if i % (n + 1) == 0 else "0" for i in range(n * n))
        elif src.type in VECTOR_SIZES:
            text = ", ".join(["0"] * VECTOR_SIZES[src.type])
        else:
            text = {"integer": "0", "boolean": "false"}.get(src.type, "" if src.type in STRING_TYPES else None)
        if text is None:
            return None
    extra = tuple((k, src.attrs[k]) for k in ("unit", "unittype") if k in src.attrs)
    return Literal(text, src.type, lookup("fileprefix"), lookup("colorspace"), extra, tokens or {}, src)


def place_literal(port: Input, lit: Literal, root_colorspace: str | None) -> None:
    """Write a literal on a port attached at its new place, so that it means what it meant at the old one."""
    value, moved_prefix = lit.value, False
    if lit.type == "filename" or port.type == "filename":
        value = TOKEN_RE.sub(lambda m: lit.tokens.get(m.group(1), m.group(0)), value) if lit.tokens else value
        if (lit.prefix or "") != (port.inherited("fileprefix") or ""):
            # resolved_filename on a detached probe: the old prefix applied by the spec's rule.
            probe = Input("input", {"value": value, "fileprefix": lit.prefix or ""})
            value, moved_prefix = resolved_filename(probe) or value, True
    port.set("value", value)
    if moved_prefix and resolved_filename(port) != value:
        port.set("fileprefix", "")  # the new place must not prefix it again
    if not port.type and lit.type:
        port.set("type", lit.type)
    if (port.type or lit.type) in COLOR_TYPES:
        # An unset colorspace means the document's working space, wherever the value came from.
        old = lit.colorspace if lit.colorspace is not None else root_colorspace
        new = port.inherited("colorspace")
        if old != (new if new is not None else root_colorspace):
            port.set("colorspace", old or "")
    for key, val in lit.extra:
        port.attrs.setdefault(key, val)


def stand_in(scope: Element, used: set[str], output: Port, hint: str, literal: Literal | None, iface: str | None,
              root_colorspace: str | None) -> str:
    """MaterialX refuses ``value`` and ``interfacename`` on outputs: a ``constant`` or a ``dot`` node stands in,
    placed before the output."""
    kind = "constant" if literal is not None else "dot"
    type_ = output.type or (literal.type if literal is not None else "")
    node = Node(kind, {"name": unique_name(used, hint or f"{output.name}{SEPARATOR}{kind}"), "type": type_})
    port = node.add(Input("input", {"name": "value" if literal is not None else "in", "type": type_}))
    scope.add(node, scope.children.index(output))
    if literal is not None:
        place_literal(port, literal, root_colorspace)
    else:
        port.set("interfacename", iface or "")
    return node.name


@dataclass(frozen=True, slots=True)
class Outcome:
    """Where a port's chain ends: ``node``, ``iface`` (top-level interface), ``value`` or ``none``."""

    kind: str
    name: str = ""
    output: str | None = None
    literal: Literal | None = None
    via: Port | None = None  # the nested port just before the interface, to name a dot node


def value_outcome(literal: Literal | None) -> Outcome:
    return Outcome("value", literal=literal) if literal is not None else Outcome("none")
