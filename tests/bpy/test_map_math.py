"""The math family, measured: every nodedef of the math, conditional, logic, mix and dot categories with a
colour, vector, float, integer or boolean output is imported alone with non-trivial inputs, rendered through
Emission with the exact-colour recipe, and compared with the core evaluator (or a hand-computed value).

A vector2 is shown as (x, y, 0), so every vector2 case also checks that z stayed 0. color4/vector4 recipes are
documented as dropping the 4th channel: they are compared on the first three with vector4 inputs' w at 0.

Blender's Color sockets (group interfaces, RGB nodes, Mix colour inputs) clamp constants to >= 0, so a colour
constant given to a group (a multi-node recipe or an expanded nodegraph) is non-negative here; native recipes
hold colours on Vector sockets and are tested with negative colours too. Negative colours computed by links are
not clamped and are exercised by every subtract/invert/sign case.
"""

from __future__ import annotations

import math
import random
import zlib

import pytest

from tests.bpy.harness import clear_data, import_text, one_node_document, render_output, reset_blender

pytestmark = pytest.mark.bpy

MATH = (
    "absval", "acos", "add", "asin", "atan2", "ceil", "clamp", "cos", "crossproduct", "distance", "divide",
    "dotproduct", "exp", "floor", "fract", "invert", "ln", "magnitude", "max", "min", "modulo", "multiply",
    "normalize", "place2d", "power", "reflect", "refract", "rotate2d", "rotate3d", "round", "safepower", "sign",
    "sin", "sqrt", "subtract", "tan", "trianglewave", "UsdTransform2d",
)
CONDITIONAL = ("ifequal", "ifgreater", "ifgreatereq")
LOGIC = ("and", "or", "not", "xor")
OTHER = ("switch", "mix", "dot")
SHOWN = frozenset({"float", "integer", "boolean", "color3", "vector2", "vector3", "color4", "vector4"})
VALUE_TYPES = SHOWN
TOL = 1e-4


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _cases() -> list[tuple[str, int]]:
    lib = _library()
    out = []
    for category in (*MATH, *CONDITIONAL, *LOGIC, *OTHER):
        for nd in lib.nodedefs_for(category):
            outs = nd.outputs()
            if len(outs) != 1 or outs[0].type not in SHOWN:
                continue
            if any(i.type not in VALUE_TYPES for i in nd.inputs() if i.name != "note"):
                continue
            n = 3 if category in CONDITIONAL else 4 if category in LOGIC and len(nd.inputs()) == 2 else 2
            out.extend((nd.name, k) for k in range(n))
    return out


CASES = _cases()


@pytest.fixture(scope="module", autouse=True)
def _fresh_blender():
    reset_blender()
    yield


@pytest.fixture(autouse=True)
def _clean_data():
    yield
    clear_data()


# -- inputs -------------------------------------------------------------------------------------------------
def _away_from_zero(rng: random.Random, lo: float, hi: float) -> float:
    return rng.choice((-1.0, 1.0)) * rng.uniform(lo, hi)


def _scalar(category: str, port: str, rng: random.Random) -> float:
    """A float input inside the domain where MaterialX is defined, away from singular points."""
    if category in ("asin", "acos"):
        return rng.uniform(-0.95, 0.95)
    if category in ("ln", "sqrt") or (category == "power" and port == "in1"):
        return rng.uniform(0.1, 3.0)
    if (category in ("divide", "modulo") and port == "in2") or (category == "safepower" and port == "in1"):
        return _away_from_zero(rng, 0.3, 2.0)
    if category == "place2d" and port == "scale":
        return _away_from_zero(rng, 0.3, 2.0)
    if category == "tan":
        return rng.uniform(-1.3, 1.3)
    if category == "mix" and port == "mix":
        return rng.uniform(-0.5, 1.5)
    if category == "switch" and port == "which":
        return rng.uniform(-1.0, 11.0)
    if category == "refract" and port == "ior":
        return rng.uniform(0.5, 1.5)
    if category in ("rotate2d", "rotate3d") and port == "amount":
        return rng.uniform(-180.0, 180.0)
    return rng.uniform(-2.0, 2.0)


def _value(category: str, port: str, mtype: str, rng: random.Random, colour_floor: bool = False):
    if mtype == "integer":
        if category == "place2d":
            return rng.randint(0, 1)
        return rng.randint(-1, 11) if category == "switch" else rng.randint(-6, 6)
    if mtype == "boolean":
        return rng.random() < 0.5
    if mtype == "float":
        return _scalar(category, port, rng)
    size = {"color3": 3, "vector3": 3, "color4": 4, "vector4": 4, "vector2": 2}[mtype]
    parts = [_scalar(category, port, rng) for _ in range(size)]
    if colour_floor and mtype.startswith("color"):
        parts = [abs(p) for p in parts]  # a group's Color socket clamps constants to >= 0 (see module doc)
    if mtype == "vector4":
        parts[3] = 0.0  # Blender drops w: the documented behaviour equals MaterialX's at w = 0
    return tuple(parts)


def _text(mtype: str, value) -> str:
    if mtype == "boolean":
        return "true" if value else "false"
    if isinstance(value, tuple):
        return ", ".join(f"{v:.9g}" for v in value)
    return f"{value:.9g}" if mtype == "float" else str(value)


def _inputs(nd, case: int) -> dict[str, tuple[str, str]]:
    from mtlx_bridge.addon.table.recipe import recipe_for

    rng = random.Random(zlib.crc32(f"{nd.name}/{case}".encode()))
    recipe = recipe_for(nd)
    floor = recipe is None or not recipe.is_single
    values = {i.name: _value(nd.node, i.name, i.type, rng, floor) for i in nd.inputs() if i.name != "note"}
    if nd.node in CONDITIONAL:  # case 0: value1 > value2, 1: value1 < value2, 2: equal
        a, b = sorted((values["value1"], values["value2"]))
        if a == b:
            b = a + 1
        values["value1"], values["value2"] = [(b, a), (a, b), (a, a)][case]
    elif nd.node in LOGIC and len(values) == 2:
        values["in1"], values["in2"] = bool(case & 1), bool(case & 2)
    elif nd.node in LOGIC:
        values["in"] = bool(case & 1)
    types = {i.name: i.type for i in nd.inputs()}
    return {k: (types[k], _text(types[k], v)) for k, v in values.items()}


# -- comparing ----------------------------------------------------------------------------------------------
def _shown(mtype: str, value) -> tuple[float, float, float]:
    """What Emission shows for a value of this type (Blender's view of it)."""
    if isinstance(value, tuple):
        return tuple(float(v) for v in (*value, 0.0)[:3]) if len(value) == 2 else tuple(map(float, value[:3]))
    return (float(value),) * 3


def _evaluate(text: str, at=None):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_string

    return Evaluator(read_string(text, "case.mtlx"), _library()).evaluate_path("G/out", at=at)


def _close(got, want) -> bool:
    return all(abs(g - w) <= TOL * max(1.0, abs(w)) for g, w in zip(got, want, strict=True))


def _import(text: str):
    report, result = import_text(text)
    assert result is not None, report.errors
    assert not report.unsupported, report.unsupported
    return result


def _render(result, size: int = 4):
    return render_output(result, "G", "out", size)


@pytest.mark.parametrize(("nodedef", "case"), CASES, ids=[f"{n}-{k}" for n, k in CASES])
def test_nodedef_matches_evaluator(nodedef: str, case: int):
    from mtlx_bridge.addon.table.recipe import recipe_for

    lib = _library()
    nd = lib.nodedefs[nodedef]
    out_type = nd.outputs()[0].type
    text = one_node_document(nd.node, out_type, _inputs(nd, case), nodedef=nd.name)
    want = _shown(out_type, _evaluate(text).value)
    assert all(math.isfinite(w) for w in want), f"test inputs hit a singular point: {want}"
    rendered = _render(_import(text))
    for x, y in ((0, 0), (3, 3)):
        got = rendered.pixel(x, y)[:3]
        assert _close(got, want), f"{nodedef} pixel {x},{y}: Blender {got}, MaterialX {want}\n{text}"
    recipe = recipe_for(nd)
    # A 4-channel nodedef is exact where its recipe carries the 4th channel (a companion ``.w`` socket).
    four = out_type in ("color4", "vector4") or any(i.type in ("color4", "vector4") for i in nd.inputs())
    lossy = four and recipe is not None and not any(n.endswith(".w") for n in (*recipe.inputs, *recipe.outputs))
    if recipe is not None:
        assert recipe.exact is not lossy, recipe.note


# -- unset inputs take the nodedef's defaults (Blender's own socket defaults differ) ----------------------
DEFAULT_CASES = ["ND_add_float", "ND_divide_vector3", "ND_atan2_float", "ND_atan2_vector3", "ND_modulo_vector2",
                 "ND_clamp_color3", "ND_invert_color3FA", "ND_ln_float", "ND_ifgreater_float", "ND_power_vector3",
                 "ND_mix_float", "ND_rotate3d_vector3", "ND_round_float", "ND_ifgreatereq_booleanI",
                 "ND_multiply_vector2FA"]


@pytest.mark.parametrize("nodedef", DEFAULT_CASES)
def test_unset_inputs_use_nodedef_defaults(nodedef: str):
    nd = _library().nodedefs[nodedef]
    out_type = nd.outputs()[0].type
    first = nd.inputs()[0]
    # Only the first input is set (to a value not equal to its default); every other input is left unset.
    given = {first.name: (first.type, _text(first.type, _value(nd.node, first.name, first.type,
                                                                 random.Random(7))))}
    text = one_node_document(nd.node, out_type, given, nodedef=nd.name)
    want = _shown(out_type, _evaluate(text).value)
    got = _render(_import(text)).pixel(1, 1)[:3]
    assert _close(got, want), f"{nodedef}: Blender {got}, MaterialX {want}\n{text}"


# -- exactness traps, one by one ----------------------------------------------------------------------------
def _one(category: str, out_type: str, inputs: dict[str, tuple[str, str]], nodedef: str | None = None,
         pixel=(1, 1)) -> tuple[float, float, float]:
    text = one_node_document(category, out_type, inputs, nodedef=nodedef)
    return _render(_import(text)).pixel(*pixel)[:3]


@pytest.mark.parametrize(("x", "want"), [(-2.5, -3.0), (-0.5, -1.0), (0.5, 1.0), (2.5, 3.0), (-1.49, -1.0),
                                         (1.51, 2.0), (0.0, 0.0)])
def test_round_halves_go_away_from_zero(x: float, want: float):
    assert _one("round", "float", {"in": ("float", str(x))})[0] == want
    got = _one("round", "vector3", {"in": ("vector3", f"{x}, {-x}, 0.25")})
    assert got == (want, -want if want else 0.0, 0.0)


@pytest.mark.parametrize(("a", "b"), [(-1.5, 1.0), (1.5, -1.0), (-7.25, 2.0), (7.25, -2.0)])
def test_modulo_is_floored_for_floats_and_vectors(a: float, b: float):
    want = a - b * math.floor(a / b)
    assert _one("modulo", "float", {"in1": ("float", str(a)), "in2": ("float", str(b))})[0] == pytest.approx(want)
    got = _one("modulo", "vector3", {"in1": ("vector3", f"{a}, {a}, {a}"), "in2": ("float", str(b))},
               nodedef="ND_modulo_vector3FA")
    assert got == pytest.approx((want,) * 3)


@pytest.mark.parametrize(("base", "exponent"), [(-2.0, 3.0), (-2.0, 2.0), (-0.5, -1.0)])
def test_power_of_negative_base_with_integer_exponent(base: float, exponent: float):
    want = base**exponent
    assert _one("power", "float", {"in1": ("float", str(base)), "in2": ("float", str(exponent))})[0] == \
        pytest.approx(want)
    got = _one("power", "vector2", {"in1": ("vector2", f"{base}, {base}"), "in2": ("float", str(exponent))},
               nodedef="ND_power_vector2FA")
    assert got == pytest.approx((want, want, 0.0))  # and pow(0, e) in z is forced back to 0


def test_atan2_takes_y_first():
    assert _one("atan2", "float", {"iny": ("float", "1.0"), "inx": ("float", "-1.0")})[0] == \
        pytest.approx(math.atan2(1.0, -1.0))


def test_clamp_with_low_above_high_gives_high():
    # GLSL/OSL clamp is min(max(x, low), high); Blender's Clamp in Min Max mode does the same.
    got = _one("clamp", "float", {"in": ("float", "0.5"), "low": ("float", "1.0"), "high": ("float", "0.2")})
    assert got[0] == pytest.approx(0.2)
    got = _one("clamp", "vector3", {"in": ("vector3", "0.5, -3, 3"), "low": ("float", "1.0"),
                                    "high": ("float", "0.2")}, nodedef="ND_clamp_vector3FA")
    assert got == pytest.approx((0.2, 0.2, 0.2))


def test_ifequal_is_strict():
    # Math COMPARE would call 1 and the next float32 (1 + 1.19e-7) equal; MaterialX's == does not.
    inputs = {"value1": ("float", "1.0"), "value2": ("float", "1.00000012"), "in1": ("float", "5"),
              "in2": ("float", "7")}
    assert _one("ifequal", "float", inputs)[0] == 7.0


@pytest.mark.parametrize("which", [-3.0, 0.0, 0.99, 1.0, 4.5, 8.999, 9.0, 9.5, 10.0, 25.0])
def test_switch_picks_floor_of_which(which: float):
    inputs = {f"in{i}": ("float", str(i * 10)) for i in range(1, 11)}
    inputs["which"] = ("float", str(which))
    text = one_node_document("switch", "float", inputs)
    want = _evaluate(text).value
    assert _render(_import(text)).pixel(0, 0)[0] == pytest.approx(want)
    integer = {**inputs, "which": ("integer", str(math.floor(which)))}
    text = one_node_document("switch", "float", integer, nodedef="ND_switch_floatI")
    assert _render(_import(text)).pixel(0, 0)[0] == pytest.approx(_evaluate(text).value)


def test_vector2_results_keep_z_zero():
    # cos(0) = 1, exp(0) = 1, 0 + f = f: each would leak into z without the (1, 1, 0) multiply.
    assert _one("cos", "vector2", {"in": ("vector2", "0.5, 1.0")})[2] == 0.0
    assert _one("exp", "vector2", {"in": ("vector2", "0.5, 1.0")})[2] == 0.0
    assert _one("add", "vector2", {"in1": ("vector2", "0.5, 1.0"), "in2": ("float", "2")},
                nodedef="ND_add_vector2FA") == pytest.approx((2.5, 3.0, 0.0))
    assert _one("invert", "vector2", {"in": ("vector2", "0.5, 1.0"), "amount": ("float", "2")},
                nodedef="ND_invert_vector2FA") == pytest.approx((1.5, 1.0, 0.0))


# -- what each nodedef became -------------------------------------------------------------------------------
NATIVE = [
    ("ND_add_float", "ShaderNodeMath", {"operation": "ADD"}),
    ("ND_modulo_float", "ShaderNodeMath", {"operation": "FLOORED_MODULO"}),
    ("ND_atan2_float", "ShaderNodeMath", {"operation": "ARCTAN2"}),
    ("ND_add_color3FA", "ShaderNodeVectorMath", {"operation": "ADD"}),
    ("ND_power_vector3", "ShaderNodeVectorMath", {"operation": "POWER"}),
    ("ND_distance_vector3", "ShaderNodeVectorMath", {"operation": "DISTANCE"}),
    ("ND_magnitude_vector2", "ShaderNodeVectorMath", {"operation": "LENGTH"}),
    ("ND_clamp_float", "ShaderNodeClamp", {"clamp_type": "MINMAX"}),
    ("ND_mix_color3", "ShaderNodeMix", {"data_type": "VECTOR", "factor_mode": "UNIFORM", "clamp_factor": False}),
    ("ND_mix_vector3_vector3", "ShaderNodeMix", {"data_type": "VECTOR", "factor_mode": "NON_UNIFORM"}),
    ("ND_dot_float", "ShaderNodeMath", {"operation": "ADD", "label": "dot"}),
]


@pytest.mark.parametrize(("nodedef", "bl_idname", "props"), NATIVE, ids=[n for n, _, _ in NATIVE])
def test_native_nodes(nodedef: str, bl_idname: str, props: dict):
    nd = _library().nodedefs[nodedef]
    result = _import(one_node_document(nd.node, nd.outputs()[0].type, {}, nodedef=nodedef))
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == bl_idname
    for prop, value in props.items():
        assert getattr(node, prop) == value, prop


GROUPS = [  # (nodedef, how: "recipe" or the implementation nodegraph, a Blender node type it must contain)
    ("ND_modulo_vector3", "recipe", "ShaderNodeVectorMath"),
    ("ND_round_float", "recipe", "ShaderNodeMath"),
    ("ND_acos_vector3", "recipe", "ShaderNodeSeparateXYZ"),
    ("ND_cos_vector2", "recipe", "ShaderNodeVectorMath"),
    ("ND_rotate2d_vector2", "recipe", "ShaderNodeVectorRotate"),
    ("ND_ifgreater_color3", "recipe", "ShaderNodeMix"),
    ("ND_switch_float", "NG_switch_float", "ShaderNodeGroup"),
    ("ND_safepower_vector3", "NG_safepower_vector3", "ShaderNodeVectorMath"),
    ("ND_trianglewave_float", "NG_trianglewave_float", "ShaderNodeMath"),
    ("ND_place2d_vector2", "NG_place2d_vector2", "ShaderNodeGroup"),
]


@pytest.mark.parametrize(("nodedef", "how", "contains"), GROUPS, ids=[n for n, _, _ in GROUPS])
def test_group_nodes(nodedef: str, how: str, contains: str):
    nd = _library().nodedefs[nodedef]
    result = _import(one_node_document(nd.node, nd.outputs()[0].type, {}, nodedef=nodedef))
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == "ShaderNodeGroup"
    group = node.node_tree
    assert group["mtlx_nodedef"] == nodedef
    if how == "recipe":
        assert group.get("mtlx_recipe") == 1
    else:
        assert group["mtlx_definition"] == how
    kinds = {n.bl_idname for n in group.nodes}
    assert contains in kinds
    if nodedef == "ND_modulo_vector3":
        assert all(n.operation != "MODULO" for n in group.nodes if n.bl_idname == "ShaderNodeVectorMath")


# -- closures -----------------------------------------------------------------------------------------------
def _closure_doc(category: str, mtype: str, producer: str, extra: str) -> str:
    return ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            f'    <{producer} name="a" type="{mtype}" />\n    <{producer} name="b" type="{mtype}" />\n'
            f'    <{category} name="n" type="{mtype}">\n{extra}    </{category}>\n'
            f'    <output name="out" type="{mtype}" nodename="n" />\n  </nodegraph>\n</materialx>\n')


def _from_node(socket) -> str:
    return socket.links[0].from_node.name if socket.is_linked else ""


def test_mix_of_shaders_is_a_mix_shader_with_fg_at_factor_one():
    extra = ('      <input name="fg" type="surfaceshader" nodename="a" />\n'
             '      <input name="bg" type="surfaceshader" nodename="b" />\n'
             '      <input name="mix" type="float" value="0.25" />\n')
    report, result = import_text(_closure_doc("mix", "surfaceshader", "surface_unlit", extra))
    assert result is not None, report.errors
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == "ShaderNodeMixShader"
    ins = {s.identifier: s for s in node.inputs}
    assert ins["Fac"].default_value == pytest.approx(0.25)
    assert (_from_node(ins["Shader"]), _from_node(ins["Shader_001"])) == ("b", "a")


@pytest.mark.parametrize(("nodedef", "want"), [("ND_mix_surfaceshader", 0.0), ("ND_multiply_bsdfF", 1.0)])
def test_unset_closure_weights_use_nodedef_defaults(nodedef: str, want: float):
    # Blender's Mix Shader factor defaults to 0.5; MaterialX's mix defaults to 0 and a closure weight to 1.
    nd = _library().nodedefs[nodedef]
    text = one_node_document(nd.node, nd.outputs()[0].type, {}, nodedef=nodedef)
    _, result = import_text(text)
    node = result.groups["G"].nodes["n"]
    assert {s.identifier: s for s in node.inputs}["Fac"].default_value == want


def test_add_and_weight_of_bsdfs():
    extra = ('      <input name="in1" type="BSDF" nodename="a" />\n'
             '      <input name="in2" type="BSDF" nodename="b" />\n')
    _, result = import_text(_closure_doc("add", "BSDF", "oren_nayar_diffuse_bsdf", extra))
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == "ShaderNodeAddShader"
    assert [_from_node(s) for s in node.inputs] == ["a", "b"]
    extra = ('      <input name="in1" type="BSDF" nodename="a" />\n'
             '      <input name="in2" type="float" value="0.3" />\n')
    _, result = import_text(_closure_doc("multiply", "BSDF", "oren_nayar_diffuse_bsdf", extra))
    node = result.groups["G"].nodes["n"]
    ins = {s.identifier: s for s in node.inputs}
    assert node.bl_idname == "ShaderNodeMixShader"
    assert ins["Fac"].default_value == pytest.approx(0.3)
    assert (_from_node(ins["Shader"]), _from_node(ins["Shader_001"])) == ("", "a")


# -- dots pass links of any Blender socket type through ----------------------------------------------------
@pytest.mark.parametrize(("mtype", "upstream", "inputs", "want"), [
    ("color3", "add", {"in1": ("color3", "0.1, 0.2, 0.3"), "in2": ("float", "0.5")}, (0.6, 0.7, 0.8)),
    ("integer", "add", {"in1": ("integer", "3"), "in2": ("integer", "-7")}, (-4.0,) * 3),
    ("vector2", "rotate2d", {"in": ("vector2", "1, 0"), "amount": ("float", "90")}, (0.0, -1.0, 0.0)),
])
def test_dot_passes_a_link_through(mtype: str, upstream: str, inputs: dict, want: tuple):
    lines = "".join(f'      <input name="{k}" type="{t}" value="{v}" />\n' for k, (t, v) in inputs.items())
    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            f'    <{upstream} name="u" type="{mtype}">\n{lines}    </{upstream}>\n'
            f'    <dot name="n" type="{mtype}"><input name="in" type="{mtype}" nodename="u" /></dot>\n'
            f'    <output name="out" type="{mtype}" nodename="n" />\n  </nodegraph>\n</materialx>\n')
    got = _render(_import(text)).pixel(0, 0)[:3]
    assert got == pytest.approx(want, abs=1e-6)


# -- spatial: values that vary over the surface ------------------------------------------------------------
SPATIAL = {
    "place2d": ('    <texcoord name="tc" type="vector2" />\n'
                '    <place2d name="n" type="vector2">\n      <input name="texcoord" type="vector2" nodename="tc" />\n'
                '      <input name="pivot" type="vector2" value="0.4, 0.6" />\n'
                '      <input name="scale" type="vector2" value="0.7, -1.3" />\n'
                '      <input name="rotate" type="float" value="33" />\n'
                '      <input name="offset" type="vector2" value="0.1, -0.2" />\n'
                '      <input name="operationorder" type="integer" value="{order}" />\n    </place2d>\n', "vector2"),
    "ifgreater": ('    <texcoord name="tc" type="vector2" />\n'
                  '    <dotproduct name="u" type="float">\n      <input name="in1" type="vector2" nodename="tc" />\n'
                  '      <input name="in2" type="vector2" value="1, 0.5" />\n    </dotproduct>\n'
                  '    <ifgreater name="n" type="color3">\n      <input name="value1" type="float" nodename="u" />\n'
                  '      <input name="value2" type="float" value="0.75" />\n'
                  '      <input name="in1" type="color3" value="1, 0.5, 0" />\n'
                  '      <input name="in2" type="color3" value="0, 0.25, 1" />\n    </ifgreater>\n', "color3"),
    "fract": ('    <texcoord name="tc" type="vector2" />\n'
              '    <multiply name="m" type="vector2">\n      <input name="in1" type="vector2" nodename="tc" />\n'
              '      <input name="in2" type="float" value="-3.7" />\n    </multiply>\n'
              '    <fract name="n" type="vector2">\n      <input name="in" type="vector2" nodename="m" />\n'
              '    </fract>\n', "vector2"),
}


@pytest.mark.parametrize(("name", "order"), [("place2d", 0), ("place2d", 1), ("ifgreater", 0), ("fract", 0)])
def test_spatial_graphs_match_per_pixel(name: str, order: int):
    body, mtype = SPATIAL[name]
    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            + body.replace("{order}", str(order))
            + f'    <output name="out" type="{mtype}" nodename="n" />\n'
            + '    <output name="uv" type="vector2" nodename="tc" />\n  </nodegraph>\n</materialx>\n')
    result = _import(text)
    rendered = _render(result)
    # Samples land within 0.01 pixel of the centre, which moves the texcoord by up to ~2e-4: evaluate at the
    # texcoord Blender saw (the same samples render the same way every time).
    seen_uv = render_output(result, "G", "uv", 4)
    seen = set()
    for x, y in ((0, 0), (3, 0), (1, 2), (2, 3), (3, 3)):
        want = _shown(mtype, _evaluate(text, at=seen_uv.pixel(x, y)[:2]).value)
        got = rendered.pixel(x, y)[:3]
        assert _close(got, want), f"pixel {x},{y}: Blender {got}, MaterialX {want}"
        seen.add(tuple(round(v, 4) for v in want))
    assert len(seen) > 1  # the pixels really differ


# -- hand-computed: nodes the evaluator can't compute --------------------------------------------------------
def _normalmap(c, scale, n=(0.0, 0.0, 1.0), t=(1.0, 0.0, 0.0), b=(0.0, 1.0, 0.0)) -> tuple[float, float, float]:
    """mx_normalmap_vector2, in Python."""
    d = (0.0, 0.0, 1.0) if not any(c) else tuple(2 * v - 1 for v in c)
    v = [t[i] * d[0] * scale[0] + b[i] * d[1] * scale[1] + n[i] * d[2] for i in range(3)]
    length = math.sqrt(sum(x * x for x in v))
    return tuple(x / length for x in v)


NORMALMAP_CASES = [
    ((0.6, 0.45, 0.9), "1.0", None), ((0.3, 0.8, 0.85), "2.0", None), ((0.6, 0.45, 0.9), "0.5, 1.5", None),
    ((0.5, 0.5, 1.0), "3.0", None), ((0.0, 0.0, 0.0), "1.0", None),
    ((0.7, 0.2, 0.6), "1.5", ((0.2, 0.1, 0.97), (0.9, -0.3, 0.1), (0.05, 0.8, -0.3))),
    ((0.1, 0.95, 0.4), "0.5, -2.0", ((-0.6, 0.0, 0.8), (0.0, 1.0, 0.0), (0.8, 0.1, 0.6))),
]


@pytest.mark.parametrize(("value", "scale", "frame"), NORMALMAP_CASES)
def test_normalmap(value, scale: str, frame):
    """Unset frames are the planner's geometric defaults: on the test plane N = +Z, T = +X (the UV map's u) and
    B = normalize(cross(N, T)) = +Y. Given frames need not be orthonormal."""
    s = tuple(float(v) for v in scale.split(","))
    mtype, nodedef = ("float", "ND_normalmap_float") if len(s) == 1 else ("vector2", "ND_normalmap_vector2")
    inputs = {"in": ("vector3", ", ".join(map(str, value))), "scale": (mtype, scale)}
    if frame is not None:
        for name, vec in zip(("normal", "tangent", "bitangent"), frame, strict=True):
            inputs[name] = ("vector3", ", ".join(map(str, vec)))
    got = _one("normalmap", "vector3", inputs, nodedef=nodedef)
    want = _normalmap(value, s if len(s) == 2 else s * 2, *(frame or ()))
    assert got == pytest.approx(want, abs=1e-5)


@pytest.mark.parametrize(("category", "spaces"), [("transformpoint", ("model", "world")),
                                                   ("transformpoint", ("world", "object")),
                                                   ("transformvector", ("object", "world")),
                                                   ("transformnormal", ("model", "world")),
                                                   ("transformnormal", ("world", "world")),
                                                   ("transformpoint", ("", "world"))])
def test_space_transforms_on_a_moved_object(category: str, spaces: tuple[str, str]):
    import bpy
    from mathutils import Euler, Matrix, Vector
    from mtlx_bridge.addon.tools.preview import group_output_material
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    vec = Vector((0.3, -0.4, 1.2))
    text = one_node_document(category, "vector3", {"in": ("vector3", "0.3, -0.4, 1.2")})
    ports = "".join(f'      <input name="{p}" type="string" value="{s}" />\n'
                    for p, s in zip(("fromspace", "tospace"), spaces, strict=True))
    text = text.replace(f"    </{category}>", f"{ports}    </{category}>")
    result = _import(text)
    scene = setup_recipe_scene(group_output_material(result.groups["G"], "out"), size=4)
    obj = next(o for o in scene.objects if o.type == "MESH")
    obj.location, obj.rotation_euler, obj.scale = (0.1, 0.2, 0.0), (0.0, 0.0, 0.5), (1.5, 2.0, 1.0)
    model = Matrix.LocRotScale(obj.location, Euler(obj.rotation_euler), obj.scale)
    got = render(scene).pixel(1, 1)[:3]
    bpy.data.batch_remove([obj])
    m = {("model", "world"): model, ("object", "world"): model, ("world", "object"): model.inverted()}.get(spaces)
    if m is None:
        want = vec  # the same space, or an empty name: passed through unchanged (not even normalised)
    elif category == "transformpoint":
        want = m @ vec
    elif category == "transformvector":
        want = m.to_3x3() @ vec
    else:
        want = (m.to_3x3().inverted().transposed() @ vec).normalized()
    assert got == pytest.approx(tuple(want), abs=1e-5)


def test_reflect_default_normal_is_the_surface_normal():
    text = one_node_document("reflect", "vector3", {"in": ("vector3", "0.1, 0.2, -1")})
    want = _shown("vector3", _evaluate(text, at=(0.5, 0.5)).value)
    assert want == pytest.approx((0.1, 0.2, 1.0))
    assert _render(_import(text)).pixel(1, 1)[:3] == pytest.approx(want, abs=1e-5)


def _material_doc(body: str, surface: str, displacement: str = "") -> str:
    disp = (f'    <input name="displacementshader" type="displacementshader" nodename="{displacement}" />\n'
            if displacement else "")
    return ('<?xml version="1.0"?>\n<materialx version="1.39">\n' + body
            + '  <surfacematerial name="M" type="material">\n'
            f'    <input name="surfaceshader" type="surfaceshader" nodename="{surface}" />\n{disp}'
            "  </surfacematerial>\n</materialx>\n")


@pytest.mark.parametrize(("mix", "weight"), [(0.3, 0.3), (1.0, 1.0), (1.5, 1.0), (-0.5, 0.0)])
def test_mix_of_unlit_surfaces_renders_the_blend(mix: float, weight: float):
    """Within [0, 1] exact; outside, Blender clamps the weight (the recipe's documented caveat)."""
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    body = ('  <surface_unlit name="a" type="surfaceshader">\n'
            '    <input name="emission_color" type="color3" value="1, 0, 0.5" />\n  </surface_unlit>\n'
            '  <surface_unlit name="b" type="surfaceshader">\n'
            '    <input name="emission_color" type="color3" value="0, 1, 0.25" />\n  </surface_unlit>\n'
            '  <mix name="m" type="surfaceshader">\n    <input name="fg" type="surfaceshader" nodename="a" />\n'
            '    <input name="bg" type="surfaceshader" nodename="b" />\n'
            f'    <input name="mix" type="float" value="{mix}" />\n  </mix>\n')
    report, result = import_text(_material_doc(body, "m"))
    if report.unsupported:
        pytest.skip("surface_unlit is not mapped yet")
    got = render(setup_recipe_scene(next(iter(result.materials.values())), size=4)).pixel(1, 1)[:3]
    want = tuple(weight * a + (1 - weight) * b for a, b in zip((1, 0, 0.5), (0, 1, 0.25), strict=True))
    assert got == pytest.approx(want, abs=1e-5)


def test_mix_and_dot_of_displacements_are_vector_nodes():
    """The shading family's displacement is the Displacement node's vector, so mix and dot act on vectors."""
    body = "".join(f'  <displacement name="{n}" type="displacementshader">\n'
                   f'    <input name="displacement" type="float" value="{v}" />\n  </displacement>\n'
                   for n, v in (("a", 0.2), ("b", 0.6)))
    body += ('  <mix name="m" type="displacementshader">\n'
             '    <input name="fg" type="displacementshader" nodename="a" />\n'
             '    <input name="bg" type="displacementshader" nodename="b" />\n'
             '    <input name="mix" type="float" value="0.3" />\n  </mix>\n'
             '  <dot name="d" type="displacementshader">\n'
             '    <input name="in" type="displacementshader" nodename="m" />\n  </dot>\n'
             '  <surface_unlit name="s" type="surfaceshader" />\n')
    report, result = import_text(_material_doc(body, "s", "d"))
    assert result is not None, report.errors
    tree = next(iter(result.materials.values())).node_tree
    links = {(link.from_node.name, link.to_node.name, link.to_socket.identifier) for link in tree.links
             if link.is_valid}
    assert tree.nodes["m"].bl_idname == "ShaderNodeMix"
    assert {("b", "m", "A_Vector"), ("a", "m", "B_Vector"), ("m", "d", "Vector")} <= links
    assert any(f == "d" and to == "Displacement" for f, _, to in links)
