"""Hostile and broken documents through Blender: ``import_materialx`` and ``bpy.ops.import_scene.materialx``.

For every file in tests/data/hostile/ and tests/data/invalid/ and for generated documents (cycles, dangling
references, type mismatches, unknown categories, duplicate names, absurd numbers, huge values, deep nesting, a
~100 MB document): a refused file gives ``FILE:LINE: error: ...`` messages, no traceback, and leaves bpy.data
exactly as it was; an accepted one imports; either way Blender still renders afterwards.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, bridge, reset_blender

pytestmark = pytest.mark.bpy
DATA = ROOT / "tests" / "data"
HOSTILE = DATA / "hostile"
INVALID = DATA / "invalid"
ISSUE_RE = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<severity>error|warning|info): (?P<message>.+)$", re.S)
# Depth of the nested-graph import run in CI (5,000 levels take ~100 s in Blender; see the report in the PR).
CI_DEPTH = 500

# What each file in tests/data/hostile/ must give: ("refused", line or None for any, text in the first error)
# or ("imported", line of the first warning or None, text in it). A new hostile file must be classified here.
HOSTILE_EXPECTED: dict[str, tuple[str, int | None, str | None]] = {
    "billion_laughs.mtlx": ("refused", 3, "<!DOCTYPE"),
    "billion_laughs_utf16.mtlx": ("refused", 3, "<!DOCTYPE"),
    "dtd_utf7.mtlx": ("refused", 3, "<!DOCTYPE"),
    "duplicate_names.mtlx": ("refused", 9, "duplicate name 'mul'"),
    "empty.mtlx": ("refused", 1, "Document is empty"),
    "external_dtd.mtlx": ("refused", 3, "<!DOCTYPE"),
    "include_absolute.mtlx": ("refused", 4, "outside the document's folder"),
    "include_escape.mtlx": ("refused", 5, "outside the document's folder"),
    "include_file_url.mtlx": ("refused", 4, "is a URL"),
    "include_long_name.mtlx": ("refused", 4, "not found"),
    "include_url.mtlx": ("refused", 4, "is a URL"),
    "latin1_declared.mtlx": ("imported", None, None),
    "non_utf8.mtlx": ("refused", 4, "Invalid bytes in character encoding"),
    "not_materialx.mtlx": ("refused", 3, "root element is <foo>"),
    "nul_byte.mtlx": ("refused", 3, "malformed XML"),
    "quadratic_blowup.mtlx": ("refused", 4, "<!DOCTYPE"),
    "seed_typo.mtlx": ("refused", 16, "is a space missing?"),
    "truncated.mtlx": ("refused", 6, "malformed XML"),
    "two_roots.mtlx": ("refused", 5, "Extra content"),
    "undefined_entity.mtlx": ("refused", 5, "Entity 'xxe' not defined"),
    "unescaped_lt.mtlx": ("imported", 6, "unescaped '<'"),
    "unknown_encoding.mtlx": ("refused", 1, "unsupported character encoding"),
    "whitespace_only.mtlx": ("refused", 4, "Start tag expected"),
    "xxe_file.mtlx": ("refused", 4, "<!DOCTYPE"),
    "xxe_parameter_entity.mtlx": ("refused", 3, "<!DOCTYPE"),
    "xxe_text.mtlx": ("refused", 3, "<!DOCTYPE"),
    "xxe_text_utf16.mtlx": ("refused", 3, "<!DOCTYPE"),
    # Found by fuzzing (tests/fuzz), fixed since.
    "fuzz_mixed_content.mtlx": ("imported", None, None),
    "fuzz_utf7_lone_surrogate.mtlx": ("refused", None, "Invalid bytes"),
}
# Found by fuzzing and still crashing the reader: kept in tests/fuzz/reproducers/ until fixed (every file in
# tests/data/hostile/ also runs through the CLI tests, unmarked), then moved here.
PENDING = ROOT / "tests" / "fuzz" / "reproducers"
PENDING_EXPECTED: dict = {}  # reproducers of bugs not fixed yet, with their xfail marks


# -- generated documents ---------------------------------------------------------------------------------------
HEAD = '<?xml version="1.0"?>\n<materialx version="1.39">\n'
TAIL = "</materialx>\n"


def _graph(body: str, name: str = "G") -> str:
    return HEAD + f'  <nodegraph name="{name}">\n' + textwrap.indent(textwrap.dedent(body).strip("\n"), "    ") + \
        "\n  </nodegraph>\n" + TAIL


def _one_value(value: str, mtype: str = "float") -> str:
    """A graph whose line 5 holds `value` on an input of an add node."""
    return _graph(f"""
        <add name="n" type="{mtype}">
          <input name="in1" type="{mtype}" value="{value}" />
        </add>
        <output name="out" type="{mtype}" nodename="n" />""")


def deep_document(depth: int) -> str:
    """`depth` nested nodegraphs; each adds 0.0001 to what its child passes up: g0/out = 0.5 + depth * 1e-4."""
    head, tail = [], []
    for i in range(depth):
        source = 'value="0.5"' if i == 0 else 'interfacename="in"'
        head.append(f'<nodegraph name="g{i}">\n<input name="in" type="float" {source} />')
        reads = ('interfacename="in"' if i == depth - 1 else f'nodegraph="g{i + 1}" output="out"')
        tail.append(f'<add name="a" type="float">\n<input name="in1" type="float" {reads} />\n'
                    '<input name="in2" type="float" value="0.0001" />\n</add>\n'
                    '<output name="out" type="float" nodename="a" />\n</nodegraph>')
    return HEAD + "\n".join(head) + "\n" + "\n".join(reversed(tail)) + "\n" + TAIL


# name -> (text, outcome, line, text in the message); outcome "refused", "imported", "message" (any issue at
# that line, error or warning, naming the text) or a check of its own (see _check).
GENERATED: dict[str, tuple] = {
    "cycle_self": (_graph("""
        <add name="n" type="float">
          <input name="in1" type="float" nodename="n" />
        </add>
        <output name="out" type="float" nodename="n" />"""), "refused", 4, "cycle"),
    "cycle_pair": (_graph("""
        <add name="a" type="float">
          <input name="in1" type="float" nodename="b" />
        </add>
        <add name="b" type="float">
          <input name="in1" type="float" nodename="a" />
        </add>
        <output name="out" type="float" nodename="a" />"""), "refused", 4, "cycle"),
    "cycle_through_nested_graph": (_graph("""
        <add name="feed" type="float">
          <input name="in1" type="float" nodegraph="child" output="out" />
        </add>
        <nodegraph name="child">
          <input name="loopIn" type="float" nodename="feed" />
          <add name="twice" type="float">
            <input name="in1" type="float" interfacename="loopIn" />
          </add>
          <output name="out" type="float" nodename="twice" />
        </nodegraph>
        <output name="out" type="float" nodename="feed" />"""), "refused", 4, "cycle"),
    "dangling_node": (_graph("""
        <add name="n" type="float">
          <input name="in1" type="float" nodename="nowhere" />
        </add>
        <output name="out" type="float" nodename="n" />"""), "refused", 5, "node 'nowhere' not found"),
    "dangling_graph_output": (_graph("""
        <nodegraph name="child">
          <constant name="c" type="float" />
          <output name="o" type="float" nodename="c" />
        </nodegraph>
        <output name="out" type="float" nodegraph="child" output="missing" />"""), "refused", 8, "missing"),
    "dangling_interface": (_graph("""
        <add name="n" type="float">
          <input name="in1" type="float" interfacename="notAnInput" />
        </add>
        <output name="out" type="float" nodename="n" />"""), "refused", 5, "notAnInput"),
    "type_mismatch": (_graph("""
        <constant name="gray" type="float" />
        <multiply name="tint" type="color3">
          <input name="in1" type="color3" nodename="gray" />
        </multiply>
        <output name="out" type="color3" nodename="tint" />"""), "refused", 6, "type mismatch"),
    "unknown_category": (_graph("""
        <frobnicate name="n" type="float">
          <input name="in" type="float" value="1" />
        </frobnicate>
        <output name="out" type="float" nodename="n" />"""), "imported", 4, "frobnicate"),
    "duplicate_graphs": (HEAD + '  <nodegraph name="G" />\n  <nodegraph name="G" />\n' + TAIL,
                         "refused", 4, "duplicate name 'G'"),
    "duplicate_graph_and_node": (_graph("""
        <nodegraph name="twin" />
        <constant name="twin" type="float" />
        <output name="out" type="float" nodename="twin" />"""), "refused", 5, "duplicate name 'twin'"),
    # A bad value is a warning naming its line (the input keeps its default) unless strict, which refuses it.
    "bad_boolean": (_one_value("maybe", "boolean").replace("<add", "<and").replace("</add", "</and"),
                    "recovered", 5, "not a boolean"),
    "unknown_type": (_one_value("1", "notatype"), "imported", 4, "notatype"),
    "many_inputs_on_unknown_node": pytest.param(_graph('<add name="n" type="float">\n' + "".join(
        f'  <input name="i{i}" type="float" value="1" />\n' for i in range(3_000)) +
        '</add>\n<output name="out" type="float" nodename="n" />'), "bounded_placeholder", 4, "inputs"),
    "huge_float_array": (_graph('<constant name="n" type="floatarray">\n  <input name="value" type="floatarray" '
                                f'value="{", ".join(["1.5"] * 1_000_000)}" />\n</constant>\n'
                                '<output name="out" type="floatarray" nodename="n" />'),
                         "imported", 4, "constant"),
    "long_names": (HEAD + "".join(
        f'  <nodegraph name="{"x" * 300}{i}">\n    <add name="{"n" * 100}{i}" type="float" />\n'
        f'    <output name="out" type="float" nodename="{"n" * 100}{i}" />\n  </nodegraph>\n' for i in range(2)) +
        TAIL, "imported", None, None),
    "nan_position": (_graph("""
        <add name="n" type="float" xpos="nan" ypos="1e308" />
        <output name="out" type="float" nodename="n" />"""), "imported", None, None),
    "nan_value": pytest.param(_one_value("nan"), "message", 5, "nan"),
    "inf_value": pytest.param(_one_value("-inf"), "message", 5, "inf"),
    "float32_overflow": pytest.param(_one_value("1e308"), "message", 5, "1e308"),
    "nan_in_color": pytest.param(_one_value("nan, 0, 1", "color3"), "message", 5, "nan"),
    "int64_on_interface": pytest.param(_graph("""
        <input name="i" type="integer" value="99999999999999999999" />
        <output name="out" type="integer" interfacename="i" />"""), "message", 4, "99999999999999999999"),
    "huge_color3": pytest.param(_one_value(", ".join(["1"] * 1_000_000), "color3"), "recovered", 5,
                                "invalid color3 value"),
    "slash_in_name": pytest.param(HEAD + textwrap.dedent("""\
          <nodegraph name="a/b">
            <constant name="top" type="float" />
            <output name="out" type="float" nodename="top" />
          </nodegraph>
          <nodegraph name="a">
            <nodegraph name="b">
              <constant name="nested" type="float" />
              <output name="out" type="float" nodename="nested" />
            </nodegraph>
            <output name="out" type="float" nodegraph="b" output="out" />
          </nodegraph>
        """) + TAIL, "both_graphs_or_refused", 3, "a/b"),
    "recursive_definition": pytest.param(HEAD + textwrap.dedent("""\
          <nodedef name="ND_loop" node="loop">
            <output name="out" type="float" />
          </nodedef>
          <nodegraph name="NG_loop" nodedef="ND_loop">
            <loop name="again" type="float" />
            <output name="out" type="float" nodename="again" />
          </nodegraph>
          <nodegraph name="G">
            <loop name="x" type="float" />
            <output name="out" type="float" nodename="x" />
          </nodegraph>
        """) + TAIL, "recursion_named", None, "ND_loop"),
    "deep_unknown_elements": (HEAD + "<foo>" * 3000 + "</foo>" * 3000 + "\n" + TAIL, "refused", 3, "<foo>"),
}


# -- helpers ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def generated_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("hostile_generated")


def _snapshot() -> dict[str, list[str]]:
    import bpy

    out = {}
    for attr in dir(bpy.data):
        coll = getattr(bpy.data, attr, None)
        if isinstance(coll, bpy.types.bpy_prop_collection):
            out[attr] = sorted(coll.keys())
    return out


def _assert_located(messages: list[str], path: Path) -> None:
    """Every message names the file (or the included file at fault), and a line when it has one:
    FILE:LINE: severity: MESSAGE."""
    for message in messages:
        match = ISSUE_RE.match(message)
        if match and not message.startswith(str(path)):
            assert Path(match.group("file")).is_file(), message[:300]  # an included document
            continue
        assert message.startswith(str(path)), message[:300]
        assert match or re.match(rf"^{re.escape(str(path))}: (error|warning): ", message), message[:300]


def _assert_build_warnings(messages: list[str], path: Path) -> None:
    """Read, validation and plan warnings are located; the builder's own say 'TREE-OR-NODE: message' (they have
    no line yet) and are one line each."""
    for message in messages:
        if not message.startswith(str(path)):
            assert "\n" not in message and "Traceback" not in message and re.match(r"^[^:]+: \S", message), \
                message[:300]


def _line_of(message: str) -> int | None:
    match = ISSUE_RE.match(message)
    return int(match.group("line")) if match else None


def _render_still_works() -> None:
    """Blender is usable: a fresh emission material renders its exact colour."""
    import bpy
    from mtlx_bridge.addon.tools.render import emission_material, render, setup_recipe_scene

    mat, emission = emission_material("hostile probe")
    emission.inputs["Color"].default_value = (0.25, 0.5, 0.75, 1.0)
    try:
        pixel = render(setup_recipe_scene(mat, size=4)).pixel(1, 1)
    finally:
        bpy.data.materials.remove(mat)
    assert pixel[:3] == pytest.approx((0.25, 0.5, 0.75), abs=1e-5)


def _run_operator(path: Path) -> tuple[set[str] | None, str]:
    """The operator's result set, or None when it raised (an ERROR report raises RuntimeError from Python),
    and the text it reported."""
    import bpy

    try:
        return bpy.ops.import_scene.materialx(filepath=str(path)), ""
    except RuntimeError as exc:
        return None, str(exc)


def _check(path: Path, outcome: str, line: int | None, text: str | None, capfd) -> None:
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    before = _snapshot()
    report, result = import_materialx(str(path))
    _assert_located(report.errors, path)
    _assert_build_warnings(report.warnings, path)
    messages = report.errors + report.warnings
    if outcome in ("refused", "short_refusal"):
        assert result is None, f"imported although it should be refused: {report.warnings[:3]}"
        assert report.errors, "refused without a message"
        assert text in report.errors[0], report.errors[0][:300]
        assert line is None or _line_of(report.errors[0]) == line, report.errors[0][:300]
        if outcome == "short_refusal":
            assert all(len(m) < 500 for m in report.errors), f"a {max(map(len, report.errors))}-character message"
        assert _snapshot() == before, "a refused file changed bpy.data"
    elif outcome == "recovered":
        assert result is not None, report.errors[:3]
        hit = [m for m in report.warnings if text in m]
        assert hit and _line_of(hit[0]) == line, report.warnings[:3]
        assert all(len(m) < 500 for m in messages), f"a {max(map(len, messages))}-character message"
        from mtlx_bridge.addon.context import ImportOptions

        reset_blender()
        strict, refused = import_materialx(str(path), ImportOptions(strict=True))
        assert refused is None and any(text in m and _line_of(m) == line for m in strict.errors), strict.errors[:3]
        assert all(len(m) < 500 for m in strict.errors)
        assert _snapshot() == before, "a refused file changed bpy.data"
    elif outcome == "imported":
        assert result is not None, report.errors[:3]
        if line is not None:
            hit = [m for m in report.warnings if text in m]
            assert hit and _line_of(hit[0]) == line, report.warnings[:3]
    elif outcome == "message":
        hit = [m for m in messages if text in m and (line is None or _line_of(m) == line)]
        assert hit, f"no message at line {line} naming {text!r}: {messages[:3]}"
        if result is None:
            assert _snapshot() == before
    elif outcome == "recursion_named":
        hit = [m for m in messages if text in m and re.search(r"itself|recursi", m)]
        assert hit, f"no message says {text} is recursive: {messages[:3]}"
    elif outcome == "both_graphs_or_refused":
        if result is None:
            assert any(text in m and _line_of(m) == line for m in report.errors), report.errors[:3]
        else:
            import bpy

            holders = {n.name for g in bpy.data.node_groups for n in g.nodes}
            assert {"top", "nested"} <= holders, f"a graph was lost; nodes built: {sorted(holders)}"
    elif outcome == "bounded_placeholder":
        assert result is not None, report.errors[:3]
        import bpy

        sockets = max(len([i for i in g.interface.items_tree if getattr(i, "in_out", "") == "INPUT"])
                      for g in bpy.data.node_groups if g.name.startswith("mx/unsup"))
        assert sockets <= 256, f"a placeholder with {sockets} input sockets"
        assert any(text in m and _line_of(m) == line for m in report.warnings), report.warnings[:3]
    # The operator: refused files raise with the first error in the message, accepted ones finish.
    reset_blender()
    before = _snapshot()
    finished, said = _run_operator(path)
    if result is None:
        assert finished is None or finished == {"CANCELLED"}
        assert "not imported" in said and report.errors[0][:200] in said, said[:500]
        assert _snapshot() == before, "the operator changed bpy.data for a refused file"
    else:
        assert finished == {"FINISHED"}, said[:500]
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err, (out + err)[-3000:]
    _render_still_works()


# -- the tests -------------------------------------------------------------------------------------------------
def test_every_hostile_file_is_classified():
    on_disk = {p.name for p in HOSTILE.glob("*.mtlx")}
    assert on_disk == set(HOSTILE_EXPECTED), f"classify these in HOSTILE_EXPECTED: {on_disk ^ set(HOSTILE_EXPECTED)}"
    assert {p.name for p in PENDING.glob("*.mtlx")} == set(PENDING_EXPECTED)


def _hostile_params() -> list:
    params = []
    for folder, table in ((HOSTILE, HOSTILE_EXPECTED), (PENDING, PENDING_EXPECTED)):
        for name, spec in sorted(table.items()):
            if hasattr(spec, "marks"):
                params.append(pytest.param(folder / name, *spec.values, marks=spec.marks, id=name))
            else:
                params.append(pytest.param(folder / name, *spec, id=name))
    return params


@pytest.mark.parametrize(("path", "outcome", "line", "needle"), _hostile_params())
def test_hostile_file(addon, path, outcome, line, needle, capfd):
    _check(path, outcome, line, needle, capfd)


@pytest.mark.parametrize("path", sorted(INVALID.glob("*.mtlx")), ids=lambda p: p.name)
def test_invalid_file(addon, path, capfd):
    """The validator's test documents: each is refused with located errors or imported, never a traceback."""
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    report, result = import_materialx(str(path))
    if result is None:
        first = report.errors[0]
        _check(path, "refused", _line_of(first), first.split(": error: ", 1)[1][:40], capfd)
    else:
        _check(path, "imported", None, None, capfd)


@pytest.mark.parametrize("name", ["cycle_a.mtlx", "self_include.mtlx", "broken_child.mtlx", "missing.mtlx",
                                  "no_href.mtlx"])
def test_bad_include(addon, name, capfd):
    """Include cycles, a broken or missing included file: refused, located in the file at fault."""
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    path = DATA / "include" / name
    report, result = import_materialx(str(path))
    assert result is None and report.errors
    first = report.errors[0]
    _check(path, "refused", _line_of(first), first.split(": error: ", 1)[1][:30], capfd)


def _generated_params() -> list:
    params = []
    for name, spec in GENERATED.items():
        if hasattr(spec, "marks"):  # a pytest.param (itself a named tuple)
            params.append(pytest.param(name, *spec.values, marks=spec.marks, id=name))
        else:
            params.append(pytest.param(name, *spec, id=name))
    return params


@pytest.mark.parametrize(("name", "text", "outcome", "line", "needle"), _generated_params())
def test_generated(addon, generated_dir, name, text, outcome, line, needle, capfd):
    path = generated_dir / f"{name}.mtlx"
    path.write_text(text, encoding="utf-8")
    _check(path, outcome, line, needle, capfd)


def test_long_names_stay_distinct(addon, generated_dir, capfd):
    """Blender cuts ID names at 255 and node names at 63 characters: two graphs sharing a 300-character prefix
    still become two groups, each with its own node."""
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    path = generated_dir / "long_names.mtlx"
    path.write_text(GENERATED["long_names"][0])
    reset_blender()
    report, result = import_materialx(str(path))
    assert result is not None, report.errors
    groups = [result.groups[k] for k in result.groups if k.startswith("x")]
    assert len(groups) == 2 and groups[0] != groups[1]
    paths = sorted(n["mtlx_name_path"] for g in groups for n in g.nodes if "mtlx_name_path" in n)
    assert paths == [f"{'x' * 300}{i}/{'n' * 100}{i}" for i in range(2)]


def test_deep_nesting_reads_and_validates_at_5000_levels():
    """The core half of 5,000-level nesting, in full: read (expat past libxml2's 2,048) and validate."""
    bridge()
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_string
    from mtlx_bridge.mtlx_core.validate import validate_document

    doc = read_string(deep_document(5000))
    innermost = doc.descendant("/".join(f"g{i}" for i in range(5000)))
    assert innermost is not None and innermost.depth == 5000
    assert [i for i in validate_document(doc, load_library()) if i.severity == "error"] == []


def _nesting_warnings(report) -> list[str]:
    return [w for w in report.warnings if "levels of groups" in w]


def test_deep_nesting_imports_and_renders(addon, generated_dir, capfd):
    """CI_DEPTH nested groups through the importer and the operator; the render is the evaluated value.

    Where this Blender's Cycles evaluates fewer levels (compat.max_group_nesting: 101 on 5.3), the import is still
    whole and says so in a warning, and a document nested exactly that deep renders its evaluated value."""
    import bpy
    from mtlx_bridge.addon.blender import compat
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output

    limit = compat.max_group_nesting()
    path = generated_dir / f"deep{CI_DEPTH}.mtlx"
    path.write_text(deep_document(CI_DEPTH))
    reset_blender()
    report, result = import_materialx(str(path))
    assert result is not None, report.errors[:3]
    assert report.max_depth == CI_DEPTH
    group = result.groups["g0"]
    for _ in range(CI_DEPTH - 1):
        group = next(n.node_tree for n in group.nodes if n.bl_idname == "ShaderNodeGroup")
    assert group["mtlx_name_path"] == "/".join(f"g{i}" for i in range(CI_DEPTH))
    pixel = render_group_output(result.groups["g0"], "out", size=4).pixel(1, 1)
    if limit is None or limit >= CI_DEPTH:
        assert _nesting_warnings(report) == []
        assert pixel[0] == pytest.approx(0.5 + CI_DEPTH * 1e-4, abs=1e-4)
    else:
        assert _nesting_warnings(report) == [
            f"node group 'g0' nests {CI_DEPTH} levels of groups; Cycles in this Blender "
            f"({'.'.join(map(str, compat.version()))}) evaluates at most {limit} and renders the deeper levels "
            "as 0 (the groups are all built and export back whole)"]
        # The limit is Blender's and measured: were this right, compat.max_group_nesting would be stale.
        assert pixel[0] != pytest.approx(0.5 + CI_DEPTH * 1e-4, abs=1e-4)
        at_limit = generated_dir / f"deep{limit}.mtlx"
        at_limit.write_text(deep_document(limit))
        reset_blender()
        report, result = import_materialx(str(at_limit))
        assert result is not None and _nesting_warnings(report) == []
        pixel = render_group_output(result.groups["g0"], "out", size=4).pixel(1, 1)
        assert pixel[0] == pytest.approx(0.5 + limit * 1e-4, abs=1e-4)
    reset_blender()
    assert bpy.ops.import_scene.materialx(filepath=str(path)) == {"FINISHED"}
    assert len([g for g in bpy.data.node_groups if g.name.startswith("g0")]) == CI_DEPTH
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err


# -- a ~100 MB document, in a subprocess so that its memory is measured alone ----------------------------------
_BIG_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time
    sys.path.insert(0, sys.argv[1])
    from tests.bpy.harness import bridge
    from tests.bpy.test_hostile_import import write_big_document
    bridge()
    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.library import load_library

    path, megabytes = sys.argv[2], float(sys.argv[3])
    error_line = write_big_document(path, megabytes)
    load_library()  # loaded (and cached) before measuring: the library is not the document's memory
    names = {c: sorted(getattr(bpy.data, c).keys()) for c in ("node_groups", "materials", "images", "texts")}
    # Growth = the peak during the import minus the memory in use just before (not the earlier peak, which the
    # library load may have set higher: ru_maxrss alone would under-report).
    try:
        with open("/proc/self/statm") as fh:
            rss0 = int(fh.read().split()[1]) * resource.getpagesize() / 1024
    except OSError:
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    report, result = import_materialx(path)
    seconds = time.perf_counter() - start
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    after = {c: sorted(getattr(bpy.data, c).keys()) for c in names}
    print(json.dumps({"bytes": __import__("os").path.getsize(path), "seconds": seconds,
                      "rss_growth_mb": (rss1 - rss0) / 1024, "error_line": error_line, "errors": report.errors[:3],
                      "n_errors": len(report.errors), "imported": result is not None, "unchanged": names == after}))
""")


def write_big_document(path: str, megabytes: float) -> int:
    """A document of about `megabytes` MB: chains of 20 nodes in many graphs, and one dangling reference in the
    last graph. Returns the line of that reference."""
    target = int(megabytes * 1024 * 1024)
    written = line = 0
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(HEAD)
        line = HEAD.count("\n")
        index = 0
        while written < target:
            chunk = [f'  <nodegraph name="g{index}">', '    <input name="in" type="float" value="0.5" />']
            previous = None
            for j in range(20):
                source = 'interfacename="in"' if previous is None else f'nodename="{previous}"'
                category = "multiply" if j % 2 else "add"
                chunk += [f'    <{category} name="n{j}" type="float">',
                          f'      <input name="in1" type="float" {source} />',
                          f'      <input name="in2" type="float" value="{j * 0.25}" />', f"    </{category}>"]
                previous = f"n{j}"
            chunk += [f'    <output name="out" type="float" nodename="{previous}" />', "  </nodegraph>"]
            text = "\n".join(chunk) + "\n"
            fh.write(text)
            written += len(text)
            line += len(chunk)
            index += 1
        fh.write('  <nodegraph name="last">\n    <add name="bad" type="float">\n'
                 '      <input name="in1" type="float" nodename="nowhere" />\n    </add>\n  </nodegraph>\n' + TAIL)
    return line + 3


# Sizes of the big-document runs; MTLX_BIG_DOCUMENT_MB="10" skips the 100 MB one on a small machine (it needs
# about 4 GB of memory and a minute and a half).
BIG_SIZES = tuple(int(x) for x in os.environ.get("MTLX_BIG_DOCUMENT_MB", "10,100").split(","))


@pytest.fixture(scope="module")
def big_runs(tmp_path_factory) -> dict[int, dict]:
    folder = tmp_path_factory.mktemp("big")
    runs = {}
    for megabytes in BIG_SIZES:
        proc = subprocess.run([sys.executable, "-c", _BIG_SCRIPT, str(ROOT), str(folder / f"big{megabytes}.mtlx"),
                               str(megabytes)], capture_output=True, text=True, timeout=900, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[megabytes] = json.loads(proc.stdout.strip().splitlines()[-1])
        (folder / f"big{megabytes}.mtlx").unlink()
    # Printed for the record, never asserted: time from 10 MB to 100 MB, and memory per byte.
    print("\nbig documents:", json.dumps({mb: {k: r[k] for k in ("bytes", "seconds", "rss_growth_mb")}
                                          for mb, r in runs.items()}))
    return runs


@pytest.mark.parametrize("megabytes", BIG_SIZES)
def test_big_document_is_refused_with_its_line_in_bounded_memory(big_runs, megabytes):
    run = big_runs[megabytes]
    assert not run["imported"] and run["unchanged"]
    assert run["n_errors"] == 1
    assert re.match(rf"^.+big{megabytes}\.mtlx:{run['error_line']}: error: node 'nowhere' not found",
                    run["errors"][0]), run["errors"]
    # A gross bound only: linear memory (measured about 36x the file: lxml's tree and the model, at once).
    assert run["rss_growth_mb"] * 2**20 < 64 * run["bytes"], run
