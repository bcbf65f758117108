"""Colour spaces and units of imported values, and the way back on export (no bpy: plan.py and unmap.py use it).

Import (``ValueConverter``): a value written on an input is converted as ``mtlx_core eval`` converts it, with the
core's own managers (``mtlx_core.colorspace.ColorManager``, ``mtlx_core.units.UnitManager``), so Blender holds
what MaterialX computes with: a color3/color4 from its active colour space into the document's working space, a
float/vectorN with a ``unit`` into the unit its reading nodedef input declares, else the scene unit (meter).
Each conversion leaves a record (``Converted.record``): the kind, the two spaces or units, the value as written
and the value Blender got. Nodedef defaults and ``filename`` inputs are never converted (the image's colour
space is the Blender image's, set by the image hook).

Export (``restore_value``): the input keeps its ``colorspace`` or ``unit`` attribute, so the value written back
must be in that space again, never the working-space one (a reader would convert it a second time). A value
still equal to what the import gave Blender is written as it was read; a value changed in Blender is converted
back: units by the inverse ratio, colours by inverting the library's transform numerically (cmlib converts only
*into* ``lin_rec709``; there is no ``lin_rec709_to_srgb_texture``). A value that can't be converted back (a
clamped transform, an unknown unit on this machine) is written in the working space or target unit with the
attribute changed to say so.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ...mtlx_core.colorspace import COLOR_TYPES, ColorManager, MtlxColorSpaceError, convert_color
from ...mtlx_core.errors import Issue, MtlxError, Severity
from ...mtlx_core.library import Library
from ...mtlx_core.model import Document, Input, Node, NodeDef, NodeGraph
from ...mtlx_core.units import UnitManager, convert_unit
from ...mtlx_core.values import Value, format_value

RECORD_KEY = "mtlx_managed"  # custom property (JSON): input name -> record, on a node or a group tree
# A value Blender still holds as the import wrote it: float32 sockets and six-digit value strings both round.
SAME_VALUE_TOLERANCE = 2e-6
_NEWTON_STEPS = 60


@dataclass
class Converted:
    """An imported value after colour management and unit conversion."""

    value: Value
    record: dict[str, Any] | None = None  # None: nothing was converted
    warnings: list[tuple[str, str]] = field(default_factory=list)  # (code, message)


class ValueConverter:
    """Converts the values written on one document's inputs into the working colour space and target units."""

    def __init__(self, library: Library, document: Document):
        self.library = library
        self.colors = ColorManager(library, document)
        self.units = UnitManager(library)

    def apply(self, port: Input, value: Value, props: dict[str, Any], issues: list[Issue]) -> Value:
        """``convert`` for the planner: the value Blender gets; the record goes into ``props`` (a node's or a
        tree's custom properties, as JSON) and the warnings into ``issues``, once each."""
        type_name = port.type
        if type_name not in COLOR_TYPES and not port.attrs.get("unit"):
            return value  # what ``convert`` gives such a value, without its record (most values of a document)
        converted = self.convert(port, type_name, value)
        for code, message in converted.warnings:
            issue = Issue(Severity.WARNING, message, port.source_file, port.line, port.name_path, code)
            if issue not in issues:  # an interface value is planned for its tree and for its group node
                issues.append(issue)
        if converted.record is not None:
            records = managed_records(props)
            records[port.name] = converted.record
            props[RECORD_KEY] = json.dumps(records)
        return converted.value

    def convert(self, holder: Input, type_name: str, value: Value) -> Converted:
        """``value``, written on ``holder`` (a node's input or a compound nodegraph's interface input)."""
        if isinstance(holder.parent, NodeDef) or type_name == "filename":
            return Converted(value)
        written = holder.attrs.get("value", "")
        if type_name in COLOR_TYPES:
            converted, why = self.colors.manage(value, type_name, holder)
            if why is not None:
                return Converted(value, warnings=[("colorspace-unsupported", why)])
            if converted is value:
                return Converted(value)
            record = {"kind": "colorspace", "from": self.colors.source_space(holder), "to": self.colors.target,
                      "written": written, "value": list(converted)}
            return Converted(converted, record)
        if not holder.attrs.get("unit"):
            return Converted(value)
        return self._unit(holder, type_name, value, written)

    def _unit(self, holder: Input, type_name: str, value: Value, written: str) -> Converted:
        readers = interface_readers(holder) or [holder]
        results = [self.units.manage(value, type_name, holder, reader) for reader in readers]
        converted, why = results[0]
        if why is not None:
            return Converted(value, warnings=[("unit-unsupported", why)])
        warnings = []
        if any(other != (converted, None) for other in results[1:]):
            # Blender holds one value per socket; MaterialX converts per reader.
            warnings.append(("unit-readers", f"'{holder.name}' is read by inputs expecting different units; "
                             f"Blender holds one value: the one '{readers[0].name_path}' reads"))
        if converted == value:
            return Converted(value, warnings=warnings)
        unittype, target = self.units.target(holder, readers[0])
        record = {"kind": "unit", "from": holder.attrs["unit"], "to": target, "unittype": unittype,
                  "written": written, "value": list(converted) if isinstance(converted, tuple) else converted}
        return Converted(converted, record, warnings)


def interface_readers(holder: Input) -> list[Input]:
    """The node inputs that read a compound nodegraph's interface input (through nested graphs' interfaces),
    this graph's first, then nested graphs' (each in document order); [] for an input not on a nodegraph."""
    graph = holder.parent
    if not isinstance(graph, NodeGraph):
        return []
    found: list[Input] = []
    work: list[tuple[NodeGraph, str]] = [(graph, holder.name)]
    seen: set[tuple[int, str]] = set()
    while work:
        scope, name = work.pop(0)
        if (id(scope), name) in seen:
            continue
        seen.add((id(scope), name))
        for child in scope.children:
            if not isinstance(child, (Node, NodeGraph)):
                continue
            for port in child.inputs():
                if port.attrs.get("interfacename") != name:
                    continue
                if isinstance(child, NodeGraph) and not child.is_functional:
                    work.append((child, port.name))
                else:
                    found.append(port)
    return found


def managed_records(props: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The conversion records kept on a node or tree (``RECORD_KEY``), by input name."""
    raw = props.get(RECORD_KEY)
    if not raw:
        return {}
    return dict(json.loads(raw)) if isinstance(raw, str) else dict(raw)


# -- export: back into the space or unit the input's attributes name ---------------------------------------------
def restore_value(type_name: str, held: Value, record: dict[str, Any], library: Library
                  ) -> tuple[str, dict[str, str], str | None]:
    """The value text to write for an input the import converted, from the value Blender holds now: the text as
    read when the value is unchanged, else the value converted back. Returns (text, attributes to change, a
    warning or None)."""
    recorded = record.get("value")
    if isinstance(held, tuple) and isinstance(recorded, list) and len(held) < len(recorded):
        held = (*held, *recorded[len(held):])  # a color4 in a 3-float socket: its alpha was never converted
    if _close(held, recorded):
        return record.get("written") or format_value(type_name, held), {}, None
    kind, source, target = record.get("kind"), record.get("from", ""), record.get("to", "")
    try:
        if kind == "unit":
            back = convert_unit(held, target, source, record.get("unittype", ""), library)
        else:
            back = invert_color(tuple(held), source, target, library)
        return format_value(type_name, back), {}, None
    except MtlxError as exc:
        attr = "unit" if kind == "unit" else "colorspace"
        return (format_value(type_name, held), {attr: target},
                f"the value changed in Blender can't be converted back to {attr} '{source}' ({exc.message}); "
                f"written in '{target}' with {attr}=\"{target}\"")


def invert_color(value: Sequence[float], from_space: str, to_space: str, library: Library) -> tuple:
    """The colour in ``from_space`` that the library's transform takes to ``value`` in ``to_space``: Newton's
    method on the forward transform (cmlib's transfer functions and matrices are smooth and monotonic where a
    solution exists). Alpha is kept. Raises MtlxColorSpaceError when there is no solution (a negative channel
    through a transform that clamps at 0)."""
    target = tuple(float(c) for c in value[:3])
    alpha = tuple(float(c) for c in value[3:])

    def forward(x: Sequence[float]) -> tuple[float, ...]:
        return tuple(convert_color(tuple(x), from_space, to_space, library))

    x = list(target)
    for _ in range(_NEWTON_STEPS):
        residual = [a - b for a, b in zip(forward(x), target, strict=True)]
        if _small(residual, target):
            return (*x, *alpha)
        step = _solve(_jacobian(forward, x), [-r for r in residual])
        if step is None:
            break
        x = _line_search(forward, x, step, target, _norm(residual))
    raise MtlxColorSpaceError(f"no colour in '{from_space}' converts to {format_value('color3', target)} in "
                              f"'{to_space}'")


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(float(a) - float(b)) <= SAME_VALUE_TOLERANCE * max(1.0, abs(float(a)), abs(float(b)))
    if isinstance(a, Sequence) and isinstance(b, Sequence) and len(a) == len(b):
        return all(_close(x, y) for x, y in zip(a, b, strict=True))
    return False


def _small(residual: Sequence[float], target: Sequence[float]) -> bool:
    return all(abs(r) <= 1e-11 * max(1.0, abs(t)) for r, t in zip(residual, target, strict=True))


def _norm(v: Sequence[float]) -> float:
    return max(abs(c) for c in v)


def _jacobian(f: Callable[[Sequence[float]], tuple[float, ...]], x: list[float]) -> list[list[float]]:
    """Central differences: rows are outputs, columns inputs."""
    cols = []
    for i in range(3):
        h = 1e-6 * max(1.0, abs(x[i]))
        up, down = list(x), list(x)
        up[i] += h
        down[i] -= h
        cols.append([(a - b) / (2 * h) for a, b in zip(f(up), f(down), strict=True)])
    return [[cols[j][i] for j in range(3)] for i in range(3)]


def _solve(m: list[list[float]], b: list[float]) -> list[float] | None:
    """A 3x3 system by Gaussian elimination with partial pivoting; None when singular."""
    a = [[*row, rhs] for row, rhs in zip(m, b, strict=True)]
    for col in range(3):
        pivot = max(range(col, 3), key=lambda r: abs(a[r][col]))
        if abs(a[pivot][col]) < 1e-14:
            return None
        a[col], a[pivot] = a[pivot], a[col]
        for r in range(col + 1, 3):
            k = a[r][col] / a[col][col]
            a[r] = [x - k * y for x, y in zip(a[r], a[col], strict=True)]
    out = [0.0, 0.0, 0.0]
    for r in (2, 1, 0):
        out[r] = (a[r][3] - sum(a[r][c] * out[c] for c in range(r + 1, 3))) / a[r][r]
    return out


def _line_search(f: Callable[[Sequence[float]], tuple[float, ...]], x: list[float], step: list[float],
                 target: Sequence[float], before: float) -> list[float]:
    """The Newton step, halved until it reduces the residual (piecewise transfer functions can overshoot)."""
    scale = 1.0
    for _ in range(30):
        trial = [a + scale * d for a, d in zip(x, step, strict=True)]
        if _norm([a - b for a, b in zip(f(trial), target, strict=True)]) < before:
            return trial
        scale /= 2
    return [a + scale * d for a, d in zip(x, step, strict=True)]
