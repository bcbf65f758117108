"""MaterialX's flake2d/flake3d as a native approximation: Voronoi flakes with MaterialX's coverage and GGX normals.

MaterialX's mx_flake (stdlib/genosl/lib/mx_flake.osl) scans the 27 cells around P / size; each cell holds, with
probability mx_flake_density_to_probability(coverage), a randomly rotated cube of half-width 1.5 / sqrt(3)
centred in the cell, and the point takes the highest-priority cube that contains it. A faithful port would be 27
rotations and cube tests (hundreds of nodes, each compiled by Eevee); this recipe keeps what the outputs mean:

* the flake of a point is its Voronoi F1 cell on P / size (3D; flake2d reads (u, v, 0) as MaterialX does), and
  it is present when one of the cell's random values is below clamp(coverage, 0, 1). The probability curve is
  MaterialX's fit of "fraction of points with a flake" to coverage (a Monte Carlo of mx_flake gave 0.21, 0.50,
  0.80 at coverage 0.2, 0.5, 0.8 in 3D; 0.22, 0.52, 0.82 on the z = 0 plane), so the fraction here is coverage;
* rand, presence (MaterialX's priority) and the two GGX samples are other random values of the cell (the
  Voronoi cell colour and White Noise of the cell's feature point), so id = floor(rand * (2^24 - 1)) as in
  MaterialX, and rand, presence, id are 0 and the normal is the base normal where there is no flake;
* the flake normal is MaterialX's GGX sample: tan(theta) = roughness^2 sqrt(xi1 / (1 - xi1)), phi = 2 pi xi0,
  normalize(T cos(phi) sin(theta) + B sin(phi) sin(theta) + N cos(theta)).

What differs: the flakes are Voronoi cells (convex polygons about one cell wide), not slices of overlapping
rotated cubes, and the values at a point are other random numbers than MaterialX's hash gives. Where cubes
overlap MaterialX keeps the highest priority, so its presence is the maximum of 1.1 to 1.9 uniform values
(coverage 0.2 to 0.8) and averages above 0.5; here it is one uniform value. FLAKE_STATS holds what
tests/bpy/test_map_flake.py measured against MaterialX's OSL rendered in Cycles. 30 nodes (29 for flake3d), no
per-cell loop: Eevee compiles it like any small texture group.
"""

from __future__ import annotations

import math as pymath

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, port_types, register
from ..recipe_builder import RecipeBuilder
from ..surface_exprs import I

FAMILY = "flake"
ID_SCALE = 16777215.0  # 2^24 - 1, MaterialX's id = (int)(rand * 16777215)
# Measured by tests/bpy/test_map_flake.py on 48 x 48 pixels (about 2,300 flakes of size 0.01), this recipe vs
# MaterialX's OSL rendered in Cycles (flake2d; flake3d on the plane gives the same numbers).
FLAKE_STATS = ("pixels with a flake 0.21/0.49/0.77 vs MaterialX's 0.21/0.51/0.82 at coverage 0.2/0.5/0.8; rand on "
               "flakes mean 0.47-0.49 vs 0.51-0.52, variance 0.082-0.085 on both sides; presence mean 0.50 vs "
               "0.50-0.62; mean flake normal angle 0.93/12.5/34.9 degrees vs 1.00/12.5/35.0 at roughness "
               "0.1/0.4/0.8; no flake: 0 and the base normal on both")
FLAKE_NOTE = ("Voronoi cells on position / size as flakes, present with MaterialX's coverage probability, GGX flake "
              "normals from MaterialX's formula on the cell's random values; other flake shapes and random values "
              f"than MaterialX's (measured: {FLAKE_STATS})")


def _flake(dims: int):
    def pick(nd: NodeDef) -> Recipe | None:
        outs = port_types(nd)[1]
        if set(outs) != {"id", "rand", "presence", "flakenormal"}:
            return None
        return _flake_recipe(nd, dims)

    return pick


def _flake_recipe(nd: NodeDef, dims: int) -> Recipe:
    b = RecipeBuilder(nd, input_defaults=False)
    point = I("texcoord" if dims == 2 else "position")
    if dims == 2:  # MaterialX's flake2d is flake3d at (u, v, 0); a vector2 socket's z is already 0
        point = b.vmath("MULTIPLY", point, (1.0, 1.0, 0.0))
    scaled = b.vmath("DIVIDE", point, I("size"))
    voronoi = b.node("ShaderNodeTexVoronoi", {"voronoi_dimensions": "3D", "feature": "F1", "distance": "EUCLIDEAN",
                                              "normalize": False}, {"Scale": 1.0, "Randomness": 1.0}, Vector=scaled)
    cell = b.node("ShaderNodeSeparateColor", {"mode": "RGB"}, Color=(voronoi, "Color"))
    more = b.node("ShaderNodeTexWhiteNoise", {"noise_dimensions": "3D"}, Vector=(voronoi, "Position"))
    extra = b.node("ShaderNodeSeparateColor", {"mode": "RGB"}, Color=(more, "Color"))
    xi0, xi1, gate = (cell, "Red"), (cell, "Green"), (cell, "Blue")
    rand, priority = (extra, "Red"), (extra, "Green")
    coverage = (b.node("ShaderNodeClamp", {"clamp_type": "MINMAX"}, {"Min": 0.0, "Max": 1.0}, Value=I("coverage")),
                "Result")
    present = b.math("LESS_THAN", gate, coverage)
    # GGX: tan(theta) = r^2 sqrt(xi1 / (1 - xi1)); cos(theta) = (1 + tan^2)^-1/2, sin(theta) = tan * cos.
    tan = b.math("MULTIPLY", b.math("SQRT", b.math("DIVIDE", xi1, b.math("SUBTRACT", 1.0, xi1))),
                 b.math("MULTIPLY", I("roughness"), I("roughness")))
    cos_t = b.math("POWER", b.math("MULTIPLY_ADD", tan, tan, 1.0), -0.5)
    sin_t = b.math("MULTIPLY", tan, cos_t)
    phi = b.math("MULTIPLY", xi0, 2.0 * pymath.pi)
    along_t = b.math("MULTIPLY", b.math("COSINE", phi), sin_t)
    along_b = b.math("MULTIPLY", b.math("SINE", phi), sin_t)
    tilted = b.vmath("MULTIPLY_ADD", I("bitangent"), along_b, b.vmath("SCALE", I("tangent"), Scale=along_t))
    flake_n = b.vmath("NORMALIZE", b.vmath("MULTIPLY_ADD", I("normal"), cos_t, tilted))
    normal = b.mix("vector3", present, I("normal"), flake_n)
    rand_out = b.math("MULTIPLY", present, rand)
    ident = b.math("FLOOR", b.math("MULTIPLY", rand_out, ID_SCALE))
    presence = b.math("MULTIPLY", present, priority)
    return b.recipe({"id": ident, "rand": rand_out, "presence": presence, "flakenormal": normal}, exact=False,
                    note=FLAKE_NOTE)


def register_family() -> None:
    register(
        Entry("flake2d", _flake(2), family=FAMILY, doc="Voronoi flakes on (u, v, 0) / size, GGX normals, approximate"),
        Entry("flake3d", _flake(3), family=FAMILY, doc="Voronoi flakes on position / size, GGX normals, approximate"),
    )
