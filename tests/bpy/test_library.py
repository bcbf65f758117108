"""`addon/cli.py library` on generated packages: zips with a texture each, a broken zip, a zip that tries to write
outside its folder, a document with errors. What is checked is what the user gets: the exit code and messages of
the real command, the reopened library .blend, its catalog file, the JSON report and the contact sheet."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from bench.png_writer import flat_png
from tests.bpy.harness import reset_blender
from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "addon" / "cli.py"
NAMES = ("Oak", "Brick", "Steel")
DOC = """<?xml version="1.0"?>
<materialx version="1.39" doc="{name} material">
  <nodegraph name="NG_{name}">
    <image name="img" type="color3"><input name="file" type="filename" value="textures/{name}.png" /></image>
    <multiply name="mul" type="color3">
      <input name="in1" type="color3" nodename="img" />
      <input name="in2" type="color3" value="0.8, 0.8, 0.8" />
    </multiply>
    <output name="out" type="color3" nodename="mul" />
  </nodegraph>
  <standard_surface name="SR_{name}" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="NG_{name}" output="out" />
  </standard_surface>
  <surfacematerial name="M_{name}" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_{name}" />
  </surfacematerial>
</materialx>
"""
BAD = """<?xml version="1.0"?>
<materialx version="1.39">
  <standard_surface name="S" type="surfaceshader"><input name="base_color" type="color3" nodename="nowhere" />
  </standard_surface>
</materialx>
"""


def _packages(root: Path) -> Path:
    src = root / "src"
    src.mkdir(parents=True)
    for i, name in enumerate(NAMES):
        with zipfile.ZipFile(src / f"{name}.zip", "w") as zf:
            zf.writestr(f"{name}.mtlx", DOC.format(name=name))
            zf.writestr(f"textures/{name}.png", flat_png((200 - 60 * i, 60 + 60 * i, 40), 4))
            zf.writestr("LICENSE.txt", "CC0 1.0 Universal\n\nNo rights reserved.\n")
    (src / "broken.zip").write_bytes(b"PK\x03\x04 this was cut short")
    with zipfile.ZipFile(src / "evil.zip", "w") as zf:
        zf.writestr("Evil.mtlx", DOC.format(name="Evil"))
        zf.writestr("../../escaped.txt", "written outside")
    (src / "loose").mkdir()
    (src / "loose" / "bad.mtlx").write_text(BAD)
    return src


def _library(*args: str | Path) -> subprocess.CompletedProcess:
    return run_addon_cli("library", *args, timeout=900)


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    return _packages(tmp_path_factory.mktemp("library"))


@pytest.fixture(scope="module")
def wired():
    probe = subprocess.run([sys.executable, str(CLI), "library", "--help"], capture_output=True, text=True,
                           timeout=300, cwd=ROOT)
    if probe.returncode != 0:
        pytest.skip("addon/cli.py has no 'library' command yet (commands.py must add library_cli.add_parsers)")


@pytest.fixture(scope="module")
def first_run(wired, packages):
    out = packages.parent / "out"
    args = (packages, "-o", out / "LIB.blend", "--jobs", "2", "--previews", "--preview-size", "16",
            "--preview-samples", "1", "--report", out / "r.json", "--html", out / "r.html")
    return out, args, _library(*args)


def _assets(path: Path) -> dict[tuple[str, str], dict]:
    """The assets of a reopened .blend: (kind, name) -> what the asset browser shows of it."""
    import bpy
    import numpy as np

    bpy.ops.wm.open_mainfile(filepath=str(path))
    try:
        found = {}
        for kind, blocks in (("material", bpy.data.materials), ("group", bpy.data.node_groups)):
            for block in blocks:
                data = block.asset_data
                if data is None:
                    continue
                preview = block.preview
                pixels = np.zeros(0)
                if preview is not None and preview.image_size[0]:
                    pixels = np.empty(preview.image_size[0] * preview.image_size[1] * 4, dtype=np.float32)
                    preview.image_pixels_float.foreach_get(pixels)
                found[(kind, block.name)] = {
                    "catalog": data.catalog_id, "tags": [t.name for t in data.tags], "description": data.description,
                    "license": data.license, "key": data.get("mtlx_library_key"),
                    "source_text": block.get("mtlx_source"),
                    "preview": tuple(preview.image_size) if preview is not None else (0, 0),
                    "preview_varies": bool(pixels.size and np.ptp(pixels.reshape(-1, 4)[:, :3]) > 0.01)}
        images = {i.name: i.packed_file is not None or Path(bpy.path.abspath(i.filepath)).is_file()
                  for i in bpy.data.images}
        packed = {i.name for i in bpy.data.images if i.packed_file is not None}
        texts = {t.name for t in bpy.data.texts}
        return {"assets": found, "images": images, "texts": texts, "packed": packed}
    finally:
        reset_blender()


def _catalogs(folder: Path) -> dict[str, str]:
    lines = (folder / "blender_assets.cats.txt").read_text().splitlines()
    assert "VERSION 1" in lines
    return {p[0]: p[1] for p in (line.split(":") for line in lines if line.count(":") == 2)}


def test_every_asset_has_its_catalog_tags_description_licence_and_preview(first_run):
    out, _, run = first_run
    assert run.returncode == 1, run.stderr  # three sources failed: the batch went on, the exit says so
    assert "Traceback" not in run.stderr
    assert "broken.zip: error: not a readable zip" in run.stderr
    assert "evil.zip: error: member '../../escaped.txt'" in run.stderr
    assert "bad.mtlx:3: error:" in run.stderr and "nowhere" in run.stderr
    assert not any(out.parent.rglob("escaped.txt")) and not (out.parent.parent / "escaped.txt").exists()
    assert "[4/4]" in run.stderr and "doc/s, ETA" in run.stderr  # a progress line per converted document
    library = _assets(out / "LIB.blend")
    assets = library["assets"]
    expected = {(kind, f"{prefix}_{n}") for n in NAMES for kind, prefix in (("material", "M"), ("group", "NG"))}
    assert set(assets) == expected
    catalogs = _catalogs(out)
    for (kind, name), asset in assets.items():
        stem = name.split("_", 1)[1]
        assert catalogs[asset["catalog"]] == f"src/{stem}", name
        assert {"standard_surface", "image", "multiply", "MaterialX 1.39"} <= set(asset["tags"]), name
        assert asset["description"] == f"{stem} material"
        assert asset["license"] == "CC0 1.0 Universal"
        assert asset["key"] == f"src/{stem}.zip/{stem}.mtlx"
        assert asset["source_text"] in library["texts"]  # the source record export starts from came along
        assert asset["preview"] == (16, 16) and asset["preview_varies"], (kind, name)
    assert len(library["images"]) == 3 and all(library["images"].values())  # textures resolve from the library
    assert not library["packed"]


def test_pack_images_makes_the_library_self_contained(wired, packages):
    out = packages.parent / "packed"
    run = _library(packages / "Oak.zip", "-o", out / "LIB.blend", "--pack-images", "--catalogs", "files")
    assert run.returncode == 0, run.stderr
    library = _assets(out / "LIB.blend")
    assert library["packed"] == set(library["images"]) and len(library["packed"]) == 1
    assert _catalogs(out)[library["assets"][("material", "M_Oak")]["catalog"]] == "Oak/Oak"


def test_report_and_contact_sheet(first_run):
    out, _, _ = first_run
    report = json.loads((out / "r.json").read_text())
    by_key = {d["key"]: d for d in report["documents"]}
    assert set(by_key) == {"src/Oak.zip/Oak.mtlx", "src/Brick.zip/Brick.mtlx", "src/Steel.zip/Steel.mtlx",
                           "src/broken.zip", "src/evil.zip", "src/loose/bad.mtlx"}
    assert report["converted"] == 4 and report["failed"] == 3
    oak = by_key["src/Oak.zip/Oak.mtlx"]
    assert oak["materials"] == ["M_Oak"] and oak["groups"] == ["NG_Oak"] and oak["error"] == ""
    assert oak["seconds"] > 0 and {"warnings", "unsupported", "approximate"} <= set(oak)
    assert any(a["category"] == "standard_surface" for a in oak["approximate"])  # the surface maps approximately
    assert "nowhere" in by_key["src/loose/bad.mtlx"]["error"]
    page = (out / "r.html").read_text()
    assert page.count("<img ") == 6 and "M_Oak" in page and "src/Oak" in page and "not a readable zip" in page
    for png in oak["previews"].values():
        assert Path(png).is_file() and Path(png).stat().st_size > 0


def test_a_rerun_converts_nothing(first_run):
    out, args, _ = first_run
    stamp = (out / "LIB.blend").stat().st_mtime_ns
    again = _library(*args)
    assert again.returncode == 1  # the failed documents are still failed
    report = json.loads((out / "r.json").read_text())
    assert report["converted"] == 0 and report["skipped"] == 4 and not report["written"]
    assert "doc/s" not in again.stderr  # no document went through conversion
    assert (out / "LIB.blend").stat().st_mtime_ns == stamp


def test_shards_merged_equal_the_unsharded_run(wired, packages):
    out = packages.parent / "shards"
    whole = _library(packages, "-o", out / "whole" / "LIB.blend")
    one = _library(packages, "-o", out / "p1" / "P1.blend", "--shard", "1/2", "--report", out / "p1.json")
    two = _library(packages, "-o", out / "p2" / "P2.blend", "--shard", "2/2", "--report", out / "p2.json")
    assert {whole.returncode, one.returncode, two.returncode} <= {0, 1}, whole.stderr + one.stderr + two.stderr
    converted = [json.loads((out / f"p{i}.json").read_text())["converted"] for i in (1, 2)]
    assert all(converted) and sum(converted) == 4  # both shards had work, and together all of it
    merged = _library("merge", out / "p1" / "P1.blend", out / "p2" / "P2.blend", "-o", out / "all" / "LIB.blend")
    assert merged.returncode == 1 and "bad.mtlx:3: error:" in merged.stderr, merged.stderr
    a, b = _assets(out / "whole" / "LIB.blend"), _assets(out / "all" / "LIB.blend")
    assert a["assets"] == b["assets"] and len(a["assets"]) == 6
    assert all(b["images"].values()) and a["texts"] == b["texts"]
    assert _catalogs(out / "whole") == _catalogs(out / "all")


def test_a_worker_process_converts_the_tasks_it_is_sent(packages):
    """The worker `--jobs N` starts (one task a line on stdin, one answer a line on stdout, then its part .blend):
    run as its own process, on one good and one bad document."""
    from mtlx_bridge.addon.tools import library

    work = packages.parent / "worker"
    work.mkdir()
    (work / "options.json").write_text(json.dumps({"conversion": {}, "parts": str(work), "prefix": "w9"}))
    good = {"key": "loose/Oak.mtlx", "path": str(work / "Oak.mtlx"), "source": "Oak.mtlx", "catalog": "loose",
            "slug": "oak", "previews_dir": str(work), "licence": ""}
    (work / "Oak.mtlx").write_text(DOC.format(name="Oak"))
    bad = {**good, "key": "loose/bad.mtlx", "path": str(packages / "loose" / "bad.mtlx"), "source": "bad.mtlx"}
    lines = "".join(json.dumps(t) + "\n" for t in (good, bad))
    run = subprocess.run(library.worker_command(str(work / "options.json")), input=lines, capture_output=True,
                         text=True, timeout=600, cwd=work)
    assert run.returncode == 0, run.stderr
    answers = [line[len("MTLXLIB "):] for line in run.stdout.splitlines() if line.startswith("MTLXLIB ")]
    assert answers[0] == "ready" and answers[-1] == "done" and len(answers) == 4
    oak, failed = json.loads(answers[1]), json.loads(answers[2])
    assert oak["error"] == "" and oak["materials"] == ["M_Oak"] and oak["worker"] == "w9"
    assert Path(oak["part"]).is_file()
    assert {(b[0], b[1], b[3]) for b in oak["blocks"]} >= {("materials", "M_Oak", "asset"),
                                                            ("node_groups", "NG_Oak", "asset")}
    assert "nowhere" in failed["error"] and not failed["materials"]


def test_shared_definition_groups_are_kept_once_only_when_they_compute_the_same():
    """Every document builds its own copy of the definition groups (mx/…); the library keeps one copy of each,
    and only of copies that compute the same thing."""
    import bpy
    from mtlx_bridge.addon.tools.library_assets import dedupe_shared

    reset_blender()
    try:
        def definition(name: str, operation: str, value: float):
            group = bpy.data.node_groups.new(name, "ShaderNodeTree")
            group["mtlx_recipe"] = 1
            node = group.nodes.new("ShaderNodeMath")
            node.operation, node.inputs[1].default_value = operation, value
            return group

        def user(group):
            from mtlx_bridge.addon.blender.compat import material_tree

            mat = bpy.data.materials.new(f"uses {group.name}")  # 4.5: no node tree until asked
            material_tree(mat).nodes.new("ShaderNodeGroup").node_tree = group
            return mat

        first, same, other_op, other_value = (definition("mx/ND_a", "ADD", 0.5), definition("mx/ND_a", "ADD", 0.5),
                                              definition("mx/ND_a", "MULTIPLY", 0.5),
                                              definition("mx/ND_a", "ADD", 0.25))
        users = [user(g) for g in (first, same, other_op, other_value)]
        local = definition("NG_local", "ADD", 0.5)  # not a shared definition group: never merged
        local_copy = definition("NG_local", "ADD", 0.5)
        known: dict = {}
        removed = dedupe_shared([first, same, other_op, other_value, local, local_copy], known)
        assert len(removed) == 1
        trees = [next(n for n in m.node_tree.nodes if n.bl_idname == "ShaderNodeGroup").node_tree for m in users]
        assert trees[0] == trees[1] == first and trees[2] == other_op and trees[3] == other_value
        assert len(bpy.data.node_groups) == 5  # the copy of `first` is gone, nothing else
        assert local.name in bpy.data.node_groups and local_copy.name in bpy.data.node_groups
    finally:
        reset_blender()
