"""Colour and channel nodes: adjustment, channel, procedural, application and colour-transform categories.

Only exact mappings are written here. Categories whose MaterialX implementation is a nodegraph (range,
contrast, hsvadjust, saturate, colorcorrect, the vector/colour smoothstep variants, most converts, randomfloat,
the transfer-curve colour transforms) register an Entry that declines (returns None): the importer then
expands that graph through this table, which is exact as long as its member nodes are. Code-only nodes
(genglsl/genosl source, no graph) need a recipe here or they become placeholders. The colour transforms built
on a constant matrix33 are mapped, because Blender has no matrix sockets to expand them with. frame and time
are Value nodes driven by the scene (drivers), so they stay live.

color4/vector4 variants carry their 4th channel on a companion socket (types.py): channel4.py maps them first
(combine4, separate4, extract, luminance, hsvtorgb, rgbtohsv, remap, smoothstep, convert between the 4-channel
types, ...); what it leaves reaches the entries here. A conversion that only drops the 4th channel is exact.

Blender facts these recipes rely on (measured on 5.0.1 and checked by tests/bpy/test_map_color.py):
Combine Color in HSV mode neither wraps the hue nor treats a tiny saturation as grey, Separate Color in HSV
mode divides by a negative max, the float Map Range returns 0 when From Min == From Max, and Math DIVIDE
returns 0 for a zero divisor. Colour sockets clamp a *written* value at 0 (hard minimum; linked values are
not clamped), so single-node recipes take color3 values on vector sockets where Blender offers a choice.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Entry, Recipe, bnode, math, mix, port_types, recipe, register, single, vmath

FAMILY = "color"
VECTORS = frozenset({"color3", "vector2", "vector3"})  # what a Cycles vector/colour link carries exactly
FOUR = frozenset({"color4", "vector4"})
RecipeFn = Callable[[NodeDef], "Recipe | None"]


def decline(nd: NodeDef) -> None:
    """No native mapping: the nodedef's nodegraph implementation is expanded instead (or, for the color4-only
    code nodes, a placeholder keeps the data for export)."""
    return None


def by_output(table: Mapping[str, RecipeFn]) -> RecipeFn:
    """Dispatch on the type of the nodedef's first output; types not in the table decline."""

    def pick(nd: NodeDef) -> Recipe | None:
        outs = port_types(nd)[1]
        fn = table.get(next(iter(outs.values()), ""))
        return fn(nd) if fn is not None else None

    return pick


def fixed(r: Recipe) -> RecipeFn:
    return lambda nd: r


# -- adjustment ---------------------------------------------------------------------------------------------------
_REMAP_FLOAT = single(
    "ShaderNodeMapRange",
    {"in": "Value", "inlow": "From Min", "inhigh": "From Max", "outlow": "To Min", "outhigh": "To Max"},
    {"out": "Result"},
    props={"data_type": "FLOAT", "interpolation_type": "LINEAR", "clamp": False},
)
# Map Range divides before it multiplies, MaterialX the other way round: equal up to float rounding. At
# inhigh == inlow MaterialX divides by zero; Blender returns outlow (vector) or 0 (float) there.
_REMAP_VECTOR = single(
    "ShaderNodeMapRange",
    {"in": "Vector", "inlow": "From_Min_FLOAT3", "inhigh": "From_Max_FLOAT3", "outlow": "To_Min_FLOAT3",
     "outhigh": "To_Max_FLOAT3"},
    {"out": "Vector"},
    props={"data_type": "FLOAT_VECTOR", "interpolation_type": "LINEAR", "clamp": False},
)


def _remap(nd: NodeDef) -> Recipe | None:
    ins, outs = port_types(nd)
    if outs.get("out") == "float":
        return _REMAP_FLOAT
    # The FA variants link float bounds into vector sockets, which Blender broadcasts: MaterialX's meaning.
    if outs.get("out") in VECTORS and ins.get("in") == outs["out"]:
        return _REMAP_VECTOR
    return None


# mx_smoothstep_float tests the edges first: x >= high gives 1, else x <= low gives 0, else the polynomial.
# Map Range SMOOTHSTEP is the same polynomial for low < high; for low >= high it is fed From Min == From Max
# (min(low, high) == high), where it returns 0, and max() with the step (x >= high) restores the edge rule.
_SMOOTHSTEP_FLOAT = recipe(
    nodes=[
        math("lo", "MINIMUM"),
        bnode("mr", "ShaderNodeMapRange", {"To Min": 0.0, "To Max": 1.0}, data_type="FLOAT",
              interpolation_type="SMOOTHSTEP", clamp=False),
        math("lt", "LESS_THAN"),
        math("ge", "SUBTRACT", {"Value": 1.0}),
        math("out", "MAXIMUM"),
    ],
    inputs={"in": ["mr.Value", "lt.Value"], "low": ["lo.Value"], "high": ["lo.Value_001", "mr.From Max",
                                                                      "lt.Value_001"]},
    outputs={"out": "out.Value"},
    links=[("lo.Value", "mr.From Min"), ("lt.Value", "ge.Value_001"), ("mr.Result", "out.Value"),
           ("ge.Value", "out.Value_001")],
)

# dot(in, lumacoeffs) in every channel: a float output linked into colour sockets is broadcast, exactly.
_LUMINANCE = single("ShaderNodeVectorMath", {"in": "Vector", "lumacoeffs": "Vector_001"}, {"out": "Value"},
                    props={"operation": "DOT_PRODUCT"})

# mx_hsvtorgb wraps the hue (h - floor(h)) and treats s < 0.0001 as grey; Combine Color (HSV) does neither,
# so the hue goes through FRACT and the saturation is zeroed below the threshold before the conversion.
_HSVTORGB = recipe(
    nodes=[
        bnode("sep", "ShaderNodeSeparateColor", mode="RGB"),
        math("hue", "FRACT"),
        math("grey", "LESS_THAN", {"Value_001": 0.0001}),
        math("keep", "SUBTRACT", {"Value": 1.0}),
        math("sat", "MULTIPLY"),
        bnode("rgb", "ShaderNodeCombineColor", mode="HSV"),
    ],
    inputs={"in": ["sep.Color"]},
    outputs={"out": "rgb.Color"},
    links=[("sep.Red", "hue.Value"), ("sep.Green", "grey.Value"), ("grey.Value", "keep.Value_001"),
           ("sep.Green", "sat.Value"), ("keep.Value", "sat.Value_001"), ("hue.Value", "rgb.Red"),
           ("sat.Value", "rgb.Green"), ("sep.Blue", "rgb.Blue")],
)

# mx_rgbtohsv: v = max, s = (max - min) / max when max > 0, else s = 0 and h = 0. Separate Color (HSV) computes
# the same hue and saturation for max > 0, but for max < 0 it divides by the negative max: h and s are zeroed
# there (factor max > 0 is exactly 0 or 1). v is the max in both.
_RGBTOHSV = recipe(
    nodes=[
        bnode("hsv", "ShaderNodeSeparateColor", mode="HSV"),
        math("pos", "GREATER_THAN", {"Value_001": 0.0}),
        math("h", "MULTIPLY"),
        math("s", "MULTIPLY"),
        bnode("out", "ShaderNodeCombineColor", mode="RGB"),
    ],
    inputs={"in": ["hsv.Color"]},
    outputs={"out": "out.Color"},
    links=[("hsv.Blue", "pos.Value"), ("hsv.Red", "h.Value"), ("pos.Value", "h.Value_001"), ("hsv.Green", "s.Value"),
           ("pos.Value", "s.Value_001"), ("h.Value", "out.Red"), ("s.Value", "out.Green"), ("hsv.Blue", "out.Blue")],
)


# -- channel ------------------------------------------------------------------------------------------------------
_AXES = {"outr": "X", "outg": "Y", "outb": "Z", "outx": "X", "outy": "Y", "outz": "Z"}


def _separate(nd: NodeDef) -> Recipe | None:
    """Separate XYZ for color3 too: a vector socket keeps a written negative channel (a colour socket clamps
    it at 0), and a colour linked into it converts exactly."""
    ins, outs = port_types(nd)
    if ins.get("in") not in VECTORS:
        return None  # separate4: the 4th channel does not travel on a link
    return single("ShaderNodeSeparateXYZ", {"in": "Vector"}, {name: _AXES[name] for name in outs})


def _combine(nd: NodeDef) -> Recipe | None:
    ins, outs = port_types(nd)
    out = outs.get("out")
    if any(t != "float" for t in ins.values()):
        return None  # combine2 color4CF / vector4VF / vector4VV build 4-channel values
    if out == "color3":
        return single("ShaderNodeCombineColor", {"in1": "Red", "in2": "Green", "in3": "Blue"}, {"out": "Color"},
                      props={"mode": "RGB"})
    if out in ("vector2", "vector3"):  # Combine XYZ keeps z = 0 for a vector2
        return single("ShaderNodeCombineXYZ", {f"in{i + 1}": a for i, a in enumerate("XYZ"[:len(ins)])},
                      {"out": "Vector"})
    return None


def _extract(nd: NodeDef) -> Recipe | None:
    """in[index] as a socket-driven choice, so the index stays editable and linkable: two float Mix nodes
    whose factors are index > 0.5 and index > 1.5 (exactly 0 or 1, so the chosen channel passes unchanged).
    An index outside the channels (undefined in MaterialX) reads the nearest end."""
    src = port_types(nd)[0].get("in")
    if src not in VECTORS:
        return None  # color4/vector4: index 3 would need the 4th channel
    sep = bnode("sep", "ShaderNodeSeparateXYZ")  # a colour linked into a vector socket converts exactly
    if src == "vector2":
        return recipe(
            nodes=[sep, math("g1", "GREATER_THAN", {"Value_001": 0.5}), mix("m", "FLOAT")],
            inputs={"in": ["sep.Vector"], "index": ["g1.Value"]},
            outputs={"out": "m.Result_Float"},
            links=[("sep.X", "m.A_Float"), ("sep.Y", "m.B_Float"), ("g1.Value", "m.Factor_Float")],
        )
    return recipe(
        nodes=[sep, math("g1", "GREATER_THAN", {"Value_001": 0.5}), math("g2", "GREATER_THAN", {"Value_001": 1.5}),
               mix("m12", "FLOAT"), mix("m", "FLOAT")],
        inputs={"in": ["sep.Vector"], "index": ["g1.Value", "g2.Value"]},
        outputs={"out": "m.Result_Float"},
        links=[("sep.Y", "m12.A_Float"), ("sep.Z", "m12.B_Float"), ("g2.Value", "m12.Factor_Float"),
               ("sep.X", "m.A_Float"), ("m12.Result_Float", "m.B_Float"), ("g1.Value", "m.Factor_Float")],
    )


# boolean/integer -> float: the link into a float socket converts exactly; x * 1 passes it through.
_TO_FLOAT = single("ShaderNodeMath", {"in": "Value"}, {"out": "Value"},
                   props={"operation": "MULTIPLY", "use_clamp": False}, defaults={"Value_001": 1.0})


def _convert(nd: NodeDef) -> Recipe | None:
    ins, outs = port_types(nd)
    src, dst = ins.get("in"), outs.get("out")
    if dst == "float" and src in ("boolean", "integer"):
        return _TO_FLOAT
    # Dropping the 4th channel is exact (it never travelled); the graphs would go through separate4, which
    # can't be mapped. x * 1 passes the three channels, x * (1, 1, 0) also gives a vector2 its z = 0.
    if src in FOUR and dst in VECTORS:
        keep = (1.0, 1.0, 0.0) if dst == "vector2" else (1.0, 1.0, 1.0)
        return single("ShaderNodeVectorMath", {"in": "Vector"}, {"out": "Vector"}, props={"operation": "MULTIPLY"},
                      defaults={"Vector_001": keep})
    return None  # every other conversion has an exact nodegraph (combine/separate, surface_unlit, ifequal)


# -- procedural -----------------------------------------------------------------------------------------------
def _constant(nd: NodeDef) -> Recipe | None:
    """The value sits on a Mix node's A input with factor 0 (A passes unchanged): unlike a Value or RGB node
    it is an input socket, so the builder can write it and a link (interfacename) can drive it. A color3 is
    held in the vector variant: a colour socket would clamp a negative channel."""
    out = port_types(nd)[1].get("out")
    kind = {"float": "Float", "integer": "Float", "boolean": "Float", "color3": "Vector", "vector2": "Vector",
            "vector3": "Vector"}.get(out or "")
    if kind is None:
        return None  # color4/vector4 (4th channel), matrices and strings are not sockets
    return single("ShaderNodeMix", {"value": f"A_{kind}"}, {"out": f"Result_{kind}"},
                  props={"data_type": kind.upper(), "clamp_factor": False}, defaults={"Factor_Float": 0.0})


# -- application: live scene frame and time through drivers ------------------------------------------------------
FRAME_HOOK = "scene_frame"  # the hooks themselves (bpy drivers) live in addon/imp/hooks.py
TIME_HOOK = "scene_time"
# Shaders have no frame input in Blender 5.0 (no Scene Time shader node), so a Value node is driven by the
# scene: drivers re-evaluate on every frame change and in renders, and these simple expressions need no
# Python (they work with auto-run scripts disabled). fps is the active scene's, as the host defines time;
# MaterialX's own fps input is documented as unused and stays a recorded property.
_FRAME = single("ShaderNodeValue", {}, {"out": "Value"}, hook=FRAME_HOOK)
_TIME = single("ShaderNodeValue", {}, {"out": "Value"}, hook=TIME_HOOK)


# -- colour transforms ---------------------------------------------------------------------------------------------
# The three linear-primaries transforms are a constant matrix33 in cmlib_ng.mtlx (constant -> transformmatrix),
# which Blender can't hold: no matrix sockets, so their graphs would end in placeholders. The matrix is baked
# into three dot products instead (MaterialX multiplies the row vector: out_j = sum_i in_i * m[i][j]); the
# other transforms expand, adobergb and g22_ap1 through these; srgb_displayp3 inlines the matrix in its graph,
# so it gets the sRGB decode and the matrix as one recipe.
_PRIMARIES = {
    "acescg_to_lin_rec709": (1.705050992658, -0.130256417507, -0.024003356805, -0.621792120657, 1.140804736575,
                             -0.128968976065, -0.083258872001, -0.010548319068, 1.15297233287),
    "lin_adobergb_to_lin_rec709": (1.39835574, -2.50233861e-16, 2.77555756e-17, -0.398355744, 1.0, -0.0429289893,
                                   0.0, 0.0, 1.04292899),
    "lin_displayp3_to_lin_rec709": (1.22493029, -0.04205868, -0.01964128, -0.22492968, 1.04205894, -0.07864794,
                                    0.00000006, -0.00000001, 1.09828925),
}


def _srgb_decode() -> tuple[list[BNode], list[str], list[tuple[str, str]], str]:
    """srgb_texture_to_lin_rec709's graph as vector nodes: c > 0.04045 ? (max(c + 0.055, 0) / 1.055)^2.4 :
    c / 12.92. The per-channel test is floor(sign(c - 0.04045) * 0.5 + 0.5), exactly 1 above and 0 otherwise,
    as the factor of a non-uniform Mix. Returns (nodes, input sockets, links, output)."""
    nodes = [vmath("lin", "DIVIDE", {"Vector_001": (12.92,) * 3}), vmath("bias", "ADD", {"Vector_001": (0.055,) * 3}),
             vmath("pos", "MAXIMUM", {"Vector_001": (0.0,) * 3}), vmath("sc", "DIVIDE", {"Vector_001": (1.055,) * 3}),
             vmath("pw", "POWER", {"Vector_001": (2.4,) * 3}), vmath("d", "SUBTRACT", {"Vector_001": (0.04045,) * 3}),
             vmath("sg", "SIGN"), vmath("k", "MULTIPLY_ADD", {"Vector_001": (0.5,) * 3, "Vector_002": (0.5,) * 3}),
             vmath("above", "FLOOR"),
             mix("sel", "VECTOR", factor_mode="NON_UNIFORM")]
    links = [("bias.Vector", "pos.Vector"), ("pos.Vector", "sc.Vector"), ("sc.Vector", "pw.Vector"),
             ("d.Vector", "sg.Vector"), ("sg.Vector", "k.Vector"), ("k.Vector", "above.Vector"),
             ("lin.Vector", "sel.A_Vector"), ("pw.Vector", "sel.B_Vector"), ("above.Vector", "sel.Factor_Vector")]
    return nodes, ["lin.Vector", "bias.Vector", "d.Vector"], links, "sel.Result_Vector"


def _primaries(category: str, matrix: str, srgb: bool = False) -> RecipeFn:
    m = _PRIMARIES[matrix]
    columns = [tuple(m[i * 3 + j] for i in range(3)) for j in range(3)]
    dots = [f"d{j}.Vector" for j in range(3)]
    nodes, inputs, links = [], dots, []
    if srgb:  # srgb_displayp3: the sRGB decode, then the Display P3 primaries (its graph inlines the matrix)
        nodes, inputs, links, decoded = _srgb_decode()
        links = [*links, *((decoded, d) for d in dots)]
    r = recipe(
        nodes=[*nodes, *(vmath(f"d{j}", "DOT_PRODUCT", {"Vector_001": col}) for j, col in enumerate(columns)),
               bnode("out", "ShaderNodeCombineXYZ")],
        inputs={"in": inputs},
        outputs={"out": "out.Vector"},
        links=[*links, *((f"d{j}.Value", f"out.{axis}") for j, axis in enumerate("XYZ"))],
    )
    return by_output({"color3": fixed(r)})  # color4: the alpha would not travel


# -- registration ---------------------------------------------------------------------------------------------------
COLORTRANSFORMS = ("adobergb_to_lin_rec709", "g18_rec709_to_lin_rec709", "g22_ap1_to_lin_rec709",
                   "g22_rec709_to_lin_rec709", "rec709_display_to_lin_rec709", "srgb_texture_to_lin_rec709")
_GRAPH = "nodegraph implementation expanded (exact through its member nodes)"


def register_family() -> None:
    e = Entry
    register(
        # adjustment
        e("colorcorrect", decline, _GRAPH, FAMILY),
        e("contrast", decline, _GRAPH + "; Bright/Contrast clamps at 0 and scales differently", FAMILY),
        e("hsvadjust", decline, _GRAPH + "; Hue/Saturation/Value clamps saturation and output", FAMILY),
        e("hsvtorgb", by_output({"color3": fixed(_HSVTORGB)}), "Combine Color (HSV) with hue wrap", FAMILY),
        e("luminance", by_output({"color3": fixed(_LUMINANCE)}), "dot(in, lumacoeffs)", FAMILY),
        e("range", decline, _GRAPH + "; Map Range has no gamma", FAMILY),
        e("remap", _remap, "Map Range, linear, unclamped", FAMILY),
        e("rgbtohsv", by_output({"color3": fixed(_RGBTOHSV)}), "Separate Color (HSV), zeroed for max <= 0", FAMILY),
        e("saturate", decline, _GRAPH, FAMILY),
        e("smoothstep", by_output({"float": fixed(_SMOOTHSTEP_FLOAT)}), "Map Range smoothstep + edge rule",
          FAMILY),
        # channel
        e("combine2", _combine, "Combine XYZ", FAMILY),
        e("combine3", _combine, "Combine Color / XYZ", FAMILY),
        e("combine4", decline, "written out in channel4.py (the 4th channel on its companion socket)", FAMILY),
        e("convert", _convert, "graphs, except bool/int -> float and dropping a 4th channel", FAMILY),
        e("extract", _extract, "Separate + index-driven Mix", FAMILY),
        e("separate2", _separate, "Separate XYZ", FAMILY),
        e("separate3", _separate, "Separate Color / XYZ", FAMILY),
        e("separate4", decline, "written out in channel4.py (the 4th channel on its companion socket)", FAMILY),
        # procedural, application
        e("constant", _constant, "Mix factor 0 holding the value on an input socket", FAMILY),
        e("randomfloat", decline, _GRAPH, FAMILY),
        e("frame", fixed(_FRAME), "Value node driven by the scene frame", FAMILY),
        e("time", fixed(_TIME), "Value node driven by frame / scene fps", FAMILY),
        *(e(c, decline, _GRAPH, FAMILY) for c in COLORTRANSFORMS),
        *(e(c, _primaries(c, c), "constant matrix as three dot products", FAMILY) for c in _PRIMARIES),
        e("srgb_displayp3_to_lin_rec709", _primaries("srgb_displayp3_to_lin_rec709", "lin_displayp3_to_lin_rec709",
                                                     srgb=True), "sRGB decode, then the Display P3 matrix", FAMILY),
    )
