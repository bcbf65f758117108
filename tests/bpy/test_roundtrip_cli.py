"""`addon/cli.py roundtrip FILE --out DIR` (addon/tools/roundtrip.py) with documents whose textures sit beside them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.bpy

TEXTURED = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="texNG"{prefix}>
    <image name="img" type="color3">
      <input name="file" type="filename" value="grid.png" />
      <input name="filtertype" type="string" value="closest" />
    </image>
    <output name="out" type="color3" nodename="img" />
  </nodegraph>
  <standard_surface name="SR" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="texNG" output="out" />
  </standard_surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
</materialx>
"""


def _png(path: Path) -> Path:
    """A 4 x 4 red and blue checker saved as PNG with bpy."""
    import bpy

    path.parent.mkdir(parents=True, exist_ok=True)
    image = bpy.data.images.new("grid", 4, 4, alpha=True)
    pixels = []
    for y in range(4):
        for x in range(4):
            pixels += [1.0, 0.2, 0.1, 1.0] if (x + y) % 2 else [0.1, 0.3, 0.9, 1.0]
    image.pixels.foreach_set(pixels)
    image.filepath_raw = str(path)
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)
    return path


def _document(folder: Path, text: str, texture: str = "grid.png") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    _png(folder / texture)
    doc = folder / "textured.mtlx"
    doc.write_text(text)
    return doc


def _cli(*args: str) -> int:
    from mtlx_bridge.addon.tools.commands import main

    return main(list(args))


def test_texture_beside_the_document_survives_the_round_trip(tmp_path):
    doc = _document(tmp_path / "src", TEXTURED.format(prefix=""))
    out = tmp_path / "out"
    assert _cli("roundtrip", str(doc), "--out", str(out)) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["passed"] and report["errors"] == []
    assert report["structural_diff"] is None
    png = str((tmp_path / "src" / "grid.png").resolve())
    assert report["images"]["original"] == [png] == report["images"]["reimport"]
    assert report["max_pixel_difference"] == 0.0
    assert Path(report["export"]).parent == out.resolve()  # written in --out, not beside the source


def test_texture_under_a_fileprefix_survives_the_round_trip(tmp_path):
    doc = _document(tmp_path / "src", TEXTURED.format(prefix=' fileprefix="textures/"'), "textures/grid.png")
    from mtlx_bridge.addon.tools.roundtrip import roundtrip

    report = roundtrip(str(doc), str(tmp_path / "out"))
    assert report["passed"], report
    assert report["images"]["reimport"] == [str((tmp_path / "src" / "textures" / "grid.png").resolve())]


def test_a_reformatted_document_is_compared_pixel_by_pixel(tmp_path):
    """Tabs and other spacing: the export is equal but not text-identical, so both sides are rendered."""
    text = TEXTURED.format(prefix="").replace("\n  ", "\n\t").replace(" />", "/>")
    doc = _document(tmp_path / "src", text)
    from mtlx_bridge.addon.tools.roundtrip import PIXEL_TOLERANCE, roundtrip

    report = roundtrip(str(doc), str(tmp_path / "out"))
    assert report["text_identical"] is False and report["pixel_check"] == "measured"
    assert any("reimport_" in p for p in report["renders"])
    assert report["passed"], report
    assert report["max_pixel_difference"] <= PIXEL_TOLERANCE


def test_a_text_identical_export_skips_the_second_render(tmp_path):
    doc = _document(tmp_path / "src", TEXTURED.format(prefix=""))
    from mtlx_bridge.addon.tools.roundtrip import roundtrip

    report = roundtrip(str(doc), str(tmp_path / "out"))
    assert report["text_identical"] is True and report["pixel_check"].startswith("skipped")
    assert not any("reimport_" in p for p in report["renders"])
    assert report["passed"]


def test_a_missing_texture_is_reported_in_the_image_lists(tmp_path):
    doc = _document(tmp_path / "src", TEXTURED.format(prefix=""))
    (tmp_path / "src" / "grid.png").unlink()
    from mtlx_bridge.addon.tools.roundtrip import roundtrip

    report = roundtrip(str(doc), str(tmp_path / "out"))
    # Listed by the path it was looked for at: the export's rebased name points at the same one.
    missing = f"{tmp_path / 'src' / 'grid.png'} (missing)"
    assert report["images"]["original"] == [missing] == report["images"]["reimport"]
    assert report["passed"], report  # missing on both sides alike: the round trip itself is sound


def test_anchored_file_names_compare_by_the_file_they_name(tmp_path):
    """A rebased export (another folder, another fileprefix, the same file) compares equal; another file not."""
    from mtlx_bridge.addon.tools.roundtrip import anchored
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    source = tmp_path / "a" / "doc.mtlx"
    rebased = tmp_path / "b" / "c" / "doc.mtlx"
    other = tmp_path / "b" / "other.mtlx"
    for path, prefix, value in ((source, ' fileprefix="textures/"', "grid.png"),
                                (rebased, ' fileprefix="../../a/textures/"', "grid.png"),
                                (other, "", "../a/textures/elsewhere.png")):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(TEXTURED.format(prefix=prefix).replace('value="grid.png"', f'value="{value}"'))
    assert first_difference(read_file(source), read_file(rebased)) is not None
    assert first_difference(anchored(read_file(source)), anchored(read_file(rebased))) is None
    assert first_difference(anchored(read_file(source)), anchored(read_file(other))) is not None


def test_a_pixel_difference_fails_the_comparison():
    from mtlx_bridge.addon.tools.roundtrip import _compare

    report: dict = {"errors": []}
    assert _compare({"a": [0.0, 0.5]}, {"a": [0.0, 0.5]}, report) == 0.0
    assert _compare({"a": [0.0, 0.5]}, {"a": [0.0, 0.6]}, report) == pytest.approx(0.1)
    assert _compare({"a": [0.0]}, {}, report) == float("inf") and report["errors"]
