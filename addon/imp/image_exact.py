"""Per image settings of the exact image recipe (bpy): the copy of its group made for one image and settings.

table/image_exact.py declares the group (four Closest lookups blended in nodes); what depends on the image is
set here, by the image hook (hooks.py), in the copy ``hooks._variant`` makes per image and settings: the size
the texel arithmetic uses, the lookups' image and extension, the filter (closest zeroes the blend weights and
the half-texel offset; cubic reads the first lookup, Cubic, at the point itself), which axes are ``constant``
(their border and off-image masks) and whether the sRGB decode after the blend is on. It only edits the
datablocks it is given, so it imports no bpy (Blender's types are ``Any`` here).
"""

from __future__ import annotations

from typing import Any

from ..table.image_exact import LOOKUPS

_EDGE = 1e-6  # the off-image mask's ramp beyond uv 0 and 1: a point further off reads the default


def configure(tree: Any, image: Any, extension: str, filtertype: str,
              constant: tuple[bool, bool], decode: bool) -> None:
    """Set the exact recipe's per-image values in ``tree`` (a copy of the recipe group)."""
    nodes = tree.nodes
    w, h = (float(max(1, s)) for s in image.size)
    linear = filtertype == "linear"
    nodes["p"].inputs[1].default_value = (w, h, 0.0)
    nodes["p"].inputs[2].default_value = (-0.5, -0.5, 0.0) if linear else (0.0, 0.0, 0.0)
    nodes["f"].inputs[1].default_value = (1.0, 1.0, 0.0) if linear else (0.0, 0.0, 0.0)
    for key in ("tL", "tH"):
        nodes[key].inputs[1].default_value = (w, h, 1.0)
    for key in LOOKUPS:
        tex = nodes[key]
        tex.image = image
        tex.extension = extension
        tex.interpolation = "Closest"
    if filtertype == "cubic":
        first = nodes[LOOKUPS[0]]
        first.interpolation = "Cubic"
        group_input = next(n for n in nodes if n.bl_idname == "NodeGroupInput")
        source = next((s for s in group_input.outputs if s.name == "texcoord"), None)
        if source is not None:
            tree.links.new(source, first.inputs["Vector"])
    for key in ("dL", "dH"):
        nodes[key].inputs[1].default_value = (w / 2.0, h / 2.0, 0.0)
    for key in ("inL", "inH"):
        _ranges(nodes[key], (w / 2.0 - 0.5, h / 2.0 - 0.5), (w / 2.0 + 0.5, h / 2.0 + 0.5),
                [(1.0, 0.0) if c else (1.0, 1.0) for c in constant])
    _ranges(nodes["off"], (0.5, 0.5), (0.5 + _EDGE, 0.5 + _EDGE),
            [(0.0, 1.0) if c else (0.0, 0.0) for c in constant])
    factor = next(s for s in nodes["dec"].inputs if s.identifier == "Factor_Float")
    factor.default_value = 1.0 if decode else 0.0


def _ranges(node: Any, low: tuple[float, float], high: tuple[float, float],
            to: list[tuple[float, float]]) -> None:
    """A vector Map Range's ranges per axis (x, y); z maps 0..1 to 0 and is never read."""
    sockets = {s.identifier: s for s in node.inputs}
    sockets["From_Min_FLOAT3"].default_value = (*low, 0.0)
    sockets["From_Max_FLOAT3"].default_value = (*high, 1.0)
    sockets["To_Min_FLOAT3"].default_value = (to[0][0], to[1][0], 0.0)
    sockets["To_Max_FLOAT3"].default_value = (to[0][1], to[1][1], 0.0)
