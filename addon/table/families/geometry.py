"""Geometric nodes (texcoord, position, normal, tangent, bitangent, geomcolor, geompropvalue, bump,
heighttonormal), the NPR view direction, and the convolution nodes.

What a one-node table can't say is left to build hooks (addon/imp/hooks.py): which UV map, colour attribute
or named attribute to read, and which ``space`` an instance asks for. Nodes with a ``space`` string are small
groups ending in a Vector Transform from world space (Blender's geometric outputs are world space) to the
nodedef's default space; the "space" hook gives an instance asking for another space its own variant.
Measured on the exact-colour plane (tests/bpy/test_map_geometry.py): UV output z is 0 on meshes, so vector2
texcoords keep z = 0 as the type mapping promises.
"""

from __future__ import annotations

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Entry, Recipe, bnode, math, port_types, recipe, register, single, vmath

SPACE_HOOK = "space"
# MaterialX space names -> Vector Transform spaces. "model" is the object's own space before instancing,
# which for a Blender object is its object space.
BLENDER_SPACE = {"object": "OBJECT", "model": "OBJECT", "world": "WORLD"}




def _transform(vector_type: str, nd: NodeDef) -> BNode:
    """The Vector Transform from world space to the nodedef's default space, keyed "xf": the space hook sets
    ``convert_to`` on the variant an instance with another ``space`` gets."""
    return bnode("xf", "ShaderNodeVectorTransform", vector_type=vector_type, convert_from="WORLD",
                 convert_to=BLENDER_SPACE.get(_space_default(nd), "WORLD"))


def _to_space(source: BNode, socket: str, vector_type: str, nd: NodeDef) -> Recipe:
    return recipe([source, _transform(vector_type, nd)], {}, {"out": ("xf", "Vector")},
                   [((source.key, socket), ("xf", "Vector"))], hook=SPACE_HOOK)


def _position(nd: NodeDef) -> Recipe | None:
    return _to_space(bnode("geo", "ShaderNodeNewGeometry"), "Position", "POINT", nd)


def _normal(nd: NodeDef) -> Recipe | None:
    # Vector Transform of type NORMAL uses the inverse transpose, as a normal transform must.
    return _to_space(bnode("geo", "ShaderNodeNewGeometry"), "Normal", "NORMAL", nd)


def _tangent(nd: NodeDef) -> Recipe | None:
    # MaterialX's hardware generators read the mesh's UV tangent (MikkTSpace), which is Blender's UV tangent.
    # Its OSL generator uses normalize(dPdu), the renderer's own parametric tangent: no fixed meaning on a mesh.
    tan = bnode("tan", "ShaderNodeTangent", direction_type="UV_MAP", uv_map="")
    return _to_space(tan, "Tangent", "VECTOR", nd)


def _bitangent(nd: NodeDef) -> Recipe | None:
    # MaterialX's hardware generators build the bitangent as normalize(cross(N, T)) (implicit bitangents), with
    # no MikkTSpace sign, so mirrored UV islands read the same way in both.
    geo = bnode("geo", "ShaderNodeNewGeometry")
    tan = bnode("tan", "ShaderNodeTangent", direction_type="UV_MAP", uv_map="")
    cross = vmath("cross", "CROSS_PRODUCT")
    unit = vmath("unit", "NORMALIZE")
    return recipe([geo, tan, cross, unit, _transform("VECTOR", nd)], {}, {"out": ("xf", "Vector")},
                   [(("geo", "Normal"), ("cross", "Vector")), (("tan", "Tangent"), ("cross", "Vector_001")),
                    (("cross", "Vector"), ("unit", "Vector")), (("unit", "Vector"), ("xf", "Vector"))],
                   hook=SPACE_HOOK)


def _viewdirection(nd: NodeDef) -> Recipe | None:
    # OSL's I points from the eye to the surface; Blender's Incoming points back to the eye.
    geo = bnode("geo", "ShaderNodeNewGeometry")
    neg = vmath("neg", "SCALE", {"Scale": -1.0})
    return recipe([geo, neg, _transform("VECTOR", nd)], {}, {"out": ("xf", "Vector")},
                   [(("geo", "Incoming"), ("neg", "Vector")), (("neg", "Vector"), ("xf", "Vector"))],
                   hook=SPACE_HOOK)


def _space_default(nd: NodeDef) -> str:
    port = nd.input("space")
    return (port.get("value") if port is not None else None) or "object"


def _texcoord(nd: NodeDef) -> Recipe | None:
    # The UV Map node with no name reads the mesh's active render UV map: MaterialX's index 0 on meshes whose
    # first UV map is the render one. The "uvmap" hook warns about other indices (Blender picks maps by name).
    if port_types(nd)[1].get("out") not in ("vector2", "vector3"):
        return None
    return single("ShaderNodeUVMap", {}, {"out": "UV"}, props={"uv_map": ""}, hook="uvmap")


def _geomcolor(nd: NodeDef) -> Recipe | None:
    out = port_types(nd)[1].get("out")
    if out in ("color3", "color4"):
        # color4's alpha has no place on a Cycles link (see types.py), as for every color4 output.
        return single("ShaderNodeVertexColor", {}, {"out": "Color"}, props={"layer_name": ""}, hook="uvmap")
    if out == "float":
        # The float variant is the first channel; Blender's colour -> float conversion would be a luminance.
        nodes = [bnode("vc", "ShaderNodeVertexColor", layer_name=""), bnode("sep", "ShaderNodeSeparateColor")]
        return recipe(nodes, {}, {"out": ("sep", "Red")}, [(("vc", "Color"), ("sep", "Color"))], hook="uvmap")
    return None


_ATTRIBUTE_OUTPUT = {"float": "Fac", "integer": "Fac", "boolean": "Fac", "color3": "Color", "color4": "Color",
                     "vector2": "Vector", "vector3": "Vector", "vector4": "Vector"}
_GEOMPROP_NOTE = ("Blender's Attribute node gives 0 where the mesh lacks the attribute; MaterialX gives the "
                  "`default` input")


def _geompropvalue(nd: NodeDef) -> Recipe | None:
    out = port_types(nd)[1].get("out")
    if out not in _ATTRIBUTE_OUTPUT:
        return None  # string/filename outputs can't be sockets
    return single("ShaderNodeAttribute", {}, {"out": _ATTRIBUTE_OUTPUT[out]},
                  props={"attribute_type": "GEOMETRY", "attribute_name": ""}, exact=False, note=_GEOMPROP_NOTE,
                  hook="geomprop")


def _bump(nd: NodeDef) -> Recipe | None:
    # MaterialX's bump is normalmap(heighttonormal(height)): screen-space height slopes in texture space with a
    # 1/16 Sobel factor, tangent-space normal scaled by `scale`. Blender's Bump measures slopes in object
    # space; Distance = scale / 16 matches MaterialX where one UV unit spans one Blender unit.
    mul = math("mul", "MULTIPLY", {"Value_001": 1.0 / 16.0})
    bump = bnode("bump", "ShaderNodeBump", {"Strength": 1.0}, invert=False)
    return recipe([mul, bump], {"height": [("bump", "Height")], "scale": [("mul", "Value")],
                                 "normal": [("bump", "Normal")]}, {"out": ("bump", "Normal")},
                   [(("mul", "Value"), ("bump", "Distance"))], exact=False,
                   note="Blender's Bump differentiates the height in object space, MaterialX's in texture space "
                        "(equal when one UV unit spans one Blender unit); tangent and bitangent are not used")


def _heighttonormal(nd: NodeDef) -> Recipe | None:
    """MaterialX's heighttonormal: the tangent-space normal of the height field, normalize(-s/16 dh/du, -s/16 dh/dv,
    1) * 0.5 + 0.5 (its shading code differentiates the height and the texcoord in screen space). Blender's Bump
    gives the perturbed world normal normalize(N - d grad h) from the height's screen-space differences, in object
    space; Distance = scale / 16 and that normal read in the UV tangent frame (T, normalize(N x T), N) is
    MaterialX's where one UV unit spans one Blender unit, as for ``bump``. The texcoord input isn't read: the
    mesh's UV map gives the frame."""
    mul = math("mul", "MULTIPLY", {"Value_001": 1.0 / 16.0})
    bump = bnode("bump", "ShaderNodeBump", {"Strength": 1.0}, invert=False)
    geo = bnode("geo", "ShaderNodeNewGeometry")
    tan = bnode("tan", "ShaderNodeTangent", direction_type="UV_MAP", uv_map="")
    cross, unit = vmath("cross", "CROSS_PRODUCT"), vmath("unit", "NORMALIZE")
    dots = [vmath(f"d{axis}", "DOT_PRODUCT") for axis in "xyz"]
    comb = bnode("comb", "ShaderNodeCombineXYZ")
    enc = vmath("enc", "MULTIPLY_ADD", {"Vector_001": (0.5, 0.5, 0.5), "Vector_002": (0.5, 0.5, 0.5)})
    frame = [("tan", "Tangent"), ("unit", "Vector"), ("geo", "Normal")]
    links = [(("mul", "Value"), ("bump", "Distance")), (("geo", "Normal"), ("cross", "Vector")),
             (("tan", "Tangent"), ("cross", "Vector_001")), (("cross", "Vector"), ("unit", "Vector")),
             (("comb", "Vector"), ("enc", "Vector"))]
    for dot, axis, ref in zip(dots, "XYZ", frame, strict=True):
        links += [(("bump", "Normal"), (dot.key, "Vector")), (ref, (dot.key, "Vector_001")),
                  ((dot.key, "Value"), ("comb", axis))]
    return recipe([mul, bump, geo, tan, cross, unit, *dots, comb, enc],
                  {"in": [("bump", "Height")], "scale": [("mul", "Value")]}, {"out": ("enc", "Vector")}, links,
                  exact=False, note="Blender's Bump differentiates the height in object space, MaterialX's in "
                                    "texture space (equal when one UV unit spans one Blender unit); the UV map's "
                                    "tangent frame stands for the texcoord input")


def _blur(nd: NodeDef) -> Recipe | None:
    # Shader nodes can't sample an input's neighbourhood: pass `in` through rather than output a placeholder 0.
    out = port_types(nd)[1].get("out")
    note = "Blender shader nodes can't blur: `in` passes through unblurred (exact only where it is locally constant)"
    if out == "float":
        return single("ShaderNodeMath", {"in": "Value"}, {"out": "Value"}, props={"operation": "ADD"},
                      defaults={"Value_001": 0.0}, exact=False, note=note)
    if out in ("color3", "color4"):
        return single("ShaderNodeMix", {"in": "A_Color"}, {"out": "Result_Color"},
                      props={"data_type": "RGBA", "blend_type": "MIX", "clamp_result": False},
                      defaults={"Factor_Float": 0.0}, exact=False, note=note)
    if out in ("vector2", "vector3", "vector4"):
        return single("ShaderNodeVectorMath", {"in": "Vector"}, {"out": "Vector"}, props={"operation": "ADD"},
                      defaults={"Vector_001": (0.0, 0.0, 0.0)}, exact=False, note=note)
    return None


def _none(nd: NodeDef) -> Recipe | None:
    return None


def register_family() -> None:
    register(
        Entry("texcoord", _texcoord, family="geometry", doc="UV Map node (active render map = index 0)"),
        Entry("position", _position, family="geometry", doc="Geometry Position -> Vector Transform (space)"),
        Entry("normal", _normal, family="geometry", doc="Geometry Normal -> Vector Transform (space)"),
        Entry("tangent", _tangent, family="geometry", doc="UV Tangent -> Vector Transform (space)"),
        Entry("bitangent", _bitangent, family="geometry", doc="normalize(cross(N, UV tangent)) (space)"),
        Entry("geomcolor", _geomcolor, family="geometry", doc="Color Attribute node (active render attribute)"),
        Entry("geompropvalue", _geompropvalue, family="geometry", doc="Attribute node named by `geomprop`"),
        Entry("geompropvalueuniform", _none, family="geometry",
              doc="string/filename: its default, planned by imp/strings.py (Blender has no per-object string "
                  "lookup)"),
        Entry("bump", _bump, family="geometry", doc="Blender Bump node (approximate)"),
        Entry("UsdPrimvarReader", _none, family="geometry", doc="library nodegraph over geompropvalue"),
        Entry("viewdirection", _viewdirection, family="geometry", doc="-Geometry Incoming -> Vector Transform"),
        Entry("facingratio", _none, family="geometry", doc="library nodegraph"),
        Entry("gooch_shade", _none, family="geometry", doc="library nodegraph"),
        Entry("blur", _blur, family="geometry", doc="pass-through (approximate: no neighbourhood in shaders)"),
        Entry("heighttonormal", _heighttonormal, family="geometry",
              doc="Bump's normal in the UV tangent frame, encoded (approximate, as bump)"),
    )
