"""The ``image_filtering`` import option: "exact" filters Linear images in nodes, as the core evaluates them.

Cycles renders of the exact recipe against the core's evaluation (mtlx_core/image_eval.py) at every pixel of a
16 x 16 render over uv in [-0.6, 1.6], so every address mode wraps, clamps, mirrors or borders: Linear and
Closest filters, each address mode, an sRGB and a raw file, a non-square 5 x 3 noise texture. Then what the
user gets besides: the recipe's shape, the report's info line, the CLI flag, and the round trip (the exact
recipe exports as the ``image`` node it was read from).
"""

from __future__ import annotations

import random
import tempfile
from pathlib import Path

import pytest

from bench.png_writer import encode_png
from tests.bpy.test_map_geometry import (
    _clean_data,
    _fresh_blender,
    evaluate,
    measured_uvs,
    render,
    shown,
)
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy
__all__ = ["_clean_data", "_fresh_blender"]  # the shared fixtures, used here too
SIZE = 16
TOL = 1e-4
MODES = ("periodic", "clamp", "mirror", "constant")
DEFAULT = "0.3, 0.6, 0.9"  # the constant mode's border and off-image value


@pytest.fixture(scope="module")
def noise(tmp_path_factory) -> Path:
    """A 5 x 3 RGB texture of random bytes: neighbouring texels differ, so filtering shows everywhere."""
    rng = random.Random(17)
    path = tmp_path_factory.mktemp("tex") / "noise.png"
    path.write_bytes(encode_png([bytes(rng.randrange(256) for _ in range(5 * 3)) for _ in range(3)]))
    return path


def document(file: Path, out_type: str = "color3", filtertype: str = "linear", mode: str = "periodic",
             colorspace: str = "srgb_texture") -> str:
    """G/out = image(tc * 2.2 - 0.6): the plane's uv [0, 1] reads the texture over [-0.6, 1.6]."""
    default = {"float": "0.3", "vector2": "0.3, 0.6", "color4": DEFAULT + ", 0.5"}.get(out_type, DEFAULT)
    return f"""<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <texcoord name="tc" type="vector2" />
    <multiply name="scaled" type="vector2">
      <input name="in1" type="vector2" nodename="tc" />
      <input name="in2" type="float" value="2.2" />
    </multiply>
    <subtract name="moved" type="vector2">
      <input name="in1" type="vector2" nodename="scaled" />
      <input name="in2" type="float" value="0.6" />
    </subtract>
    <image name="n" type="{out_type}">
      <input name="file" type="filename" value="{file}" colorspace="{colorspace}" />
      <input name="texcoord" type="vector2" nodename="moved" />
      <input name="default" type="{out_type}" value="{default}" />
      <input name="uaddressmode" type="string" value="{mode}" />
      <input name="vaddressmode" type="string" value="{mode}" />
      <input name="filtertype" type="string" value="{filtertype}" />
    </image>
    <output name="out" type="{out_type}" nodename="n" />
  </nodegraph>
</materialx>
"""


def import_exact(text: str):
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    path = Path(tempfile.mkdtemp(prefix="mtlx_exact_")) / "doc.mtlx"
    path.write_text(text)
    report, result = import_materialx(str(path), ImportOptions(image_filtering="exact"))
    assert result is not None, report.errors
    return report, result


def worst(result, text: str, out_type: str) -> float:
    """The largest difference of any pixel's channel from the core's evaluation at that pixel's uv."""
    r = render(result, SIZE)
    error = 0.0
    for (x, y), uv in measured_uvs(SIZE).items():
        expected = shown(out_type, evaluate(text, at=uv))
        error = max(error, *(abs(a - e) for a, e in zip(r.pixel(x, y)[:3], expected, strict=True)))
    return error


@pytest.mark.parametrize("colorspace", ["srgb_texture", "raw"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("filtertype", ["linear", "closest"])
def test_exact_recipe_renders_as_the_core_evaluates(noise, filtertype, mode, colorspace):
    text = document(noise, filtertype=filtertype, mode=mode, colorspace=colorspace)
    report, result = import_exact(text)
    assert not report.warnings, report.warnings
    node = result.groups["G"].nodes["n"]
    if filtertype == "closest" and mode != "constant" and colorspace == "raw":  # agrees in both engines as is
        assert node.bl_idname == "ShaderNodeTexImage" and node.interpolation == "Closest"
    else:  # a constant border of the default and an sRGB decode need the exact group, Closest too
        lookups = [n for n in node.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"]
        assert len(lookups) == 4 and {n.interpolation for n in lookups} == {"Closest"}
        assert {n.image.colorspace_settings.name for n in lookups} == {"Non-Color"}  # decoded after the blend
    assert worst(result, text, "color3") <= TOL


@pytest.mark.parametrize(("out_type", "filtertype"), [("float", "linear"), ("vector2", "closest"),
                                                      ("color4", "linear"), ("vector3", "linear")])
def test_exact_recipe_other_output_types(noise, out_type, filtertype):
    text = document(noise, out_type=out_type, filtertype=filtertype, mode="constant")
    report, result = import_exact(text)
    assert not report.warnings, report.warnings
    assert worst(result, text, out_type) <= TOL


def test_default_filtering_keeps_one_image_texture_node(noise):
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    path = noise.parent / "default.mtlx"
    path.write_text(document(noise))
    report, result = import_materialx(str(path))
    node = result.groups["G"].nodes["n"]
    assert node.bl_idname == "ShaderNodeTexImage" and node.interpolation == "Linear"
    assert any(line.startswith("image filtering: blender") for line in report.info), report.info


def test_report_says_which_filtering_and_images_share_copies(noise):
    text = document(noise).replace('<output name="out"', f"""<image name="m" type="color3">
      <input name="file" type="filename" value="{noise}" colorspace="srgb_texture" />
      <input name="texcoord" type="vector2" nodename="tc" />
    </image>
    <output name="out2" type="color3" nodename="m" />
    <output name="out\"""")
    report, result = import_exact(text)
    assert any(line.startswith("image filtering: exact (2 of 2") for line in report.info), report.info
    group = result.groups["G"]
    # the same file, size and settings: one copy of the recipe group for both nodes
    assert group.nodes["n"].node_tree is group.nodes["m"].node_tree


def test_cli_flag_and_round_trip(noise, tmp_path):
    """``import --image-filtering exact`` builds the exact recipe; exporting the .blend gives the document back."""
    src = tmp_path / "doc.mtlx"
    src.write_text(document(noise, mode="mirror"))
    blend, report, out = tmp_path / "doc.blend", tmp_path / "report.json", tmp_path / "back.mtlx"
    done = run_addon_cli("import", src, "-o", blend, "--image-filtering", "exact", "--report", report)
    assert done.returncode == 0, done.stderr
    assert "image filtering: exact (1 of 1" in report.read_text()
    done = run_addon_cli("export", blend, "-o", out)
    assert done.returncode == 0, done.stderr
    from mtlx_bridge.addon.tools.roundtrip import anchored
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    assert first_difference(anchored(read_file(src)), anchored(read_file(out))) is None


def test_cli_rejects_an_unknown_filtering(noise, tmp_path):
    done = run_addon_cli("import", noise, "-o", tmp_path / "x.blend", "--image-filtering", "smooth")
    assert done.returncode == 2 and "--image-filtering" in done.stderr



@pytest.mark.parametrize("exact", [True, False])
def test_import_operator_checkbox(addon, noise, tmp_path, exact):
    import bpy

    path = tmp_path / "doc.mtlx"
    path.write_text(document(noise))
    assert bpy.ops.import_scene.materialx(filepath=str(path), exact_image_filtering=exact) == {"FINISHED"}
    node = bpy.data.node_groups["G"].nodes["n"]
    assert node.bl_idname == ("ShaderNodeGroup" if exact else "ShaderNodeTexImage")
