"""Validation of constructs real documents have: it warns where MaterialX's validate finds a problem, and each
message names the real cause (tests/data/real)."""

from __future__ import annotations

import shutil

import pytest

from mtlx_core.errors import Severity
from mtlx_core.read import read_file, read_string
from mtlx_core.upgrade import upgrade_document
from mtlx_core.validate import validate_document
from mtlx_core.validate_types import companion_definitions, rough_match
from tests.conftest import DATA

ERROR, WARNING, INFO = Severity.ERROR, Severity.WARNING, Severity.INFO
REAL = DATA / "real"


def issues_of(name: str, library, **options):
    return validate_document(read_file(REAL / name), library, **options)


def summary(issues) -> list[tuple[str, Severity, int | None, str | None]]:
    return [(i.code, i.severity, i.line, i.name_path) for i in issues]


# -- what MaterialX's validate finds ----------------------------------------------------------------------------
def test_input_with_a_value_and_a_connection_and_one_that_binds_nothing(library):
    issues = issues_of("bindings.mtlx", library)
    assert summary(issues) == [("too-many-bindings", WARNING, 8, "G/both/in1"),
                               ("unbound-input", WARNING, 13, "G/empty/in2")]
    assert "nodename='half' is used, value ignored" in issues[0].message
    assert "nodedef default applies" in issues[1].message


def test_two_connections_on_one_input_name_the_one_used(library):
    text = """<materialx version="1.39"><nodegraph name="G">
  <constant name="a" type="float" /><constant name="b" type="float" />
  <nodegraph name="C"><output name="o" type="float" value="1" /></nodegraph>
  <add name="n" type="float"><input name="in1" type="float" nodename="a" nodegraph="C" output="o" /></add>
  <output name="out" type="float" nodename="n" /></nodegraph></materialx>"""
    issues = [i for i in validate_document(read_string(text), library) if i.code == "too-many-bindings"]
    assert len(issues) == 1
    assert "nodegraph='C' is used, nodename ignored" in issues[0].message  # the Resolver's precedence


def test_output_beside_nodename_is_one_binding(library):
    text = """<materialx version="1.39"><nodegraph name="G">
  <separate3 name="s" type="multioutput"><input name="in" type="color3" value="1, 2, 3" /></separate3>
  <add name="n" type="float"><input name="in1" type="float" nodename="s" output="outr" />
    <input name="in2" type="float" value="1" /></add>
  <output name="out" type="float" nodename="n" /></nodegraph></materialx>"""
    assert validate_document(read_string(text), library) == []


def test_input_a_139_nodedef_does_not_declare(library):
    issues = issues_of("normalmap_space.mtlx", library)
    assert summary(issues) == [("undeclared-input", WARNING, 7, "G/nm/space")]
    assert "'space'" in issues[0].message and "ND_normalmap_float" in issues[0].message
    assert "ignored" in issues[0].message


def test_rough_match_takes_only_a_few_undeclared_inputs(library):
    doc = read_file(REAL / "normalmap_space.mtlx")
    node = doc.descendant("G/nm")
    nodedef, undeclared = rough_match(library, node)
    assert nodedef.name == "ND_normalmap_float" and [i.name for i in undeclared] == ["space"]
    # atan2 with the 1.37 inputs: nothing it says is declared, so it matches nothing (no-nodedef, a placeholder).
    old = read_string('<materialx version="1.39"><atan2 name="a" type="float"><input name="in1" type="float" '
                      'value="1" /><input name="in2" type="float" value="1" /></atan2></materialx>')
    assert rough_match(library, old.child("a")) is None
    assert [i.code for i in validate_document(old, library)] == ["no-nodedef"]
    # A declared input of another type rules a nodedef out.
    typed = read_string('<materialx version="1.39"><normalmap name="n" type="vector3"><input name="scale" '
                        'type="color3" value="1, 1, 1" /></normalmap></materialx>')
    assert rough_match(library, typed.child("n")) is None


def test_document_nodedef_that_shadows_a_different_library_one(library):
    issues = issues_of("shadowed_nodedef.mtlx", library)
    # ND_multiply_float differs from the library's (in2 defaults to 3); ND_add_float is an identical copy.
    assert summary(issues) == [("shadowed-nodedef", WARNING, 3, "ND_multiply_float")]
    assert "stdlib_defs.mtlx" in issues[0].message and "replaces the library's" in issues[0].message


def test_no_shadowing_without_a_library(library):
    assert [i.code for i in issues_of("shadowed_nodedef.mtlx", None)] == []


# -- messages that say the real cause ---------------------------------------------------------------------------
def test_nodedef_in_a_companion_file_is_named_with_the_remedy(library):
    issues = issues_of("companion/uses_companion.mtlx", library)
    assert summary(issues) == [("dangling-nodedef", ERROR, 4, "G/tint")]
    message = issues[0].message
    assert "'companion_defs.mtlx'" in message and "--search-path" in message
    assert "version" not in message


def test_companion_folder_on_the_search_path_resolves_it():
    from mtlx_core.library import load_library

    with_companion = load_library([REAL / "companion" / "companion_defs.mtlx"])
    assert issues_of("companion/uses_companion.mtlx", with_companion) == []


def test_legacy_document_names_its_companion_too(library, tmp_path):
    folder = tmp_path / "old"
    folder.mkdir()
    shutil.copy(REAL / "companion" / "companion_defs.mtlx", folder / "studio_defs.mtlx")
    text = (REAL / "companion" / "uses_companion.mtlx").read_text().replace('version="1.39"', 'version="1.38"')
    (folder / "uses.mtlx").write_text(text)
    issues = validate_document(read_file(folder / "uses.mtlx"), library)
    assert summary(issues) == [("dangling-nodedef", WARNING, 4, "G/tint")]
    assert "'studio_defs.mtlx'" in issues[0].message and "version" not in issues[0].message


def test_missing_nodedef_with_no_companion_does_not_invent_one(library, tmp_path):
    path = tmp_path / "alone.mtlx"
    path.write_text('<materialx version="1.39"><add name="a" type="float" nodedef="ND_nowhere" /></materialx>')
    issues = validate_document(read_file(path), library)
    assert [i.code for i in issues] == ["dangling-nodedef"]
    assert "'ND_nowhere' not found in the document, its includes or the loaded libraries" in issues[0].message
    assert "--search-path" in issues[0].message


def test_companion_search_skips_what_the_document_loads():
    doc = read_file(REAL / "companion" / "uses_companion.mtlx")
    assert companion_definitions(doc)["ND_studio_tint_color3"] == "companion_defs.mtlx"
    defs = read_file(REAL / "companion" / "companion_defs.mtlx")
    assert "ND_studio_tint_color3" not in companion_definitions(defs)  # its own definitions are loaded


def test_interfacename_on_a_top_level_graph_input_says_there_is_no_parent(library):
    issues = issues_of("top_level_interfacename.mtlx", library)
    assert [(i.code, i.line) for i in issues if i.severity is ERROR] == [("dangling-interfacename", 4)]
    message = next(i for i in issues if i.severity is ERROR).message
    assert "top-level nodegraph 'G'" in message and "no parent graph" in message
    assert "outside a nodegraph" not in message


def test_interfacename_on_a_document_level_node(library):
    text = '<materialx version="1.39"><add name="a" type="float"><input name="in1" type="float" ' \
           'interfacename="x" /></add></materialx>'
    issues = validate_document(read_string(text), library)
    assert [i.code for i in issues] == ["dangling-interfacename"]
    assert "document-level node 'a'" in issues[0].message and '<input name="x">' in issues[0].message


# -- recovery ---------------------------------------------------------------------------------------------------
def test_bad_value_is_an_error_by_default_and_a_warning_in_recovery(library):
    strict = issues_of("bad_value.mtlx", library)
    assert summary(strict) == [("bad-value", ERROR, 6, "G/m/in2")]
    recovered = issues_of("bad_value.mtlx", library, strict=False)
    assert summary(recovered) == [("bad-value", WARNING, 6, "G/m/in2")]
    assert "keeps its default" in recovered[0].message


def test_upgraded_document_is_judged_by_the_version_it_was_read_as(library, tmp_path):
    path = tmp_path / "old.mtlx"
    path.write_text('<materialx version="1.38"><add name="a" type="float" nodedef="ND_gone" /></materialx>')
    doc = read_file(path)
    upgrade_document(doc, library)
    assert doc.version == "1.39"
    assert [i.severity for i in validate_document(doc, library)] == [ERROR]
    assert [i.severity for i in validate_document(doc, library, read_version="1.38")] == [WARNING]


def test_upgraded_legacy_document_validates_clean(library):
    doc = read_file(REAL / "legacy_138.mtlx")
    changes = upgrade_document(doc, library)
    assert changes and all(i.severity is INFO for i in changes)
    assert validate_document(doc, library, read_version="1.38") == []


# -- MaterialX agrees ------------------------------------------------------------------------------------------
@pytest.mark.oracle
@pytest.mark.parametrize(("name", "codes", "mx_messages"), [
    ("bindings.mtlx", ["too-many-bindings", "unbound-input"],
     ["Node input has too many bindings", "Node input binds no value or connection"]),
    ("normalmap_space.mtlx", ["undeclared-input"], ["Node interface error: Input 'space' doesn't match"]),
    ("top_level_interfacename.mtlx", ["dangling-interfacename"], ["Interface name not found"]),
])
def test_pymaterialx_finds_the_same_problems(name, codes, mx_messages, library):
    mx = pytest.importorskip("MaterialX")
    stdlib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), stdlib)
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(REAL / name))
    doc.setDataLibrary(stdlib)
    valid, message = doc.validate()
    assert not valid and all(m in message for m in mx_messages), message
    assert [i.code for i in issues_of(name, library) if i.severity is not INFO] == codes
