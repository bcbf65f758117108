"""Special reverse mappings: native Blender nodes as standard-library MaterialX nodes, where the table's one-node
recipes can't be read backwards (a Blender node that is several MaterialX nodes, or one with other sockets).

A native node becomes an Expansion: Parts (one MaterialX node each, named by its stdlib nodedef, never a made-up
one) fed by the Blender node's sockets (their values or links), by other parts, or by fixed values, and the
Blender outputs they stand for. The export passes (exp/passes.py, for export and publish alike) write every
part as a node of its own (exp/natives.expand_natives); ``reverse_node`` gives a one-part expansion as one
record. Exact where the docstring of each mapping doesn't say otherwise (up to float rounding); what can't be
exact returns None (reported as unsupported) or carries a warning saying where it differs:

- Mix (float, vector uniform/non-uniform, colour MIX/ADD/SUBTRACT/MULTIPLY/DIFFERENCE/SCREEN/OVERLAY/DARKEN/
  LIGHTEN/DIVIDE) -> mix / plus / minus / difference / screen / overlay, or mix(op(A, B), A) for the
  per-channel blends (Cycles: interp(A, op(A, B), t)); the factor clamp is a clamp node (or a clamped value),
  Clamp Result a clamp after. DIVIDE differs where B is 0 (Blender keeps A). The other blends: reverse_color.py.
- Map Range linear -> remap (clamp off) or range with doclamp (clamp on; exact while To Min <= To Max),
  smoothstep -> remap(smoothstep(in)) (exact while From Min < From Max). Stepped/smootherstep: reverse_color.py.
- Clamp -> clamp (Range mode orders the bounds: min/max nodes when they are linked).
- Separate/Combine Color RGB -> separate3/combine3 color3; HSV through rgbtohsv/hsvtorgb (MaterialX wraps the
  hue and greys s < 1e-4, Blender doesn't; the same for hue in [0, 1) and positive colours). HSL: reverse_color.py.
- RGB / Value -> constant (the value lives on the output socket). Invert -> invert (factor 1) or
  mix(invert(c), c, fac) (Cycles: interp(c, 1 - c, fac), unclamped). Gamma -> power (Blender leaves
  non-positive channels unchanged: the same for non-negative colours). RGB to BW -> extract(luminance(c)) with
  Blender 5.0's luma coefficients (measured: the Linear Rec.709 config's). Bright/Contrast, Hue/Saturation/Value,
  Color Ramp and the curves: reverse_color.py; Noise, Wave, Magic, Checker, Gradient, Fresnel, Layer Weight:
  reverse_textures.py (those modules build on this one, so reverse.py joins their SPECIAL tables to this one's
  and reverse_index.py their PROPS_READ; the Mix, Map Range and Separate/Combine mappings here import them when
  they need them).
- The shader nodes (BSDFs, Emission, Add and Mix Shader): reverse_shaders.py, which types each closure by what
  reads it; an Add Shader that would add surface shaders stays lost (NO_EQUIVALENT).
- Texture Coordinate, UV Map, Color Attribute, Attribute, Geometry, Object Info, Normal Map and Vector
  Displacement: reverse_nodes2.py (reverse_textures.py joins its SPECIAL and PROPS_READ to its own).
  Vector Transform (object/world) -> transformpoint/vector/normal.
  In reverse.py: Vector Rotate (axis, X/Y/Z) -> rotate3d around Center (Euler: unsupported); Mapping ->
  multiply / rotate3d / add (POINT, VECTOR), subtract / rotate3d / divide (TEXTURE), divide / rotate3d /
  normalize (NORMAL), Euler X then Y then Z as Blender applies them; exact (place2d is 2D: it drops z, and
  its rotation pivots and orders differ, so it is not used). A linked Rotation: unsupported.
- Bump -> bump (scale = 16 x Distance, the importer's mapping read back;
  approximate as that is). Displacement (object space) -> displacement of (Height - Midlevel).
- Image Texture -> image: file (absolute here; exp/natives.finish_filenames makes it relative and factors
  ``fileprefix``), colour space, address mode from extension, filtertype from interpolation (table/images.py);
  color3, or vector3 for Non-Color data feeding vectors; Alpha -> extract(image color4, 3). Box projection: not
  exported.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ...mtlx_core.values import Value
from ..exp.records import GNode, SocketValue
from .colorspaces import MATERIALX_TO_BLENDER, NON_COLOR
from .images import address_mode, filtertype

# Blender 5.0's colour -> float weights (RGB to BW, and colour links into float sockets), measured in Cycles
# with the default OCIO config: the Linear Rec.709 luma of that config, not MaterialX's ACEScg default.
BLENDER_LUMA = (0.2126391, 0.7151691, 0.0721928)
# Blender colour space -> MaterialX colour space: the first (canonical) MaterialX name of each.
BLENDER_TO_MATERIALX: dict[str, str] = {}
for _mx, _bl in MATERIALX_TO_BLENDER.items():
    if _bl != NON_COLOR:
        BLENDER_TO_MATERIALX.setdefault(_bl, _mx)
# RNA properties the mappings here and in reverse.py read (node.props), beyond those the table's recipes set:
# gather records the union of both (reverse.selecting_props), so no third list names them.
PROPS_READ = frozenset({
    "operation", "use_clamp", "vector_type", "rotation_type", "invert", "distribution",  # reverse.py
    "data_type", "factor_mode", "clamp_factor", "blend_type", "clamp_result", "interpolation_type", "clamp",
    "clamp_type", "mode", "uv_map", "layer_name", "convert_from", "convert_to", "space",
    "extension", "interpolation", "projection",  # Image Texture: no recipe sets them (the image hook does)
})


@dataclass(frozen=True)
class Feed:
    """What feeds one MaterialX input: a Blender input socket of the node ("socket", its identifier), another
    part ("part", its key and output), or a fixed value ("value", with extra attributes such as colorspace)."""

    kind: str
    ref: str = ""
    output: str = "out"
    value: Value | None = None
    attrs: tuple[tuple[str, str], ...] = ()


def sock(identifier: str) -> Feed:
    return Feed("socket", identifier)


def part(key: str, output: str = "out", fallback: Value | None = None) -> Feed:
    """Another part's output; ``fallback`` is the value ``reverse_node`` writes instead when it can only
    write one node (see reverse.py)."""
    return Feed("part", key, output, fallback)


def val(value: Value, **attrs: str) -> Feed:
    return Feed("value", value=value, attrs=tuple(attrs.items()))


@dataclass
class Part:
    key: str  # "" for the part named like the Blender node
    nodedef: str
    inputs: dict[str, Feed] = field(default_factory=dict)


@dataclass
class Expansion:
    parts: list[Part]
    outputs: dict[str, tuple[str, str]]  # Blender output identifier -> (part key, MaterialX output)
    warnings: list[str] = field(default_factory=list)


def value_of(node: GNode, ident: str, default: SocketValue = None) -> SocketValue:
    s = node.input(ident)
    return s.value if s is not None and s.value is not None else default


def linked(node: GNode, ident: str) -> bool:
    s = node.input(ident)
    return bool(s is not None and s.links)


def _one(nodedef: str, inputs: dict[str, Feed], outputs: dict[str, str], warnings: list[str] | None = None
         ) -> Expansion:
    return Expansion([Part("", nodedef, inputs)], {b: ("", m) for b, m in outputs.items()}, warnings or [])


def _unit(node: GNode, ident: str, mtype: str, key: str, parts: list[Part]) -> Feed:
    """The socket clamped to [0, 1]: a clamp node when it is linked, else the clamped value."""
    if linked(node, ident):
        parts.append(Part(key, "ND_clamp_float" if mtype == "float" else "ND_clamp_vector3FA", {"in": sock(ident)}))
        return part(key)
    value = value_of(node, ident, 0.0)
    if isinstance(value, tuple):
        return val(tuple(min(max(float(c), 0.0), 1.0) for c in value[:3]))
    return val(min(max(float(value), 0.0), 1.0))


def _ordered(node: GNode, low: str, high: str, what: str, warnings: list[str]) -> None:
    lo, hi = value_of(node, low), value_of(node, high)
    if linked(node, low) or linked(node, high):
        warnings.append(f"{what}: exact while {low} <= {high} (they are linked)")
    elif lo is not None and hi is not None and any(a > b for a, b in zip(triple(lo), triple(hi), strict=True)):
        warnings.append(f"{what}: {low} > {high}, which MaterialX handles differently")


def triple(v: SocketValue) -> tuple:
    return tuple(v[:3]) if isinstance(v, tuple) else (v,)


# -- colour and value nodes -----------------------------------------------------------------------------------
_BLENDS = {"MIX": "mix", "ADD": "plus", "SUBTRACT": "minus", "DIFFERENCE": "difference", "SCREEN": "screen",
           "OVERLAY": "overlay"}
_PER_CHANNEL = {"MULTIPLY": "multiply", "DARKEN": "min", "LIGHTEN": "max", "DIVIDE": "divide"}


def _mix(node: GNode) -> Expansion | None:
    data_type = node.props.get("data_type", "FLOAT")
    kind = {"FLOAT": ("Float", "float"), "VECTOR": ("Vector", "vector3"), "RGBA": ("Color", "color3")}.get(data_type)
    if kind is None:
        return None
    suffix, mtype = kind
    mode = node.props.get("factor_mode")
    if mode is None:  # not gathered: the enabled factor socket says it
        vector_factor = node.input("Factor_Vector")
        mode = "NON_UNIFORM" if vector_factor is not None and vector_factor.enabled else "UNIFORM"
    per_channel = data_type == "VECTOR" and mode == "NON_UNIFORM"
    fac_ident = "Factor_Vector" if per_channel else "Factor_Float"
    parts: list[Part] = []
    warnings: list[str] = []
    fac = (_unit(node, fac_ident, "vector3" if per_channel else "float", "factor", parts)
           if node.props.get("clamp_factor", True) else sock(fac_ident))
    a, b = sock(f"A_{suffix}"), sock(f"B_{suffix}")
    blend = node.props.get("blend_type", "MIX") if data_type == "RGBA" else "MIX"
    clamp_result = data_type == "RGBA" and bool(node.props.get("clamp_result", False))
    main = "blend" if clamp_result else ""
    if blend == "MIX":
        variant = f"{mtype}_{mtype}" if per_channel else mtype
        parts.append(Part(main, f"ND_mix_{variant}", {"fg": b, "bg": a, "mix": fac}))
    elif blend in _BLENDS:
        parts.append(Part(main, f"ND_{_BLENDS[blend]}_color3", {"fg": b, "bg": a, "mix": fac}))
    elif blend in _PER_CHANNEL:
        if blend == "DIVIDE" and (linked(node, "B_Color") or 0.0 in triple(value_of(node, "B_Color", (1.0,)))):
            warnings.append("Mix Divide: where B is 0 Blender keeps A; MaterialX divides by 0")
        parts.append(Part("op", f"ND_{_PER_CHANNEL[blend]}_color3", {"in1": a, "in2": b}))
        parts.append(Part(main, "ND_mix_color3", {"fg": part("op"), "bg": a, "mix": fac}))
    else:
        from .reverse_color import mix_blend

        return mix_blend(node)
    if clamp_result:
        parts.append(Part("", "ND_clamp_color3FA", {"in": part("blend")}))
    return Expansion(parts, {f"Result_{suffix}": ("", "out")}, warnings)


def _map_range(node: GNode) -> Expansion | None:
    vector = node.props.get("data_type") == "FLOAT_VECTOR"
    names = (("Vector", "From_Min_FLOAT3", "From_Max_FLOAT3", "To_Min_FLOAT3", "To_Max_FLOAT3") if vector
             else ("Value", "From Min", "From Max", "To Min", "To Max"))
    mtype, out = ("vector3", "Vector") if vector else ("float", "Result")
    feeds = {k: sock(s) for k, s in zip(("in", "inlow", "inhigh", "outlow", "outhigh"), names, strict=True)}
    warnings: list[str] = []
    interpolation = node.props.get("interpolation_type", "LINEAR")
    if interpolation == "SMOOTHSTEP":
        _ordered(node, names[1], names[2], "Map Range smoothstep", warnings)
        step = Part("step", f"ND_smoothstep_{mtype}",
                    {"in": feeds["in"], "low": feeds["inlow"], "high": feeds["inhigh"]})
        main = Part("", f"ND_remap_{mtype}",
                    {"in": part("step"), "outlow": feeds["outlow"], "outhigh": feeds["outhigh"]})
        return Expansion([step, main], {out: ("", "out")}, warnings)
    if interpolation != "LINEAR":
        from .reverse_color import map_range_more

        return map_range_more(node)
    clamp = node.props.get("clamp")
    if clamp is None:
        warnings.append("Map Range: clamp was not gathered; Blender's default (clamped) assumed")
        clamp = True
    if not clamp:
        return _one(f"ND_remap_{mtype}", feeds, {out: "out"}, warnings)
    _ordered(node, names[3], names[4], "Map Range clamp", warnings)
    return _one(f"ND_range_{mtype}", {**feeds, "doclamp": val(True)}, {out: "out"}, warnings)


def _clamp(node: GNode) -> Expansion | None:
    feeds = {"in": sock("Value"), "low": sock("Min"), "high": sock("Max")}
    if node.props.get("clamp_type", "MINMAX") != "RANGE":
        warnings = [] if "clamp_type" in node.props else ["Clamp: type not gathered; Min Max assumed"]
        return _one("ND_clamp_float", feeds, {"Result": "out"}, warnings)
    if not linked(node, "Min") and not linked(node, "Max"):  # Range orders the bounds
        lo, hi = sorted((float(value_of(node, "Min", 0.0)), float(value_of(node, "Max", 1.0))))
        return _one("ND_clamp_float", {"in": feeds["in"], "low": val(lo), "high": val(hi)}, {"Result": "out"})
    bounds = {"in1": sock("Min"), "in2": sock("Max")}
    return Expansion([Part("lo", "ND_min_float", dict(bounds)), Part("hi", "ND_max_float", dict(bounds)),
                      Part("", "ND_clamp_float", {"in": feeds["in"], "low": part("lo"), "high": part("hi")})],
                     {"Result": ("", "out")})


def _separate_color(node: GNode) -> Expansion | None:
    outputs = {"Red": ("", "outr"), "Green": ("", "outg"), "Blue": ("", "outb")}
    mode = node.props.get("mode", "RGB")
    if mode == "RGB":
        return Expansion([Part("", "ND_separate3_color3", {"in": sock("Color")})], outputs)
    if mode == "HSV":
        return Expansion([Part("hsv", "ND_rgbtohsv_color3", {"in": sock("Color")}),
                          Part("", "ND_separate3_color3", {"in": part("hsv")})], outputs,
                         ["Separate HSV: MaterialX zeroes hue and saturation where the colour has no positive channel"])
    if mode == "HSL":
        from .reverse_color import separate_hsl

        return separate_hsl(node)
    return None


def _combine_color(node: GNode) -> Expansion | None:
    mode = node.props.get("mode", "RGB")
    channels = {"in1": sock("Red"), "in2": sock("Green"), "in3": sock("Blue")}
    if mode == "RGB":
        return _one("ND_combine3_color3", channels, {"Color": "out"})
    if mode == "HSV":
        return Expansion([Part("hsv", "ND_combine3_color3", channels),
                          Part("", "ND_hsvtorgb_color3", {"in": part("hsv")})], {"Color": ("", "out")},
                         ["Combine HSV: MaterialX wraps the hue into [0, 1) and greys saturations below 1e-4"])
    if mode == "HSL":
        from .reverse_color import combine_hsl

        return combine_hsl(node)
    return None


def _constant(node: GNode) -> Expansion | None:
    sock_out = node.outputs[0] if node.outputs else None
    if sock_out is None or sock_out.value is None:
        return None  # gather didn't record the output's value: nothing to write
    if node.bl_idname == "ShaderNodeRGB":
        return _one("ND_constant_color3", {"value": val(tuple(sock_out.value[:3]))}, {"Color": "out"})
    return _one("ND_constant_float", {"value": val(float(sock_out.value))}, {"Value": "out"})


def _invert(node: GNode) -> Expansion | None:
    if not linked(node, "Fac") and float(value_of(node, "Fac", 1.0)) == 1.0:
        return _one("ND_invert_color3", {"in": sock("Color")}, {"Color": "out"})
    return Expansion([Part("inv", "ND_invert_color3", {"in": sock("Color")}),
                      Part("", "ND_mix_color3", {"fg": part("inv"), "bg": sock("Color"), "mix": sock("Fac")})],
                     {"Color": ("", "out")})


def _gamma(node: GNode) -> Expansion | None:
    return _one("ND_power_color3FA", {"in1": sock("Color"), "in2": sock("Gamma")}, {"Color": "out"})


def _rgb_to_bw(node: GNode) -> Expansion | None:
    return Expansion([Part("luma", "ND_luminance_color3", {"in": sock("Color"), "lumacoeffs": val(BLENDER_LUMA)}),
                      Part("", "ND_extract_color3", {"in": part("luma")})], {"Val": ("", "out")})


# -- geometry and textures (the input nodes and normals: reverse_nodes2.py) -------------------------------
_SPACES = {"WORLD": "world", "OBJECT": "object"}


def _vector_transform(node: GNode) -> Expansion | None:
    kind = node.props.get("vector_type", "VECTOR").lower()
    spaces = [_SPACES.get(node.props.get(k, "WORLD")) for k in ("convert_from", "convert_to")]
    if None in spaces or kind not in ("point", "vector", "normal"):
        return None  # camera space has no MaterialX name
    return _one(f"ND_transform{kind}_vector3", {"in": sock("Vector"), "fromspace": val(spaces[0]),
                                                "tospace": val(spaces[1])}, {"Vector": "out"})


def _bump(node: GNode) -> Expansion | None:
    """The inverse of the importer's bump mapping (families/geometry.py: Distance = scale / 16, Strength 1):
    approximate like it, Blender differentiating the height in object space and MaterialX in texture space."""
    warnings = ["Bump: Blender's slopes are in object space, MaterialX's in texture space (equal where one UV "
                "unit spans one Blender unit)"]
    if linked(node, "Strength") or value_of(node, "Strength", 1.0) != 1.0 or node.props.get("invert"):
        warnings.append("Bump: Strength other than 1 and Invert have no MaterialX input; exported as 1, not inverted")
    inputs = {"height": sock("Height"), "normal": sock("Normal")}
    parts = []
    if linked(node, "Distance"):
        parts.append(Part("scale", "ND_multiply_float", {"in1": sock("Distance"), "in2": val(16.0)}))
        inputs["scale"] = part("scale", fallback=16.0 * float(value_of(node, "Distance", 0.001)))
    else:
        inputs["scale"] = val(16.0 * float(value_of(node, "Distance", 0.001)))
    return Expansion([*parts, Part("", "ND_bump_vector3", inputs)], {"Normal": ("", "out")}, warnings)


def _displacement(node: GNode) -> Expansion | None:
    """Blender displaces by (Height - Midlevel) * Scale along the normal; MaterialX's displacement has no
    midlevel: a subtract before it. Object space only (the importer's), with the surface normal."""
    if node.props.get("space", "OBJECT") != "OBJECT" or linked(node, "Normal"):
        return None
    parts, height = [], sock("Height")
    if linked(node, "Midlevel") or value_of(node, "Midlevel", 0.5) != 0.0:
        parts.append(Part("height", "ND_subtract_float", {"in1": sock("Height"), "in2": sock("Midlevel")}))
        height = part("height")
    parts.append(Part("", "ND_displacement_float", {"displacement": height, "scale": sock("Scale")}))
    return Expansion(parts, {"Displacement": ("", "out")})


def _image(node: GNode) -> Expansion | None:
    info = node.image
    if info is None or info.get("source") not in ("FILE", "TILED") or not info.get("filepath"):
        return None  # no file: generated, packed-only, movie or sequence images have no MaterialX equivalent
    warnings: list[str] = []
    path = info.get("abspath") or info["filepath"]
    if path.startswith("//"):
        warnings.append(f"image path '{path}' is relative to the .blend file; written without the '//'")
        path = path[2:]
    path = path.replace("\\", "/")
    colorspace = info.get("colorspace") or ""
    raw = colorspace == NON_COLOR
    color = node.output("Color")
    mtype = "vector3" if raw and color is not None and color.from_kind == "VECTOR" else "color3"
    attrs: dict[str, str] = {}
    if not raw:
        mx_space = BLENDER_TO_MATERIALX.get(colorspace)
        if mx_space is None:
            warnings.append(f"colour space '{colorspace}' has no MaterialX name; the file is read as is")
        else:
            attrs["colorspace"] = mx_space
    inputs: dict[str, Feed] = {"file": val(path, **attrs)}
    if linked(node, "Vector"):
        inputs["texcoord"] = sock("Vector")
    extension = address_mode(str(node.props.get("extension", "REPEAT")))
    inputs.update({"uaddressmode": val(extension), "vaddressmode": val(extension),
                   "filtertype": val(filtertype(str(node.props.get("interpolation", "Linear"))))})
    if node.props.get("projection", "FLAT") != "FLAT":
        warnings.append(f"image projection {node.props['projection']} is not exported (MaterialX images are flat)")
    alpha = node.output("Alpha")
    if alpha is None or not alpha.from_kind:
        return _one(f"ND_image_{mtype}", inputs, {"Color": "out"}, warnings)
    # Alpha: the 4th channel of a color4 read of the same file (colour spaces leave alpha alone).
    parts, outputs = [], {}
    if color is not None and color.from_kind:
        parts.append(Part("", f"ND_image_{mtype}", inputs))
        outputs["Color"] = ("", "out")
    key = "alpha" if parts else ""
    parts += [Part("rgba", "ND_image_color4", dict(inputs)), Part(key, "ND_extract_color4", {"in": part("rgba"),
                                                                                           "index": val(3)})]
    outputs["Alpha"] = (key, "out")
    return Expansion(parts, outputs, warnings)


SPECIAL: dict[str, Callable[[GNode], Expansion | None]] = {
    "ShaderNodeMix": _mix, "ShaderNodeMapRange": _map_range, "ShaderNodeClamp": _clamp,
    "ShaderNodeSeparateColor": _separate_color, "ShaderNodeCombineColor": _combine_color,
    "ShaderNodeRGB": _constant, "ShaderNodeValue": _constant, "ShaderNodeInvert": _invert,
    "ShaderNodeGamma": _gamma, "ShaderNodeRGBToBW": _rgb_to_bw,
    "ShaderNodeTexImage": _image,
    "ShaderNodeBump": _bump, "ShaderNodeDisplacement": _displacement, "ShaderNodeVectorTransform": _vector_transform,
}
# Native nodes known to have no MaterialX equivalent, and why (the report names them).
NO_EQUIVALENT = {
    "ShaderNodeAddShader": "MaterialX has no add for surface shaders (only for BSDFs and EDFs)",
}

