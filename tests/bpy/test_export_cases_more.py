"""Blender -> MaterialX -> Blender for the exact rows of tests/bpy/export_cases_more.py (Blackbody over 500 to
12600 K, Wavelength over 360 to 800 nm): the group rendered by Cycles, exported, imported again into an empty
Blender and rendered the same way agrees within 1e-4 at every pixel (and Camera and Window coordinates, written
through the recipe camera's matrices); the approximate rows (White Noise, the Voronoi
features) export without a lost node and with their warnings. Wavelength's XYZ -> scene linear conversion is the
running Blender's (Blender 4.5's configuration differs from 5.x's by up to 5e-4 per entry): the test passes it in
as the export is to (reverse_textures3.set_xyz_to_scene_linear), which changes nothing on 5.x.
"""

from __future__ import annotations

import pytest

from tests.bpy.export_cases import case_group, round_trip
from tests.bpy.export_cases_more import APPROXIMATE, EXACT, build
from tests.bpy.harness import reset_blender

pytestmark = pytest.mark.bpy


@pytest.fixture
def running_blenders_xyz():
    import bpy  # noqa: F401  (mathutils comes with it)
    import mathutils
    from mtlx_bridge.addon.table import reverse_textures3

    saved = reverse_textures3.XYZ_TO_RGB
    reverse_textures3.set_xyz_to_scene_linear([tuple(mathutils.Color(v).from_xyz_d65_to_scene_linear())
                                               for v in ((1, 0, 0), (0, 1, 0), (0, 0, 1))])
    yield
    reverse_textures3.XYZ_TO_RGB = saved


def test_more_nodes_round_trip(tmp_path, running_blenders_xyz):
    reset_blender()
    group, names = case_group("more_nodes", make=build)
    worst, report = round_trip(group, names, tmp_path / "more.mtlx")
    assert report.unsupported == [], report.as_dict()
    text = "\n".join(report.warnings)
    assert "White Noise: MaterialX's cellnoise" in text and "Distance to Edge as (F2 - F1) / 2" in text, text
    print({k: f"{v:.2e}" for k, v in worst.items()})
    exact = {k: v for k, v in worst.items() if k not in APPROXIMATE}
    assert set(exact) == {"blackbody", "blackbody_low", "wavelength", "texcoord_camera", "texcoord_window"}
    assert {k: v for k, v in exact.items() if v > EXACT} == {}
