"""A document-level <input> read through interfacename (MaterialX's TestSuite top_level_input.mtlx): Blender trees
have no interface for it (a material's has none), so the import feeds the reading input from a generated constant
holding the input's value (colour-managed as any value), and export writes the interfacename back.

Rendered, the material shows the document input's colour (it showed the nodedef default, white, 4.9 dB against
MaterialX's OSL); the CLI's export of the saved .blend is the document again.
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import import_text, reset_blender, scene_pixels
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

DOC = """<?xml version="1.0"?>
<materialx version="1.39" colorspace="lin_rec709">
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="unlit" />
  </surfacematerial>
  <input name="tint" type="color3" value="0.5, 0.5, 0.5" colorspace="srgb_texture" />
  <input name="gain" type="float" value="0.8" />
  <surface_unlit name="unlit" type="surfaceshader">
    <input name="emission_color" type="color3" interfacename="tint" />
    <input name="emission" type="float" interfacename="gain" />
  </surface_unlit>
</materialx>
"""


def test_document_input_feeds_the_material_and_exports_back(tmp_path):
    import bpy
    import numpy as np
    from mtlx_bridge.addon.tools.render import setup_recipe_scene
    from mtlx_bridge.mtlx_core.model_compare import first_difference
    from mtlx_bridge.mtlx_core.read import read_file, read_string

    reset_blender()
    report, result = import_text(DOC, folder=str(tmp_path))
    assert result is not None and not report.unsupported and not report.warnings, report.as_dict()
    mat = result.materials["material:M"]
    px = scene_pixels(setup_recipe_scene(mat, size=4, samples=1))
    srgb_half = ((0.5 + 0.055) / 1.055) ** 2.4  # srgb_texture 0.5 in the working space
    assert np.abs(px - srgb_half * 0.8).max() < 1e-5, px[0, 0]
    blend = tmp_path / "doc_inputs.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "back.mtlx"
    proc = run_addon_cli("export", str(blend), "-o", str(out), "--material", "M")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert first_difference(read_file(out), read_string(DOC)) is None, out.read_text()
