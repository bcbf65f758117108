"""The noise family's table, without Blender: which noise nodedefs map, which exactly, what the approximate ones
say, and that the core's MaterialX noise (mtlx_core/noise.py) is the cell noise the evaluator already had bit for
bit. tests/bpy/test_map_noise.py renders every mapped nodedef and measures it."""

from __future__ import annotations

import random

import pytest

NOISES = ("noise2d", "noise3d", "fractal2d", "fractal3d", "cellnoise2d", "cellnoise3d", "worleynoise2d",
          "worleynoise3d")
FOUR = ("color4", "vector4")


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _recipes() -> dict:
    from mtlx_bridge.addon.table.recipe import recipe_for

    return {nd.name: (nd, recipe_for(nd)) for c in NOISES for nd in _library().nodedefs_for(c)}


def _out(nd) -> str:
    return nd.outputs()[0].type


def test_every_noise_category_is_the_noise_family():
    from mtlx_bridge.addon.table.recipe import table

    assert {table()[c].family for c in NOISES} == {"noise"}
    assert {table()[c].family for c in ("unifiednoise2d", "unifiednoise3d", "randomcolor")} == {"texture"}


def test_exact_recipes_are_the_float_noises_and_the_two_channel_fbm():
    exact = {name for name, (_nd, r) in _recipes().items() if r is not None and r.exact}
    expected = {name for name, (nd, _r) in _recipes().items()
                if (nd.node in ("noise2d", "noise3d", "fractal2d", "fractal3d") and _out(nd) == "float")
                or (nd.node.startswith("fractal") and _out(nd) == "vector2")}
    assert exact == expected
    assert {"ND_noise2d_float", "ND_noise3d_float", "ND_fractal3d_float", "ND_fractal3d_vector2",
            "ND_fractal3d_vector2FA"} <= exact


def test_every_noise_variant_maps():
    """The color4/vector4 variants map since their 4th channel has a companion socket (families/channel4.py);
    worley vector3 since its cell search is built in nodes (approximate)."""
    assert not {name for name, (_nd, r) in _recipes().items() if r is None}
    worley3 = [r for name, (nd, r) in _recipes().items() if nd.node.startswith("worley") and _out(nd) == "vector3"]
    assert worley3 and not any(r.exact for r in worley3)


def test_approximate_recipes_state_their_bound():
    from mtlx_bridge.addon.table.families import noise

    approximate = {name: r for name, (_nd, r) in _recipes().items() if r is not None and not r.exact}
    assert {n for n in approximate if "cellnoise" in n} == {"ND_cellnoise2d_float", "ND_cellnoise3d_float"}
    for name, r in approximate.items():
        assert "measured max |diff|" in r.note, name
        bound = (noise.CELL_BOUND if "cellnoise" in name else noise.WORLEY_BOUND if "worley" in name
                 else noise.NOISE_BOUND)
        assert f"at most {bound:g}" in r.note, name
        if name.startswith(("ND_noise", "ND_fractal")):
            assert r.note.startswith("first channel exact"), name


def test_approximate_import_is_an_info_issue_with_the_note():
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.read import read_string

    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            '    <cellnoise2d name="n" type="float" />\n    <noise2d name="m" type="float" />\n'
            '    <output name="out" type="float" nodename="n" />\n    <output name="o2" type="float" nodename="m" />\n'
            "  </nodegraph>\n</materialx>\n")
    plan = plan_document(read_string(text, "noise.mtlx"), _library())
    assert not plan.unsupported
    infos = [i.message for i in plan.issues]
    assert any(m.startswith("'cellnoise2d' maps to Blender approximately: White Noise") for m in infos), infos
    assert not any("'noise2d'" in m for m in infos), infos


def test_noise_defaults_reach_the_recipe_sockets():
    """Every input of a mapped noise nodedef feeds a socket (nothing MaterialX sets is dropped)."""
    for name, (nd, r) in _recipes().items():
        if r is not None:
            # color4/vector4 amplitudes also feed their 4th channel's companion, ``amplitude.w``
            assert {i.name for i in nd.inputs()} == {n.removesuffix(".w") for n in r.inputs}, name


@pytest.mark.parametrize(("p", "value"), [
    # Lattice points: every gradient is dotted with (0, 0) there, so Perlin noise is 0.
    ((3.0, -7.0), 0.0),
    ((2.0, 5.0, -1.0), 0.0),
])
def test_perlin_is_zero_on_the_lattice(p, value):
    from mtlx_bridge.mtlx_core import noise

    assert noise.perlin_float(p) == value
    assert noise.perlin_vec3(p) == (value,) * 3


def test_vector_noise_first_channel_is_the_float_noise():
    """What makes the vector recipes' first channel exact: the float and vector noises share the hash's low bits."""
    from mtlx_bridge.mtlx_core import noise

    rng = random.Random(7)
    for _ in range(200):
        p = tuple(rng.uniform(-40, 40) for _ in range(rng.choice((2, 3))))
        assert noise.perlin_vec3(p)[0] == noise.perlin_float(p)
        assert noise.perlin_vec3(p)[1] != noise.perlin_float(p)


DEFAULTS = {"amplitude": 1.0, "pivot": 0.0, "octaves": 3, "lacunarity": 2.0, "diminish": 0.5, "jitter": 1.0,
            "style": 0}


class _Args:
    """The evaluator's operator arguments (evaluate_ops.Args protocol) with the nodedefs' defaults."""

    def __init__(self, values: dict, out: str):
        self.values, self.out = {**DEFAULTS, **values}, out

    def __getitem__(self, name: str):
        return self.values[name]


# MaterialX's own answers: the OSL MaterialX 1.39.5 generates for each node (its point fed through nodes, so it is
# not folded into a parameter), compiled and rendered by Cycles (bench/fidelity_lib.Reference), read from float
# EXR. Measured on 2026-12-17: the core agrees to 1.5e-6 at most (float32 sums in another order for fBm).
OSL_VALUES = [
    ("noise2d", "vector3", {"texcoord": (3.7, -1.2)}, (-0.2331737, -0.5492797, 0.2494445)),
    ("noise3d", "vector3", {"position": (-2.6, 4.3, 0.9)}, (-0.127487, 0.0985977, -0.1652421)),
    ("noise3d", "vector4", {"position": (1.3, 0.4, -7.7)}, (0.01861556, 0.1426219, 0.508399, -0.1529231)),
    ("fractal3d", "vector3", {"position": (0.6, -3.1, 2.2), "octaves": 4, "lacunarity": 2.3, "diminish": 0.6},
     (0.2624565, 0.1596461, -0.3104898)),
    ("fractal2d", "vector2", {"texcoord": (5.4, 2.9), "octaves": 3, "lacunarity": 1.9, "diminish": 0.45},
     (-0.3013515, -0.3604833)),
    ("cellnoise3d", "float", {"position": (-3.5, 12.25, 0.75)}, 0.002799071),
    ("worleynoise2d", "vector3", {"texcoord": (-4.3, 2.6), "jitter": 0.8}, (0.30184, 1.053414, 1.092233)),
    ("worleynoise3d", "vector3", {"position": (2.2, -1.7, 5.1), "style": 1}, (0.4041291, 0.05126928, 0.7625241)),
    ("worleynoise3d", "vector2", {"position": (0.3, 8.8, -2.4), "jitter": 0.6}, (0.5975537, 0.7627059)),
]


@pytest.mark.parametrize(("category", "out", "inputs", "value"), OSL_VALUES)
def test_core_noise_is_materialx_osl(category, out, inputs, value):
    from mtlx_bridge.mtlx_core.noise import NOISE_OPS

    got = NOISE_OPS[category](_Args(inputs, out))
    assert got == pytest.approx(value, abs=1e-5)
