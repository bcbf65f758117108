"""The reader: structure and lines, XInclude, hardening against hostile XML, recovery mode, and depth."""

from __future__ import annotations

import contextlib
import re
import socket
import threading
from pathlib import Path

import pytest

from mtlx_core import read as read_mod
from mtlx_core.errors import MtlxIncludeError, MtlxParseError, MtlxSecurityError, Severity
from mtlx_core.model import Comment, Document, Element, Include, Input, Node, NodeGraph, Output, first_difference
from mtlx_core.read import _Builder, _parse_with_expat, _parse_with_lxml, read_file, read_string
from mtlx_core.write import to_string
from tests.conftest import CORPUS, DATA, SAMPLES, corpus_files, require_corpus

HOSTILE = DATA / "hostile"
INCLUDE = DATA / "include"
TOON_SHADE = CORPUS / "resources" / "Materials" / "TestSuite" / "nprlib" / "toon_shade.mtlx"
# FILE:LINE: error: MESSAGE, the one shape every reader error takes.
ERROR_RE = re.compile(r"^(?P<file>.+?):(?P<line>\d+): error: (?P<message>.+)$", re.DOTALL)


def nested_document(depth: int, leaf: str = "") -> str:
    """A chain of nodegraphs ``depth`` levels deep; each level passes its child's output up."""
    parts = ['<?xml version="1.0"?>\n<materialx version="1.39">\n']
    parts.extend(f'<nodegraph name="ng{i}">\n' for i in range(depth))
    parts.append(leaf or '<constant name="c" type="float">\n<input name="value" type="float" value="0.5" />\n'
                         '</constant>\n<output name="out" type="float" nodename="c" />\n')
    for i in reversed(range(depth - 1)):
        parts.append(f'</nodegraph>\n<output name="out" type="float" nodegraph="ng{i + 1}" output="out" />\n')
    parts.append("</nodegraph>\n</materialx>\n")
    return "".join(parts)


def _parse_error(exc: pytest.ExceptionInfo) -> re.Match:
    text = str(exc.value)
    match = ERROR_RE.match(text)
    assert match, f"not FILE:LINE: error: MESSAGE: {text!r}"
    assert "Traceback" not in text
    return match


def _lines(doc: Document) -> list[tuple[str, int | None]]:
    """(tag, line) of every element and comment in document order, prolog and epilog included."""
    out = [("#prolog", c.line) for c in doc.prolog]
    stack: list[Element | Comment] = [doc]
    while stack:
        node = stack.pop()
        out.append((node.tag, node.line))
        if isinstance(node, Element):
            stack.extend(reversed(node.children))
    return out + [("#epilog", c.line) for c in doc.epilog]


def _build_both(data: bytes, filename: str = "x.mtlx") -> tuple[Document, Document]:
    lx = _Builder(filename)
    _parse_with_lxml(data, filename, lx, False)
    ex = _Builder(filename)
    _parse_with_expat(data, filename, ex)
    return lx.finish(), ex.finish()


# -- structure of the seed and the samples -------------------------------------------------------------------------
def test_seed_structure_parents_name_paths_and_lines():
    doc = read_file(SAMPLES / "nested_seed.mtlx")
    assert isinstance(doc, Document) and doc.version == "1.39"
    parent = doc.child("parentNG")
    child = parent.child("childNG")
    mul = child.child("multiplyNode")
    assert isinstance(parent, NodeGraph) and isinstance(child, NodeGraph) and isinstance(mul, Node)
    assert parent.parent is doc and child.parent is parent and mul.parent is child
    assert mul.name_path == "parentNG/childNG/multiplyNode"
    assert mul.input("in1").name_path == "parentNG/childNG/multiplyNode/in1"
    assert (parent.line, child.line, mul.line, mul.input("in2").line) == (6, 8, 10, 12)
    assert parent.output_port("parentNGOutput").line == 16
    assert doc.descendant("parentNG/childNG/multiplyNode") is mul
    assert mul.source_file == str(SAMPLES / "nested_seed.mtlx")
    # The comment before <materialx> is kept in the prolog, not dropped.
    assert len(doc.prolog) == 1 and "seed example" in doc.prolog[0].text
    assert doc.read_issues == []


def test_attributes_in_document_order_unknown_ones_included():
    doc = read_string('<materialx version="1.39" zeta="1" alpha="2">\n'
                      '  <multiply myStudio:tag="x" name="m" extra="e" type="float" uiname="M" xpos="3.5" />\n'
                      '</materialx>\n')
    assert list(doc.attrs) == ["version", "zeta", "alpha"]
    node = doc.child("m")
    assert list(node.attrs.items()) == [("myStudio:tag", "x"), ("name", "m"), ("extra", "e"), ("type", "float"),
                                        ("uiname", "M"), ("xpos", "3.5")]


def test_comments_and_child_order_survive_reading():
    doc = read_string('<?xml version="1.0"?>\n<!-- before -->\n<materialx version="1.39">\n'
                      "  <!-- first -->\n  <constant name=\"b\" type=\"float\" />\n  <!-- between -->\n"
                      '  <constant name="a" type="float" />\n</materialx>\n<!-- after -->\n')
    kinds = [(c.tag, c.text if isinstance(c, Comment) else c.name) for c in doc.children]
    assert kinds == [("#comment", " first "), ("constant", "b"), ("#comment", " between "), ("constant", "a")]
    assert [c.text for c in doc.prolog] == [" before "]
    assert [c.text for c in doc.epilog] == [" after "]
    assert all(c.parent is doc for c in doc.children)


def test_three_levels_nest_nodegraphs_inside_nodegraphs():
    doc = read_file(SAMPLES / "nested_three_level.mtlx")
    leaf = doc.descendant("topNG/midNG/leafNG")
    assert isinstance(leaf, NodeGraph) and leaf.depth == 3
    assert [g.name for g in doc.nodegraphs()] == ["topNG"]
    assert [g.name for g in doc.child("topNG").nodegraphs()] == ["midNG"]
    assert [n.name for n in leaf.nodes()] == ["scaled", "offset"]
    assert [o.name for o in leaf.outputs()] == ["scaledOut", "offsetOut"]
    assert all(isinstance(i, Input) for i in leaf.inputs())
    assert isinstance(doc.descendant("topNG/topPass"), Output)


@pytest.mark.parametrize("version", ["1.22", "1.25", "1.36", "1.37", "1.38"])
def test_older_documents_read_and_keep_their_version(version):
    require_corpus()
    upgrade = CORPUS / "resources" / "Materials" / "TestSuite" / "stdlib" / "upgrade"
    path = upgrade / f"syntax_{version.replace('.', '_')}.mtlx"
    doc = read_file(path)
    assert doc.version == version
    assert f'version="{version}"' in to_string(doc).splitlines()[1]
    # Legacy elements (parameter, shaderref, opgraph, …) are kept whole, not upgraded or dropped.
    assert read_string(to_string(doc)) == doc


def test_version_139_corpus_documents_keep_their_version():
    require_corpus()
    versions = {read_file(p).version for p in corpus_files() if "upgrade" not in p.parts}
    assert versions == {"1.39"}


def test_read_string_and_read_file_build_equal_models():
    path = SAMPLES / "nested_material.mtlx"
    assert read_string(path.read_bytes(), filename=str(path)) == read_file(path)
    assert read_string(path.read_text()) == read_file(path)


def test_missing_file_and_directory_are_clear_errors(tmp_path):
    for target in (tmp_path / "nope.mtlx", tmp_path):
        with pytest.raises(MtlxParseError, match="cannot read file") as exc:
            read_file(target)
        assert str(target) in str(exc.value)


# -- XInclude ------------------------------------------------------------------------------------------------------
def test_includes_resolve_relative_to_the_including_file_and_stay_beside():
    doc = read_file(INCLUDE / "main.mtlx")
    hrefs = [(inc.href, Path(d.filename).relative_to(INCLUDE.resolve()).as_posix()) for inc, d in doc.included]
    assert hrefs == [("defs.mtlx", "defs.mtlx"), ("sub/graphs.mtlx", "sub/graphs.mtlx")]
    graphs = doc.included[1][1]
    # sub/graphs.mtlx includes leaf.mtlx beside *itself*.
    assert [(inc.href, Path(d.filename).name) for inc, d in graphs.included] == [("leaf.mtlx", "leaf.mtlx")]
    assert all(isinstance(inc, Include) and inc.parent is doc for inc, _ in doc.included)
    # Never inlined: the including document holds only its own elements, and find() looks beside.
    assert [c.name or c.tag for c in doc.elements()] == ["xi:include", "xi:include", "useDefs"]
    assert doc.child("ND_double_float") is None
    assert doc.find("ND_double_float") is doc.included[0][1].child("ND_double_float")
    assert doc.find("leafConstant") is not None
    assert [Path(d.filename or "").name for d in doc.all_documents()] == ["main.mtlx", "defs.mtlx", "graphs.mtlx",
                                                                          "leaf.mtlx"]


def test_includes_are_written_back_as_include_elements():
    doc = read_file(INCLUDE / "main.mtlx")
    text = to_string(doc)
    assert '<xi:include href="defs.mtlx" />' in text
    assert '<xi:include href="sub/graphs.mtlx" />' in text
    assert 'xmlns:xi="http://www.w3.org/2001/XInclude"' in text
    assert "ND_double_float" not in text and "includedNG" not in text
    assert read_string(text, filename=str(INCLUDE / "main.mtlx")) == doc


def test_include_resolves_through_the_search_path():
    with pytest.raises(MtlxIncludeError, match=r"shared_defs\.mtlx"):
        read_file(INCLUDE / "uses_search_path.mtlx")
    doc = read_file(INCLUDE / "uses_search_path.mtlx", search_paths=[INCLUDE / "searchpath"])
    (inc, included), = doc.included
    assert inc.href == "shared_defs.mtlx"
    assert Path(included.filename).parent.name == "searchpath"
    assert doc.find("sharedConstant") is not None


def test_include_from_read_string_resolves_against_the_filename():
    text = (INCLUDE / "main.mtlx").read_text()
    doc = read_string(text, filename=str(INCLUDE / "main.mtlx"))
    assert [inc.href for inc, _ in doc.included] == ["defs.mtlx", "sub/graphs.mtlx"]


def test_corpus_includes_resolve():
    require_corpus()
    doc = read_file(CORPUS / "resources" / "Materials" / "TestSuite" / "libraries" / "metal" / "brass_wire_mesh.mtlx")
    assert [inc.href for inc, _ in doc.included] == ["libraries/metal_definition.mtlx"]
    look = read_file(CORPUS / "resources" / "Materials" / "Examples" / "StandardSurface"
                     / "standard_surface_look_brass_tiled.mtlx")
    assert [Path(d.filename).name for _, d in look.included] == ["standard_surface_brass_tiled.mtlx",
                                                                 "standard_surface_greysphere_calibration.mtlx"]


def test_missing_include_is_an_include_error_with_file_and_line():
    with pytest.raises(MtlxIncludeError) as exc:
        read_file(INCLUDE / "missing.mtlx")
    match = _parse_error(exc)
    assert match["file"].endswith("missing.mtlx") and match["line"] == "4"
    assert "no_such_file.mtlx" in match["message"] and "not found" in match["message"]
    assert exc.value.line == 4


def test_include_without_href_is_an_include_error():
    with pytest.raises(MtlxIncludeError, match="no href") as exc:
        read_file(INCLUDE / "no_href.mtlx")
    assert exc.value.line == 4


@pytest.mark.parametrize("name", ["include_url.mtlx", "include_file_url.mtlx"])
def test_url_includes_are_refused(name):
    with pytest.raises(MtlxIncludeError, match="is a URL") as exc:
        read_file(HOSTILE / name)
    assert _parse_error(exc)["line"] == "4"


@pytest.mark.parametrize("href", ["https://example.com/x.mtlx", "ftp://example.com/x.mtlx", "file:x.mtlx",
                                  "data:text/xml,<materialx/>"])
def test_any_url_scheme_is_refused(tmp_path, href):
    (tmp_path / "x.mtlx").write_text('<materialx version="1.39" />')
    doc = tmp_path / "doc.mtlx"
    doc.write_text('<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                   f'  <xi:include href="{href.replace("<", "&lt;")}" />\n</materialx>\n')
    with pytest.raises(MtlxIncludeError, match="URL"):
        read_file(doc)


def test_dot_dot_include_escaping_the_folders_is_refused():
    if not Path("/etc/passwd").is_file():
        pytest.skip("needs /etc/passwd to exist as the escape target")
    with pytest.raises(MtlxIncludeError) as exc:
        read_file(HOSTILE / "include_escape.mtlx")
    match = _parse_error(exc)
    assert match["line"] == "5"
    assert "outside the document's folder and the search path" in match["message"]
    assert "root:" not in str(exc.value)  # nothing of the target is read, let alone shown


def test_absolute_include_outside_the_folders_is_refused():
    if not Path("/etc/passwd").is_file():
        pytest.skip("needs /etc/passwd to exist as the escape target")
    with pytest.raises(MtlxIncludeError, match="outside the document's folder"):
        read_file(HOSTILE / "include_absolute.mtlx")


def test_relative_escape_to_an_existing_sibling_folder_is_refused(tmp_path):
    (tmp_path / "secret").mkdir()
    (tmp_path / "secret" / "s.mtlx").write_text('<materialx version="1.39"><constant name="leak" /></materialx>')
    (tmp_path / "docs").mkdir()
    doc = tmp_path / "docs" / "doc.mtlx"
    doc.write_text('<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                   '  <xi:include href="../secret/s.mtlx" />\n</materialx>\n')
    with pytest.raises(MtlxIncludeError, match="outside the document's folder") as exc:
        read_file(doc)
    assert exc.value.line == 2
    # The same file is fine once its folder is on the search path.
    ok = read_file(doc, search_paths=[tmp_path / "secret"])
    assert ok.find("leak") is not None


def test_symlink_escaping_the_folder_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.mtlx").write_text('<materialx version="1.39" />')
    docs = tmp_path / "docs"
    docs.mkdir()
    try:
        (docs / "link.mtlx").symlink_to(outside / "secret.mtlx")
    except OSError:
        pytest.skip("symlinks are not available here")
    (docs / "doc.mtlx").write_text('<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                                   '  <xi:include href="link.mtlx" />\n</materialx>\n')
    with pytest.raises(MtlxIncludeError, match="outside"):
        read_file(docs / "doc.mtlx")


@pytest.mark.parametrize("name", ["cycle_a.mtlx", "self_include.mtlx"])
def test_include_cycles_are_refused(name):
    with pytest.raises(MtlxIncludeError, match="include cycle") as exc:
        read_file(INCLUDE / name)
    _parse_error(exc)
    assert exc.value.line == 4


def test_a_diamond_is_not_a_cycle_and_is_loaded_once():
    doc = read_file(INCLUDE / "diamond_top.mtlx")
    left, right = (d for _, d in doc.included)
    assert left.included[0][1] is right.included[0][1]
    names = [Path(d.filename).name for d in doc.all_documents()]
    assert names.count("defs.mtlx") == 1


def test_malformed_included_file_is_reported_at_its_own_file_and_line():
    with pytest.raises(MtlxParseError) as exc:
        read_file(INCLUDE / "broken_child.mtlx")
    match = _parse_error(exc)
    assert Path(match["file"]).name == "broken.mtlx"


def test_include_with_an_impossible_file_name_is_an_include_error():
    with pytest.raises(MtlxIncludeError) as exc:
        read_file(HOSTILE / "include_long_name.mtlx")
    assert exc.value.line == 4


# -- hardening -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["billion_laughs.mtlx", "quadratic_blowup.mtlx", "xxe_file.mtlx", "xxe_text.mtlx",
                                  "xxe_parameter_entity.mtlx", "external_dtd.mtlx"])
def test_dtds_and_entities_are_refused_before_parsing(name):
    # billion_laughs.mtlx expands to 30 GB: were it expanded at all, this test would hang or run out of memory.
    with pytest.raises(MtlxSecurityError) as exc:
        read_file(HOSTILE / name)
    match = _parse_error(exc)
    assert match["line"] in {"3", "4"}  # the <!DOCTYPE line
    assert "not allowed" in match["message"]
    assert "root:" not in str(exc.value)


def test_xxe_never_reads_the_file_and_never_shows_its_content(tmp_path):
    secret = tmp_path / "secret.txt"
    marker = "TOPSECRET-6f1d2c"
    secret.write_text(marker)
    doc = tmp_path / "xxe.mtlx"
    doc.write_text(f'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY xxe SYSTEM "{secret.as_uri()}">]>\n'
                   '<materialx version="1.39">\n  <input name="a" type="string" value="&xxe;" />\n'
                   '  <constant name="c" type="string">&xxe;</constant>\n</materialx>\n')
    with pytest.raises(MtlxSecurityError) as exc:
        read_file(doc)
    assert marker not in str(exc.value)
    # Defence in depth: even past the DTD check, lxml itself is configured never to resolve the entity.
    builder = _Builder(str(doc))
    try:
        _parse_with_lxml(doc.read_bytes(), str(doc), builder, True)
        seen = to_string(builder.finish())
    except Exception as err:  # any refusal is fine; only the content must never come back
        seen = str(err)
    assert marker not in seen


@pytest.fixture
def listener():
    """A TCP server on loopback that counts connections: proof that nothing reaches for the network."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.2)
    hits: list[int] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            hits.append(1)
            conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield server.getsockname()[1], hits
    stop.set()
    thread.join(2)
    server.close()


def test_no_network_for_external_dtds_entities_or_includes(tmp_path, listener):
    # Some libxml2 builds have no HTTP client at all, and there this can't fail; where libxml2 can fetch, a parser
    # setting that let it would show up here as a connection.
    port, hits = listener
    url = f"http://127.0.0.1:{port}"
    cases = {
        "dtd.mtlx": f'<?xml version="1.0"?>\n<!DOCTYPE materialx SYSTEM "{url}/m.dtd">\n<materialx version="1.39" />',
        "pe.mtlx": f'<!DOCTYPE m [<!ENTITY % r SYSTEM "{url}/e.dtd"> %r;]>\n<materialx version="1.39" />',
        "ent.mtlx": f'<!DOCTYPE m [<!ENTITY e SYSTEM "{url}/e.txt">]>\n<materialx version="1.39">&e;</materialx>',
        "inc.mtlx": '<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
                    f'  <xi:include href="{url}/x.mtlx" />\n</materialx>',
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises((MtlxSecurityError, MtlxIncludeError)):
            read_file(path)
        # The parser alone, past the DTD check, must not fetch either.
        if name != "inc.mtlx":
            with contextlib.suppress(Exception):  # refusing is fine; connecting is not
                _parse_with_lxml(text.encode(), name, _Builder(name), True)
    assert hits == []


def test_undefined_entity_is_an_error_never_a_lookup():
    with pytest.raises(MtlxParseError) as exc:
        read_file(HOSTILE / "undefined_entity.mtlx")
    match = _parse_error(exc)
    assert match["line"] == "5" and "xxe" in match["message"]


@pytest.mark.parametrize("name", ["billion_laughs_utf16.mtlx", "xxe_text_utf16.mtlx", "dtd_utf7.mtlx"])
def test_dtds_hidden_by_the_encoding_are_refused(name):
    with pytest.raises(MtlxSecurityError) as exc:
        read_file(HOSTILE / name)
    assert exc.value.line == 3
    assert "root:" not in str(exc.value)


def test_seed_typo_points_at_the_typo_line_and_hints_a_missing_space():
    with pytest.raises(MtlxParseError) as exc:
        read_file(HOSTILE / "seed_typo.mtlx")
    match = _parse_error(exc)
    assert Path(match["file"]).name == "seed_typo.mtlx"
    typo_line = next(i for i, line in enumerate((HOSTILE / "seed_typo.mtlx").read_text().splitlines(), 1)
                     if line.lstrip().startswith("<outputname="))
    assert int(match["line"]) == typo_line == 16
    assert "space" in match["message"] and "<outputname=" in match["message"]


@pytest.mark.parametrize(("name", "line", "words"), [
    ("non_utf8.mtlx", 4, "encoding"),
    ("empty.mtlx", 1, "empty"),
    ("whitespace_only.mtlx", None, "expected"),
    ("not_materialx.mtlx", 3, "<foo>"),
    ("truncated.mtlx", 6, "malformed"),
    ("two_roots.mtlx", 5, "Extra content"),
    ("nul_byte.mtlx", 3, "malformed"),
    ("unknown_encoding.mtlx", 1, "encoding"),
])
def test_malformed_files_give_a_clear_error_with_a_line(name, line, words):
    with pytest.raises(MtlxParseError) as exc:
        read_file(HOSTILE / name)
    match = _parse_error(exc)
    assert int(match["line"]) >= 1
    if line is not None:
        assert int(match["line"]) == line
    assert words.lower() in match["message"].lower()
    assert not isinstance(exc.value, MtlxSecurityError)


def test_not_materialx_says_what_the_root_is():
    with pytest.raises(MtlxParseError, match=r"root element is <foo>, not <materialx>"):
        read_string('<?xml version="1.0"?>\n<foo><materialx /></foo>')


# -- recovery mode -------------------------------------------------------------------------------------------------
def test_undeclared_prefix_reads_with_a_warning_naming_the_line():
    require_corpus()
    doc = read_file(TOON_SHADE)
    (issue,) = doc.read_issues
    assert issue.severity is Severity.WARNING and issue.line == 19 and issue.file == str(TOON_SHADE)
    assert "npr_test" in issue.message
    assert str(issue).startswith(f"{TOON_SHADE}:19: warning: ")
    node = doc.child("toon_shade1")
    assert isinstance(node, Node) and node.category == "npr_test:toon_shade"
    assert node.nsdecls == {} and doc.nsdecls == {}  # the repair's declarations never reach the model


def test_strict_refuses_an_undeclared_prefix_precisely():
    require_corpus()
    with pytest.raises(MtlxParseError) as exc:
        read_file(TOON_SHADE, strict=True)
    match = _parse_error(exc)
    assert match["line"] == "19"
    assert "npr_test" in match["message"] and "not defined" in match["message"]


def test_undeclared_prefix_round_trip_keeps_meaning():
    require_corpus()
    doc = read_file(TOON_SHADE)
    text = to_string(doc)
    assert "<npr_test:toon_shade " in text and "urn:x-mtlx-undeclared" not in text
    again = read_string(text, filename=str(TOON_SHADE))
    assert again == doc
    assert [(i.line, i.code) for i in again.read_issues] == [(i.line, i.code) for i in doc.read_issues]


def test_unescaped_lt_in_an_attribute_reads_with_a_warning_and_keeps_the_value():
    doc = read_file(HOSTILE / "unescaped_lt.mtlx")
    (issue,) = doc.read_issues
    assert issue.severity is Severity.WARNING and issue.line == 6 and issue.code == "recovered-lt"
    assert doc.descendant("grid/file").value == "grid.<UDIM>.png"
    # Lines after the repair are unchanged.
    assert doc.descendant("grid").line == 5 and doc.child("out").line == 8


def test_strict_refuses_an_unescaped_lt_with_its_line():
    with pytest.raises(MtlxParseError) as exc:
        read_file(HOSTILE / "unescaped_lt.mtlx", strict=True)
    match = _parse_error(exc)
    assert match["line"] == "6" and "<" in match["message"]


def test_unescaped_lt_round_trip_is_well_formed_and_keeps_meaning():
    doc = read_file(HOSTILE / "unescaped_lt.mtlx")
    text = to_string(doc)
    assert 'value="grid.&lt;UDIM>.png"' in text
    again = read_string(text, strict=True)  # now real XML: strict mode accepts it
    assert again == doc and again.read_issues == []


def test_several_unescaped_lt_are_each_reported_once_per_line():
    doc = read_string('<materialx version="1.39">\n'
                      '  <input name="a" type="string" value="<a><b>" />\n'
                      "  <!-- a comment with < and > is untouched -->\n"
                      "  <input name=\"b\" type=\"string\" value='x<y' doc=\"1 < 2\" />\n</materialx>\n")
    assert [i.line for i in doc.read_issues] == [2, 4]
    assert doc.child("a").value == "<a><b>"
    assert (doc.child("b").value, doc.child("b").get("doc")) == ("x<y", "1 < 2")
    assert doc.children[1].text == " a comment with < and > is untouched "


def test_recovery_does_not_hide_a_real_error():
    # A repairable problem next to an unrepairable one: the original error is reported, not a later one.
    with pytest.raises(MtlxParseError) as exc:
        read_string('<materialx version="1.39">\n  <input name="a" value="<x>" />\n  <input name=b />\n</materialx>')
    assert exc.value.line == 2


# -- depth: the expat fallback and its equivalence with lxml -----------------------------------------------------
@pytest.mark.slow
def test_5000_levels_read_write_and_read_back_equal(monkeypatch):
    calls = []
    real = read_mod._parse_with_expat
    monkeypatch.setattr(read_mod, "_parse_with_expat", lambda *a: (calls.append(1), real(*a))[1])
    depth = 5000
    doc = read_string(nested_document(depth))
    assert calls, "a document deeper than libxml2's limit must be read by the expat fallback"
    deepest = doc.descendant("/".join(f"ng{i}" for i in range(depth)))
    assert isinstance(deepest, NodeGraph) and deepest.depth == depth
    assert deepest.name_path == "/".join(f"ng{i}" for i in range(depth))
    leaf = deepest.child("c")
    assert leaf.line == depth + 3
    assert sum(1 for _ in doc.walk()) == 1 + depth * 2 + 2
    text = to_string(doc)
    again = read_string(text)
    assert first_difference(doc, again) is None and again == doc
    assert to_string(again) == text


def test_shallow_documents_never_take_the_expat_path(monkeypatch):
    monkeypatch.setattr(read_mod, "_parse_with_expat", lambda *a: pytest.fail("expat used below the limit"))
    doc = read_string(nested_document(2000))
    assert doc.descendant("/".join(f"ng{i}" for i in range(2000))) is not None


def test_deep_document_hostile_content_is_still_refused():
    deep_dtd = '<!DOCTYPE m [<!ENTITY e "x">]>\n' + nested_document(3000).split("\n", 1)[1]
    with pytest.raises(MtlxSecurityError):
        read_string(deep_dtd)
    with pytest.raises(MtlxParseError) as exc:
        read_string(nested_document(3000).replace('<nodegraph name="ng2999">', '<nodegraph name="ng2999"', 1))
    # ng2999 opens on line 3002; expat notices the damage where the next tag starts.
    assert exc.value.line in (3002, 3003)


def test_deep_document_with_an_undeclared_prefix_reads_with_a_warning():
    doc = read_string(nested_document(3000, '<npr:shade name="s" type="float" />\n'))
    (issue,) = doc.read_issues
    assert issue.line == 3003 and "npr" in issue.message


def test_strict_refuses_an_undeclared_prefix_in_a_deep_document():
    with pytest.raises(MtlxParseError, match="npr") as exc:
        read_string(nested_document(3000, '<npr:shade name="s" type="float" />\n'), strict=True)
    assert exc.value.line == 3003


def test_deep_document_with_an_unescaped_lt_recovers_with_a_warning():
    leaf = '<image name="i" type="color3">\n<input name="file" type="filename" value="a.<UDIM>.png" />\n</image>\n'
    doc = read_string(nested_document(3000, leaf))
    assert [i.line for i in doc.read_issues] == [3004]
    assert doc.descendant("/".join(f"ng{i}" for i in range(3000)) + "/i/file").value == "a.<UDIM>.png"


def _corpus_or_skip() -> list[Path]:
    return corpus_files() or [pytest.param(None, marks=pytest.mark.skip(reason="corpus absent"))]


@pytest.mark.parametrize("path", _corpus_or_skip(), ids=lambda p: p.name if p else "none")
def test_lxml_and_expat_build_identical_models(path):
    data = path.read_bytes()
    lx, ex = _build_both(data, str(path))
    assert first_difference(lx, ex) is None
    assert [str(i) for i in lx.read_issues] == [str(i) for i in ex.read_issues]
    assert [type(e) for e in lx.walk()] == [type(e) for e in ex.walk()]


def test_lxml_and_expat_build_identical_models_for_samples_and_fixtures():
    files = sorted(SAMPLES.glob("*.mtlx")) + sorted(INCLUDE.rglob("*.mtlx"))
    files += [HOSTILE / "duplicate_names.mtlx", HOSTILE / "latin1_declared.mtlx"]
    for path in files:
        if path.name == "broken.mtlx":
            continue
        lx, ex = _build_both(path.read_bytes(), str(path))
        assert first_difference(lx, ex) is None, path.name


def test_lxml_and_expat_report_the_same_lines_for_every_corpus_file_and_sample():
    require_corpus()
    differ = []
    for path in corpus_files() + sorted(SAMPLES.glob("*.mtlx")):
        lx, ex = _build_both(path.read_bytes(), str(path))
        if _lines(lx) != _lines(ex):
            differ.append(path.name)
    assert differ == []


MULTILINE = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <input name="a"\n         type="float"\n'
             '         value="1" />\n  <!-- a comment\n       over three\n       lines -->\n'
             '  <input name="b" type="float" value="2" />\n</materialx>\n')


def test_element_and_comment_lines_are_where_they_start():
    doc = read_string(MULTILINE)
    assert [(c.tag, c.line) for c in doc.children] == [("input", 3), ("#comment", 6), ("input", 9)]


def test_expat_reports_lines_where_elements_start():
    b = _Builder("x")
    _parse_with_expat(MULTILINE.encode(), "x", b)
    assert [(c.tag, c.line) for c in b.finish().children] == [("input", 3), ("#comment", 6), ("input", 9)]


@pytest.mark.slow  # 70,000 lines
def test_lines_past_65535_are_exact():
    lines = ['<?xml version="1.0"?>', '<materialx version="1.39">'] + ["<!-- filler -->"] * 70000
    lines += ['<input name="late" type="float" value="1" />', "</materialx>", ""]
    doc = read_string("\n".join(lines))
    assert doc.child("late").line == 70003


def test_lxml_and_expat_agree_on_element_text():
    data = (b'<?xml version="1.0"?>\n<materialx version="1.39">\n  <doc name="d">first line\n  second line</doc>\n'
            b'  <doc name="m">before <b /> after</doc>\n</materialx>\n')
    lx, ex = _build_both(data)
    assert lx.child("d").text == "first line\n  second line"
    assert first_difference(lx, ex) is None


def test_expat_refuses_dtds_on_its_own():
    # The deep path must be as hard as the lxml path even if the byte check were bypassed.
    with pytest.raises(MtlxSecurityError):
        _parse_with_expat(b'<!DOCTYPE m [<!ENTITY e "x">]><materialx version="1.39" />', "x", _Builder("x"))


def test_builder_errors_and_issue_fields():
    with pytest.raises(MtlxParseError) as exc:
        _Builder("f.mtlx").finish()
    assert str(exc.value) == "f.mtlx:1: error: the document is empty: no <materialx> element"


def test_read_issues_are_per_document_not_shared(tmp_path):
    a = read_file(HOSTILE / "unescaped_lt.mtlx")
    b = read_file(SAMPLES / "nested_seed.mtlx")
    assert len(a.read_issues) == 1 and b.read_issues == []


def test_xml_declaration_is_kept_as_read():
    assert read_string('<?xml version="1.0" encoding="UTF-8"?>\n<materialx />').xml_declaration == \
        '<?xml version="1.0" encoding="UTF-8"?>'
    assert read_string("<materialx />").xml_declaration is None


def test_lxml_and_expat_agree_on_redundant_namespace_declarations():
    data = (b'<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
            b'  <nodegraph name="g" xmlns:xi="http://www.w3.org/2001/XInclude" xmlns:b="urn:b" xmlns:a="urn:a" />\n'
            b"</materialx>\n")
    lx, ex = _build_both(data)
    assert first_difference(lx, ex) is None
    assert list(lx.child("g").nsdecls) == ["b", "a"]


def test_lxml_entity_nodes_never_reach_the_model():
    # Defence in depth behind _refuse_dtd: if a DTD ever got through, an unresolved entity in text must be refused,
    # not crash the builder or vanish.
    data = b'<!DOCTYPE m [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n<materialx version="1.39">&e;</materialx>'
    with pytest.raises(MtlxSecurityError):
        _parse_with_lxml(data, "x.mtlx", _Builder("x.mtlx"), False)
