"""Constant evaluation through nested nodegraphs, functional nodegraph implementations and the operator table.

Expected values are computed by hand from the spec and the genglsl sources, never by running the evaluator.
Most tests use the MaterialX 1.39.5 package's libraries (``stdlib`` fixture), so the PyMaterialX cross-checks
look at the same definitions; the samples and the CLI use the default library search.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mtlx_core import evaluate_ops
from mtlx_core.errors import MtlxEvalError, MtlxUsageError
from mtlx_core.evaluate import Evaluator, Result
from mtlx_core.library import load_library
from mtlx_core.read import read_file, read_string
from mtlx_core.values import VECTOR_SIZES, parse_value
from tests.conftest import DATA, SAMPLES

mx = pytest.importorskip("MaterialX")
MX_LIBRARIES = Path(mx.__file__).parent / "libraries"
EVAL_DATA = DATA / "eval"


@pytest.fixture(scope="module")
def stdlib():
    """The MaterialX 1.39.5 package's own data libraries (stdlib, pbrlib, …)."""
    return load_library([MX_LIBRARIES])


def document(body: str):
    return read_string(f'<?xml version="1.0"?>\n<materialx version="1.39">\n{body}\n</materialx>\n')


def node(category: str, type_name: str, *inputs: tuple[str, str, str], name: str = "n", attrs: str = "") -> str:
    text = "".join(f'<input name="{n}" type="{t}" value="{v}" />' for n, t, v in inputs)
    return f'<{category} name="{name}" type="{type_name}"{attrs}>{text}</{category}>'


def evaluate(body: str, library, path: str = "n", at=None) -> Result:
    return Evaluator(document(body), library).evaluate_path(path, at=at)


class F32(float):
    """An expected value printed with 9 significant digits from a float32 computation (a C transcription of
    mx_noise.glsl): compared to that precision."""


def assert_value(actual, expected) -> None:
    if isinstance(expected, F32):
        assert math.isclose(actual, expected, rel_tol=2e-8), (actual, expected)
    elif isinstance(expected, str):
        assert actual == expected
    elif isinstance(expected, tuple):
        assert isinstance(actual, tuple) and len(actual) == len(expected), (actual, expected)
        for a, e in zip(actual, expected, strict=True):
            assert_value(a, e)
    elif isinstance(expected, (bool, int)) and not isinstance(expected, float):
        assert actual == expected and type(actual) is type(expected), (actual, expected)
    else:
        assert math.isclose(actual, expected, rel_tol=1e-9, abs_tol=1e-12), (actual, expected)


# -- the nested samples, values stated in their comments -----------------------------------------------------
@pytest.mark.parametrize(("sample", "path", "expected"), [
    ("nested_seed.mtlx", "parentNG/parentNGOutput", (0.2, 1.0, 0.2)),
    ("nested_three_level.mtlx", "topNG/topOut", (0.0625, 0.05625, 0.325)),
    ("nested_three_level.mtlx", "topNG/topPass", (0.2, 0.4, 0.6)),
    ("nested_material.mtlx", "shadingNG/baseColorOut", (0.64, 0.32, 0.16)),
    ("nested_material.mtlx", "shadingNG/roughnessOut", 0.35),
])
def test_nested_samples(library, sample, path, expected):
    result = Evaluator(read_file(SAMPLES / sample), library).evaluate_path(path)
    assert result.type == ("float" if isinstance(expected, float) else "color3")
    assert_value(result.value, expected)


def test_inputs_and_nodes_are_paths_too(library):
    doc = read_file(SAMPLES / "nested_three_level.mtlx")
    ev = Evaluator(doc, library)
    assert_value(ev.evaluate_path("topNG/midNG/leafNG/scaled").value, (0.2, 0.4, 0.6))
    assert_value(ev.evaluate_path("topNG/midNG/leafNG/leafIn").value, (0.1, 0.2, 0.3))
    assert_value(ev.evaluate_port(doc.descendant("topNG/topOut")).value, (0.0625, 0.05625, 0.325))


# -- one node per category, hand-computed -------------------------------------------------------------------
M3 = "1,2,3, 4,5,6, 7,8,9"
SHEAR = "1,2,0, 0,1,0, 0,0,1"
CASES = [
    # math
    ("add", "float", [("in1", "float", "0.25"), ("in2", "float", "0.5")], 0.75),
    ("add", "integer", [("in1", "integer", "3"), ("in2", "integer", "4")], 7),
    ("add", "color3", [("in1", "color3", "0.1, 0.2, 0.3"), ("in2", "float", "0.5")], (0.6, 0.7, 0.8)),
    ("add", "matrix33", [("in1", "matrix33", M3), ("in2", "float", "1")], tuple(float(i) for i in range(2, 11))),
    ("subtract", "vector3", [("in1", "vector3", "1, 2, 3"), ("in2", "vector3", "0.5, 0.5, 0.5")], (0.5, 1.5, 2.5)),
    ("subtract", "integer", [("in1", "integer", "2"), ("in2", "integer", "5")], -3),
    ("multiply", "color3", [("in1", "color3", "0.2, 0.4, 0.6"), ("in2", "float", "0.5")], (0.1, 0.2, 0.3)),
    ("multiply", "matrix33", [("in1", "matrix33", SHEAR), ("in2", "matrix33", "1,0,0, 3,1,0, 0,0,1")],
     (7.0, 2.0, 0.0, 3.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
    ("divide", "vector2", [("in1", "vector2", "1, 3"), ("in2", "vector2", "2, 4")], (0.5, 0.75)),
    ("divide", "matrix33", [("in1", "matrix33", SHEAR), ("in2", "matrix33", "2,0,0, 0,4,0, 0,0,1")],
     (0.5, 0.5, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0)),
    ("divide", "float", [("in1", "float", "1"), ("in2", "float", "0")], math.inf),
    ("modulo", "float", [("in1", "float", "-0.25")], 0.75),
    ("modulo", "float", [("in1", "float", "5.5"), ("in2", "float", "2")], 1.5),
    ("modulo", "color3", [("in1", "color3", "1.5, -0.5, 3.25"), ("in2", "float", "1")], (0.5, 0.5, 0.25)),
    ("fract", "float", [("in", "float", "-1.25")], 0.75),
    ("invert", "float", [("in", "float", "0.25")], 0.75),
    ("absval", "vector2", [("in", "vector2", "-1, 2")], (1.0, 2.0)),
    ("sign", "color3", [("in", "color3", "-2, 0, 3")], (-1.0, 0.0, 1.0)),
    ("floor", "float", [("in", "float", "-1.5")], -2.0),
    ("floor", "integer", [("in", "float", "2.7")], 2),
    ("ceil", "float", [("in", "float", "1.2")], 2.0),
    ("ceil", "integer", [("in", "float", "1.2")], 2),
    ("round", "float", [("in", "float", "2.5")], 3.0),
    ("round", "float", [("in", "float", "-2.5")], -3.0),
    ("round", "integer", [("in", "float", "1.4")], 1),
    ("power", "float", [("in1", "float", "2"), ("in2", "float", "3")], 8.0),
    ("power", "color3", [("in1", "color3", "4, 9, 16"), ("in2", "float", "0.5")], (2.0, 3.0, 4.0)),
    ("safepower", "float", [("in1", "float", "-4"), ("in2", "float", "0.5")], -2.0),
    ("safepower", "vector3", [("in1", "vector3", "-8, 4, 0"), ("in2", "vector3", "1, 0.5, 2")], (-8.0, 2.0, 0.0)),
    ("sqrt", "float", [("in", "float", "16")], 4.0),
    ("exp", "float", [("in", "float", "1")], math.e),
    ("ln", "float", [], 0.0),
    ("ln", "vector2", [("in", "vector2", "1, 0")], (0.0, -math.inf)),
    ("sin", "float", [("in", "float", repr(math.pi / 2))], 1.0),
    ("cos", "vector2", [("in", "vector2", f"0, {math.pi!r}")], (1.0, -1.0)),
    ("tan", "float", [("in", "float", "0")], 0.0),
    ("asin", "float", [("in", "float", "1")], math.pi / 2),
    ("acos", "float", [("in", "float", "1")], 0.0),
    ("atan2", "float", [("iny", "float", "1"), ("inx", "float", "1")], math.pi / 4),
    ("clamp", "float", [("in", "float", "1.5")], 1.0),
    ("clamp", "color3", [("in", "color3", "-1, 0.5, 2"), ("low", "float", "0"), ("high", "float", "1")],
     (0.0, 0.5, 1.0)),
    ("min", "vector2", [("in1", "vector2", "1, 5"), ("in2", "vector2", "3, 2")], (1.0, 2.0)),
    ("max", "vector2", [("in1", "vector2", "1, 5"), ("in2", "vector2", "3, 2")], (3.0, 5.0)),
    ("min", "color3", [("in1", "color3", "0.2, 0.8, 0.5"), ("in2", "float", "0.5")], (0.2, 0.5, 0.5)),
    ("normalize", "vector3", [("in", "vector3", "3, 0, 4")], (0.6, 0.0, 0.8)),
    ("magnitude", "float", [("in", "vector2", "3, 4")], 5.0),
    ("distance", "float", [("in1", "vector3", "1, 1, 1"), ("in2", "vector3", "4, 5, 1")], 5.0),
    ("dotproduct", "float", [("in1", "vector3", "1, 2, 3"), ("in2", "vector3", "4, 5, 6")], 32.0),
    ("crossproduct", "vector3", [("in1", "vector3", "1, 0, 0"), ("in2", "vector3", "0, 1, 0")], (0.0, 0.0, 1.0)),
    ("trianglewave", "float", [("in", "float", "1.25")], 0.25),
    ("dot", "vector3", [("in", "vector3", "1, 2, 3")], (1.0, 2.0, 3.0)),
    # matrices: flat row-major tuples, row-vector convention
    ("transpose", "matrix33", [("in", "matrix33", M3)], (1.0, 4.0, 7.0, 2.0, 5.0, 8.0, 3.0, 6.0, 9.0)),
    ("determinant", "float", [("in", "matrix33", "2,0,0, 0,3,0, 0,0,4")], 24.0),
    ("determinant", "float", [("in", "matrix44", "0,1,0,0, 1,0,0,0, 0,0,1,0, 0,0,0,1")], -1.0),
    ("invertmatrix", "matrix33", [("in", "matrix33", SHEAR)], (1.0, -2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
    ("invertmatrix", "matrix44", [("in", "matrix44", "1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1")],
     (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -5.0, -6.0, -7.0, 1.0)),
    ("transformmatrix", "vector3", [("in", "vector3", "1, 2, 3"), ("mat", "matrix33", "0,1,0, 1,0,0, 0,0,2")],
     (2.0, 1.0, 6.0)),
    ("transformmatrix", "vector3", [("in", "vector3", "1, 2, 3"),
                                    ("mat", "matrix44", "1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1")], (6.0, 8.0, 10.0)),
    ("transformmatrix", "vector2", [("in", "vector2", "1, 2"), ("mat", "matrix33", "1,0,0, 0,1,0, 3,4,1")],
     (4.0, 6.0)),
    ("creatematrix", "matrix33", [("in1", "vector3", "1, 2, 3"), ("in2", "vector3", "4, 5, 6"),
                                  ("in3", "vector3", "7, 8, 9")], tuple(float(i) for i in range(1, 10))),
    ("creatematrix", "matrix44", [("in1", "vector3", "1, 2, 3"), ("in2", "vector3", "4, 5, 6"),
                                  ("in3", "vector3", "7, 8, 9"), ("in4", "vector3", "10, 11, 12")],
     (1.0, 2.0, 3.0, 0.0, 4.0, 5.0, 6.0, 0.0, 7.0, 8.0, 9.0, 0.0, 10.0, 11.0, 12.0, 1.0)),
    ("rotate2d", "vector2", [("in", "vector2", "1, 0"), ("amount", "float", "90")], (0.0, -1.0)),
    ("rotate3d", "vector3", [("in", "vector3", "1, 0, 0"), ("amount", "float", "90"), ("axis", "vector3", "0, 0, 2")],
     (0.0, -1.0, 0.0)),
    ("place2d", "vector2", [("texcoord", "vector2", "0.5, 0.25"), ("scale", "vector2", "2, 2"),
                            ("offset", "vector2", "0.1, 0")], (0.15, 0.125)),
    ("place2d", "vector2", [("texcoord", "vector2", "0.5, 0.25"), ("scale", "vector2", "2, 2"),
                            ("offset", "vector2", "0.1, 0"), ("operationorder", "integer", "1")], (0.2, 0.125)),
    # adjustment
    ("remap", "float", [("in", "float", "0.5"), ("outlow", "float", "10"), ("outhigh", "float", "20")], 15.0),
    ("range", "float", [("in", "float", "0.25"), ("gamma", "float", "2")], 0.5),
    ("range", "float", [("in", "float", "2"), ("doclamp", "boolean", "true")], 1.0),
    ("range", "float", [("in", "float", "2")], 2.0),
    ("smoothstep", "float", [("in", "float", "0.25")], 0.15625),
    ("smoothstep", "color3", [("in", "color3", "0.25, 0.5, 2")], (0.15625, 0.5, 1.0)),
    ("smoothstep", "float", [("in", "float", "0.5"), ("low", "float", "0.5"), ("high", "float", "0.5")], 1.0),
    ("contrast", "float", [("in", "float", "0.75"), ("amount", "float", "2")], 1.0),
    ("luminance", "color3", [("in", "color3", "1, 0, 0"), ("lumacoeffs", "color3", "0.2126, 0.7152, 0.0722")],
     (0.2126, 0.2126, 0.2126)),
    ("luminance", "color4", [("in", "color4", "0, 1, 0, 0.25")], (0.6740818, 0.6740818, 0.6740818, 0.25)),
    ("rgbtohsv", "color3", [("in", "color3", "0, 1, 0")], (1 / 3, 1.0, 1.0)),
    ("hsvtorgb", "color3", [("in", "color3", "0.5, 1, 1")], (0.0, 1.0, 1.0)),
    ("hsvtorgb", "color4", [("in", "color4", "0.5, 0.5, 1, 0.3")], (0.5, 1.0, 1.0, 0.3)),
    ("hsvadjust", "color3", [("in", "color3", "0.8, 0.4, 0.2"), ("amount", "vector3", "0.5, 0.5, 1")],
     (0.5, 0.7, 0.8)),
    ("saturate", "color3", [("in", "color3", "0.8, 0.4, 0.2"), ("amount", "float", "0"),
                            ("lumacoeffs", "color3", "0.25, 0.5, 0.25")], (0.45, 0.45, 0.45)),
    # compositing
    ("mix", "float", [("fg", "float", "1"), ("bg", "float", "0"), ("mix", "float", "0.25")], 0.25),
    ("mix", "color3", [("fg", "color3", "1, 1, 1"), ("bg", "color3", "0, 0, 0"), ("mix", "color3", "0, 0.5, 1")],
     (0.0, 0.5, 1.0)),
    ("plus", "float", [("fg", "float", "0.25"), ("bg", "float", "0.5")], 0.75),
    ("minus", "float", [("fg", "float", "0.25"), ("bg", "float", "0.5")], 0.25),
    ("difference", "float", [("fg", "float", "0.75"), ("bg", "float", "0.5")], 0.25),
    ("screen", "float", [("fg", "float", "0.5"), ("bg", "float", "0.5")], 0.75),
    ("overlay", "float", [("fg", "float", "0.5"), ("bg", "float", "0.25")], 0.25),
    ("overlay", "float", [("fg", "float", "0.5"), ("bg", "float", "0.75")], 0.75),
    ("burn", "float", [("fg", "float", "0.5"), ("bg", "float", "0.75")], 0.5),
    ("dodge", "float", [("fg", "float", "0.5"), ("bg", "float", "0.25")], 0.5),
    ("over", "color4", [("fg", "color4", "0.5, 0, 0, 0.5"), ("bg", "color4", "0, 0, 1, 1")], (0.5, 0.0, 0.5, 1.0)),
    ("inside", "float", [("in", "float", "0.5"), ("mask", "float", "0.5")], 0.25),
    ("outside", "float", [("in", "float", "0.5"), ("mask", "float", "0.25")], 0.375),
    ("premult", "color4", [("in", "color4", "1, 0.5, 0.25, 0.5")], (0.5, 0.25, 0.125, 0.5)),
    # procedural and channel
    ("constant", "color3", [("value", "color3", "0.1, 0.2, 0.3")], (0.1, 0.2, 0.3)),
    ("constant", "integer", [("value", "integer", "7")], 7),
    ("constant", "boolean", [], False),
    ("constant", "string", [("value", "string", "abc")], "abc"),
    ("constant", "matrix44", [], tuple(1.0 if i % 5 == 0 else 0.0 for i in range(16))),
    ("convert", "color3", [("in", "float", "0.5")], (0.5, 0.5, 0.5)),
    ("convert", "color4", [("in", "vector2", "0.1, 0.2")], (0.1, 0.2, 0.0, 1.0)),
    ("convert", "color4", [("in", "color3", "0.1, 0.2, 0.3")], (0.1, 0.2, 0.3, 1.0)),
    ("convert", "vector3", [("in", "color4", "1, 2, 3, 4")], (1.0, 2.0, 3.0)),
    ("convert", "float", [("in", "boolean", "true")], 1.0),
    ("convert", "float", [("in", "integer", "3")], 3.0),
    ("convert", "integer", [("in", "boolean", "true")], 1),
    ("convert", "boolean", [("in", "integer", "0")], False),
    ("convert", "boolean", [("in", "integer", "3")], True),
    ("convert", "color3", [("in", "integer", "2")], (2.0, 2.0, 2.0)),
    ("extract", "float", [("in", "color3", "0.1, 0.2, 0.3"), ("index", "integer", "2")], 0.3),
    ("extract", "vector3", [("in", "matrix33", M3), ("index", "integer", "1")], (4.0, 5.0, 6.0)),
    ("combine2", "vector2", [("in1", "float", "0.1"), ("in2", "float", "0.2")], (0.1, 0.2)),
    ("combine2", "color4", [("in1", "color3", "1, 2, 3"), ("in2", "float", "4")], (1.0, 2.0, 3.0, 4.0)),
    ("combine2", "vector4", [("in1", "vector2", "1, 2"), ("in2", "vector2", "3, 4")], (1.0, 2.0, 3.0, 4.0)),
    ("combine3", "color3", [("in1", "float", "1"), ("in2", "float", "2"), ("in3", "float", "3")], (1.0, 2.0, 3.0)),
    ("combine4", "vector4", [("in1", "float", "1"), ("in4", "float", "4")], (1.0, 0.0, 0.0, 4.0)),
    ("blur", "float", [("in", "float", "0.3")], 0.3),
    ("cellnoise2d", "float", [("texcoord", "vector2", "1.5, 2.5")], F32(0.0633513704)),
    ("cellnoise2d", "float", [("texcoord", "vector2", "-3.2, 7.9")], F32(0.571204901)),
    ("cellnoise3d", "float", [("position", "vector3", "-0.5, -100.25, 3.75")], F32(0.269815505)),
    ("cellnoise3d", "float", [("position", "vector3", "0, 0, 0")], F32(0.611067653)),
    # NG_randomfloat_float: range(cellnoise2d((in * 4096, seed))) = cellnoise2d((1228.8, 0))
    ("randomfloat", "float", [("in", "float", "0.3")], F32(0.406122208)),
    # conditional
    ("ifgreater", "float", [("value1", "float", "2"), ("value2", "float", "1"), ("in1", "float", "10"),
                            ("in2", "float", "20")], 10.0),
    ("ifgreater", "float", [("value1", "float", "1"), ("value2", "float", "1"), ("in1", "float", "10"),
                            ("in2", "float", "20")], 20.0),
    ("ifgreater", "color3", [("value1", "integer", "3"), ("value2", "integer", "2"), ("in1", "color3", "1, 2, 3")],
     (1.0, 2.0, 3.0)),
    ("ifgreatereq", "float", [("value1", "float", "1"), ("value2", "float", "1"), ("in1", "float", "10")], 10.0),
    ("ifequal", "float", [("value1", "float", "1"), ("value2", "float", "1"), ("in1", "float", "10")], 10.0),
    ("ifequal", "float", [("value1", "boolean", "true"), ("in2", "float", "20")], 20.0),
    ("ifequal", "boolean", [("value1", "boolean", "true"), ("value2", "boolean", "true")], True),
    ("ifgreater", "boolean", [("value1", "float", "0.5"), ("value2", "float", "1")], False),
    ("switch", "float", [("in1", "float", "1"), ("in2", "float", "2"), ("in3", "float", "3"),
                         ("which", "float", "1.7")], 2.0),
    ("switch", "float", [("in1", "float", "1"), ("which", "float", "-3")], 1.0),
    ("switch", "float", [("in10", "float", "10"), ("which", "float", "9.5")], 10.0),
    # NG_switch_float, which the evaluator follows: past in10 the ifgreater chain falls through to 0 (the spec's
    # text says the index is clamped to 1-10)
    ("switch", "float", [("in10", "float", "10"), ("which", "float", "42")], 0.0),
    ("switch", "color3", [("in3", "color3", "1, 2, 3"), ("which", "integer", "2")], (1.0, 2.0, 3.0)),
    # logic
    ("and", "boolean", [("in1", "boolean", "true"), ("in2", "boolean", "false")], False),
    ("or", "boolean", [("in1", "boolean", "true"), ("in2", "boolean", "false")], True),
    ("not", "boolean", [("in", "boolean", "false")], True),
]


@pytest.mark.parametrize(("category", "type_name", "inputs", "expected"), CASES,
                         ids=[f"{c[0]}-{c[1]}-{i}" for i, c in enumerate(CASES)])
def test_category(stdlib, category, type_name, inputs, expected):
    result = evaluate(node(category, type_name, *inputs), stdlib)
    assert result.type == type_name
    assert_value(result.value, expected)


@pytest.mark.parametrize(("a", "b"), [("false", "false"), ("false", "true"), ("true", "false"), ("true", "true")])
def test_xor_truth_table(stdlib, a, b):
    result = evaluate(node("xor", "boolean", ("in1", "boolean", a), ("in2", "boolean", b)), stdlib)
    assert result == Result("boolean", (a == "true") != (b == "true"))


@pytest.mark.parametrize(("output", "expected"), [("outr", 0.1), ("outg", 0.2), ("outb", 0.3)])
def test_separate_outputs_by_path(stdlib, output, expected):
    body = node("separate3", "multioutput", ("in", "color3", "0.1, 0.2, 0.3"))
    assert evaluate(body, stdlib, f"n/{output}") == Result("float", expected)


def test_separate4_inside_a_graph_reads_one_output(stdlib):
    body = ('<nodegraph name="g"><separate4 name="s" type="multioutput"><input name="in" type="vector4" '
            'value="1, 2, 3, 4" /></separate4><output name="w" type="float" nodename="s" output="outw" />'
            '</nodegraph>')
    assert evaluate(body, stdlib, "g/w") == Result("float", 4.0)


# -- nodes implemented by nodegraphs are evaluated through their graphs -------------------------------------
GRAPH_ROUTED = [
    ("safepower", node("safepower", "float", ("in1", "float", "-4"), ("in2", "float", "0.5")), -2.0),
    ("contrast", node("contrast", "float", ("in", "float", "0.75"), ("amount", "float", "2")), 1.0),
    ("range", node("range", "float", ("in", "float", "0.25"), ("gamma", "float", "2")), 0.5),
    ("hsvadjust", node("hsvadjust", "color3", ("in", "color3", "0.8, 0.4, 0.2"),
                       ("amount", "vector3", "0.5, 0.5, 1")), (0.5, 0.7, 0.8)),
    ("saturate", node("saturate", "color3", ("in", "color3", "0.8, 0.4, 0.2")), (0.8, 0.4, 0.2)),
    ("place2d", node("place2d", "vector2", ("texcoord", "vector2", "0.5, 0.25"), ("scale", "vector2", "2, 2")),
     (0.25, 0.125)),
    ("distance", node("distance", "float", ("in1", "vector2", "0, 0"), ("in2", "vector2", "3, 4")), 5.0),
    ("trianglewave", node("trianglewave", "float", ("in", "float", "0.75")), 0.25),
    ("switch", node("switch", "float", ("in2", "float", "2"), ("which", "float", "1")), 2.0),
    ("xor", node("xor", "boolean", ("in1", "boolean", "true")), True),
    ("separate3", node("separate3", "multioutput", ("in", "vector3", "1, 2, 3")), 2.0),
    ("overlay", node("overlay", "float", ("fg", "float", "0.5"), ("bg", "float", "0.25")), 0.25),
]


@pytest.mark.parametrize(("category", "body", "expected"), GRAPH_ROUTED, ids=[g[0] for g in GRAPH_ROUTED])
def test_graph_implemented_nodes_never_call_their_operator(stdlib, monkeypatch, category, body, expected):
    doc = document(body)
    nd = stdlib.with_document(doc).match(doc.child("n"))
    assert stdlib.implementation_graph(nd) is not None

    def refuse(_args):
        raise AssertionError(f"the {category} operator ran although {nd.name} has a nodegraph")

    monkeypatch.setitem(evaluate_ops.OPS, category, refuse)
    path = "n/outy" if category == "separate3" else "n"
    assert_value(Evaluator(doc, stdlib).evaluate_path(path).value, expected)


def test_safepower_result_comes_from_the_graphs_inner_power_node(stdlib, monkeypatch):
    body = node("safepower", "float", ("in1", "float", "-4"), ("in2", "float", "0.5"))
    monkeypatch.setitem(evaluate_ops.OPS, "power", lambda a: 10.0)
    # NG_safepower_float: sign(in1) * power(abs(in1), in2); with power forced to 10 that is -10.
    assert evaluate(body, stdlib).value == -10.0


def test_editing_an_implementation_graph_changes_the_result(stdlib, monkeypatch):
    nd = stdlib.nodedefs["ND_convert_color3_color4"]
    graph = stdlib.implementation_graph(nd)
    alpha = graph.child("combine").input("in4")
    assert alpha.value == "1.0"
    body = node("convert", "color4", ("in", "color3", "0.1, 0.2, 0.3"))
    assert evaluate(body, stdlib).value == (0.1, 0.2, 0.3, 1.0)
    monkeypatch.setitem(alpha.attrs, "value", "0.5")
    assert evaluate(body, stdlib).value == (0.1, 0.2, 0.3, 0.5)


def test_interface_default_of_the_nodedef_is_used_inside_the_graph(stdlib, monkeypatch):
    # contrast's pivot is not set on the instance: NG_contrast_float reads ND_contrast_float's pivot default.
    body = node("contrast", "float", ("in", "float", "0.75"), ("amount", "float", "2"))
    pivot = stdlib.nodedefs["ND_contrast_float"].input("pivot")
    monkeypatch.setitem(pivot.attrs, "value", "0.25")
    assert evaluate(body, stdlib).value == 1.25  # (0.75 - 0.25) * 2 + 0.25


@pytest.mark.oracle
def test_graph_implementations_match_materialx(stdlib):
    """Which nodedefs are implemented by which nodegraph: PyMaterialX and our library agree."""
    mxdoc = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), mxdoc)
    checked = 0
    for nd in mxdoc.getNodeDefs():
        if "/gen" in nd.getSourceUri().replace("\\", "/"):
            continue  # code-generator folders (genosl, …) hold target implementations, which the library skips
        impl = nd.getImplementation()
        ours = stdlib.implementation_graph(stdlib.nodedefs[nd.getName()])
        theirs = impl.getName() if impl is not None and impl.isA(mx.NodeGraph) else None
        assert (ours.name if ours is not None else None) == theirs, nd.getName()
        checked += theirs is not None
    assert checked > 150


@pytest.mark.oracle
@pytest.mark.slow  # a sweep over the whole stdlib
def test_every_stdlib_nodedef_evaluates_or_says_why(stdlib):
    """A bare instance of each value-typed stdlib nodedef, all inputs at the defaults PyMaterialX lists, at a
    surface point: it evaluates to its output type, or raises MtlxEvalError for a documented reason."""
    mxdoc = mx.createDocument()
    mx.loadLibraries(["libraries/stdlib"], mx.getDefaultDataSearchPath(), mxdoc)
    evaluated, refused = set(), set()
    for nd in mxdoc.getNodeDefs():
        outputs = nd.getOutputs()
        if any(o.getType() not in VECTOR_SIZES and o.getType() not in ("integer", "boolean", "string", "filename")
               for o in outputs):
            continue
        type_name = outputs[0].getType() if len(outputs) == 1 else "multioutput"
        body = f'<{nd.getNodeString()} name="n" type="{type_name}" nodedef="{nd.getName()}" />'
        ev = Evaluator(document(body), stdlib)
        for out in outputs:
            path = "n" if len(outputs) == 1 else f"n/{out.getName()}"
            try:
                result = ev.evaluate_path(path, at=(0.25, 0.75))
            except MtlxEvalError as exc:
                assert "not constant-evaluable" in exc.message, (nd.getName(), exc.message)
                refused.add(nd.getNodeString())
                continue
            assert result.type == out.getType(), nd.getName()
            size = VECTOR_SIZES.get(out.getType())
            if size and size > 1:
                assert isinstance(result.value, tuple) and len(result.value) == size, nd.getName()
            evaluated.add(nd.getNodeString())
    assert {"flake2d", "time"} <= refused
    assert {"image", "ramp", "ramp4", "checkerboard", "randomcolor", "colorcorrect", "place2d", "switch",
            "creatematrix", "transformmatrix", "geomcolor", "texcoord", "splitlr"} <= evaluated
    assert not evaluated & refused  # a category is either modelled or not


@pytest.mark.oracle
@pytest.mark.parametrize("category", ["constant", "dot"])
def test_bare_node_takes_the_nodedef_default_materialx_lists(stdlib, category):
    mxdoc = mx.createDocument()
    mx.loadLibraries(["libraries/stdlib"], mx.getDefaultDataSearchPath(), mxdoc)
    for nd in mxdoc.getMatchingNodeDefs(category):
        type_name = nd.getOutputs()[0].getType()
        if type_name not in VECTOR_SIZES and type_name not in ("integer", "boolean", "string", "filename"):
            continue
        inp = nd.getInputs()[0]
        body = f'<{category} name="n" type="{type_name}" nodedef="{nd.getName()}" />'
        result = evaluate(body, stdlib)
        assert result == Result(type_name, parse_value(type_name, inp.getValueString())), nd.getName()


# -- functional graphs nested in functional graphs, multi-output nodes, document-local nodedefs --------------
@pytest.mark.parametrize(("path", "expected"), [
    ("useNG/t1Out", (-2.25, 0.5625, 9.0)),
    ("useNG/t2Out", (2.25, 2.25, 2.25)),
    ("useNG/g2Out", (-4.5, 1.125, 18.0)),
    ("useNG/sumOut", (0.0, 2.8125, 11.25)),
    ("sp/total", 0.6),
    ("sp/inverse", (0.9, 0.8, 0.7)),
    ("useNG/sp2/total", 1.2),
])
def test_document_local_functional_graphs(stdlib, path, expected):
    result = Evaluator(read_file(EVAL_DATA / "functional.mtlx"), stdlib).evaluate_path(path)
    assert_value(result.value, expected)


def test_multi_output_node_needs_an_output_name(stdlib):
    with pytest.raises(MtlxUsageError, match="2 outputs"):
        Evaluator(read_file(EVAL_DATA / "functional.mtlx"), stdlib).evaluate_path("sp")
    with pytest.raises(MtlxUsageError, match="no output 'nope'"):
        Evaluator(read_file(EVAL_DATA / "functional.mtlx"), stdlib).evaluate_path("sp/nope")


def test_document_nodedef_wins_over_the_library(stdlib):
    body = ('<nodedef name="ND_add_float_local" node="add"><input name="in1" type="float" value="0" />'
            '<input name="in2" type="float" value="0" /><output name="out" type="float" /></nodedef>'
            '<nodegraph name="NG_add_float_local" nodedef="ND_add_float_local"><multiply name="m" type="float">'
            '<input name="in1" type="float" interfacename="in1" /><input name="in2" type="float" '
            'interfacename="in2" /></multiply><output name="out" type="float" nodename="m" /></nodegraph>'
            + node("add", "float", ("in1", "float", "3"), ("in2", "float", "4")))
    assert evaluate(body, stdlib).value == 12.0


def test_recursive_nodedef_is_an_error(stdlib):
    body = ('<nodedef name="ND_loop" node="loop"><input name="in" type="float" value="1" />'
            '<output name="out" type="float" /></nodedef><nodegraph name="NG_loop" nodedef="ND_loop">'
            '<loop name="again" type="float"><input name="in" type="float" interfacename="in" /></loop>'
            '<output name="out" type="float" nodename="again" /></nodegraph>' + node("loop", "float"))
    with pytest.raises(MtlxEvalError, match="uses itself") as info:
        evaluate(body, stdlib)
    assert info.value.name_path == "n"


# -- surface points ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("body", "expected"), [
    (node("texcoord", "vector2"), (0.25, 0.75)),
    (node("texcoord", "vector3"), (0.25, 0.75, 0.0)),
    (node("position", "vector3", ("space", "string", "world")), (0.25, 0.75, 0.0)),
    (node("normal", "vector3"), (0.0, 0.0, 1.0)),
    (node("tangent", "vector3"), (1.0, 0.0, 0.0)),
    (node("bitangent", "vector3"), (0.0, 1.0, 0.0)),
    (node("geomcolor", "color4"), (0.0, 0.0, 0.0, 0.0)),  # no colour attribute: renderers read 0
    (node("geompropvalue", "float", ("geomprop", "string", "wetness"), ("default", "float", "0.3")), 0.3),
    (node("ramplr", "float", ("valuel", "float", "1"), ("valuer", "float", "3")), 1.5),
    (node("ramptb", "float", ("valuet", "float", "1"), ("valueb", "float", "3")), 1.5),
    (node("splitlr", "float", ("valuel", "float", "1"), ("valuer", "float", "3")), 1.0),
    (node("splittb", "float", ("valuet", "float", "1"), ("valueb", "float", "3")), 1.0),
    # ramp4 through NG_ramp4_color3: mix(mix(bl, br, u), mix(tl, tr, u), v)
    (node("ramp4", "color3", ("valuetl", "color3", "1, 0, 0"), ("valuetr", "color3", "0, 1, 0"),
          ("valuebl", "color3", "0, 0, 1"), ("valuebr", "color3", "1, 1, 1")), (0.625, 0.25, 0.25)),
    # reflect's normal defaults to Nworld: (1, 0, -1) reflected about +Z
    (node("reflect", "vector3", ("in", "vector3", "1, 0, -1")), (1.0, 0.0, 1.0)),
    ('<texcoord name="uv" type="vector2" /><place2d name="n" type="vector2"><input name="texcoord" '
     'type="vector2" nodename="uv" /><input name="offset" type="vector2" value="0.25, 0.25" /></place2d>',
     (0.0, 0.5)),
])
def test_at_a_surface_point(stdlib, body, expected):
    assert_value(evaluate(body, stdlib, at=(0.25, 0.75)).value, expected)


def test_split_is_a_step_at_the_center(stdlib):
    body = node("splitlr", "float", ("valuel", "float", "1"), ("valuer", "float", "3"), ("center", "float", "0.5"))
    assert evaluate(body, stdlib, at=(0.49, 0.0)).value == 1.0
    assert evaluate(body, stdlib, at=(0.5, 0.0)).value == 3.0


@pytest.mark.parametrize(("body", "blocker"), [
    (node("texcoord", "vector2"), "n"),
    (node("ramplr", "float"), "n"),
    (node("ramp4", "float"), "n"),  # the default is the instance's, even though NG_ramp4_float reads it
    ('<nodegraph name="g"><position name="p" type="vector3" /><output name="o" type="vector3" nodename="p" />'
     '</nodegraph><dot name="n" type="vector3"><input name="in" type="vector3" nodegraph="g" /></dot>', "g/p"),
])
def test_spatial_nodes_need_a_point(stdlib, body, blocker):
    with pytest.raises(MtlxEvalError, match="--at") as info:
        evaluate(body, stdlib)
    assert info.value.name_path == blocker


# -- errors ----------------------------------------------------------------------------------------------------
def test_image_names_the_blocking_node(library):
    doc = read_file(SAMPLES / "nested_inherited_image.mtlx")
    with pytest.raises(MtlxEvalError, match="--at") as info:
        Evaluator(doc, library).evaluate_path("textureNG/out")
    assert info.value.name_path == "textureNG/plainNG/img"
    assert info.value.line == 8 and info.value.file == doc.filename


def test_image_in_a_branch_not_taken_does_not_block(stdlib):
    image = '<image name="img" type="float"><input name="file" type="filename" value="x.png" /></image>'
    taken = ('<ifgreater name="n" type="float"><input name="value1" type="float" value="{v}" />'
             '<input name="in1" type="float" value="5" /><input name="in2" type="float" nodename="img" /></ifgreater>')
    assert evaluate(image + taken.format(v="2"), stdlib).value == 5.0
    with pytest.raises(MtlxEvalError) as info:
        evaluate(image + taken.format(v="-2"), stdlib)
    assert info.value.name_path == "img"


def test_texture_inside_an_implementation_graph_is_reported_at_the_instance(stdlib):
    body = node("tiledimage", "color3", ("file", "filename", "a.png"), ("texcoord", "vector2", "0, 0"))
    with pytest.raises(MtlxEvalError, match=r"image .*NG_tiledimage_color3") as info:
        evaluate(body, stdlib)
    assert info.value.name_path == "n"


@pytest.mark.parametrize(("body", "message"), [
    (node("flake2d", "float", ("texcoord", "vector2", "0, 0")), "not constant-evaluable: flake2d"),
    (node("frobnicate", "float"), "no matching nodedef and no operator"),
    (node("standard_surface", "surfaceshader"), "closure"),
    ('<add name="a" type="float"><input name="in1" type="float" nodename="b" /></add>'
     '<add name="b" type="float"><input name="in1" type="float" nodename="a" /></add>'
     '<dot name="n" type="float"><input name="in" type="float" nodename="a" /></dot>', "cycle"),
    (node("extract", "float", ("in", "vector3", "1, 2, 3"), ("index", "integer", "3")), "outside 0..2"),
    (node("invertmatrix", "matrix33", ("in", "matrix33", "1,2,3, 2,4,6, 0,0,1")), "singular"),
])
def test_not_evaluable(stdlib, body, message):
    with pytest.raises(MtlxEvalError, match=message):
        evaluate(body, stdlib)


@pytest.mark.parametrize("path", ["nope", "parentNG/nope", "parentNG/childNG/multiplyNode/nope/deeper", "/"])
def test_unknown_path_is_a_usage_error(library, path):
    with pytest.raises(MtlxUsageError):
        Evaluator(read_file(SAMPLES / "nested_seed.mtlx"), library).evaluate_path(path)


# -- depth and length: nothing recurses ------------------------------------------------------------------------
def _nested_chain(depth: int) -> str:
    """depth nested graphs; the innermost adds 1 to the interface value 0.5 passed down through every level,
    each level adds 1 to its child's output."""
    opening = ['<nodegraph name="g0"><input name="x" type="float" value="0.5" />']
    opening += [f'<nodegraph name="g{i}"><input name="x" type="float" interfacename="x" />' for i in range(1, depth)]
    add = ('<add name="a" type="float"><input name="in1" type="float" {src} /><input name="in2" type="float" '
           'value="1" /></add><output name="o" type="float" nodename="a" /></nodegraph>')
    closing = [add.format(src='interfacename="x"')]
    closing += [add.format(src=f'nodegraph="g{i + 1}" output="o"') for i in range(depth - 2, -1, -1)]
    return "".join(opening) + "".join(closing)


@pytest.mark.slow
def test_five_thousand_nested_levels(stdlib):
    doc = document(_nested_chain(5000))
    assert doc.descendant("/".join(f"g{i}" for i in range(5000)) + "/a") is not None
    assert Evaluator(doc, stdlib).evaluate_path("g0/o") == Result("float", 5000.5)


@pytest.mark.slow
def test_long_chain_of_nodes(stdlib):
    chain = [node("constant", "float", ("value", "float", "0"), name="c0")]
    chain += [f'<add name="c{i}" type="float"><input name="in1" type="float" nodename="c{i - 1}" />'
              '<input name="in2" type="float" value="1" /></add>' for i in range(1, 10001)]
    assert evaluate("".join(chain), stdlib, "c10000") == Result("float", 10000.0)


def test_functional_graphs_nested_two_hundred_deep(stdlib):
    """ND_l{i} is implemented by a graph that uses ND_l{i-1}; each level adds 1 to the interface value."""
    parts = []
    for i in range(200):
        parts.append(f'<nodedef name="ND_l{i}" node="l{i}"><input name="in" type="float" value="0" />'
                     '<output name="out" type="float" /></nodedef>')
        if i == 0:
            below, source = "", 'interfacename="in"'
        else:
            below = (f'<l{i - 1} name="down" type="float"><input name="in" type="float" interfacename="in" />'
                     f'</l{i - 1}>')
            source = 'nodename="down"'
        parts.append(f'<nodegraph name="NG_l{i}" nodedef="ND_l{i}">{below}<add name="a" type="float">'
                     f'<input name="in1" type="float" {source} /><input name="in2" type="float" value="1" />'
                     '</add><output name="out" type="float" nodename="a" /></nodegraph>')
    parts.append(node("l199", "float", ("in", "float", "0.5")))
    assert evaluate("".join(parts), stdlib) == Result("float", 200.5)


def test_shared_nodes_are_computed_once(stdlib, monkeypatch):
    calls = []
    original = evaluate_ops.OPS["sqrt"]
    monkeypatch.setitem(evaluate_ops.OPS, "sqrt", lambda a: calls.append(1) or original(a))
    body = (node("sqrt", "float", ("in", "float", "16"), name="s")
            + "".join(f'<add name="a{i}" type="float"><input name="in1" type="float" nodename="s" />'
                      f'<input name="in2" type="float" nodename="{"s" if i == 0 else f"a{i - 1}"}" /></add>'
                      for i in range(50)))
    assert evaluate(body, stdlib, "a49").value == 4.0 * 51
    assert len(calls) == 1


# -- the command line ------------------------------------------------------------------------------------------
@pytest.fixture
def _cli(mtlx_core_cli):
    """``python -m mtlx_core eval ARGS``, in this process and (slow) in a real one."""
    return lambda *args: mtlx_core_cli("eval", *args)


def test_cli_eval_prints_the_value(_cli):
    proc = _cli("samples/nested_seed.mtlx", "parentNG/parentNGOutput")
    assert (proc.returncode, proc.stdout) == (0, "0.2, 1, 0.2\n"), proc.stderr


def test_cli_eval_image_fails_naming_the_node(_cli):
    proc = _cli("samples/nested_inherited_image.mtlx", "textureNG/out")
    assert proc.returncode == 1 and proc.stdout == ""
    assert "nested_inherited_image.mtlx:8" in proc.stderr and "textureNG/plainNG/img" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_eval_at_a_point(_cli):
    data = str(EVAL_DATA / "surface_at.mtlx")
    assert _cli(data, "rampNG/out", "--at", "0.25,0.5").stdout == "1.5\n"
    assert _cli(data, "rampNG/placed", "--at", "0.25,0.5").stdout == "0, 0.5\n"
    assert _cli(data, "rampNG/pos", "--at", "0.25,0.5").stdout == "0.25, 0.5, 0\n"
    missing = _cli(data, "rampNG/out")
    assert missing.returncode == 1 and "--at" in missing.stderr and "rampNG/ramp" in missing.stderr


def test_cli_eval_multi_output_path(_cli):
    proc = _cli(str(EVAL_DATA / "functional.mtlx"), "sp/inverse")
    assert (proc.returncode, proc.stdout) == (0, "0.9, 0.8, 0.7\n"), proc.stderr
