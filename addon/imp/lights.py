"""MaterialX lights as Blender light objects: the plan (no bpy); ``addon/blender/lights_build.py`` builds them.

``point_light``, ``directional_light`` and ``spot_light`` (MaterialX's ``libraries/lights``), and pbrlib's ``light``,
are not shader nodes in Blender but objects: each one in the document (at document level or in a compound nodegraph,
any depth) becomes a POINT (radius 0), SUN (angle 0) or SPOT (radius 0) light in a collection named after the
document, and no node in any tree. Their element stays in the import's source record (export starts from it), and a
graph's record keeps the light and an output reading it as read (``record_as_read``), so export writes them back
unchanged, except for the inputs of a light object that was edited in Blender (exp/light_edits.py).

What the inputs mean comes from MaterialX's only definition of these nodes, its hardware shading code
(``lights/genglsl/mx_*_light.glsl``; MSL and Slang are the same): the light gives ``color * intensity`` times an
attenuation, and a BSDF turns it into radiance, a Lambertian one as ``albedo / pi * cos * E``
(``mx_oren_nayar_diffuse_bsdf.glsl``, roughness 0):

- directional: ``E = color * intensity``, travelling along ``direction`` (the light's ``L`` is ``-direction``);
- point: ``E = color * intensity / (d + 1) ** decay_rate``, d the distance to ``position``: not Blender's inverse
  square, even at the default decay_rate 2;
- spot: the point light's ``E`` times ``smoothstep(min(inner, outer), inner, cos)``, cos the angle between the
  light's ``direction`` and the ray to the shaded point. ``inner_angle`` and ``outer_angle`` are compared with a
  cosine directly: they *are* cosines of the half-angles (MaterialX's own rigs write 0.99619 for 5 degrees,
  ``resources/Materials/TestSuite/lights``), neither degrees nor radians.

Measured in Cycles (5.3.1, white Diffuse BSDF roughness 0 on a plane, 16x16 pixel centres, one sample): a Sun of
strength S gives ``S * cos / pi`` (ratio 1.000000 at every pixel), so its strength is the irradiance
``intensity``; a point light of power P and radius 0 gives ``P / (4 pi) * cos / (pi d^2)`` (ratio within 1e-6,
with or without soft falloff), so ``P = 4 pi * intensity``; a spot light the same times
``smoothstep((cos - cos(size / 2)) / ((1 - cos(size / 2)) * blend))`` (within 2e-4 relative where lit, dark
outside), so ``spot_size = 2 acos(outer)`` and ``spot_blend = (inner - outer) / (1 - outer)``. MaterialX's
falloff is made exact by the light's node tree: Light Falloff's Constant output (d^2) over ``(Linear + 1) **
decay_rate`` scales the Emission, which cancels Blender's 1/d^2 (ratio within 1e-6 for decay 0, 1.3, 2 and 3;
the spot within 2e-4 at its edge). Without it the sample's lights (samples/lights_rig.mtlx) would render 1.8 to
2.8 times too bright; with it they agree with the formula within 6.6e-7 (point), 4.7e-7 (sun) and 6.0e-5 (spot,
relative, at every pixel above 1e-3 of the peak; tests/bpy/test_lights.py). Eevee ignores light node trees: it
rendered the point light as ``intensity * cos / (pi d^2)`` within 1.3% (the import says so in ``info``).

pbrlib's ``light`` (``ND_light``: edf, intensity, exposure) has no position of its own: MaterialX's renderers bind
one (``HwLightNode`` reads ``light.position``; its own test rig, ``TestSuite/lights/light_compound_test.mtlx``, wraps
it in a definition whose ``position`` input they set). Its emission is ``edf / (distance * distance) * intensity *
pow(2, exposure)`` (``HwLightNode``; MDL's ``mx_light`` scales its EDF by ``intensity * pow(2, exposure)`` too),
and no edf means no light. So it becomes a POINT at the origin (radius 0, said in ``info``), coloured by its
``uniform_edf``'s colour (folded; any other EDF, or a colour that is not constant, is warned about and white) with
power ``4 pi * intensity * 2^exposure`` and no node tree: Blender's own 1/d^2 is MaterialX's here. Measured in
Cycles with the object moved above the plane (samples/edf_light.mtlx, 16x16): within 1.4e-6 relative at every
pixel; Eevee (no tree to ignore) within 3.0% per pixel, mean ratio 1.0006.

Inputs are read as the core's evaluator reads them (``mtlx_core.evaluate``): colours into the working space,
distances into meters, a connection folded when it is constant; one that is not is warned about and the input
takes its default. MaterialX's renderers bind only written values; an input its nodedef gives no value (colour,
intensity, position, direction) is zero there, so a light without intensity or colour is dark here too (said).
Positions and directions are taken as Blender world coordinates, as the rest of the import takes ``position``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ...mtlx_core.errors import Issue, MtlxError, Severity
from ...mtlx_core.evaluate import Evaluator
from ...mtlx_core.library import Library
from ...mtlx_core.model import Document, Element, Node, NodeDef, NodeGraph, Output, Port
from ...mtlx_core.resolve import Resolver
from ...mtlx_core.values import MtlxValueError, Value, parse_value
from ...mtlx_core.write import to_string
from .plan_data import CONNECTING

# MaterialX category -> (its nodedef, the Blender light type).
LIGHTS: dict[str, tuple[str, str]] = {
    "point_light": ("ND_point_light", "POINT"),
    "directional_light": ("ND_directional_light", "SUN"),
    "spot_light": ("ND_spot_light", "SPOT"),
    "light": ("ND_light", "POINT"),  # pbrlib's: an EDF the renderer places (see plan_edf_light)
}
Warn = Callable[[str], None]
MIN_SPOT_SIZE = math.radians(1.0)  # Blender's smallest spot_size (RNA hard minimum)
MAX_SPOT_SIZE = math.pi  # Blender's widest cone: a hemisphere
MAX_HOPS = 64  # graph outputs followed looking for a light (a chain through nested graphs' outputs)
UNIT_TOLERANCE = 1e-3  # a direction this close to unit length is taken as MaterialX's renderers take it
EEVEE_NOTE = ("Eevee ignores a light's node tree: it renders point and spot lights with Blender's 1/d^2 instead of "
              "MaterialX's 1/(d + 1)^decay_rate, which Cycles renders")


@dataclass
class LightPlan:
    """One MaterialX light as a Blender light object: everything the build needs, in Blender's terms."""

    name: str  # the MaterialX node's name (the object's name)
    name_path: str
    category: str  # point_light | directional_light | spot_light
    blender_type: str  # POINT | SUN | SPOT
    location: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] | None = None  # unit vector the light travels along (SUN, SPOT)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    energy: float = 0.0  # SUN: irradiance in W/m^2; POINT/SPOT: power in W (4 pi * intensity)
    # POINT/SPOT: MaterialX's falloff exponent, built into the light's node tree; None: Blender's own 1/d^2
    decay_rate: float | None = 2.0
    spot_size: float = MAX_SPOT_SIZE / 2
    spot_blend: float = 0.0
    record: dict[str, str] = field(default_factory=dict)  # custom properties for the object (what it came from)


def is_light(node: Element, nodedef: NodeDef | None) -> bool:
    """Whether a node is one of MaterialX's lights (matched to its own nodedef), which become light objects."""
    entry = LIGHTS.get(node.category) if isinstance(node, Node) else None
    return entry is not None and nodedef is not None and nodedef.name == entry[0]


def _candidates(doc: Document) -> list[Node]:
    """Nodes of a light's category where lights are planned, before matching them to nodedefs."""
    found: list[Node] = []
    stack: list[Element] = list(reversed(doc.children))
    while stack:
        el = stack.pop()
        if isinstance(el, NodeGraph) and not el.is_functional:
            stack.extend(reversed(el.children))
        elif isinstance(el, Node) and el.category in LIGHTS:
            found.append(el)
    return found


def has_lights(doc: Document) -> bool:
    """Whether the document has a node of a light's category where lights are planned (a quick test)."""
    return bool(_candidates(doc))


def plan_lights(doc: Document, library: Library) -> tuple[list[LightPlan], list[Issue]]:
    """A LightPlan for every light of the document, and what the conversion has to say (warnings name the
    light; nothing here is an error: a light that can't be read exactly is still made)."""
    candidates = _candidates(doc)
    if not candidates:
        return [], []  # the common case, without an evaluator (it copies the library's tables)
    evaluator = Evaluator(doc, library)
    lib = evaluator.library
    issues: list[Issue] = []
    # a light inside a definition's graph belongs to its instances (not a candidate); a node of a light's
    # category must match the light's own nodedef (``lib``: the library with the document's definitions)
    plans = [_plan_one(node, nd, evaluator, issues) for node in candidates if is_light(node, nd := lib.match(node))]
    issues += [i for i in evaluator.issues if i not in issues]
    return plans, issues


def _plan_one(node: Node, nodedef: NodeDef, evaluator: Evaluator, issues: list[Issue]) -> LightPlan:
    def warn(message: str) -> None:
        issues.append(Issue(Severity.WARNING, f"{node.category}: {message}", node.source_file, node.line,
                            node.name_path, "light"))

    def read(name: str) -> Value:
        return _input_value(node, nodedef, name, evaluator, warn)

    category = node.category
    plan = LightPlan(node.name, node.name_path, category, LIGHTS[category][1],
                     record={"mtlx_name_path": node.name_path, "mtlx_category": category,
                             "mtlx_nodedef": nodedef.name})
    if category == "light":
        return plan_edf_light(plan, node, read, evaluator, warn)
    color = tuple(float(c) for c in read("color"))
    intensity = float(read("intensity"))
    for name, what in (("intensity", "intensity"), ("color", "colour")):
        port = node.input(name)
        if port is None or not any(a in port.attrs for a in (*CONNECTING, "value")):
            warn(f"no {what} is set: MaterialX's renderers use 0, so the light is dark")
    plan.color = _light_colour(color, warn)
    if category != "directional_light":
        plan.location = tuple(float(c) for c in read("position"))  # type: ignore[assignment]
        plan.decay_rate = float(read("decay_rate"))
        plan.energy = 4.0 * math.pi * intensity
    else:
        plan.energy = intensity
    if category != "point_light":
        plan.direction = _direction(tuple(float(c) for c in read("direction")), warn)
    if category == "spot_light":
        plan.spot_size, plan.spot_blend, dark = spot_cone(float(read("inner_angle")), float(read("outer_angle")),
                                                          warn)
        if dark:
            plan.energy = 0.0
    return plan


def plan_edf_light(plan: LightPlan, node: Node, read: Callable[[str], Value], evaluator: Evaluator,
                   warn: Warn) -> LightPlan:
    """pbrlib's ``light``: a point at the origin (it has no position: the renderer places it) emitting its EDF
    times ``intensity * 2^exposure`` with Blender's own inverse square (MaterialX's ``HwLightNode``: ``edf /
    (distance * distance) * intensity * pow(2, exposure)``; MDL's ``mx_light`` scales the same way). A
    ``uniform_edf``'s colour becomes the light's colour, folded by the evaluator; another EDF, or a colour that
    is not constant, is said and the light is white. Not built: an Emission graph in the light's node tree for a
    colour that varies (it would instance the colour's group, which the build hands ``build_rig`` no handle to;
    Eevee would ignore it anyway)."""
    plan.decay_rate = None  # already Blender's 1/d^2: no node tree, so Eevee renders it as Cycles does
    plan.energy = 4.0 * math.pi * float(read("intensity")) * 2.0 ** float(read("exposure"))
    edf = _edf_node(node.input("edf"), evaluator.resolver)
    if edf is None:
        warn("no edf is connected: MaterialX's light emits nothing without one, so the light is dark")
        plan.energy = 0.0
        return plan
    edf_def = evaluator.library.match(edf)
    if edf.category != "uniform_edf" or edf_def is None:
        warn(f"its EDF '{edf.name}' is a {edf.category}: only a uniform_edf's colour is read, the light is a "
             "white point (approximate)")
        return plan
    plan.color = _light_colour(tuple(float(c) for c in _input_value(edf, edf_def, "color", evaluator, warn)), warn)
    plan.record["mtlx_edf"] = edf.name_path
    return plan


def _light_colour(color: tuple[float, ...], warn: Warn) -> tuple[float, float, float]:
    """A Blender light's colour: MaterialX's, a negative channel clamped to 0 (said)."""
    if min(color) < 0.0:
        warn(f"negative colour {color} is clamped to 0 (a Blender light's colour can't be negative)")
    return tuple(max(c, 0.0) for c in color[:3])  # type: ignore[return-value]


def _edf_node(port: Port | None, resolver: Resolver) -> Node | None:
    """The EDF node a light's ``edf`` input reads, through graph outputs and interface inputs."""
    for _ in range(MAX_HOPS):
        if port is None:
            return None
        try:
            hop = resolver.step(port)
        except MtlxError:
            return None
        if hop is None or isinstance(hop.element, Node):
            return hop.element if hop is not None else None
        port = hop.element if isinstance(hop.element, Port) else None
    return None


def _input_value(node: Node, nodedef: NodeDef, name: str, evaluator: Evaluator, warn: Warn) -> Value:
    """What MaterialX's light reads on one input: the written or folded value, else the nodedef's default, else
    zero (what an unbound uniform holds)."""
    default = _default(nodedef, name, evaluator)
    port = node.input(name)
    if port is None:
        return default
    try:
        return evaluator.evaluate_port(port).value
    except MtlxError as exc:
        warn(f"'{name}' has no constant value ({exc.message}); the light uses {_spelled(default)}")
        return default


def _default(nodedef: NodeDef, name: str, evaluator: Evaluator) -> Value:
    declared = evaluator.library.nodedef_input(nodedef, name)
    type_name = declared.type if declared is not None else "float"
    text = declared.attrs.get("value") if declared is not None else None
    if text:
        try:
            return parse_value(type_name, text)
        except MtlxValueError:
            pass  # the library's own default is bad: validation says so; zero, as an unset uniform
    return 0.0 if type_name == "float" else (0.0, 0.0, 0.0)


def _spelled(value: Value) -> str:
    return ", ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"


def _direction(vector: tuple[float, ...], warn: Warn) -> tuple[float, float, float]:
    """The unit direction a light travels along. MaterialX's shading uses the vector as written (a directional
    light's L is -direction; a spot compares dot(L, -direction) with its cosines), so a vector that is not of unit
    length scales those cosines: Blender holds only the direction (said)."""
    length = math.sqrt(sum(c * c for c in vector))
    if length == 0.0:
        warn("no direction is set (MaterialX's renderers use 0, which lights nothing); the light points down (-Z)")
        return (0.0, 0.0, -1.0)
    if abs(length - 1.0) > UNIT_TOLERANCE:
        warn(f"direction has length {length:g}: MaterialX scales the light's cosines by it, Blender takes the "
             "direction only (approximate)")
    return (vector[0] / length, vector[1] / length, vector[2] / length)


def spot_cone(inner: float, outer: float, warn: Warn | None = None) -> tuple[float, float, bool]:
    """Blender's (spot_size, spot_blend) for MaterialX's cosines, and whether the light is dark.

    MaterialX attenuates by ``smoothstep(low, inner, cos)``, ``low = min(inner, outer)``; Cycles by
    ``smoothstep((cos - c) / ((1 - c) * blend))``, ``c = cos(spot_size / 2)``. So ``c = low`` and ``blend = (inner -
    low) / (1 - low)``: an outer cosine above the inner one (a hard edge in MaterialX) gives blend 0. Blender can't
    open a cone past a hemisphere (spot_size <= 180 degrees), close it below 1 degree, or blend by more than 1
    (an inner value above 1); those are approximate. A low value of 1 or more lights nothing in MaterialX.
    """
    def say(message: str) -> None:
        if warn is not None:
            warn(message)

    if not (-1.0 <= inner <= 1.0 and -1.0 <= outer <= 1.0):
        say(f"inner_angle {inner:g} and outer_angle {outer:g} are compared with cosines by MaterialX's spot_light "
            "(its own rigs write 0.99619 for a 5 degree half-angle): values outside [-1, 1] are not cosines")
    low = min(inner, outer)
    if low >= 1.0:
        say("MaterialX's spot_light lights nothing with these angles (the cone's cosine is 1 or more); the light "
            "is made with energy 0")
        return MIN_SPOT_SIZE, 0.0, True
    cos_half = low
    if low < 0.0:
        say(f"the cone's half-angle is {math.degrees(math.acos(max(low, -1.0))):.4g} degrees: a Blender spot opens "
            "to 90 at most (approximate)")
        cos_half = 0.0
    size = 2.0 * math.acos(cos_half)
    if size < MIN_SPOT_SIZE:
        say(f"the cone's half-angle is {math.degrees(size / 2):.3g} degrees: a Blender spot closes to 0.5 at least "
            "(approximate)")
        size = MIN_SPOT_SIZE
        cos_half = math.cos(size / 2)
    blend = (inner - cos_half) / (1.0 - cos_half)
    if blend > 1.0:
        say("the falloff reaches past the cone's axis (inner_angle above 1): Blender's blend stops at 1 "
            "(approximate)")
    return size, min(max(blend, 0.0), 1.0), False


def reads_light(port: Port, resolver: Resolver, made_object: Callable[[Node], bool]) -> bool:
    """Whether a graph's output reads a light made an object (directly or through child graphs' outputs): such an
    output gets no socket, and the graph's record keeps it as read."""
    for _ in range(MAX_HOPS):
        try:
            hop = resolver.step(port)
        except MtlxError:
            return False
        if hop is None or not isinstance(hop.element, (Node, Output)):
            return False
        if isinstance(hop.element, Node):
            return made_object(hop.element)
        port = hop.element
    return False


def record_as_read(props: dict, graph: NodeGraph, made_object: Callable[[Node], bool]) -> None:
    """A compound graph's record (``element_props``) with its lights kept as their XML instead of a reference to
    a node Blender holds (Blender holds none for them): export writes them back where they were, unchanged."""
    names = {c.name for c in graph.children if isinstance(c, Node) and made_object(c)}
    if not names:
        return
    layout = json.loads(props["mtlx_children"])
    for i, (kind, payload) in enumerate(layout):
        if kind == "ref" and payload in names:
            layout[i] = ["xml", to_string(graph.child(payload))]
    props["mtlx_children"] = json.dumps(layout)


__all__ = ["EEVEE_NOTE", "LIGHTS", "LightPlan", "has_lights", "is_light", "plan_edf_light", "plan_lights",
           "reads_light", "record_as_read", "spot_cone"]
