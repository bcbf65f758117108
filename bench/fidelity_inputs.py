"""The fidelity bench's one-node documents: every input of a nodedef seeded inside its domain, and the input that
texcoord drives, so each pixel of the measuring plane sees another input value (bench/fidelity.py measures them;
bench/eevee.py and bench/osl_fallback.py render the same documents).

A seeded value is drawn from the input's domain (``DOMAIN``: where the operation is defined and interesting;
(-2, 2) otherwise, colours (0, 1.5)), integers from ``INTEGERS``; the driven input runs an affine ramp of u over that
domain. The random seed is the CRC of the nodedef's name plus the run's seed, so a document is the same in every run.
"""

from __future__ import annotations

import random
import zlib

from fidelity_lib import CHANNELS, ROOT  # the folder of the bench scripts is first on sys.path

TEXTURE = ROOT / "samples" / "textures" / "checker.png"

_UNIT = (0.0, 1.0)
# (category, input) -> (lo, hi); (category, "*") for every input of a category. Otherwise (-2, 2), colours (0, 1.5).
DOMAIN: dict[tuple[str, str], tuple[float, float]] = {
    ("asin", "*"): (-0.95, 0.95), ("acos", "*"): (-0.95, 0.95), ("ln", "*"): (0.1, 3.0), ("sqrt", "*"): (0.1, 3.0),
    ("power", "in1"): (0.1, 3.0), ("power", "in2"): (-2.0, 2.0), ("tan", "*"): (-1.3, 1.3),
    ("mix", "mix"): (-0.25, 1.25), ("refract", "ior"): (0.5, 1.5), ("rotate2d", "amount"): (-180.0, 180.0),
    ("rotate3d", "amount"): (-180.0, 180.0), ("blackbody", "temperature"): (1500.0, 15000.0),
    ("range", "gamma"): (0.3, 3.0), ("range", "inlow"): (-0.5, 0.2), ("range", "inhigh"): (0.8, 1.5),
    ("range", "outlow"): (-0.5, 0.3), ("range", "outhigh"): (0.6, 1.5),  # clamp(low > high) is undefined
    ("remap", "inlow"): (-0.5, 0.2), ("remap", "inhigh"): (0.8, 1.5), ("smoothstep", "low"): (-0.5, 0.3),
    ("smoothstep", "high"): (0.7, 1.5), ("clamp", "low"): (-1.0, -0.1), ("clamp", "high"): (0.1, 1.0),
    ("contrast", "amount"): (0.3, 2.0), ("hsvtorgb", "*"): _UNIT, ("rgbtohsv", "*"): _UNIT,
    ("hsvadjust", "in"): _UNIT, ("hsvadjust", "amount"): (0.2, 1.4), ("saturate", "amount"): (0.0, 2.0),
    ("checkerboard", "uvtiling"): (2.0, 10.0), ("place2d", "scale"): (0.4, 2.0), ("place2d", "rotate"): (-90, 90),
    ("switch", "which"): (0.0, 9.9), ("fractal3d", "lacunarity"): (1.5, 3.0), ("fractal3d", "diminish"): (0.3, 0.7),
    ("circle", "radius"): (0.1, 0.5), ("circle", "center"): (0.3, 0.7), ("cloverleaf", "radius"): (0.1, 0.5),
    ("cloverleaf", "center"): (0.3, 0.7), ("hexagon", "radius"): (0.1, 0.5), ("hexagon", "center"): (0.3, 0.7),
    ("line", "radius"): (0.02, 0.2), ("line", "center"): (0.3, 0.7), ("line", "point1"): (0.2, 0.4),
    ("line", "point2"): (0.6, 0.8), ("grid", "thickness"): (0.02, 0.2), ("crosshatch", "thickness"): (0.02, 0.2),
    ("grid", "uvtiling"): (1.0, 4.0), ("crosshatch", "uvtiling"): (1.0, 4.0), ("tiledcircles", "uvtiling"): (1, 4),
    ("tiledcloverleafs", "uvtiling"): (1.0, 4.0), ("tiledhexagons", "uvtiling"): (1.0, 4.0),
    ("tiledcircles", "size"): (0.3, 0.8), ("tiledcloverleafs", "size"): (0.3, 0.8),
    ("tiledhexagons", "size"): (0.3, 0.8), ("ramp", "*"): _UNIT,
    ("artistic_ior", "*"): (0.05, 0.95), ("open_pbr_anisotropy", "*"): _UNIT, ("roughness_anisotropy", "*"): _UNIT,
    ("glossiness_anisotropy", "*"): _UNIT, ("roughness_dual", "*"): _UNIT, ("chiang_hair_roughness", "*"): (0.05, 1.0),
    ("chiang_hair_absorption_from_color", "*"): (0.05, 0.95), ("deon_hair_absorption_from_melanin", "*"): _UNIT,
    ("gooch_shade", "shininess"): (1.0, 64.0), ("normalmap", "in"): _UNIT, ("normalmap", "scale"): (0.5, 1.5),
    ("heighttonormal", "in"): (0.0, 0.2), ("bump", "height"): (0.0, 0.2), ("time", "fps"): (24.0, 30.0),
    ("colorcorrect", "in"): _UNIT, ("colorcorrect", "hue"): (-0.2, 0.2), ("colorcorrect", "saturation"): (0.5, 1.5),
    ("colorcorrect", "gamma"): (0.5, 2.0), ("colorcorrect", "lift"): (0.0, 0.2), ("colorcorrect", "gain"): (0.8, 1.2),
    ("colorcorrect", "contrast"): (0.8, 1.2), ("colorcorrect", "contrastpivot"): (0.3, 0.7),
    ("colorcorrect", "exposure"): (-1.0, 1.0), ("worleynoise2d", "jitter"): (0.5, 1.0),
    ("worleynoise3d", "jitter"): (0.5, 1.0), ("unifiednoise2d", "jitter"): (0.5, 1.0),
    ("hextiledimage", "*"): _UNIT, ("hextiledimage", "tiling"): (1.0, 3.0),
    ("hextiledimage", "rotationrange"): (0.0, 360.0), ("hextiledimage", "scalerange"): (0.5, 2.0),
    ("tiledimage", "uvtiling"): (1.0, 3.0), ("tiledimage", "uvoffset"): (-0.5, 0.5),
    ("tiledimage", "realworldimagesize"): (0.5, 2.0), ("tiledimage", "realworldtilesize"): (0.5, 2.0),
    ("unifiednoise3d", "jitter"): (0.5, 1.0), ("unifiednoise2d", "freq"): (1.0, 4.0),
    ("unifiednoise3d", "freq"): (1.0, 4.0), ("ramp_gradient", "x"): _UNIT, ("ramp_gradient", "interval1"): (0, 0.4),
    ("ramp_gradient", "interval2"): (0.6, 1.0), ("burn", "fg"): (0.1, 1.0), ("dodge", "fg"): (0.0, 0.9),
    ("randomfloat", "min"): (-1.0, 0.0), ("randomfloat", "max"): (0.5, 2.0),
}
AWAY_FROM_ZERO = {("divide", "in2"), ("modulo", "in2"), ("safepower", "in1"), ("normalize", "in"),
                  ("magnitude", "in"), ("place2d", "scale"), ("rotate3d", "axis")}
UNIT_CATEGORIES = {"burn", "dodge", "screen", "overlay", "difference", "minus", "plus", "over", "in", "out", "mask",
                   "matte", "disjointover", "premult", "unpremult", "inside", "outside", "luminance", "saturate"}
INTEGERS: dict[tuple[str, str], tuple[int, int]] = {
    ("switch", "which"): (0, 9), ("ramp", "type"): (0, 3), ("ramp", "interpolation"): (0, 2),
    ("ramp", "num_intervals"): (2, 10), ("place2d", "operationorder"): (0, 1), ("fractal3d", "octaves"): (1, 5),
    ("unifiednoise2d", "type"): (0, 3), ("unifiednoise3d", "type"): (0, 3), ("unifiednoise2d", "style"): (0, 1),
    ("unifiednoise3d", "style"): (0, 1), ("worleynoise2d", "style"): (0, 1), ("worleynoise3d", "style"): (0, 1),
    ("randomfloat", "in"): (0, 99), ("randomcolor", "in"): (0, 99), ("randomfloat", "seed"): (0, 99),
    ("randomcolor", "seed"): (0, 99), ("extract", "index"): (0, 1), ("ifgreater", "*"): (-2, 2),
    ("ifgreatereq", "*"): (-2, 2), ("ifequal", "*"): (0, 1), ("convert", "in"): (-3, 3),
}
SKIP_INPUTS = {"note", "layer", "layerx", "layery", "layerz", "framerange", "frameoffset", "frameendaction",
               "filtertype", "uaddressmode", "vaddressmode", "space", "index", "geomprop", "varname", "wrapS", "wrapT"}
DRIVE_FIRST = ("in", "in1", "fg", "x", "iny", "value", "temperature", "height")
MATRIX = {"matrix33": "0.8, 0.3, 0, -0.3, 0.8, 0, 0.1, 0.2, 1",
          "matrix44": "0.8, 0.3, 0, 0, -0.3, 0.8, 0, 0, 0, 0, 1.2, 0, 0.1, 0.2, 0.3, 1"}


def _number(rng: random.Random, category: str, name: str, mtype: str) -> float:
    if (category, name) in AWAY_FROM_ZERO:
        return rng.choice((-1.0, 1.0)) * rng.uniform(0.4, 2.0)
    lo, hi = _range(category, name, mtype)
    return rng.uniform(lo, hi)


def _range(category: str, name: str, mtype: str) -> tuple[float, float]:
    found = DOMAIN.get((category, name)) or DOMAIN.get((category, "*"))
    if found:
        return found
    if category in UNIT_CATEGORIES or category.endswith("_to_lin_rec709"):
        return _UNIT
    return (0.0, 1.5) if mtype.startswith("color") else (-2.0, 2.0)


def _fmt(values) -> str:
    return ", ".join(f"{v:.6g}" for v in values)


def _value(rng: random.Random, category: str, port, mtype: str) -> str | None:
    name = port.name
    if mtype == "filename":
        return str(TEXTURE)
    if mtype in MATRIX:
        return MATRIX[mtype]
    if mtype == "boolean":
        return "true" if rng.random() < 0.5 else "false"
    if mtype == "integer":
        lo_hi = INTEGERS.get((category, name)) or INTEGERS.get((category, "*"))
        return str(rng.randint(*lo_hi)) if lo_hi else None
    size = CHANNELS.get(mtype)
    if size is None:
        return None  # strings keep their defaults (spaces, address modes, filter types)
    return _fmt(_number(rng, category, name, mtype) for _ in range(size))


def _driver(category: str, name: str, mtype: str) -> list[str]:
    """Nodes computing an affine texcoord ramp `fid_drive` covering the input's domain over the camera's UVs."""
    lo, hi = _range(category, name, mtype)
    span = hi - lo
    # uv runs over [0.25, 0.75]: lo + 2 * span * (uv - 0.25). Pixel centres are dyadic fractions, so the ramp is
    # nudged off them: a value landing exactly on a floor/step edge would compare float32 with float64 rounding.
    base = lo - 0.5 * span + 0.01371 * span
    if mtype == "float":
        return ['    <texcoord name="fid_uv" type="vector2" />',
                f'    <dotproduct name="fid_dot" type="float"><input name="in1" type="vector2" nodename="fid_uv" />'
                f'<input name="in2" type="vector2" value="{_fmt((1.3719 * span, 0.6107 * span))}" /></dotproduct>',
                f'    <add name="fid_drive" type="float"><input name="in1" type="float" nodename="fid_dot" />'
                f'<input name="in2" type="float" value="{base:.6g}" /></add>']
    vec = "vector2" if mtype == "vector2" else "vector3"
    scale = (2 * span, 2 * span) if vec == "vector2" else (2 * span, 2 * span, 0.0)
    offset = (base, base) if vec == "vector2" else (base, base, lo + 0.37 * span)
    lines = [f'    <texcoord name="fid_uv" type="{vec}" />',
             f'    <multiply name="fid_scale" type="{vec}"><input name="in1" type="{vec}" nodename="fid_uv" />'
             f'<input name="in2" type="{vec}" value="{_fmt(scale)}" /></multiply>',
             f'    <add name="fid_{"drive" if mtype == vec else "vec"}" type="{vec}"><input name="in1" type="{vec}" '
             f'nodename="fid_scale" /><input name="in2" type="{vec}" value="{_fmt(offset)}" /></add>']
    if mtype == "color3":
        lines.append('    <convert name="fid_drive" type="color3"><input name="in" type="vector3" '
                     'nodename="fid_vec" /></convert>')
    return lines


def nodedef_document(nd, seed: int) -> tuple[str, list[tuple[str, str]], str]:
    """A one-node document for a nodedef: its text, its outputs [(G/out..., type)], and which input is driven."""
    rng = random.Random(zlib.crc32(nd.name.encode()) + seed)
    category = nd.node
    inputs = [i for i in nd.inputs() if i.name not in SKIP_INPUTS]
    spatial = any(i.get("defaultgeomprop") for i in nd.inputs())
    drive = None
    if not spatial:
        candidates = [i for i in inputs if i.type in ("float", "vector2", "vector3", "color3")
                      and i.get("uniform") != "true" and (category, i.name) not in AWAY_FROM_ZERO
                      and category not in ("constant", "convert", "dot")]
        ranked = sorted(candidates, key=lambda i: DRIVE_FIRST.index(i.name) if i.name in DRIVE_FIRST else 99)
        drive = ranked[0] if ranked else None
    lines = ['<?xml version="1.0"?>', '<materialx version="1.39">', '  <nodegraph name="G">']
    if drive is not None:
        lines += _driver(category, drive.name, drive.type)
    outs = nd.outputs()
    node_type = "multioutput" if len(outs) > 1 else outs[0].type
    lines.append(f'    <{nd.qualified_node} name="n" type="{node_type}" nodedef="{nd.name}">')
    for port in inputs:
        if port.get("defaultgeomprop"):
            continue  # left unset: reads the surface (texcoord, position, normal...)
        if drive is not None and port.name == drive.name:
            lines.append(f'      <input name="{port.name}" type="{port.type}" nodename="fid_drive" />')
            continue
        text = _value(rng, category, port, port.type)
        if text is not None:
            lines.append(f'      <input name="{port.name}" type="{port.type}" value="{text}" />')
    lines.append(f"    </{nd.qualified_node}>")
    outputs = []
    for o in outs:
        name = "out" if len(outs) == 1 else f"out_{o.name}"
        attr = f' output="{o.name}"' if len(outs) > 1 else ""
        lines.append(f'    <output name="{name}" type="{o.type}" nodename="n"{attr} />')
        outputs.append((f"G/{name}", o.type))
    lines += ["  </nodegraph>", "</materialx>", ""]
    return "\n".join(lines), outputs, drive.name if drive is not None else ""
