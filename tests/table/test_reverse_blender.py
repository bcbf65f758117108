"""Blender's colour nodes, textures and table lookups as MaterialX graphs, no Blender: a hand-built gathered tree
(Texture Coordinate UV -> the node -> Group Output) goes through the export passes (expand_natives, the
unmapper), and the written document, evaluated by the core at points of the UV square, gives what Blender's
formulas (Cycles' SVM kernel, written out again here in plain Python) give, within 1e-5 (relative above 1).
"""

from __future__ import annotations

import colorsys
import itertools
import math

import pytest

TOL = 1e-5
POINTS = [(u / 6.0 + 0.03, v / 6.0 + 0.05) for u in range(6) for v in range(6)]


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _sock(ident, kind, value=None, links=(), from_kind=""):
    from mtlx_bridge.addon.exp.records import GSocket

    return GSocket(ident, ident, kind, value, True, list(links), from_kind or ("VECTOR" if links else ""))


def _export(node, output: str, out_kind: str, extra=()):
    """The tree uv -> node (its inputs as given) -> Group Output 'out', exported; returns the document."""
    from mtlx_bridge.addon.exp.natives import expand_natives
    from mtlx_bridge.addon.exp.records import GInterfaceSocket, GNode, GTree
    from mtlx_bridge.addon.exp.unmap import Unmapper
    from mtlx_bridge.addon.table.reverse import reverse_node
    from mtlx_bridge.mtlx_core.model import Document

    library = _library()
    uv = GNode("uv", "ShaderNodeTexCoord", outputs=[_sock("UV", "VECTOR", from_kind="VECTOR")])
    for o in node.outputs:
        o.from_kind = out_kind if o.identifier == output else o.from_kind
    socket_type = {"RGBA": "NodeSocketColor", "VALUE": "NodeSocketFloat", "VECTOR": "NodeSocketVector"}[out_kind]
    gout = GNode("out", "NodeGroupOutput", inputs=[_sock("Socket_0", out_kind, links=[(node.name, output)],
                                                         from_kind=out_kind)])
    tree = GTree("G", "group", interface=[GInterfaceSocket("Socket_0", "out", "OUTPUT", socket_type)],
                 nodes=[uv, *extra, node, gout])
    trees = {"G": tree}
    done = expand_natives(trees, library)
    unmapper = Unmapper(trees, library, reverse=lambda n: reverse_node(n, library))
    doc = Document()
    graph = unmapper.graph_element(tree, "G", doc)
    if graph not in doc.children:
        doc.add(graph)
    assert unmapper.report.unsupported == [], unmapper.report.unsupported
    return doc, done


def _values(doc):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator

    ev = Evaluator(doc, _library())
    out = []
    for at in POINTS:
        v = ev.evaluate_path("G/out", at=at).value
        out.append(tuple(v) if isinstance(v, (tuple, list)) else (v,))
    return out


def _check(doc, expected):
    got = _values(doc)
    # float32 evaluation: relative above 1
    worst = max(abs(a - b) / max(1.0, abs(b)) for g, e in zip(got, expected, strict=True)
                for a, b in zip(g, e, strict=False))
    assert worst <= TOL, worst


def _node(bl_idname, inputs, outputs, **props):
    from mtlx_bridge.addon.exp.records import GNode

    return GNode("n", bl_idname, props=props, inputs=inputs, outputs=outputs)


UV = [("uv", "UV")]


# -- Mix blends ------------------------------------------------------------------------------------------------
def _hsv(c):
    return colorsys.rgb_to_hsv(*c)


def _rgb(h, s, v):
    return colorsys.hsv_to_rgb(h % 1.0, s, v)


def _lerp(a, b, t):
    return tuple(x * (1 - t) + y * t for x, y in zip(a, b, strict=True))


def _blend(blend, t, a, b):
    """Cycles' svm_mix for one blend type (color_util.h), re-derived per channel."""
    if blend == "EXCLUSION":
        return tuple(max(x, 0.0) for x in _lerp(a, tuple(x + y - 2 * x * y for x, y in zip(a, b, strict=True)), t))
    if blend == "SOFT_LIGHT":
        scr = tuple(1 - (1 - y) * (1 - x) for x, y in zip(a, b, strict=True))
        return tuple((1 - t) * x + t * ((1 - x) * y * x + x * s) for x, y, s in zip(a, b, scr, strict=True))
    if blend == "LINEAR_LIGHT":
        return tuple(x + t * (2 * y - 1) for x, y in zip(a, b, strict=True))
    if blend == "DODGE":
        out = []
        for x, y in zip(a, b, strict=True):
            tmp = 1 - t * y
            out.append(x if x == 0 else (1.0 if tmp <= 0 else min(x / tmp, 1.0)))
        return tuple(out)
    if blend == "BURN":
        out = []
        for x, y in zip(a, b, strict=True):
            tmp = 1 - t + t * y
            out.append(0.0 if tmp <= 0 else min(max(1 - (1 - x) / tmp, 0.0), 1.0))
        return tuple(out)
    ha, hb = _hsv(a), _hsv(b)
    if blend == "HUE":
        return _lerp(a, _rgb(hb[0], ha[1], ha[2]), t) if hb[1] != 0 else a
    if blend == "SATURATION":
        return _rgb(ha[0], (1 - t) * ha[1] + t * hb[1], ha[2]) if ha[1] != 0 else a
    if blend == "VALUE":
        return _rgb(ha[0], ha[1], (1 - t) * ha[2] + t * hb[2])
    if blend == "COLOR":
        return _lerp(a, _rgb(hb[0], hb[1], ha[2]), t) if hb[1] != 0 else a
    raise AssertionError(blend)


@pytest.mark.parametrize("blend", ["EXCLUSION", "SOFT_LIGHT", "LINEAR_LIGHT", "DODGE", "BURN", "HUE", "SATURATION",
                                   "VALUE", "COLOR"])
@pytest.mark.parametrize("a_linked", [True, False])
def test_mix_blends(blend, a_linked):
    b_const, a_const = (0.9, 0.35, 0.6), (0.3, 0.8, 0.45)
    inputs = [_sock("Factor_Float", "VALUE", 0.65), _sock("A_Color", "RGBA", (*a_const, 1.0), UV if a_linked else ()),
              _sock("B_Color", "RGBA", (*b_const, 1.0), () if a_linked else UV)]
    node = _node("ShaderNodeMix", inputs, [_sock("Result_Color", "RGBA")], data_type="RGBA", blend_type=blend,
                 clamp_factor=True, clamp_result=False, factor_mode="UNIFORM")
    doc, _ = _export(node, "Result_Color", "RGBA")
    expected = []
    for u, v in POINTS:
        uvc = (u, v, 0.0)
        a, b = (uvc, b_const) if a_linked else (a_const, uvc)
        expected.append(_blend(blend, 0.65, a, b))
    _check(doc, expected)


# -- Bright/Contrast, HSV ---------------------------------------------------------------------------------------
def test_bright_contrast():
    node = _node("ShaderNodeBrightContrast", [_sock("Color", "RGBA", None, UV), _sock("Bright", "VALUE", 0.1),
                                              _sock("Contrast", "VALUE", 0.7)], [_sock("Color", "RGBA")])
    doc, _ = _export(node, "Color", "RGBA")
    _check(doc, [tuple(max(1.7 * c + 0.1 - 0.35, 0.0) for c in (u, v, 0.0)) for u, v in POINTS])


def test_hue_saturation_value():
    node = _node("ShaderNodeHueSaturation", [_sock("Hue", "VALUE", 0.62), _sock("Saturation", "VALUE", 1.3),
                                             _sock("Value", "VALUE", 0.8), _sock("Fac", "VALUE", 0.9),
                                             _sock("Color", "RGBA", None, UV)], [_sock("Color", "RGBA")])
    doc, _ = _export(node, "Color", "RGBA")
    expected = []
    for u, v in POINTS:
        h, s, val = _hsv((u, v, 0.0))
        out = _rgb((h + 0.62 + 0.5) % 1.0, min(max(s * 1.3, 0.0), 1.0), val * 0.8)
        expected.append(tuple(max(c, 0.0) for c in _lerp((u, v, 0.0), out, 0.9)))
    _check(doc, expected)


# -- Map Range ------------------------------------------------------------------------------------------------
def _map_range_node(interpolation, clamp):
    from mtlx_bridge.addon.exp.records import GNode

    sep = GNode("sep", "ShaderNodeSeparateXYZ", inputs=[_sock("Vector", "VECTOR", None, UV)],
                outputs=[_sock("X", "VALUE", from_kind="VALUE")])
    inputs = [_sock("Value", "VALUE", 0.0, [("sep", "X")], "VALUE"), _sock("From Min", "VALUE", 0.1),
              _sock("From Max", "VALUE", 0.9), _sock("To Min", "VALUE", 2.0), _sock("To Max", "VALUE", -1.0),
              _sock("Steps", "VALUE", 3.0)]
    return _node("ShaderNodeMapRange", inputs, [_sock("Result", "VALUE")], data_type="FLOAT",
                 interpolation_type=interpolation, clamp=clamp), sep


@pytest.mark.parametrize("interpolation", ["STEPPED", "SMOOTHERSTEP"])
def test_map_range_stepped_smootherstep(interpolation):
    node, sep = _map_range_node(interpolation, True)
    doc, _ = _export(node, "Result", "VALUE", [sep])
    expected = []
    for u, _v in POINTS:
        f = (u - 0.1) / 0.8
        if interpolation == "STEPPED":
            f = math.floor(f * 4.0) / 3.0
            r = min(max(2.0 + f * -3.0, -1.0), 2.0)
        else:
            x = min(max(f, 0.0), 1.0)
            r = 2.0 + x * x * x * (x * (x * 6 - 15) + 10) * -3.0
        expected.append((r,))
    _check(doc, expected)


# -- Color Ramp and curves: Cycles' tables --------------------------------------------------------------------
def _ramp_table(elements, constant):
    """A colour band sampled at i / 256 (i = 0..256) as gather records it (linear or constant between elements)."""
    out = []
    for i in range(257):
        x = i / 256.0
        if x <= elements[0][0]:
            out.append(elements[0][1])
            continue
        for (p0, c0), (p1, c1) in itertools.pairwise(elements):
            if p0 <= x < p1 or (x >= p1 and (p1, c1) == elements[-1]):
                if x >= p1:
                    out.append(c1)
                elif constant:
                    out.append(c0)
                else:
                    out.append(_lerp(c0, c1, (x - p0) / (p1 - p0)))
                break
    return out


def _cycles_lookup(table, f, interpolate):
    """Cycles' rgb_ramp_lookup without extrapolation."""
    f = min(max(f, 0.0), 1.0) * (len(table) - 1)
    i = min(int(f), len(table) - 1)
    t = f - i
    a = table[i]
    if interpolate and t > 0:
        a = _lerp(a, table[i + 1], t)
    return a


@pytest.mark.parametrize("constant", [False, True])
def test_color_ramp_from_its_table(constant):
    from mtlx_bridge.addon.exp.records import GNode

    elements = [(0.1, (1.0, 0.0, 0.2, 1.0)), (0.45, (0.2, 0.9, 0.1, 0.5)), (0.8, (0.0, 0.3, 1.0, 1.0))]
    table = _ramp_table(elements, constant)
    sep = GNode("sep", "ShaderNodeSeparateXYZ", inputs=[_sock("Vector", "VECTOR", None, UV)],
                outputs=[_sock("X", "VALUE", from_kind="VALUE")])
    node = _node("ShaderNodeValToRGB", [_sock("Fac", "VALUE", 0.5, [("sep", "X")], "VALUE")],
                 [_sock("Color", "RGBA"), _sock("Alpha", "VALUE")])
    node.lut = {"interpolate": not constant, "samples": table}
    doc, _ = _export(node, "Color", "RGBA", [sep])
    _check(doc, [_cycles_lookup(table, u, not constant)[:3] for u, _v in POINTS])
    ramp_nodes = sum(1 for el in doc.walk() if getattr(el, "tag", "") in ("mix", "ifgreatereq"))
    assert ramp_nodes <= 8  # knots only where the table bends, not one per sample


@pytest.mark.slow  # sqrt bends everywhere: about 15 s of evaluating a large exported graph at every point
def test_rgb_curves_from_its_table():
    samples = [(math.sqrt(i / 256.0), (i / 256.0) ** 2, 1.0 - i / 256.0) for i in range(257)]
    node = _node("ShaderNodeRGBCurve", [_sock("Fac", "VALUE", 0.8), _sock("Color", "RGBA", None, UV)],
                 [_sock("Color", "RGBA")])
    node.lut = {"samples": samples, "min_x": 0.0, "max_x": 1.0, "extrapolate": False}
    doc, _ = _export(node, "Color", "RGBA")
    expected = []
    for u, v in POINTS:
        looked = [_cycles_lookup(samples, c, True)[i] for i, c in enumerate((u, v, 0.0))]
        expected.append(_lerp((u, v, 0.0), looked, 0.8))
    # sqrt is curved everywhere: the knots keep the table within 1e-6, so the bound holds
    _check(doc, expected)


def test_ramp_without_its_table_is_unsupported():
    from mtlx_bridge.addon.table.reverse import expansion

    node = _node("ShaderNodeValToRGB", [_sock("Fac", "VALUE", 0.5)], [_sock("Color", "RGBA")])
    assert expansion(node, _library()) is None


# -- textures ---------------------------------------------------------------------------------------------------
def _gradient(kind, x, y, z):
    """Cycles' svm_gradient, before the clamp."""
    if kind == "LINEAR":
        return x
    if kind == "QUADRATIC":
        return max(x, 0) ** 2
    if kind == "EASING":
        r = min(max(x, 0), 1)
        return 3 * r * r - 2 * r * r * r
    if kind == "DIAGONAL":
        return (x + y) / 2
    if kind == "RADIAL":
        return math.atan2(y, x) / (2 * math.pi) + 0.5
    r = max(0.999999 - math.sqrt(x * x + y * y + z * z), 0)
    return r * r if kind == "QUADRATIC_SPHERE" else r


@pytest.mark.parametrize("kind", ["LINEAR", "QUADRATIC", "EASING", "DIAGONAL", "RADIAL", "QUADRATIC_SPHERE",
                                  "SPHERICAL"])
def test_gradient(kind):
    from mtlx_bridge.addon.exp.records import GNode

    # The point (2u - 1, 2v - 1, 0.3): every type sees negative and positive coordinates.
    mp = GNode("mp", "ShaderNodeVectorMath", props={"operation": "MULTIPLY_ADD"},
               inputs=[_sock("Vector", "VECTOR", None, UV), _sock("Vector_001", "VECTOR", (2.0, 2.0, 0.0)),
                       _sock("Vector_002", "VECTOR", (-1.0, -1.0, 0.3))],
               outputs=[_sock("Vector", "VECTOR", from_kind="VECTOR")])
    node = _node("ShaderNodeTexGradient", [_sock("Vector", "VECTOR", None, [("mp", "Vector")])],
                 [_sock("Color", "RGBA"), _sock("Fac", "VALUE")], gradient_type=kind)
    doc, _ = _export(node, "Fac", "VALUE", [mp])
    expected = []
    for u, v in POINTS:
        x, y, z = 2 * u - 1, 2 * v - 1, 0.3
        f = _gradient(kind, x, y, z)
        expected.append((min(max(f, 0.0), 1.0),))
    _check(doc, expected)


def test_checker():
    node = _node("ShaderNodeTexChecker", [_sock("Vector", "VECTOR", None, UV), _sock("Color1", "RGBA", (1, 0.5, 0, 1)),
                                          _sock("Color2", "RGBA", (0, 0.2, 0.9, 1)), _sock("Scale", "VALUE", 7.0)],
                 [_sock("Color", "RGBA"), _sock("Fac", "VALUE")])
    doc, _ = _export(node, "Color", "RGBA")
    expected = []
    for u, v in POINTS:
        cells = sum(math.floor((c * 7.0 + 1e-6) * 0.999999) for c in (u, v, 0.0))
        expected.append((1, 0.5, 0) if cells % 2 else (0, 0.2, 0.9))
    _check(doc, expected)


@pytest.mark.parametrize(("dims", "detail", "normalize"), [("3D", 0.0, False), ("3D", 2.0, True),
                                                          ("3D", 1.5, True), ("2D", 2.5, False)])
def test_noise_as_octaves_of_materialx_noise(dims, detail, normalize):
    """Blender's fBm over MaterialX's own Perlin noise (mtlx_core/noise.py): the octave sum, normalisation and
    fractional detail around it are what Blender computes."""
    from mtlx_bridge.mtlx_core import noise as mxnoise

    node = _node("ShaderNodeTexNoise", [_sock("Vector", "VECTOR", None, UV), _sock("Scale", "VALUE", 3.0),
                                        _sock("Detail", "VALUE", detail), _sock("Roughness", "VALUE", 0.6),
                                        _sock("Lacunarity", "VALUE", 2.0), _sock("Distortion", "VALUE", 0.0)],
                 [_sock("Fac", "VALUE"), _sock("Color", "RGBA")], noise_dimensions=dims, noise_type="FBM",
                 normalize=normalize)
    doc, _ = _export(node, "Fac", "VALUE")
    perlin = mxnoise.perlin_float  # MaterialX's Perlin noise of a 2D or 3D point
    expected = []
    for u, v in POINTS:
        p = (u * 3.0, v * 3.0, 0.0) if dims == "3D" else (u * 3.0, v * 3.0)
        total, amp, maxamp, scale = 0.0, 1.0, 0.0, 1.0
        for _i in range(int(detail) + 1):
            total += perlin(tuple(c * scale for c in p)) * amp
            maxamp += amp
            amp *= 0.6
            scale *= 2.0
        rmd = detail - math.floor(detail)
        one = 0.5 * total / maxamp + 0.5 if normalize else total
        if rmd:
            total2 = total + perlin(tuple(c * scale for c in p)) * amp
            two = 0.5 * total2 / (maxamp + amp) + 0.5 if normalize else total2
            one = one * (1 - rmd) + two * rmd
        expected.append((one,))
    _check(doc, expected)


# -- Math and Vector Math ------------------------------------------------------------------------------------
def _trunc(x):
    return float(math.trunc(x))


_MATH = {  # Cycles' svm_math for a = 4u - 2 (linked), b, c (values)
    "INVERSE_SQRT": lambda a, b, c: 1 / math.sqrt(a) if a > 0 else 0.0,
    "COMPARE": lambda a, b, c: 1.0 if abs(a - b) <= max(c, 1e-5) else 0.0,
    "SMOOTH_MIN": lambda a, b, c: min(a, b) - (max(c - abs(a - b), 0) / c) ** 3 * c / 6,
    "SMOOTH_MAX": lambda a, b, c: -(min(-a, -b) - (max(c - abs(a - b), 0) / c) ** 3 * c / 6),
    "TRUNC": lambda a, b, c: _trunc(a),
    "MODULO": lambda a, b, c: math.fmod(a, b),
    "WRAP": lambda a, b, c: a - (b - c) * math.floor((a - c) / (b - c)),
    "SNAP": lambda a, b, c: math.floor(a / b) * b,
    "PINGPONG": lambda a, b, c: abs(((a - b) / (2 * b) - math.floor((a - b) / (2 * b))) * 2 * b - b),
    "ARCTANGENT": lambda a, b, c: math.atan(a),
    "SINH": lambda a, b, c: math.sinh(a), "COSH": lambda a, b, c: math.cosh(a),
    "TANH": lambda a, b, c: math.tanh(a),
    "RADIANS": lambda a, b, c: math.radians(a), "DEGREES": lambda a, b, c: math.degrees(a),
}


@pytest.mark.parametrize("op", sorted(_MATH))
def test_math_operations(op):
    from mtlx_bridge.addon.exp.records import GNode

    lin = GNode("lin", "ShaderNodeMath", props={"operation": "MULTIPLY_ADD", "use_clamp": False},
                inputs=[_sock("Value", "VALUE", 0.0, [("sep", "X")], "VALUE"), _sock("Value_001", "VALUE", 4.0),
                        _sock("Value_002", "VALUE", -2.0)], outputs=[_sock("Value", "VALUE", from_kind="VALUE")])
    sep = GNode("sep", "ShaderNodeSeparateXYZ", inputs=[_sock("Vector", "VECTOR", None, UV)],
                outputs=[_sock("X", "VALUE", from_kind="VALUE")])
    node = _node("ShaderNodeMath", [_sock("Value", "VALUE", 0.0, [("lin", "Value")], "VALUE"),
                                    _sock("Value_001", "VALUE", 0.7), _sock("Value_002", "VALUE", -0.4 if op == "WRAP"
                                                                           else 0.9)],
                 [_sock("Value", "VALUE")], operation=op, use_clamp=False)
    doc, _ = _export(node, "Value", "VALUE", [sep, lin])
    c = -0.4 if op == "WRAP" else 0.9
    _check(doc, [(_MATH[op](4 * u - 2, 0.7, c),) for u, _v in POINTS])


def _norm(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v) if n else (0.0, 0.0, 0.0)


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b, strict=True))


def _refract(i, n, eta):
    n = _norm(n)
    d = _dot(n, i)
    k = 1 - eta * eta * (1 - d * d)
    return (0.0, 0.0, 0.0) if k < 0 else tuple(eta * x - (eta * d + math.sqrt(k)) * y for x, y in zip(i, n,
                                                                                                        strict=True))


_VMATH = {
    "PROJECT": lambda a, b, c: tuple(x * _dot(a, b) / _dot(b, b) for x in b),
    "REFLECT": lambda a, b, c: tuple(x - 2 * _dot(_norm(b), a) * y for x, y in zip(a, _norm(b), strict=True)),
    "REFRACT": lambda a, b, c: _refract(a, b, 1.4),
    "FACEFORWARD": lambda a, b, c: a if _dot(c, b) < 0 else tuple(-x for x in a),
    "MODULO": lambda a, b, c: tuple(math.fmod(x, y) for x, y in zip(a, b, strict=True)),
    "WRAP": lambda a, b, c: tuple(x - (y - z) * math.floor((x - z) / (y - z)) for x, y, z in zip(a, b, c,
                                                                                                   strict=True)),
    "SNAP": lambda a, b, c: tuple(math.floor(x / y) * y for x, y in zip(a, b, strict=True)),
}


@pytest.mark.parametrize("op", sorted(_VMATH))
def test_vector_math_operations(op):
    from mtlx_bridge.addon.exp.records import GNode

    lin = GNode("lin", "ShaderNodeVectorMath", props={"operation": "MULTIPLY_ADD"},
                inputs=[_sock("Vector", "VECTOR", None, UV), _sock("Vector_001", "VECTOR", (4.0, 3.0, 0.0)),
                        _sock("Vector_002", "VECTOR", (-2.0, -1.2, 0.35))],
                outputs=[_sock("Vector", "VECTOR", from_kind="VECTOR")])
    b, c = (0.3, -0.8, 0.5), (0.9, 0.2, -0.3)
    node = _node("ShaderNodeVectorMath", [_sock("Vector", "VECTOR", None, [("lin", "Vector")]),
                                          _sock("Vector_001", "VECTOR", b), _sock("Vector_002", "VECTOR", c),
                                          _sock("Scale", "VALUE", 1.4)],
                 [_sock("Vector", "VECTOR"), _sock("Value", "VALUE")], operation=op)
    doc, _ = _export(node, "Vector", "VECTOR", [lin])
    _check(doc, [_VMATH[op]((4 * u - 2, 3 * v - 1.2, 0.35), b, c) for u, v in POINTS])


@pytest.mark.slow  # a fresh Python process per module
@pytest.mark.parametrize("first", ["reverse_graph", "reverse_color", "reverse_textures", "reverse_math",
                                   "reverse_index", "reverse_nodes"])
def test_each_module_imports_first(first):
    """A fresh process importing one of the reverse modules before the others (no import cycle between them),
    and gather's properties include what the new mappings read."""
    import subprocess
    import sys

    from tests.conftest import ROOT

    code = ("import importlib.util\n"
            "spec = importlib.util.spec_from_file_location('mtlx_bridge_cli', 'addon/cli.py')\n"
            "cli = importlib.util.module_from_spec(spec)\nspec.loader.exec_module(cli)\ncli.load_package()\n"
            f"import mtlx_bridge.addon.table.{first}\n"
            "from mtlx_bridge.addon.table.reverse import selecting_props\n"
            "from mtlx_bridge.mtlx_core.library import load_library\n"
            "props = selecting_props(load_library())\n"
            "assert {'noise_dimensions', 'gradient_type', 'wave_profile', 'turbulence_depth'} <= props, props\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr


# -- Texture Coordinate Camera and Window (exp/camera_coords.py gives the node the camera's rows) ---------------
@pytest.mark.parametrize("output", ["Camera", "Window"])
def test_texcoord_camera_and_window(output):
    """The rows written as dot products of world position (the core's is (u, v, 0)): each channel
    dot(row, P) + d, Window's x and y divided by its w and its z 0."""
    from mtlx_bridge.addon.exp.camera_coords import CameraView, attach_camera, camera_rows, window_rows
    from mtlx_bridge.addon.exp.records import GTree

    to_camera = [[0.9, -0.3, 0.1, -0.4], [0.3, 0.95, 0.05, 0.7], [-0.1, 0.0, 0.99, -5.0], [0, 0, 0, 1]]
    projection_view = [[1.2, 0.1, -0.3, 0.4], [0.05, 1.9, 0.2, -0.1], [0, 0.1, -1, 4], [0.02, -0.1, -0.99, 5.2]]
    view = CameraView("Cam", 1, (64, 48), camera_rows(to_camera), window_rows(projection_view))
    node = _node("ShaderNodeTexCoord", [], [_sock(o, "VECTOR") for o in ("UV", "Camera", "Window")])
    node.output(output).from_kind = "VECTOR"
    attach_camera({"G": GTree("G", "group", nodes=[node])}, lambda: view)
    doc, _done = _export(node, output, "VECTOR")
    expected = []
    for u, v in POINTS:
        if output == "Camera":
            x, y, z = (sum(a * b for a, b in zip(row, (u, v, 0.0, 1.0), strict=True)) for row in to_camera[:3])
            expected.append((x, y, -z))
        else:
            h = [sum(a * b for a, b in zip(row, (u, v, 0.0, 1.0), strict=True)) for row in projection_view]
            expected.append((h[0] / h[3] * 0.5 + 0.5, h[1] / h[3] * 0.5 + 0.5, 0.0))
    _check(doc, expected)
