"""Blender's colour nodes as graphs of stdlib MaterialX nodes, computing what Cycles computes (the formulas of
its SVM kernel, up to float rounding) unless a note says otherwise:

- Mix colour, the blends reverse_nodes.py leaves out: EXCLUSION (max(mix(A, A + B - 2AB, t), 0)), SOFT_LIGHT,
  LINEAR_LIGHT (A + t(2B - 1)), DODGE and BURN (per channel, with Cycles' branches as ifgreater/ifequal), and
  HUE, SATURATION, VALUE, COLOR through rgbtohsv/hsvtorgb (MaterialX's HSV conversion wraps the hue and greys
  saturations below 1e-4 where Blender's doesn't: equal for non-negative colours, within 1e-4).
- Bright/Contrast: max((1 + contrast) c + brightness - contrast / 2, 0).
- Hue/Saturation/Value: HSV of the colour, hue + Hue + 0.5 wrapped, saturation * Saturation clamped to [0, 1],
  value * Value, back to RGB, mixed with the colour by Fac, negatives clamped to 0 (the HSV note above).
- Separate / Combine Color in HSL mode: Cycles' rgb_to_hsl / hsl_to_rgb, branch for branch. Exact.
- Map Range stepped (floor(f (steps + 1)) / steps) and smootherstep (x^3 (6x^2 - 15x + 10) of the clamped f),
  float and vector, with the linear mode's clamp; a zero From range gives f = 0 in Blender (safe division), a
  division by zero here (warned when From Min = From Max).
- Color Ramp, RGB / Float / Vector Curves: Cycles doesn't evaluate these nodes, it bakes them into tables of
  reverse_graph.TABLE_SIZE samples and looks the tables up; the same lookup here is a chain of mix nodes
  (ifgreatereq for a constant ramp) over the table's knots, exact to the table. A smooth ramp (Ease, Cardinal,
  B-spline: one cubic between each pair of stops) is instead its polynomial pieces evaluated at the two table
  entries around the position and mixed, as Cycles interpolates: within reverse_graph.PIECE_BOUND (2e-6) of
  every entry, with a few dozen nodes where the chain takes three per entry; the cheaper form is written.
  The table comes from gather (``GNode.lut``, see LUT_FIELD); without it these nodes stay unsupported.
"""

from __future__ import annotations

from ..exp.records import GNode
from .reverse_graph import Graph, grid_lookup, knots, pieces_cost, piecewise_linear, polynomial_pieces, stepwise
from .reverse_nodes import Expansion, Feed, _unit, linked, sock, val, value_of

# The optional record field the table mappings read: ``getattr(node, LUT_FIELD)``, a dict (see ``_lut``).
LUT_FIELD = "lut"
PROPS_READ = frozenset({"use_clamp"})  # Bright/Contrast and HSV have none; the Mix and Map Range props are known


def _channels(g: Graph, color: Feed) -> list[Feed]:
    sep = g.add("ND_separate3_color3", **{"in": color})
    return [Feed("part", sep.ref, o) for o in ("outr", "outg", "outb")]


def _hsv(g: Graph, color: Feed) -> list[Feed]:
    hsv = g.add("ND_rgbtohsv_color3", **{"in": color})
    sep = g.add("ND_separate3_color3", **{"in": hsv})
    return [Feed("part", sep.ref, o) for o in ("outr", "outg", "outb")]


def _from_hsv(g: Graph, h: Feed, s: Feed, v: Feed) -> Feed:
    return g.add("ND_hsvtorgb_color3", **{"in": g.add("ND_combine3_color3", in1=h, in2=s, in3=v)})


def _dodge(g: Graph, t: Feed, a: Feed, b: Feed) -> Feed:
    out = []
    for ac, bc in zip(_channels(g, a), _channels(g, b), strict=True):
        tmp = g.add("ND_subtract_float", in1=val(1.0), in2=g.add("ND_multiply_float", in1=t, in2=bc))
        q = g.add("ND_min_float", in1=g.add("ND_divide_float", in1=ac, in2=tmp), in2=val(1.0))
        r = g.add("ND_ifgreater_float", value1=tmp, value2=val(0.0), in1=q, in2=val(1.0))
        out.append(g.add("ND_ifequal_float", value1=ac, value2=val(0.0), in1=val(0.0), in2=r))
    return g.add("ND_combine3_color3", in1=out[0], in2=out[1], in3=out[2])


def _burn(g: Graph, t: Feed, a: Feed, b: Feed) -> Feed:
    out = []
    tm = g.add("ND_subtract_float", in1=val(1.0), in2=t)
    for ac, bc in zip(_channels(g, a), _channels(g, b), strict=True):
        tmp = g.add("ND_add_float", in1=tm, in2=g.add("ND_multiply_float", in1=t, in2=bc))
        q = g.add("ND_subtract_float", in1=val(1.0), in2=g.add("ND_divide_float", in1=g.add(
            "ND_subtract_float", in1=val(1.0), in2=ac), in2=tmp))
        q = g.add("ND_clamp_float", **{"in": q})
        out.append(g.add("ND_ifgreater_float", value1=tmp, value2=val(0.0), in1=q, in2=val(0.0)))
    return g.add("ND_combine3_color3", in1=out[0], in2=out[1], in3=out[2])


def _hsv_blend(g: Graph, blend: str, t: Feed, a: Feed, b: Feed) -> Feed:
    ha, sa, va = _hsv(g, a)
    if blend == "VALUE":
        return _from_hsv(g, ha, sa, g.add("ND_mix_float", fg=_hsv(g, b)[2], bg=va, mix=t))
    hb, sb, _vb = _hsv(g, b)
    if blend == "SATURATION":  # Blender keeps A where A has no saturation
        mixed = _from_hsv(g, ha, g.add("ND_mix_float", fg=sb, bg=sa, mix=t), va)
        return g.add("ND_ifequal_color3", value1=sa, value2=val(0.0), in1=a, in2=mixed)
    turned = _from_hsv(g, hb, sa, va) if blend == "HUE" else _from_hsv(g, hb, sb, va)
    mixed = g.add("ND_mix_color3", fg=turned, bg=a, mix=t)
    return g.add("ND_ifequal_color3", value1=sb, value2=val(0.0), in1=a, in2=mixed)


def _soft_light(g: Graph, t: Feed, a: Feed, b: Feed) -> Feed:
    ia = g.add("ND_invert_color3", **{"in": a})
    scr = g.add("ND_invert_color3", **{"in": g.add("ND_multiply_color3", in1=g.add("ND_invert_color3", **{"in": b}),
                                                          in2=ia)})
    x = g.add("ND_multiply_color3", in1=g.add("ND_multiply_color3", in1=ia, in2=b), in2=a)
    inner = g.add("ND_add_color3", in1=x, in2=g.add("ND_multiply_color3", in1=a, in2=scr))
    return g.add("ND_mix_color3", fg=inner, bg=a, mix=t)


def _exclusion(g: Graph, t: Feed, a: Feed, b: Feed) -> Feed:
    ab2 = g.add("ND_multiply_color3FA", in1=g.add("ND_multiply_color3", in1=a, in2=b), in2=val(2.0))
    e = g.add("ND_subtract_color3", in1=g.add("ND_add_color3", in1=a, in2=b), in2=ab2)
    return g.add("ND_max_color3FA", in1=g.add("ND_mix_color3", fg=e, bg=a, mix=t), in2=val(0.0))


def _linear_light(g: Graph, t: Feed, a: Feed, b: Feed) -> Feed:
    d = g.add("ND_subtract_color3FA", in1=g.add("ND_multiply_color3FA", in1=b, in2=val(2.0)), in2=val(1.0))
    return g.add("ND_add_color3", in1=a, in2=g.add("ND_multiply_color3FA", in1=d, in2=t))


_HSV_BLENDS = frozenset({"HUE", "SATURATION", "VALUE", "COLOR"})
_GRAPH_BLENDS = {"DODGE": _dodge, "BURN": _burn, "SOFT_LIGHT": _soft_light, "EXCLUSION": _exclusion,
                 "LINEAR_LIGHT": _linear_light}
MIX_BLENDS = _HSV_BLENDS | set(_GRAPH_BLENDS)


def mix_blend(node: GNode) -> Expansion | None:
    """A colour Mix whose blend reverse_nodes._mix doesn't write as one or two nodes."""
    blend = node.props.get("blend_type")
    g = Graph(node)
    parts = g.parts
    t = _unit(node, "Factor_Float", "float", "factor", parts) if node.props.get("clamp_factor", True) \
        else sock("Factor_Float")
    a, b = sock("A_Color"), sock("B_Color")
    if blend in _HSV_BLENDS:
        g.warnings.append(f"Mix {blend.title()}: MaterialX's HSV conversion wraps the hue and greys saturations "
                          "below 1e-4 (equal to Blender's for non-negative colours, within 1e-4)")
        out = _hsv_blend(g, blend, t, a, b)
    elif blend in _GRAPH_BLENDS:
        out = _GRAPH_BLENDS[blend](g, t, a, b)
    else:
        return None
    if node.props.get("clamp_result"):
        out = g.add("ND_clamp_color3FA", **{"in": out})
    return g.expansion({"Result_Color": out})


def bright_contrast(node: GNode) -> Expansion | None:
    g = Graph(node)
    bright, contrast = g.input("Bright"), g.input("Contrast")
    if contrast.kind == "value" and bright.kind == "value":
        gain, offset = val(1.0 + float(contrast.value)), val(float(bright.value) - 0.5 * float(contrast.value))
    else:
        gain = g.add("ND_add_float", in1=contrast, in2=val(1.0))
        offset = g.add("ND_subtract_float", in1=bright, in2=g.add("ND_multiply_float", in1=contrast, in2=val(0.5)))
    scaled = g.add("ND_multiply_color3FA", in1=sock("Color"), in2=gain)
    out = g.add("ND_max_color3FA", in1=g.add("ND_add_color3FA", in1=scaled, in2=offset), in2=val(0.0))
    return g.expansion({"Color": out})


def hue_saturation(node: GNode) -> Expansion | None:
    g = Graph(node)
    g.warnings.append("Hue/Saturation/Value: MaterialX's HSV conversion wraps the hue and greys saturations below "
                      "1e-4 (equal to Blender's for non-negative colours, within 1e-4)")
    color = sock("Color")
    h, s, v = _hsv(g, color)
    h = g.add("ND_fract_float", **{"in": g.add("ND_add_float", in1=h, in2=g.add(
        "ND_add_float", in1=g.input("Hue", 0.5), in2=val(0.5)))})
    s = g.add("ND_clamp_float", **{"in": g.add("ND_multiply_float", in1=s, in2=g.input("Saturation", 1.0))})
    v = g.add("ND_multiply_float", in1=v, in2=g.input("Value", 1.0))
    out = _from_hsv(g, h, s, v)
    if linked(node, "Fac") or float(value_of(node, "Fac", 1.0)) != 1.0:
        out = g.add("ND_mix_color3", fg=out, bg=color, mix=sock("Fac"))
    return g.expansion({"Color": g.add("ND_max_color3FA", in1=out, in2=val(0.0))})


# -- HSL: Separate / Combine Color in HSL mode ----------------------------------------------------------------
def separate_hsl(node: GNode) -> Expansion:
    """Cycles' rgb_to_hsl: lightness min(1, (max + min) / 2), saturation d / (max + min) or d / (2 - max - min)
    above lightness 0.5, the hue from the largest channel; hue and saturation 0 for a grey."""
    g = Graph(node)
    r, gr, b = _channels(g, sock("Color"))
    cmax = g.add("ND_max_float", in1=r, in2=g.add("ND_max_float", in1=gr, in2=b))
    cmin = g.add("ND_min_float", in1=r, in2=g.add("ND_min_float", in1=gr, in2=b))
    both = g.add("ND_add_float", in1=cmax, in2=cmin)
    light = g.add("ND_min_float", in1=g.add("ND_multiply_float", in1=both, in2=val(0.5)), in2=val(1.0))
    d = g.add("ND_subtract_float", in1=cmax, in2=cmin)
    sat = g.add("ND_ifgreater_float", value1=light, value2=val(0.5),
                in1=g.add("ND_divide_float", in1=d, in2=g.add("ND_subtract_float", in1=val(2.0), in2=both)),
                in2=g.add("ND_divide_float", in1=d, in2=both))

    def hue_from(a: Feed, c: Feed, offset: float) -> Feed:
        return g.add("ND_add_float", in1=g.add("ND_divide_float", in1=g.add("ND_subtract_float", in1=a, in2=c),
                                               in2=d), in2=val(offset))

    h_r = g.add("ND_add_float", in1=hue_from(gr, b, 0.0),
                in2=g.add("ND_ifgreater_float", value1=b, value2=gr, in1=val(6.0), in2=val(0.0)))
    hue = g.add("ND_ifequal_float", value1=cmax, value2=r, in1=h_r, in2=g.add(
        "ND_ifequal_float", value1=cmax, value2=gr, in1=hue_from(b, r, 2.0), in2=hue_from(r, gr, 4.0)))
    hue = g.add("ND_divide_float", in1=hue, in2=val(6.0))
    grey = {"value1": d, "value2": val(0.0), "in1": val(0.0)}
    return g.expansion({"Red": g.add("ND_ifequal_float", **grey, in2=hue),
                        "Green": g.add("ND_ifequal_float", **grey, in2=sat), "Blue": light})


def combine_hsl(node: GNode) -> Expansion:
    """Cycles' hsl_to_rgb: per channel (clamp(n(h)) - 0.5) * chroma + l, chroma = (1 - |2l - 1|) s."""
    g = Graph(node)
    h6 = g.add("ND_multiply_float", in1=g.input("Red", 0.0), in2=val(6.0))
    light = g.input("Blue", 0.0)
    chroma = g.add("ND_multiply_float", in1=g.add("ND_subtract_float", in1=val(1.0), in2=g.add(
        "ND_absval_float", **{"in": g.add("ND_subtract_float", in1=g.add("ND_multiply_float", in1=light, in2=val(2.0)),
                                          in2=val(1.0))})), in2=g.input("Green", 0.0))
    chans = []
    for offset, base, sign in ((3.0, -1.0, 1.0), (2.0, 2.0, -1.0), (4.0, 2.0, -1.0)):
        dist = g.add("ND_absval_float", **{"in": g.add("ND_subtract_float", in1=h6, in2=val(offset))})
        n = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=dist, in2=val(sign)), in2=val(base))
        n = g.add("ND_clamp_float", **{"in": n})
        chans.append(g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=g.add(
            "ND_subtract_float", in1=n, in2=val(0.5)), in2=chroma), in2=light))
    return g.expansion({"Color": g.add("ND_combine3_color3", in1=chans[0], in2=chans[1], in3=chans[2])})


# -- Map Range: stepped and smootherstep ----------------------------------------------------------------------
def map_range_more(node: GNode) -> Expansion | None:
    interpolation = node.props.get("interpolation_type")
    if interpolation not in ("STEPPED", "SMOOTHERSTEP"):
        return None
    vector = node.props.get("data_type") == "FLOAT_VECTOR"
    names = (("Vector", "From_Min_FLOAT3", "From_Max_FLOAT3", "To_Min_FLOAT3", "To_Max_FLOAT3", "Steps_FLOAT3")
             if vector else ("Value", "From Min", "From Max", "To Min", "To Max", "Steps"))
    t, fa, ftype = ("vector3", "vector3FA", "vector3") if vector else ("float", "float", "float")
    g = Graph(node)
    lo, hi = value_of(node, names[1]), value_of(node, names[2])
    if not linked(node, names[1]) and not linked(node, names[2]) and lo == hi:
        g.warnings.append("Map Range: From Min = From Max, where Blender gives To Min and MaterialX divides by 0")
    f = g.add(f"ND_divide_{t}", in1=g.add(f"ND_subtract_{t}", in1=sock(names[0]), in2=sock(names[1])),
              in2=g.add(f"ND_subtract_{t}", in1=sock(names[2]), in2=sock(names[1])))
    if interpolation == "STEPPED":
        steps = sock(names[5])
        up = g.add(f"ND_add_{fa}" if not vector else "ND_add_vector3", in1=steps, in2=val(1.0) if not vector
                   else val((1.0, 1.0, 1.0)))
        f = g.add(f"ND_divide_{t}", in1=g.add(f"ND_floor_{t}", **{"in": g.add(f"ND_multiply_{t}", in1=f, in2=up)}),
                  in2=steps)
        if linked(node, names[5]) or min(_triple(value_of(node, names[5], 4.0))) <= 0.0:
            g.warnings.append("Map Range stepped: Blender gives 0 where Steps <= 0; MaterialX divides by it")
    else:
        x = g.add(f"ND_clamp_{ftype}" if not vector else "ND_clamp_vector3FA", **{"in": f})
        poly = g.add(f"ND_add_{fa}", in1=g.add(f"ND_multiply_{fa}", in1=x, in2=val(6.0)), in2=val(-15.0))
        poly = g.add(f"ND_add_{fa}", in1=g.add(f"ND_multiply_{t}", in1=x, in2=poly), in2=val(10.0))
        cube = g.add(f"ND_multiply_{t}", in1=g.add(f"ND_multiply_{t}", in1=x, in2=x), in2=x)
        f = g.add(f"ND_multiply_{t}", in1=cube, in2=poly)
        if not linked(node, names[1]) and not linked(node, names[2]) and lo is not None and hi is not None and \
                any(a > b for a, b in zip(_triple(lo), _triple(hi), strict=True)):
            g.warnings.append("Map Range smootherstep: From Min > From Max, which Blender mirrors")
    out = g.add(f"ND_remap_{t}", **{"in": f, "outlow": sock(names[3]), "outhigh": sock(names[4])})
    if interpolation == "STEPPED" and node.props.get("clamp", True):
        tl, th = value_of(node, names[3]), value_of(node, names[4])
        if not linked(node, names[3]) and not linked(node, names[4]) and tl is not None and th is not None:
            pairs = [sorted((float(a), float(b))) for a, b in zip(_triple(tl), _triple(th), strict=True)]
            low = val(tuple(p[0] for p in pairs)) if vector else val(pairs[0][0])
            high = val(tuple(p[1] for p in pairs)) if vector else val(pairs[0][1])
        else:
            bounds = {"in1": sock(names[3]), "in2": sock(names[4])}
            low, high = g.add(f"ND_min_{t}", **bounds), g.add(f"ND_max_{t}", **bounds)
        out = g.add(f"ND_clamp_{t}", **{"in": out, "low": low, "high": high})
    return g.expansion({"Vector" if vector else "Result": out})


def _triple(v) -> tuple:
    return tuple(v[:3]) if isinstance(v, tuple) else (v,)


# -- Color Ramp and curves: Cycles' tables -------------------------------------------------------------------
def _lut(node: GNode) -> dict | None:
    """The node's table as gather records it (LUT_FIELD): ``samples`` (reverse_graph.TABLE_SIZE tuples, Cycles'
    table), ``interpolate`` (Color Ramp: interpolation != CONSTANT), ``interpolation`` and ``stops`` (its mode
    and stop positions), for curves ``min_x``/``max_x`` and ``extrapolate``."""
    lut = getattr(node, LUT_FIELD, None)
    if not isinstance(lut, dict) or len(lut.get("samples") or ()) < 2:
        return None
    return lut


def color_ramp(node: GNode) -> Expansion | None:
    lut = _lut(node)
    if lut is None:
        return None
    g = Graph(node)
    samples = [tuple(map(float, s)) for s in lut["samples"]]
    x = g.add("ND_multiply_float", in1=g.add("ND_clamp_float", **{"in": sock("Fac")}), in2=val(len(samples) - 1.0))
    outputs: dict[str, Feed] = {}
    color, alpha = node.output("Color"), node.output("Alpha")
    if color is None or color.from_kind or not (alpha is not None and alpha.from_kind):
        outputs["Color"] = _ramp_lookup(g, x, [s[:3] for s in samples], lut, "color3")
    if alpha is not None and alpha.from_kind:
        outputs["Alpha"] = _ramp_lookup(g, x, [(s[3] if len(s) > 3 else 1.0,) for s in samples], lut, "float")
    return g.expansion(outputs)


_CLAMPED = frozenset({"B_SPLINE", "CARDINAL"})  # Blender clamps these ramps' colours to [0, 1]
_FEW_NODES = 96  # pieces this cheap beat any chain over a smooth ramp's table (three nodes per knot kept)


def _ramp_lookup(g: Graph, x: Feed, samples: list[tuple[float, ...]], lut: dict, mtype: str) -> Feed:
    """The cheaper of two forms of Cycles' lookup: the polynomial pieces between the stops (reverse_graph.
    grid_lookup, within PIECE_BOUND of every table entry) or the chain over the table's knots (exact)."""
    interpolation = lut.get("interpolation")
    if not lut.get("interpolate", True):
        return stepwise(g, x, samples, mtype)
    if interpolation == "LINEAR":  # few knots: two around each stop
        return piecewise_linear(g, x, samples, mtype)
    clamped = interpolation in _CLAMPED
    pieces = _smooth_pieces(tuple(samples), tuple(lut.get("stops") or ()), clamped)
    if pieces is not None:
        return grid_lookup(g, x, pieces, mtype, clamped)
    return piecewise_linear(g, x, samples, mtype)


# (table, stops, clamped) -> the pieces, or None where the chain is cheaper: fitting them is most of a smooth
# ramp's export, and a re-export (or a library of materials sharing a ramp) asks again for the same table.
_PIECES: dict[tuple, list | None] = {}
_PIECES_MAX = 256


def _smooth_pieces(samples: tuple, stops: tuple, clamped: bool) -> list | None:
    key = (samples, stops, clamped)
    if key in _PIECES:
        return _PIECES[key]
    pieces = polynomial_pieces(list(samples), stops, clamped)
    # A smooth ramp's chain keeps nearly every entry (three nodes each): only many short pieces (stops closer
    # than a few entries) can cost more, and only then is the chain's (slower) knot search worth making.
    cost = pieces_cost(pieces, clamped) if pieces is not None else 0
    if pieces is not None and not (cost <= _FEW_NODES or cost < 3 * (len(knots(list(samples))) - 1)):
        pieces = None
    if len(_PIECES) >= _PIECES_MAX:
        _PIECES.clear()
    _PIECES[key] = pieces
    return pieces


def _curve_x(g: Graph, coord: Feed, lut: dict) -> Feed:
    """The table position of a coordinate: (x - min_x) / (max_x - min_x) * (samples - 1)."""
    lo, hi = float(lut.get("min_x", 0.0)), float(lut.get("max_x", 1.0))
    scale = (len(lut["samples"]) - 1.0) / (hi - lo) if hi != lo else 0.0
    return g.add("ND_multiply_float", in1=g.add("ND_subtract_float", in1=coord, in2=val(lo)), in2=val(scale))


def curves(node: GNode) -> Expansion | None:
    """RGB Curves (per channel, the combined curve baked in), Vector Curves (per axis), Float Curve: each channel
    looked up in its column of the table (svm_node_curves), then mixed with the input by the factor."""
    lut = _lut(node)
    if lut is None:
        return None
    g = Graph(node)
    samples = [tuple(map(float, s)) for s in lut["samples"]]
    extrapolate = bool(lut.get("extrapolate", False))
    if node.bl_idname == "ShaderNodeFloatCurve":
        x = _curve_x(g, sock("Value"), lut)
        out = piecewise_linear(g, x, [(s[0],) for s in samples], "float", extrapolate)
        return g.expansion({"Value": g.add("ND_mix_float", fg=out, bg=sock("Value"), mix=sock("Factor"))})
    vector = node.bl_idname == "ShaderNodeVectorCurve"
    src = sock("Vector" if vector else "Color")
    if vector:
        sep = g.add("ND_separate3_vector3", **{"in": src})
        chans = [Feed("part", sep.ref, o) for o in ("outx", "outy", "outz")]
    else:
        chans = _channels(g, src)
    looked = [piecewise_linear(g, _curve_x(g, c, lut), [(s[i],) for s in samples], "float", extrapolate)
              for i, c in enumerate(chans)]
    kind = "vector3" if vector else "color3"
    out = g.add(f"ND_combine3_{kind}", in1=looked[0], in2=looked[1], in3=looked[2])
    out = g.add(f"ND_mix_{kind}", fg=out, bg=src, mix=sock("Fac"))
    return g.expansion({"Vector" if vector else "Color": out})


SPECIAL = {
    "ShaderNodeBrightContrast": bright_contrast, "ShaderNodeHueSaturation": hue_saturation,
    "ShaderNodeValToRGB": color_ramp, "ShaderNodeRGBCurve": curves, "ShaderNodeVectorCurve": curves,
    "ShaderNodeFloatCurve": curves,
}
