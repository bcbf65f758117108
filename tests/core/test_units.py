"""Unit conversion of values in the evaluator (mtlx_core/units.py).

Expected values are the unit definitions' ratios worked out by hand (1 inch = 0.0254 m, 1 radian = 180/π degrees
as stdlib_defs.mtlx rounds it: 57.295779513). The ``oracle`` tests compare the ratio our evaluator applies with
the one PyMaterialX 1.39.5 writes into generated OSL (printed with 6 decimals, computed in float32).
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mtlx_core.evaluate import Evaluator
from mtlx_core.library import load_library
from mtlx_core.read import read_file, read_string
from mtlx_core.units import DEFAULT_TARGET_UNITS, MtlxUnitError, UnitManager, convert_unit, unit_scales
from mtlx_core.values import parse_value
from tests.conftest import DATA, ROOT
from tests.core.test_colorspace import generate_osl

mx = pytest.importorskip("MaterialX")
MX_LIBRARIES = Path(mx.__file__).parent / "libraries"
CS_DATA = DATA / "colorspace"
RADIAN = 57.295779513  # degrees, as stdlib_defs.mtlx defines the radian


@pytest.fixture(scope="module")
def stdlib():
    return load_library([MX_LIBRARIES])


def document(body: str):
    return read_string(f'<?xml version="1.0"?>\n<materialx version="1.39">\n{body}\n</materialx>\n')


def constant(value: str, type_name: str = "float", name: str = "c", attrs: str = "") -> str:
    return (f'<constant name="{name}" type="{type_name}"><input name="value" type="{type_name}" value="{value}"'
            f'{attrs} /></constant>')


def close(actual, expected, tol: float = 1e-12) -> bool:
    if isinstance(expected, tuple):
        return len(actual) == len(expected) and all(close(a, e, tol) for a, e in zip(actual, expected, strict=True))
    return math.isclose(actual, expected, rel_tol=tol, abs_tol=tol)


# A nodedef that declares a unit type on one input and a unit on another (its graph adds them).
MEASURE = '''
  <nodedef name="ND_measure" node="measure">
    <input name="d" type="float" value="1" unittype="distance" />
    <input name="cm" type="float" value="1" unittype="distance" unit="centimeter" />
    <output name="out" type="float" />
  </nodedef>
  <nodegraph name="NG_measure" nodedef="ND_measure">
    <add name="s" type="float"><input name="in1" type="float" interfacename="d" />
      <input name="in2" type="float" interfacename="cm" /></add>
    <output name="out" type="float" nodename="s" />
  </nodegraph>'''


# -- the library's units ------------------------------------------------------------------------------------------
def test_units_come_from_the_library(stdlib):
    scales = unit_scales(stdlib)
    assert set(scales) >= {"distance", "angle"}
    assert scales["distance"]["meter"] == 1.0 and scales["distance"]["inch"] == 0.0254
    assert set(scales["distance"]) == {"nanometer", "micron", "millimeter", "centimeter", "inch", "foot", "yard",
                                       "meter", "kilometer", "mile"}
    assert scales["angle"] == {"degree": 1.0, "radian": RADIAN}
    assert DEFAULT_TARGET_UNITS == {"distance": "meter"}


def test_convert_unit(stdlib):
    assert convert_unit(100.0, "centimeter", "meter", "distance", stdlib) == 1.0
    assert close(convert_unit((1.0, 2.0), "foot", "inch", "distance", stdlib), (12.0, 24.0))
    assert convert_unit(math.pi, "radian", "degree", "angle", stdlib) == math.pi * RADIAN
    assert convert_unit(3.0, "meter", "meter", "distance", stdlib) == 3.0
    with pytest.raises(MtlxUnitError, match="unknown distance unit 'parsec'"):
        convert_unit(1.0, "parsec", "meter", "distance", stdlib)
    with pytest.raises(MtlxUnitError, match="unknown unit type 'mass'"):
        convert_unit(1.0, "gram", "kilogram", "mass", stdlib)


def test_a_document_can_add_units_and_unit_types(stdlib):
    body = '''
  <unitdef name="UD_my_distance" unittype="distance"><unit name="furlong" scale="201.168" /></unitdef>
  <unittypedef name="mass" />
  <unitdef name="UD_mass" unittype="mass"><unit name="gram" scale="0.001" /><unit name="kilogram" /></unitdef>
  ''' + constant("2", name="f", attrs=' unit="furlong" unittype="distance"') + constant(
        "1500", name="m", attrs=' unit="gram" unittype="mass"')
    evaluator = Evaluator(document(body), stdlib, target_units={"distance": "meter", "mass": "kilogram"})
    assert close(evaluator.evaluate_path("f").value, 402.336)
    assert close(evaluator.evaluate_path("m").value, 1.5)
    assert evaluator.issues == []


# -- in the evaluator ---------------------------------------------------------------------------------------------
def test_distances_convert_into_meter(stdlib):
    evaluator = Evaluator(read_file(CS_DATA / "units.mtlx"), stdlib)
    assert evaluator.evaluate_path("length").value == 1.0  # 100 centimeter
    assert close(evaluator.evaluate_path("size").value, (0.0254, 0.0508, 0.0762))
    assert evaluator.issues == []


def test_every_vector_size_converts_every_component(stdlib):
    for type_name, value, want in (("vector2", "1, 2", (0.0254, 0.0508)),
                                   ("vector4", "1, 2, 3, 4", (0.0254, 0.0508, 0.0762, 0.1016))):
        doc = document(constant(value, type_name, attrs=' unit="inch" unittype="distance"'))
        assert close(Evaluator(doc, stdlib).evaluate_path("c").value, want), type_name


def test_angles_convert_into_the_nodedef_unit(stdlib):
    evaluator = Evaluator(read_file(CS_DATA / "units.mtlx"), stdlib)
    # rotate2d's amount is in degrees: π/2 radian is a quarter turn, (1, 0) -> (0, -1) as mx_rotate_vector2 turns.
    assert close(evaluator.evaluate_path("turn").value, (0.0, -1.0), 1e-9)
    assert close(evaluator.evaluate_path("turn/amount").value, math.pi / 2 * RADIAN)
    # Through a compound graph's interface input: the inner rotate2d's nodedef decides the target.
    assert close(evaluator.evaluate_path("g/out").value, (-1.0, 0.0), 1e-9)
    assert evaluator.issues == []


def test_target_units(stdlib):
    doc = document(constant("100", attrs=' unit="centimeter" unittype="distance"') + constant(
        "1", name="m", attrs=' unit="meter" unittype="distance"'))
    evaluator = Evaluator(doc, stdlib, target_units={"distance": "centimeter"})
    assert evaluator.evaluate_path("c").value == 100.0
    assert evaluator.evaluate_path("m").value == 100.0


def test_the_nodedef_unit_and_unittype_are_used(stdlib):
    body = MEASURE + '''
  <measure name="feet" type="float"><input name="cm" type="float" value="1" unit="foot" unittype="distance" /></measure>
  <measure name="untyped" type="float"><input name="d" type="float" value="250" unit="centimeter" /></measure>
  <measure name="dflt" type="float" />'''
    evaluator = Evaluator(document(body), stdlib)
    assert close(evaluator.evaluate_path("feet/cm").value, 30.48)  # into the nodedef's centimeter
    assert close(evaluator.evaluate_path("feet").value, 1.0 + 30.48)
    # The unit type comes from the nodedef when the input gives none (MaterialX's generator skips this case).
    assert evaluator.evaluate_path("untyped/d").value == 2.5
    # Nodedef defaults are used as written.
    assert evaluator.evaluate_path("dflt").value == 2.0
    assert evaluator.issues == []


def test_conversions_that_cant_be_done_leave_the_value_and_report_why(stdlib):
    body = (constant("1", name="angle", attrs=' unit="radian" unittype="angle"')
            + constant("1", name="unknown", attrs=' unit="parsec" unittype="distance"')
            + constant("1", name="untyped", attrs=' unit="centimeter"')
            + constant("1", name="mass", attrs=' unit="gram" unittype="mass"')
            + constant("1, 1, 1", "color3", name="colour", attrs=' unit="inch" unittype="distance"'))
    evaluator = Evaluator(document(body), stdlib)
    for name in ("angle", "unknown", "untyped", "mass"):
        assert evaluator.evaluate_path(name).value == 1.0, name
    assert evaluator.evaluate_path("colour").value == (1.0, 1.0, 1.0)
    messages = {i.name_path.split("/")[0]: i.message for i in evaluator.issues}
    assert {i.code for i in evaluator.issues} == {"unit-unsupported"}
    assert "no target angle unit for 'radian'" in messages["angle"]
    assert "unknown distance unit 'parsec'" in messages["unknown"]
    assert "unit 'centimeter' has no unittype" in messages["untyped"]
    assert "unknown unit type 'mass'" in messages["mass"]
    assert "only float and vectorN values" in messages["colour"]
    assert all(m.endswith("the value is used as written") for m in messages.values())


def test_filename_units_are_left_to_the_image(stdlib):
    doc = document('<nodegraph name="g"><input name="file" type="filename" value="d.exr" unit="millimeter" '
                   'unittype="distance" /></nodegraph>')
    evaluator = Evaluator(doc, stdlib)
    assert evaluator.evaluate_path("g/file").value == "d.exr" and evaluator.issues == []


def test_unit_manager_declaration(stdlib):
    doc = read_file(CS_DATA / "units.mtlx")
    manager = UnitManager(Evaluator(doc, stdlib).library)
    amount = doc.descendant("turn/amount")
    assert manager.declaration(amount).get("unit") == "degree"
    assert manager.declaration(doc.descendant("g/angle")) is None  # a compound graph declares nothing


@pytest.mark.slow  # a real process
def test_cli_eval_shows_the_converted_value():
    run = subprocess.run([sys.executable, "-m", "mtlx_core", "eval", str(CS_DATA / "units.mtlx"), "size"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "0.0254, 0.0508, 0.0762"


# -- against MaterialX's shader generator -------------------------------------------------------------------------
def materialx_ratio(xml: str, path: str, **options) -> float | None:
    """The ratio MaterialX multiplies the value by (its unit node's in2), or None when it inserts none."""
    found = re.findall(r"float \w+_unit_in2 = ([-0-9.e]+)", generate_osl(xml, path, **options))
    assert len(found) <= 1
    return float(found[0]) if found else None


def our_ratio(xml: str, path: str, input_name: str, library, **options) -> float | None:
    doc = read_string(xml)
    holder = doc.descendant(f"{path}/{input_name}")
    written = parse_value(holder.type, holder.get("value"))
    value = Evaluator(doc, library, **options).evaluate_path(f"{path}/{input_name}").value
    if value == written:
        return None
    ratios = {v / w for v, w in zip(value, written, strict=True)} if isinstance(value, tuple) else {value / written}
    assert max(ratios) - min(ratios) < 1e-12 * max(ratios)  # one ratio for every component
    return ratios.pop()


ORACLE_CASES = [
    # (body, path, input, options)
    (constant("100", attrs=' unit="centimeter" unittype="distance"'), "c", "value", {}),
    (constant("2", attrs=' unit="mile" unittype="distance"'), "c", "value", {}),
    (constant("1, 2, 3", "vector3", attrs=' unit="inch" unittype="distance"'), "c", "value", {}),
    (constant("1, 2, 3, 4", "vector4", attrs=' unit="millimeter" unittype="distance"'), "c", "value", {}),
    (constant("100", attrs=' unit="centimeter" unittype="distance"'), "c", "value", {"distance_unit": "inch"}),
    ('<rotate2d name="r" type="vector2"><input name="amount" type="float" value="2" unit="radian" '
     'unittype="angle" /></rotate2d>', "r", "amount", {}),
    (MEASURE + '<measure name="m" type="float"><input name="cm" type="float" value="2" unit="foot" '
     'unittype="distance" /></measure>', "m", "cm", {}),
    (MEASURE + '<measure name="m" type="float"><input name="d" type="float" value="2" unit="yard" '
     'unittype="distance" /></measure>', "m", "d", {}),
    (constant("1, 1, 1", "color3", attrs=' unit="inch" unittype="distance"'), "c", None, {}),
]


@pytest.mark.oracle
@pytest.mark.parametrize(("body", "path", "input_name", "options"), ORACLE_CASES)
def test_materialx_applies_the_same_ratio(stdlib, body, path, input_name, options):
    xml = f'<?xml version="1.0"?>\n<materialx version="1.39">{body}</materialx>'
    theirs = materialx_ratio(xml, path, **options)
    if input_name is None:
        assert theirs is None
        return
    target = {"target_units": {"distance": options["distance_unit"]}} if options else {}
    ours = our_ratio(xml, path, input_name, stdlib, **target)
    assert ours is not None and theirs is not None
    assert math.isclose(ours, theirs, rel_tol=2e-6, abs_tol=1e-6), (ours, theirs)
