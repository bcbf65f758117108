"""hextiledimage and hextilednormalmap: MaterialX's hex tiling (Mikkelsen's "Practical Real-Time Hex-Tiling") in
native nodes.

The standard library implements it in code (genosl/genglsl mx_hextile, no nodegraph), yet every step is
arithmetic Blender's Math and Vector Math nodes have: the texcoord, scaled by 2 sqrt(3), is skewed onto a
triangle grid; the fractional part gives the three barycentric tile weights and the floor the three hexagon
vertices; each vertex's hash (floor-based, no bit operations: MaterialX's ``mx_hextile_hash``) picks its
rotation, scale and offset, and the image is read three times, once per tile, at the texcoord turned, scaled and
shifted about that tile's centre. The three colours are blended by weights that favour bright texels
(``falloffcontrast``: mix(1, luminance, contrast)) and sharpen with ``pow(weight, 7)``; ``falloff`` bends them
with Schlick's gain. All three Image Texture nodes get the file, colour space and periodic wrap from the image
hook. The normal map decodes each tile's texel on the tangent frame turned by the tile's rotation (Vector Rotate
about the normal, then Gram-Schmidt) and blends the three normals by their surface gradients, with the weights
of luminance 1. The steps follow MaterialX's OSL operation for operation, in its order, so float32 rounding
matches: tests/bpy/test_map_hextile.py measures 2.7e-6 (colour and alpha) and 2.7e-5 (normal) against it.

What differs is only how an image is filtered between texels: Blender's Linear interpolation here, the OSL
reference's texture() filter there (bench/fidelity.py measures the recipe against MaterialX's OSL; the figures
are in fidelity/known_differences.md). A missing or empty file renders ``default``, as MaterialX does.
"""

from __future__ import annotations

import math as pymath

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, SocketRef, port_types, register
from ..recipe_builder import Operand, RecipeBuilder
from ..surface_exprs import I
from ..types import companion
from .texture import IMAGE_HOOK

_SQRT3_2 = pymath.sqrt(3.0) * 2.0
_SKEW = -0.57735027  # -tan(30 degrees), as MaterialX writes it
_STRETCH = 1.15470054  # 2 tan(30 degrees)
_SEED = 0.12345  # MaterialX's offset of the hash's input ("to avoid some zeros")


def _mix(b: RecipeBuilder, a: Operand, c: Operand, t: Operand) -> SocketRef:
    """OSL's mix(a, c, t), unclamped."""
    return b.mix("float", t, a, c)


def _hash(b: RecipeBuilder, ix: SocketRef, iy: SocketRef) -> tuple[SocketRef, SocketRef]:
    """mx_hextile_hash(vertex + 0.12345): two pseudo-random numbers in [0, 1) per hexagon vertex."""
    px, py = b.math("ADD", ix, _SEED), b.math("ADD", iy, _SEED)
    a = b.math("FRACT", b.math("MULTIPLY", px, 0.1031))
    c = b.math("FRACT", b.math("MULTIPLY", py, 0.1030))
    e = b.math("FRACT", b.math("MULTIPLY", px, 0.0973))
    d = b.vmath("DOT_PRODUCT", b.combine([a, c, e]),
                b.vmath("ADD", b.combine([c, e, a]), (33.33, 33.33, 33.33)), output="Value")
    a, c, e = b.math("ADD", a, d), b.math("ADD", c, d), b.math("ADD", e, d)
    return (b.math("FRACT", b.math("MULTIPLY", b.math("ADD", a, c), e)),
            b.math("FRACT", b.math("MULTIPLY", b.math("ADD", a, e), c)))


def _tile(b: RecipeBuilder, coord: tuple[SocketRef, SocketRef], vertex: tuple[SocketRef, SocketRef],
          ranges: dict[str, tuple[SocketRef, SocketRef]], key: str) -> tuple[str, SocketRef]:
    """One tile: its vertex's random rotation, scale and offset applied about its centre; the Image Texture
    node (keyed ``key``) reading the image there, and the tile's rotation (radians)."""
    ix, iy = vertex
    cx = b.math("DIVIDE", b.math("ADD", ix, b.math("MULTIPLY", iy, 0.5)), _SQRT3_2)
    cy = b.math("DIVIDE", b.math("DIVIDE", iy, _STRETCH), _SQRT3_2)
    rx, ry = _hash(b, ix, iy)
    (r0, r1), (s0, s1), (o0, o1) = ranges["rotation"], ranges["scale"], ranges["offset"]
    angle = _mix(b, r0, r1, b.math("MULTIPLY", rx, I("rotation")))
    scale = _mix(b, 1.0, _mix(b, s0, s1, ry), I("scale"))
    ox = _mix(b, o0, o1, b.math("MULTIPLY", rx, I("offset")))
    oy = _mix(b, o0, o1, b.math("MULTIPLY", ry, I("offset")))
    dx, dy = b.math("SUBTRACT", coord[0], cx), b.math("SUBTRACT", coord[1], cy)
    cos, sin = b.math("COSINE", angle), b.math("SINE", angle)
    turned_x = b.math("SUBTRACT", b.math("MULTIPLY", dx, cos), b.math("MULTIPLY", dy, sin))
    turned_y = b.math("ADD", b.math("MULTIPLY", dx, sin), b.math("MULTIPLY", dy, cos))
    u = b.math("ADD", b.math("ADD", b.math("DIVIDE", turned_x, scale), cx), ox)
    v = b.math("ADD", b.math("ADD", b.math("DIVIDE", turned_y, scale), cy), oy)
    return b.node("ShaderNodeTexImage", key=key, Vector=b.combine([u, v, 0.0])), angle


def _gain(b: RecipeBuilder, x: SocketRef, r: SocketRef) -> SocketRef:
    """mx_schlick_gain(x, r), r already clamped to [0.001, 0.999]. At r = 0.5 it is x exactly (MaterialX skips
    it there; the nodes needn't)."""
    a = b.math("MULTIPLY", b.math("SUBTRACT", b.math("DIVIDE", 1.0, r), 2.0),
               b.math("SUBTRACT", 1.0, b.math("MULTIPLY", 2.0, x)))
    low = b.math("DIVIDE", x, b.math("ADD", a, 1.0))
    high = b.math("DIVIDE", b.math("SUBTRACT", a, x), b.math("SUBTRACT", a, 1.0))
    return _mix(b, high, low, b.math("LESS_THAN", x, 0.5))


def _normalised(b: RecipeBuilder, w: list[SocketRef]) -> list[SocketRef]:
    total = b.math("ADD", b.math("ADD", w[0], w[1]), w[2])
    return [b.math("DIVIDE", x, total) for x in w]


def _blend_weights(b: RecipeBuilder, luma: list[Operand], tiles: list[SocketRef], r: SocketRef) -> list[SocketRef]:
    """mx_hextile_compute_blend_weights: luma * tile^7, normalised, through the gain, normalised again."""
    w = _normalised(b, [b.math("MULTIPLY", lum, b.math("POWER", t, 7.0)) for lum, t in zip(luma, tiles, strict=True)])
    return _normalised(b, [_gain(b, x, r) for x in w])


def _tiles(b: RecipeBuilder) -> tuple[list[tuple[str, SocketRef]], list[SocketRef], SocketRef]:
    """mx_hextile_coord and the three lookups: [(Image Texture key, rotation)] per tile, the three barycentric
    tile weights, and ``falloff`` clamped as Schlick's gain wants it."""
    coord = b.vmath("MULTIPLY", I("texcoord"), I("tiling"))
    cx, cy, _ = b.separate(coord, 3)
    sx, sy, _ = b.separate(b.vmath("SCALE", coord, Scale=_SQRT3_2), 3)
    skewed = b.combine([b.math("ADD", sx, b.math("MULTIPLY", sy, _SKEW)), b.math("MULTIPLY", sy, _STRETCH), 0.0])
    fx, fy, _ = b.separate(b.vmath("FRACTION", skewed), 3)
    bx, by, _ = b.separate(b.vmath("FLOOR", skewed), 3)
    fz = b.math("SUBTRACT", b.math("SUBTRACT", 1.0, fx), fy)
    s = b.math("SUBTRACT", 1.0, b.math("GREATER_THAN", fz, 0.0))  # step(0, -fz)
    s2 = b.math("SUBTRACT", b.math("MULTIPLY", 2.0, s), 1.0)
    weights = [b.math("MULTIPLY", b.math("MULTIPLY", fz, -1.0), s2), b.math("SUBTRACT", s, b.math("MULTIPLY", fy, s2)),
               b.math("SUBTRACT", s, b.math("MULTIPLY", fx, s2))]
    ns = b.math("SUBTRACT", 1.0, s)
    xs, ys, xn, yn = b.math("ADD", bx, s), b.math("ADD", by, s), b.math("ADD", bx, ns), b.math("ADD", by, ns)
    ranges = {}
    for name in ("rotation", "scale", "offset"):
        lo, hi, _ = b.separate(I(f"{name}range"), 3)
        ranges[name] = (b.math("RADIANS", lo), b.math("RADIANS", hi)) if name == "rotation" else (lo, hi)
    tiles = [_tile(b, (cx, cy), vertex, ranges, f"tex{i}") for i, vertex in enumerate(((xs, ys), (xs, yn), (xn, ys)))]
    return tiles, weights, b.math("MINIMUM", b.math("MAXIMUM", I("falloff"), 0.001), 0.999)


def _hextiledimage(nd: NodeDef) -> Recipe | None:
    out = port_types(nd)[1].get("out")
    if out not in ("color3", "color4"):
        return None
    b = RecipeBuilder(nd, input_defaults=False)
    tiles, weights, r = _tiles(b)
    keys = [key for key, _angle in tiles]
    contrast = I("falloffcontrast")
    luma = [_mix(b, 1.0, b.vmath("DOT_PRODUCT", (k, "Color"), I("lumacoeffs"), output="Value"), contrast)
            for k in keys]
    w = _blend_weights(b, luma, weights, r)
    rgb = b.vmath("ADD", b.vmath("ADD", b.vmath("SCALE", (keys[0], "Color"), Scale=w[0]),
                                 b.vmath("SCALE", (keys[1], "Color"), Scale=w[1])),
                  b.vmath("SCALE", (keys[2], "Color"), Scale=w[2]))
    outputs: dict[str, SocketRef] = {"out": rgb}
    if out == "color4":
        aw = _blend_weights(b, [1.0, 1.0, 1.0], weights, r)
        alpha = [b.math("MULTIPLY", x, (k, "Alpha")) for x, k in zip(aw, keys, strict=True)]
        outputs[companion("out")] = b.math("ADD", b.math("ADD", alpha[0], alpha[1]), alpha[2])
    return b.recipe(outputs, hook=IMAGE_HOOK)


def _turned(b: RecipeBuilder, axis: str, angle: SocketRef) -> SocketRef:
    """The tangent or bitangent turned about the normal by the tile's rotation, times ``strength``."""
    key = b.node("ShaderNodeVectorRotate", {"rotation_type": "AXIS_ANGLE"}, Vector=I(axis), Axis=I("normal"),
                 Angle=angle)
    return b.vmath("SCALE", (key, "Vector"), Scale=I("strength"))


def _tile_normal(b: RecipeBuilder, key: str, angle: SocketRef) -> SocketRef:
    """One tile's normal: the texel decoded (green flipped on request) on the tangent frame turned about the
    normal by the tile's rotation and made orthonormal (Gram-Schmidt), as MaterialX's OSL does."""
    nx, ny, nz = b.separate((key, "Color"), 3)
    ny = _mix(b, ny, b.math("SUBTRACT", 1.0, ny), I("flip_g"))
    nx, ny, nz = (b.math("SUBTRACT", b.math("MULTIPLY", 2.0, c), 1.0) for c in (nx, ny, nz))
    n = I("normal")
    ti, bi = _turned(b, "tangent", angle), _turned(b, "bitangent", angle)

    def along_n(v: SocketRef) -> SocketRef:
        return b.vmath("SCALE", n, Scale=b.vmath("DOT_PRODUCT", v, n, output="Value"))

    tn = b.vmath("NORMALIZE", b.vmath("SUBTRACT", ti, along_n(ti)))
    bn = b.vmath("NORMALIZE", b.vmath("SUBTRACT", b.vmath("SUBTRACT", bi, along_n(bi)),
                                      b.vmath("SCALE", tn, Scale=b.vmath("DOT_PRODUCT", bi, tn, output="Value"))))
    mixed = b.vmath("ADD", b.vmath("ADD", b.vmath("SCALE", tn, Scale=nx), b.vmath("SCALE", bn, Scale=ny)),
                    b.vmath("SCALE", n, Scale=nz))
    return b.vmath("NORMALIZE", mixed)


def _gradient(b: RecipeBuilder, normal: SocketRef, weight: SocketRef) -> SocketRef:
    """mx_normals_to_gradient(N, normal) times the weight clamped to [0, 1]."""
    n = I("normal")
    d = b.vmath("DOT_PRODUCT", n, normal, output="Value")
    g = b.vmath("SCALE", b.vmath("SUBTRACT", b.vmath("SCALE", n, Scale=d), normal),
                Scale=b.math("DIVIDE", 1.0, b.math("MAXIMUM", b.math("ABSOLUTE", d), 1e-8)))
    return b.vmath("SCALE", g, Scale=b.math("MINIMUM", b.math("MAXIMUM", weight, 0.0), 1.0))


def _hextilednormalmap(nd: NodeDef) -> Recipe | None:
    """The three tiles' normals blended by their surface gradients (mx_gradient_blend_3_normals), weighted as
    the image's alpha is (luminance plays no part)."""
    if port_types(nd)[1].get("out") != "vector3":
        return None
    b = RecipeBuilder(nd, input_defaults=False)
    tiles, weights, r = _tiles(b)
    w = _blend_weights(b, [1.0, 1.0, 1.0], weights, r)
    grads = [_gradient(b, _tile_normal(b, key, angle), x) for (key, angle), x in zip(tiles, w, strict=True)]
    total = b.vmath("ADD", b.vmath("ADD", grads[0], grads[1]), grads[2])
    return b.recipe({"out": b.vmath("NORMALIZE", b.vmath("SUBTRACT", I("normal"), total))}, hook=IMAGE_HOOK)


def register_family() -> None:
    register(Entry("hextiledimage", _hextiledimage, family="texture",
                   doc="three Image Texture nodes on MaterialX's hex tiles, blended in Math nodes"),
             Entry("hextilednormalmap", _hextilednormalmap, family="texture",
                   doc="three normal-map lookups on the hex tiles, blended by their surface gradients"))
