"""Upgrading 1.36, 1.37 and 1.38 documents to 1.39 (``mtlx_core.upgrade``).

The oracle is PyMaterialX 1.39.5, which upgrades a document as it reads it. Both results are reduced to a tree of
(tag, attributes, children by name) with comments dropped and sibling order ignored (new nodes are placed
differently on purpose); names are compared exactly, so generated names must match MaterialX's. The few
deliberate differences listed in ``upgrade.py`` are applied to the oracle's tree explicitly, one function each.

Values: ``channels`` semantics are checked by evaluating the upgraded graph and comparing with what the 1.38 spec
says the channels pick out of the (evaluated) upstream value, computed by hand in ``pick``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from mtlx_core import cli
from mtlx_core.errors import MtlxError, Severity
from mtlx_core.evaluate import Evaluator
from mtlx_core.library import Library, load_library
from mtlx_core.model import Comment, Element, Input, Node, first_difference
from mtlx_core.read import read_file, read_string
from mtlx_core.upgrade import document_version, upgrade_document
from mtlx_core.values import parse_value
from mtlx_core.write import to_string
from tests.conftest import CORPUS, DATA, ROOT, SAMPLES, corpus_files, require_corpus

try:
    import MaterialX as mx  # noqa: N813 - the name the MaterialX docs use
except ImportError:  # the oracle tests skip; the rest still run
    mx = None

UPGRADE = DATA / "upgrade"
CORPUS_UPGRADE = CORPUS / "resources" / "Materials" / "TestSuite" / "stdlib" / "upgrade"
OWN_DOCS = sorted(UPGRADE.glob("*.mtlx"))
needs_mx = pytest.mark.skipif(mx is None, reason="PyMaterialX (materialx) is not installed")


def upgraded(path: Path) -> tuple[Element, list]:
    """Our upgrade of a file, with the lookups MaterialX has when it reads a lone file: the document only."""
    doc = read_file(path)
    return doc, upgrade_document(doc, library=Library())


# -- the oracle ----------------------------------------------------------------------------------------------------
def canon(tag: str, attrs: dict[str, str], children: list[tuple[str, tuple]]) -> tuple:
    by_name: dict[str, list[tuple]] = {}
    for name, child in children:
        by_name.setdefault(name, []).append(child)
    return (tag, tuple(sorted((k, v) for k, v in attrs.items() if k != "name")),
            tuple(sorted((name, tuple(sorted(kids))) for name, kids in by_name.items())))


def ours(el: Element) -> tuple:
    kids = [(c.name or c.tag, ours(c)) for c in el.children if not isinstance(c, Comment)]
    return canon(el.tag, el.attrs, kids)


def backdrop_parameters_as_attributes(tag: str, attrs: dict, children: list) -> tuple[dict, list]:
    """MaterialX means 1.36 backdrop parameters to become attributes, but its rule never fires (upgrade.py)."""
    if tag != "backdrop":
        return attrs, children
    params = [c for c in children if c.getCategory() == "parameter"]
    attrs = {**attrs, **{p.getName(): p.getAttribute("value") for p in params if p.hasAttribute("value")}}
    return attrs, [c for c in children if c.getCategory() != "parameter"]


def theirs(el) -> tuple:
    attrs = {k: el.getAttribute(k) for k in el.getAttributeNames()}
    children = list(el.getChildren())
    attrs, children = backdrop_parameters_as_attributes(el.getCategory(), attrs, children)
    return canon(el.getCategory(), attrs, [(c.getName(), theirs(c)) for c in children])


def mx_upgrade(path: Path):
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(path))
    return doc


def differences(a: tuple, b: tuple, path: str = "") -> list[str]:
    """Where two canonical trees differ, readable: ``NG/node: attributes {...} vs {...}``."""
    found = []
    if a[0] != b[0]:
        found.append(f"{path or '/'}: tag {a[0]!r} vs {b[0]!r}")
    if a[1] != b[1]:
        found.append(f"{path or '/'}: attributes {dict(a[1])} vs {dict(b[1])}")
    kids_a, kids_b = dict(a[2]), dict(b[2])
    for name in sorted(set(kids_a) | set(kids_b)):
        xs, ys = kids_a.get(name, ()), kids_b.get(name, ())
        if len(xs) != len(ys):
            found.append(f"{path}/{name}: {len(xs)} elements here vs {len(ys)} in MaterialX")
            continue
        for x, y in zip(xs, ys, strict=True):
            found.extend(differences(x, y, f"{path}/{name}"))
    return found


def oracle_params() -> list:
    params = [pytest.param(p, id=p.name) for p in OWN_DOCS]
    for path in sorted(CORPUS_UPGRADE.glob("syntax_1_*.mtlx")) if CORPUS_UPGRADE.is_dir() else []:
        params.append(pytest.param(path, id=f"corpus/{path.name}"))
    return params


@needs_mx
@pytest.mark.oracle
@pytest.mark.parametrize("path", oracle_params())
def test_upgrade_matches_pymaterialx(path):
    doc, issues = upgraded(path)
    assert doc.version == "1.39" and issues
    assert differences(ours(doc), theirs(mx_upgrade(path))) == []


@needs_mx
@pytest.mark.oracle
@pytest.mark.parametrize("path", OWN_DOCS, ids=lambda p: p.name)
def test_test_documents_are_older_versions_pymaterialx_reads(path):
    """Each test document is an old version PyMaterialX accepts (so the oracle saw the same input)."""
    assert read_file(path).version in ("1.22", "1.26", "1.36", "1.37", "1.38")
    assert mx_upgrade(path).getVersionString() == "1.39"


@pytest.mark.slow  # PyMaterialX validates each upgraded document
@needs_mx
@pytest.mark.oracle
@pytest.mark.parametrize("path", OWN_DOCS, ids=lambda p: p.name)
def test_upgraded_test_documents_validate_in_pymaterialx(path, tmp_path):
    doc, _ = upgraded(path)
    out = tmp_path / path.name
    out.write_text(to_string(doc), encoding="utf-8")
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    mdoc = mx.createDocument()
    mx.readFromXmlFile(mdoc, str(out))
    mdoc.importLibrary(lib)
    ok, message = mdoc.validate()
    assert ok, message


def test_our_validator_finds_no_errors_after_upgrade(library):
    from mtlx_core.validate import validate_document

    for path in OWN_DOCS:
        doc, _ = upgraded(path)
        again = read_string(to_string(doc), filename=str(path))
        errors = [str(i) for i in validate_document(again, library) if i.severity is Severity.ERROR]
        assert errors == [], path.name


# -- values: channels before and after ----------------------------------------------------------------------------
CHANNEL_INDEX = {"r": 0, "g": 1, "b": 2, "a": 3, "x": 0, "y": 1, "z": 2, "w": 3}


def pick(value, channels: str):
    """What a 1.38 ``channels`` string reads from a value: one component per letter, 0 and 1 as constants."""
    parts = value if isinstance(value, tuple) else (value,)
    out = tuple(float(c) if c in "01" else parts[CHANNEL_INDEX[c]] for c in channels)
    return out[0] if len(out) == 1 else out


def close(a, b) -> bool:
    a, b = (a if isinstance(a, tuple) else (a,)), (b if isinstance(b, tuple) else (b,))
    return len(a) == len(b) and all(math.isclose(x, y, abs_tol=1e-12) for x, y in zip(a, b, strict=True))


@pytest.fixture(scope="module")
def stdlib():
    if mx is None:
        return load_library()
    return load_library([Path(mx.__file__).parent / "libraries"])


def test_channels_r_of_a_color3_constant_reads_0_9_after_upgrade(stdlib):
    body = ('<constant name="c" type="color3"><input name="value" type="color3" value="0.9, 0.5, 0.1" />'
            '</constant><multiply name="m" type="float"><input name="in1" type="float" nodename="c" channels="r" />'
            '<input name="in2" type="float" value="1" /></multiply>')
    doc = read_string(f'<?xml version="1.0"?>\n<materialx version="1.38">{body}</materialx>')
    before = pick(Evaluator(doc, stdlib).evaluate_path("c").value, "r")
    upgrade_document(doc)
    result = Evaluator(doc, stdlib).evaluate_path("m")
    assert before == 0.9 and result.type == "float" and math.isclose(result.value, 0.9)
    assert doc.child("swizzle").tag == "extract"


def expected_before(graph: Element, evaluator: Evaluator, out_name: str):
    """An output's value in the 1.38 document: the upstream value (channel-free, so the evaluator computes it),
    with the channels applied by hand."""
    out = graph.child(out_name)
    if out.get("channels"):
        return pick(evaluator.evaluate_path(f"NG/{out.get('nodename')}").value, out.get("channels"))
    node = graph.child(out.get("nodename"))
    if node.tag == "swizzle":
        source = node.input("in")
        value = (evaluator.evaluate_path(f"NG/{source.get('nodename')}").value if source.get("nodename")
                 else parse_value(source.type, source.get("value")))
        return pick(value, node.input("channels").get("value"))
    # a node whose input reads channels: the test document's only one is multiply(x, 1)
    port = next(p for p in node.inputs() if p.get("channels"))
    return pick(evaluator.evaluate_path(f"NG/{port.get('nodename')}").value, port.get("channels"))


def test_channels_and_swizzles_keep_their_values_through_the_upgrade(stdlib):
    path = UPGRADE / "channels_eval_138.mtlx"
    old = read_file(path)
    graph = old.child("NG")
    names = [o.name for o in graph.outputs()]
    before = {n: expected_before(graph, Evaluator(old, stdlib), n) for n in names}
    new = read_file(path)
    upgrade_document(new)
    assert not any("channels" in el.attrs for el in new.walk())
    assert not any(el.tag == "swizzle" for el in new.walk())
    after = {n: Evaluator(new, stdlib).evaluate_path(f"NG/{n}").value for n in names}
    assert all(close(after[n], before[n]) for n in names), (before, after)
    assert math.isclose(after["out_r"], 0.9) and close(after["out_bgr"], (0.1, 0.5, 0.9))


# -- what the issues and the model say ---------------------------------------------------------------------------
def test_issues_are_info_records_naming_the_changed_element():
    path = UPGRADE / "material_136.mtlx"
    _, issues = upgraded(path)
    assert issues and all(i.severity is Severity.INFO and i.code == "upgrade" for i in issues)
    assert all(i.file == str(path) and i.line for i in issues)
    material = next(i for i in issues if "<material> 'M_plastic'" in i.message)
    assert material.message.startswith("1.37 <material> 'M_plastic' with <shaderref> 'SR_plastic' became shader "
                                       "node <plastic> 'SR_plastic'")
    assert material.message.endswith("and <surfacematerial> 'M_plastic'")
    assert material.name_path == "M_plastic" and material.line == line_of(path, '<material name="M_plastic"')
    assert issues[-1].message == "version 1.36 became 1.39" and issues[-1].line == 2
    steps = [i.message.split(" ", 1)[0] for i in issues[:-1]]
    assert steps == sorted(steps), "rules run in version order"


def line_of(path: Path, text: str) -> int:
    return next(n for n, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def test_new_elements_carry_the_line_they_came_from_and_old_ones_keep_theirs():
    path = UPGRADE / "material_136.mtlx"
    doc, _ = upgraded(path)
    assert doc.child("SR_plastic").line == line_of(path, '<shaderref name="SR_plastic"')
    assert doc.child("M_plastic").line == line_of(path, '<material name="M_plastic"')
    assert doc.child("SR_plastic").input("color").line == line_of(path, '<bindinput name="color"')
    graph = doc.child("NG_tex")
    assert graph.child("pick").line == line_of(path, '<compare name="pick"')
    assert graph.child("pick").input("value2").line == line_of(path, '<parameter name="cutoff"')
    assert graph.child("swizzle").line == line_of(path, '<output name="out_red"')
    assert doc.child("swizzle").line == line_of(path, '<bindinput name="base" ')


def test_upgraded_elements_have_the_right_model_classes():
    doc, _ = upgraded(UPGRADE / "material_136.mtlx")
    assert isinstance(doc.child("M_plastic"), Node) and isinstance(doc.child("SR_plastic"), Node)
    assert all(isinstance(p, Input) for p in doc.child("SR_plastic").inputs())
    assert doc.child("SR_plastic").tokens()[0].name == "udim"
    assert not [el for el in doc.walk() if el.tag in ("parameter", "material", "shaderref", "bindinput")]
    assert doc.child("ND_plastic").input("ior").get("uniform") == "true"
    assert doc.child("notes").attrs == {"name": "notes", "contains": "NG_tex", "width": "12"}


def test_comments_inside_a_material_move_to_its_nodes():
    doc, _ = upgraded(UPGRADE / "material_136.mtlx")
    assert [c.text.strip() for c in doc.child("M_plastic").children if isinstance(c, Comment)] == ["the shader"]
    text = to_string(doc)
    assert "<!-- A 1.36 document" in text and read_string(text).version == "1.39"


def test_a_second_upgrade_changes_nothing():
    doc, _ = upgraded(UPGRADE / "nodes_137.mtlx")
    text = to_string(doc)
    assert upgrade_document(doc) == [] and to_string(doc) == text


# -- documents that are left alone -------------------------------------------------------------------------------
@pytest.mark.parametrize("sample", sorted(SAMPLES.glob("*.mtlx")), ids=lambda p: p.name)
def test_a_1_39_document_is_untouched(sample):
    doc = read_file(sample)
    if doc.version != "1.39":
        pytest.skip(f"{sample.name} is {doc.version}")
    assert upgrade_document(doc) == []
    assert first_difference(doc, read_file(sample)) is None


@pytest.mark.parametrize("version", [None, "1.39", "1.40", "2.0"])
def test_current_unversioned_and_future_documents_are_untouched(version):
    attr = f' version="{version}"' if version else ""
    text = f'<?xml version="1.0"?>\n<materialx{attr}>\n  <compare name="c" type="float" />\n</materialx>\n'
    doc = read_string(text)
    assert upgrade_document(doc) == [] and to_string(doc) == text


@pytest.mark.parametrize(("version", "says"), [("1.30", "no upgrade from version 1.30"), ("1.21", "no upgrade"),
                                               ("0.9", "no upgrade"), ("banana", "not a MaterialX version"),
                                               ("1.3.8", "not a MaterialX")])
def test_unsupported_versions_are_left_alone_with_a_warning(version, says):
    text = f'<materialx version="{version}">\n  <compare name="c" type="float" />\n</materialx>\n'
    doc = read_string(text)
    issues = upgrade_document(doc)
    assert [i.severity for i in issues] == [Severity.WARNING] and says in issues[0].message
    assert to_string(doc) == text


@pytest.mark.parametrize(("text", "expected"), [("1.38", (1, 38)), ("1", (1, 0)), ("1.37.2", (0, 0)),
                                                ("x.y", (0, 0)), ("", (0, 0))])
def test_document_version_reads_versions_as_materialx_does(text, expected):
    assert document_version(read_string(f'<materialx version="{text}"/>')) == expected


# -- rules beyond the oracle ---------------------------------------------------------------------------------------
def doc_138(body: str):
    return read_string(f'<?xml version="1.0"?>\n<materialx version="1.38">\n{body}\n</materialx>\n')


def test_a_value_beside_a_connection_goes():
    """MaterialX after 1.39.5 (PR 2968) keeps only the connection; 1.39.5 itself keeps both."""
    doc = doc_138('<constant name="k" type="float" /><add name="a" type="float">'
                  '<input name="in1" type="float" value="1" nodename="k" /></add>')
    issues = upgrade_document(doc)
    assert doc.child("a").input("in1").attrs == {"name": "in1", "type": "float", "nodename": "k"}
    assert any("value \"1\" removed" in i.message for i in issues)


def test_channels_of_a_value_interface_input_use_its_type():
    """MaterialX guesses color3 for "zx" read from a vector3 interface input, and so wires separate3 outputs outz
    and outx of a color3; the interface input's own type gives outputs that exist."""
    doc = doc_138('<nodegraph name="NG"><input name="p" type="vector3" value="1, 2, 3" />'
                  '<add name="a" type="vector2"><input name="in1" type="vector2" interfacename="p" channels="zx" />'
                  '</add><output name="out" type="vector2" nodename="a" /></nodegraph>')
    upgrade_document(doc)
    graph = doc.child("NG")
    assert graph.child("separate").input("in").type == "vector3"
    assert [p.get("output") for p in graph.child("swizzle").inputs()] == ["outz", "outx"]


def test_channels_on_a_nodegraph_input_get_their_swizzle_around_the_graph(stdlib):
    """The input reads ``top`` in the document; MaterialX places the swizzle inside NG, where ``top`` is unknown."""
    doc = doc_138('<constant name="top" type="color3"><input name="value" type="color3" value="1, 2, 3" />'
                  '</constant><nodegraph name="NG"><input name="i" type="float" nodename="top" channels="b" />'
                  '<output name="o" type="float" interfacename="i" /></nodegraph>')
    upgrade_document(doc)
    extract = doc.child("swizzle")
    assert [c.name for c in doc.elements()] == ["top", "swizzle", "NG"]
    assert extract.tag == "extract" and extract.input("in").get("nodename") == "top"
    assert doc.child("NG").input("i").attrs == {"name": "i", "type": "float", "nodename": "swizzle"}
    assert Evaluator(doc, stdlib).evaluate_path("NG/o").value == 3.0


@pytest.mark.slow  # scale
def test_thousands_of_channels_in_one_graph():
    """Generated names and placement stay right at scale (and the upgrade stays linear: about a second)."""
    count = 3000
    body = "".join(f'<add name="n{i}" type="float"><input name="in1" type="float" nodename="c" channels="g" />'
                   f'<input name="in2" type="color2" value="0, 1" /></add>' for i in range(count))
    doc = read_string(f'<materialx version="1.37"><constant name="c" type="color3" />{body}</materialx>')
    issues = upgrade_document(doc, Library())
    assert len(issues) == 3 * count + 1
    names = [c.name for c in doc.elements()]
    assert names[:5] == ["c", "swizzle", "n0", "swizzle2", "n1"] and names[-2:] == [f"swizzle{count}", f"n{count - 1}"]
    assert doc.child(f"n{count - 1}").input("in1").get("nodename") == f"swizzle{count}"


def test_a_shaderref_without_a_local_nodedef_is_typed_from_the_library(library):
    doc = read_string('<materialx version="1.37"><material name="M">'
                      '<shaderref name="SR" nodedef="ND_standard_surface_surfaceshader" />'
                      '<shaderref name="D" node="displacement" type="displacementshader" /></material></materialx>')
    upgrade_document(doc, library)
    assert (doc.child("SR").tag, doc.child("SR").type) == ("standard_surface", "surfaceshader")
    assert (doc.child("D").tag, doc.child("D").type) == ("displacement", "displacementshader")
    material = doc.child("M")
    assert [(p.name, p.get("nodename")) for p in material.inputs()] == [("surfaceshader", "SR"),
                                                                        ("displacementshader", "D")]


def test_an_unknown_shader_category_warns_and_a_material_without_shaderrefs_is_removed_with_a_warning():
    doc = read_string('<materialx version="1.37"><material name="M"><shaderref name="SR" nodedef="ND_nope" />'
                      '</material><material name="E" /></materialx>')
    issues = upgrade_document(doc, Library())
    warnings = [i.message for i in issues if i.severity is Severity.WARNING]
    assert len(warnings) == 2 and "ND_nope" in warnings[0] and "'E' has no <shaderref>" in warnings[1]
    assert doc.child("E") is None and doc.child("SR").tag == "standard_surface"


def test_included_documents_are_not_upgraded(tmp_path):
    (tmp_path / "lib.mtlx").write_text('<materialx version="1.37"><nodedef name="ND_x" node="x" type="float" />'
                                       "</materialx>")
    (tmp_path / "top.mtlx").write_text('<materialx version="1.38" xmlns:xi="http://www.w3.org/2001/XInclude">'
                                       '<xi:include href="lib.mtlx" /></materialx>')
    doc = read_file(tmp_path / "top.mtlx")
    upgrade_document(doc)
    assert doc.version == "1.39" and doc.included[0][1].version == "1.37"


# -- the corpus --------------------------------------------------------------------------------------------------
def test_every_corpus_document_upgrades_and_1_39_ones_are_unchanged():
    require_corpus()
    changed = 0
    for path in corpus_files():
        doc = read_file(path)
        version = doc.version
        issues = upgrade_document(doc, Library())
        assert all(i.code == "upgrade" for i in issues), path
        if version == "1.39":
            assert issues == [] and first_difference(doc, read_file(path)) is None, path
        else:
            changed += 1
            assert doc.version == "1.39" and all(i.severity is Severity.INFO for i in issues), path
            read_string(to_string(doc), filename=str(path))  # what we write reads back
    assert changed >= 5


def robustness_files() -> list[Path]:
    return sorted(DATA.rglob("*.mtlx")) + sorted(SAMPLES.glob("*.mtlx")) + corpus_files()


@pytest.mark.slow  # every document under every older version
def test_any_document_read_as_any_older_version_upgrades_without_an_exception():
    """Every readable test, hostile, sample and corpus document, relabelled as each older version, runs every rule
    from there on content it was never written for: nothing raises, and what we write reads back."""
    runs = 0
    for path in robustness_files():
        try:
            read_file(path)
        except MtlxError:
            continue  # unreadable on purpose (hostile, invalid): the reader's business
        for version in ("1.22", "1.36", "1.37", "1.38"):
            doc = read_file(path)
            doc.set("version", version)
            upgrade_document(doc, Library())
            assert doc.version == "1.39"
            read_string(to_string(doc), filename=str(path))
            runs += 1
    assert runs > 100


# -- the command line -------------------------------------------------------------------------------------------
def test_cli_upgrade_writes_the_document_and_lists_changes_on_stderr(tmp_path, capsys):
    out = tmp_path / "out.mtlx"
    path = UPGRADE / "nodes_138.mtlx"
    assert cli.main(["upgrade", str(path), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert captured.out == "" and lines
    assert all(line.startswith(f"{path}:") and ": info: " in line for line in lines)
    assert f"{path}:2: info: version 1.38 became 1.39" in lines
    assert any(line.endswith("(NG/a1/in1)") for line in lines)
    doc, _ = upgraded(path)
    assert out.read_text(encoding="utf-8") == to_string(doc)


def test_cli_upgrade_to_stdout(capsys):
    assert cli.main(["upgrade", str(UPGRADE / "nodes_137.mtlx"), "-o", "-"]) == 0
    captured = capsys.readouterr()
    assert read_string(captured.out).version == "1.39" and "info:" not in captured.out


def test_cli_upgrade_of_a_1_39_file_is_a_lossless_rewrite(capsys):
    sample = SAMPLES / "nested_seed.mtlx"
    assert cli.main(["upgrade", str(sample), "-o", "-"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == to_string(read_file(sample))


@pytest.mark.parametrize("target", ["missing.mtlx", "tests"])
def test_cli_upgrade_of_an_unreadable_file_exits_2(target, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    assert cli.main(["upgrade", target, "-o", "-"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith(f"{target}: error: ")


def test_cli_upgrade_without_an_output_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["upgrade", str(UPGRADE / "nodes_138.mtlx")])
    assert exc.value.code == 2


def test_cli_upgrade_of_malformed_xml_exits_1_like_format(tmp_path):
    bad = tmp_path / "bad.mtlx"
    bad.write_text('<materialx version="1.38"><add name="a"</materialx>')
    proc = subprocess.run([sys.executable, "-m", "mtlx_core", "upgrade", str(bad), "-o", str(tmp_path / "o")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr and proc.stderr.startswith(f"{bad}:")
    assert not (tmp_path / "o").exists()
