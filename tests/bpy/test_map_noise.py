"""The noise family, measured: every mapped noise nodedef imported, rendered on the exact-colour plane, and compared
per pixel with MaterialX's noise computed by the core (mtlx_core/noise.py, MaterialX's float32 functions).

The point a noise reads is built in MaterialX nodes from texcoord, p = S * uv + offset (and a fixed z for the 3D
noises), so the 8 x 8 pixels span several lattice cells; the expected value is computed at the UV each pixel's
samples actually saw (test_map_geometry.measured_uvs), with p rounded as float32 the way the render computes it.
Exact recipes agree within 1e-4 at every pixel and channel. Approximate ones agree within 1e-4 on the channels the
recipe's note calls exact, and stay within the note's bound elsewhere (and do differ: they are not exact).
"""

from __future__ import annotations

import math
import struct

import pytest

from tests.bpy.test_map_geometry import (
    TEXCOORD,
    TOL,
    Conn,
    _clean_data,
    _fresh_blender,
    graph_doc,
    imported,
    library,
    measured_uvs,
    node_xml,
    random_value,
    render,
    rng_for,
    shown,
)

pytestmark = pytest.mark.bpy
__all__ = ["_clean_data", "_fresh_blender"]  # the shared fixtures, used here too
SIZE = 8
SCALE, OFFSET, Z = 5.0, (-2.3, 1.6), 0.37
CATEGORIES = ("noise2d", "noise3d", "fractal2d", "fractal3d", "cellnoise2d", "cellnoise3d", "worleynoise2d",
              "worleynoise3d")


def _f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", x))[0]


def _point(uv: tuple[float, float], dims: int, scale: float = SCALE) -> tuple[float, ...]:
    xy = tuple(_f32(_f32(_f32(t) * scale) + o) for t, o in zip(uv, OFFSET, strict=True))
    return xy if dims == 2 else (*xy, Z)


def _point_nodes(dims: int, scale: float = SCALE) -> list[str]:
    """p = scale * texcoord + offset as node "p" (vector2, or vector3 with z = Z)."""
    nodes = [TEXCOORD, node_xml("multiply", "s", "vector2", {"in1": ("vector2", Conn("tc")),
                                                             "in2": ("float", scale)}),
             node_xml("add", "p2", "vector2", {"in1": ("vector2", Conn("s")), "in2": ("vector2", OFFSET)})]
    if dims == 2:
        return [*nodes, node_xml("dot", "p", "vector2", {"in": ("vector2", Conn("p2"))})]
    return [*nodes, node_xml("separate2", "xy", "multioutput", {"in": ("vector2", Conn("p2"))}),
            node_xml("combine3", "p", "vector3", {"in1": ("float", Conn("xy", "outx")),
                                                  "in2": ("float", Conn("xy", "outy")), "in3": ("float", Z)})]


def _doc(nd, inputs: dict, scale: float = SCALE) -> str:
    dims = 2 if nd.node.endswith("2d") else 3
    point = ("texcoord", "vector2") if dims == 2 else ("position", "vector3")
    out_type = nd.outputs()[0].type
    node = node_xml(nd.node, "n", out_type, {point[0]: (point[1], Conn("p")), **inputs}, nd.name)
    return graph_doc([*_point_nodes(dims, scale), node], out_type)


class _Args:
    """The evaluator's operator arguments (evaluate_ops.Args protocol) for mtlx_core.noise.NOISE_OPS."""

    def __init__(self, values: dict, out: str):
        self.values, self.out = values, out

    def __getitem__(self, name: str):
        return self.values[name]


def expected(nd, inputs: dict, uv: tuple[float, float], scale: float = SCALE):
    """MaterialX's value of the node at a pixel: the core's noise operator, nodedef defaults under the inputs."""
    from mtlx_bridge.mtlx_core.noise import NOISE_OPS
    from mtlx_bridge.mtlx_core.values import parse_value

    dims = 2 if nd.node.endswith("2d") else 3
    values = {i.name: parse_value(i.type, i.get("value")) for i in nd.inputs() if i.get("value")}
    values.update({k: v for k, (_t, v) in inputs.items()})
    values["texcoord" if dims == 2 else "position"] = _point(uv, dims, scale)
    return NOISE_OPS[nd.node](_Args(values, nd.outputs()[0].type))


def _inputs(nd, seed: str) -> dict:
    rng = rng_for(seed)
    inputs = {}
    for port in nd.inputs():
        if port.name == "amplitude":
            inputs["amplitude"] = (port.type, random_value(port.type, rng, 0.5, 1.5))
        elif port.name == "pivot":
            inputs["pivot"] = ("float", rng.uniform(-0.5, 0.5))
        elif port.name == "octaves":
            inputs["octaves"] = ("integer", rng.randint(2, 5))
        elif port.name == "diminish":
            inputs["diminish"] = ("float", rng.uniform(0.3, 0.7))
        elif port.name == "jitter":
            inputs["jitter"] = ("float", rng.uniform(0.5, 1.0))
    return inputs


def _mapped() -> list[str]:
    from mtlx_bridge.addon.table.recipe import recipe_for

    return [nd.name for c in CATEGORIES for nd in library().nodedefs_for(c) if recipe_for(nd) is not None]


def _exact_channels(nd) -> int:
    """How many leading channels the recipe reproduces exactly: all for an exact recipe, the first for the
    approximate vector noises (the note says so), none for cell and Worley noise."""
    from mtlx_bridge.addon.table.recipe import recipe_for

    if recipe_for(nd).exact:
        return 3
    return 1 if nd.node.startswith(("noise", "fractal")) else 0


def _bound(nd, inputs: dict) -> float:
    """The bound the approximate recipe's note states: per unit amplitude and fBm octave weight for the Perlin
    channels."""
    from mtlx_bridge.addon.table.families import noise

    if nd.node.startswith("cellnoise"):
        return noise.CELL_BOUND
    if nd.node.startswith("worleynoise"):
        return noise.WORLEY_BOUND
    amp = inputs["amplitude"][1]
    weight = sum(abs(inputs["diminish"][1]) ** i for i in range(inputs["octaves"][1])) if "octaves" in inputs else 1
    return noise.NOISE_BOUND * weight * max(abs(a) for a in (amp if isinstance(amp, tuple) else (amp,)))


def _compare(nd, inputs: dict, scale: float = SCALE) -> tuple[float, float]:
    """Render, compare every pixel; return (max |diff| on exact channels, max |diff| on the others)."""
    _report, result = imported(_doc(nd, inputs, scale))
    r = render(result, SIZE)
    out_type = nd.outputs()[0].type
    exact_n = _exact_channels(nd)
    worst = [0.0, 0.0]
    for px, uv in measured_uvs(SIZE).items():
        got, want = r.pixel(*px)[:3], shown(out_type, expected(nd, inputs, uv, scale))
        assert all(math.isfinite(g) for g in got), (px, got)
        for ch, (g, w) in enumerate(zip(got, want, strict=True)):
            k = 0 if ch < exact_n else 1
            worst[k] = max(worst[k], abs(g - w))
    return worst[0], worst[1]


@pytest.mark.parametrize("nodedef", _mapped())
def test_noise_matches_materialx(nodedef):
    nd = library().nodedefs[nodedef]
    inputs = _inputs(nd, nodedef)
    exact_err, other_err = _compare(nd, inputs)
    assert exact_err <= TOL, (nodedef, exact_err)
    if _exact_channels(nd) < 3:  # an approximate channel: within the stated bound, and not secretly exact
        assert 1e-3 < other_err <= _bound(nd, inputs), (nodedef, other_err)


@pytest.mark.parametrize("lacunarity", [2.0, 1.7, 2.9])
def test_fractal_lacunarity(lacunarity):
    """Lacunarity 2 scales exactly; other values round the point differently (Blender multiplies p by l^i, MaterialX
    multiplies p by l i times), well inside the tolerance over these points (noise.py's docstring has the numbers)."""
    nd = library().nodedefs["ND_fractal3d_float"]
    inputs = {**_inputs(nd, "lacunarity"), "octaves": ("integer", 5), "lacunarity": ("float", lacunarity)}
    assert _compare(nd, inputs)[0] <= TOL


@pytest.mark.parametrize("octaves", [0, 1, 12])
def test_fractal_octave_counts(octaves):
    """No octave gives 0 (Blender's Detail can't go below one octave: the recipe gates it); 12 octaves reach
    p * 2^11, still inside the range where Blender's noise doesn't wrap."""
    nd = library().nodedefs["ND_fractal3d_float"]
    inputs = {"amplitude": ("float", 1.0), "octaves": ("integer", octaves), "diminish": ("float", 0.6)}
    assert _compare(nd, inputs)[0] <= TOL


@pytest.mark.parametrize("nodedef", [n for n in _mapped() if "worley" in n])
def test_worley_solid_cells(nodedef):
    """Style 1 (the cell's noise value instead of distances) is the Voronoi cell colour: within the bound."""
    nd = library().nodedefs[nodedef]
    _exact, other = _compare(nd, {**_inputs(nd, nodedef), "style": ("integer", 1)})
    assert 1e-3 < other <= _bound(nd, {})


@pytest.mark.parametrize("category", ["randomcolor", "unifiednoise2d", "unifiednoise3d"])
def test_graphs_built_on_noise_expand(category):
    """The library graphs built on the noises now expand without placeholders."""
    nd = library().nodedefs_for(category)[0]
    out_type = nd.outputs()[0].type
    report, _ = imported(graph_doc([node_xml(category, "n", out_type, {}, nd.name)], out_type))
    assert not report.unsupported, report.unsupported


# Worley vector3 is MaterialX's cell search in nodes on another hash (families/noise.py _worley_search): measured
# over ~400 cells, the means of F1, F2, F3 within 0.015 of MaterialX's and their spreads within 0.01.
WORLEY3_SCALE, WORLEY3_SIZE = 40.0, 32
WORLEY3_MEAN, WORLEY3_STD = 0.03, 0.02


@pytest.mark.parametrize("jitter", [1.0, 0.6])
@pytest.mark.parametrize("nodedef", ["ND_worleynoise2d_vector3", "ND_worleynoise3d_vector3"])
def test_worley_vector3_orders_and_distributes_like_materialx(nodedef, jitter):
    """F1 <= F2 <= F3 at every pixel, and the three distances have MaterialX's distribution."""
    import numpy as np

    nd = library().nodedefs[nodedef]
    inputs = {"jitter": ("float", jitter)}
    _report, result = imported(_doc(nd, inputs, WORLEY3_SCALE))
    r = render(result, WORLEY3_SIZE)
    uvs = measured_uvs(WORLEY3_SIZE)
    got = np.array([r.pixel(*px)[:3] for px in uvs])
    want = np.array([expected(nd, inputs, uv, WORLEY3_SCALE) for uv in uvs.values()])
    assert (got[:, 0] <= got[:, 1]).all() and (got[:, 1] <= got[:, 2]).all()
    assert np.abs(got.mean(0) - want.mean(0)).max() <= WORLEY3_MEAN, (got.mean(0), want.mean(0))
    assert np.abs(got.std(0) - want.std(0)).max() <= WORLEY3_STD, (got.std(0), want.std(0))
