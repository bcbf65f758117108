"""MaterialX's noises as Blender textures: noise2d/3d, fractal2d/3d, cellnoise2d/3d, worleynoise2d/3d.

Blender's Noise Texture is OSL's Perlin noise, as MaterialX's is (mtlx_core/noise.py has MaterialX's functions):
with Dimensions 2D (x, y) or 3D, type fBm, Distortion 0, Normalize off and Scale 1 its Fac is MaterialX's float
noise, and with Detail = octaves - 1, Roughness = diminish and Lacunarity = lacunarity its Fac is MaterialX's
fBm (tests/bpy/test_map_noise.py measures every recipe against the core's port, per pixel; bench/fidelity.py gave
at most 3e-7 against MaterialX's own OSL for the exact ones). So these are exact:

* noise2d/noise3d float: Fac * amplitude + pivot;
* fractal2d/fractal3d float, and vector2 (MaterialX's 2nd channel is the float fBm at p + (19, 193[, 17])).

The rest is approximate, as each recipe's note says, with the error measured there:

* vector2/vector3/color3 noise and vector3/color3 fractal: the first channel is exact (MaterialX's vector noise
  takes the low byte of the same hash the float noise uses); MaterialX's 2nd and 3rd channels come from other
  bits of that hash, which Blender doesn't compute, so they are Blender's own second and third Perlin channels
  (noise at random offsets): the same distribution, other values.
* cellnoise2d/3d: White Noise of the cell (floor of the point). Same distribution (uniform in [0, 1], constant
  per unit cell); MaterialX hashes the integer cell, White Noise the float bits, so the values differ.
* worleynoise2d/3d float and vector2: Voronoi F1 (and F2), Euclidean, Randomness = jitter, on the point moved by
  (jitter - 1) / 2, which puts Blender's feature points in the same box per cell as MaterialX's (MaterialX
  jitters about the cell centre, Blender from its corner): the same distribution of distances, other points.
  Style 1 (solid cells) is the Voronoi cell colour. Blender clamps Randomness to [0, 1].

* worleynoise2d/3d vector3: Blender's Voronoi has no third-nearest distance, so MaterialX's 3x3(x3) cell search
  is built in nodes (_worley_search has its cost and measured error).

The color4/vector4 variants are built in channel4.py: these 3-channel recipes, and the float one at MaterialX's
offset for the 4th channel (exact, on the companion socket of types.py).

fBm: Detail is the octave count minus one; a count of 0 or less gives 0, as MaterialX's loop does. Blender clamps
Detail to [0, 15], so more than 16 octaves are cut at 16. Lacunarity 2 (any power of two) is exact; for others
Blender scales the point by l^i where MaterialX multiplies it by l i times, a float32 rounding of the point whose
effect grows with |p| l^(octaves - 1): measured max |diff| 3e-5 over |p| <= 20 with 6 octaves (l = 1.7, 2.9, 3.3),
3e-3 at |p| ~ 200 (the vector2's second channel, read at p + 193).

Every noise: Blender's Perlin noise repeats every 100000 units (its guard against float precision loss; measured:
noise at x = 100000.3 is noise at x = 0.3), so points beyond that (for fBm, p times l^(octaves - 1)) differ;
MaterialX's float32 noise has lost most of its precision there too.
"""

from __future__ import annotations

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Entry, Recipe, bnode, math, mix, port_types, recipe, register, vmath
from ..recipe_builder import RecipeBuilder
from ..surface_exprs import I

FAMILY = "noise"
# MaterialX's offsets of the 2nd fBm channel (mtlx_core/noise.py FRACTAL_OFFSET), as vector socket values.
_FRACTAL_OFFSET = {2: (19.0, 193.0, 0.0), 3: (19.0, 193.0, 17.0)}
# Bounds of the approximate recipes, stated in their notes and asserted by tests/bpy/test_map_noise.py; the
# measured maxima are over 1024 points spread across ~400 cells (32 x 32 pixels).
NOISE_BOUND = 2.0  # per unit amplitude (and fBm octave weight): Perlin values lie in about [-1, 1]
CELL_BOUND = 1.0
WORLEY_BOUND = 2.0
_VECTOR_NOTE = ("first channel exact; MaterialX's 2nd and 3rd channels are other bits of its hash, here "
                "Blender's own 2nd and 3rd Perlin channels: same distribution, other values (measured max |diff| "
                f"1.4 per unit amplitude, 1.6 for 3-octave fBm; at most {NOISE_BOUND:g} per unit amplitude and "
                "octave weight)")
CELL_NOTE = ("White Noise of the cell: uniform in [0, 1] per unit cell like MaterialX's, but another hash "
             "(MaterialX hashes the integer cell, Blender its float bits), so values differ (measured max |diff| "
             f"0.97, at most {CELL_BOUND:g})")
WORLEY_NOTE = ("Voronoi F1/F2 with MaterialX's jitter box: distances have MaterialX's distribution, but the "
               "feature points are others (measured max |diff| 0.75 for distances, 0.99 for solid cells; at most "
               f"{WORLEY_BOUND:g}); jitter outside [0, 1] is clamped")
WORLEY3_NOTE = ("MaterialX's 3x3(x3) cell search in nodes (F1 <= F2 <= F3, its jitter) on White Noise's hash of "
                "the cells: the distances' distribution is MaterialX's (means within 0.015), the feature points "
                f"are others (measured max |diff| 0.89 2D, 0.81 3D; at most {WORLEY_BOUND:g}); solid cells: the "
                "Voronoi cell colour, jitter clamped to [0, 1]")


def _point_input(dims: int) -> str:
    return "texcoord" if dims == 2 else "position"


def _noise_tex(key: str, dims: int) -> BNode:
    return bnode(key, "ShaderNodeTexNoise", {"Scale": 1.0, "Detail": 0.0, "Roughness": 0.5, "Lacunarity": 2.0,
                                             "Distortion": 0.0},
                 noise_dimensions=f"{dims}D", noise_type="FBM", normalize=False)


def _noise(dims: int):
    """noise2d/noise3d: value * amplitude + pivot."""

    def pick(nd: NodeDef) -> Recipe | None:
        out = port_types(nd)[1].get("out")
        point = _point_input(dims)
        tex = _noise_tex("tex", dims)
        if out == "float":
            return recipe([tex, math("out", "MULTIPLY_ADD")],
                          {point: ["tex.Vector"], "amplitude": ["out.Value_001"], "pivot": ["out.Value_002"]},
                          {"out": "out.Value"}, [("tex.Fac", "out.Value")])
        if out in ("vector3", "color3"):
            return recipe([tex, vmath("out", "MULTIPLY_ADD")],
                          {point: ["tex.Vector"], "amplitude": ["out.Vector_001"], "pivot": ["out.Vector_002"]},
                          {"out": "out.Vector"}, [("tex.Color", "out.Vector")], exact=False, note=_VECTOR_NOTE)
        if out == "vector2":
            # z must stay 0: the colour's 3rd channel is masked off and the pivot added to x and y only.
            return recipe(
                [tex, vmath("xy", "MULTIPLY", {"Vector_001": (1.0, 1.0, 0.0)}),
                 bnode("piv", "ShaderNodeCombineXYZ", {"Z": 0.0}), vmath("out", "MULTIPLY_ADD")],
                {point: ["tex.Vector"], "amplitude": ["out.Vector_001"], "pivot": ["piv.X", "piv.Y"]},
                {"out": "out.Vector"},
                [("tex.Color", "xy.Vector"), ("xy.Vector", "out.Vector"), ("piv.Vector", "out.Vector_002")],
                exact=False, note=_VECTOR_NOTE)
        return None  # color4/vector4: channel4.py

    return pick


def _fractal(dims: int):
    """fractal2d/fractal3d: fBm * amplitude, with octaves <= 0 gated to 0 (Blender always runs one octave)."""

    def pick(nd: NodeDef) -> Recipe | None:
        out = port_types(nd)[1].get("out")
        point = _point_input(dims)
        nodes = [math("detail", "SUBTRACT", {"Value_001": 1.0}), math("gate", "GREATER_THAN", {"Value_001": 0.5}),
                 _noise_tex("tex", dims)]
        inputs = {point: ["tex.Vector"], "octaves": ["detail.Value", "gate.Value"],
                  "diminish": ["tex.Roughness"], "lacunarity": ["tex.Lacunarity"]}
        links = [("detail.Value", "tex.Detail")]
        if out == "float":
            nodes += [math("amp", "MULTIPLY"), math("out", "MULTIPLY")]
            inputs["amplitude"] = ["amp.Value"]
            links += [("gate.Value", "amp.Value_001"), ("tex.Fac", "out.Value"), ("amp.Value", "out.Value_001")]
            return recipe(nodes, inputs, {"out": "out.Value"}, links)
        if out not in ("vector2", "vector3", "color3"):
            return None  # color4/vector4: channel4.py
        nodes += [vmath("amp", "MULTIPLY"), vmath("out", "SCALE")]
        inputs["amplitude"] = ["amp.Vector_001"]
        links += [("amp.Vector", "out.Vector"), ("gate.Value", "out.Scale")]
        if out != "vector2":
            links.append(("tex.Color", "amp.Vector"))
            return recipe(nodes, inputs, {"out": "out.Vector"}, links, exact=False, note=_VECTOR_NOTE)
        # vector2: two float fBms, at p and at MaterialX's offset, so both channels are exact.
        nodes += [vmath("shift", "ADD", {"Vector_001": _FRACTAL_OFFSET[dims]}), _noise_tex("tex2", dims),
                  bnode("xy", "ShaderNodeCombineXYZ", {"Z": 0.0})]
        inputs[point].append("shift.Vector")
        inputs["diminish"].append("tex2.Roughness")
        inputs["lacunarity"].append("tex2.Lacunarity")
        links += [("shift.Vector", "tex2.Vector"), ("detail.Value", "tex2.Detail"), ("tex.Fac", "xy.X"),
                  ("tex2.Fac", "xy.Y"), ("xy.Vector", "amp.Vector")]
        return recipe(nodes, inputs, {"out": "out.Vector"}, links)

    return pick


def _cellnoise(dims: int):
    def pick(nd: NodeDef) -> Recipe | None:
        if port_types(nd)[1].get("out") != "float":
            return None
        return recipe([vmath("cell", "FLOOR"), bnode("tex", "ShaderNodeTexWhiteNoise", noise_dimensions=f"{dims}D")],
                      {_point_input(dims): ["cell.Vector"]}, {"out": "tex.Value"}, [("cell.Vector", "tex.Vector")],
                      exact=False, note=CELL_NOTE)

    return pick


def _voronoi(key: str, dims: int, feature: str) -> BNode:
    return bnode(key, "ShaderNodeTexVoronoi", {"Scale": 1.0}, voronoi_dimensions=f"{dims}D", feature=feature,
                 distance="EUCLIDEAN", normalize=False)


def _worley(dims: int):
    """worleynoise2d/3d float and vector2: distance(s) for style 0, the cell's colour for style 1."""

    def pick(nd: NodeDef) -> Recipe | None:
        out = port_types(nd)[1].get("out")
        if out == "vector3":
            return _worley_search(nd, dims)
        if out not in ("float", "vector2"):
            return None
        point = _point_input(dims)
        nodes = [math("half", "MULTIPLY_ADD", {"Value_001": 0.5, "Value_002": -0.5}), vmath("at", "ADD"),
                 _voronoi("f1", dims, "F1"), math("solid", "COMPARE", {"Value_001": 1.0, "Value_002": 0.0}),
                 bnode("cell", "ShaderNodeSeparateColor", mode="RGB")]
        inputs = {point: ["at.Vector"], "jitter": ["half.Value", "f1.Randomness"], "style": ["solid.Value"]}
        links = [("half.Value", "at.Vector_001"), ("at.Vector", "f1.Vector"), ("f1.Color", "cell.Color")]
        if out == "float":
            nodes.append(mix("out", "FLOAT"))
            links += [("solid.Value", "out.Factor_Float"), ("f1.Distance", "out.A_Float"),
                      ("cell.Red", "out.B_Float")]
            return recipe(nodes, inputs, {"out": "out.Result_Float"}, links, exact=False, note=WORLEY_NOTE)
        nodes += [_voronoi("f2", dims, "F2"), bnode("dist", "ShaderNodeCombineXYZ", {"Z": 0.0}),
                  bnode("rg", "ShaderNodeCombineXYZ", {"Z": 0.0}), mix("out", "VECTOR")]
        inputs["jitter"].append("f2.Randomness")
        links += [("at.Vector", "f2.Vector"), ("f1.Distance", "dist.X"), ("f2.Distance", "dist.Y"),
                  ("cell.Red", "rg.X"), ("cell.Green", "rg.Y"), ("solid.Value", "out.Factor_Float"),
                  ("dist.Vector", "out.A_Vector"), ("rg.Vector", "out.B_Vector")]
        return recipe(nodes, inputs, {"out": "out.Result_Vector"}, links, exact=False, note=WORLEY_NOTE)

    return pick


_FAR = 100.0  # "no distance yet": above any distance a 3x3(x3) search can find (at most 2 * sqrt(3) * 1.5)


def _worley_search(nd: NodeDef, dims: int) -> Recipe:
    """worleynoise2d/3d vector3: MaterialX's own search, in nodes, for the three smallest distances.

    Blender's Voronoi has no third-nearest distance, so this walks MaterialX's 3x3 (2D) or 3x3x3 (3D) cells
    around floor(p) as mx_worley_noise_vector3 does, with the feature point at cell + (h - 0.5) * jitter + 0.5
    (MaterialX's jitter, not clamped) and h the White Noise colour of the cell (MaterialX hashes the integer
    cell; Blender's Voronoi hashes it with PCG, which no node exposes, so these points are neither MaterialX's
    nor Voronoi's). Each cell's distance d is inserted into (F1, F2, F3) in one step,
    F' = min(F, max(d, (-far, F1, F2))), which keeps F1 <= F2 <= F3 exactly. 8 nodes per cell (Vector Math
    add, White Noise, multiply-add, distance; Separate, Combine, max, min): 79 nodes in 2D, 223 in 3D. The
    recipe machinery has no nested groups, so the cell step can't be one group reused 27 times. Cost in Eevee
    (bench/eevee.py --only, one tile, Mesa's software OpenGL): 110 s for the run with the 3D recipe against 92 s
    with the Voronoi-based float one and 89 s with the 2D recipe, so about 18 s more shader compile; Eevee agrees
    with Cycles within 8e-4 (its half-float film).

    Measured on 32 x 32 pixels over ~400 cells against the core's port (jitter 1 and 0.6): per-pixel max |diff|
    0.89 (2D) / 0.72 (3D) (bench/fidelity.py at 16 px against MaterialX's OSL: 0.35 / 0.81); the means of F1,
    F2, F3 within 0.015 of MaterialX's and their standard deviations within 0.01; F1 <= F2 <= F3 at every pixel.
    Style 1 (MaterialX's cellnoise at the nearest point, i.e. that cell's hash) is the colour of Voronoi F1 on
    p + (jitter - 1) / 2, as in the float and vector2 recipes: cells of the same size and jitter, but not the
    cells the distances come from (tracking the nearest cell would cost 2 more nodes per cell); max |diff| 0.99,
    channel means within 0.04.
    """
    b = RecipeBuilder(nd, input_defaults=False)
    point = I(_point_input(dims))
    jitter = b.combine([I("jitter"), I("jitter"), I("jitter") if dims == 3 else 0.0])
    cell = b.vmath("FLOOR", point)
    local = b.vmath("SUBTRACT", point, cell)
    # base = 0.5 - jitter / 2 - local, so that the point's offset from p in the cell at `off` is
    # h * jitter + base + off (z stays 0 in 2D: the jitter's z and the constant's are 0).
    centre = (0.5, 0.5, 0.5 if dims == 3 else 0.0)
    base = b.vmath("SUBTRACT", b.vmath("MULTIPLY_ADD", jitter, tuple(-c for c in centre), centre), local)
    offsets = [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in ((-1, 0, 1) if dims == 3 else (0,))]
    best: tuple[str, str] | None = None
    for off in offsets:
        at = b.vmath("ADD", cell, tuple(float(o) for o in off))
        hashed = (b.node("ShaderNodeTexWhiteNoise", {"noise_dimensions": f"{dims}D"}, Vector=at), "Color")
        moved = b.vmath("MULTIPLY_ADD", hashed, jitter, base)
        dist = b.vmath("DISTANCE", moved, tuple(-float(o) for o in off), output="Value")
        if best is None:
            best = b.vmath("MAXIMUM", dist, (-_FAR, _FAR, _FAR))
            continue
        f1, f2, _f3 = b.separate(best, 3)
        below = b.combine([-_FAR, f1, f2])
        best = b.vmath("MINIMUM", best, b.vmath("MAXIMUM", dist, below))
    shift = b.math("MULTIPLY_ADD", I("jitter"), 0.5, -0.5)
    voronoi = b.node("ShaderNodeTexVoronoi", {"voronoi_dimensions": f"{dims}D", "feature": "F1",
                                              "distance": "EUCLIDEAN", "normalize": False},
                     {"Scale": 1.0}, Vector=b.vmath("ADD", point, shift), Randomness=I("jitter"))
    solid = b.math("COMPARE", I("style"), 1.0, 0.0)
    out = b.mix("vector3", solid, best, (voronoi, "Color"))
    return b.recipe({"out": out}, exact=False, note=WORLEY3_NOTE)


def register_family() -> None:
    register(
        Entry("noise2d", _noise(2), family=FAMILY, doc="Noise Texture 2D (fBm, detail 0) * amplitude + pivot"),
        Entry("noise3d", _noise(3), family=FAMILY, doc="Noise Texture 3D (fBm, detail 0) * amplitude + pivot"),
        Entry("fractal2d", _fractal(2), family=FAMILY, doc="Noise Texture 2D, Detail = octaves - 1"),
        Entry("fractal3d", _fractal(3), family=FAMILY, doc="Noise Texture 3D, Detail = octaves - 1"),
        Entry("cellnoise2d", _cellnoise(2), family=FAMILY, doc="White Noise 2D of floor(texcoord), approximate"),
        Entry("cellnoise3d", _cellnoise(3), family=FAMILY, doc="White Noise 3D of floor(position), approximate"),
        Entry("worleynoise2d", _worley(2), family=FAMILY, doc="Voronoi 2D F1/F2, approximate"),
        Entry("worleynoise3d", _worley(3), family=FAMILY, doc="Voronoi 3D F1/F2, approximate"),
    )
