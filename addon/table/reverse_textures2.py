"""Brick and Voronoi Textures as graphs of stdlib MaterialX nodes (reverse_textures.py joins SPECIAL and PROPS_READ
here to its own; exp/natives.py reads LOST):

- Brick Texture (Vector linked, as the other textures): Cycles' svm_brick step for step: the row
  floor(y / Row Height), the squash and offset of every n-th row (offset and squash frequency), the brick
  floor((x + offset) / width), the distance to the nearest brick edge, and the mortar mask from it (Mortar
  Size, Mortar Smooth through smoothstep, which is Blender's 3t^2 - 2t^3 on [0, 1)). Fac (the mortar mask) is
  exact. The per-brick tint is Blender's integer hash of (row, brick), made of bit operations MaterialX's
  standard library lacks: exact where Bias >= 1 or <= -1 (the tint saturates) or Color 1 = Color 2; otherwise
  the tint is MaterialX's cellnoise of (brick, row), uniform on [0, 1) as Blender's is, so the brick colour
  differs from Blender's by up to |Color 2 - Color 1| (the stated bound, per node) and the mortar is exact.
- Voronoi Texture, 2D and 3D, Detail 0 (Vector linked): MaterialX's worleynoise with jitter = Randomness. Both
  place one random point per unit cell, uniformly at Randomness 1, but hash the cell differently (Blender the
  float bits of the cell's corner, MaterialX its integer coordinates), so the pattern is the same kind, not the
  same cells: pointwise the distance differs by up to VORONOI_BOUND (measured). F1 and F2 (Euclidean) are
  worleynoise's own; Smooth F1 is written as F1 and Distance to Edge as (F2 - F1) / 2 (the distance to the two
  nearest points' bisector on the line between them, a lower bound elsewhere), within the same bound. Color:
  worleynoise's per-cell value (style 1), as random as Blender's and as different. Lost, with the reason
  ``voronoi_lost`` gives (reverse_nodes2.lost_reason asks it): N-Sphere Radius and the Position output (no cell
  positions), the Manhattan, Chebyshev and Minkowski metrics (worleynoise is Euclidean only), 1D and 4D, Detail
  above 0 (one octave), Vector unlinked.
- White Noise: reverse_textures3.py.
"""

from __future__ import annotations

from ..exp.records import GNode
from .reverse_graph import Graph
from .reverse_nodes import Expansion, Feed, linked, sock, triple, val, value_of

VORONOI_BOUND = 1.0  # |Blender - MaterialX| of the distance, pointwise: measured max 0.75 (F1, 3D)
PROPS_READ = frozenset({"offset", "offset_frequency", "squash", "squash_frequency", "feature", "distance",
                        "voronoi_dimensions"})
# Native node types with no MaterialX form whatever their settings, and why (none left: White Noise has its
# approximation in reverse_textures3.py; reasons that depend on settings come from reverse_nodes2.lost_reason).
LOST: dict[str, str] = {}


def _point(g: Graph, node: GNode) -> Feed:
    p: Feed = sock("Vector")
    if linked(node, "Scale") or float(value_of(node, "Scale", 5.0)) != 1.0:
        p = g.add("ND_multiply_vector3FA", in1=p, in2=g.input("Scale", 5.0))
    return p


def _every(g: Graph, row: Feed, freq: int, hit: Feed, miss: Feed) -> Feed:
    """``hit`` on every ``freq``-th row (row mod freq == 0, for negative rows too), else ``miss``."""
    return g.add("ND_ifequal_float", value1=g.add("ND_modulo_float", in1=row, in2=val(float(freq))),
                 value2=val(0.0), in1=hit, in2=miss)


def brick(node: GNode) -> Expansion | None:
    if not linked(node, "Vector"):
        return None
    g = Graph(node)
    sep = g.add("ND_separate3_vector3", **{"in": _point(g, node)})
    x, y = Feed("part", sep.ref, "outx"), Feed("part", sep.ref, "outy")
    width, height = g.input("Brick Width", 0.5), g.input("Row Height", 0.25)
    row = g.add("ND_floor_float", **{"in": g.add("ND_divide_float", in1=y, in2=height)})
    offset_freq = int(node.props.get("offset_frequency", 2))
    squash_freq = int(node.props.get("squash_frequency", 2))
    offset: Feed = val(0.0)
    if offset_freq and squash_freq:
        squash = float(node.props.get("squash", 1.0))
        if squash != 1.0:
            width = g.add("ND_multiply_float", in1=width, in2=_every(g, row, squash_freq, val(squash), val(1.0)))
        amount = float(node.props.get("offset", 0.5))
        if amount:
            offset = _every(g, row, offset_freq, g.add("ND_multiply_float", in1=width, in2=val(amount)), val(0.0))
    shifted = g.add("ND_add_float", in1=x, in2=offset)
    column = g.add("ND_floor_float", **{"in": g.add("ND_divide_float", in1=shifted, in2=width)})
    bx = g.add("ND_subtract_float", in1=shifted, in2=g.add("ND_multiply_float", in1=width, in2=column))
    by = g.add("ND_subtract_float", in1=y, in2=g.add("ND_multiply_float", in1=height, in2=row))
    edge = g.add("ND_min_float", in1=g.add("ND_min_float", in1=bx, in2=by), in2=g.add(
        "ND_min_float", in1=g.add("ND_subtract_float", in1=width, in2=bx), in2=g.add("ND_subtract_float", in1=height,
                                                                                      in2=by)))
    size = g.input("Mortar Size", 0.02)
    # Cycles: 0 beyond the mortar, else smoothstep of 1 - edge / size over [0, Mortar Smooth] (1 past it)
    inside = g.add("ND_smoothstep_float", **{"in": g.add("ND_subtract_float", in1=val(1.0), in2=g.add(
        "ND_divide_float", in1=edge, in2=size)), "low": val(0.0), "high": g.input("Mortar Smooth", 0.1)})
    fac = g.add("ND_ifgreatereq_float", value1=edge, value2=size, in1=val(0.0), in2=inside)
    outputs: dict[str, Feed] = {}
    color_out = node.output("Color")
    if color_out is None or color_out.from_kind:
        outputs["Color"] = g.add("ND_mix_color3", fg=g.input("Mortar", (0.0, 0.0, 0.0)), bg=_bricks(g, node, row,
                                                                                                  column), mix=fac)
    fac_out = node.output("Fac")
    if fac_out is not None and fac_out.from_kind:
        outputs["Fac"] = fac
    return g.expansion(outputs)


def _bricks(g: Graph, node: GNode, row: Feed, column: Feed) -> Feed:
    """The brick colour: Color 1 to Color 2 by the tint, clamp(hash(row, brick) + Bias) in Blender."""
    c1, c2 = g.input("Color1", (0.8,) * 3), g.input("Color2", (0.2,) * 3)
    bias = g.input("Bias", 0.0)
    if bias.kind == "value" and abs(float(bias.value)) >= 1.0:
        return c2 if float(bias.value) > 0 else c1  # the tint saturates: exact
    if c1.kind == "value" and c2.kind == "value" and c1.value == c2.value:
        return c1
    if c1.kind == "value" and c2.kind == "value":
        bound = f"{max(abs(a - b) for a, b in zip(triple(c1.value), triple(c2.value), strict=True)):.3g}"
    else:
        bound = "|Color 2 - Color 1|"
    g.warnings.append(f"Brick Texture: the per-brick tint is MaterialX's cellnoise, not Blender's hash (bit "
                      f"operations): brick colours within {bound} of Blender's, the mortar exact")
    cell = g.add("ND_cellnoise2d_float", texcoord=g.add("ND_combine2_vector2", in1=column, in2=row))
    tint = g.add("ND_clamp_float", **{"in": g.add("ND_add_float", in1=cell, in2=bias)})
    return g.add("ND_mix_color3", fg=c2, bg=c1, mix=tint)


# Voronoi features worleynoise gives (F1 and F2 directly; Smooth F1 as F1; Distance to Edge as (F2 - F1) / 2,
# the distance to the bisector of the two nearest points where the point lies on the line between them, a lower
# bound elsewhere), and why the others can't be said (voronoi_lost).
_FEATURES = ("F1", "F2", "SMOOTH_F1", "DISTANCE_TO_EDGE")
_NO_POINTS = "MaterialX's worleynoise gives distances and a per-cell value, not the positions of the cells' points"
_FEATURE_LOST = {"N_SPHERE_RADIUS": f"the N-Sphere Radius needs the distance between two cells' points: {_NO_POINTS}"}
VORONOI_LOST_OUTPUTS = {"Position": _NO_POINTS, "W": "MaterialX's worleynoise is 2D or 3D only (no 1D or 4D W)",
                        "Radius": _FEATURE_LOST["N_SPHERE_RADIUS"]}


def voronoi_lost(node: GNode) -> str | None:
    """Why a Voronoi Texture has no MaterialX form with these settings (None: it has one, or not one of these)."""
    dims = node.props.get("voronoi_dimensions", "3D")
    feature = node.props.get("feature", "F1")
    metric = node.props.get("distance", "EUCLIDEAN")
    if dims not in ("2D", "3D"):
        return f"{dims} Voronoi: MaterialX's worleynoise is 2D or 3D only"
    if feature in _FEATURE_LOST:
        return _FEATURE_LOST[feature]
    if metric != "EUCLIDEAN" and feature != "DISTANCE_TO_EDGE":
        return (f"the {metric.title()} metric: MaterialX's worleynoise measures Euclidean distances only (no "
                "metric input)")
    if linked(node, "Detail") or float(value_of(node, "Detail", 0.0)) != 0.0:
        return "Detail above 0 (Blender's fractal Voronoi): MaterialX's worleynoise has a single octave"
    if not linked(node, "Vector"):
        return ("the Vector input is unlinked: Blender reads Generated coordinates, which MaterialX has no node for "
                "(written as object-space position only with the texture space of an object using the material)")
    used = [o.identifier for o in node.outputs if o.from_kind]
    lost = [o for o in used if o in VORONOI_LOST_OUTPUTS]
    if lost and len(lost) == len(used):
        return "; ".join(f"'{o}': {VORONOI_LOST_OUTPUTS[o]}" for o in lost)
    return None


def voronoi(node: GNode) -> Expansion | None:
    dims = node.props.get("voronoi_dimensions", "3D")
    feature = node.props.get("feature", "F1")
    if feature not in _FEATURES or voronoi_lost(node) is not None:
        return None
    g = Graph(node)
    p = _point(g, node)
    nd, point = "ND_worleynoise3d", "position"
    if dims == "2D":
        p, nd, point = g.add("ND_convert_vector3_vector2", **{"in": p}), "ND_worleynoise2d", "texcoord"
    jitter = g.input("Randomness", 1.0)
    if jitter.kind == "value":
        jitter = val(min(max(float(jitter.value), 0.0), 1.0))  # Blender clamps Randomness to [0, 1]
    outputs: dict[str, Feed] = {}
    for ident in ("Distance", "Color"):
        o = node.output(ident)
        if o is None or not o.from_kind:
            continue
        if ident == "Distance":
            both = g.add(f"{nd}_vector2", **{point: p, "jitter": jitter, "style": val(0)})
            first = g.add("ND_extract_vector2", **{"in": both, "index": val(0 if feature != "F2" else 1)})
            if feature == "DISTANCE_TO_EDGE":
                second = g.add("ND_extract_vector2", **{"in": both, "index": val(1)})
                first = g.add("ND_multiply_float", in1=g.add("ND_subtract_float", in1=second, in2=first),
                              in2=val(0.5))
            outputs[ident] = first
        elif feature != "DISTANCE_TO_EDGE":  # Blender's Distance to Edge has no colour
            cells = g.add(f"{nd}_vector3", **{point: p, "jitter": jitter, "style": val(1)})
            outputs[ident] = g.add("ND_convert_vector3_color3", **{"in": cells})
    if not outputs:
        return None
    what = {"SMOOTH_F1": "Smooth F1 as F1 (no smoothing), ", "DISTANCE_TO_EDGE":
            "Distance to Edge as (F2 - F1) / 2, "}.get(feature, "")
    g.warnings.append(f"Voronoi Texture: MaterialX's worleynoise, {what}the same kind of pattern from other random "
                      f"cells (pointwise within {VORONOI_BOUND:g} of Blender's distance; colours as different)")
    return g.expansion(outputs)


SPECIAL = {"ShaderNodeTexBrick": brick, "ShaderNodeTexVoronoi": voronoi}
