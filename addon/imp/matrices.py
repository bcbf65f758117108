"""matrix33/matrix44 ports as rows of sockets, and constant matrices folded into values, for the plan (no bpy).

Blender has no matrix sockets. A matrix port is carried as its rows (types.matrix_sockets): row 0 on a Vector
socket named like the port, row i on ``<port>.r<i>``, and for a matrix44 each row's 4th entry on a Float
companion (``<port>.w``, ``<port>.r1.w``, ...), as a vector4's is (channels.py). The planner expands them here,
and the builder makes the sockets it is given like any others:

* a group's interface inputs and outputs (nodegraphs, definitions, placeholders) get one socket per row, with the
  rows of the default;
* a recipe node's interface gets the rows its recipe names (families/matrix.py), defaults from the nodedef;
* a value written on a matrix input is written on its rows;
* a matrix input read from a constant (a subgraph of nodes reading only values: creatematrix of constants,
  transpose, invertmatrix, ...) is folded into its value with the core evaluator, so the node reads constants;
  a graph interface on the way (the instance or the parent may set it) keeps the link. The node remembers the
  value it was folded to, so export writes the connection back while the rows still hold it;
* any other link between matrix ports is one link per row socket.

Export reads the rows back as one port (exp/unmap_matrix.py).
"""

from __future__ import annotations

import dataclasses
import json
import weakref
from collections.abc import Iterable
from typing import Any

from ...mtlx_core.errors import MtlxError
from ...mtlx_core.evaluate import Evaluator
from ...mtlx_core.model import Input, Node, NodeDef, NodeGraph, Output, Port
from ...mtlx_core.values import MtlxValueError, Value, parse_value
from ..table.types import MATRIX_SIZES, SOCKET_TYPES, is_matrix, matrix_rows, matrix_sockets

FOLDED = "mtlx_matrix_folded"  # node property: {input: value text} of the inputs folded from a constant
MAX_FOLD_ELEMENTS = 2000  # a constant subgraph walked for folding; a larger one stays linked (cost bound)
_EVALUATORS: weakref.WeakKeyDictionary[Any, Evaluator] = weakref.WeakKeyDictionary()


def socket_values(name: str, mtype: str, value: Value) -> dict[str, tuple[str, Value]]:
    """The (type, value) each row socket of port ``name`` holds for a matrix value."""
    entries: list[Value] = []
    for row in matrix_rows(mtype, value):
        entries.append(row[:3])
        if mtype == "matrix44":
            entries.append(row[3])
    return {sock: (stype, v) for (sock, stype), v in zip(matrix_sockets(name, mtype), entries, strict=True)}


def parse_matrix(mtype: str, text: str | None) -> Value | None:
    if text is None:
        return None
    try:
        return parse_value(mtype, text)
    except MtlxValueError:
        return None  # validation names the bad value; the rows keep the sockets' defaults


def expand_sockets(sockets: Iterable[Any]) -> list[Any]:
    """Interface sockets (SocketPlans) with every matrix one replaced by its rows (defaults from its value)."""
    out: list[Any] = []
    for sp in sockets:
        if not is_matrix(sp.mtlx_type):
            out.append(sp)
            continue
        value = parse_matrix(sp.mtlx_type, sp.attrs.get("value"))
        values = socket_values(sp.name, sp.mtlx_type, value) if value is not None else {}
        for k, (sock, stype) in enumerate(matrix_sockets(sp.name, sp.mtlx_type)):
            out.append(dataclasses.replace(sp, name=sock, mtlx_type=stype, socket_type=SOCKET_TYPES[stype],
                                           default=values[sock][1] if sock in values else None,
                                           attrs=sp.attrs if k == 0 else {}))
    return out


def expand_interface(types: tuple[dict[str, str], dict[str, str]], defaults: dict[str, Value],
                     nodedef: NodeDef, library: Any) -> None:
    """A recipe node's interface (input and output types, input defaults), each matrix port replaced by its row
    sockets in place, with the rows of the nodedef's default."""
    for k, ports in enumerate(types):
        if not any(is_matrix(t) for t in ports.values()):
            continue
        expanded: dict[str, str] = {}
        for name, mtype in ports.items():
            if not is_matrix(mtype):
                expanded[name] = mtype
                continue
            expanded.update(matrix_sockets(name, mtype))
            declared = library.nodedef_input(nodedef, name) if k == 0 else None
            value = parse_matrix(mtype, declared.get("value")) if declared is not None else None
            if value is not None:
                defaults.update({s: v for s, (_, v) in socket_values(name, mtype, value).items()})
        ports.clear()
        ports.update(expanded)


def write_value(node: Any, port: Port, value: Value | None = None) -> None:
    """A matrix input's value (``value``, else the one it spells) written on the node's row sockets."""
    if value is None:
        value = parse_matrix(port.type, port.get("value"))
    if value is not None:
        node.values.update(socket_values(port.name, port.type, value))


def row_links(link: Any, mtype: str) -> list[Any]:
    """The links of rows 1.. (and of the 4th entries) beside a link between two matrix ports (LinkPlans)."""
    pairs = zip(matrix_sockets(link.from_port, mtype), matrix_sockets(link.to_port, mtype), strict=True)
    return [dataclasses.replace(link, from_port=a, to_port=b) for (a, _), (b, _) in list(pairs)[1:]]


def fold(planner: Any, port: Input, node: Any) -> bool:
    """Write a linked matrix input's value on its rows when what it reads is constant (True: folded, no link
    needed). Constant: every input upstream is a value or unset, no graph interface or geometry on the way."""
    if node is None or node.category == "nodegraph" or not is_matrix(port.type) or not _closed(planner, port):
        return False  # a nested graph's input exports from its interface (unmap.py), which knows no folding
    evaluator = _EVALUATORS.get(planner)
    if evaluator is None:
        evaluator = _EVALUATORS[planner] = Evaluator(planner.doc, planner.library)
    try:
        result = evaluator.evaluate_port(port)
    except (MtlxError, ArithmeticError, ValueError, TypeError):
        return False  # not constant after all (a geometric node, a singular inverse): the rows stay linked
    if not isinstance(result.value, tuple) or len(result.value) != MATRIX_SIZES[port.type] ** 2:
        return False
    value = tuple(float(v) for v in result.value)
    write_value(node, port, value)
    folded = json.loads(node.props.get(FOLDED, "{}"))
    folded[port.name] = ", ".join(f"{v:.9g}" for v in value)  # float32 sockets: 9 digits say all they hold
    node.props[FOLDED] = json.dumps(folded)
    return True


def _closed(planner: Any, start: Port) -> bool:
    """True when nothing upstream of ``start`` reads a graph interface (which an instance or parent sets)."""
    stack: list[Port] = [start]
    seen: set[int] = set()
    while stack:
        if len(seen) > MAX_FOLD_ELEMENTS:
            return False
        port = stack.pop()
        try:
            hop = planner.resolver.step(port)
        except MtlxError:
            return False
        if hop is None:
            continue
        target = hop.element
        if id(target) in seen:
            continue
        seen.add(id(target))
        if isinstance(target, Input):
            return False  # a graph's or a nodedef's interface input
        if isinstance(target, Output):
            if not isinstance(target.parent, NodeGraph) or target.parent.is_functional:
                return False
            stack.append(target)
        elif isinstance(target, Node):
            stack.extend(target.inputs())
        else:
            return False
    return True
