"""Geometry, coordinates and normals: Blender's input nodes as stdlib MaterialX nodes, and the reason each output
MaterialX has no node for is lost (``LOST_OUTPUTS``; exp/natives.py names it in the export's warnings, and
``lost_reason`` says why a whole node is lost).

- Texture Coordinate: UV -> texcoord, Object -> position (object), Normal -> normal (object), Reflection ->
  V - 2 (N . V) N of the world view direction and normal (Cycles reflects the incoming direction about the
  shading normal, in world space; front faces, as Fresnel). Generated: lost here; with an object using the
  exported material, exp/generated.py has already made it position * scale + offset. Camera, Window: with a
  scene camera, exp/camera_coords.py has given the node that camera's rows (``CAMERA_ROWS``, ``WINDOW_ROWS``
  props), written as dot products of world position with them (Window divided by w); without one, lost.
- UV Map -> texcoord (active map) or geompropvalue (named). Color Attribute -> geomcolor or geompropvalue the
  same way, Alpha its 4th channel. Attribute (Geometry type) -> geompropvalue of the output's type, Alpha the
  4th channel of a color4 read; Object, Instancer and View Layer attributes: lost.
- Geometry: Position / Normal -> position / normal (world), Incoming -> -viewdirection, True Normal -> normal
  (world: the geometric normal equals the shading normal on flat faces; smooth-shaded faces differ, warned).
  Tangent, Parametric, Backfacing, Pointiness, Random Per Island: lost.
- Object Info: Location -> the object's origin, transformpoint((0, 0, 0), object -> world). Exact. The other
  outputs: lost.
- Normal Map, tangent space (active UV map) -> normalmap; object and world space, and Blender's own
  object/world conventions (y and z flipped): Cycles' svm_node_normal_map; then Strength as Cycles applies it,
  normalize(N + (Nm - N) s) with s >= 0 (N the world shading normal). Exact on front faces (Blender negates
  the normal on back faces), except tangent space at Strength other than 1: within TANGENT_STRENGTH_BOUND
  (measured 6.6e-3 at 0.6 through export and re-import; not yet traced to the export or the import).
- Vector Displacement, tangent space: displacement(Vector - Midlevel, Scale). Object and world space: lost.
- Voronoi Texture: ``lost_reason`` gives reverse_textures2.voronoi_lost's reason (metric, feature, dimensions,
  Detail), LOST_OUTPUTS its Position / W / Radius outputs.
"""

from __future__ import annotations

from ..exp.records import GNode
from .reverse_graph import Graph
from .reverse_nodes import Expansion, Feed, Part, _one, linked, part, sock, val, value_of
from .reverse_textures2 import VORONOI_LOST_OUTPUTS, voronoi_lost

TANGENT_STRENGTH_BOUND = 1e-2
# The props exp/camera_coords.py gives a Texture Coordinate node: the scene camera's rows, three of four floats
# each (a, b, c, d: a·Px + b·Py + c·Pz + d of world position) for Camera's x, y, z and Window's x, y, w.
CAMERA_ROWS, WINDOW_ROWS = "camera_rows", "window_rows"
PROPS_READ = frozenset({"attribute_type", "attribute_name", "from_instancer", "object", "space", "uv_map",
                        "layer_name"})

_NO_SCREEN = ("MaterialX has no camera or screen space, and the scene has no camera{} whose matrices the export "
              "could write them with")
# Blender output -> why it has no MaterialX form, per node type (the export's warning names the output and this).
LOST_OUTPUTS: dict[str, dict[str, str]] = {
    "ShaderNodeTexCoord": {
        "Generated": "Blender's Generated coordinates span the object's texture space (its bounding box by "
                     "default), which MaterialX has no node for; the export writes them as object-space position "
                     "only with the texture space of an object using the exported material",
        "Camera": _NO_SCREEN.format(""),
        "Window": _NO_SCREEN.format(" (or a panoramic one, which has no such matrix)")},
    "ShaderNodeNewGeometry": {
        "Tangent": "Blender's Geometry Tangent runs around the object's Z axis (from Generated coordinates); "
                   "MaterialX's tangent follows the UV map",
        "Parametric": "the position inside the triangle has no MaterialX node",
        "Backfacing": "MaterialX's standard library has no front/back-facing node",
        "Pointiness": "mesh curvature has no MaterialX node",
        "Random Per Island": "mesh islands have no MaterialX node"},
    "ShaderNodeObjectInfo": {
        "Color": "the object's colour is an object property, which MaterialX can't read",
        "Alpha": "the object's colour is an object property, which MaterialX can't read",
        "Object Index": "object indices have no MaterialX node", "Material Index": "material indices have no "
                                                                                   "MaterialX node",
        "Random": "the per-object random number has no MaterialX node"},
    "ShaderNodeTexVoronoi": VORONOI_LOST_OUTPUTS,
}


def lost_reason(node: GNode) -> str | None:
    """Why a node whose mapping returned None has no MaterialX form, where that depends on its settings or on
    which outputs are used (None: the caller's generic reason)."""
    idname = node.bl_idname
    if idname == "ShaderNodeTexVoronoi":
        return voronoi_lost(node)
    lost = LOST_OUTPUTS.get(idname)
    if lost is not None:
        used = [o.identifier for o in node.outputs if o.from_kind and o.identifier in lost]
        if used:
            return "; ".join(f"'{o}': {lost[o]}" for o in used)
    if idname == "ShaderNodeAttribute" and node.props.get("attribute_type", "GEOMETRY") != "GEOMETRY":
        return (f"a {str(node.props['attribute_type']).lower().replace('_', ' ')} attribute lives on the object or "
                "scene, and MaterialX's geompropvalue reads geometry only")
    if idname == "ShaderNodeAttribute" and not node.props.get("attribute_name"):
        return "the attribute has no name"
    if idname == "ShaderNodeNormalMap" and node.props.get("uv_map"):
        return (f"a tangent space from the named UV map '{node.props['uv_map']}': MaterialX's tangent takes a UV "
                "set index, which the export can't tell from the name")
    if idname == "ShaderNodeVectorDisplacement" and node.props.get("space", "TANGENT") != "TANGENT":
        return "MaterialX's vector displacement is in tangent space; object and world space have no form"
    return None


def _used(node: GNode) -> list[str]:
    return [o.identifier for o in node.outputs if o.from_kind]


def _view(g: Graph) -> Feed:
    return g.add("ND_viewdirection_vector3", space=val("world"))


_TEXCOORD = {"UV": ("ND_texcoord_vector3", {}), "Object": ("ND_position_vector3", {"space": val("object")}),
             "Normal": ("ND_normal_vector3", {"space": val("object")})}
_FRONT = "front faces exact; Blender flips the normal on back faces, which MaterialX can't tell"


def texcoord(node: GNode) -> Expansion | None:
    g = Graph(node)
    outputs: dict[str, Feed] = {}
    if node.props.get("object") or node.props.get("from_instancer"):
        g.warnings.append("Texture Coordinate: the coordinates of another object or the instancer are written as "
                          "this object's (MaterialX can't name an object)")
    for ident in _used(node):
        spec = _TEXCOORD.get(ident)
        if spec is not None:
            outputs[ident] = g.add(spec[0], **spec[1])
        elif ident == "Reflection":
            view, normal = _view(g), g.add("ND_normal_vector3", space=val("world"))
            twice = g.add("ND_multiply_float", in1=g.add("ND_dotproduct_vector3", in1=normal, in2=view), in2=val(2.0))
            outputs[ident] = g.add("ND_subtract_vector3", in1=view, in2=g.add("ND_multiply_vector3FA", in1=normal,
                                                                                in2=twice))
            g.warnings.append(f"Texture Coordinate Reflection: {_FRONT}")
        elif ident in ("Camera", "Window") and node.props.get(CAMERA_ROWS if ident == "Camera" else WINDOW_ROWS):
            outputs[ident] = _through_camera(g, ident, node.props)
    return g.expansion(outputs) if outputs else None


def _through_camera(g: Graph, ident: str, props: dict) -> Feed:
    """Camera or Window from world position and the camera's rows (exp/camera_coords.py): each channel
    dot(row, P) + d; Window's x and y divided by its w, its z 0."""
    position = g.add("ND_position_vector3", space=val("world"))
    rows = props[CAMERA_ROWS if ident == "Camera" else WINDOW_ROWS]
    channels = [g.add("ND_add_float", in1=g.add("ND_dotproduct_vector3", in1=position, in2=val(tuple(rows[i:i + 3]))),
                      in2=val(rows[i + 3])) for i in range(0, 12, 4)]
    if ident == "Window":
        x, y, w = channels
        channels = [g.add("ND_divide_float", in1=x, in2=w), g.add("ND_divide_float", in1=y, in2=w), val(0.0)]
    return g.add("ND_combine3_vector3", in1=channels[0], in2=channels[1], in3=channels[2])


def uv_map(node: GNode) -> Expansion | None:
    name = node.props.get("uv_map") or ""
    warnings = (["UV Map: the instancer's UV map is written as this object's"]
                if node.props.get("from_instancer") else [])
    if not name:
        return _one("ND_texcoord_vector3", {}, {"UV": "out"}, warnings)
    return _one("ND_geompropvalue_vector3", {"geomprop": val(name)}, {"UV": "out"},
                [*warnings, f"UV map '{name}' exported as the geometric property of that name"])


def _geomprop(g: Graph, node: GNode, name: str, what: str) -> dict[str, Feed]:
    """The used outputs of an attribute read: Color, Vector, Fac of their own types, Alpha a color4's 4th."""
    outputs: dict[str, Feed] = {}
    for ident in _used(node):
        mtype = {"Color": "color3", "Vector": "vector3", "Fac": "float", "Alpha": "color4"}.get(ident)
        if mtype is None:
            continue
        if name:
            read = g.add(f"ND_geompropvalue_{mtype}", geomprop=val(name))
        else:
            read = g.add(f"ND_geomcolor_{mtype}" if mtype != "vector3" else "ND_geomcolor_color3")
            if mtype == "vector3":
                read = g.add("ND_convert_color3_vector3", **{"in": read})
        outputs[ident] = g.add("ND_extract_color4", **{"in": read, "index": val(3)}) if mtype == "color4" else read
    if name and outputs:
        g.warnings.append(f"{what} '{name}' exported as the geometric property of that name, read as each output's "
                          "type (Blender converts between the attribute's own type and the output's)")
    return outputs


def vertex_color(node: GNode) -> Expansion | None:
    name = node.props.get("layer_name")
    g = Graph(node)
    if name is None:
        g.warnings.append("Color Attribute: layer name not gathered; the active one assumed")
    outputs = _geomprop(g, node, name or "", "colour attribute")
    return g.expansion(outputs or {"Color": g.add("ND_geomcolor_color3")})


def attribute(node: GNode) -> Expansion | None:
    name = node.props.get("attribute_name") or ""
    if node.props.get("attribute_type", "GEOMETRY") != "GEOMETRY" or not name:
        return None  # lost_reason says why
    g = Graph(node)
    outputs = _geomprop(g, node, str(name), "attribute")
    return g.expansion(outputs) if outputs else None


def geometry(node: GNode) -> Expansion | None:
    g = Graph(node)
    outputs: dict[str, Feed] = {}
    for ident in _used(node):
        if ident in ("Position", "Normal", "True Normal"):
            kind = "position" if ident == "Position" else "normal"
            outputs[ident] = g.add(f"ND_{kind}_vector3", space=val("world"))
            if ident == "True Normal":
                g.warnings.append("Geometry True Normal: written as the shading normal (equal on flat-shaded faces "
                                  "without a normal map)")
        elif ident == "Incoming":
            outputs[ident] = g.add("ND_multiply_vector3FA", in1=_view(g), in2=val(-1.0))
    return g.expansion(outputs) if outputs else None


def object_info(node: GNode) -> Expansion | None:
    if "Location" not in _used(node):
        return None
    return _one("ND_transformpoint_vector3", {"in": val((0.0, 0.0, 0.0)), "fromspace": val("object"),
                                              "tospace": val("world")}, {"Location": "out"})


_FLIP = {"BLENDER_OBJECT": "OBJECT", "BLENDER_WORLD": "WORLD"}


def normal_map(node: GNode) -> Expansion | None:
    space = str(node.props.get("space", "TANGENT"))
    if space not in ("TANGENT", "OBJECT", "WORLD", *_FLIP) or (space == "TANGENT" and node.props.get("uv_map")):
        return None
    g = Graph(node)
    g.warnings.append(f"Normal Map: {_FRONT}")
    strength = g.input("Strength", 1.0)
    s = val(max(float(strength.value), 0.0)) if strength.kind == "value" else g.add("ND_max_float", in1=strength,
                                                                                     in2=val(0.0))
    if space == "TANGENT":
        mapped = g.add("ND_normalmap_float", **{"in": sock("Color")})
    else:
        mapped = _object_or_world(g, space)
    if strength.kind == "value" and float(strength.value) == 1.0:
        return g.expansion({"Normal": mapped})
    if space == "TANGENT":
        g.warnings.append(f"Normal Map: tangent space at Strength other than 1 within {TANGENT_STRENGTH_BOUND:g} "
                          "(measured through the round trip)")
    # Cycles: normalize(N + (Nm - N) * max(strength, 0)), N the shading normal
    shading = g.add("ND_normal_vector3", space=val("world"))
    bent = g.add("ND_add_vector3", in1=shading, in2=g.add("ND_multiply_vector3FA", in1=g.add(
        "ND_subtract_vector3", in1=mapped, in2=shading), in2=s))
    return g.expansion({"Normal": g.add("ND_normalize_vector3", **{"in": bent})})


def _object_or_world(g: Graph, space: str) -> Feed:
    """Cycles' object/world-space normal: 2c - 1 (y and z flipped in Blender's own convention), the object's
    normal transform for object space, normalised."""
    n = g.add("ND_subtract_vector3FA", in1=g.add("ND_multiply_vector3FA", in1=g.add(
            "ND_convert_color3_vector3", **{"in": sock("Color")}), in2=val(2.0)), in2=val(1.0))
    if space in _FLIP:  # Blender's own convention: y and z flipped
        n = g.add("ND_multiply_vector3", in1=n, in2=val((1.0, -1.0, -1.0)))
    if _FLIP.get(space, space) == "OBJECT":
        n = g.add("ND_transformnormal_vector3", **{"in": n, "fromspace": val("object"), "tospace": val("world")})
    return g.add("ND_normalize_vector3", **{"in": n})


def vector_displacement(node: GNode) -> Expansion | None:
    if node.props.get("space", "TANGENT") != "TANGENT":
        return None
    parts, vector = [], sock("Vector")
    if linked(node, "Midlevel") or float(value_of(node, "Midlevel", 0.0)) != 0.0:
        parts.append(Part("offset", "ND_subtract_vector3FA", {"in1": sock("Vector"), "in2": sock("Midlevel")}))
        vector = part("offset")
    parts.append(Part("", "ND_displacement_vector3", {"displacement": vector, "scale": sock("Scale")}))
    return Expansion(parts, {"Displacement": ("", "out")})


SPECIAL = {
    "ShaderNodeTexCoord": texcoord, "ShaderNodeUVMap": uv_map, "ShaderNodeVertexColor": vertex_color,
    "ShaderNodeAttribute": attribute, "ShaderNodeNewGeometry": geometry, "ShaderNodeObjectInfo": object_info,
    "ShaderNodeNormalMap": normal_map, "ShaderNodeVectorDisplacement": vector_displacement,
}
