"""Colour management of values in the evaluator (mtlx_core/colorspace.py).

References are independent of the code under test: the transfer functions as the sRGB, gamma and Adobe RGB
standards define them, and the RGB-to-RGB matrices derived here from each space's primaries and white point
(Bradford adaptation from the ACES white to D65 for AP1). Which transform MaterialX picks for a value is checked
against the OSL that PyMaterialX 1.39.5 generates (``oracle`` tests); its numbers can't be run here.
"""

from __future__ import annotations

import logging
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mtlx_core.colorspace import (
    ALIASES,
    ColorManager,
    MtlxColorSpaceError,
    active_colorspace,
    canonical_colorspace,
    convert_color,
    supported_transforms,
    transform_nodedef,
    working_colorspace,
)
from mtlx_core.evaluate import Evaluator
from mtlx_core.library import load_library
from mtlx_core.read import read_file, read_string
from tests.conftest import DATA, ROOT

mx = pytest.importorskip("MaterialX")
MX_LIBRARIES = Path(mx.__file__).parent / "libraries"
CS_DATA = DATA / "colorspace"


@pytest.fixture(scope="module")
def stdlib():
    """The MaterialX 1.39.5 package's own data libraries, so the oracle looks at the same cmlib."""
    return load_library([MX_LIBRARIES])


def document(body: str, colorspace: str | None = "lin_rec709"):
    attr = f' colorspace="{colorspace}"' if colorspace is not None else ""
    return read_string(f'<?xml version="1.0"?>\n<materialx version="1.39"{attr}>\n{body}\n</materialx>\n')


def constant(value: str, type_name: str = "color3", name: str = "c", node_attrs: str = "", input_attrs: str = ""):
    return (f'<constant name="{name}" type="{type_name}"{node_attrs}><input name="value" type="{type_name}" '
            f'value="{value}"{input_attrs} /></constant>')


def close(actual, expected, tol: float = 1e-9) -> bool:
    return len(actual) == len(expected) and all(
        math.isclose(a, e, rel_tol=tol, abs_tol=tol) for a, e in zip(actual, expected, strict=True))


# -- independent references -------------------------------------------------------------------------------------
def _xyz(x: float, y: float) -> list[float]:
    return [x / y, 1.0, (1.0 - x - y) / y]


def _mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _apply(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def _inv(m):
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    cof = [[e * i - f * h, c * h - b * i, b * f - c * e],
           [f * g - d * i, a * i - c * g, c * d - a * f],
           [d * h - e * g, b * g - a * h, a * e - b * d]]
    return [[x / det for x in row] for row in cof]


def _rgb_to_xyz(primaries, white):
    p = [list(col) for col in zip(*(_xyz(*xy) for xy in primaries), strict=True)]
    s = _apply(_inv(p), _xyz(*white))
    return [[p[i][j] * s[j] for j in range(3)] for i in range(3)]


_BRADFORD = [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]]


def _adapt(src_white, dst_white):
    s, d = _apply(_BRADFORD, _xyz(*src_white)), _apply(_BRADFORD, _xyz(*dst_white))
    scale = [[d[i] / s[i] if i == j else 0.0 for j in range(3)] for i in range(3)]
    return _mul(_inv(_BRADFORD), _mul(scale, _BRADFORD))


D65, ACES_WHITE = (0.3127, 0.3290), (0.32168, 0.33767)
REC709 = [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)]
AP1 = [(0.713, 0.293), (0.165, 0.830), (0.128, 0.044)]
ADOBE = [(0.64, 0.33), (0.21, 0.71), (0.15, 0.06)]
P3 = [(0.680, 0.320), (0.265, 0.690), (0.150, 0.060)]
_TO_709 = _inv(_rgb_to_xyz(REC709, D65))
M_AP1 = _mul(_TO_709, _mul(_adapt(ACES_WHITE, D65), _rgb_to_xyz(AP1, ACES_WHITE)))
M_ADOBE = _mul(_TO_709, _rgb_to_xyz(ADOBE, D65))
M_P3 = _mul(_TO_709, _rgb_to_xyz(P3, D65))


def _srgb_eotf(c: float) -> float:
    return ((c + 0.055) / 1.055) ** 2.4 if c > 0.04045 else c / 12.92


def _gamma(g: float):
    return lambda c: max(c, 0.0) ** g


def _channels(f):
    return lambda rgb: [f(c) for c in rgb]


def _then(curve, matrix):
    return lambda rgb: _apply(matrix, curve(rgb))


_LINEAR = _channels(lambda c: c)
# Every cmlib source space and its conversion into lin_rec709, from the standards. The tolerance allows for the
# digits the library's matrices were rounded to (its Display P3 matrix differs from the one derived from the
# primaries by up to 1e-5).
REFERENCES = {
    "srgb_texture": (_channels(_srgb_eotf), 1e-12),
    "g22_rec709": (_channels(_gamma(2.2)), 1e-12),
    "g18_rec709": (_channels(_gamma(1.8)), 1e-12),
    "rec709_display": (_channels(_gamma(2.4)), 1e-12),
    "acescg": (_then(_LINEAR, M_AP1), 1e-8),
    "g22_ap1": (_then(_channels(_gamma(2.2)), M_AP1), 1e-8),
    "lin_adobergb": (_then(_LINEAR, M_ADOBE), 1e-8),
    "adobergb": (_then(_channels(_gamma(563 / 256)), M_ADOBE), 1e-8),
    "lin_displayp3": (_then(_LINEAR, M_P3), 2e-5),
    "srgb_displayp3": (_then(_channels(_srgb_eotf), M_P3), 2e-5),
}
SAMPLES = [(0.5, 0.5, 0.5), (0.8, 0.3, 0.05), (0.02, 0.04045, 0.0405), (1.5, -0.2, 0.0), (0.0, 1.0, 0.25)]


# -- the rule and the public functions -----------------------------------------------------------------------
def test_the_library_converts_every_cmlib_space_into_lin_rec709_and_nothing_else(stdlib):
    assert supported_transforms(stdlib) == sorted((src, "lin_rec709") for src in REFERENCES)


@pytest.mark.parametrize("space", sorted(REFERENCES))
@pytest.mark.parametrize("rgb", SAMPLES)
def test_each_transform_matches_the_standard(stdlib, space, rgb):
    reference, tol = REFERENCES[space]
    assert close(convert_color(rgb, space, "lin_rec709", stdlib), reference(rgb), tol)


@settings(max_examples=40, deadline=None)
@given(st.tuples(*[st.floats(-0.5, 4.0, allow_nan=False)] * 3), st.sampled_from(sorted(REFERENCES)))
def test_transforms_match_the_standards_for_any_colour(rgb, space):
    library = load_library([MX_LIBRARIES])
    reference, tol = REFERENCES[space]
    # Matrix entries are good to tol: an output near zero by cancellation is good to tol times the colour's size.
    expected = reference(rgb)
    scale = max(1.0, sum(abs(c) for c in expected))
    assert close(convert_color(rgb, space, "lin_rec709", library), expected, max(tol, 1e-10) * scale)


@pytest.mark.parametrize("space", sorted(REFERENCES))
def test_color4_keeps_alpha(stdlib, space):
    reference, tol = REFERENCES[space]
    out = convert_color((0.8, 0.3, 0.05, 0.25), space, "lin_rec709", stdlib)
    assert len(out) == 4 and out[3] == 0.25
    assert close(out[:3], reference((0.8, 0.3, 0.05)), tol)


@pytest.mark.parametrize(("alias", "space"), sorted(ALIASES.items()))
def test_aliases_convert_as_their_space(stdlib, alias, space):
    rgb = (0.8, 0.3, 0.05)
    expected = convert_color(rgb, space, "lin_rec709", stdlib)
    assert convert_color(rgb, alias, "lin_rec709", stdlib) == expected
    assert canonical_colorspace(alias) == space


@pytest.mark.parametrize(("src", "dst"), [("lin_rec709", "lin_rec709"), ("lin_ap1", "acescg"), ("none", "acescg"),
                                          ("srgb_texture", "none"), ("", "lin_rec709"), ("lin_rec709_scene",
                                                                                         "lin_rec709")])
def test_no_conversion_leaves_the_value(stdlib, src, dst):
    assert convert_color((0.8, 0.3, 0.05), src, dst, stdlib) == (0.8, 0.3, 0.05)


def test_unsupported_pairs_raise_a_clear_error(stdlib):
    with pytest.raises(MtlxColorSpaceError, match=r"no colour transform from 'srgb_texture' to 'acescg'.*"
                                                  r"no srgb_texture_to_acescg nodedef"):
        convert_color((0.5, 0.5, 0.5), "srgb_texture", "acescg", stdlib)
    with pytest.raises(MtlxColorSpaceError, match=r"'gamma22' is 'g22_rec709'"):
        convert_color((0.5, 0.5, 0.5), "gamma22", "acescg", stdlib)
    with pytest.raises(MtlxColorSpaceError, match=r"into 'lin_rec709' from acescg, adobergb"):
        convert_color((0.5, 0.5, 0.5), "raw", "lin_rec709", stdlib)
    with pytest.raises(MtlxColorSpaceError, match="3 or 4 numbers"):
        convert_color(0.5, "srgb_texture", "lin_rec709", stdlib)  # type: ignore[arg-type]


def test_transform_nodedef_is_the_cmlib_definition(stdlib):
    assert transform_nodedef(stdlib, "srgb_texture", "lin_rec709", "color4").name == \
        "ND_srgb_texture_to_lin_rec709_color4"
    assert transform_nodedef(stdlib, "gamma24", "lin_rec709", "color3").name == \
        "ND_rec709_display_to_lin_rec709_color3"
    assert transform_nodedef(stdlib, "lin_rec709", "acescg", "color3") is None


def test_working_and_active_colorspace():
    doc = read_file(CS_DATA / "inheritance.mtlx")
    assert working_colorspace(doc) == "lin_rec709"
    assert working_colorspace(document("", colorspace=None)) == "lin_rec709"  # what MaterialX applications target
    assert working_colorspace(document("", colorspace="acescg")) == "acescg"
    expected = {"top": "lin_rec709", "outer/c_graph": "g22_rec709", "outer/inner/c_nested": "srgb_texture",
                "outer/inner/c_node": "g18_rec709", "outer/inner/c_input": "acescg",
                "outer/inner/c_working": "lin_rec709", "outer/inner/c_none": "none"}
    for path, space in expected.items():
        value = doc.descendant(f"{path}/value")
        assert value is not None and active_colorspace(value) == space, path
    assert active_colorspace(document(constant("0.5, 0.5, 0.5"), colorspace=None).descendant("c/value")) == ""


def test_included_documents_inherit_the_including_documents_space():
    doc = read_file(CS_DATA / "include_parent.mtlx")
    spaces = {name: active_colorspace(doc.find(name).input("value"), doc) for name in ("plain", "srgb", "grandchild")}
    assert spaces == {"plain": "lin_rec709", "srgb": "srgb_texture", "grandchild": "srgb_texture"}
    # Without the including document, an included document that declares nothing has no space.
    assert active_colorspace(doc.find("plain").input("value")) == ""


# -- in the evaluator ------------------------------------------------------------------------------------------
SRGB_HALF = ((0.5 + 0.055) / 1.055) ** 2.4  # 0.214041…


def test_the_issue_example_constant_in_an_srgb_graph_is_0_214(stdlib):
    doc = read_file(CS_DATA / "nested_srgb.mtlx")
    evaluator = Evaluator(doc, stdlib)
    for path in ("g/out", "g/c", "g/c/value"):
        result = evaluator.evaluate_path(path)
        assert result.type == "color3" and close(result.value, (SRGB_HALF,) * 3, 1e-12), path
    assert round(SRGB_HALF, 3) == 0.214 and evaluator.issues == []


def test_inheritance_nearest_wins(stdlib):
    evaluator = Evaluator(read_file(CS_DATA / "inheritance.mtlx"), stdlib)
    grey = (0.5, 0.5, 0.5)
    expected = {
        "top": grey,  # the document's own space is the working space
        "outer/c_graph": (0.5**2.2,) * 3,
        "outer/inner/c_nested": (SRGB_HALF,) * 3,
        "outer/inner/c_node": (0.5**1.8,) * 3,
        "outer/inner/c_input": tuple(_apply(M_AP1, [0.5, 0.25, 0.125])),
        "outer/inner/c_working": grey,
        "outer/inner/c_none": grey,
        # the add's own in2 is a value in the nested graph's space too
        "outer/out": (2 * SRGB_HALF,) * 3,
    }
    for path, want in expected.items():
        assert close(evaluator.evaluate_path(path).value, want, 1e-8), path
    assert evaluator.evaluate_path("outer/inner/c_float").value == 0.5  # only colours are colour-managed
    assert evaluator.issues == []


def test_included_documents_in_the_evaluator(stdlib):
    evaluator = Evaluator(read_file(CS_DATA / "include_parent.mtlx"), stdlib)
    assert evaluator.evaluate_path("plain").value == (0.5, 0.5, 0.5)
    assert close(evaluator.evaluate_path("srgb").value, (SRGB_HALF,) * 3, 1e-12)
    assert close(evaluator.evaluate_path("grandchild").value, (SRGB_HALF,) * 3, 1e-12)


def test_a_value_in_the_working_space_is_untouched(stdlib):
    for working, space in (("lin_rec709", "lin_rec709"), ("acescg", "acescg"), ("acescg", "lin_ap1"),
                           ("lin_rec709", "lin_rec709_scene"), ("lin_rec709", "lin_srgb")):
        evaluator = Evaluator(document(constant("0.8, 0.3, 0.05", input_attrs=f' colorspace="{space}"'), working),
                              stdlib)
        assert evaluator.evaluate_path("c").value == (0.8, 0.3, 0.05), (working, space)
        assert evaluator.issues == [], (working, space)


def test_color4_in_the_evaluator_keeps_alpha(stdlib):
    doc = document(constant("0.5, 0.5, 0.5, 0.25", "color4", node_attrs=' colorspace="srgb_texture"'))
    value = Evaluator(doc, stdlib).evaluate_path("c").value
    assert close(value, (SRGB_HALF, SRGB_HALF, SRGB_HALF, 0.25), 1e-12)


def test_a_document_without_colorspace_is_converted_into_lin_rec709(stdlib):
    doc = document(constant("0.5, 0.5, 0.5", input_attrs=' colorspace="gamma22"'), colorspace=None)
    assert close(Evaluator(doc, stdlib).evaluate_path("c").value, (0.5**2.2,) * 3, 1e-12)
    # A value nobody tags stays as written.
    assert Evaluator(document(constant("0.5, 0.5, 0.5"), None), stdlib).evaluate_path("c").value == (0.5,) * 3


def test_unsupported_conversions_leave_the_value_and_report_why(stdlib, caplog):
    doc = document('<nodegraph name="g" colorspace="srgb_texture">' + constant("0.5, 0.5, 0.5")
                   + constant("0.5, 0.5, 0.5", name="d", input_attrs=' colorspace="my_space"')
                   + '<add name="sum" type="color3"><input name="in1" type="color3" nodename="c" />'
                   '<input name="in2" type="color3" nodename="c" /></add>'
                   '<output name="out" type="color3" nodename="sum" /></nodegraph>', colorspace="acescg")
    evaluator = Evaluator(doc, stdlib)
    with caplog.at_level(logging.WARNING, logger="mtlx_core.evaluate"):
        assert evaluator.evaluate_path("g/out").value == (1.0, 1.0, 1.0)
        assert evaluator.evaluate_path("g/d").value == (0.5, 0.5, 0.5)
    assert [i.code for i in evaluator.issues] == ["colorspace-unsupported"] * 2  # c is read twice, reported once
    first, second = evaluator.issues
    assert first.name_path == "g/c/value" and first.line == 3 and first.severity == "warning"
    assert "no colour transform from 'srgb_texture' to 'acescg'" in first.message
    assert first.message.endswith("the value is used as written")
    assert "'my_space'" in second.message and second.name_path == "g/d/value"
    assert len(caplog.records) == 2


def test_target_colorspace_overrides_the_working_space(stdlib):
    doc = document(constant("0.8, 0.3, 0.05") + constant("0.5, 0.5, 0.5", name="s", input_attrs=' colorspace='
                                                         '"srgb_texture"'), colorspace="acescg")
    # As MaterialXView does (targetColorSpaceOverride = lin_rec709): the acescg document's values are converted.
    evaluator = Evaluator(doc, stdlib, target_colorspace="lin_rec709")
    assert close(evaluator.evaluate_path("c").value, tuple(_apply(M_AP1, [0.8, 0.3, 0.05])), 1e-8)
    assert close(evaluator.evaluate_path("s").value, (SRGB_HALF,) * 3, 1e-12)
    off = Evaluator(doc, stdlib, target_colorspace="none")
    assert off.evaluate_path("s").value == (0.5, 0.5, 0.5) and off.issues == []


def test_a_document_can_define_its_own_transform(stdlib):
    # The inverse of cmlib's AP1 matrix, as a document-local lin_rec709_to_acescg.
    inv = _inv([[M_AP1[j][i] for j in range(3)] for i in range(3)])
    mat = ", ".join(repr(x) for row in inv for x in row)
    body = f'''
  <nodedef name="ND_lin_rec709_to_acescg_color3" node="lin_rec709_to_acescg" nodegroup="colortransform">
    <input name="in" type="color3" value="0, 0, 0" /><output name="out" type="color3" />
  </nodedef>
  <nodegraph name="NG_lin_rec709_to_acescg_color3" nodedef="ND_lin_rec709_to_acescg_color3">
    <convert name="v" type="vector3"><input name="in" type="color3" interfacename="in" /></convert>
    <transformmatrix name="t" type="vector3"><input name="in" type="vector3" nodename="v" />
      <input name="mat" type="matrix33" value="{mat}" /></transformmatrix>
    <convert name="c" type="color3"><input name="in" type="vector3" nodename="t" /></convert>
    <output name="out" type="color3" nodename="c" />
  </nodegraph>
  {constant("0.8, 0.3, 0.05", name="rec", input_attrs=' colorspace="lin_rec709"')}'''
    value = Evaluator(document(body, "acescg"), stdlib).evaluate_path("rec").value
    assert close(_apply(M_AP1, list(value)), [0.8, 0.3, 0.05], 1e-12)


def test_nodedef_defaults_and_filenames_are_not_converted(stdlib):
    body = '''
  <nodedef name="ND_tinted" node="tinted">
    <input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture" />
    <output name="out" type="color3" />
  </nodedef>
  <nodegraph name="NG_tinted" nodedef="ND_tinted">
    <multiply name="m" type="color3"><input name="in1" type="color3" interfacename="tint" />
      <input name="in2" type="float" value="1" /></multiply>
    <output name="out" type="color3" nodename="m" />
  </nodegraph>
  <tinted name="dflt" type="color3" />
  <tinted name="given" type="color3"><input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture"
    /></tinted>
  <nodegraph name="g" colorspace="srgb_texture">
    <input name="file" type="filename" value="tex.png" />
    <input name="tint" type="color3" value="0.5, 0.5, 0.5" />
  </nodegraph>'''
    evaluator = Evaluator(document(body), stdlib)
    assert evaluator.evaluate_path("dflt").value == (0.5, 0.5, 0.5)
    assert close(evaluator.evaluate_path("given").value, (SRGB_HALF,) * 3, 1e-12)
    assert evaluator.evaluate_path("g/file").value == "tex.png"
    # A compound graph's interface input is a value in the graph's space.
    assert close(evaluator.evaluate_path("g/tint").value, (SRGB_HALF,) * 3, 1e-12)


def test_interface_inputs_hold_their_own_space(stdlib):
    body = '''
  <nodegraph name="g">
    <input name="base" type="color3" value="0.5, 0.5, 0.5" colorspace="g22_rec709" />
    <multiply name="m" type="color3"><input name="in1" type="color3" interfacename="base" />
      <input name="in2" type="float" value="1" /></multiply>
    <output name="out" type="color3" nodename="m" />
  </nodegraph>'''
    assert close(Evaluator(document(body), stdlib).evaluate_path("g/out").value, (0.5**2.2,) * 3, 1e-12)


def test_color_manager_caches_scopes_of_deep_graphs(stdlib):
    depth = 3000
    body = '<nodegraph name="g0" colorspace="srgb_texture">' + "".join(
        f'<nodegraph name="g{i}">' for i in range(1, depth)) + constant("0.5, 0.5, 0.5") + "".join(
        '</nodegraph>' for _ in range(depth))
    doc = document(body)
    leaf = doc.descendant("/".join(f"g{i}" for i in range(depth)) + "/c/value")
    manager = ColorManager(stdlib, doc)
    assert manager.source_space(leaf) == "srgb_texture"
    assert len(manager._spaces) == depth + 1  # every scope once (the graphs and the node)
    assert manager.manage((0.5, 0.5, 0.5), "color3", leaf) == ((SRGB_HALF,) * 3, None)


@pytest.mark.slow  # a real process
def test_cli_eval_shows_the_converted_value():
    run = subprocess.run([sys.executable, "-m", "mtlx_core", "eval", str(CS_DATA / "nested_srgb.mtlx"), "g/out"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "0.214041, 0.214041, 0.214041"


@pytest.mark.slow  # a real process
def test_cli_eval_reports_an_unsupported_conversion(tmp_path):
    path = tmp_path / "aces.mtlx"
    path.write_text((CS_DATA / "nested_srgb.mtlx").read_text().replace('colorspace="lin_rec709"',
                                                                        'colorspace="acescg"'))
    run = subprocess.run([sys.executable, "-m", "mtlx_core", "eval", str(path), "g/out"], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "0.5, 0.5, 0.5"
    assert "warning: no colour transform from 'srgb_texture' to 'acescg'" in run.stderr
    assert "(g/c/value)" in run.stderr


# -- against MaterialX's shader generator --------------------------------------------------------------------
def generate_osl(xml: str, path: str, distance_unit: str = "meter", target_colorspace: str = "") -> str:
    """The OSL PyMaterialX 1.39.5 generates for an element, with the default colour management and unit systems
    set up as MaterialX's own tests do."""
    gen_shader = pytest.importorskip("MaterialX.PyMaterialXGenShader")
    gen_osl = pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    libraries = _mx_libraries()
    doc = mx.createDocument()
    mx.readFromXmlString(doc, xml)
    doc.setDataLibrary(libraries)
    generator = gen_osl.OslShaderGenerator.create()
    context = gen_shader.GenContext(generator)
    context.registerSourceCodeSearchPath(mx.getDefaultDataSearchPath())
    cms = gen_shader.DefaultColorManagementSystem.create(generator.getTarget())
    cms.loadLibrary(doc)
    generator.setColorManagementSystem(cms)
    units = gen_shader.UnitSystem.create(generator.getTarget())
    units.loadLibrary(libraries)
    registry = mx.UnitConverterRegistry.create()
    for name in ("distance", "angle"):
        registry.addUnitConverter(libraries.getUnitTypeDef(name),
                                  mx.LinearUnitConverter.create(libraries.getUnitTypeDef(name)))
    units.setUnitConverterRegistry(registry)
    generator.setUnitSystem(units)
    context.getOptions().targetDistanceUnit = distance_unit
    context.getOptions().targetColorSpaceOverride = target_colorspace
    shader = generator.generate("probe", doc.getDescendant(path), context)
    source = shader.getSourceCode(gen_shader.PIXEL_STAGE)
    return source[source.index("shader probe"):]


_MX_LIBRARIES: list = []


def _mx_libraries():
    if not _MX_LIBRARIES:
        libraries = mx.createDocument()
        mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), libraries)
        _MX_LIBRARIES.append(libraries)
    return _MX_LIBRARIES[0]


def materialx_transforms(xml: str, path: str, **options) -> list[str]:
    """The colour transform nodedefs MaterialX inserts (their graphs are called NG_<from>_to_<to>_<type>)."""
    return ["ND_" + name[3:] for name in re.findall(r"\b(NG_\w+_to_\w+?_color[34])\(\w+, \w+_cm_out\)", generate_osl(
        xml, path, **options))]


def our_transforms(doc, path: str, library, target: str | None = None) -> list[str]:
    holder = doc.descendant(path).input("value")
    nd = ColorManager(library, doc, target).transform(holder, holder.type)
    return [nd.name] if nd is not None else []


@pytest.mark.oracle
@pytest.mark.parametrize("space", sorted(set(REFERENCES) | set(ALIASES) | {"lin_rec709", "none", "raw"}))
@pytest.mark.parametrize("type_name", ["color3", "color4"])
def test_materialx_picks_the_same_transform(stdlib, space, type_name):
    value = "0.8, 0.3, 0.05" + (", 0.5" if type_name == "color4" else "")
    body = (f'<nodegraph name="g">{constant(value, type_name, input_attrs=f" colorspace={chr(34)}{space}{chr(34)}")}'
            f'<output name="out" type="{type_name}" nodename="c" /></nodegraph>')
    xml = f'<?xml version="1.0"?>\n<materialx version="1.39" colorspace="lin_rec709">{body}</materialx>'
    assert our_transforms(read_string(xml), "g/c", stdlib) == materialx_transforms(xml, "g/c")


@pytest.mark.oracle
@pytest.mark.parametrize("path", ["top", "outer/c_graph", "outer/inner/c_nested", "outer/inner/c_node",
                                  "outer/inner/c_input", "outer/inner/c_working", "outer/inner/c_none"])
def test_materialx_inherits_the_same_space(stdlib, path):
    xml = (CS_DATA / "inheritance.mtlx").read_text()
    assert our_transforms(read_string(xml), path, stdlib) == materialx_transforms(xml, path)


@pytest.mark.oracle
def test_materialx_has_no_path_into_acescg(stdlib):
    xml = (CS_DATA / "nested_srgb.mtlx").read_text().replace('colorspace="lin_rec709"', 'colorspace="acescg"')
    assert materialx_transforms(xml, "g/c") == [] == our_transforms(read_string(xml), "g/c", stdlib)
    # With the target every MaterialX application sets, the same value goes to lin_rec709.
    assert materialx_transforms(xml, "g/c", target_colorspace="lin_rec709") == [
        "ND_srgb_texture_to_lin_rec709_color3"] == our_transforms(read_string(xml), "g/c", stdlib, "lin_rec709")


@pytest.mark.oracle
def test_materialx_ignores_nodedef_defaults():
    body = '''<nodedef name="ND_tinted" node="tinted">
    <input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture" />
    <output name="out" type="color3" />
  </nodedef>
  <nodegraph name="NG_tinted" nodedef="ND_tinted"><multiply name="m" type="color3">
    <input name="in1" type="color3" interfacename="tint" /><input name="in2" type="float" value="1" /></multiply>
    <output name="out" type="color3" nodename="m" /></nodegraph>
  <tinted name="dflt" type="color3" />
  <tinted name="given" type="color3"><input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="g22_rec709"
    /></tinted>'''
    xml = f'<?xml version="1.0"?>\n<materialx version="1.39" colorspace="lin_rec709">{body}</materialx>'
    assert materialx_transforms(xml, "dflt") == []
    assert materialx_transforms(xml, "given") == ["ND_g22_rec709_to_lin_rec709_color3"]
