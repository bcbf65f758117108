"""Blackbody, Wavelength, White Noise and the Voronoi features, no Blender: a gathered tree (UV -> a sweep of the
node's input -> the node -> Group Output) through the export passes; the written document, evaluated by the core,
gives what Cycles' formulas (written out again here from its kernel's description) give, or, for the
approximations, what their docstrings say. Also: lost Voronoi settings name their reason, and Math Multiply Add
keeps its precision with a large multiplier.
"""

from __future__ import annotations

import pytest

from tests.table.test_reverse_blender import POINTS, UV, _export, _node, _sock, _values


def _sweep(scale: float, offset: float, extra_name: str = "lin"):
    """Nodes for u * scale + offset (a Separate XYZ and a Math Multiply Add), and the link to it."""
    from mtlx_bridge.addon.exp.records import GNode

    sep = GNode("sep", "ShaderNodeSeparateXYZ", inputs=[_sock("Vector", "VECTOR", None, UV)],
                outputs=[_sock("X", "VALUE", from_kind="VALUE")])
    lin = GNode(extra_name, "ShaderNodeMath", props={"operation": "MULTIPLY_ADD", "use_clamp": False},
                inputs=[_sock("Value", "VALUE", 0.0, [("sep", "X")], "VALUE"), _sock("Value_001", "VALUE", scale),
                        _sock("Value_002", "VALUE", offset)], outputs=[_sock("Value", "VALUE", from_kind="VALUE")])
    return [sep, lin], [(extra_name, "Value")]


def _close(got, expected, tol=1e-5):
    worst = max(abs(a - b) / max(1.0, abs(b)) for g, e in zip(got, expected, strict=True)
                for a, b in zip(g, e, strict=True))
    assert worst <= tol, worst


# -- Blackbody -------------------------------------------------------------------------------------------------
def _cycles_blackbody(t: float) -> tuple[float, float, float]:
    """Cycles' fit: fixed colours outside [800, 12000), a/t + b t + c (red, green) and a cubic (blue) inside."""
    from mtlx_bridge.addon.table import reverse_textures3 as r3

    if t >= 12000.0:
        c = r3._BB_ABOVE
    elif t < 800.0:
        c = r3._BB_BELOW
    else:
        i = sum(t >= lo for lo in r3._BB_FROM) - 1
        r, g, b = r3._BB_R[i], r3._BB_G[i], r3._BB_B[i]
        c = (r[0] / t + r[1] * t + r[2], g[0] / t + g[1] * t + g[2], ((b[0] * t + b[1]) * t + b[2]) * t + b[3])
    return tuple(max(x, 0.0) for x in c)


def test_blackbody_sweep():
    extra, link = _sweep(15000.0, 300.0)  # 750 .. 13200 K over the points
    node = _node("ShaderNodeBlackbody", [_sock("Temperature", "VALUE", 1500.0, link, "VALUE")],
                 [_sock("Color", "RGBA")])
    doc, done = _export(node, "Color", "RGBA", extra)
    assert done.warnings == []
    _close(_values(doc), [_cycles_blackbody(u * 15000.0 + 300.0) for u, _v in POINTS])


@pytest.mark.parametrize("t", [100.0, 799.9, 800.0, 964.99, 965.0, 1166.9, 1449.0, 3315.0, 6364.9, 11999.0, 12000.0,
                               40000.0])
def test_blackbody_ranges(t):
    node = _node("ShaderNodeBlackbody", [_sock("Temperature", "VALUE", t)], [_sock("Color", "RGBA")])
    doc, _ = _export(node, "Color", "RGBA")
    _close(_values(doc)[:1], [_cycles_blackbody(t)])


# -- Wavelength ------------------------------------------------------------------------------------------------
def _cycles_wavelength(lam: float) -> tuple[float, float, float]:
    """Cycles: the table entry below (x - 380) / 5 truncated towards 0, interpolated, black outside [0, 80)."""
    from mtlx_bridge.addon.table import reverse_textures3 as r3

    x = (lam - 380.0) / 5.0
    i = int(x)  # truncation: x in (-1, 0) reads the first segment extended
    if i < 0 or i >= 80:
        return (0.0, 0.0, 0.0)
    table = r3.wavelength_table()
    f = x - i
    return tuple(max(a + (b - a) * f, 0.0) for a, b in zip(table[i], table[i + 1], strict=True))


def test_wavelength_table_matches_cie():
    from mtlx_bridge.addon.table import reverse_textures3 as r3

    table = r3.wavelength_table()
    assert len(table) == 81 and table[-1] == (0.0, 0.0, 0.0)
    # 555 nm (entry 35, CIE y = 1): green dominates, red positive, blue negative before Cycles' clamp
    r, g, b = table[35]
    assert g > r > 0.0 > b


def test_wavelength_sweep():
    extra, link = _sweep(520.0, 355.0)  # 370.6 .. 802 nm: black, the extended first segment, the table, black
    node = _node("ShaderNodeWavelength", [_sock("Wavelength", "VALUE", 500.0, link, "VALUE")],
                 [_sock("Color", "RGBA")])
    doc, _ = _export(node, "Color", "RGBA", extra)
    _close(_values(doc), [_cycles_wavelength(u * 520.0 + 355.0) for u, _v in POINTS])


@pytest.mark.parametrize("lam", [300.0, 375.0, 376.0, 379.9, 380.0, 432.5, 555.0, 700.1, 779.9, 780.0, 900.0])
def test_wavelength_points(lam):
    node = _node("ShaderNodeWavelength", [_sock("Wavelength", "VALUE", lam)], [_sock("Color", "RGBA")])
    doc, _ = _export(node, "Color", "RGBA")
    _close(_values(doc)[:1], [_cycles_wavelength(lam)])


# -- White Noise -----------------------------------------------------------------------------------------------
def _scaled_uv():
    from mtlx_bridge.addon.exp.records import GNode

    mp = GNode("mp", "ShaderNodeVectorMath", props={"operation": "MULTIPLY_ADD"},
               inputs=[_sock("Vector", "VECTOR", None, UV), _sock("Vector_001", "VECTOR", (9.0, 9.0, 0.0)),
                       _sock("Vector_002", "VECTOR", (0.0, 0.0, 0.5))],
               outputs=[_sock("Vector", "VECTOR", from_kind="VECTOR")])
    return mp, [("mp", "Vector")]


@pytest.mark.parametrize("dims,output", [("1D", "Value"), ("2D", "Value"), ("3D", "Value"), ("4D", "Value"),
                                         ("3D", "Color"), ("2D", "Color")])
def test_white_noise_is_cell_noise(dims, output):
    """Uniform values in [0, 1), one per unit cell of the input (the stated approximation), with the warning."""
    mp, vec = _scaled_uv()
    extra, w = _sweep(9.0, 0.0)
    node = _node("ShaderNodeTexWhiteNoise", [_sock("Vector", "VECTOR", None, vec if dims != "1D" else ()),
                                             _sock("W", "VALUE", 0.0, w if dims in ("1D", "4D") else ())],
                 [_sock("Value", "VALUE"), _sock("Color", "RGBA")], noise_dimensions=dims)
    kind = "RGBA" if output == "Color" else "VALUE"
    doc, done = _export(node, output, kind, [mp, *extra])
    assert any("White Noise" in w and "cellnoise" in w for w in done.warnings), done.warnings
    got = _values(doc)
    assert all(0.0 <= c < 1.0 for g in got for c in g)
    cells: dict[tuple[int, ...], tuple[float, ...]] = {}
    for (u, v), g in zip(POINTS, got, strict=True):
        key = (int(u * 9.0),) if dims == "1D" else (int(u * 9.0), int(v * 9.0))
        assert cells.setdefault(key, g) == g  # constant over a unit cell
    assert len(set(cells.values())) > len(cells) // 2  # and random between cells
    if output == "Color":
        assert any(len(set(g)) == 3 for g in got)  # three unrelated channels


# -- Voronoi ---------------------------------------------------------------------------------------------------
def _voronoi(feature: str, output: str = "Distance", **props):
    inputs = [_sock("Vector", "VECTOR", None, UV), _sock("Scale", "VALUE", 4.3), _sock("Detail", "VALUE", 0.0),
              _sock("Randomness", "VALUE", 1.0), _sock("Smoothness", "VALUE", 0.5)]
    outputs = [_sock(o, "RGBA" if o == "Color" else "VALUE") for o in ("Distance", "Color", "Position", "Radius")]
    return _node("ShaderNodeTexVoronoi", inputs, outputs, feature=feature, **props)


def test_voronoi_distance_to_edge_is_half_f2_minus_f1():
    got = {}
    for feature in ("F1", "F2", "DISTANCE_TO_EDGE", "SMOOTH_F1"):
        doc, done = _export(_voronoi(feature), "Distance", "VALUE")
        assert any("worleynoise" in w for w in done.warnings)
        got[feature] = [g[0] for g in _values(doc)]
    for f1, f2, edge, smooth in zip(got["F1"], got["F2"], got["DISTANCE_TO_EDGE"], got["SMOOTH_F1"], strict=True):
        assert edge == pytest.approx((f2 - f1) / 2, abs=1e-6)
        assert smooth == pytest.approx(f1, abs=1e-6)


@pytest.mark.parametrize("props,needle", [
    ({"feature": "N_SPHERE_RADIUS"}, "N-Sphere Radius"),
    ({"distance": "MANHATTAN"}, "Manhattan metric"),
    ({"distance": "MINKOWSKI", "feature": "F2"}, "Minkowski metric"),
    ({"voronoi_dimensions": "4D"}, "2D or 3D only"),
    ({"voronoi_dimensions": "1D"}, "2D or 3D only"),
])
def test_voronoi_lost_reasons(props, needle):
    from mtlx_bridge.addon.table.reverse import expansion
    from mtlx_bridge.addon.table.reverse_nodes2 import lost_reason

    node = _voronoi(props.pop("feature", "F1"), **props)
    node.output("Distance").from_kind = "VALUE"
    assert expansion(node, _library()) is None
    reason = lost_reason(node)
    assert reason is not None and needle in reason, reason


def test_voronoi_detail_and_position_lost():
    from mtlx_bridge.addon.table.reverse import expansion
    from mtlx_bridge.addon.table.reverse_nodes2 import lost_reason

    node = _voronoi("F1")
    node.input("Detail").value = 2.0
    node.output("Distance").from_kind = "VALUE"
    assert expansion(node, _library()) is None and "fractal" in lost_reason(node)
    only_position = _voronoi("F1")
    only_position.output("Position").from_kind = "VECTOR"
    assert expansion(only_position, _library()) is None
    assert "positions of the cells' points" in lost_reason(only_position)


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


# -- Math Multiply Add: precision with a large multiplier -------------------------------------------------------
def test_multiply_add_is_multiply_then_add():
    """a * b + c as a multiply and an add, as Blender computes it: the table's plus (bg + mix * fg) is written
    mix * (bg + fg) + (1 - mix) * bg, whose products cancel in a float32 renderer (0.03 off through MaterialX's
    OSL for a Blackbody fed by u * 24000 - 6150; the core evaluates in double, so the document is checked)."""
    from mtlx_bridge.mtlx_core.write import to_string

    extra, link = _sweep(24000.0, -6150.0)
    node = _node("ShaderNodeMath", [_sock("Value", "VALUE", 0.0, link, "VALUE"), _sock("Value_001", "VALUE", 1e-3),
                                    _sock("Value_002", "VALUE", 0.0)], [_sock("Value", "VALUE")], operation="ADD",
                 use_clamp=False)
    doc, _ = _export(node, "Value", "VALUE", extra)
    text = to_string(doc)
    assert "<plus " not in text and "<multiply " in text, text
    _close(_values(doc), [((u * 24000.0 - 6150.0) + 1e-3,) for u, _v in POINTS], tol=1e-6)


def test_xyz_conversion_is_set_by_columns():
    """set_xyz_to_scene_linear takes the scene linear colour of each XYZ unit vector (what Blender's mathutils
    gives), so the table is M @ xyz / 2.52 with those colours as M's columns; anything but 3 x 3 is refused."""
    from mtlx_bridge.addon.table import reverse_textures3 as r3

    saved = r3.XYZ_TO_RGB
    try:
        r3.set_xyz_to_scene_linear([(1.0, 0.0, 0.0), (0.5, 1.0, 0.0), (0.0, 0.0, 2.0)])
        x, y, z = r3._CIE[35]
        assert r3.wavelength_table()[35] == pytest.approx(((x + 0.5 * y) / 2.52, y / 2.52, 2.0 * z / 2.52))
        with pytest.raises(ValueError, match="three colours"):
            r3.set_xyz_to_scene_linear([(1.0, 0.0, 0.0)])
    finally:
        r3.XYZ_TO_RGB = saved
