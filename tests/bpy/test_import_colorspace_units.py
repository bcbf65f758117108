"""Colour spaces and units on import and export, as a user meets them: the CLI in a subprocess, the saved .blend
reopened, a render with the exact-colour recipe, and the exported file read back.

Import converts a color3/color4 value from its active colour space into the document's working space, and a
value with a ``unit`` into the unit its reader expects (addon/imp/convert.py), so Blender computes what
``mtlx_core eval`` computes. Export writes the value as read, with its attribute, and converts a value changed in
Blender back into the attribute's space or unit: never twice.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from tests.bpy.harness import ROOT

pytestmark = pytest.mark.bpy

CLI = str(ROOT / "addon" / "cli.py")
SPACES = ["srgb_texture", "g22_rec709", "g18_rec709", "acescg", "lin_ap1", "adobergb", "lin_adobergb",
          "srgb_displayp3", "lin_displayp3", "g22_ap1", "rec709_display"]
SWATCH = "0.8, 0.35, 0.05"


def _colour_document(version: str = "1.38") -> str:
    """The issue's example (a constant 0.5 in an srgb_texture graph), an acescg interface input, a nested graph's
    input inheriting g22_rec709 from its parent, one constant per cmlib space, a color4 with alpha, and a
    material whose base colour is tagged srgb_texture."""
    lines = ['<?xml version="1.0"?>', f'<materialx version="{version}" colorspace="lin_rec709">',
             '  <nodegraph name="G" colorspace="srgb_texture">',
             '    <input name="tint" type="color3" value="0.5, 0.25, 0.75" colorspace="acescg" />',
             '    <constant name="c" type="color3">',
             '      <input name="value" type="color3" value="0.5, 0.5, 0.5" />', '    </constant>',
             '    <multiply name="m" type="color3">', '      <input name="in1" type="color3" nodename="c" />',
             '      <input name="in2" type="color3" interfacename="tint" />', '    </multiply>',
             '    <output name="out" type="color3" nodename="m" />', '  </nodegraph>',
             '  <nodegraph name="outer" colorspace="g22_rec709">', '    <nodegraph name="inner">',
             '      <input name="c" type="color3" value="0.5, 0.5, 0.5" />',
             '      <multiply name="m" type="color3">', '        <input name="in1" type="color3" interfacename="c" />',
             '        <input name="in2" type="float" value="2" />', '      </multiply>',
             '      <output name="out" type="color3" nodename="m" />', '    </nodegraph>',
             '    <output name="out" type="color3" nodegraph="inner" output="out" />', '  </nodegraph>',
             '  <nodegraph name="spaces">']
    for space in SPACES:
        lines += [f'    <constant name="c_{space}" type="color3">',
                  f'      <input name="value" type="color3" value="{SWATCH}" colorspace="{space}" />',
                  '    </constant>']
    lines += ['    <multiply name="alpha" type="color4">',
              '      <input name="in1" type="color4" value="0.8, 0.35, 0.05, 0.6" colorspace="srgb_displayp3" />',
              '      <input name="in2" type="color4" value="1, 1, 1, 1" />', '    </multiply>']
    lines += [f'    <output name="o_{space}" type="color3" nodename="c_{space}" />' for space in SPACES]
    lines += ['    <output name="o_alpha" type="color4" nodename="alpha" />', '  </nodegraph>',
              '  <standard_surface name="surf" type="surfaceshader">',
              '    <input name="base_color" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture" />',
              '  </standard_surface>', '  <surfacematerial name="M" type="material">',
              '    <input name="surfaceshader" type="surfaceshader" nodename="surf" />', '  </surfacematerial>',
              '</materialx>']
    return "\n".join(lines) + "\n"


UNIT_DOCUMENT = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="U">
    <input name="len" type="float" value="12" unit="inch" unittype="distance" />
    <input name="turn" type="float" value="0.5" unit="radian" unittype="angle" />
    <rotate2d name="r" type="vector2">
      <input name="in" type="vector2" value="1, 0" />
      <input name="amount" type="float" value="1.5707963" unit="radian" unittype="angle" />
    </rotate2d>
    <rotate2d name="r2" type="vector2">
      <input name="in" type="vector2" value="1, 0" />
      <input name="amount" type="float" interfacename="turn" />
    </rotate2d>
    <multiply name="d" type="float">
      <input name="in1" type="float" value="250" unit="centimeter" unittype="distance" />
      <input name="in2" type="float" value="1" />
    </multiply>
    <add name="a" type="float">
      <input name="in1" type="float" interfacename="len" />
      <input name="in2" type="float" nodename="d" />
    </add>
    <output name="rot" type="vector2" nodename="r" />
    <output name="rot2" type="vector2" nodename="r2" />
    <output name="sum" type="float" nodename="a" />
  </nodegraph>
</materialx>
"""


def _run(*args: str) -> str:
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          check=False)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc.stdout


def _import(tmp_path, name: str, text: str):
    """Import through the CLI, then reopen the saved .blend here; returns (document path, blend path)."""
    import bpy

    doc = tmp_path / f"{name}.mtlx"
    doc.write_text(text)
    blend = tmp_path / f"{name}.blend"
    _run(CLI, "import", str(doc), "-o", str(blend))
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    return doc, blend


def _eval(doc, path: str) -> tuple[float, ...]:
    out = _run("-m", "mtlx_core", "eval", str(doc), path).strip()
    return tuple(float(x) for x in out.split(","))


def _socket(node, name: str):
    """The Blender socket holding a MaterialX input: a group node's socket of that name, or the socket the
    node's one-node recipe maps the input to."""
    if node.bl_idname == "ShaderNodeGroup":
        return node.inputs[name]
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.mtlx_core.library import load_library

    recipe = recipe_for(load_library().nodedefs[node["mtlx_nodedef"]])
    ident = recipe.inputs[name][0][1]
    return next(s for s in node.inputs if s.identifier == ident)


def _held(node, name: str) -> tuple[float, ...]:
    """The value a MaterialX input has in Blender: its socket's, or, for a colour with a negative channel (a
    colour socket would clamp it), the value of the generated constant linked to it."""
    sock = _socket(node, name)
    if sock.is_linked:
        source = sock.links[0].from_node
        assert source.get("mtlx_generated") == "negative-colour"
        return _values(_socket(source, "value").default_value)
    return _values(sock.default_value)


def _set_held(node, name: str, value: tuple[float, ...]) -> None:
    """Edit a value as a user would: in the socket, or in the generated constant that holds it."""
    sock = _socket(node, name)
    if sock.is_linked:
        _socket(sock.links[0].from_node, "value").default_value = value
    else:
        sock.default_value = value


def _interface(group, name: str):
    return next(i for i in group.interface.items_tree if getattr(i, "in_out", "") == "INPUT" and i.name == name)


def _values(v) -> tuple[float, ...]:
    return tuple(float(c) for c in v) if hasattr(v, "__len__") else (float(v),)


def _close(a, b, tol=1e-5) -> bool:
    return len(a) == len(b) and all(abs(x - y) <= tol * max(1.0, abs(y)) for x, y in zip(a, b, strict=True))


def _export(tmp_path, blend, name: str):
    from mtlx_bridge.mtlx_core.read import read_file

    out = tmp_path / f"{name}_out.mtlx"
    _run(CLI, "export", str(blend), "-o", str(out))
    return out, read_file(out)


def _input(doc, path: str):
    *parents, name = path.split("/")
    el = doc
    for part in parents:
        el = el.child(part)
    return el.input(name)


@pytest.mark.parametrize("version", ["1.38", "1.39"])
def test_colour_values_are_converted_on_import_and_written_back_as_read(tmp_path, version):
    import bpy

    doc, blend = _import(tmp_path, "colours", _colour_document(version))
    group = bpy.data.node_groups["G"]
    constant = _values(_socket(group.nodes["c"], "value").default_value)
    srgb = ((0.5 + 0.055) / 1.055) ** 2.4
    assert _close(constant, (srgb,) * 3, 1e-6) and f"{constant[0]:.6f}" == "0.214041"  # it was 0.5 before
    assert _close(constant, _eval(doc, "G/c"), 1e-6)
    tint = _values(_interface(group, "tint").default_value)[:3]
    assert _close(tint, _eval(doc, "G/tint"), 1e-6) and not _close(tint, (0.5, 0.25, 0.75))
    spaces = bpy.data.node_groups["spaces"]
    for space in SPACES:
        got = _held(spaces.nodes[f"c_{space}"], "value")
        assert _close(got, _eval(doc, f"spaces/o_{space}"), 1e-6), space
        assert not _close(got, (0.8, 0.35, 0.05)), space
    inner = bpy.data.node_groups["outer"].nodes["inner"]  # the nested graph's group node and its interface
    assert _close(_values(inner.inputs["c"].default_value)[:3], (0.5 ** 2.2,) * 3, 1e-6)
    assert _close(_values(_interface(inner.node_tree, "c").default_value)[:3], (0.5 ** 2.2,) * 3, 1e-6)
    surf = next(n for n in bpy.data.materials["M"].node_tree.nodes if n.name == "surf")
    assert _close(_values(_socket(surf, "base_color").default_value)[:3], (srgb,) * 3, 1e-6)

    # Export: every value as written, with its colour space; nothing converted twice.
    out, written = _export(tmp_path, blend, "colours")
    original = _colour_document(version)
    for line in original.splitlines():
        if 'colorspace="' in line and "<input" in line:
            assert line.strip() in out.read_text(), line
    assert _input(written, "G/c/value").value == "0.5, 0.5, 0.5"
    assert written.child("G").get("colorspace") == "srgb_texture"
    assert _input(written, "outer/inner/c").value == "0.5, 0.5, 0.5"
    assert _input(written, "spaces/alpha/in2").value == "1, 1, 1, 1"  # a color4 in a 3-float socket keeps alpha
    for output in ("G/out", "outer/out", "spaces/o_acescg"):
        assert _close(_eval(out, output), _eval(doc, output), 1e-6), output
    assert _close(_eval(out, "spaces/o_alpha"), _eval(doc, "spaces/o_alpha"), 1e-6)


def test_the_render_equals_eval(tmp_path):
    """The exact-colour recipe: G's output through Emission, read back from the EXR, against ``mtlx_core eval``.
    Without the conversion Blender renders 0.5 * tint instead."""
    import bpy
    from mtlx_bridge.addon.tools.preview import render_group_output

    doc, _ = _import(tmp_path, "render", _colour_document())
    expected = _eval(doc, "G/out")
    pixel = render_group_output(bpy.data.node_groups["G"], "out", size=4).pixel(1, 1)[:3]
    assert _close(pixel, expected, 1e-4), (pixel, expected)
    assert not _close(pixel, (0.5 * 0.5, 0.5 * 0.25, 0.5 * 0.75), 1e-2)
    nested = render_group_output(bpy.data.node_groups["outer"], "out", size=4).pixel(1, 1)[:3]
    assert _close(nested, _eval(doc, "outer/out"), 1e-4) and _close(nested, (2 * 0.5 ** 2.2,) * 3, 1e-4)


def test_values_changed_in_blender_go_back_into_their_colour_space(tmp_path):
    import bpy

    _import(tmp_path, "changed", _colour_document())
    group = bpy.data.node_groups["G"]
    _socket(group.nodes["c"], "value").default_value = (0.5, 0.5, 0.5)  # linear 0.5, set in Blender
    _interface(group, "tint").default_value = (0.25, 0.5, 1.0, 1.0)
    spaces = bpy.data.node_groups["spaces"]
    assert spaces.nodes["c_srgb_displayp3"].inputs and _socket(spaces.nodes["c_srgb_displayp3"], "value").is_linked
    _set_held(spaces.nodes["c_srgb_displayp3"], "value", (0.2, 0.4, 0.6))  # held by a generated constant
    _set_held(spaces.nodes["c_g22_rec709"], "value", (-0.1, 0.4, 0.6))  # g22 clamps at 0: no preimage
    edited = tmp_path / "edited.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(edited))
    out, written = _export(tmp_path, edited, "edited")

    value = _input(written, "G/c/value")
    assert value.get("colorspace") is None and written.child("G").get("colorspace") == "srgb_texture"
    encoded = 1.055 * 0.5 ** (1 / 2.4) - 0.055  # sRGB encoding of linear 0.5
    assert _close(tuple(float(x) for x in value.value.split(",")), (encoded,) * 3, 1e-5)
    assert _close(_eval(out, "G/c"), (0.5, 0.5, 0.5), 1e-5)  # read back, it is what Blender held
    tint = _input(written, "G/tint")
    assert tint.get("colorspace") == "acescg" and _close(_eval(out, "G/tint"), (0.25, 0.5, 1.0), 1e-5)
    p3 = _input(written, "spaces/c_srgb_displayp3/value")
    assert p3.get("colorspace") == "srgb_displayp3"
    assert _close(_eval(out, "spaces/o_srgb_displayp3"), (0.2, 0.4, 0.6), 1e-5)
    clamped = _input(written, "spaces/c_g22_rec709/value")
    assert clamped.get("colorspace") == "lin_rec709" and _close(_eval(out, "spaces/o_g22_rec709"),
                                                                  (-0.1, 0.4, 0.6), 1e-5)
    # Untouched values keep their text.
    assert _input(written, "spaces/c_acescg/value").value == SWATCH


def test_units_are_converted_on_import_and_written_back(tmp_path):
    import bpy
    from mtlx_bridge.addon.tools.preview import render_group_output

    doc, blend = _import(tmp_path, "units", UNIT_DOCUMENT)
    group = bpy.data.node_groups["U"]
    assert _close(_values(_socket(group.nodes["d"], "in1").default_value), (2.5,), 1e-6)  # 250 cm in meters
    assert _close(_values(_socket(group.nodes["r"], "amount").default_value), (math.degrees(1.5707963),), 1e-6)
    assert _close(_values(_interface(group, "len").default_value), (0.3048,), 1e-6)  # 12 inches
    assert _close(_values(_interface(group, "turn").default_value), (math.degrees(0.5),), 1e-6)
    for output in ("sum", "rot", "rot2"):
        pixel = render_group_output(group, output, size=4).pixel(1, 1)
        expected = _eval(doc, f"U/{output}")
        assert _close(pixel[:len(expected)], expected, 1e-4), (output, pixel, expected)

    out, written = _export(tmp_path, blend, "units")
    for line in UNIT_DOCUMENT.splitlines():
        if 'unit="' in line:
            assert line.strip() in out.read_text(), line

    bpy.ops.wm.open_mainfile(filepath=str(blend))  # as imported: without the render's preview material
    _socket(bpy.data.node_groups["U"].nodes["d"], "in1").default_value = 4.0
    _interface(bpy.data.node_groups["U"], "turn").default_value = 45.0
    edited = tmp_path / "units_edited.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(edited))
    _, written = _export(tmp_path, edited, "units_edited")
    d_in1 = _input(written, "U/d/in1")
    assert (d_in1.value, d_in1.get("unit")) == ("400", "centimeter")
    turn = _input(written, "U/turn")
    assert turn.get("unit") == "radian" and _close((float(turn.value),), (math.radians(45.0),), 1e-5)
