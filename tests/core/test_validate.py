"""validate_document: one invalid document per check, the corpus and samples clean, depth, cycles and the CLI."""

from __future__ import annotations

import functools
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtlx_core.errors import Issue, Severity
from mtlx_core.model import Include, make_element
from mtlx_core.read import read_file, read_string
from mtlx_core.validate import validate_document
from mtlx_core.validate_types import (
    compatible_types,
    invalid_value,
    is_legacy_version,
    strongly_connected,
)
from tests.conftest import CORPUS, DATA, SAMPLES, corpus_files, materialx_library_files, require_corpus

ERROR, WARNING, INFO = Severity.ERROR, Severity.WARNING, Severity.INFO
INVALID = DATA / "invalid"


def summary(issues: list[Issue]) -> list[tuple[str, Severity, int | None, str | None]]:
    return [(i.code, i.severity, i.line, i.name_path) for i in issues]


def errors(issues: list[Issue]) -> list[Issue]:
    return [i for i in issues if i.severity is ERROR]


# -- one invalid document per check: exact code, severity, line and name path ----------------------------------
EXPECTED = {
    "dangling_references.mtlx": [
        ("dangling-nodename", ERROR, 17, "topNG/childNG/sum/in1"),
        ("dangling-interfacename", ERROR, 18, "topNG/childNG/sum/in2"),
        ("dangling-output", ERROR, 28, "topNG/useChild/in1"),
        ("dangling-nodegraph", ERROR, 29, "topNG/useChild/in2"),
    ],
    "type_mismatch.mtlx": [
        ("type-mismatch", ERROR, 23, "topNG/childNG/tint/in1"),
        ("type-mismatch", ERROR, 24, "topNG/childNG/tint/in2"),
        ("type-mismatch", ERROR, 29, "topNG/split/in"),
        ("type-mismatch", ERROR, 36, "topNG/tintY/in1"),
        ("type-mismatch", ERROR, 41, "topNG/out"),
    ],
    "cycle_nested.mtlx": [
        ("cycle", ERROR, 10, "topNG/feed"),
        ("cycle", ERROR, 28, "selfA"),
    ],
    "no_nodedef.mtlx": [
        ("no-nodedef", WARNING, 14, "topNG/innerNG/mystery"),
        ("no-nodedef", WARNING, 17, "topNG/innerNG/odd"),
    ],
    "dangling_nodedef.mtlx": [
        ("dangling-interfacename", ERROR, 17, "NG_blend/scaled/in2"),
        ("dangling-nodedef", ERROR, 21, "NG_ghost"),
        ("dangling-nodedef", ERROR, 27, "pinned"),
    ],
    "duplicate_names.mtlx": [
        ("unknown-element", WARNING, 11, "ND_gadget_float/knob"),
        ("duplicate-name", ERROR, 18, "topNG/innerNG/twin/in1"),
        ("duplicate-name", ERROR, 20, "topNG/innerNG/twin"),
        ("unknown-element", WARNING, 23, "topNG/innerNG/looky"),
    ],
    "missing_attributes.mtlx": [
        ("missing-attribute", ERROR, 11, "ND_nodeless"),
        ("missing-attribute", ERROR, 14, "IM_orphan"),
        ("missing-attribute", ERROR, 16, "topNG/gain"),
        ("missing-attribute", ERROR, 19, "topNG/innerNG/constant"),
        ("missing-attribute", ERROR, 22, "topNG/innerNG/untyped"),
        ("missing-attribute", ERROR, 24, "topNG/innerNG/untyped/in9"),
    ],
    "bad_value.mtlx": [
        ("bad-value", ERROR, 12, "topNG/innerNG/m/in1"),
        ("bad-value", ERROR, 13, "topNG/innerNG/m/in2"),
        ("bad-value", ERROR, 16, "topNG/innerNG/s/in"),
        ("bad-value", ERROR, 23, "topNG/innerNG/flag/value"),
    ],
    "unused_input.mtlx": [
        ("unused-input", INFO, 10, "topNG/spare"),
        ("unused-input", INFO, 13, "topNG/innerNG/idle"),
    ],
    # The included file's own dangling nodename is not reported; only the include-level clashes are.
    "include_duplicate.mtlx": [
        ("duplicate-name", ERROR, 11, "xi:include"),
        ("duplicate-name", ERROR, 12, "shared"),
    ],
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_invalid_document_gives_exactly_the_expected_issues(name, library):
    path = INVALID / name
    issues = validate_document(read_file(path), library)
    assert summary(issues) == EXPECTED[name]
    assert all(i.file == str(path) for i in issues)
    lines = [i.line for i in issues]
    assert lines == sorted(lines), "issues come in document order"


def test_every_invalid_document_is_covered():
    on_disk = {p.name for p in INVALID.glob("*.mtlx") if not p.stem.endswith(("_lib", "_lib2"))}
    assert on_disk == set(EXPECTED)


def test_messages_name_what_is_wrong(library):
    def messages(name: str) -> list[str]:
        return [i.message for i in validate_document(read_file(INVALID / name), library)]

    assert messages("cycle_nested.mtlx") == [
        "cycle: topNG/feed -> topNG/childNG/out -> topNG/childNG/scale -> topNG/childNG/loopIn -> topNG/feed",
        "cycle: selfA -> selfB -> selfA",
    ]
    mismatch = messages("type_mismatch.mtlx")
    assert mismatch[0] == "type mismatch: input 'in1' is color3 but reads float from node 'gray'"
    assert "output 'outy' of node 'split'" in mismatch[3]
    nodedef = messages("no_nodedef.mtlx")
    assert "'frobnicate'" in nodedef[0] and "'color3'" in nodedef[0]
    assert "ND_blend_float" in messages("dangling_nodedef.mtlx")[0]


def test_included_file_problems_stay_in_the_included_file(library):
    lib_file = INVALID / "include_duplicate_lib.mtlx"
    # On its own the included file does have the problem...
    assert summary(validate_document(read_file(lib_file), library)) == [
        ("dangling-nodename", ERROR, 9, "libOnly/in1")]
    # ...which the including document neither repeats nor suffers from (useLib reads libOnly across the include).
    issues = validate_document(read_file(INVALID / "include_duplicate.mtlx"), library)
    assert all(i.file == str(INVALID / "include_duplicate.mtlx") for i in issues)
    assert "'include_duplicate_lib2.mtlx'" in issues[0].message and "'libOnly'" in issues[0].message
    assert "keeps the included element" in issues[1].message


@pytest.mark.oracle
def test_materialx_keeps_the_included_element():
    mx = pytest.importorskip("MaterialX")
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(INVALID / "include_duplicate.mtlx"))
    assert doc.getNode("shared").getInput("value").getValueString() == "2"  # the included file's value
    assert doc.getNode("libOnly").getCategory() == "add"  # the first include's element


def test_without_a_library_definition_checks_are_skipped():
    assert validate_document(read_file(INVALID / "no_nodedef.mtlx")) == []
    # Only the document's own nodedef can be checked: NG_blend's interface name still dangles.
    assert summary(validate_document(read_file(INVALID / "dangling_nodedef.mtlx"))) == [
        ("dangling-interfacename", ERROR, 17, "NG_blend/scaled/in2")]


# -- the corpus and the samples ---------------------------------------------------------------------------------
# definition_reduced_interface.mtlx really is wrong: its nodedef says nodename="pattern_shader" where the spec
# requires node="pattern_shader" (so SHD_pattern_shader matches no nodedef either; that is only a warning).
CORPUS_ERRORS = {
    "resources/Materials/TestSuite/stdlib/definition/definition_reduced_interface.mtlx": [
        ("missing-attribute", ERROR, 11, "ND_pattern_shader"),
    ],
}
CORPUS_CASES = [pytest.param(p, id=str(p.relative_to(CORPUS))) for p in corpus_files()] or [
    pytest.param(None, marks=pytest.mark.skip(reason="../shared/corpus/materialx is not present"))]
# A corpus file read once for the checks below and the PyMaterialX comparison (validation never edits a model).
read_corpus_file = functools.cache(read_file)


@pytest.fixture(scope="module", autouse=True)
def _forget_the_corpus():
    yield
    read_corpus_file.cache_clear()


@pytest.mark.parametrize("path", CORPUS_CASES)
def test_corpus_file_has_no_errors(path, library):
    require_corpus()
    expected = CORPUS_ERRORS.get(path.relative_to(CORPUS).as_posix(), [])
    assert summary(errors(validate_document(read_corpus_file(path), library))) == expected
    assert summary(errors(validate_document(read_corpus_file(path)))) == expected


def test_corpus_expectations_name_real_files():
    require_corpus()
    assert all((CORPUS / rel).is_file() for rel in CORPUS_ERRORS)


def test_legacy_document_gets_warnings_for_renamed_nodedefs(library):
    require_corpus()
    path = CORPUS / "resources/Materials/TestSuite/stdlib/upgrade/syntax_1_38.mtlx"
    dangling = [i for i in validate_document(read_file(path), library) if i.code == "dangling-nodedef"]
    assert dangling and all(i.severity is WARNING for i in dangling)
    assert ("dangling-nodedef", WARNING, 9, "N_normalmap_1") in summary(dangling)


def test_document_level_interface_input_and_its_dangling_twin(library):
    text = """<materialx version="1.39">
  <input name="tint" type="color3" value="0, 0, 1" />
  <surface_unlit name="ok" type="surfaceshader">
    <input name="emission_color" type="color3" interfacename="tint" />
  </surface_unlit>
  <surface_unlit name="bad" type="surfaceshader">
    <input name="emission_color" type="color3" interfacename="nothing" />
  </surface_unlit>
</materialx>"""
    assert summary(validate_document(read_string(text), library)) == [
        ("dangling-interfacename", ERROR, 7, "bad/emission_color")]


def test_graph_made_functional_by_an_implementation(library):
    # No nodedef= on the graph: the <implementation> names both, and interface names then mean nodedef inputs.
    text = """<materialx version="1.39">
  <nodedef name="ND_half_float" node="half">
    <input name="in" type="float" value="1" />
    <output name="out" type="float" />
  </nodedef>
  <nodegraph name="NG_half">
    <multiply name="m" type="float">
      <input name="in1" type="float" interfacename="in" />
      <input name="in2" type="float" interfacename="nope" />
    </multiply>
    <output name="out" type="float" nodename="m" />
  </nodegraph>
  <implementation name="IM_half" nodedef="ND_half_float" nodegraph="NG_half" />
  <half name="h" type="float" />
</materialx>"""
    issues = validate_document(read_string(text), library)
    assert summary(issues) == [("dangling-interfacename", ERROR, 9, "NG_half/m/in2")]
    assert "nodedef 'ND_half_float'" in issues[0].message


def test_interface_names_follow_nodedef_inheritance(library):
    text = """<materialx version="1.39">
  <nodedef name="ND_thing_1" node="thing" version="1"><input name="a" type="float" value="0" />
    <output name="out" type="float" /></nodedef>
  <nodedef name="ND_thing_2" node="thing" version="2" inherit="ND_thing_1"><input name="b" type="float" value="0" />
    <output name="out" type="float" /></nodedef>
  <nodegraph name="NG_thing_2" nodedef="ND_thing_2">
    <add name="s" type="float">
      <input name="in1" type="float" interfacename="a" />
      <input name="in2" type="float" interfacename="b" />
    </add>
    <constant name="t" type="color3"><input name="value" type="color3" interfacename="a" /></constant>
    <output name="out" type="float" nodename="s" />
  </nodegraph>
</materialx>"""
    assert summary(validate_document(read_string(text), library)) == [
        ("type-mismatch", ERROR, 11, "NG_thing_2/t/value")]  # 'a' is inherited from ND_thing_1, and is a float


def test_library_files_using_inheritance_validate_clean(library):
    files = [p for p in materialx_library_files() if p.name in ("standard_surface.mtlx", "usd_preview_surface.mtlx")]
    if not files:
        pytest.skip("the MaterialX package's libraries are not installed")
    for path in files:
        assert [i for i in validate_document(read_file(path), library) if i.code == "dangling-interfacename"] == []


@pytest.mark.parametrize("path", sorted(SAMPLES.glob("*.mtlx")), ids=lambda p: p.name)
def test_sample_is_clean(path, library):
    assert validate_document(read_file(path), library) == []


# -- nested depth, cycles, size ---------------------------------------------------------------------------------
def deep_document(depth: int, cycle: bool = False) -> str:
    """Graphs nested ``depth`` levels, each passing its interface input down and its child's output up.

    With ``cycle``, the outermost graph's input reads a top-level node that reads the outermost output, and only
    the innermost node reads its interface: the one cycle runs through every level, down and back up. Built with
    loops: the generator must not need recursion either.
    """
    heads, tails = [], []
    for i in range(depth):
        if i == 0:
            source = 'nodename="top"' if cycle else 'value="1"'
        else:
            source = 'interfacename="in"'
        reads = 'value="2"' if cycle and i < depth - 1 else 'interfacename="in"'
        heads.append(f'<nodegraph name="g{i}"><input name="in" type="float" {source} />'
                     f'<multiply name="m" type="float"><input name="in1" type="float" {reads} />'
                     '<input name="in2" type="float" value="0.5" /></multiply>')
        if i == depth - 1:
            tail = '<output name="out" type="float" nodename="m" />'
        else:
            tail = (f'<add name="join" type="float"><input name="in1" type="float" nodename="m" />'
                    f'<input name="in2" type="float" nodegraph="g{i + 1}" output="out" /></add>'
                    '<output name="out" type="float" nodename="join" />')
        tails.append(tail + "</nodegraph>")
    top = ('<add name="top" type="float"><input name="in1" type="float" nodegraph="g0" output="out" /></add>'
           if cycle else "")
    return ('<?xml version="1.0"?>\n<materialx version="1.39">\n' + "\n".join(heads) + "\n"
            + "\n".join(reversed(tails)) + top + "\n</materialx>\n")


@pytest.mark.slow
def test_5000_levels_validate_without_recursion(library):
    doc = read_string(deep_document(5000))
    assert validate_document(doc, library) == []


@pytest.mark.slow
def test_cycle_through_5000_levels_is_found_and_named(library):
    issues = validate_document(read_string(deep_document(5000, cycle=True)), library)
    assert summary(issues) == [("cycle", ERROR, 3, "g0/in")]
    message = issues[0].message
    assert message.startswith("cycle: g0/in -> top -> g0/out -> g0/join -> g0/g1/out -> g0/g1/join")
    # Down through 4,999 graph outputs and joins, the innermost node, back up 5,000 interface inputs.
    assert message.endswith(" -> ... 14991 more ... -> g0/in")


def test_cycle_through_a_child_graph_is_found(library):
    # The child's output feeds a parent node that feeds the child's input.
    text = """<materialx version="1.39">
  <nodegraph name="parentNG">
    <nodegraph name="childNG">
      <input name="x" type="color3" nodename="n" />
      <output name="o" type="color3" interfacename="x" />
    </nodegraph>
    <multiply name="n" type="color3">
      <input name="in1" type="color3" nodegraph="childNG" output="o" />
    </multiply>
    <output name="out" type="color3" nodename="n" />
  </nodegraph>
</materialx>"""
    issues = validate_document(read_string(text), library)
    assert summary(issues) == [("cycle", ERROR, 4, "parentNG/childNG/x")]
    assert issues[0].message == "cycle: parentNG/childNG/x -> parentNG/n -> parentNG/childNG/o -> parentNG/childNG/x"


def test_a_node_reading_itself_is_a_cycle(library):
    text = """<materialx version="1.39">
  <add name="loop" type="float"><input name="in1" type="float" nodename="loop" /></add>
</materialx>"""
    issues = validate_document(read_string(text), library)
    assert summary(issues) == [("cycle", ERROR, 2, "loop")]
    assert issues[0].message == "cycle: loop -> loop"


def wide_document(graphs: int, nodes_per_graph: int) -> str:
    """Top-level graphs, each holding a child graph holding a grandchild, with chains of nodes in every graph."""
    parts = ['<materialx version="1.39">']
    for g in range(graphs):
        parts.append(f'<nodegraph name="top{g}"><input name="in" type="color3" value="1, 1, 1" />')
        levels = ("a", "b")
        for level in levels:
            parts.append(f'<nodegraph name="{level}"><input name="in" type="color3" interfacename="in" />')
        for depth in range(len(levels) + 1):
            parts.append("".join(
                f'<multiply name="n{i}" type="color3"><input name="in1" type="color3" '
                + ('interfacename="in"' if i == 0 else f'nodename="n{i - 1}"')
                + ' /><input name="in2" type="float" value="0.9" /></multiply>' for i in range(nodes_per_graph)))
            inner = len(levels) - depth
            if depth:
                parts.append(f'<add name="join" type="color3"><input name="in1" type="color3" '
                             f'nodename="n{nodes_per_graph - 1}" /><input name="in2" type="color3" '
                             f'nodegraph="{levels[inner]}" output="out" /></add>'
                             '<output name="out" type="color3" nodename="join" />')
            else:
                parts.append(f'<output name="out" type="color3" nodename="n{nodes_per_graph - 1}" />')
            parts.append("</nodegraph>")
    parts.append("</materialx>")
    return "\n".join(parts)


@pytest.mark.slow
def test_twenty_thousand_nodes_validate_clean(library):
    doc = read_string(wide_document(graphs=67, nodes_per_graph=100))
    assert sum(1 for el in doc.walk() if el.tag in ("multiply", "add")) > 20_000
    assert validate_document(doc, library) == []


# -- never raises -----------------------------------------------------------------------------------------------
def test_include_level_errors_on_documents_built_in_code(library):
    doc = read_string('<materialx version="1.39"><constant name="c" type="float" /></materialx>')
    make_element("xi:include", {}, doc)
    make_element("xi:include", {"href": "elsewhere.mtlx"}, doc)
    issues = validate_document(doc, library)
    assert [(i.code, i.severity) for i in issues] == [("missing-attribute", ERROR), ("include-not-loaded", ERROR)]
    assert all(isinstance(el, Include) for el in doc.children[1:])


def test_names_and_self_reading_graphs(library):
    text = """<materialx version="1.39">
  <nodegraph name="G">
    <input name="loop" type="float" nodegraph="G" output="out" />
    <constant name="bad name" type="float" />
    <output name="out" type="float" nodename="bad name" />
  </nodegraph>
</materialx>"""
    # Issues of one element keep the order they were found in: the walk's before the after-walk checks.
    assert summary(validate_document(read_string(text), library)) == [
        ("cycle", ERROR, 3, "G/loop"),
        ("unused-input", INFO, 3, "G/loop"),
        ("invalid-name", WARNING, 4, "G/bad name"),
    ]


_NAMES = st.sampled_from(["a", "b", "g", "out", "in", "x:y"])
_TYPES = st.sampled_from([None, "float", "color3", "string", "filename", "multioutput", "vector2array"])
_VALUES = st.sampled_from([None, "1", "x", "1, 2, 3", "", "1 2"])


@st.composite
def _port(draw):
    attrs = {"name": draw(_NAMES)}
    for key, values in (("type", _TYPES), ("value", _VALUES), ("nodename", st.none() | _NAMES),
                        ("nodegraph", st.none() | _NAMES), ("output", st.none() | _NAMES),
                        ("interfacename", st.none() | _NAMES), ("channels", st.sampled_from([None, "rrr"]))):
        value = draw(values)
        if value is not None:
            attrs[key] = value
    tag = draw(st.sampled_from(["input", "output"]))
    return f"<{tag} " + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + " />"


def _element(children):
    tag = st.sampled_from(["nodegraph", "add", "multiply", "separate3", "frob", "nodedef", "widget"])
    attrs = st.fixed_dictionaries({"name": _NAMES, "type": _TYPES},
                                  optional={"nodedef": st.sampled_from(["ND_add_float", "ND_x", "ND_local"]),
                                            "node": st.sampled_from(["add", "local"])})
    return st.tuples(tag, attrs, st.lists(children, max_size=4)).map(
        lambda t: f"<{t[0]} " + " ".join(f'{k}="{v}"' for k, v in t[1].items() if v is not None) + ">"
        + "".join(t[2]) + f"</{t[0]}>")


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.recursive(_port(), _element, max_leaves=25), max_size=6),
       st.sampled_from(["1.39", "1.38", "", "junk"]))
def test_random_documents_never_raise(library, body, version):
    text = f'<materialx version="{version}">' + "".join(body) + "</materialx>"
    doc = read_string(text, filename="fuzz.mtlx")
    for lib in (library, None):
        issues = validate_document(doc, lib)
        assert all(isinstance(i, Issue) and i.code and i.file == "fuzz.mtlx" for i in issues)


# -- helpers ----------------------------------------------------------------------------------------------------
def test_type_compatibility_follows_the_spec():
    assert compatible_types("color3", "color3")
    assert compatible_types("filename", "string")
    assert not compatible_types("string", "filename")
    assert not compatible_types("color3", "float")


@pytest.mark.parametrize(("type_name", "text", "ok"), [
    ("color3", "1 1,1", True), ("color3", "0.1, 0.2, 0.3", True), ("color3", "1, 2", False),
    ("float", "abc", False), ("float", "", False), ("integer", "1.5", False), ("floatarray", "1 2, 3", True),
    ("integerarray", "1, x", False), ("string", "anything", True), ("surfaceshader", "", True),
])
def test_invalid_value(type_name, text, ok):
    assert (invalid_value(type_name, text) is None) is ok


def test_legacy_versions():
    assert is_legacy_version("1.38") and is_legacy_version("1.22")
    assert not is_legacy_version("1.39") and not is_legacy_version("") and not is_legacy_version("junk")


def test_strongly_connected_finds_only_cycles():
    assert strongly_connected([[1], [2], []]) == []
    assert sorted(map(sorted, strongly_connected([[1], [0], [2], [0]]))) == [[0, 1], [2]]
    # A chain long enough to break any recursive implementation.
    n = 50_000
    chain = [[i + 1] for i in range(n - 1)] + [[0]]
    assert [len(c) for c in strongly_connected(chain)] == [n]


def test_cached_matching_agrees_with_uncached_matching(library):
    """Library.match memoises by node signature; the memo must never change an answer."""
    paths = corpus_files()[:40] + sorted(SAMPLES.glob("*.mtlx")) + sorted(INVALID.glob("*.mtlx"))
    for path in paths:
        doc = read_file(path)
        view = library.with_document(doc)
        for el in doc.walk():
            if el.__class__.__name__ == "Node":
                assert view.match(el) is view._match_uncached(el), el.name_path


# -- the command line -------------------------------------------------------------------------------------------
@pytest.fixture
def run_cli(mtlx_core_cli):
    """``python -m mtlx_core validate ARGS``, in this process and (slow) in a real one."""
    return lambda *args: mtlx_core_cli("validate", *args)


def test_cli_clean_file_exits_0(run_cli):
    proc = run_cli("samples/nested_three_level.mtlx")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout == ""


def test_cli_errors_exit_1_with_one_line_each(run_cli):
    rel = "tests/data/invalid/dangling_references.mtlx"
    proc = run_cli(rel)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f"{rel}:17: error: node 'nothere' not found in nodegraph 'topNG/childNG' (topNG/childNG/sum/in1)"
    assert len(lines) == 4
    assert all(re.fullmatch(rf"{re.escape(rel)}:\d+: error: .+ \([\w/]+\)", line) for line in lines)


def test_cli_warnings_and_infos_alone_exit_0(run_cli):
    proc = run_cli("tests/data/invalid/no_nodedef.mtlx", "tests/data/invalid/unused_input.mtlx")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert ": warning: " in proc.stdout and ": info: " in proc.stdout
    quiet = run_cli("--no-info", "tests/data/invalid/unused_input.mtlx")
    assert quiet.returncode == 0 and quiet.stdout == ""


# -- PyMaterialX as an oracle on flat documents (it misjudges nested ones) --------------------------------------
@pytest.fixture(scope="module")
def mx_stdlib():
    mx = pytest.importorskip("MaterialX")
    stdlib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), stdlib)
    return mx, stdlib


def mx_validate(mx_stdlib, text: str) -> tuple[bool, str]:
    mx, stdlib = mx_stdlib
    doc = mx.createDocument()
    mx.readFromXmlString(doc, text)
    doc.setDataLibrary(stdlib)
    return doc.validate()


FLAT_CASES = {
    "dangling output": (
        '<nodegraph name="g"><add name="a" type="float" /><output name="o" type="float" nodename="a" /></nodegraph>'
        '<add name="b" type="float"><input name="in1" type="float" nodegraph="g" output="zz" /></add>',
        ["dangling-output"], "Invalid port connection"),
    "type mismatch": (
        '<constant name="c" type="float" /><multiply name="m" type="color3">'
        '<input name="in1" type="color3" nodename="c" /></multiply>',
        ["type-mismatch"], "Mismatched types in port connection"),
    "interface type": (
        '<nodegraph name="g"><input name="i" type="color3" value="1, 1, 1" /><add name="a" type="float">'
        '<input name="in1" type="float" interfacename="i" /></add><output name="o" type="float" nodename="a" />'
        "</nodegraph>",
        ["type-mismatch"], "Interface name refers to value element of a different type"),
    "bad value": ('<add name="a" type="float"><input name="in1" type="float" value="abc" /></add>',
                  ["bad-value"], "Invalid value"),
    "no type": ('<add name="a" />', ["missing-attribute"], "Node element is missing a type"),
    "node nodedef": ('<add name="a" type="float" nodedef="ND_nope" />', ["dangling-nodedef"],
                     "Node interface doesn't support this output type"),
    "graph nodedef": (
        '<nodegraph name="g" nodedef="ND_nope"><add name="a" type="float" />'
        '<output name="o" type="float" nodename="a" /></nodegraph>',
        ["dangling-nodedef"], "NodeGraph implementation refers to non-existent NodeDef"),
}


@pytest.mark.oracle
@pytest.mark.parametrize("case", sorted(FLAT_CASES))
def test_pymaterialx_agrees_on_flat_invalid_documents(case, mx_stdlib, library):
    body, codes, mx_message = FLAT_CASES[case]
    text = f'<?xml version="1.0"?>\n<materialx version="1.39">{body}</materialx>\n'
    assert [i.code for i in errors(validate_document(read_string(text), library))] == codes
    valid, message = mx_validate(mx_stdlib, text)
    assert not valid and mx_message in message


@pytest.mark.oracle
@pytest.mark.parametrize("path", CORPUS_CASES)
def test_pymaterialx_agrees_on_the_corpus(path, mx_stdlib, library):
    require_corpus()
    mx, stdlib = mx_stdlib
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(path))
    doc.setDataLibrary(stdlib)
    valid, message = doc.validate()
    ours = errors(validate_document(read_corpus_file(path), library))
    # The one corpus error (nodedef without node=) is a rule MaterialX's validate() does not check.
    assert valid, message
    assert summary(ours) == CORPUS_ERRORS.get(path.relative_to(CORPUS).as_posix(), [])


# -- the one-pass checks (validate_fast.py) ---------------------------------------------------------------------
ONE_PASS_BASE = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="top">
    <input name="tint" type="color3" value="0.9, 0.8, 0.7" />
    <input name="scale" type="float" value="0.75" />
    <input name="path" type="string" value="a.png" />
    <constant name="base" type="color3">
      <input name="value" type="color3" value="0.5, 0.5, 0.5" />
    </constant>
    <multiply name="m1" type="color3">
      <input name="in1" type="color3" nodename="base" />
      <input name="in2" type="color3" interfacename="tint" />
    </multiply>
    <multiply name="m2" type="color3">
      <input name="in1" type="color3" nodename="m1" />
      <input name="in2" type="float" interfacename="scale" />
    </multiply>
    <image name="img" type="color3">
      <input name="file" type="filename" interfacename="path" />
    </image>
    <nodegraph name="child">
      <input name="tint" type="color3" interfacename="tint" />
      <input name="base" type="color3" nodename="m2" />
      <mix name="mx" type="color3">
        <input name="fg" type="color3" interfacename="base" />
        <input name="bg" type="color3" interfacename="tint" />
        <input name="mix" type="float" value="0.25" />
      </mix>
      <output name="out" type="color3" nodename="mx" />
    </nodegraph>
    <add name="a1" type="color3">
      <input name="in1" type="color3" nodename="img" />
      <input name="in2" type="color3" nodegraph="child" output="out" />
    </add>
    <output name="out" type="color3" nodename="a1" />
  </nodegraph>
  <standard_surface name="SR" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="top" output="out" />
  </standard_surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
</materialx>
"""

# Each edit (old text, new text) breaks the base document in one way the one-pass checks must hand on.
ONE_PASS_EDITS = [
    ('nodename="base"', 'nodename="nowhere"'),  # dangling nodename
    ('interfacename="tint" />\n    </multiply>', 'interfacename="nope" />\n    </multiply>'),  # dangling interface
    ('<input name="in1" type="color3" nodename="m1" />', '<input name="in1" type="float" nodename="m1" />'),
    ('<input name="in2" type="float" interfacename="scale" />', '<input name="in2" type="color3" '
     'interfacename="scale" />'),  # interface type mismatch
    ('<input name="in2" type="float" interfacename="scale" />', '<input name="in2" type="color3" '
     'interfacename="scale" channels="rrr" />'),  # a swizzle may change the type: harmless
    ('type="filename" interfacename="path"', 'type="string" interfacename="path"'),
    ('<input name="path" type="string"', '<input name="path" type="filename"'),  # harmless
    ('name="m2" type="color3"', 'name="m1" type="color3"'),  # duplicate node name
    ('<input name="in2" type="float" interfacename="scale" />', '<input name="in1" type="float" '
     'interfacename="scale" />'),  # duplicate input name
    ('name="m1" type="color3"', 'name="m 1" type="color3"'),  # invalid name
    ('name="in1" type="color3" nodename="base"', 'name="in-1" type="color3" nodename="base"'),
    ('<input name="mix" type="float" value="0.25" />', '<input name="mix" type="float" value="x" />'),
    ('<input name="mix" type="float" value="0.25" />', '<input name="mix" type="float" value="0.25" '
     'interfacename="scale" />'),  # too many bindings
    ('<input name="mix" type="float" value="0.25" />', '<input name="mix" type="float" />'),  # unbound
    # No type: the nodedef's applies, harmless.
    ('<input name="mix" type="float" value="0.25" />', '<input name="mix" value="0.25" />'),
    # output= naming the node's one output, and nodename= naming a graph (MaterialX 1.38's way): harmless.
    ('<input name="in1" type="color3" nodename="img" />', '<input name="in1" type="color3" nodename="img" '
     'output="out" />'),
    ('<input name="in1" type="color3" nodename="img" />', '<input name="in1" type="color3" nodename="child" />'),
    ('<multiply name="m1" type="color3">', '<multiply name="m1" type="color3" nodedef="ND_nope">'),
    ('<multiply name="m1" type="color3">', '<multiply name="m1">'),  # node without type
    ('<image name="img" type="color3">\n      <input name="file" type="filename" interfacename="path" />\n'
     '    </image>', '<frobnicate name="img" type="color3">\n      <input name="file" type="filename" '
     'interfacename="path" />\n    </frobnicate>'),  # no nodedef
    ('<input name="in2" type="color3" interfacename="tint" />\n    </multiply>',
     '<input name="in2" type="color3" interfacename="tint" />\n      <input name="in9" type="float" value="1" />'
     "\n    </multiply>"),  # undeclared input
    ('<input name="in1" type="color3" nodename="base" />', '<!-- a note -->\n      '
     '<input name="in1" type="color3" nodename="base" />'),  # a comment among a node's children: harmless
    ('<input name="fg" type="color3" interfacename="base" />', '<input name="fg" type="color3" nodename="mx" />'),
    ('<input name="surfaceshader" type="surfaceshader" nodename="SR" />', '<input name="surfaceshader" '
     'type="surfaceshader" interfacename="SR" />'),  # interfacename at document level
    ('<input name="in1" type="color3" nodename="base" />', '<input name="in1" type="color3" nodename="top" />'),
]


def _without_one_pass_checks(monkeypatch):
    import mtlx_core.validate as validate_module

    monkeypatch.setattr(validate_module, "fast_node", lambda *_: False)
    monkeypatch.setattr(validate_module, "fast_node_input", lambda *_: False)


@pytest.mark.parametrize("edit", range(len(ONE_PASS_EDITS) + 1))
@pytest.mark.parametrize("with_library", [True, False])
def test_the_one_pass_checks_change_no_issue(edit, with_library, library, monkeypatch):
    text = ONE_PASS_BASE
    if edit < len(ONE_PASS_EDITS):
        old, new = ONE_PASS_EDITS[edit]
        assert old in text
        text = text.replace(old, new, 1)

    def issues() -> list[tuple]:
        found = validate_document(read_string(text, "edited.mtlx"), library if with_library else None)
        return [(i.severity, i.code, i.message, i.line, i.name_path) for i in found]

    fast = issues()
    with monkeypatch.context() as patched:
        _without_one_pass_checks(patched)
        general = issues()
    assert fast == general
    # Every edit but the harmless ones is found, and the base document is clean: so the comparison is between
    # real findings.
    harmless = {4, 6, 14, 15, 16, 21, len(ONE_PASS_EDITS)}
    if with_library:
        assert bool(errors_or_warnings(fast)) == (edit not in harmless), fast


def errors_or_warnings(issues: list[tuple]) -> list[tuple]:
    return [i for i in issues if i[0] is not INFO]


def test_the_one_pass_checks_confirm_every_node_and_node_input_of_a_clean_document(library, monkeypatch):
    import mtlx_core.validate as validate_module

    confirmed = {"node": 0, "input": 0}

    def counting(kind, check):
        def wrapper(validator, el):
            ok = check(validator, el)
            confirmed[kind] += ok
            return ok
        return wrapper

    monkeypatch.setattr(validate_module, "fast_node", counting("node", validate_module.fast_node))
    monkeypatch.setattr(validate_module, "fast_node_input", counting("input", validate_module.fast_node_input))
    doc = read_string(ONE_PASS_BASE, "clean.mtlx")
    assert errors_or_warnings([(i.severity,) for i in validate_document(doc, library)]) == []
    nodes = [el for el in doc.walk() if type(el).__name__ == "Node"]
    # The inputs a node reads through nodegraph= (a1/in2, SR/base_color) are the general checks' alone, and so is
    # the first input with each value string, which the general check parses once for all.
    node_inputs = [i for n in nodes for i in n.inputs() if "nodegraph" not in i.attrs]
    first_values = {(i.type, i.value) for i in node_inputs if i.value is not None}
    assert confirmed == {"node": len(nodes), "input": len(node_inputs) - len(first_values)}
    assert confirmed["input"] >= 7
