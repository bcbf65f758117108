"""Textures and procedurals: image (Image Texture node, loaded by the "image" build hook), the linear ramps and
splits, and explicit entries for the categories left to their library nodegraphs.

Image wrappers (tiledimage, gltf_image, gltf_colorimage, gltf_normalmap, gltf_iridescence_thickness,
UsdUVTexture, triplanarprojection) expand from their library nodegraphs around ``image``: the graphs keep
MaterialX's own uv transforms exactly, and each instance gets its own copy with its file baked in (plan.py).
The noises themselves are the noise family (noise.py); the graphs built on them (unifiednoise2d/3d,
randomcolor) expand from their library nodegraphs like the patterns.
"""

from __future__ import annotations

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Entry, Recipe, bnode, port_types, recipe, register, single

IMAGE_HOOK = "image"




def _image(nd: NodeDef) -> Recipe | None:
    """Image Texture; the hook loads the file, sets colour space, extension and interpolation.

    color3/vector3 read the Color output as is (colour -> vector links copy the three channels). color4 and
    vector4 lose their 4th channel like every color4/vector4 link (types.py). float takes the red channel and
    vector2 red and green with z = 0, through Separate/Combine nodes, since Blender's implicit colour -> float
    conversion is a luminance. The multi-node variants key the texture node "tex" for the hook. The import
    option ``image_filtering="exact"`` gives Linear images table/image_exact.py's recipe instead (imp/filtering.py).
    """
    out = port_types(nd)[1].get("out")
    if out in ("color3", "color4", "vector3", "vector4"):
        return single("ShaderNodeTexImage", {"texcoord": "Vector"}, {"out": "Color"}, hook=IMAGE_HOOK)
    tex = bnode("tex", "ShaderNodeTexImage")
    sep = bnode("sep", "ShaderNodeSeparateColor", mode="RGB")
    if out == "float":
        return recipe([tex, sep], {"texcoord": [("tex", "Vector")]}, {"out": ("sep", "Red")},
                       [(("tex", "Color"), ("sep", "Color"))], hook=IMAGE_HOOK)
    if out == "vector2":
        comb = bnode("comb", "ShaderNodeCombineXYZ", {"Z": 0.0})
        return recipe([tex, sep, comb], {"texcoord": [("tex", "Vector")]}, {"out": ("comb", "Vector")},
                       [(("tex", "Color"), ("sep", "Color")), (("sep", "Red"), ("comb", "X")),
                        (("sep", "Green"), ("comb", "Y"))], hook=IMAGE_HOOK)
    return None


def _mix_node(out: str) -> tuple[BNode, str, str, str] | None:
    """A Mix node for a MaterialX value type: (node, A socket, B socket, result socket)."""
    if out == "float":
        return bnode("mix", "ShaderNodeMix", data_type="FLOAT", clamp_factor=True), "A_Float", "B_Float", \
            "Result_Float"
    if out in ("color3", "color4"):
        return (bnode("mix", "ShaderNodeMix", data_type="RGBA", blend_type="MIX", clamp_factor=True,
                      clamp_result=False), "A_Color", "B_Color", "Result_Color")
    if out in ("vector2", "vector3", "vector4"):
        return (bnode("mix", "ShaderNodeMix", data_type="VECTOR", factor_mode="UNIFORM", clamp_factor=True),
                "A_Vector", "B_Vector", "Result_Vector")
    return None


def _ramp(low: str, high: str, axis: str):
    """ramplr/ramptb: mix(low, high, clamp(texcoord.axis, 0, 1)) — the Mix node's clamped factor is exactly that
    (genglsl mx_ramplr_*: ``mix(valuel, valuer, clamp(texcoord.x, 0.0, 1.0))``)."""

    def pick(nd: NodeDef) -> Recipe | None:
        found = _mix_node(port_types(nd)[1].get("out", ""))
        if found is None:
            return None
        mix, a, b, result = found
        sep = bnode("sep", "ShaderNodeSeparateXYZ")
        return recipe([sep, mix], {low: [("mix", a)], high: [("mix", b)], "texcoord": [("sep", "Vector")]},
                       {"out": ("mix", result)}, [(("sep", axis), ("mix", "Factor_Float"))])

    return pick


def _split(low: str, high: str, axis: str):
    """splitlr/splittb: mix(low, high, aastep(center, texcoord.axis)). MaterialX's aastep softens the edge over
    one pixel's filter width (screen-space derivatives); at a single point it is step(center, x), which is what
    Blender computes: Less Than gives 1 left of the centre, picking `low` there."""

    def pick(nd: NodeDef) -> Recipe | None:
        found = _mix_node(port_types(nd)[1].get("out", ""))
        if found is None:
            return None
        mix, a, b, result = found
        sep = bnode("sep", "ShaderNodeSeparateXYZ")
        less = bnode("less", "ShaderNodeMath", operation="LESS_THAN", use_clamp=False)
        return recipe([sep, less, mix],
                       {low: [("mix", b)], high: [("mix", a)], "center": [("less", "Value_001")],
                        "texcoord": [("sep", "Vector")]},
                       {"out": ("mix", result)},
                       [(("sep", axis), ("less", "Value")), (("less", "Value"), ("mix", "Factor_Float"))],
                       exact=False, note="hard edge: MaterialX antialiases the split over one pixel (aastep)")

    return pick


def _none(nd: NodeDef) -> Recipe | None:
    return None


_GRAPH = "library nodegraph (wraps image: MaterialX's uv transforms kept exactly)"
_PATTERN = "library nodegraph"


def register_family() -> None:
    entries = [
        Entry("image", _image, family="texture", doc="Image Texture node + image hook"),
        Entry("ramplr", _ramp("valuel", "valuer", "X"), family="texture", doc="Separate XYZ -> clamped Mix"),
        Entry("ramptb", _ramp("valueb", "valuet", "Y"), family="texture", doc="Separate XYZ -> clamped Mix"),
        Entry("splitlr", _split("valuel", "valuer", "X"), family="texture", doc="Less Than -> Mix (hard edge)"),
        Entry("splittb", _split("valueb", "valuet", "Y"), family="texture", doc="Less Than -> Mix (hard edge)"),
    ]
    graphs = ("tiledimage", "gltf_image", "gltf_colorimage", "gltf_normalmap", "gltf_iridescence_thickness",
              "UsdUVTexture", "triplanarprojection")
    patterns = ("ramp", "ramp_gradient", "ramp4", "checkerboard", "circle", "cloverleaf", "hexagon", "line",
                "grid", "crosshatch", "tiledcircles", "tiledcloverleafs", "tiledhexagons")
    noise_graphs = ("unifiednoise2d", "unifiednoise3d", "randomcolor")
    entries += [Entry(c, _none, family="texture", doc=_GRAPH) for c in graphs]
    entries += [Entry(c, _none, family="texture", doc=_PATTERN) for c in patterns]
    entries += [Entry(c, _none, family="texture", doc=_PATTERN) for c in noise_graphs]
    register(*entries)
