"""Export written away from the imported document: relative file names are rebased (and export says so), the
round trip works with textures, a value beside a connection is kept, and export warns only about real losses.
The CLI runs as a subprocess; the written .mtlx is parsed back."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, bridge
from tests.conftest import CORPUS, run_addon_cli

pytestmark = pytest.mark.bpy
SAMPLES = ROOT / "samples"

TEXTURED = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G" fileprefix="textures/">
    <image name="a" type="color3">
      <input name="file" type="filename" value="checker.png" />
    </image>
    <output name="a_out" type="color3" nodename="a" />
  </nodegraph>
  <nodegraph name="H">
    <image name="b" type="color3">
      <input name="file" type="filename" value="textures/checker.png" />
    </image>
    <image name="c" type="color3">
      <input name="file" type="filename" value="ABSOLUTE" />
    </image>
    <output name="b_out" type="color3" nodename="b" />
    <output name="c_out" type="color3" nodename="c" />
  </nodegraph>
</materialx>
"""


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return run_addon_cli(*args, cwd=cwd)


def _textured(folder: Path) -> Path:
    (folder / "textures").mkdir(parents=True)
    shutil.copy(SAMPLES / "textures" / "checker.png", folder / "textures" / "checker.png")
    doc = folder / "textured.mtlx"
    doc.write_text(TEXTURED.replace("ABSOLUTE", str(folder / "textures" / "checker.png")))
    return doc


def _files(path: Path) -> dict[str, str]:
    """Image name -> the file it names, fileprefix applied and anchored to the written document's folder."""
    bridge()
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.resolve import resolved_filename

    out = {}
    for el in read_file(path).walk():
        if getattr(el, "type", "") == "filename":
            value = resolved_filename(el)
            out[el.parent.name] = str((path.parent / value).resolve())
    return out


def _warnings(stderr: str) -> list[str]:
    """Lines of an export's stderr that are warnings (Blender's own 'Read blend' log line is not one)."""
    return [ln for ln in stderr.splitlines() if ln.strip() and "Read blend" not in ln]


def test_export_elsewhere_rebases_relative_file_names(tmp_path):
    src = tmp_path / "src"
    doc = _textured(src)
    blend = tmp_path / "textured.blend"
    proc = _cli("import", str(doc), "-o", str(blend), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    texture = str((src / "textures" / "checker.png").resolve())

    # Written beside the document: nothing changes, nothing is said.
    beside = src / "again.mtlx"
    proc = _cli("export", str(blend), "-o", str(beside), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "info:" not in proc.stdout and not _warnings(proc.stderr)
    assert beside.read_text() == doc.read_text()

    # Written in another folder: the same files, named from there, and an info line says so.
    out = tmp_path / "elsewhere" / "deeper"
    out.mkdir(parents=True)
    exported = out / "textured.mtlx"
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    info = [ln for ln in proc.stdout.splitlines() if ln.startswith("info:")]
    assert len(info) == 1 and "2 relative file name(s)" in info[0] and str(out) in info[0], proc.stdout
    assert not _warnings(proc.stderr)
    assert _files(exported) == {"a": texture, "b": texture, "c": texture}
    text = exported.read_text()
    assert 'fileprefix="../../src/textures/"' in text  # the prefix moved, the value under it did not
    assert 'value="checker.png"' in text and 'value="../../src/textures/checker.png"' in text
    assert f'value="{src / "textures" / "checker.png"}"' in text  # absolute stays absolute


def test_roundtrip_with_textures_into_another_folder(tmp_path):
    src = tmp_path / "src"
    doc = _textured(src)
    out = tmp_path / "rt"
    proc = _cli("roundtrip", str(doc), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    report = json.loads((out / "report.json").read_text())
    assert report["passed"] and report["structural_diff"] is None
    texture = str((src / "textures" / "checker.png").resolve())
    assert report["images"]["original"] == report["images"]["reimport"] == [texture]
    assert _files(Path(report["export"])) == {"a": texture, "b": texture, "c": texture}


BOTH = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="NG">
    <input name="amount" type="float" value="0.25" />
    <constant name="c1" type="color3">
      <input name="value" type="color3" value="0.2, 0.4, 0.6" />
    </constant>
    <multiply name="m1" type="color3">
      <input name="in1" type="color3" value="0.5, 0.5, 0.5" nodename="c1" />
      <input name="in2" type="float" value="0.7" interfacename="amount" />
    </multiply>
    <output name="out" type="color3" nodename="m1" />
  </nodegraph>
  <standard_surface name="SR" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.8, 0.8" nodegraph="NG" output="out" />
  </standard_surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
</materialx>
"""


def test_export_keeps_value_beside_connection(tmp_path):
    doc = tmp_path / "both.mtlx"
    doc.write_text(BOTH)
    blend = tmp_path / "both.blend"
    proc = _cli("import", str(doc), "-o", str(blend), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    exported = tmp_path / "both.export.mtlx"
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    from mtlx_bridge.mtlx_core.read import read_file

    written = read_file(exported)
    m1 = written.child("NG").child("m1")
    assert m1.input("in1").attrs == {"name": "in1", "type": "color3", "value": "0.5, 0.5, 0.5", "nodename": "c1"}
    assert m1.input("in2").attrs == {"name": "in2", "type": "float", "value": "0.7", "interfacename": "amount"}
    assert written.child("SR").input("base_color").attrs == {
        "name": "base_color", "type": "color3", "value": "0.8, 0.8, 0.8", "nodegraph": "NG", "output": "out"}
    assert exported.read_text() == BOTH


# Top-level graphs that materials or document-level nodes wire into: written once from the scope that uses them
# (once printed "used with different values in two places" warnings, then equalled the original).
_WIRED_GRAPHS = ["stdlib/nodegraphs/cascade_nodegraphs.mtlx", "stdlib/nodegraphs/nodegraph_nodegraph.mtlx"]
_DOCUMENTS = [SAMPLES / p.name for p in sorted(SAMPLES.glob("*.mtlx"))] + [
    CORPUS / "resources" / "Materials" / "TestSuite" / p for p in _WIRED_GRAPHS]


@pytest.mark.parametrize("source", _DOCUMENTS, ids=lambda p: p.name)
def test_export_warns_only_about_losses(tmp_path, source):
    """Nothing is lost exporting these imported documents, so export prints no warning at all."""
    if not source.is_file():
        pytest.skip(f"{source} is not here (corpus not available)")
    sample = source.name
    blend = tmp_path / "s.blend"
    proc = _cli("import", str(source), "-o", str(blend), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    exported = tmp_path / "out" / sample
    exported.parent.mkdir()
    proc = _cli("export", str(blend), "-o", str(exported), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not _warnings(proc.stderr), proc.stderr
    bridge()
    from mtlx_bridge.addon.tools.roundtrip import anchored
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    # The same document, file names anchored to each one's folder (the export's are rebased onto its own).
    original = read_file(source)
    assert first_difference(anchored(original), anchored(read_file(exported, search_paths=[source.parent]))) is None
