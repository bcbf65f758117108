"""The geometry family, measured on the exact-colour plane: texcoord, position, normal, tangent, bitangent
(object/world/model space), geomcolor and geompropvalue (on a plane given colour and generic attributes),
UsdPrimvarReader (through its library graph), bump, heighttonormal, viewdirection, blur, and the unsupported ones.

Spatial values are compared at the UV each pixel actually saw: the recipe's near-zero pixel filter still
jitters samples by up to ~2e-4 in UV, and sampling is deterministic, so one render of ``texcoord`` tells every
later render of the same size where its samples landed. The plane is 4 x 4 units at the origin, unrotated and
unscaled: object and world space are the same, and position = (4u - 2, 4v - 2, 0) (the core evaluator's surface
is the unit square, so position is computed by hand here).

Helpers here are shared with test_map_texture.py.
"""

from __future__ import annotations

import functools
import math
import random
import zlib

import pytest

from tests.bpy.harness import bridge, clear_data, import_text, reset_blender

pytestmark = pytest.mark.bpy
SIZE = 4
PIXELS = ((0, 0), (3, 0), (1, 2), (2, 3), (3, 3))
TOL = 1e-4


# -- shared helpers -----------------------------------------------------------------------------------------------
class Conn:
    """An input connected to another node of the graph (``nodename``)."""

    def __init__(self, nodename: str, output: str = ""):
        self.nodename, self.output = nodename, output


def text(mtype: str, value) -> str:
    if mtype == "boolean":
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return ", ".join(f"{v:.9g}" for v in value)
    return f"{value:.9g}" if isinstance(value, float) else str(value)


def node_xml(category: str, name: str, node_type: str, inputs: dict, nodedef: str = "", attrs: str = "") -> str:
    nd = f' nodedef="{nodedef}"' if nodedef else ""
    lines = [f'    <{category} name="{name}" type="{node_type}"{nd}{attrs}>']
    for port, (mtype, value) in inputs.items():
        if isinstance(value, Conn):
            out = f' output="{value.output}"' if value.output else ""
            lines.append(f'      <input name="{port}" type="{mtype}" nodename="{value.nodename}"{out} />')
        else:
            lines.append(f'      <input name="{port}" type="{mtype}" value="{text(mtype, value)}" />')
    lines.append(f"    </{category}>")
    return "\n".join(lines)


def graph_doc(nodes: list[str], out_type: str, out_node: str = "n", attrs: str = "") -> str:
    return ('<?xml version="1.0"?>\n<materialx version="1.39">\n'
            f'  <nodegraph name="G"{attrs}>\n' + "\n".join(nodes)
            + f'\n    <output name="out" type="{out_type}" nodename="{out_node}" />\n  </nodegraph>\n</materialx>\n')


TEXCOORD = '    <texcoord name="tc" type="vector2" />'


def library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


@functools.lru_cache(maxsize=8)
def _evaluator(doc_text: str):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_string

    return Evaluator(read_string(doc_text, "test.mtlx"), library())


def evaluate(doc_text: str, at: tuple[float, float] | None = None):
    """The core evaluator's value of G/out, or None when it can't evaluate this graph."""
    from mtlx_bridge.mtlx_core.errors import MtlxEvalError

    try:
        return _evaluator(doc_text).evaluate_path("G/out", at=at).value
    except MtlxEvalError:
        return None


def shown(mtype: str, value) -> tuple[float, float, float]:
    """How a MaterialX value appears on the Emission plane: floats broadcast, vector2 gains z = 0, the 4th
    channel of color4/vector4 is dropped."""
    if mtype in ("float", "integer", "boolean"):
        return (float(value),) * 3
    parts = [float(v) for v in value][:3]
    return tuple(parts + [0.0] * (3 - len(parts)))


def rng_for(key: str) -> random.Random:
    return random.Random(zlib.crc32(key.encode()))


def random_value(mtype: str, rng: random.Random, lo: float = -2.0, hi: float = 2.0):
    if mtype == "float":
        return rng.uniform(lo, hi)
    if mtype == "integer":
        return rng.randint(-6, 6)
    if mtype == "boolean":
        return rng.random() < 0.5
    size = {"color3": 3, "vector3": 3, "color4": 4, "vector4": 4, "vector2": 2}[mtype]
    return tuple(rng.uniform(lo, hi) for _ in range(size))


def imported(doc_text: str):
    report, result = import_text(doc_text)
    assert result is not None, report.errors
    return report, result


def unsupported_inside(report) -> list[str]:
    return sorted({u["category"] for u in report.unsupported})


def render(result, size: int = SIZE, setup=None):
    """Render G/out; ``setup(obj)`` may move the plane or add attributes to its mesh before rendering."""
    from mtlx_bridge.addon.tools.preview import group_output_material
    from mtlx_bridge.addon.tools.render import render as render_scene
    from mtlx_bridge.addon.tools.render import setup_recipe_scene

    scene = setup_recipe_scene(group_output_material(result.groups["G"], "out"), size=size)
    if setup is not None:
        setup(next(o for o in scene.objects if o.type == "MESH"))
    return render_scene(scene)


@functools.cache
def measured_uvs(size: int = SIZE) -> dict[tuple[int, int], tuple[float, float]]:
    """Where each pixel's samples landed, in UV (the pixel value of a texcoord render)."""
    _, result = imported(graph_doc([node_xml("texcoord", "n", "vector2", {})], "vector2"))
    r = render(result, size)
    return {(x, y): tuple(r.pixel(x, y)[:2]) for x in range(size) for y in range(size)}


def assert_close(actual, expected, tol: float = TOL, what: str = "") -> None:
    assert all(math.isfinite(a) for a in actual), (what, actual)
    assert max(abs(a - e) for a, e in zip(actual, expected, strict=True)) <= tol, (what, actual, expected)


def group_tree_name(result, node: str = "n") -> str:
    n = result.groups["G"].nodes[node]
    return n.node_tree.name if n.bl_idname == "ShaderNodeGroup" else ""


# -- fixtures -----------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module", autouse=True)
def _fresh_blender():
    bridge()
    reset_blender()
    measured_uvs.cache_clear()
    yield


@pytest.fixture(autouse=True)
def _clean_data():
    yield
    clear_data()


def _nodedefs(*categories: str) -> list[str]:
    return [nd.name for c in categories for nd in library().nodedefs_for(c)]


# -- texcoord and the spaces --------------------------------------------------------------------------------------
@pytest.mark.parametrize("nodedef", _nodedefs("texcoord"))
def test_texcoord_matches_evaluator(nodedef):
    out_type = library().nodedefs[nodedef].outputs()[0].type
    doc = graph_doc([node_xml("texcoord", "n", out_type, {"index": ("integer", 0)}, nodedef)], out_type)
    _, result = imported(doc)
    assert result.groups["G"].nodes["n"].bl_idname == "ShaderNodeUVMap"
    r = render(result)
    for px in PIXELS:
        expected = evaluate(doc, at=measured_uvs()[px])
        assert_close(r.pixel(*px)[:3], shown(out_type, expected), what=px)


def test_texcoord_index_warns():
    report, _ = imported(graph_doc([node_xml("texcoord", "n", "vector2", {"index": ("integer", 1)})], "vector2"))
    assert any("UV set index 1" in w for w in report.warnings)


def _expected_geometric(category: str, doc: str, uv: tuple[float, float]) -> tuple:
    if category == "position":  # the 4-unit plane, not the evaluator's unit square
        return (4 * uv[0] - 2, 4 * uv[1] - 2, 0.0)
    return evaluate(doc, at=uv)


@pytest.mark.parametrize("space", ["", "object", "world", "model"])
@pytest.mark.parametrize("category", ["position", "normal", "tangent", "bitangent"])
def test_geometric_vectors_in_each_space(category, space):
    inputs = {"space": ("string", space)} if space else {}
    doc = graph_doc([node_xml(category, "n", "vector3", inputs)], "vector3")
    report, result = imported(doc)
    tree = group_tree_name(result)
    assert tree.startswith(f"mx/ND_{category}_vector3")
    # The shared group converts to the default (object) space; world gets its own variant.
    xf = result.groups["G"].nodes["n"].node_tree.nodes["xf"]
    assert xf.convert_to == ("WORLD" if space == "world" else "OBJECT")
    assert tree.endswith("@world") == (space == "world")
    r = render(result)
    for px in PIXELS:
        expected = _expected_geometric(category, doc, measured_uvs()[px])
        assert expected is not None
        assert_close(r.pixel(*px)[:3], expected, what=(px, space))
    assert not report.warnings


SHIFT = (0.5, 0.25, 0.0)


def _turn(obj) -> None:
    """Rotate the plane a quarter turn about Z and shift it: it still fills the camera's view."""
    obj.rotation_euler = (0.0, 0.0, math.pi / 2)
    obj.location = SHIFT


def _turned_expected(category: str, space: str, uv: tuple[float, float]) -> tuple:
    """World space is unchanged by moving the plane: the camera sees the same world point at each pixel.
    Object space is that point seen from the turned plane: R^-1 (p - shift), with R(x, y) = (-y, x)."""
    px, py = 4 * uv[0] - 2, 4 * uv[1] - 2
    world = {"position": (px, py, 0.0), "normal": (0.0, 0.0, 1.0), "tangent": (0.0, 1.0, 0.0),
             "bitangent": (-1.0, 0.0, 0.0)}
    obj = {"position": (py - SHIFT[1], -(px - SHIFT[0]), 0.0), "normal": (0.0, 0.0, 1.0),
           "tangent": (1.0, 0.0, 0.0), "bitangent": (0.0, 1.0, 0.0)}
    return world[category] if space == "world" else obj[category]


@pytest.mark.parametrize("space", ["object", "world", "model"])
@pytest.mark.parametrize("category", ["position", "normal", "tangent", "bitangent"])
def test_spaces_differ_on_a_moved_object(category, space):
    doc = graph_doc([node_xml(category, "n", "vector3", {"space": ("string", space)})], "vector3")
    _, result = imported(doc)
    r = render(result, setup=_turn)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], _turned_expected(category, space, measured_uvs()[px]),
                     what=(px, space))


def test_unknown_space_warns():
    report, _ = imported(graph_doc([node_xml("normal", "n", "vector3", {"space": ("string", "tangent")})],
                                   "vector3"))
    assert any("space 'tangent'" in w for w in report.warnings)


@pytest.mark.parametrize("space", ["world", "object"])
def test_viewdirection_points_from_the_camera(space):
    # Orthographic camera on +Z looking down: MaterialX's view direction (OSL's I) is (0, 0, -1) everywhere.
    doc = graph_doc([node_xml("viewdirection", "n", "vector3", {"space": ("string", space)})], "vector3")
    _, result = imported(doc)
    r = render(result)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], (0.0, 0.0, -1.0), what=px)


# -- attributes ---------------------------------------------------------------------------------------------------
COLOR_ATTR = (0.2, 0.55, 0.8, 0.6)
ATTRS = {  # name: (Blender data type, value on every vertex, MaterialX type read back)
    "mx_float": ("FLOAT", 0.375, "float"),
    "mx_int": ("INT", 3, "integer"),
    "mx_bool": ("BOOLEAN", True, "boolean"),
    "mx_vec3": ("FLOAT_VECTOR", (0.25, -0.5, 1.5), "vector3"),
    "mx_vec2": ("FLOAT2", (0.125, 0.625), "vector2"),
    "mx_col": ("FLOAT_COLOR", (0.9, 0.3, 0.1, 1.0), "color3"),
}


def _paint(obj) -> None:
    """The plane gets a render colour attribute first, then one generic attribute of each kind."""
    mesh = obj.data
    col = mesh.color_attributes.new("Col", "FLOAT_COLOR", "POINT")
    for d in col.data:
        d.color = COLOR_ATTR
    mesh.color_attributes.render_color_index = 0
    mesh.color_attributes.active_color_index = 0
    for name, (dtype, value, _) in ATTRS.items():
        attr = mesh.attributes.new(name, dtype, "POINT")
        field = {"FLOAT_COLOR": "color", "FLOAT_VECTOR": "vector", "FLOAT2": "vector"}.get(dtype, "value")
        for d in attr.data:
            setattr(d, field, value)


@pytest.mark.parametrize("nodedef", _nodedefs("geomcolor"))
def test_geomcolor_reads_render_color_attribute(nodedef):
    out_type = library().nodedefs[nodedef].outputs()[0].type
    _, result = imported(graph_doc([node_xml("geomcolor", "n", out_type, {}, nodedef)], out_type))
    r = render(result, setup=_paint)
    expected = shown(out_type, COLOR_ATTR[0] if out_type == "float" else COLOR_ATTR)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], expected, what=px)
    # Without a colour attribute Blender reads 0 (the core evaluator models white): documented, not hidden.
    r = render(result)
    assert_close(r.pixel(0, 0)[:3], (0.0, 0.0, 0.0))


_GEOMPROP_FOR = {"float": "mx_float", "integer": "mx_int", "boolean": "mx_bool", "vector3": "mx_vec3",
                 "vector2": "mx_vec2", "color3": "mx_col", "color4": "mx_col", "vector4": "mx_vec3"}


def _attr_value(name: str) -> tuple:
    _dtype, value, mtype = ATTRS[name]
    return shown(mtype, value)


@pytest.mark.parametrize("nodedef", _nodedefs("geompropvalue"))
def test_geompropvalue_reads_named_attribute(nodedef):
    from mtlx_bridge.addon.blender import compat

    out_type = library().nodedefs[nodedef].outputs()[0].type
    name = _GEOMPROP_FOR[out_type]
    default = random_value(out_type, rng_for(nodedef), 0.1, 0.9)
    doc = graph_doc([node_xml("geompropvalue", "n", out_type, {"geomprop": ("string", name),
                                                               "default": (out_type, default)}, nodedef)], out_type)
    report, result = imported(doc)
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == "ShaderNodeAttribute" and node.attribute_name == name
    gap = compat.render_gap("ShaderNodeAttribute", out_type)
    assert [w for w in report.warnings if "boolean attributes" in w] == ([f"n ({nodedef}): {gap}"] if gap else [])
    # A missing attribute: MaterialX gives `default` (as the evaluator does), Blender 0 (the recipe's note).
    assert evaluate(doc, at=(0.5, 0.5)) is not None
    r = render(result)
    assert_close(r.pixel(0, 0)[:3], (0.0, 0.0, 0.0))
    if gap:
        pytest.skip(f"this Blender lacks a right boolean attribute read in Cycles ({gap}); the report says so")
    r = render(result, setup=_paint)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], _attr_value(name), what=px)


@pytest.mark.parametrize("out_type", ["float", "vector3", "integer"])
def test_usdprimvarreader_expands_to_attribute(out_type):
    name = _GEOMPROP_FOR[out_type]
    doc = graph_doc([node_xml("UsdPrimvarReader", "n", out_type, {"varname": ("string", name)})], out_type)
    _report, result = imported(doc)
    assert group_tree_name(result).startswith(f"mx/ND_UsdPrimvarReader_{out_type}")
    inner = result.groups["G"].nodes["n"].node_tree
    attrs = [n for n in inner.nodes if n.bl_idname == "ShaderNodeAttribute"]
    assert [a.attribute_name for a in attrs] == [name]
    r = render(result, setup=_paint)
    assert_close(r.pixel(1, 1)[:3], _attr_value(name))


def test_geompropvalueuniform_string_reads_its_default():
    doc = graph_doc([node_xml("geompropvalueuniform", "n", "string", {"geomprop": ("string", "x")})], "string")
    report, _ = import_text(doc)
    assert report.unsupported == [] and any("string geometric property" in line for line in report.info)


# -- bump, blur, heighttonormal -----------------------------------------------------------------------------------
def _bump_doc(slope: float, scale: float) -> str:
    # height = slope * u through ramplr (u stays inside [0, 1] on the visible plane, so the clamp never acts).
    ramp = node_xml("ramplr", "h", "float", {"valuel": ("float", 0.0), "valuer": ("float", slope),
                                             "texcoord": ("vector2", Conn("tc"))})
    normal = node_xml("normal", "nw", "vector3", {"space": ("string", "world")})
    bump = node_xml("bump", "n", "vector3", {"height": ("float", Conn("h")), "scale": ("float", scale),
                                             "normal": ("vector3", Conn("nw"))})
    return graph_doc([TEXCOORD, ramp, normal, bump], "vector3")


@pytest.mark.parametrize(("slope", "scale"), [(0.0, 1.0), (2.0, 1.0), (-3.0, 0.5)])
def test_bump_follows_documented_scale(slope, scale):
    """MaterialX: normalize(-slope * scale / 16, 0, 1) per UV unit. Blender's Bump works per object unit and the
    plane spans 4 units per UV unit, so the documented Blender result is normalize(-slope * scale / 64, 0, 1)."""
    _report, result = imported(_bump_doc(slope, scale))
    assert group_tree_name(result) == "mx/ND_bump_vector3"
    r = render(result)
    x = -slope * scale / 16 / 4
    length = math.hypot(x, 1.0)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], (x / length, 0.0, 1.0 / length), tol=1e-3, what=px)


def test_bump_defaults_to_world_normal():
    doc = _bump_doc(2.0, 1.0).replace('<input name="normal" type="vector3" nodename="nw" />', "")
    _, result = imported(doc)
    x = -2.0 / 64
    assert_close(render(result).pixel(1, 1)[:3], (x / math.hypot(x, 1), 0.0, 1 / math.hypot(x, 1)), tol=1e-3)


@pytest.mark.parametrize("nodedef", _nodedefs("blur"))
def test_blur_passes_input_through(nodedef):
    out_type = library().nodedefs[nodedef].outputs()[0].type
    # Blender colour sockets refuse negative defaults (they clamp to 0), so colours stay positive here.
    value = random_value(out_type, rng_for(nodedef), 0.0 if out_type.startswith("color") else -2.0)
    if out_type == "vector4":
        value = (*value[:3], 0.0)
    doc = graph_doc([node_xml("blur", "n", out_type, {"in": (out_type, value), "size": ("float", 0.3)}, nodedef)],
                    out_type)
    _, result = imported(doc)
    # color4/vector4: a group of the 3-channel and float recipes, the 4th channel on its companion socket
    native = {"float": "ShaderNodeMath", "color3": "ShaderNodeMix", "color4": "ShaderNodeGroup",
              "vector4": "ShaderNodeGroup"}
    assert result.groups["G"].nodes["n"].bl_idname == native.get(out_type, "ShaderNodeVectorMath")
    r = render(result)
    assert_close(r.pixel(2, 2)[:3], shown(out_type, value))


@pytest.mark.parametrize(("slope", "scale"), [(0.0, 1.0), (2.0, 1.0), (-3.0, 4.0)])
def test_heighttonormal_follows_documented_scale(slope, scale):
    """MaterialX: normalize(-slope * scale / 16, 0, 1) * 0.5 + 0.5 per UV unit (a tangent-space normal, encoded).
    Blender's Bump works per object unit and the plane spans 4 units per UV unit, so the documented Blender result
    is normalize(-slope * scale / 64, 0, 1) * 0.5 + 0.5 (against MaterialX's OSL on a unit-speed plane: 3.9e-6 for
    a linear height, 2.5e-3 for u * v, the derivatives' differences)."""
    ramp = node_xml("ramplr", "h", "float", {"valuel": ("float", 0.0), "valuer": ("float", slope),
                                             "texcoord": ("vector2", Conn("tc"))})
    h2n = node_xml("heighttonormal", "n", "vector3", {"in": ("float", Conn("h")), "scale": ("float", scale)})
    report, result = imported(graph_doc([TEXCOORD, ramp, h2n], "vector3"))
    assert report.unsupported == [] and any("heighttonormal" in line for line in report.info)
    r = render(result)
    x = -slope * scale / 16 / 4
    length = math.hypot(x, 1.0)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], (x / length * 0.5 + 0.5, 0.5, 0.5 / length + 0.5), tol=1e-3, what=px)


# -- npr graphs built on the geometric nodes ---------------------------------------------------------------------
def test_facingratio_through_its_graph():
    # viewdirection (0, 0, -1) against normal (0, 0, 1): dot = -1, faceforward -> 1, so the ratio is 1.
    doc = graph_doc([node_xml("facingratio", "n", "float", {"faceforward": ("boolean", True),
                                                            "invert": ("boolean", False),
                                                            "viewdirection": ("vector3", Conn("vd")),
                                                            "normal": ("vector3", Conn("nw"))}),
                     node_xml("viewdirection", "vd", "vector3", {}),
                     node_xml("normal", "nw", "vector3", {"space": ("string", "world")})], "float")
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"inner nodes not mapped yet: {unsupported_inside(report)}")
    r = render(result)
    assert_close(r.pixel(1, 1)[:3], (1.0, 1.0, 1.0))


VIEW_PROBE = '''  <nodedef name="ND_viewdirection_vector3" node="viewdirection">
    <input name="space" type="string" value="world" uniform="true" />
    <output name="out" type="vector3" />
  </nodedef>
  <nodegraph name="NG_probe_view" nodedef="ND_viewdirection_vector3">
    <constant name="c" type="vector3"><input name="value" type="vector3" value="0, 0, -1" /></constant>
    <output name="out" type="vector3" nodename="c" />
  </nodegraph>'''


@pytest.mark.parametrize("seed", range(3))
def test_gooch_shade_through_its_graph(seed):
    """The evaluator has no view direction, so it evaluates a copy of the document whose viewdirection is the
    camera's (0, 0, -1), a document-local nodedef; the library's gooch_shade graph runs around it."""
    rng = rng_for(f"gooch{seed}")
    light = random_value("vector3", rng, -1.0, 1.0)
    inputs = {"warm_color": ("color3", random_value("color3", rng, 0.1, 1.0)),
              "cool_color": ("color3", random_value("color3", rng, 0.1, 1.0)),
              "specular_intensity": ("float", rng.uniform(0.2, 1.0)), "shininess": ("float", rng.uniform(2, 40)),
              "light_direction": ("vector3", light)}
    doc = graph_doc([node_xml("gooch_shade", "n", "color3", inputs)], "color3")
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"inner nodes not mapped yet: {unsupported_inside(report)}")
    probe = doc.replace('<materialx version="1.39">', '<materialx version="1.39">\n' + VIEW_PROBE, 1)
    r = render(result)
    for px in PIXELS:
        expected = evaluate(probe, at=measured_uvs()[px])
        assert expected is not None
        assert_close(r.pixel(*px)[:3], expected, what=px)
