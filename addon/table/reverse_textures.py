"""Blender's procedural textures and view-dependent inputs as graphs of stdlib MaterialX nodes:

"Vector linked" below: an unlinked Vector reads Generated coordinates, which exp/generated.py links to
object-space position with the texture space of an object using the material before these mappings run.

- Noise Texture, 2D or 3D, type fBm, Vector linked (unlinked it reads Generated coordinates, which MaterialX has no
  node for), Fac output: Blender's fBm octave by octave, each octave a noise2d/noise3d at the point times Blender's
  own scale factor (lacunarity^i, multiplied as Blender does): FACTS and families/noise.py measure one octave as
  exact. In 3D with Lacunarity 2 and Roughness a value, the whole octaves are one fractal3d (exact there too:
  against MaterialX's OSL 2.1e-7, bench/export_fidelity.py). Detail's fraction mixes in one more octave, Normalize
  rescales by the summed amplitudes, as Blender does. Detail must be unlinked (it sets the octave count). Exact.
  Distortion moves the point by noise at Blender's fixed random offsets (100 to 200 units away: the same lookup3
  hash of the seeds' float bits, mtlx_core/noise.py) as Blender does; measured against Cycles within
  DISTORTION_BOUND (9e-4 at Distortion 1.5), not exact: the far points' float rounding. Unsupported: other noise
  types, 1D/4D, the Color output (MaterialX's vector noise channels are other hash bits).
- Wave Texture, bands and rings in every direction and profile, the distortion a normalised fBm as above
  (Detail unlinked, Detail Roughness a value). Exact. Vector must be linked.
- Magic Texture, every depth: Blender's sine/cosine turns as float nodes, the same formula; a Distortion above 1
  amplifies float rounding at every turn (measured against Cycles: 5e-5 to depth 5, 9e-4 at depth 8-10 with
  Distortion 1.7; 1.6e-6 at depth 10 with 0.5). Vector must be linked.
- Checker Texture: 1 where floor(x) + floor(y) + floor(z) of (p + 1e-6) * 0.999999 (Blender's bias) is odd,
  Color 1 there, Color 2 elsewhere. Exact. Vector must be linked (as above).
- Gradient Texture, every type, clamped to [0, 1] as Blender does. Exact. Vector must be linked.
- Fresnel and Layer Weight: the dielectric Fresnel of |N . V| (Cycles' fresnel_dielectric_cos), Facing
  1 - |N . V|^(blend exponent), with N the Normal input or the world normal and V the view direction: exact on
  front faces; Blender inverts the IOR on back faces, which MaterialX can't tell.
"""

from __future__ import annotations

import math
import struct

from ...mtlx_core.noise import hash_int
from ..exp.records import GNode
from . import reverse_nodes2, reverse_textures2, reverse_textures3
from .reverse_graph import Graph
from .reverse_nodes import Expansion, Feed, linked, sock, val, value_of

DISTORTION_BOUND = 2e-3  # Noise Texture with Distortion: measured max 9e-4 (2D, 1.5), 4.8e-4 (3D, 0.8)
PROPS_READ = frozenset({"noise_dimensions", "noise_type", "normalize", "gradient_type", "wave_type",
                        "bands_direction", "rings_direction", "wave_profile", "turbulence_depth"}
                       ) | reverse_nodes2.PROPS_READ | reverse_textures2.PROPS_READ


def _fac_and_color(g: Graph, node: GNode, fac: Feed) -> Expansion:
    """A grey texture's outputs: Fac, and Color as that grey where Color is linked (Fac too when nothing is)."""
    outputs: dict[str, Feed] = {}
    color = node.output("Color")
    if color is not None and color.from_kind:
        outputs["Color"] = g.add("ND_convert_float_color3", **{"in": fac})
    fac_out = node.output("Fac")
    if fac_out is None or fac_out.from_kind or not outputs:
        outputs["Fac"] = fac
    return g.expansion(outputs)

def _f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", x))[0]


def noise(node: GNode) -> Expansion | None:
    dims = node.props.get("noise_dimensions", "3D")
    if node.props.get("noise_type", "FBM") != "FBM" or dims not in ("2D", "3D") or not linked(node, "Vector"):
        return None
    if linked(node, "Detail"):
        return None
    color = node.output("Color")
    if color is not None and color.from_kind:
        return None
    g = Graph(node)
    p = _point(g, node, 5.0)
    mtype = "vector3"
    if dims == "2D":
        p, mtype = g.add("ND_convert_vector3_vector2", **{"in": p}), "vector2"
    distortion = g.input("Distortion", 0.0)
    if distortion.kind != "value" or float(distortion.value) != 0.0:
        p = _distort(g, p, mtype, distortion)
        g.warnings.append(f"Noise Texture distortion: Blender's formula, within {DISTORTION_BOUND:g} of Cycles "
                          "(float rounding of the offset points)")
    rough = g.input("Roughness", 0.5)
    normalize = bool(node.props.get("normalize", True))
    if normalize and rough.kind != "value":
        return None  # the summed amplitudes would be a graph of their own; kept to what is exact and small
    out = fbm(g, p, mtype, float(value_of(node, "Detail", 2.0)), rough, g.input("Lacunarity", 2.0), normalize)
    return g.expansion({"Fac": out})


def _offset(seed: int, axis: int) -> float:
    """Blender's random_float*_offset component: 100 + 100 * hash(seed, axis) of the floats' bits, in float32."""
    bits = [struct.unpack("I", struct.pack("f", float(x)))[0] for x in (seed, axis)]
    unit = _f32(_f32(float(hash_int(*bits))) / _f32(float(0xFFFFFFFF)))
    return _f32(100.0 + _f32(unit * 100.0))


def _distort(g: Graph, p: Feed, mtype: str, distortion: Feed) -> Feed:
    """Blender's distortion: p + Distortion * (noise at p + a fixed random offset, one per axis)."""
    n = 3 if mtype == "vector3" else 2
    noise_nd, point = ("ND_noise3d_float", "position") if n == 3 else ("ND_noise2d_float", "texcoord")
    comps = [g.add(noise_nd, **{point: g.add(f"ND_add_{mtype}", in1=p, in2=val(tuple(_offset(s, a) for a in
                                                                                    range(n)))),
                                "amplitude": distortion}) for s in range(n)]
    shift = g.add(f"ND_combine{n}_{mtype}", **{f"in{i + 1}": c for i, c in enumerate(comps)})
    return g.add(f"ND_add_{mtype}", in1=p, in2=shift)


def fbm(g: Graph, p: Feed, mtype: str, detail: float, rough: Feed, lac: Feed, normalize: bool) -> Feed:
    """Blender's fBm (noise_fbm) of a vector2/vector3 point, octave by octave over MaterialX's noise2d/noise3d;
    ``normalize`` needs ``rough`` as a value."""
    detail = min(max(detail, 0.0), 15.0)  # Blender clamps Detail to [0, 15] and Roughness to >= 0
    rough = val(max(float(rough.value), 0.0)) if rough.kind == "value" else g.add("ND_max_float", in1=rough,
                                                                                    in2=val(0.0))
    octaves = int(detail) + 1
    rmd = detail - math.floor(detail)
    noise_nd, point = ("ND_noise3d_float", "position") if mtype == "vector3" else ("ND_noise2d_float", "texcoord")
    fscale, amp = 1.0, 1.0
    amps: list[float] = []
    scale_feed: Feed = val(1.0)
    amp_feed: Feed = val(1.0)
    total: Feed | None = None
    extra: Feed | None = None
    extra_amp = 0.0
    first = 0
    if mtype == "vector3" and rough.kind == "value" and lac.kind == "value" and float(lac.value) == 2.0:
        # One fractal3d for the whole octaves (FACTS: exact for lacunarity 2, where p * 2^i is exact in float
        # as MaterialX's p *= 2 is); the loop below then adds only Detail's fractional octave
        total = g.add("ND_fractal3d_float", position=p, octaves=val(octaves), diminish=rough)
        for _ in range(octaves):
            amps.append(amp)
            amp, fscale = _f32(amp * float(rough.value)), _f32(fscale * 2.0)
        amp_feed, scale_feed, first = val(amp), val(fscale), octaves
    for i in range(first, octaves + (1 if rmd else 0)):
        at = p if i == 0 else g.add(f"ND_multiply_{mtype}FA", in1=p, in2=scale_feed)
        term = g.add(noise_nd, **{point: at, "amplitude": amp_feed})
        if i < octaves:
            total = term if total is None else g.add("ND_add_float", in1=total, in2=term)
            amps.append(amp)
        else:
            extra, extra_amp = g.add("ND_add_float", in1=total, in2=term), amp
        # Blender: amp *= roughness; fscale *= lacunarity (float32, one product per octave)
        if rough.kind == "value":
            amp = _f32(amp * float(rough.value))
            amp_feed = val(amp)
        else:
            amp_feed = rough if i == 0 else g.add("ND_multiply_float", in1=amp_feed, in2=rough)
        if lac.kind == "value":
            fscale = _f32(fscale * float(lac.value))
            scale_feed = val(fscale)
        else:
            scale_feed = lac if i == 0 else g.add("ND_multiply_float", in1=scale_feed, in2=lac)
    assert total is not None
    out = total
    if normalize:
        maxamp = _f32(sum(amps))
        out = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=total, in2=val(0.5 / maxamp)), in2=val(0.5))
        if extra is not None:
            inv = val(0.5 / _f32(maxamp + extra_amp))
            extra = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=extra, in2=inv), in2=val(0.5))
    if extra is not None:
        out = g.add("ND_mix_float", fg=extra, bg=out, mix=val(rmd))
    return out


_BANDS = {"X": (20.0, 0.0, 0.0), "Y": (0.0, 20.0, 0.0), "Z": (0.0, 0.0, 20.0), "DIAGONAL": (10.0, 10.0, 10.0)}
_RINGS = {"X": (0.0, 1.0, 1.0), "Y": (1.0, 0.0, 1.0), "Z": (1.0, 1.0, 0.0), "SPHERICAL": (1.0, 1.0, 1.0)}


def wave(node: GNode) -> Expansion | None:
    """Blender's svm_wave: bands (a scaled coordinate) or rings (a distance, 20 per unit), plus the phase, plus
    Distortion times a normalised fBm (lacunarity 2) moved to [-1, 1], through the sine, saw or triangle profile."""
    if not linked(node, "Vector") or linked(node, "Detail"):
        return None
    g = Graph(node)
    p = g.add("ND_multiply_vector3FA", in1=g.add("ND_add_vector3FA", in1=_point(g, node, 5.0), in2=val(1e-6)),
              in2=val(0.999999))
    if node.props.get("wave_type", "BANDS") == "BANDS":
        weights = _BANDS.get(str(node.props.get("bands_direction", "X")))
        if weights is None:
            return None
        n = g.add("ND_dotproduct_vector3", in1=p, in2=val(weights))
    else:
        mask = _RINGS.get(str(node.props.get("rings_direction", "X")))
        if mask is None:
            return None
        n = g.add("ND_multiply_float", in1=g.add("ND_magnitude_vector3", **{"in": g.add(
            "ND_multiply_vector3", in1=p, in2=val(mask))}), in2=val(20.0))
    n = g.add("ND_add_float", in1=n, in2=g.input("Phase Offset", 0.0))
    distortion = g.input("Distortion", 0.0)
    if distortion.kind != "value" or float(distortion.value) != 0.0:
        rough = g.input("Detail Roughness", 0.5)
        if rough.kind != "value":
            return None  # the normalised fBm needs its amplitudes as values
        at = g.add("ND_multiply_vector3FA", in1=p, in2=g.input("Detail Scale", 1.0))
        f = fbm(g, at, "vector3", float(value_of(node, "Detail", 2.0)), rough, val(2.0), True)
        wobble = g.add("ND_multiply_float", in1=distortion, in2=g.add("ND_subtract_float", in1=g.add(
            "ND_multiply_float", in1=f, in2=val(2.0)), in2=val(1.0)))
        n = g.add("ND_add_float", in1=n, in2=wobble)
    profile = node.props.get("wave_profile", "SIN")
    if profile == "SIN":
        out = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=g.add("ND_sin_float", **{"in": g.add(
            "ND_subtract_float", in1=n, in2=val(math.pi / 2))}), in2=val(0.5)), in2=val(0.5))
    else:
        turns = g.add("ND_divide_float", in1=n, in2=val(2.0 * math.pi))
        if profile == "SAW":
            out = g.add("ND_subtract_float", in1=turns, in2=g.add("ND_floor_float", **{"in": turns}))
        elif profile == "TRI":
            near = g.add("ND_floor_float", **{"in": g.add("ND_add_float", in1=turns, in2=val(0.5))})
            out = g.add("ND_multiply_float", in1=g.add("ND_absval_float", **{"in": g.add(
                "ND_subtract_float", in1=turns, in2=near)}), in2=val(2.0))
        else:
            return None
    return _fac_and_color(g, node, out)


# Magic Texture: Cycles' svm_magic turns (x, y, z) by one trigonometric step per depth level; each step is
# (the variable it sets, the function, the signs of x, y, z inside it, the sign outside).
_MAGIC_STEPS = (("y", "cos", (1, -1, 1), -1), ("x", "cos", (1, -1, -1), 1), ("z", "sin", (-1, -1, -1), 1),
                ("x", "cos", (-1, 1, -1), -1), ("y", "sin", (-1, 1, 1), -1), ("y", "cos", (-1, 1, 1), -1),
                ("x", "cos", (1, 1, 1), 1), ("z", "sin", (1, 1, -1), 1), ("x", "cos", (-1, -1, 1), -1),
                ("y", "sin", (1, -1, 1), -1))


def magic(node: GNode) -> Expansion | None:
    """Blender's Magic Texture: sin/cos of sums of the coordinates, ``turbulence_depth`` more turns, each scaled
    by Distortion, then 0.5 - v / (2 Distortion). Exact."""
    if not linked(node, "Vector"):
        return None
    g = Graph(node)
    depth = int(node.props.get("turbulence_depth", 2))
    dist = g.input("Distortion", 1.0)
    sep = g.add("ND_separate3_vector3", **{"in": _point(g, node, 5.0)})
    px, py, pz = (Feed("part", sep.ref, o) for o in ("outx", "outy", "outz"))

    def signed_sum(signs, a, b, c):
        total = None
        for sign, term in zip(signs, (a, b, c), strict=True):
            term = term if sign > 0 else g.add("ND_multiply_float", in1=term, in2=val(-1.0))
            total = term if total is None else g.add("ND_add_float", in1=total, in2=term)
        return total

    def trig(fn, arg, sign):
        out = g.add(f"ND_{fn}_float", **{"in": arg})
        return out if sign > 0 else g.add("ND_multiply_float", in1=out, in2=val(-1.0))

    v = {"x": trig("sin", g.add("ND_multiply_float", in1=signed_sum((1, 1, 1), px, py, pz), in2=val(5.0)), 1),
         "y": trig("cos", g.add("ND_multiply_float", in1=signed_sum((-1, 1, -1), px, py, pz), in2=val(5.0)), 1),
         "z": trig("cos", g.add("ND_multiply_float", in1=signed_sum((-1, -1, 1), px, py, pz), in2=val(5.0)), -1)}
    if depth > 0:
        v = {k: g.add("ND_multiply_float", in1=f, in2=dist) for k, f in v.items()}
    for target, fn, signs, sign in _MAGIC_STEPS[:max(0, min(depth, 10))]:
        turned = trig(fn, signed_sum(signs, v["x"], v["y"], v["z"]), sign)
        v[target] = g.add("ND_multiply_float", in1=turned, in2=dist)
    if dist.kind != "value" or float(dist.value) != 0.0:
        twice = g.add("ND_multiply_float", in1=dist, in2=val(2.0))
        v = {k: g.add("ND_divide_float", in1=f, in2=twice) for k, f in v.items()}
        if dist.kind != "value":
            g.warnings.append("Magic Texture: a linked Distortion of 0 divides by 0 here (Blender skips it)")
    color = g.add("ND_subtract_color3", in1=val((0.5, 0.5, 0.5)), in2=g.add(
        "ND_combine3_color3", in1=v["x"], in2=v["y"], in3=v["z"]))
    outputs: dict[str, Feed] = {}
    col = node.output("Color")
    if col is None or col.from_kind:
        outputs["Color"] = color
    fac = node.output("Fac")
    if fac is not None and fac.from_kind:
        outputs["Fac"] = g.add("ND_dotproduct_vector3", in1=g.add("ND_convert_color3_vector3", **{"in": color}),
                               in2=val((1.0 / 3.0,) * 3))
    return g.expansion(outputs)


def _point(g: Graph, node: GNode, default_scale: float) -> Feed:
    p: Feed = sock("Vector")
    if linked(node, "Scale") or float(value_of(node, "Scale", default_scale)) != 1.0:
        p = g.add("ND_multiply_vector3FA", in1=p, in2=g.input("Scale", default_scale))
    return p


def checker(node: GNode) -> Expansion | None:
    if not linked(node, "Vector"):
        return None
    g = Graph(node)
    p = g.add("ND_multiply_vector3FA", in1=g.add("ND_add_vector3FA", in1=_point(g, node, 5.0), in2=val(1e-6)),
              in2=val(0.999999))
    cells = g.add("ND_dotproduct_vector3", in1=g.add("ND_floor_vector3", **{"in": p}), in2=val((1.0, 1.0, 1.0)))
    fac = g.add("ND_modulo_float", in1=cells, in2=val(2.0))
    outputs: dict[str, Feed] = {}
    color = node.output("Color")
    if color is None or color.from_kind:
        outputs["Color"] = g.add("ND_mix_color3", fg=g.input("Color1", (0.8,) * 3), bg=g.input("Color2", (0.2,) * 3),
                                 mix=fac)
    fac_out = node.output("Fac")
    if fac_out is not None and fac_out.from_kind:
        outputs["Fac"] = fac
    return g.expansion(outputs)


def gradient(node: GNode) -> Expansion | None:
    kind = node.props.get("gradient_type", "LINEAR")
    if not linked(node, "Vector"):
        return None
    g = Graph(node)
    sep = g.add("ND_separate3_vector3", **{"in": sock("Vector")})
    x, y = Feed("part", sep.ref, "outx"), Feed("part", sep.ref, "outy")
    if kind == "LINEAR":
        f = x
    elif kind == "QUADRATIC":
        r = g.add("ND_max_float", in1=x, in2=val(0.0))
        f = g.add("ND_multiply_float", in1=r, in2=r)
    elif kind == "EASING":
        r = g.add("ND_clamp_float", **{"in": x})
        t = g.add("ND_multiply_float", in1=r, in2=r)
        f = g.add("ND_subtract_float", in1=g.add("ND_multiply_float", in1=t, in2=val(3.0)),
                  in2=g.add("ND_multiply_float", in1=g.add("ND_multiply_float", in1=t, in2=val(2.0)), in2=r))
    elif kind == "DIAGONAL":
        f = g.add("ND_multiply_float", in1=g.add("ND_add_float", in1=x, in2=y), in2=val(0.5))
    elif kind == "RADIAL":
        turn = g.add("ND_divide_float", in1=g.add("ND_atan2_float", iny=y, inx=x), in2=val(2.0 * math.pi))
        f = g.add("ND_add_float", in1=turn, in2=val(0.5))
    elif kind in ("SPHERICAL", "QUADRATIC_SPHERE"):
        r = g.add("ND_max_float", in1=g.add("ND_subtract_float", in1=val(0.999999), in2=g.add(
            "ND_magnitude_vector3", **{"in": sock("Vector")})), in2=val(0.0))
        f = r if kind == "SPHERICAL" else g.add("ND_multiply_float", in1=r, in2=r)
    else:
        return None
    return _fac_and_color(g, node, g.add("ND_clamp_float", **{"in": f}))


# -- view-dependent: Fresnel and Layer Weight ---------------------------------------------------------------
def _cos(g: Graph, node: GNode) -> Feed:
    normal = sock("Normal") if linked(node, "Normal") else g.add("ND_normal_vector3", space=val("world"))
    view = g.add("ND_viewdirection_vector3", space=val("world"))
    return g.add("ND_absval_float", **{"in": g.add("ND_dotproduct_vector3", in1=view, in2=normal)})


def _fresnel_cos(g: Graph, c: Feed, eta: Feed) -> Feed:
    """Cycles' fresnel_dielectric_cos(c, eta) for c = |cos|: 1 under total internal reflection."""
    g2 = g.add("ND_add_float", in1=g.add("ND_subtract_float", in1=g.add("ND_multiply_float", in1=eta, in2=eta),
                                         in2=val(1.0)), in2=g.add("ND_multiply_float", in1=c, in2=c))
    root = g.add("ND_sqrt_float", **{"in": g.add("ND_max_float", in1=g2, in2=val(0.0))})
    a = g.add("ND_divide_float", in1=g.add("ND_subtract_float", in1=root, in2=c),
              in2=g.add("ND_add_float", in1=root, in2=c))
    b_num = g.add("ND_subtract_float", in1=g.add("ND_multiply_float", in1=c, in2=g.add(
        "ND_add_float", in1=root, in2=c)), in2=val(1.0))
    b_den = g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=c, in2=g.add(
        "ND_subtract_float", in1=root, in2=c)), in2=val(1.0))
    b = g.add("ND_divide_float", in1=b_num, in2=b_den)
    f = g.add("ND_multiply_float", in1=g.add("ND_multiply_float", in1=g.add("ND_multiply_float", in1=a, in2=a),
                                             in2=val(0.5)),
              in2=g.add("ND_add_float", in1=g.add("ND_multiply_float", in1=b, in2=b), in2=val(1.0)))
    return g.add("ND_ifgreater_float", value1=g2, value2=val(0.0), in1=f, in2=val(1.0))


_BACKFACES = "Blender inverts the IOR on back faces, which MaterialX can't tell (front faces exact)"


def fresnel(node: GNode) -> Expansion | None:
    g = Graph(node)
    g.warnings.append(f"Fresnel: {_BACKFACES}")
    ior = g.input("IOR", 1.5)
    eta = val(max(float(ior.value), 1e-5)) if ior.kind == "value" else g.add("ND_max_float", in1=ior, in2=val(1e-5))
    return g.expansion({"Fac": _fresnel_cos(g, _cos(g, node), eta)})


def layer_weight(node: GNode) -> Expansion | None:
    g = Graph(node)
    blend = g.input("Blend", 0.5)
    c = _cos(g, node)
    outputs: dict[str, Feed] = {}
    for ident in ("Fresnel", "Facing"):
        o = node.output(ident)
        if o is None or not o.from_kind:
            continue
        if ident == "Fresnel":
            g.warnings.append(f"Layer Weight Fresnel: {_BACKFACES}")
            if blend.kind == "value":
                eta = val(1.0 / max(1.0 - float(blend.value), 1e-5))
            else:
                eta = g.add("ND_divide_float", in1=val(1.0), in2=g.add("ND_max_float", in1=g.add(
                    "ND_subtract_float", in1=val(1.0), in2=blend), in2=val(1e-5)))
            outputs[ident] = _fresnel_cos(g, c, eta)
            continue
        if blend.kind == "value":
            b = float(blend.value)
            if b == 0.5:
                outputs[ident] = g.add("ND_subtract_float", in1=val(1.0), in2=c)
                continue
            b = min(max(b, 0.0), 1.0 - 1e-5)
            exponent: Feed = val(2.0 * b if b < 0.5 else 0.5 / (1.0 - b))
        else:
            clamped = g.add("ND_clamp_float", **{"in": blend, "high": val(1.0 - 1e-5)})
            exponent = g.add("ND_ifgreatereq_float", value1=clamped, value2=val(0.5), in1=g.add(
                "ND_divide_float", in1=val(0.5), in2=g.add("ND_subtract_float", in1=val(1.0), in2=clamped)),
                in2=g.add("ND_multiply_float", in1=clamped, in2=val(2.0)))
        outputs[ident] = g.add("ND_subtract_float", in1=val(1.0), in2=g.add("ND_power_float", in1=c, in2=exponent))
    if not outputs:
        return None
    return g.expansion(outputs)


SPECIAL = {
    "ShaderNodeTexNoise": noise, "ShaderNodeTexChecker": checker, "ShaderNodeTexGradient": gradient,
    "ShaderNodeTexWave": wave, "ShaderNodeTexMagic": magic,
    "ShaderNodeFresnel": fresnel, "ShaderNodeLayerWeight": layer_weight,
    **reverse_textures2.SPECIAL,  # Brick, Voronoi
    **reverse_textures3.SPECIAL,  # Blackbody, Wavelength, White Noise
    **reverse_nodes2.SPECIAL,  # the geometry rows: graphs of stdlib nodes too, found through this table
}
