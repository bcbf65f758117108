"""flatten_document: nested nodegraphs (and, on request, functional ones) become one flat graph per top-level graph.

Documents: samples/*.mtlx plus tests/data/flatten/*.mtlx (edge cases, definitions). Oracle tests ask PyMaterialX
1.39.5, which is a fair judge of flat documents only (see ../shared/FACTS.md).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from mtlx_core.errors import MtlxEvalError, MtlxReferenceError
from mtlx_core.flatten import flatten_document
from mtlx_core.model import Document, NodeGraph, first_difference
from mtlx_core.read import read_file, read_string
from mtlx_core.resolve import resolved_filename
from mtlx_core.write import to_string
from tests.conftest import DATA, ROOT, SAMPLES, corpus_files, require_corpus

FLATTEN_DATA = DATA / "flatten"
RECURSIVE = FLATTEN_DATA / "recursive_definition.mtlx"
DOCUMENTS = sorted(SAMPLES.glob("*.mtlx")) + sorted(p for p in FLATTEN_DATA.glob("*.mtlx") if p != RECURSIVE)
DOC_IDS = [p.relative_to(ROOT).as_posix() for p in DOCUMENTS]
DEEP_LEVELS = 5000


def _nested_graphs(doc: Document) -> list[str]:
    return [el.name_path for el in doc.walk() if isinstance(el, NodeGraph) and isinstance(el.parent, NodeGraph)]


def _graph(doc: Document, name: str) -> NodeGraph:
    graph = doc.child(name)
    assert isinstance(graph, NodeGraph), name
    return graph


def _conn(doc: Document, path: str) -> dict[str, str]:
    """The connection and value attributes of a port, by name path."""
    port = doc.descendant(path)
    assert port is not None, f"{path} is missing"
    return {k: v for k, v in port.attrs.items() if k in ("nodename", "nodegraph", "output", "interfacename", "value")}


def _expected_names(doc: Document) -> dict[str, str]:
    """The naming rule, written independently: name path of every hoisted element -> its name after flattening.
    A top-level graph's own child names are reserved; nested elements take their path below it joined with "__",
    in document order, and a taken name gets the first free suffix _2, _3, ..."""
    names: dict[str, str] = {}
    for top in doc.nodegraphs():
        used = {c.name for c in top.elements() if not isinstance(c, NodeGraph)}
        for el in top.walk():
            hoisted = isinstance(el.parent, NodeGraph) and el.parent is not top  # ports of nodes travel along
            if not hoisted or isinstance(el, NodeGraph) or el.tag in ("input", "output", "token"):
                continue
            base = "__".join(el.name_path.split("/")[1:])
            name, i = base, 2
            while name in used:
                name, i = f"{base}_{i}", i + 1
            used.add(name)
            names[el.name_path] = name
    return names


@pytest.fixture(scope="module", params=[False, True], ids=["flatten", "expand-definitions"])
def expand(request) -> bool:
    return request.param


# -- structure --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", DOCUMENTS, ids=DOC_IDS)
def test_no_nested_graph_remains_and_input_is_untouched(path: Path, library, expand: bool):
    doc = read_file(path)
    before = to_string(doc)
    flat = flatten_document(doc, library, expand_definitions=expand)
    assert _nested_graphs(flat) == []
    assert [g.name for g in flat.nodegraphs()] == [g.name for g in doc.nodegraphs()]
    for graph in doc.nodegraphs():
        new = _graph(flat, graph.name)
        assert [(p.name, p.type) for p in new.inputs()] == [(p.name, p.type) for p in graph.inputs()]
        assert [(p.name, p.type) for p in new.outputs()] == [(p.name, p.type) for p in graph.outputs()]
    assert to_string(doc) == before
    assert flat is not doc


@pytest.mark.parametrize("path", DOCUMENTS, ids=DOC_IDS)
def test_flattened_reads_back_equal_and_flatten_is_idempotent(path: Path, library, expand: bool):
    flat = flatten_document(read_file(path), library, expand_definitions=expand)
    reread = read_string(to_string(flat))
    assert first_difference(reread, flat) is None
    again = flatten_document(reread, library, expand_definitions=expand)
    assert again == flat, first_difference(again, flat)


def test_hoisted_nodes_are_named_by_their_path():
    seed = flatten_document(read_file(SAMPLES / "nested_seed.mtlx"))
    assert [n.name for n in _graph(seed, "parentNG").nodes()] == ["childNG__multiplyNode"]
    three = flatten_document(read_file(SAMPLES / "nested_three_level.mtlx"))
    assert [n.name for n in _graph(three, "topNG").nodes()] == [
        "base", "midNG__leafNG__scaled", "midNG__leafNG__offset", "midNG__mixed", "final"]


def test_name_collisions_get_a_deterministic_suffix():
    flat = flatten_document(read_file(FLATTEN_DATA / "edge_cases.mtlx"))
    edge = [n.name for n in _graph(flat, "edgeNG").nodes()]
    # The top-level graph's own names are reserved first; hoisted names are handed out in document order.
    assert edge[:2] == ["childNG__multiplyNode", "childNG__multiplyNode_2"]
    assert _conn(flat, "edgeNG/gainOut") == {"nodename": "childNG__multiplyNode_2"}
    assert [n.name for n in _graph(flat, "collideNG").nodes()] == ["a__b__c", "a__b__c_2", "a__sum"]
    for path, name in _expected_names(read_file(FLATTEN_DATA / "edge_cases.mtlx")).items():
        assert flat.descendant(f"{path.split('/')[0]}/{name}") is not None, (path, name)
    assert _conn(flat, "collideNG/a__sum/in1") == {"nodename": "a__b__c"}
    assert _conn(flat, "collideNG/a__sum/in2") == {"nodename": "a__b__c_2"}
    for graph in flat.nodegraphs():
        names = [c.name for c in graph.elements()]
        assert len(names) == len(set(names)), graph.name


def test_every_connection_configuration_is_rewired():
    flat = flatten_document(read_file(SAMPLES / "nested_three_level.mtlx"))
    # 1: midNG/midIn read the sibling 'base'; leafNG read midIn through leafIn.
    assert _conn(flat, "topNG/midNG__leafNG__scaled/in1") == {"nodename": "base"}
    # 2: a node input reading a child's second output now reads the hoisted node.
    assert _conn(flat, "topNG/midNG__mixed/in1") == {"nodename": "midNG__leafNG__offset"}
    assert _conn(flat, "topNG/final/in1") == {"nodename": "midNG__mixed"}
    # 3: interfacename through two levels lands on the top-level interface.
    assert _conn(flat, "topNG/midNG__leafNG__scaled/in2") == {"interfacename": "gain"}
    # 4: outputs that passed a child's output up read the hoisted node.
    assert _conn(flat, "topNG/topPass") == {"nodename": "midNG__leafNG__scaled"}
    assert _conn(flat, "topNG/topOut") == {"nodename": "final"}
    # Untouched ports keep their spelling.
    assert _conn(flat, "topNG/final/in2") == {"interfacename": "tint"}
    assert _conn(flat, "topNG/midNG__leafNG__offset/in1") == {"nodename": "midNG__leafNG__scaled"}


def test_child_interface_literals_missing_values_and_pass_throughs():
    flat = flatten_document(read_file(FLATTEN_DATA / "edge_cases.mtlx"))
    mult = flat.descendant("edgeNG/childNG__multiplyNode_2")
    # A child input holding a literal becomes that literal; an empty one reads as its type's zero (MaterialX
    # emits a zero uniform there), not as the reading node's nodedef default (1 for multiply/in2).
    assert _conn(flat, "edgeNG/childNG__multiplyNode_2/in1") == {"value": "4"}
    assert _conn(flat, "edgeNG/childNG__multiplyNode_2/in2") == {"value": "0"}
    assert {k: mult.get(k) for k in ("xpos", "ypos", "uiname", "custom")} == {
        "xpos": "1.5", "ypos": "-2", "uiname": "Gain", "custom": "kept"}
    # MaterialX refuses interfacename and value on outputs: a dot and a constant stand in, named by the child port.
    assert _conn(flat, "edgeNG/tintPass") == {"nodename": "childNG__tintIn"}
    dot = flat.descendant("edgeNG/childNG__tintIn")
    assert dot.tag == "dot" and _conn(flat, "edgeNG/childNG__tintIn/in") == {"interfacename": "tint"}
    assert _conn(flat, "edgeNG/gainPass") == {"nodename": "childNG__gain"}
    assert flat.descendant("edgeNG/childNG__gain").tag == "constant"
    assert _conn(flat, "edgeNG/childNG__gain/value") == {"value": "4"}
    # A multi-output node keeps the output its reader selected.
    assert _conn(flat, "edgeNG/green") == {"nodename": "childNG__split", "output": "outg"}
    assert _conn(flat, "edgeNG/childNG__split/in") == {"interfacename": "tint"}
    # Comments and backdrops of nested graphs are hoisted too.
    assert any("inside the child graph" in c.text for c in _graph(flat, "edgeNG").children if c.tag == "#comment")
    assert flat.descendant("edgeNG/childNG__note").get("contains") == "childNG__multiplyNode_2,childNG__tex"


def test_inherited_fileprefix_and_colorspace_survive():
    flat = flatten_document(read_file(SAMPLES / "nested_inherited_image.mtlx"))
    plain = flat.descendant("textureNG/plainNG__img/file")
    raw = flat.descendant("textureNG/rawNG__img/file")
    assert resolved_filename(plain) == resolved_filename(raw) == "textures/checker.png"
    assert plain.inherited("colorspace") == "srgb_texture"
    assert raw.inherited("colorspace") == "raw"
    assert _conn(flat, "textureNG/blend/fg") == {"nodename": "plainNG__img"}
    assert _conn(flat, "textureNG/blend/bg") == {"nodename": "rawNG__img"}


def test_overridden_fileprefix_tokens_and_literal_colorspace():
    flat = flatten_document(read_file(FLATTEN_DATA / "edge_cases.mtlx"))
    file = flat.descendant("edgeNG/childNG__tex/file")
    # childNG's own fileprefix and token apply; edgeNG's prefix must not be added on top.
    assert resolved_filename(file) == "other/wood_1k.png"
    assert file.inherited("colorspace") == "srgb_texture"
    literal = flat.descendant("edgeNG/childNG__tinted/in1")
    assert (literal.value, literal.inherited("colorspace")) == ("0.5, 0.5, 0.5", "acescg")
    assert flat.descendant("edgeNG/childNG__tinted").get("colorspace") == "srgb_texture"


def _deep_document(levels: int) -> str:
    parts = ['<?xml version="1.0"?>\n<materialx version="1.39">\n<nodegraph name="top">\n'
             '<input name="x" type="float" value="1" />\n']
    parts += ['<nodegraph name="g"><input name="x" type="float" interfacename="x" />\n'] * levels
    parts.append('<add name="n" type="float"><input name="in1" type="float" interfacename="x" />'
                 '<input name="in2" type="float" value="1" /></add>\n<output name="o" type="float" nodename="n" />\n')
    parts += ['</nodegraph>\n<output name="o" type="float" nodegraph="g" output="o" />\n'] * levels
    parts.append("</nodegraph>\n</materialx>\n")
    return "".join(parts)


@pytest.mark.slow
def test_five_thousand_levels_flatten_without_recursion():
    doc = read_string(_deep_document(DEEP_LEVELS))
    flat = flatten_document(doc)
    top = _graph(flat, "top")
    name = "__".join(["g"] * DEEP_LEVELS + ["n"])
    assert [n.name for n in top.nodes()] == [name]
    assert _conn(flat, f"top/{name}/in1") == {"interfacename": "x"}
    assert _conn(flat, "top/o") == {"nodename": name}
    assert _nested_graphs(flat) == []
    assert flatten_document(read_string(to_string(flat))) == flat


# -- functional nodegraphs --------------------------------------------------------------------------------------
def _remaining_functional_nodes(doc: Document, library) -> list[str]:
    """Nodes (outside definitions) whose nodedef is still implemented by a nodegraph."""
    view = library.with_document(doc)
    scopes = [doc, *(g for g in doc.nodegraphs() if not g.is_functional)]
    nodes = [n for scope in scopes for n in scope.nodes()]
    return [n.name_path for n in nodes if (nd := view.match(n)) is not None and view.implementation_graph(nd)]


def test_expand_definitions_inlines_a_document_local_definition(library):
    flat = flatten_document(read_file(FLATTEN_DATA / "local_definition.mtlx"), library, expand_definitions=True)
    assert [n.name for n in _graph(flat, "useNG").nodes()] == [
        "innerNG__ts__scaled", "innerNG__ts__tinted", "twice__scaled", "twice__tinted"]
    # interfacename bindings: the instance's connection, its value, or the nodedef default.
    assert _conn(flat, "useNG/innerNG__ts__scaled/in1") == {"interfacename": "base"}
    assert _conn(flat, "useNG/innerNG__ts__scaled/in2") == {"value": "2"}
    assert _conn(flat, "useNG/innerNG__ts__tinted/in2") == {"value": "1, 0.5, 0.25"}
    # Readers of an inlined instance read the implementation's output node.
    assert _conn(flat, "useNG/twice__scaled/in1") == {"nodename": "innerNG__ts__tinted"}
    assert _conn(flat, "useNG/out") == {"nodename": "twice__tinted"}
    assert _conn(flat, "useNG/first") == {"nodename": "innerNG__ts__tinted"}
    # Document-level instances too.
    assert _conn(flat, "docTS__scaled/in1") == {"nodegraph": "useNG", "output": "out"}
    assert _conn(flat, "docOut") == {"nodename": "docTS__tinted"}
    assert _remaining_functional_nodes(flat, library) == []
    # Without the option the instances stay.
    plain = flatten_document(read_file(FLATTEN_DATA / "local_definition.mtlx"), library)
    assert [n.tag for n in _graph(plain, "useNG").nodes()] == ["tintscale", "tintscale"]


def test_expand_definitions_inlines_standard_library_graphs(library):
    flat = flatten_document(read_file(FLATTEN_DATA / "stdlib_definitions.mtlx"), library, expand_definitions=True)
    std = _graph(flat, "stdNG")
    tags = {n.tag for n in std.nodes()}
    assert "smoothstep" in tags and "tiledimage" not in tags and "separate3" not in tags
    assert _remaining_functional_nodes(flat, library) == []
    smooth = flat.descendant(f"stdNG/{_conn(flat, 'stdNG/smooth')['nodename']}")
    assert smooth.tag == "combine3" and smooth.name.startswith("rampNG__ss__")
    # An unbound input with defaultgeomprop="UV0" becomes the texcoord node the geompropdef names.
    uv = flat.descendant("stdNG/tiles__texcoord")
    assert uv is not None and uv.tag == "texcoord" and _conn(flat, "stdNG/tiles__texcoord/index") == {"value": "0"}
    image = [n for n in std.nodes() if n.tag == "image"]
    assert len(image) == 1 and _conn(flat, f"stdNG/{image[0].name}/file") == {"value": "checker.png"}


def test_expand_definitions_stops_on_a_recursive_definition(library):
    doc = read_file(RECURSIVE)
    with pytest.raises(MtlxReferenceError, match="recursive definition"):
        flatten_document(doc, library, expand_definitions=True)
    assert _nested_graphs(flatten_document(doc, library)) == []


# -- command line -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "options"), [("samples/nested_seed.mtlx", []),
                                               ("tests/data/flatten/local_definition.mtlx", ["--expand-definitions"])])
def test_cli_flatten_writes_the_flattened_document(tmp_path: Path, library, name: str, options: list[str],
                                                   mtlx_core_cli):
    out = tmp_path / "flat.mtlx"
    proc = mtlx_core_cli("flatten", name, "-o", str(out), *options)
    assert proc.returncode == 0, proc.stderr
    expected = flatten_document(read_file(ROOT / name), library, expand_definitions=bool(options))
    assert out.read_text(encoding="utf-8") == to_string(expected)


def test_cli_flatten_reports_a_recursive_definition_without_traceback(tmp_path: Path, mtlx_core_cli):
    proc = mtlx_core_cli("flatten", str(RECURSIVE), "-o", str(tmp_path / "x"), "--expand-definitions")
    assert proc.returncode == 1
    assert "recursive definition" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


# -- same values as before --------------------------------------------------------------------------------------
def _close(a, b, tolerance: float = 1e-6) -> bool:
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_close(x, y, tolerance) for x, y in zip(a, b, strict=True))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=tolerance, abs_tol=tolerance)
    return a == b


def _compare_evaluations(doc: Document, flat: Document, library) -> int:
    """Evaluate every output of every top-level graph (and of the document) in both, also at a surface point;
    outputs the evaluator can't compute in the original are skipped. Returns how many were compared."""
    evaluate = pytest.importorskip("mtlx_core.evaluate")
    original, flattened = evaluate.Evaluator(doc, library), evaluate.Evaluator(flat, library)
    targets = [f"{g.name}/{o.name}" for g in doc.nodegraphs() if not g.is_functional for o in g.outputs()]
    compared = 0
    for target in targets + [o.name for o in doc.outputs()]:
        for at in (None, (0.3, 0.7)):
            try:
                want = original.evaluate_path(target, at=at)
            except MtlxEvalError:
                continue
            got = flattened.evaluate_path(target, at=at)
            assert got.type == want.type, target
            assert _close(got.value, want.value), f"{target} at {at}: {got.value} != {want.value}"
            compared += 1
    return compared


@pytest.mark.parametrize("path", DOCUMENTS, ids=DOC_IDS)
def test_flattened_outputs_evaluate_like_the_original(path: Path, library, expand: bool):
    doc = read_file(path)
    if not _compare_evaluations(doc, flatten_document(doc, library, expand_definitions=expand), library):
        pytest.skip("no output of this document evaluates to a constant")


def test_flatten_is_the_identity_on_flat_corpus_documents(library):
    require_corpus()
    for path in corpus_files():
        doc = read_file(path)
        assert _nested_graphs(doc) == [], path  # the premise: MaterialX's own files never nest
        flat = flatten_document(doc, library)
        assert first_difference(doc, flat) is None, path


@pytest.mark.slow  # a whole-corpus sweep
def test_expanded_corpus_documents_evaluate_like_the_original(library):
    require_corpus()
    compared = sum(_compare_evaluations(doc, flatten_document(doc, library, expand_definitions=True), library)
                   for doc in map(read_file, corpus_files()))
    assert compared > 0


# -- PyMaterialX as the oracle ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mx():
    return pytest.importorskip("MaterialX")


@pytest.fixture(scope="module")
def mx_stdlib(mx):
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    return lib


def _mx_document(mx, mx_stdlib, text: str, path: Path | None = None):
    doc = mx.createDocument()
    # The search path lets MaterialX resolve a corpus file's XIncludes, which flattening leaves in place.
    mx.readFromXmlString(doc, text, mx.FileSearchPath(str(path.parent)) if path else mx.FileSearchPath())
    doc.setDataLibrary(mx_stdlib)
    return doc


@pytest.mark.oracle
@pytest.mark.parametrize("path", DOCUMENTS, ids=DOC_IDS)
def test_materialx_validates_the_flattened_document(path: Path, library, expand: bool, mx, mx_stdlib):
    flat = flatten_document(read_file(path), library, expand_definitions=expand)
    valid, message = _mx_document(mx, mx_stdlib, to_string(flat)).validate()
    assert valid, message


@pytest.mark.oracle
@pytest.mark.slow  # a whole-corpus sweep through PyMaterialX
def test_materialx_validates_expanded_corpus_documents(library, mx, mx_stdlib):
    """Inlining every functional graph of real documents (standard_surface, open_pbr_surface, …) must keep them
    valid wherever MaterialX found the original valid."""
    require_corpus()
    for path in corpus_files():
        original = _mx_document(mx, mx_stdlib, path.read_text(encoding="utf-8"), path)
        if not original.validate()[0]:
            continue
        flat = flatten_document(read_file(path), library, expand_definitions=True)
        valid, message = _mx_document(mx, mx_stdlib, to_string(flat), path).validate()
        assert valid, f"{path}: {message}"


@pytest.mark.oracle
@pytest.mark.parametrize("path", [SAMPLES / "nested_inherited_image.mtlx", FLATTEN_DATA / "edge_cases.mtlx"],
                         ids=lambda p: p.name)
def test_materialx_resolves_files_and_colorspaces_as_before(path: Path, mx, mx_stdlib):
    """MaterialX's attribute inheritance (fileprefix, colorspace, tokens) walks parents, so it works on nested
    documents too: every value input of a nested node must resolve exactly like its hoisted copy's."""
    names = _expected_names(read_file(path))
    nested = _mx_document(mx, mx_stdlib, path.read_text(encoding="utf-8"))
    flat = _mx_document(mx, mx_stdlib, to_string(flatten_document(read_file(path))))
    checked = 0
    for graph in nested.getNodeGraphs():
        for node in graph.traverseTree():
            if not node.isA(mx.Node) or node.getNamePath() not in names:
                continue
            hoisted = flat.getDescendant(f"{graph.getName()}/{names[node.getNamePath()]}")
            assert hoisted is not None and hoisted.getCategory() == node.getCategory(), node.getNamePath()
            for inp in node.getInputs():
                if not inp.hasValueString():
                    continue
                copy = hoisted.getInput(inp.getName())
                assert copy.getResolvedValueString() == inp.getResolvedValueString(), inp.getNamePath()
                assert copy.getActiveColorSpace() == inp.getActiveColorSpace(), inp.getNamePath()
                checked += 1
    assert checked >= 2  # both documents have at least two such inputs: the check did run


# Constant outputs and the values the documents' comments promise. Definitions are expanded where the generator
# would otherwise emit a function call, which the interpreter below does not model.
SHADER_CASES = [
    ("samples/nested_seed.mtlx", "parentNG/parentNGOutput", (0.2, 1.0, 0.2)),
    ("samples/nested_three_level.mtlx", "topNG/topOut", (0.0625, 0.05625, 0.325)),
    ("samples/nested_three_level.mtlx", "topNG/topPass", (0.2, 0.4, 0.6)),
    ("samples/nested_material.mtlx", "shadingNG/baseColorOut", (0.64, 0.32, 0.16)),
    ("samples/nested_material.mtlx", "shadingNG/roughnessOut", 0.35),
    ("tests/data/flatten/edge_cases.mtlx", "edgeNG/gainOut", 0.0),
    ("tests/data/flatten/edge_cases.mtlx", "edgeNG/tintPass", (0.2, 0.4, 0.6)),
    ("tests/data/flatten/edge_cases.mtlx", "edgeNG/gainPass", 4.0),
    ("tests/data/flatten/edge_cases.mtlx", "collideNG/out", 3.0),
    ("tests/data/flatten/local_definition.mtlx", "useNG/out", (0.8, 0.15, 0.025)),
    ("tests/data/flatten/local_definition.mtlx", "useNG/first", (1.6, 0.6, 0.2)),
]
EXPANDED = {"tests/data/flatten/local_definition.mtlx"}
_DECLARATION = re.compile(r"^(?:const\s+)?(?:(?:float|int|bool|vec[234]|color|vector|vector[24]|color4)\s+)?"
                          r"([A-Za-z_]\w*)\s*=\s*(.+)$", re.S)
_CONSTRUCTOR = re.compile(r"\b(?:vec[234]|color4|color|vector[24]|vector|float)\s*\(")


class _Vec(tuple):
    """Component-wise arithmetic with scalar broadcast, as GLSL and OSL do it."""

    def _zip(self, other, op):
        other = other if isinstance(other, tuple) else (other,) * len(self)
        return _Vec(op(a, b) for a, b in zip(self, other, strict=True))

    def __add__(self, o):
        return self._zip(o, lambda a, b: a + b)

    def __sub__(self, o):
        return self._zip(o, lambda a, b: a - b)

    def __mul__(self, o):
        return self._zip(o, lambda a, b: a * b)

    def __truediv__(self, o):
        return self._zip(o, lambda a, b: a / b)

    __radd__, __rmul__ = __add__, __mul__

    def __rsub__(self, o):
        return self._zip(o, lambda a, b: b - a)


def _construct(*parts):
    flat = [x for p in parts for x in (p if isinstance(p, tuple) else (p,))]
    return flat[0] if len(flat) == 1 else _Vec(flat)


def _run_pixel_stage(stage, language: str):
    """Interpret the straight-line arithmetic of a generated pixel stage: uniforms from the shader's own uniform
    blocks, then every assignment in order. Any construct outside that subset (a function call, a branch) raises,
    so the check can only pass on code that really computes the constant from the values MaterialX emitted."""
    source = stage.getSourceCode()
    start = source.index("void main()") if language == "glsl" else source.rindex("\n)\n{")
    start = source.index("{", start) + 1
    depth, end = 1, start
    while depth:
        depth += {"{": 1, "}": -1}.get(source[end], 0)
        end += 1
    env: dict[str, object] = {}
    for block in stage.getUniformBlocks().values():
        for i in range(block.size()):
            port = block[i]
            text = port.getValue().getValueString() if port.getValue() is not None else ""
            if re.fullmatch(r"[-+0-9.eE, ]+", text):
                env[port.getVariable()] = _construct(*(float(x) for x in text.split(",")))
    names = {"__builtins__": {}, "V": _construct}
    for statement in source[start:end - 1].split(";"):
        statement = " ".join(line.split("//")[0] for line in statement.strip().splitlines()).strip()
        if not statement:
            continue
        match = _DECLARATION.match(statement)
        assert match, f"unexpected statement in generated {language}: {statement!r}"
        env[match.group(1)] = eval(_CONSTRUCTOR.sub("V(", match.group(2)), names, env)  # the subset above only
    outputs = [blk[i].getVariable() for blk in stage.getOutputBlocks().values() for i in range(blk.size())]
    value = env[outputs[0]]
    # GLSL writes a vec4 (colour + alpha, or a float splatted to rgb + alpha); OSL writes the value itself.
    return value[:-1] if language == "glsl" else value


@pytest.mark.oracle
@pytest.mark.parametrize(("name", "target", "expected"), SHADER_CASES, ids=[f"{n}:{t}" for n, t, _ in SHADER_CASES])
def test_materialx_shader_generators_compute_the_flattened_constant(name, target, expected, library, mx, mx_stdlib):
    """MaterialX 1.39.5's GLSL generator emits vec3(0.0) for the nested seed. For the flattened document we
    generate GLSL and OSL in both interface modes (REDUCED folds constants into ``const`` temporaries, COMPLETE
    keeps them as uniforms whose values the shader object reports), then run the emitted arithmetic: the result
    must be the constant the sample promises (0.2, 1, 0.2 for the seed). Literal matching alone would pass even
    if the wiring were wrong; interpreting the code checks the wiring MaterialX actually compiled."""
    from MaterialX import PyMaterialXGenGlsl, PyMaterialXGenOsl, PyMaterialXGenShader

    flat = flatten_document(read_file(ROOT / name), library, expand_definitions=name in EXPANDED)
    doc = _mx_document(mx, mx_stdlib, to_string(flat))
    element = doc.getDescendant(target)
    assert element is not None
    modes = (PyMaterialXGenShader.ShaderInterfaceType.SHADER_INTERFACE_REDUCED,
             PyMaterialXGenShader.ShaderInterfaceType.SHADER_INTERFACE_COMPLETE)
    for language, factory in (("glsl", PyMaterialXGenGlsl.GlslShaderGenerator),
                              ("osl", PyMaterialXGenOsl.OslShaderGenerator)):
        for mode in modes:
            generator = factory.create()
            context = PyMaterialXGenShader.GenContext(generator)
            context.registerSourceCodeSearchPath(mx.getDefaultDataSearchPath())
            context.getOptions().shaderInterfaceType = mode
            shader = generator.generate(mx.createValidName(target), element, context)
            value = _run_pixel_stage(shader.getStage(PyMaterialXGenShader.PIXEL_STAGE), language)
            if isinstance(expected, float):
                value = value[0] if isinstance(value, tuple) and len(set(value)) == 1 else value
            assert _close(value, expected, 1e-5), f"{language} {mode}: {value} != {expected}"
