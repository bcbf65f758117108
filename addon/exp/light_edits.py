"""Export: what was changed on an imported light object, written into its MaterialX light.

The import makes every light of a document a Blender light object (imp/lights.py plans it, blender/
lights_build.py builds it) and export starts from the import's source record, so an untouched light is written
back exactly as it was read. This pass plans the document's lights again, compares each plan with the object
that carries its record (``mtlx_name_path``) and writes the inputs whose Blender state differs, inverting the
import's conversions:

* ``position``: the object's world location (meters; converted into the input's own ``unit`` when it has one);
* ``direction``: the object's -Z axis in world space (directional and spot lights);
* ``color``: the light's colour, a working-space value (the input keeps its meaning: ``colorspace`` is set to the
  working space where the value would otherwise be read in another space);
* ``intensity``: the energy, over 4 pi for point and spot lights (Blender's radius-0 point of power P gives
  P / (4 pi) per steradian), as is for a directional light's irradiance, over 4 pi * 2^exposure for pbrlib's
  ``light``;
* ``decay_rate``: the exponent in the light's falloff node tree (lights_build ``decay_rate`` node);
* ``inner_angle``/``outer_angle``: the cosines the spot's size and blend stand for (``outer = cos(size / 2)``,
  ``inner = outer + blend * (1 - outer)``, the inverse of ``imp/lights.spot_cone``).

A written input loses its connection (a folded constant that was edited is now a value: said as a warning).
What a MaterialX light can't hold is said too: pbrlib's ``light`` has no position or direction, and its colour
is its EDF's. A light whose object was deleted is written as read. The objects' state comes from
gather_spaces.light_states (the bpy side); this module is pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...mtlx_core.colorspace import active_colorspace, needs_conversion, working_colorspace
from ...mtlx_core.errors import MtlxError
from ...mtlx_core.library import Library
from ...mtlx_core.model import Document, Input, Node
from ...mtlx_core.units import convert_unit
from ...mtlx_core.values import Value, close_values, format_value, parse_value
from ..context import ExportReport
from ..imp.lights import LightPlan, plan_lights
from ..imp.plan_data import CONNECTING as PLAN_CONNECTING

TOLERANCE = 1e-5  # relative: what a float32 round trip of the import's values keeps
# what a written value replaces: the port's connection, and the channels it picked from that connection
CONNECTING = (*PLAN_CONNECTING, "channels")
# Blender state -> the MaterialX inputs it writes, per light category
WRITES = {
    "point_light": ("position", "color", "intensity", "decay_rate"),
    "spot_light": ("position", "direction", "color", "intensity", "decay_rate", "inner_angle", "outer_angle"),
    "directional_light": ("direction", "color", "intensity"),
    "light": ("intensity",),
}
TYPES = {"position": "vector3", "direction": "vector3", "color": "color3", "intensity": "float",
         "decay_rate": "float", "inner_angle": "float", "outer_angle": "float"}


@dataclass(frozen=True)
class LightState:
    """An imported light object as it is now (gather_spaces.light_states reads it)."""

    object_name: str
    location: tuple[float, float, float]  # world space, meters
    direction: tuple[float, float, float]  # the object's -Z axis in world space, unit length
    color: tuple[float, float, float]
    energy: float
    decay_rate: float | None  # the falloff tree's exponent; None without the tree
    spot_size: float
    spot_blend: float


def write_light_edits(doc: Document, states: dict[str, LightState], library: Library, report: ExportReport) -> None:
    """Write into ``doc`` (the source record being exported) the inputs of the lights whose objects (``states``,
    by the light's name path) were edited."""
    if not states:
        return
    plans, _issues = plan_lights(doc, library)  # what each element imports as (its warnings were said then)
    for plan in plans:
        state = states.get(plan.name_path)
        element = doc.descendant(plan.name_path)
        if state is None or not isinstance(element, Node):
            continue  # deleted in Blender, or a record naming something the document lost: written as read
        edits = _edits(plan, state, element, report)
        for name, value in edits.items():
            _write(doc, element, name, value, report)
        if edits:
            report.info.append(f"light '{plan.name_path}': {', '.join(edits)} written from its Blender light "
                               f"'{state.object_name}' (edited in Blender)")


def _edits(plan: LightPlan, state: LightState, element: Node, report: ExportReport) -> dict[str, Value]:
    """The inputs whose Blender state differs from the plan, with their new MaterialX values."""
    edits: dict[str, Value] = {}
    recoloured = not _same(state.color, plan.color)
    if plan.category == "light":  # pbrlib's: it has no place, and its colour is its EDF's
        moved = not _same(state.location, plan.location) or not _same(state.direction, (0.0, 0.0, -1.0))
        lost = [what for what, changed in (("where it is", moved), ("its colour", recoloured)) if changed]
        if lost:
            report.warnings.append(f"light '{plan.name_path}': {' and '.join(lost)} can't be written (MaterialX's "
                                   "light has no position of its own and takes its colour from its EDF); kept as "
                                   "read")
        if not _same(state.energy, plan.energy):
            exposure = _written_float(element, "exposure", 0.0)
            edits["intensity"] = state.energy / (4.0 * math.pi * 2.0 ** exposure)
        return edits
    wanted = WRITES[plan.category]
    if "position" in wanted and not _same(state.location, plan.location):
        edits["position"] = state.location
    if "direction" in wanted and plan.direction is not None and not _same(state.direction, plan.direction):
        edits["direction"] = state.direction
    if recoloured:
        edits["color"] = state.color
    if not _same(state.energy, plan.energy):
        sun = plan.category == "directional_light"
        edits["intensity"] = state.energy if sun else state.energy / (4.0 * math.pi)
    if "decay_rate" in wanted and state.decay_rate is not None and plan.decay_rate is not None and \
            not _same(state.decay_rate, plan.decay_rate):
        edits["decay_rate"] = state.decay_rate
    if plan.category == "spot_light" and not (_same(state.spot_size, plan.spot_size)
                                              and _same(state.spot_blend, plan.spot_blend)):
        outer = math.cos(state.spot_size / 2.0)
        edits["outer_angle"] = outer
        edits["inner_angle"] = outer + state.spot_blend * (1.0 - outer)
    return edits


def _same(a, b) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return abs(float(a) - float(b)) <= TOLERANCE * max(1.0, abs(float(a)), abs(float(b)))


def _written_float(element: Node, name: str, default: float) -> float:
    port = element.input(name)
    value = _parsed("float", port.attrs.get("value")) if port is not None else None
    return float(value) if value is not None else default


def _write(doc: Document, element: Node, name: str, value: Value, report: ExportReport) -> None:
    """One input of the light, as a value (its connection, if any, replaced: said)."""
    mtype = TYPES[name]
    port = element.input(name)
    if port is None:
        port = Input("input", {"name": name, "type": mtype})
        element.add(port)
    connected = [a for a in CONNECTING if a in port.attrs]
    if connected:
        report.warnings.append(f"light '{element.name_path}': '{name}' was connected ({port.attrs[connected[0]]}); "
                               "the edited value replaces the connection")
        for attr in connected:
            del port.attrs[attr]
    if name == "position" and port.attrs.get("unit") and port.attrs.get("unittype"):
        try:  # written in the unit the document chose (the import read it into meters)
            value = convert_unit(value, "meter", port.attrs["unit"], port.attrs["unittype"])
        except MtlxError:
            del port.attrs["unit"]
    if mtype == "color3":
        port.attrs.pop("colorspace", None)
        working = working_colorspace(doc)
        active = active_colorspace(port, doc)
        if active and needs_conversion(active, working):
            port.attrs["colorspace"] = working  # the value is a working-space colour (what the import made)
    old = _parsed(mtype, port.attrs.get("value"))
    if old is None or not close_values(old, value, 1e-7):  # a value that didn't change keeps its spelling
        port.attrs["value"] = format_value(mtype, value)


def _parsed(mtype: str, text: str | None) -> Value | None:
    try:
        return parse_value(mtype, text) if text is not None else None
    except MtlxError:
        return None


__all__ = ["LightState", "write_light_edits"]
