"""File > Import > MaterialX Library: the operator converts a folder of packages in a separate process, leaves the
open file alone, writes the library and adds its folder as an asset library."""

from __future__ import annotations

import os

import pytest

from tests.bpy.harness import reset_blender
from tests.bpy.test_import_zip import _zip

pytestmark = pytest.mark.bpy


def test_the_operator_writes_the_library_and_adds_it_to_the_preferences(tmp_path, addon):
    import bpy

    reset_blender()
    src = tmp_path / "downloads"
    src.mkdir()
    _zip(src / "Oak.zip")
    _zip(src / "Brick.zip", name="Brick")
    out = tmp_path / "lib" / "Library.blend"
    before = {m.name for m in bpy.data.materials}
    libraries = bpy.context.preferences.filepaths.asset_libraries
    try:
        done = bpy.ops.import_scene.materialx_library(source=str(src), output=str(out), jobs=1, previews=False,
                                                      add_library=True, wait=True)
        assert done == {"FINISHED"}
        assert {m.name for m in bpy.data.materials} == before  # the open file is untouched
        added = [lib for lib in libraries if os.path.normpath(lib.path) == os.path.normpath(str(out.parent))]
        assert len(added) == 1
        bpy.ops.wm.open_mainfile(filepath=str(out))
        assets = {m.name for m in bpy.data.materials if m.asset_data is not None}
        assert {"M_Oak", "M_Brick"} <= assets
    finally:
        for lib in [lib for lib in libraries if os.path.normpath(lib.path) == os.path.normpath(str(out.parent))]:
            libraries.remove(lib)
        reset_blender()


def test_the_operator_names_a_missing_source(tmp_path, addon):
    import bpy

    with pytest.raises(RuntimeError, match="no such folder or zip"):
        bpy.ops.import_scene.materialx_library(source=str(tmp_path / "nowhere"), output=str(tmp_path / "l.blend"),
                                               wait=True)
