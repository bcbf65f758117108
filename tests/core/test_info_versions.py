"""``info`` names the library version used for each category whose version differs from the document's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mtlx_core.library import load_library
from mtlx_core.library_versions import describe, differing_library_versions
from mtlx_core.read import read_file
from tests.conftest import run_mtlx_core_process

pytestmark = pytest.mark.slow  # every test runs the real process

OLD = """<?xml version="1.0"?>
<materialx version="1.38">
  <nodegraph name="G">
    <constant name="c" type="float">
      <input name="value" type="float" value="0.5" />
    </constant>
    <multiply name="m" type="float">
      <input name="in1" type="float" nodename="c" />
      <input name="in2" type="float" value="2" />
    </multiply>
    <output name="o" type="float" nodename="m" />
  </nodegraph>
</materialx>
"""

CUSTOM_LIBRARY = """<?xml version="1.0"?>
<materialx version="1.37">
  <nodedef name="ND_glow_float" node="glow">
    <input name="in" type="float" value="1" />
    <output name="out" type="float" />
  </nodedef>
</materialx>
"""

USES_BOTH = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodedef name="ND_own_float" node="own">
    <output name="out" type="float" />
  </nodedef>
  <nodegraph name="G">
    <glow name="g" type="float" />
    <own name="w" type="float" />
    <add name="a" type="float">
      <input name="in1" type="float" nodename="g" />
      <input name="in2" type="float" nodename="w" />
    </add>
    <output name="o" type="float" nodename="a" />
  </nodegraph>
</materialx>
"""


def test_an_older_document_names_the_standard_library_version(tmp_path):
    doc = tmp_path / "old.mtlx"
    doc.write_text(OLD)
    proc = run_mtlx_core_process("info", doc)
    assert proc.returncode == 0, proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if "library MaterialX" in ln)
    assert "MaterialX 1.39" in line and "of this 1.38 document: constant, multiply" in line
    proc = run_mtlx_core_process("info", "--json", doc)
    uses = json.loads(proc.stdout)["library_versions"]
    assert [u["category"] for u in uses] == ["constant", "multiply"]
    assert all(u["version"] == "1.39" and Path(u["file"]).name == "stdlib_defs.mtlx" for u in uses)


def test_a_current_document_lists_nothing(tmp_path):
    doc = tmp_path / "new.mtlx"
    doc.write_text(OLD.replace('version="1.38"', 'version="1.39"'))
    proc = run_mtlx_core_process("info", "--json", doc)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["library_versions"] == []
    assert "library MaterialX" not in run_mtlx_core_process("info", doc).stdout


def test_a_search_path_library_of_another_version_is_named_with_its_release(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "glow_defs.mtlx").write_text(CUSTOM_LIBRARY)
    (lib / "VERSION").write_text("1.37.4\n")
    doc = tmp_path / "doc.mtlx"
    doc.write_text(USES_BOTH)
    proc = run_mtlx_core_process("info", doc, "--search-path", lib)
    assert proc.returncode == 0, proc.stderr
    lines = [ln.strip() for ln in proc.stdout.splitlines() if "library MaterialX" in ln]
    # add comes from the 1.39 standard library (same version: not listed); own is the document's own nodedef.
    assert lines == [f"library MaterialX 1.37 (1.37.4) at {lib} defines 1 category of this 1.39 document: glow"]

    uses = differing_library_versions(read_file(doc), load_library([lib]))
    assert [(u.category, u.version, u.release, Path(u.file).name) for u in uses] == [
        ("glow", "1.37", "1.37.4", "glow_defs.mtlx")]
    # Compared with another version (the import report passes the version the file was read as).
    categories = {u.category for u in differing_library_versions(read_file(doc), load_library([lib]), "1.38")}
    assert categories == {"glow", "add"}
    assert describe([], "1.39") == []
