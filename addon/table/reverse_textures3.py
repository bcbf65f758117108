"""Blackbody, Wavelength and White Noise as graphs of stdlib MaterialX nodes (reverse_textures.py joins SPECIAL
here to its own):

- Blackbody: Cycles' own fit, not MaterialX's pbrlib ``blackbody`` (the Planckian locus through CIE xy at unit
  luminance, held below 1667 K: against Cycles through MaterialX's OSL 1e-3 to 6e-3 apart from 1700 to 4500 K,
  up to 0.09 towards 12000 K and 1.6 at 1000 K, measured). Cycles fits each of seven temperature ranges between
  800 and 12000 K with a/t + b t + c for red and green and a cubic for blue, holds fixed colours below 800 K and
  from 12000 K, then clamps negative channels to 0 (its scene linear space is Rec.709 in Blender's default
  configuration, so its Rec.709 -> scene linear step is the identity). Here the range's coefficients are picked
  by ifgreatereq on the temperature and the fit is evaluated in t / (the range's upper bound), on t clamped to
  [800, 12000] (so 1/t never divides by 0); 59 nodes. Exact (measured 7.2e-6 from 600 to 12600 K).
- Wavelength: Cycles looks the CIE 1931 colour-matching functions up in a table every 5 nm from 380 to 780 nm
  with linear interpolation (black from 780 nm and at 375 nm and below; between 375 and 380 nm its first
  segment continues, as its index truncates towards 0), converts XYZ to scene linear and divides by 2.52, then
  clamps negative channels to 0. A linear map of a piecewise-linear function is piecewise linear on the same
  knots, so the result is RGB(x) = RGB_0 + sum_i d_i clamp(x - i, 0, 1) in x = (lambda - 380) / 5, d_i the step
  of table entry i to i + 1 in RGB; four knots at a time are one subtract and one clamp of a vector4 and one
  dot product per channel (165 nodes; no transformmatrix: the import has no Blender form for it). Exact (2e-6
  from 360 to 800 nm).
- White Noise: Blender hashes the float bits of its input, which needs bit operations MaterialX's standard
  library lacks. The nearest MaterialX has is cellnoise of the same input (cellnoise2d for 1D and 2D,
  cellnoise3d for 3D, cellnoise3d of the point moved by floor(W) whole cells for 4D; the colour's channels from
  the point moved by whole cells): uniform on [0, 1) as Blender's, but constant over unit cells of the input
  and hashed differently, so pointwise it differs by up to WHITE_NOISE_BOUND (measured 0.86-0.96 on a plane;
  it agrees only in kind: where the input is constant, say a Snap or Voronoi cell's colour, both are one random
  value per region). Vector unlinked reads the world position, as Cycles' White Noise does.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..exp.records import GNode
from .reverse_graph import Graph
from .reverse_nodes import Expansion, Feed, linked, val

WHITE_NOISE_BOUND = 1.0  # |Blender - MaterialX| pointwise: two unrelated uniform values on [0, 1)

# -- Blackbody ------------------------------------------------------------------------------------------------
# Cycles' blackbody fit (its kernel tables): per temperature range from the lower bound, red and green as
# (a, b, c) of a/t + b t + c, blue as (a, b, c, d) of ((a t + b) t + c) t + d.
_BB_FROM = (800.0, 965.0, 1167.0, 1449.0, 1902.0, 3315.0, 6365.0)
_BB_R = ((1.61919106e+03, -2.05010916e-03, 5.02995757e+00), (2.48845471e+03, -1.11330907e-03, 3.22621544e+00),
         (3.34143193e+03, -4.86551192e-04, 1.76486769e+00), (4.09461742e+03, -1.27446582e-04, 7.25731635e-01),
         (4.67028036e+03, 2.91258199e-05, 1.26703442e-01), (4.59509185e+03, 2.87495649e-05, 1.50345020e-01),
         (3.78717450e+03, 9.35907826e-06, 3.99075871e-01))
_BB_G = ((-4.88999748e+02, 6.04330754e-04, -7.55807526e-02), (-7.55994277e+02, 3.16730098e-04, 4.78306139e-01),
         (-1.02363977e+03, 1.20223470e-04, 9.36662319e-01), (-1.26571316e+03, 4.87340896e-06, 1.27054498e+00),
         (-1.42529332e+03, -4.01150431e-05, 1.43972784e+00), (-1.17554822e+03, -2.16378048e-05, 1.30408023e+00),
         (-5.00799571e+02, -4.59832026e-06, 1.09098763e+00))
_BB_B = ((5.96945309e-11, -4.85742887e-08, -9.70622247e-05, -4.07936148e-03),
         (2.40430366e-11, 5.55021075e-08, -1.98503712e-04, 2.89312858e-02),
         (-1.40949732e-11, 1.89878968e-07, -3.56632824e-04, 9.10767778e-02),
         (-3.61460868e-11, 2.84822009e-07, -4.93211319e-04, 1.56723440e-01),
         (-1.97075738e-11, 1.75359352e-07, -2.50542825e-04, -2.22783266e-02),
         (-1.61997957e-13, -1.64216008e-08, 3.86216271e-04, -7.38077418e-01),
         (6.72650283e-13, -2.73078809e-08, 4.24098264e-04, -7.52335691e-01))
_BB_BELOW = (5.413294490189271, -0.20319390035873933, -0.0822535242887164)  # below 800 K
_BB_ABOVE = (0.8262954810464208, 0.9945080501520986, 1.566307710274283)  # from 12000 K
_BB_MIN, _BB_MAX = 800.0, 12000.0

Coefficients = tuple[tuple[float, float, float], ...]  # per range: one colour per power of u


def _blackbody_ranges() -> list[tuple[float, float, Coefficients]]:
    """(lower bound, scale T, colours of u^-1, u^0, u^1, u^2, u^3) per range in u = t / T, T the range's upper
    bound, the fixed colours as u^0 alone. In u every coefficient is of order 0.01-10: MaterialX's OSL writes
    constants with six decimals, which would leave the raw t^3 coefficients (1e-13 to 1e-11) nothing."""
    zero = (0.0, 0.0, 0.0)
    ranges = [(float("-inf"), _BB_MIN, (zero, _BB_BELOW, zero, zero, zero))]
    for lo, hi, r, g, b in zip(_BB_FROM, (*_BB_FROM[1:], _BB_MAX), _BB_R, _BB_G, _BB_B, strict=True):
        ranges.append((lo, hi, ((r[0] / hi, g[0] / hi, 0.0), (r[2], g[2], b[3]), (r[1] * hi, g[1] * hi, b[2] * hi),
                                (0.0, 0.0, b[1] * hi ** 2), (0.0, 0.0, b[0] * hi ** 3))))
    ranges.append((_BB_MAX, _BB_MAX, (zero, _BB_ABOVE, zero, zero, zero)))
    return ranges


def blackbody(node: GNode) -> Expansion | None:
    g = Graph(node)
    t = g.input("Temperature", 1500.0)
    ranges = _blackbody_ranges()

    def pick(values: list, nodedef: str) -> Feed:
        """The value of t's range: one ifgreatereq per range where it changes."""
        cur: Feed = val(values[0])
        for (lo, _, _), value, before in zip(ranges[1:], values[1:], values, strict=False):
            if value != before:
                cur = g.add(nodedef, value1=t, value2=val(lo), in1=val(value), in2=cur)
        return cur

    def coefficient(power: int) -> Feed:
        return pick([coeffs[power] for _, _, coeffs in ranges], "ND_ifgreatereq_color3")

    # the fit on t clamped to its range (the fixed colours beyond have only a u^0 term: 1/u stays finite)
    tc = g.add("ND_clamp_float", **{"in": t, "low": val(_BB_MIN), "high": val(_BB_MAX)})
    u = g.add("ND_divide_float", in1=tc, in2=pick([hi for _, hi, _ in ranges], "ND_ifgreatereq_float"))
    inv = g.add("ND_divide_float", in1=val(1.0), in2=u)
    # Horner's scheme over u^1..u^3 (Cycles' order for blue), then u^0 and a / u
    poly = g.add("ND_multiply_color3FA", in1=coefficient(4), in2=u)
    for power in (3, 2):
        poly = g.add("ND_multiply_color3FA", in1=g.add("ND_add_color3", in1=poly, in2=coefficient(power)), in2=u)
    rgb = g.add("ND_add_color3", in1=g.add("ND_add_color3", in1=g.add("ND_multiply_color3FA", in1=coefficient(0),
                                                                       in2=inv), in2=coefficient(1)), in2=poly)
    return g.expansion({"Color": g.add("ND_max_color3FA", in1=rgb, in2=val(0.0))})


# -- Wavelength -----------------------------------------------------------------------------------------------
# CIE 1931 2-degree colour-matching functions (x, y, z) every 5 nm from 380 to 780 nm, as Cycles tabulates them.
_CIE = (
    (0.0014, 0.0000, 0.0065), (0.0022, 0.0001, 0.0105), (0.0042, 0.0001, 0.0201), (0.0076, 0.0002, 0.0362),
    (0.0143, 0.0004, 0.0679), (0.0232, 0.0006, 0.1102), (0.0435, 0.0012, 0.2074), (0.0776, 0.0022, 0.3713),
    (0.1344, 0.0040, 0.6456), (0.2148, 0.0073, 1.0391), (0.2839, 0.0116, 1.3856), (0.3285, 0.0168, 1.6230),
    (0.3483, 0.0230, 1.7471), (0.3481, 0.0298, 1.7826), (0.3362, 0.0380, 1.7721), (0.3187, 0.0480, 1.7441),
    (0.2908, 0.0600, 1.6692), (0.2511, 0.0739, 1.5281), (0.1954, 0.0910, 1.2876), (0.1421, 0.1126, 1.0419),
    (0.0956, 0.1390, 0.8130), (0.0580, 0.1693, 0.6162), (0.0320, 0.2080, 0.4652), (0.0147, 0.2586, 0.3533),
    (0.0049, 0.3230, 0.2720), (0.0024, 0.4073, 0.2123), (0.0093, 0.5030, 0.1582), (0.0291, 0.6082, 0.1117),
    (0.0633, 0.7100, 0.0782), (0.1096, 0.7932, 0.0573), (0.1655, 0.8620, 0.0422), (0.2257, 0.9149, 0.0298),
    (0.2904, 0.9540, 0.0203), (0.3597, 0.9803, 0.0134), (0.4334, 0.9950, 0.0087), (0.5121, 1.0000, 0.0057),
    (0.5945, 0.9950, 0.0039), (0.6784, 0.9786, 0.0027), (0.7621, 0.9520, 0.0021), (0.8425, 0.9154, 0.0018),
    (0.9163, 0.8700, 0.0017), (0.9786, 0.8163, 0.0014), (1.0263, 0.7570, 0.0011), (1.0567, 0.6949, 0.0010),
    (1.0622, 0.6310, 0.0008), (1.0456, 0.5668, 0.0006), (1.0026, 0.5030, 0.0003), (0.9384, 0.4412, 0.0002),
    (0.8544, 0.3810, 0.0002), (0.7514, 0.3210, 0.0001), (0.6424, 0.2650, 0.0000), (0.5419, 0.2170, 0.0000),
    (0.4479, 0.1750, 0.0000), (0.3608, 0.1382, 0.0000), (0.2835, 0.1070, 0.0000), (0.2187, 0.0816, 0.0000),
    (0.1649, 0.0610, 0.0000), (0.1212, 0.0446, 0.0000), (0.0874, 0.0320, 0.0000), (0.0636, 0.0232, 0.0000),
    (0.0468, 0.0170, 0.0000), (0.0329, 0.0119, 0.0000), (0.0227, 0.0082, 0.0000), (0.0158, 0.0057, 0.0000),
    (0.0114, 0.0041, 0.0000), (0.0081, 0.0029, 0.0000), (0.0058, 0.0021, 0.0000), (0.0041, 0.0015, 0.0000),
    (0.0029, 0.0010, 0.0000), (0.0020, 0.0007, 0.0000), (0.0014, 0.0005, 0.0000), (0.0010, 0.0004, 0.0000),
    (0.0007, 0.0002, 0.0000), (0.0005, 0.0002, 0.0000), (0.0003, 0.0001, 0.0000), (0.0002, 0.0001, 0.0000),
    (0.0002, 0.0001, 0.0000), (0.0001, 0.0000, 0.0000), (0.0001, 0.0000, 0.0000), (0.0001, 0.0000, 0.0000),
    (0.0000, 0.0000, 0.0000))
# XYZ -> Blender's default scene linear (Rec.709 primaries, D65), rows per channel: Blender 5.0-5.3's own
# conversion (mathutils.Color.from_xyz_d65_to_scene_linear); Cycles' Wavelength renders agree with the table
# through it within 2e-6 from 360 to 800 nm (bench/export_fidelity.py), so it is Cycles' xyz_to_r/g/b in the
# default configuration. Blender 4.5's configuration differs by up to 5e-4 per entry (1.6e-4 in the colour):
# the export sets the running Blender's with set_xyz_to_scene_linear.
XYZ_TO_RGB = ((3.2409704, -1.5373846, -0.4986115), (-0.9692435, 1.8759670, 0.0415547),
              (0.0556299, -0.2039765, 1.0569712))
_WAVELENGTH_SCALE = 1.0 / 2.52  # Cycles' empirical scale keeping every channel <= 1
_GROUP, _VECTOR = 4, "vector4"  # knots per clamp


def set_xyz_to_scene_linear(columns: Sequence[Sequence[float]]) -> None:
    """Use the running Blender's XYZ (D65) -> scene linear conversion: ``columns[j]`` is the scene linear
    colour of XYZ unit vector j (what mathutils.Color((1, 0, 0)).from_xyz_d65_to_scene_linear() gives for j = 0;
    table code can't read bpy, so the export passes it in)."""
    global XYZ_TO_RGB
    if len(columns) != 3 or any(len(c) != 3 for c in columns):
        raise ValueError(f"an XYZ -> scene linear conversion is three colours, not {columns!r}")
    XYZ_TO_RGB = tuple(tuple(float(columns[j][c]) for j in range(3)) for c in range(3))


def wavelength_table() -> list[tuple[float, float, float]]:
    """Cycles' RGB at each table entry, before its clamp to 0."""
    return [tuple(sum(m * c for m, c in zip(row, xyz, strict=True)) * _WAVELENGTH_SCALE for row in XYZ_TO_RGB)
            for xyz in _CIE]


def wavelength(node: GNode) -> Expansion | None:
    g = Graph(node)
    lam = g.input("Wavelength", 500.0)
    x = g.add("ND_divide_float", in1=g.add("ND_subtract_float", in1=lam, in2=val(380.0)), in2=val(5.0))
    rgb = wavelength_table()
    steps = [tuple(b - a for a, b in zip(rgb[i], rgb[i + 1], strict=True)) for i in range(len(rgb) - 1)]
    # RGB(x) = RGB_0 + sum_i d_i clamp(x - i, 0, 1), the first segment extended below 0 (to -1, where the result
    # turns black): _GROUP knots at a time, one clamp of a vector and one dot product per channel. Each clamp
    # stays in [0, 1] and the sums run in thousandths: MaterialX's OSL writes constants with six decimals, which
    # a sum of d_i * clamp(x, i, i + 1) (terms up to 80 d_i) would carry into 2e-4.
    xv = g.add(f"ND_convert_float_{_VECTOR}", **{"in": x})
    sums: list[Feed | None] = [None, None, None]
    for start in range(0, len(steps), _GROUP):
        knots = list(range(start, min(start + _GROUP, len(steps))))
        pad = [0.0] * (_GROUP - len(knots))  # a short last group: clamped to 0, weighed 0
        offsets = [float(i) for i in knots] + pad
        low = [-1.0 if i == 0 else 0.0 for i in knots] + pad
        local = g.add(f"ND_subtract_{_VECTOR}", in1=xv, in2=val(tuple(offsets)))
        clamped = g.add(f"ND_clamp_{_VECTOR}", **{"in": local, "low": val(tuple(low)),
                                                  "high": val(tuple([1.0] * len(knots) + pad))})
        for c in range(3):
            weights = tuple([1e3 * steps[i][c] for i in knots] + pad)
            if not any(weights):
                continue
            term = g.add(f"ND_dotproduct_{_VECTOR}", in1=clamped, in2=val(weights))
            sums[c] = term if sums[c] is None else g.add("ND_add_float", in1=sums[c], in2=term)
    channels = {f"in{c + 1}": (s if s is not None else val(0.0)) for c, s in enumerate(sums)}
    thousandths = g.add("ND_add_color3", in1=g.add("ND_combine3_color3", **channels),
                        in2=val(tuple(1e3 * c for c in rgb[0])))
    color = g.add("ND_multiply_color3FA", in1=thousandths, in2=val(1e-3))
    inside = g.add("ND_ifgreater_color3", value1=x, value2=val(-1.0), in1=color, in2=val((0.0, 0.0, 0.0)))
    return g.expansion({"Color": g.add("ND_max_color3FA", in1=inside, in2=val(0.0))})


# -- White Noise ----------------------------------------------------------------------------------------------
# Whole-cell moves: the colour's three channels read three unrelated cells, 4D moves the point by floor(W) cells.
_CHANNEL_SHIFT = ((0.0, 0.0, 0.0), (101.0, 37.0, 59.0), (211.0, 73.0, 131.0))
_W_CELLS = (17.0, 43.0, 71.0)


def white_noise(node: GNode) -> Expansion | None:
    dims = node.props.get("noise_dimensions", "3D")
    if dims not in ("1D", "2D", "3D", "4D"):
        return None
    g = Graph(node)
    # Unlinked, Cycles' White Noise reads the shading point's world position (not Generated coordinates)
    vector = g.input("Vector") if linked(node, "Vector") or dims == "1D" else g.add("ND_position_vector3",
                                                                                  space=val("world"))
    if dims in ("1D", "2D"):
        if dims == "1D":
            p = g.add("ND_combine2_vector2", in1=g.input("W", 0.0), in2=val(0.0))
        else:
            p = g.add("ND_convert_vector3_vector2", **{"in": vector})
        nodedef, point, mtype = "ND_cellnoise2d_float", "texcoord", "vector2"
    else:
        p = vector
        if dims == "4D":
            cells = g.add("ND_floor_float", **{"in": g.input("W", 0.0)})
            p = g.add("ND_add_vector3", in1=p, in2=g.add("ND_multiply_vector3FA", in1=val(_W_CELLS), in2=cells))
        nodedef, point, mtype = "ND_cellnoise3d_float", "position", "vector3"
    n = 2 if mtype == "vector2" else 3

    def cell(shift: tuple[float, ...]) -> Feed:
        at = p if not any(shift) else g.add(f"ND_add_{mtype}", in1=p, in2=val(shift[:n]))
        return g.add(nodedef, **{point: at})

    outputs: dict[str, Feed] = {}
    color = node.output("Color")
    if color is not None and color.from_kind:
        outputs["Color"] = g.add("ND_combine3_color3", **{f"in{i + 1}": cell(s) for i, s in
                                                          enumerate(_CHANNEL_SHIFT)})
    value = node.output("Value")
    if value is None or value.from_kind or not outputs:
        outputs["Value"] = cell(_CHANNEL_SHIFT[0])
    g.warnings.append(f"White Noise: MaterialX's cellnoise of the same input ({dims}) stands for Blender's hash of "
                      "the float bits of the point (bit operations MaterialX lacks): uniform on [0, 1) as Blender's "
                      f"but constant over unit cells of the input, pointwise within {WHITE_NOISE_BOUND:g}")
    return g.expansion(outputs)


SPECIAL = {"ShaderNodeBlackbody": blackbody, "ShaderNodeWavelength": wavelength,
           "ShaderNodeTexWhiteNoise": white_noise}
