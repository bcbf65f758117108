"""Colour spaces and units of imported values (addon/imp/convert.py), no Blender.

The reference for every converted number is ``mtlx_core``'s evaluator on the same document (what ``mtlx_core
eval`` prints), plus a few numbers the standards fix by hand (sRGB and gamma 2.2 of 0.5, 250 cm, 12 inches, pi/2
radians). The way back (``restore_value``) must give the text as read for an unchanged value, and for a changed
one a value that converts forward to what Blender holds.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

SPACES = ["srgb_texture", "g22_rec709", "g18_rec709", "acescg", "lin_ap1", "g22_ap1", "adobergb", "lin_adobergb",
          "srgb_displayp3", "lin_displayp3", "rec709_display", "gamma22", "srgb_rec709_scene"]


@pytest.fixture(scope="module")
def library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _doc(body: str, doc_space: str | None = "lin_rec709", version: str = "1.39"):
    from mtlx_bridge.mtlx_core.read import read_string

    space = f' colorspace="{doc_space}"' if doc_space else ""
    return read_string(f'<?xml version="1.0"?>\n<materialx version="{version}"{space}>\n{body}\n</materialx>\n')


def _convert(library, doc, path: str):
    """convert() on the input at a name path, as the planner calls it (library with the document)."""
    from mtlx_bridge.addon.imp.convert import ValueConverter
    from mtlx_bridge.mtlx_core.values import parse_value

    *parents, name = path.split("/")
    el = doc
    for part in parents:
        el = el.child(part)
    port = el.input(name)
    lib = library.with_document(doc)
    return ValueConverter(lib, doc).convert(port, port.type, parse_value(port.type, port.attrs["value"]))


def _evaluate(library, doc, path: str):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator

    return Evaluator(doc, library).evaluate_path(path).value


def _close(a, b, tol=1e-9):
    a = a if isinstance(a, tuple) else (a,)
    b = b if isinstance(b, tuple) else (b,)
    return len(a) == len(b) and all(abs(x - y) <= tol * max(1.0, abs(y)) for x, y in zip(a, b, strict=True))


def _constant_graph(graph_space: str, value: str = "0.5, 0.5, 0.5", type_name: str = "color3") -> str:
    return (f'  <nodegraph name="G" colorspace="{graph_space}">\n'
            f'    <constant name="c" type="{type_name}">\n'
            f'      <input name="value" type="{type_name}" value="{value}" />\n    </constant>\n'
            f'    <output name="out" type="{type_name}" nodename="c" />\n  </nodegraph>')


def test_the_issue_example_converts_like_eval(library):
    doc = _doc(_constant_graph("srgb_texture"), version="1.38")
    got = _convert(library, doc, "G/c/value")
    srgb = ((0.5 + 0.055) / 1.055) ** 2.4  # the sRGB standard's decoding of 0.5
    assert _close(got.value, (srgb,) * 3)
    assert f"{got.value[0]:.6f}" == "0.214041"
    assert got.record == {"kind": "colorspace", "from": "srgb_texture", "to": "lin_rec709",
                          "written": "0.5, 0.5, 0.5", "value": list(got.value)}
    assert json.loads(json.dumps(got.record)) == got.record  # kept as JSON on the Blender node
    assert got.warnings == []


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("type_name", ["color3", "color4"])
def test_every_cmlib_space_converts_as_eval_does(library, space, type_name):
    value = "0.8, 0.35, 0.05" if type_name == "color3" else "0.8, 0.35, 0.05, 0.6"
    doc = _doc(_constant_graph(space, value, type_name))
    got = _convert(library, doc, "G/c/value")
    assert got.record is not None and got.record["from"] == space
    assert _close(got.value, _evaluate(library, doc, "G/out"))
    assert got.value[:3] != (0.8, 0.35, 0.05)  # every one of these spaces differs from lin_rec709 for this colour
    if type_name == "color4":
        assert got.value[3] == 0.6  # alpha is not colour managed


def test_gamma22_matches_the_power_law(library):
    got = _convert(library, _doc(_constant_graph("g22_rec709")), "G/c/value")
    assert _close(got.value, (0.5 ** 2.2,) * 3)


def test_the_active_space_is_inherited_and_overridden(library):
    body = ('  <nodegraph name="G">\n'
            '    <input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="g22_rec709" />\n'
            '    <nodegraph name="inner" colorspace="acescg">\n'
            '      <constant name="c" type="color3"><input name="value" type="color3" value="0.5, 0.25, 0.75" />'
            '</constant>\n'
            '      <constant name="own" type="color3"><input name="value" type="color3" value="0.5, 0.5, 0.5" '
            'colorspace="lin_rec709" /></constant>\n'
            '      <output name="out" type="color3" nodename="c" />\n    </nodegraph>\n'
            '    <constant name="plain" type="color3"><input name="value" type="color3" value="0.5, 0.5, 0.5" />'
            '</constant>\n'
            '    <output name="out" type="color3" nodename="plain" />\n  </nodegraph>')
    doc = _doc(body, doc_space="srgb_texture")
    # The document says srgb_texture: it is both the working space and the space of untagged values.
    assert _convert(library, doc, "G/plain/value").record is None
    doc = _doc(body)
    assert _convert(library, doc, "G/plain/value").record is None
    tint = _convert(library, doc, "G/tint")
    assert tint.record["from"] == "g22_rec709" and _close(tint.value, (0.5 ** 2.2,) * 3)
    inner = _convert(library, doc, "G/inner/c/value")
    assert inner.record["from"] == "acescg" and _close(inner.value, _evaluate(library, doc, "G/inner/out"))
    assert _convert(library, doc, "G/inner/own/value").record is None  # its own lin_rec709 wins


def test_aliases_and_none_are_not_converted(library):
    for space in ("lin_rec709", "lin_srgb", "none"):
        got = _convert(library, _doc(_constant_graph(space)), "G/c/value")
        assert got.record is None and got.value == (0.5, 0.5, 0.5) and got.warnings == []
    got = _convert(library, _doc(_constant_graph("srgb_texture"), doc_space="none"), "G/c/value")
    assert got.record is None and got.value == (0.5, 0.5, 0.5)


def test_a_space_cmlib_cant_convert_is_a_warning_and_left_as_written(library):
    doc = _doc(_constant_graph("srgb_texture"), doc_space="acescg")
    got = _convert(library, doc, "G/c/value")
    assert got.value == (0.5, 0.5, 0.5) and got.record is None
    assert [code for code, _ in got.warnings] == ["colorspace-unsupported"]
    assert "srgb_texture" in got.warnings[0][1] and "acescg" in got.warnings[0][1]
    assert _evaluate(library, doc, "G/out") == (0.5, 0.5, 0.5)  # eval leaves it too


def test_nodedef_defaults_are_not_converted(library):
    from mtlx_bridge.addon.imp.convert import ValueConverter

    doc = _doc(_constant_graph("srgb_texture"))
    nd = library.nodedefs["ND_constant_color3"]
    port = nd.input("value")
    got = ValueConverter(library.with_document(doc), doc).convert(port, "color3", (0.5, 0.5, 0.5))
    assert got.record is None and got.value == (0.5, 0.5, 0.5)


# -- units ----------------------------------------------------------------------------------------------------------
UNITS = ('  <nodegraph name="U">\n'
         '    <input name="len" type="float" value="12" unit="inch" unittype="distance" />\n'
         '    <input name="turn" type="float" value="0.5" unit="radian" unittype="angle" />\n'
         '    <rotate2d name="r" type="vector2">\n      <input name="in" type="vector2" value="1, 0" />\n'
         '      <input name="amount" type="float" value="1.5707963" unit="radian" unittype="angle" />\n'
         '    </rotate2d>\n'
         '    <rotate2d name="r2" type="vector2">\n      <input name="in" type="vector2" value="1, 0" />\n'
         '      <input name="amount" type="float" interfacename="turn" />\n    </rotate2d>\n'
         '    <multiply name="d" type="float">\n'
         '      <input name="in1" type="float" value="250" unit="centimeter" unittype="distance" />\n'
         '      <input name="in2" type="float" value="1" />\n    </multiply>\n'
         '    <multiply name="v" type="vector3">\n'
         '      <input name="in1" type="vector3" value="1, 2, 3" unit="millimeter" unittype="distance" />\n'
         '      <input name="in2" type="float" value="1" />\n    </multiply>\n'
         '    <add name="a" type="float">\n      <input name="in1" type="float" interfacename="len" />\n'
         '      <input name="in2" type="float" value="0" />\n    </add>\n'
         '    <output name="rot" type="vector2" nodename="r" />\n'
         '    <output name="rot2" type="vector2" nodename="r2" />\n'
         '    <output name="dist" type="float" nodename="d" />\n'
         '    <output name="vec" type="vector3" nodename="v" />\n'
         '    <output name="iface" type="float" nodename="a" />\n  </nodegraph>')


def test_units_convert_to_the_nodedef_or_scene_unit(library):
    doc = _doc(UNITS, doc_space=None)
    amount = _convert(library, doc, "U/r/amount")  # rotate2d's amount is declared in degrees
    assert _close(amount.value, math.degrees(1.5707963))
    assert amount.record == {"kind": "unit", "from": "radian", "to": "degree", "unittype": "angle",
                             "written": "1.5707963", "value": amount.value}
    dist = _convert(library, doc, "U/d/in1")  # no unit declared by multiply: the scene unit, meter
    assert _close(dist.value, 2.5) and dist.record["to"] == "meter"
    vec = _convert(library, doc, "U/v/in1")
    assert _close(vec.value, (0.001, 0.002, 0.003)) and vec.record["value"] == list(vec.value)
    length = _convert(library, doc, "U/len")  # an interface input: its reader (add) names no unit
    assert _close(length.value, 0.3048) and _close(length.value, _evaluate(library, doc, "U/iface"))
    turn = _convert(library, doc, "U/turn")  # read by rotate2d's amount: degrees
    assert _close(turn.value, math.degrees(0.5)) and turn.record["to"] == "degree"
    for out in ("rot", "rot2", "dist"):
        assert _evaluate(library, doc, f"U/{out}") is not None
    assert _close(_evaluate(library, doc, "U/dist"), dist.value)


def test_units_that_cant_convert_are_warnings(library):
    doc = _doc('  <nodegraph name="U">\n'
               '    <multiply name="d" type="float">\n'
               '      <input name="in1" type="float" value="2" unit="furlong" unittype="distance" />\n'
               '      <input name="in2" type="float" value="0.5" unit="degree" unittype="angle" />\n    </multiply>\n'
               '    <output name="o" type="float" nodename="d" />\n  </nodegraph>', doc_space=None)
    bad = _convert(library, doc, "U/d/in1")
    assert bad.value == 2.0 and bad.record is None and [c for c, _ in bad.warnings] == ["unit-unsupported"]
    no_target = _convert(library, doc, "U/d/in2")  # no scene unit for angles, and multiply declares none
    assert no_target.value == 0.5 and no_target.record is None and no_target.warnings


def test_one_interface_value_read_in_two_units_warns(library):
    doc = _doc('  <nodegraph name="U">\n'
               '    <input name="x" type="float" value="1" unit="radian" unittype="angle" />\n'
               '    <rotate2d name="r" type="vector2"><input name="amount" type="float" interfacename="x" />'
               '</rotate2d>\n'
               '    <nodegraph name="inner">\n      <input name="y" type="float" interfacename="x" />\n'
               '      <multiply name="m" type="float"><input name="in1" type="float" interfacename="y" /></multiply>\n'
               '      <output name="o" type="float" nodename="m" />\n    </nodegraph>\n'
               '    <output name="o" type="vector2" nodename="r" />\n  </nodegraph>', doc_space=None)
    from mtlx_bridge.addon.imp.convert import interface_readers

    x = doc.child("U").input("x")
    assert [p.name_path for p in interface_readers(x)] == ["U/r/amount", "U/inner/m/in1"]
    got = _convert(library, doc, "U/x")
    assert _close(got.value, math.degrees(1.0))  # the first reader's unit
    assert [c for c, _ in got.warnings] == ["unit-readers"]


# -- the way back ---------------------------------------------------------------------------------------------------
def test_an_unchanged_value_goes_back_as_it_was_written(library):
    from mtlx_bridge.addon.imp.convert import restore_value

    got = _convert(library, _doc(_constant_graph("srgb_texture", "0.50, .5, 0.5000")), "G/c/value")
    float32 = tuple(float(f"{c:.7g}") for c in got.value)  # what a Blender socket holds
    assert restore_value("color3", float32, got.record, library) == ("0.50, .5, 0.5000", {}, None)
    six_digits = tuple(float(f"{c:.6g}") for c in got.value)  # what unmap writes before restoring
    assert restore_value("color3", six_digits, got.record, library)[0] == "0.50, .5, 0.5000"


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("colour", [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (0.002, 0.01, 0.03), (0.7, 0.2, 0.9),
                                    (2.5, 0.4, 1.2)])
def test_a_changed_colour_is_converted_back_exactly(library, space, colour):
    from mtlx_bridge.addon.imp.convert import restore_value
    from mtlx_bridge.mtlx_core.colorspace import convert_color
    from mtlx_bridge.mtlx_core.values import parse_value

    got = _convert(library, _doc(_constant_graph(space)), "G/c/value")
    text, changed, why = restore_value("color3", colour, got.record, library)
    assert changed == {} and why is None
    assert text != got.record["written"] or colour == (0.5, 0.5, 0.5)
    back = parse_value("color3", text)
    # Six significant digits are written; forward again, they land on what Blender held.
    assert _close(convert_color(back, space, "lin_rec709", library), colour, tol=2e-5)


def test_a_colour_with_no_preimage_is_written_in_the_working_space(library):
    from mtlx_bridge.addon.imp.convert import restore_value

    got = _convert(library, _doc(_constant_graph("g22_rec709")), "G/c/value")
    text, changed, why = restore_value("color3", (-0.25, 0.5, 0.5), got.record, library)  # g22 clamps at 0
    assert text == "-0.25, 0.5, 0.5" and changed == {"colorspace": "lin_rec709"}
    assert "g22_rec709" in why and "lin_rec709" in why


def test_units_go_back(library):
    from mtlx_bridge.addon.imp.convert import restore_value

    doc = _doc(UNITS, doc_space=None)
    dist = _convert(library, doc, "U/d/in1")
    assert restore_value("float", dist.value, dist.record, library) == ("250", {}, None)
    assert restore_value("float", 4.0, dist.record, library) == ("400", {}, None)
    vec = _convert(library, doc, "U/v/in1")
    assert restore_value("vector3", (0.005, 0.0, 1.0), vec.record, library) == ("5, 0, 1000", {}, None)
    amount = _convert(library, doc, "U/r/amount")
    assert restore_value("float", 180.0, amount.record, library)[0] == "3.14159"
    bad = dict(dist.record, to="parsec")  # a unit this machine's library doesn't know
    text, changed, why = restore_value("float", 4.0, bad, library)
    assert (text, changed) == ("4", {"unit": "parsec"}) and "centimeter" in why


@pytest.mark.slow  # a real process
def test_convert_loads_without_bpy():
    """plan.py's conversions are pure Python: importing them (and the planner) loads no Blender module."""
    from tests.conftest import ROOT

    code = ("import importlib.util, sys\n"
            "spec = importlib.util.spec_from_file_location('cli', 'addon/cli.py')\n"
            "cli = importlib.util.module_from_spec(spec); spec.loader.exec_module(cli); cli.load_package()\n"
            "import mtlx_bridge.addon.imp.convert, mtlx_bridge.addon.imp.plan\n"
            "sys.exit(1 if any(k.split('.')[0] in ('bpy', '_bpy', 'mathutils') for k in sys.modules) else 0)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
