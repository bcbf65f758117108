"""`import` of a .zip package (a document and its textures), from the CLI and the operator: extracted beside the
.blend (or packed), unsafe zips refused with a message and nothing written outside the chosen folder."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import pytest

from bench.png_writer import flat_png
from tests.bpy.harness import bridge, reset_blender
from tests.bpy.test_library import DOC
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy



def _zip(path: Path, name: str = "Oak", escape: bool = False) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr(f"{name}/{name}.mtlx", DOC.format(name=name))
        z.writestr(f"{name}/textures/{name}.png", flat_png((200, 120, 40), 4))
        if escape:
            z.writestr("../outside.txt", "must not be written")
    return path


def _cli(*args) -> subprocess.CompletedProcess:
    return run_addon_cli(*args)


def _reopen(path: Path) -> dict:
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(path))
    images = {i.name: (bpy.path.abspath(i.filepath), i.packed_file is not None) for i in bpy.data.images}
    return {"materials": [m.name for m in bpy.data.materials], "images": images}


def test_cli_imports_a_zip_package_with_its_textures_beside_the_blend(tmp_path):
    package = _zip(tmp_path / "Oak.zip")
    out = tmp_path / "lib" / "oak.blend"
    out.parent.mkdir()
    done = _cli("import", package, "-o", out)
    assert done.returncode == 0, done.stderr
    extracted = out.parent / "oak_files" / "Oak" / "Oak" / "textures" / "Oak.png"
    assert extracted.is_file()
    got = _reopen(out)
    assert "M_Oak" in got["materials"]
    paths = [Path(p).resolve() for p, _packed in got["images"].values()]
    assert extracted.resolve() in paths
    reset_blender()


def test_cli_pack_images_makes_the_blend_self_contained(tmp_path):
    package = _zip(tmp_path / "Oak.zip")
    out = tmp_path / "oak.blend"
    done = _cli("import", package, "-o", out, "--pack-images", "--extract-to", tmp_path / "x")
    assert done.returncode == 0, done.stderr
    got = _reopen(out)
    assert got["images"] and all(packed for _p, packed in got["images"].values())
    reset_blender()


def test_cli_refuses_a_zip_that_writes_outside_its_folder(tmp_path):
    (tmp_path / "in").mkdir()
    package = _zip(tmp_path / "in" / "Evil.zip", escape=True)
    out = tmp_path / "in" / "evil.blend"
    done = _cli("import", package, "-o", out)
    assert done.returncode == 1
    assert "Evil.zip" in done.stderr and "outside.txt" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "outside.txt").exists() and not (tmp_path / "in" / "outside.txt").exists()
    assert not out.exists()


def test_cli_names_a_broken_zip(tmp_path):
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    done = _cli("import", bad, "-o", tmp_path / "b.blend")
    assert done.returncode == 1 and "broken.zip" in done.stderr and "Traceback" not in done.stderr


def test_operator_imports_a_zip_into_an_unsaved_file_and_packs_its_textures(tmp_path, addon):
    import bpy

    bridge()
    reset_blender()
    package = _zip(tmp_path / "Brick.zip", name="Brick")
    assert bpy.ops.import_scene.materialx(filepath=str(package)) == {"FINISHED"}
    assert "M_Brick" in bpy.data.materials
    images = [i for i in bpy.data.images if i.filepath]
    assert images and all(i.packed_file is not None for i in images)
    out = tmp_path / "saved.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(out))
    assert "M_Brick" in _reopen(out)["materials"]
    reset_blender()
