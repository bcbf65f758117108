"""MaterialX lights become Blender light objects: a light rig collection named after the document.

The sample (samples/lights_rig.mtlx: a point, a directional and a spot light, and a white Lambertian material) is
imported by the CLI in a subprocess into a saved .blend; the reopened file holds the lights with MaterialX's
colour, energy, direction and cone, no light node in any tree, and each light alone renders a plane with the
imported material as MaterialX's hardware shading computes it (lights/genglsl/mx_*_light.glsl through a
Lambertian BSDF: albedo / pi * cos * E), evaluated here per pixel in numpy. Export gives the document back, lights
included; lights inside nodegraphs come back too. The pure conversions (cone, folding, warnings) are checked on
their own.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.bpy.harness import ROOT, import_text, reset_blender, scene_pixels
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy
SAMPLE = ROOT / "samples" / "lights_rig.mtlx"
SIZE = 16
EPS = 1e-8  # MaterialX's M_FLOAT_EPS
TYPES = {"key_light": "POINT", "sun_light": "SUN", "spot_light": "SPOT"}


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """The sample imported by the CLI into a .blend: (blend path, report dict)."""
    folder = tmp_path_factory.mktemp("lights")
    blend, report = folder / "rig.blend", folder / "report.json"
    run = run_addon_cli("import", str(SAMPLE), "-o", str(blend), "--report", str(report))
    assert run.returncode == 0, run.stderr
    return blend, json.loads(report.read_text())


@pytest.fixture(scope="module")
def sample_lights():
    """The sample's lights as the core reads them: name -> {input: value}."""
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.values import parse_value

    doc = read_file(str(SAMPLE))
    return {n.name: {i.name: parse_value(i.type, i.attrs["value"]) for i in n.inputs()} | {"category": n.category}
            for n in doc.children if getattr(n, "category", "") in ("point_light", "directional_light", "spot_light")}


@pytest.fixture
def reopened(imported):
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(imported[0]))
    yield bpy
    reset_blender()


def test_the_report_lists_the_rig(imported):
    _, report = imported
    assert report["lights"] == [
        {"name": "key_light", "type": "point_light", "blender_object": "key_light"},
        {"name": "sun_light", "type": "directional_light", "blender_object": "sun_light"},
        {"name": "spot_light", "type": "spot_light", "blender_object": "spot_light"}]
    assert "3 lights imported as objects in collection 'lights_rig'" in report["info"]
    assert report["unsupported"] == [] and report["warnings"] == []


def test_the_saved_file_holds_the_lights(reopened, sample_lights):
    from mathutils import Vector

    bpy = reopened
    rig = bpy.data.collections["lights_rig"]
    assert rig.name in bpy.context.scene.collection.children
    assert sorted(o.name for o in rig.objects) == sorted(TYPES)
    for name, values in sample_lights.items():
        obj = bpy.data.objects[name]
        light = obj.data
        assert light.type == TYPES[name]
        assert tuple(light.color) == pytest.approx(values["color"], abs=1e-6)
        expected = values["intensity"] * (1.0 if light.type == "SUN" else 4.0 * math.pi)
        assert light.energy == pytest.approx(expected, rel=1e-6)
        if "position" in values:
            assert tuple(obj.location) == pytest.approx(values["position"], abs=1e-6)
            assert light.shadow_soft_size == 0.0
            power = light.node_tree.nodes["decay_rate"]
            assert power.inputs[1].default_value == pytest.approx(values["decay_rate"])
        else:
            assert light.angle == 0.0
        if "direction" in values:
            # Blender lights shine along their local -Z.
            travel = obj.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))
            assert tuple(travel) == pytest.approx(values["direction"], abs=1e-5)
        if light.type == "SPOT":
            inner, outer = values["inner_angle"], values["outer_angle"]
            assert light.spot_size == pytest.approx(2.0 * math.acos(outer), abs=1e-6)
            assert light.spot_blend == pytest.approx((inner - outer) / (1.0 - outer), abs=1e-6)
    assert not [g.name for g in bpy.data.node_groups if g.get("mtlx_placeholder")]
    for tree in [*bpy.data.node_groups, *(m.node_tree for m in bpy.data.materials if m.node_tree)]:
        assert not [n.name for n in tree.nodes if n.get("mtlx_category") in sample_lights.keys() | set(TYPES)]


def materialx_radiance(values: dict, points: np.ndarray) -> np.ndarray:
    """What MaterialX's hardware shading gives a white Lambertian plane (normal +Z) at ``points`` for one light:
    mx_*_light.glsl's intensity times mx_oren_nayar_diffuse_bsdf's response (roughness 0): cos / pi."""
    color = np.asarray(values["color"])
    if values["category"] == "directional_light":
        to_light = -np.broadcast_to(np.asarray(values["direction"]), points.shape)
        irradiance = np.broadcast_to(color * values["intensity"], points.shape)
    else:
        to_light = np.asarray(values["position"]) - points
        distance = np.linalg.norm(to_light, axis=-1, keepdims=True) + EPS
        to_light = to_light / distance
        irradiance = color * values["intensity"] / (distance + 1.0) ** (values.get("decay_rate", 2.0) + EPS)
        if values["category"] == "spot_light":
            low, high = min(values["inner_angle"], values["outer_angle"]), values["inner_angle"]
            cos = to_light @ -np.asarray(values["direction"])
            t = np.clip((cos - low) / (high - low), 0.0, 1.0)
            irradiance = irradiance * (t * t * (3.0 - 2.0 * t))[..., None]
    return irradiance * np.clip(to_light[..., 2:3], EPS, 1.0) / math.pi


def test_each_light_renders_as_materialx_defines_it(reopened, sample_lights):
    from mtlx_bridge.addon.tools.render import setup_recipe_scene

    bpy = reopened
    scene = setup_recipe_scene(bpy.data.materials["white_diffuse"], size=SIZE, samples=1)
    scene.cycles.light_sampling_threshold = 0.0
    rig = bpy.data.collections["lights_rig"]
    scene.collection.children.link(rig)
    centres = -1.0 + 2.0 * (np.arange(SIZE) + 0.5) / SIZE  # what the orthographic camera sees of the plane
    x, y = np.meshgrid(centres, centres)  # row j is y (Blender's pixels start at the bottom), column i is x
    points = np.stack([x, y, np.zeros_like(x)], axis=-1)
    for name, values in sample_lights.items():
        for obj in rig.objects:
            obj.hide_render = obj.name != name
        got = scene_pixels(scene)
        expected = materialx_radiance(values, points)
        peak = expected.max()
        lit = expected > 1e-3 * peak
        assert lit.sum() > SIZE, name  # the light reaches a good part of the frame
        relative = np.abs(got[lit] - expected[lit]) / expected[lit]
        assert relative.max() < 1e-3, (name, relative.max())
        assert np.abs(got[~lit] - expected[~lit]).max(initial=0.0) < 1e-3 * peak, name


def test_export_gives_the_lights_back(imported, tmp_path):
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    out = tmp_path / "rig.mtlx"
    run = run_addon_cli("export", str(imported[0]), "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert first_difference(read_file(str(SAMPLE)), read_file(str(out))) is None



def test_edited_lights_export_what_blender_holds(imported, tmp_path):
    """A user moves, re-aims, recolours and dims the imported lights, saves, and exports with the CLI: the
    document's lights get those values (exp/light_edits.py inverts the import's conversions), everything else
    comes back as read, and importing the export gives the edited lights again."""
    import bpy
    from mtlx_bridge.addon.imp.lights import plan_lights
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    bpy.ops.wm.open_mainfile(filepath=str(imported[0]))
    key, sun, spot = (bpy.data.objects[n] for n in ("key_light", "sun_light", "spot_light"))
    key.location = (1.0, -2.0, 3.0)
    key.data.energy *= 2.0
    key.data.color = (0.5, 0.6, 0.7)
    key.data.node_tree.nodes["decay_rate"].inputs[1].default_value = 1.0
    sun.data.energy = 3.0
    spot.rotation_euler = (0.0, 0.0, 0.0)  # straight down
    spot.data.spot_size = 2.0 * math.acos(0.9)
    spot.data.spot_blend = 0.2
    edited = tmp_path / "edited.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(edited))
    reset_blender()
    out = tmp_path / "edited.mtlx"
    run = run_addon_cli("export", str(edited), "-o", str(out))
    assert run.returncode == 0, run.stderr[-2000:]
    assert "edited in Blender" in run.stdout + run.stderr

    doc = read_file(str(out))

    def value(light: str, name: str) -> tuple[float, ...]:
        return tuple(float(v) for v in doc.child(light).input(name).attrs["value"].split(","))

    assert value("key_light", "position") == pytest.approx((1.0, -2.0, 3.0), abs=1e-6)
    assert value("key_light", "intensity") == pytest.approx((12.0,), rel=1e-6)
    assert value("key_light", "color") == pytest.approx((0.5, 0.6, 0.7), abs=1e-6)
    assert value("key_light", "decay_rate") == pytest.approx((1.0,))
    assert value("sun_light", "intensity") == pytest.approx((3.0,), rel=1e-6)
    assert value("sun_light", "direction") == pytest.approx((0.300768, 0.200512, -0.932381), abs=1e-6)  # as read
    assert value("spot_light", "direction") == pytest.approx((0.0, 0.0, -1.0), abs=1e-6)
    assert value("spot_light", "outer_angle") == pytest.approx((0.9,), abs=1e-6)
    assert value("spot_light", "inner_angle") == pytest.approx((0.9 + 0.2 * 0.1,), abs=1e-6)
    assert value("spot_light", "position") == pytest.approx((-0.3, 0.2, 1.2), abs=1e-6)  # not moved: as read
    original = read_file(str(SAMPLE))
    for name in ("stage", "white_bsdf", "white_surface", "white_diffuse"):
        assert first_difference(original.child(name), doc.child(name)) is None, name

    plans = {p.name: p for p in plan_lights(doc, load_library())[0]}  # what importing the export makes
    assert plans["key_light"].location == pytest.approx((1.0, -2.0, 3.0), abs=1e-6)
    assert plans["key_light"].energy == pytest.approx(48.0 * math.pi, rel=1e-6)  # 4 pi * 12
    assert plans["spot_light"].spot_size == pytest.approx(2.0 * math.acos(0.9), abs=1e-6)
    assert plans["spot_light"].spot_blend == pytest.approx(0.2, abs=1e-5)

NESTED = """<?xml version="1.0"?>
<materialx version="1.39">
  <constant name="half" type="float"><input name="value" type="float" value="0.5" /></constant>
  <multiply name="power" type="float">
    <input name="in1" type="float" nodename="half" /><input name="in2" type="float" value="6" />
  </multiply>
  <point_light name="folded" type="lightshader">
    <input name="position" type="vector3" value="100, 0, 200" unit="centimeter" unittype="distance" />
    <input name="color" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture" />
    <input name="intensity" type="float" nodename="power" />
  </point_light>
  <nodegraph name="rig">
    <input name="power" type="float" value="3" />
    <spot_light name="spot" type="lightshader">
      <input name="position" type="vector3" value="0, 0, 2" />
      <input name="direction" type="vector3" value="0, 0, -1" />
      <input name="color" type="color3" value="1, 1, 1" />
      <input name="intensity" type="float" interfacename="power" />
      <input name="inner_angle" type="float" value="0.8" />
      <input name="outer_angle" type="float" value="0.9" />
    </spot_light>
    <constant name="c" type="float"><input name="value" type="float" value="0.5" /></constant>
    <output name="light_out" type="lightshader" nodename="spot" />
    <output name="f" type="float" nodename="c" />
    <nodegraph name="inner">
      <directional_light name="sun" type="lightshader">
        <input name="direction" type="vector3" value="0, 0, -1" />
        <input name="color" type="color3" value="1, 1, 1" />
        <input name="intensity" type="float" value="2" />
      </directional_light>
      <output name="o" type="lightshader" nodename="sun" />
    </nodegraph>
    <output name="sun_out" type="lightshader" nodegraph="inner" output="o" />
  </nodegraph>
</materialx>
"""


def test_lights_in_nodegraphs_become_objects_and_come_back(tmp_path):
    import bpy
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file, read_string

    reset_blender()
    report, result = import_text(NESTED, name="nested_rig.mtlx", folder=str(tmp_path))
    assert result is not None and report.unsupported == [], report.as_dict()
    assert [r["name"] for r in report.lights] == ["folded", "rig/spot", "rig/inner/sun"]
    folded = bpy.data.objects["folded"]
    # Folded by the core's evaluator: 0.5 * 6, centimetres to metres, sRGB 0.5 to linear.
    assert folded.data.energy == pytest.approx(4.0 * math.pi * 3.0, rel=1e-6)
    assert tuple(folded.location) == pytest.approx((1.0, 0.0, 2.0))
    assert folded.data.color[0] == pytest.approx(0.214041, abs=1e-5)
    spot = bpy.data.objects["spot"].data
    assert spot.energy == pytest.approx(4.0 * math.pi * 3.0, rel=1e-6)  # the graph's interface value
    # An outer cosine above the inner one: MaterialX's edge is hard, at the inner cosine.
    assert spot.spot_size == pytest.approx(2.0 * math.acos(0.8), abs=1e-6) and spot.spot_blend == 0.0
    rig_tree = result.groups["rig"]
    assert [s.name for s in rig_tree.interface.items_tree if s.in_out == "OUTPUT"] == ["f"]
    assert not any(n.get("mtlx_category") in ("spot_light", "directional_light") for n in rig_tree.nodes)
    out = tmp_path / "out.mtlx"
    materials, groups = imported_from(report.source)
    export_materialx(out, materials, groups, source=report.source)
    assert first_difference(read_string(NESTED), read_file(str(out))) is None

    # Edited: the position goes back in the document's centimetres, the colour keeps its meaning (a linear value,
    # said so against the sRGB it was written in), and the folded intensity becomes a value (a warning says so).
    folded.location = (1.5, 0.0, 2.0)
    folded.data.color = (0.5, 0.5, 0.5)
    folded.data.energy = 4.0 * math.pi * 5.0
    bpy.data.objects["sun"].data.energy = 2.0  # unchanged: written as read
    export = export_materialx(out, materials, groups, source=report.source)
    light = read_file(str(out)).child("folded")
    assert light.input("position").attrs == {"name": "position", "type": "vector3", "value": "150, 0, 200",
                                             "unit": "centimeter", "unittype": "distance"}
    assert light.input("color").attrs == {"name": "color", "type": "color3", "value": "0.5, 0.5, 0.5"}
    assert light.input("intensity").attrs == {"name": "intensity", "type": "float", "value": "5"}
    assert any("'intensity' was connected" in w for w in export.warnings), export.warnings
    assert [i for i in export.info if "edited in Blender" in i] == [
        "light 'folded': position, color, intensity written from its Blender light 'folded' (edited in Blender)"]


def test_what_is_not_exact_is_said():
    reset_blender()
    text = """<?xml version="1.0"?>
<materialx version="1.39">
  <image name="img" type="color3"><input name="file" type="filename" value="missing.png" /></image>
  <spot_light name="degrees" type="lightshader">
    <input name="position" type="vector3" value="0, 0, 2" />
    <input name="direction" type="vector3" value="0, 0, -2" />
    <input name="color" type="color3" nodename="img" />
    <input name="intensity" type="float" value="5" />
    <input name="inner_angle" type="float" value="20" />
    <input name="outer_angle" type="float" value="30" />
  </spot_light>
  <point_light name="unlit" type="lightshader">
    <input name="decay_rate" type="float" value="3" />
  </point_light>
</materialx>
"""
    report, result = import_text(text, name="odd.mtlx")
    assert result is not None
    said = "\n".join(report.warnings)
    assert "'color' has no constant value" in said
    assert "direction has length 2" in said
    assert "are compared with cosines" in said and "lights nothing" in said
    assert "no intensity is set" in said and "no colour is set" in said
    import bpy

    assert bpy.data.objects["degrees"].data.energy == 0.0  # as dark as MaterialX's spot with these values
    assert bpy.data.objects["unlit"].data.node_tree.nodes["decay_rate"].inputs[1].default_value == 3.0


def test_the_option_off_makes_no_lights():
    import bpy
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    report, result = import_materialx(str(SAMPLE), ImportOptions(lights=False))
    assert result is not None and report.lights == [] and not bpy.data.lights
    assert report.unsupported == []  # still no placeholder: the lights are simply not made


@pytest.mark.parametrize(("inner", "outer", "size", "blend"), [
    (0.95, 0.85, 2.0 * math.acos(0.85), 0.1 / 0.15),  # the usual cone
    (0.8, 0.9, 2.0 * math.acos(0.8), 0.0),  # outer above inner: a hard edge at the inner cosine
    (0.5, -0.5, math.pi, 0.5),  # wider than a hemisphere: Blender stops at 180 degrees
])
def test_spot_cone(inner, outer, size, blend):
    from mtlx_bridge.addon.imp.lights import spot_cone

    said: list[str] = []
    got_size, got_blend, dark = spot_cone(inner, outer, said.append)
    assert (got_size, got_blend, dark) == (pytest.approx(size), pytest.approx(blend), False)
    assert bool(said) == (outer < 0)


def test_the_import_operator_makes_a_rig_per_import(addon):
    import bpy

    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLE)) == {"FINISHED"}
    rig = bpy.data.collections["lights_rig"]
    assert rig.name in bpy.context.scene.collection.children
    assert sorted(o.data.type for o in rig.objects) == ["POINT", "SPOT", "SUN"]
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLE)) == {"FINISHED"}  # again: a second rig beside
    assert sorted(c.name for c in bpy.context.scene.collection.children) == ["lights_rig", "lights_rig.001"]


# -- pbrlib's light: an EDF the renderer places ------------------------------------------------------------------
EDF_SAMPLE = ROOT / "samples" / "edf_light.mtlx"
# What the sample's lights must become: colour (the uniform_edf's, folded) and intensity * 2^exposure.
EDF_LIGHTS = {"warm_lamp": ((1.0, 0.6, 0.3), 2.0 * 2.0 ** 1.5), "cool_lamp": ((0.2, 0.4, 0.5), 5.0)}
# Where the test places them (MaterialX's light has none of its own): above the plane, off its centre.
EDF_PLACES = {"warm_lamp": (0.3, -0.2, 1.1), "cool_lamp": (-0.5, 0.4, 0.7)}


@pytest.fixture(scope="module")
def edf_imported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("edf_lights")
    blend, report = folder / "edf.blend", folder / "report.json"
    run = run_addon_cli("import", str(EDF_SAMPLE), "-o", str(blend), "--report", str(report))
    assert run.returncode == 0, run.stderr
    return blend, json.loads(report.read_text())


def test_the_edf_light_is_a_point_light_at_the_origin(edf_imported):
    import bpy

    blend, report = edf_imported
    assert report["lights"] == [{"name": n, "type": "light", "blender_object": n} for n in EDF_LIGHTS]
    assert report["unsupported"] == [] and report["warnings"] == [], report
    assert "2 lights imported as objects in collection 'edf_light'" in report["info"]
    assert any("has no position of its own" in line and "warm_lamp, cool_lamp" in line for line in report["info"])
    assert not any(line.startswith("Eevee") for line in report["info"])  # Blender's own falloff: no light tree
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    try:
        assert sorted(o.name for o in bpy.data.collections["edf_light"].objects) == sorted(EDF_LIGHTS)
        for name, (color, strength) in EDF_LIGHTS.items():
            obj = bpy.data.objects[name]
            assert obj.data.type == "POINT" and tuple(obj.location) == (0.0, 0.0, 0.0)
            assert tuple(obj.data.color) == pytest.approx(color, abs=1e-6)
            assert obj.data.energy == pytest.approx(4.0 * math.pi * strength, rel=1e-6)
            assert obj.data.shadow_soft_size == 0.0 and obj["mtlx_category"] == "light"
            tree = obj.data.node_tree
            assert tree is None or "decay_rate" not in tree.nodes
    finally:
        reset_blender()


def test_the_edf_light_renders_as_materialx_defines_it(edf_imported):
    """MaterialX's HwLightNode: edf / d^2 * intensity * 2^exposure, through a Lambertian BSDF (cos / pi)."""
    import bpy
    from mtlx_bridge.addon.tools.render import setup_recipe_scene

    bpy.ops.wm.open_mainfile(filepath=str(edf_imported[0]))
    try:
        scene = setup_recipe_scene(bpy.data.materials["white_diffuse"], size=SIZE, samples=1)
        scene.cycles.light_sampling_threshold = 0.0
        rig = bpy.data.collections["edf_light"]
        scene.collection.children.link(rig)
        centres = -1.0 + 2.0 * (np.arange(SIZE) + 0.5) / SIZE
        x, y = np.meshgrid(centres, centres)
        points = np.stack([x, y, np.zeros_like(x)], axis=-1)
        for name, (color, strength) in EDF_LIGHTS.items():
            for obj in rig.objects:
                obj.hide_render = obj.name != name
            rig.objects[name].location = EDF_PLACES[name]
            to_light = np.asarray(EDF_PLACES[name]) - points
            distance = np.linalg.norm(to_light, axis=-1, keepdims=True)
            expected = (np.asarray(color) * strength / distance ** 2 * (to_light[..., 2:3] / distance) / math.pi)
            got = scene_pixels(scene)
            relative = np.abs(got - expected) / expected
            assert relative.max() < 1e-4, (name, relative.max())
    finally:
        reset_blender()


def test_the_edf_light_comes_back_on_export(edf_imported, tmp_path):
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    out = tmp_path / "edf.mtlx"
    run = run_addon_cli("export", str(edf_imported[0]), "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert first_difference(read_file(str(EDF_SAMPLE)), read_file(str(out))) is None


def test_an_edited_edf_light_writes_its_intensity_and_says_what_it_cannot(edf_imported, tmp_path):
    """Blender's energy is 4 pi * intensity * 2^exposure: a brighter lamp writes its intensity (its exposure, 1.5,
    stays); MaterialX's light has no position and takes its colour from its EDF, so a move or a new colour is
    said and not written."""
    import bpy
    from mtlx_bridge.mtlx_core.read import read_file

    bpy.ops.wm.open_mainfile(filepath=str(edf_imported[0]))
    lamp = bpy.data.objects["warm_lamp"]
    lamp.data.energy = 4.0 * math.pi * 3.0 * 2.0 ** 1.5
    lamp.location = (0.0, 0.0, 1.0)
    lamp.data.color = (0.2, 0.2, 0.2)
    edited = tmp_path / "edf_edited.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(edited))
    reset_blender()
    out = tmp_path / "edf_edited.mtlx"
    run = run_addon_cli("export", str(edited), "-o", str(out))
    assert run.returncode == 0, run.stderr
    said = run.stdout + run.stderr
    assert "where it is and its colour can't be written" in said, said
    lamp_element = read_file(str(out)).child("warm_lamp")
    assert float(lamp_element.input("intensity").attrs["value"]) == pytest.approx(3.0, rel=1e-6)
    assert lamp_element.input("exposure").attrs["value"] == "1.5"


EDF_ODD = """<?xml version="1.0"?>
<materialx version="1.39">
  <light name="no_edf" type="lightshader" />
  <conical_edf name="cone" type="EDF"><input name="color" type="color3" value="1, 0, 0" /></conical_edf>
  <light name="conical" type="lightshader"><input name="edf" type="EDF" nodename="cone" /></light>
  <image name="img" type="color3"><input name="file" type="filename" value="missing.png" /></image>
  <uniform_edf name="textured" type="EDF"><input name="color" type="color3" nodename="img" /></uniform_edf>
  <light name="varying" type="lightshader"><input name="edf" type="EDF" nodename="textured" /></light>
  <nodegraph name="rig">
    <input name="gain" type="float" value="2" />
    <uniform_edf name="e" type="EDF"><input name="color" type="color3" value="0.5, 0.5, 0.5" /></uniform_edf>
    <light name="inside" type="lightshader">
      <input name="edf" type="EDF" nodename="e" />
      <input name="exposure" type="float" interfacename="gain" />
    </light>
    <output name="o" type="lightshader" nodename="inside" />
  </nodegraph>
</materialx>
"""


def test_what_the_edf_light_cannot_read_is_said(tmp_path):
    import bpy
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    report, result = import_text(EDF_ODD, name="odd_edf.mtlx", folder=str(tmp_path))
    assert result is not None and report.unsupported == [], report.as_dict()
    assert [r["name"] for r in report.lights] == ["no_edf", "conical", "varying", "rig/inside"]
    said = "\n".join(report.warnings)
    assert "no edf is connected" in said and "is a conical_edf" in said and "'color' has no constant value" in said
    assert bpy.data.objects["no_edf"].data.energy == 0.0
    assert tuple(bpy.data.objects["conical"].data.color) == (1.0, 1.0, 1.0)  # white, said
    assert bpy.data.objects["conical"].data.energy == pytest.approx(4.0 * math.pi)  # intensity 1, exposure 0
    inside = bpy.data.objects["inside"].data
    assert inside.energy == pytest.approx(4.0 * math.pi * 4.0) and tuple(inside.color) == pytest.approx((0.5,) * 3)
    assert [s.name for s in result.groups["rig"].interface.items_tree if s.in_out == "OUTPUT"] == []
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from

    out = tmp_path / "out.mtlx"
    materials, groups = imported_from(report.source)
    export_materialx(out, materials, groups, source=report.source)
    assert first_difference(read_file(str(tmp_path / "odd_edf.mtlx")), read_file(str(out))) is None
