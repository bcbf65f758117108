"""Unit conversion of float and vectorN values (``unit=``, ``unittype=``), as MaterialX's unit system does it.

Public functions:

* ``unit_scales(library)``: ``{unittype: {unit: scale}}`` from the ``<unittypedef>`` and ``<unitdef>`` elements
  of the library and the document (stdlib_defs.mtlx defines ``distance``: nanometer … mile, relative to meter,
  and ``angle``: degree, radian). Nothing is hard-coded: a document may add units or unit types.
* ``convert_unit(value, from_unit, to_unit, unittype, library)``: ``value * scale[from] / scale[to]`` on every
  component; raises MtlxUnitError for an unknown unit or unit type.
* ``UnitManager``: what the evaluator uses: the rule below, reporting instead of raising.

The rule (MaterialX 1.39.5 ``ShaderGraph::populateUnitTransformMap``, ``UnitSystem``, ``LinearUnitConverter``):

* Only a value's own ``unit`` is converted (``unit`` is not inherited), on float, vector2, vector3 and vector4
  values; a ``filename`` input's unit is for the file's texels and is left alone.
* The unit type is the input's ``unittype``, else the reading node's nodedef input's (the spec allows either;
  MaterialX's shader generator reads only the input's own and silently skips the other case). It must be declared
  by a ``<unittypedef>``.
* The target is the unit the nodedef input declares (``ValueElement::getActiveUnit``: e.g. ``rotate2d``'s
  ``amount`` is in degrees), else the application's scene unit for the unit type: ``target_units``, by default
  ``{"distance": "meter"}``, the ``GenOptions.targetDistanceUnit`` that MaterialXView, the render tests and the
  texture baker set. MaterialX has no scene unit for angles: an angle on an input whose nodedef names no unit has
  no target (MaterialX's generator throws "Unrecognized destination unit: meter"); we leave it and report.
* The nodedef that decides is the one of the node that *reads* the value: for a compound nodegraph's interface
  input read through ``interfacename``, the inner node's. A nodedef's own default values are used as written.
* Scales are computed in float64; MaterialX's ratio is a float32 (100 centimeter is 1.0000000149 in its shader).
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping

from .errors import MtlxError
from .library import Library
from .model import Element, Input, Node, NodeGraph
from .values import Value

UNIT_VALUE_TYPES = frozenset({"float", "vector2", "vector3", "vector4"})
# The scene units MaterialX applications use when a nodedef names none (GenOptions.targetDistanceUnit).
DEFAULT_TARGET_UNITS: Mapping[str, str] = {"distance": "meter"}


class MtlxUnitError(MtlxError):
    """An unknown unit or unit type, or a value that can't carry a unit."""


_scales: weakref.WeakKeyDictionary[Library, dict[str, dict[str, float]]] = weakref.WeakKeyDictionary()


def unit_scales(library: Library) -> dict[str, dict[str, float]]:
    """Every declared unit type and the scale of each of its units. A unitdef of an undeclared unit type is
    ignored, as MaterialX ignores it; a unit without a ``scale`` has scale 1."""
    found = _scales.get(library)
    if found is not None:
        return found
    declared: set[str] = set()
    units: dict[str, dict[str, float]] = {}
    for doc in library.documents:
        for el in doc.elements("unittypedef"):
            declared.add(el.name)
        for unitdef in doc.elements("unitdef"):
            table = units.setdefault(unitdef.get("unittype") or "", {})
            for unit in unitdef.elements("unit"):
                try:
                    scale = float(unit.get("scale") or "1")
                except ValueError:
                    continue  # a scale that isn't a number defines no unit (validation reports it)
                if unit.name and scale != 0.0:
                    # A later definition wins, as in MaterialX; library documents come before the document's own.
                    table[unit.name] = scale
    found = _scales[library] = {name: units.get(name, {}) for name in declared}
    return found


def convert_unit(value: Value, from_unit: str, to_unit: str, unittype: str, library: Library | None = None) -> Value:
    """A float or a tuple of floats converted from one unit of a unit type to another."""
    if library is None:
        from .library import load_library

        library = load_library()
    scales = unit_scales(library).get(unittype)
    if scales is None:
        raise MtlxUnitError(f"unknown unit type '{unittype}' (declared: {', '.join(sorted(unit_scales(library)))})")
    for unit in (from_unit, to_unit):
        if unit not in scales:
            raise MtlxUnitError(f"unknown {unittype} unit '{unit}' (known: {', '.join(scales)})")
    if from_unit == to_unit:
        return value
    ratio = scales[from_unit] / scales[to_unit]
    if isinstance(value, tuple):
        return tuple(float(c) * ratio for c in value)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value) * ratio
    raise MtlxUnitError(f"{value!r} is not a number or a vector: it can't carry a unit")


class UnitManager:
    """Converts values with a ``unit`` into the unit their reader expects (see the module docstring)."""

    def __init__(self, library: Library, target_units: Mapping[str, str] | None = None):
        self.library = library
        self.target_units = dict(DEFAULT_TARGET_UNITS if target_units is None else target_units)

    def target(self, holder: Element, reader: Element) -> tuple[str, str]:
        """The unit type of a value written on ``holder`` and read through ``reader``, and the unit it converts
        into: the reading nodedef input's declared unit, else the scene unit of that type ("" when unknown)."""
        declaration = self.declaration(reader) or (self.declaration(holder) if holder is not reader else None)
        unittype = (holder.get("unittype") or reader.get("unittype")
                    or (declaration.get("unittype") if declaration is not None else None) or "")
        target = (declaration.get("unit") if declaration is not None else None) or self.target_units.get(unittype, "")
        return unittype, target

    def manage(self, value: Value, type_name: str, holder: Element, reader: Element) -> tuple[Value, str | None]:
        """The value written on ``holder`` and read through the input ``reader`` (the same input, or a node input
        whose ``interfacename`` led to ``holder``), in its target unit; or as written, with why it couldn't be."""
        unit = holder.attrs.get("unit")
        if not unit or type_name == "filename":
            return value, None
        if type_name not in UNIT_VALUE_TYPES:
            return value, (f"unit '{unit}' on a {type_name} value: only float and vectorN values are converted; "
                           "the value is used as written")
        unittype, target = self.target(holder, reader)
        if not unittype:
            return value, (f"unit '{unit}' has no unittype (neither the input nor its nodedef declares one); the "
                           "value is used as written")
        if unittype not in unit_scales(self.library):
            return value, f"unknown unit type '{unittype}' (no <unittypedef>); the value is used as written"
        if not target:
            return value, (f"no target {unittype} unit for '{unit}': the nodedef input declares none and there is "
                           f"no scene {unittype} unit; the value is used as written")
        try:
            return convert_unit(value, unit, target, unittype, self.library), None
        except MtlxUnitError as exc:
            return value, f"{exc.message}; the value is used as written"

    def declaration(self, port: Element) -> Input | None:
        """The nodedef input that declares a node's (or a functional graph's) input, if any."""
        owner = port.parent
        if isinstance(owner, Node):
            nd = self.library.match(owner)
        elif isinstance(owner, NodeGraph):
            nd = self.library.nodedef_for_graph(owner)
        else:
            return None
        return self.library.nodedef_input(nd, port.name) if nd is not None else None
