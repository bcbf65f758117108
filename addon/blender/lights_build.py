"""Build the light objects ``imp/lights.py`` planned: one collection per document (the light rig), linked to the scene.

Every light has radius 0 (a Sun angle 0), as MaterialX's are points and directions. Point and spot lights get a
node tree that gives MaterialX's falloff (imp/lights.py: measured exact in Cycles): Light Falloff's Constant output
(strength * d^2) over ``(Linear + 1) ** decay_rate`` as the Emission's strength, so Cycles' 1/d^2 becomes
1/(d + 1)^decay_rate. Blender lights point along their local -Z: the object is turned so -Z is the direction the
MaterialX light travels (``to_track_quat``), Y kept as up where it can be. pbrlib's ``light`` already falls off as
1/d^2 in MaterialX: it gets no tree, and sits at the origin (it has no position; said in ``info``).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path

import bpy
from mathutils import Vector

from ..context import SOURCE_KEY, ImportContext, ImportReport
from ..imp.lights import EEVEE_NOTE, LightPlan

FALLOFF_LABEL = "MaterialX falloff: d^2 / (d + 1)^decay_rate"


def build_rig(plans: list[LightPlan], ctx: ImportContext, report: ImportReport) -> bpy.types.Collection | None:
    """The document's lights as objects in a collection named after the document (the light rig), said in the
    report (``lights``, one ``info`` line, and Eevee's difference); None when it has none."""
    if not plans:
        return None
    rig, report.lights = build_lights(plans, ctx, Path(ctx.path).stem or "document")
    count = len(report.lights)
    made = f"{count} lights imported as objects" if count != 1 else "1 light imported as an object"
    report.info.append(f"{made} in collection '{rig.name}'")
    if any(p.decay_rate is not None and p.blender_type != "SUN" for p in plans):
        report.info.append(EEVEE_NOTE)
    placed = [p.name_path for p in plans if p.category == "light"]
    if placed:
        report.info.append(f"{', '.join(placed)}: MaterialX's light has no position of its own (the renderer "
                           "places it); imported as a point light at the origin")
    return rig


def build_lights(plans: Iterable[LightPlan], ctx: ImportContext, rig_name: str,
                 scene: bpy.types.Scene | None = None) -> tuple[bpy.types.Collection, list[dict[str, str]]]:
    """Make the light objects in a new collection ``rig_name`` linked to ``scene`` (the context's by default).
    Returns the collection and one ``{name, type, blender_object}`` per light. If a light fails, everything made
    here is removed again before the error goes on."""
    scene = scene or bpy.context.scene or bpy.data.scenes[0]
    made: list[tuple] = []  # (bpy.data collection, datablock) in the order they were made
    collection = bpy.data.collections.new(rig_name)
    made.append((bpy.data.collections, collection))
    records: list[dict[str, str]] = []
    try:
        scene.collection.children.link(collection)
        for plan in plans:
            obj = _light_object(plan, made)
            collection.objects.link(obj)
            records.append({"name": plan.name_path, "type": plan.category, "blender_object": obj.name})
    except BaseException:
        for owner, block in reversed(made):
            owner.remove(block)
        raise
    collection["mtlx_light_rig"] = ctx.path
    return collection, records


def _light_object(plan: LightPlan, made: list) -> bpy.types.Object:
    data = bpy.data.lights.new(plan.name, plan.blender_type)
    made.append((bpy.data.lights, data))
    data.color = plan.color
    data.energy = plan.energy
    if plan.blender_type == "SUN":
        data.angle = 0.0
    else:
        data.shadow_soft_size = 0.0  # a point: MaterialX's lights have no size
        data.use_soft_falloff = False
        if plan.decay_rate is not None:  # pbrlib's light falls off as Blender's do: no tree
            _falloff_tree(data, plan.decay_rate)
    if plan.blender_type == "SPOT":
        data.spot_size = plan.spot_size
        data.spot_blend = plan.spot_blend
    obj = bpy.data.objects.new(plan.name, data)
    made.append((bpy.data.objects, obj))
    obj.location = plan.location
    if plan.direction is not None:
        obj.rotation_euler = Vector(plan.direction).to_track_quat("-Z", "Y").to_euler()
    for key, value in plan.record.items():
        obj[key] = value
    return obj


def _falloff_tree(light: bpy.types.Light, decay_rate: float) -> None:
    """Emission strength d^2 / (d + 1)^decay_rate from Light Falloff (strength 1: Linear is d, Constant d^2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Light.use_nodes: always on from 5.x, deprecated
        if not light.use_nodes:
            light.use_nodes = True
    tree = light.node_tree
    tree.nodes.clear()
    falloff = tree.nodes.new("ShaderNodeLightFalloff")
    falloff.inputs["Strength"].default_value = 1.0
    falloff.inputs["Smooth"].default_value = 0.0
    shifted = _math(tree, "ADD", 1.0)
    power = _math(tree, "POWER", decay_rate)
    power.name = power.label = "decay_rate"
    ratio = _math(tree, "DIVIDE", None)
    ratio.label = FALLOFF_LABEL
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    output = tree.nodes.new("ShaderNodeOutputLight")
    links = tree.links
    links.new(falloff.outputs["Linear"], shifted.inputs[0])
    links.new(shifted.outputs[0], power.inputs[0])
    links.new(falloff.outputs["Constant"], ratio.inputs[0])
    links.new(power.outputs[0], ratio.inputs[1])
    links.new(ratio.outputs[0], emission.inputs["Strength"])
    links.new(emission.outputs[0], output.inputs["Surface"])
    for i, node in enumerate((falloff, shifted, power, ratio, emission, output)):
        node.location = (200.0 * i - 500.0, 0.0)


def _math(tree: bpy.types.NodeTree, operation: str, second: float | None) -> bpy.types.Node:
    node = tree.nodes.new("ShaderNodeMath")
    node.operation = operation
    if second is not None:
        node.inputs[1].default_value = second
    return node


def mark_source(collection: bpy.types.Collection, source: str) -> None:
    """Name the import's source record on the rig and its lights, as on everything else the import made."""
    collection[SOURCE_KEY] = source
    for obj in collection.objects:
        obj[SOURCE_KEY] = source


__all__ = ["FALLOFF_LABEL", "build_lights", "build_rig", "mark_source"]
