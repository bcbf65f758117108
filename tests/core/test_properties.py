"""Property-based tests over random nested documents (hypothesis, plain core, no bpy).

Documents are generated as text: nodegraphs nested to a random depth, nodes from a small set of
constant-evaluable stdlib categories with random values, all four ways of connecting nested graphs, comments,
unknown attributes and varied value spellings. Properties:

- read -> write -> read gives an equal model, and writing is a fixpoint (the second write is the first);
- flattening keeps every value: ``eval(flatten(doc)) == eval(doc)`` for every top-level output (and so does
  flattening with definitions expanded).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtlx_core.evaluate import Evaluator
from mtlx_core.flatten import flatten_document
from mtlx_core.model import NodeGraph, first_difference
from mtlx_core.read import read_string
from mtlx_core.write import to_string

TYPES = ("float", "color3", "vector3")
BINARY = ("add", "subtract", "multiply", "min", "max")
UNARY = ("absval", "dot")
# Every test here is a hypothesis property over tens of generated documents: slow by nature.
pytestmark = pytest.mark.slow

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Value spellings MaterialX accepts (commas, spaces, exponents, signs); the writer must keep each as written.
_NUMBERS = st.sampled_from(["0", "1", "0.5", "-0.25", "2", "1e-1", "3.0", "+0.75", ".5", "-1.5E0", "0.125"])
_SEPARATORS = st.sampled_from([", ", ",", " ", " , "])
_UNKNOWN_ATTRS = st.lists(st.sampled_from([("uiname", "Some label"), ("xpos", "1.25"), ("ypos", "-3"),
                                           ("doc", "a &amp; b &lt; c"), ("myStudio:tag", "keep me"),
                                           ("colorspace", "lin_rec709")]),
                          max_size=2, unique_by=lambda kv: kv[0])
_COMMENTS = st.sampled_from(["", " a comment ", " nested -> graph ", "", "multi\n     line"])


@dataclass
class Scope:
    """What a new member of a graph may read: earlier nodes, earlier child graphs' outputs, interface inputs."""

    nodes: list[str] = field(default_factory=list)
    graph_outputs: list[tuple[str, str]] = field(default_factory=list)
    interface: list[str] = field(default_factory=list)
    used: set[str] = field(default_factory=set)

    def fresh(self, stem: str) -> str:
        name = f"{stem}{len(self.used)}"
        self.used.add(name)
        return name


def _attrs(pairs: list[tuple[str, str]]) -> str:
    return "".join(f' {k}="{v}"' for k, v in pairs)


@st.composite
def _value(draw, mtype: str) -> str:
    if mtype == "float":
        return draw(_NUMBERS)
    sep = draw(_SEPARATORS)
    return sep.join(draw(_NUMBERS) for _ in range(3))


@st.composite
def _source(draw, scope: Scope, mtype: str, allow_value: bool = True) -> str:
    """The connection (or value) attributes of a port reading something of `mtype` in `scope`."""
    choices = []
    if allow_value:
        choices.append("value")
    if scope.nodes:
        choices.append("node")
    if scope.graph_outputs:
        choices.append("graph")  # configuration 2 (a node input) or 4 (a graph output)
    if scope.interface:
        choices.append("interface")  # configuration 3 when the reader is a nested graph's input
    kind = draw(st.sampled_from(choices))
    if kind == "value":
        return f'value="{draw(_value(mtype))}"'
    if kind == "node":
        return f'nodename="{draw(st.sampled_from(scope.nodes))}"'
    if kind == "graph":
        graph, output = draw(st.sampled_from(scope.graph_outputs))
        return f'nodegraph="{graph}" output="{output}"'
    return f'interfacename="{draw(st.sampled_from(scope.interface))}"'


def _comment(draw, pad: str) -> list[str]:
    text = draw(_COMMENTS)
    return [f"{pad}<!--{text}-->"] if text else []


@st.composite
def _graph(draw, name: str, mtype: str, depth: int, parent: Scope | None, pad: str) -> tuple[list[str], list[str]]:
    """Lines of one nodegraph and the names of its outputs. `parent` is the enclosing graph's scope (None at the
    top): a nested graph's interface inputs may read a sibling node (configuration 1) or the parent's interface
    (configuration 3)."""
    inner = pad + "  "
    scope = Scope()
    lines = [f'{pad}<nodegraph name="{name}"{_attrs(draw(_UNKNOWN_ATTRS))}>']
    for _ in range(draw(st.integers(0, 2))):
        iname = scope.fresh("in")
        src = draw(_source(parent, mtype)) if parent is not None else f'value="{draw(_value(mtype))}"'
        lines.append(f'{inner}<input name="{iname}" type="{mtype}" {src} />')
        scope.interface.append(iname)
    for _ in range(draw(st.integers(1, 4))):
        lines += _comment(draw, inner)
        if depth > 0 and draw(st.booleans()):
            child = scope.fresh("g")
            child_lines, outs = draw(_graph(child, mtype, depth - 1, scope, inner))
            lines += child_lines
            scope.graph_outputs += [(child, o) for o in outs]
            continue
        node = scope.fresh("n")
        category = draw(st.sampled_from(BINARY + UNARY + ("constant",)))
        lines.append(f'{inner}<{category} name="{node}" type="{mtype}"{_attrs(draw(_UNKNOWN_ATTRS))}>')
        ports = {"constant": ("value",), "absval": ("in",), "dot": ("in",)}.get(category, ("in1", "in2"))
        for port in ports:
            if draw(st.integers(0, 4)) == 0:
                continue  # unset: the nodedef default applies
            src = f'value="{draw(_value(mtype))}"' if port == "value" else draw(_source(scope, mtype))
            lines.append(f'{inner}  <input name="{port}" type="{mtype}" {src} />')
        lines.append(f"{inner}</{category}>")
        scope.nodes.append(node)
    outs = []
    for _ in range(draw(st.integers(1, 2))):
        oname = scope.fresh("out")
        readable = Scope(nodes=scope.nodes, graph_outputs=scope.graph_outputs)
        if not (readable.nodes or readable.graph_outputs):
            node = scope.fresh("n")
            lines.append(f'{inner}<constant name="{node}" type="{mtype}" />')
            readable.nodes = scope.nodes = [*scope.nodes, node]
        lines.append(f'{inner}<output name="{oname}" type="{mtype}" {draw(_source(readable, mtype, False))} />')
        outs.append(oname)
    lines.append(f"{pad}</nodegraph>")
    return lines, outs


@st.composite
def documents(draw) -> tuple[str, list[str]]:
    """A document's text and the paths of its top-level outputs (``G/out``)."""
    mtype = draw(st.sampled_from(TYPES))
    lines = ['<?xml version="1.0"?>', *_comment(draw, ""), '<materialx version="1.39">']
    paths = []
    for i in range(draw(st.integers(1, 3))):
        lines += _comment(draw, "  ")
        graph_lines, outs = draw(_graph(f"top{i}", mtype, draw(st.integers(0, 4)), None, "  "))
        lines += graph_lines
        paths += [f"top{i}/{o}" for o in outs]
    lines.append("</materialx>")
    return "\n".join(lines) + "\n", paths


def _same(a, b) -> bool:
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b or (math.isnan(a) and math.isnan(b))


@SETTINGS
@given(documents())
def test_read_write_read_is_identity(case):
    text, _ = case
    doc = read_string(text)
    written = to_string(doc)
    again = read_string(written)
    assert first_difference(doc, again) is None, first_difference(doc, again)
    assert to_string(again) == written


def test_generated_documents_are_valid(library):
    """The generator produces valid documents (so the properties are about documents that matter)."""
    from mtlx_core.validate import validate_document

    @settings(max_examples=40, deadline=None)
    @given(documents())
    def check(case):
        text, paths = case
        doc = read_string(text)
        assert paths and all(doc.descendant(p) is not None for p in paths)
        errors = [str(i) for i in validate_document(doc, library) if i.severity == "error"]
        assert errors == [], (errors, text)

    check()


def test_generator_covers_the_four_configurations():
    seen: set[str] = set()

    @settings(max_examples=80, deadline=None, database=None)
    @given(documents())
    def collect(case):
        doc = read_string(case[0])
        for el in doc.walk():
            parent = el.parent
            if el.tag == "input" and isinstance(parent, NodeGraph) and isinstance(parent.parent, NodeGraph):
                if "nodename" in el.attrs:
                    seen.add("1 sibling node -> child input")
                if "interfacename" in el.attrs:
                    seen.add("3 parent interface -> child input")
            if el.tag == "input" and "nodegraph" in el.attrs:
                seen.add("2 child output -> node input")
            if el.tag == "output" and "nodegraph" in el.attrs:
                seen.add("4 child output -> parent output")

    collect()
    assert len(seen) == 4, seen


@pytest.mark.parametrize("expand", [False, True], ids=["flatten", "flatten+expand"])
def test_flatten_keeps_every_value(library, expand):
    @SETTINGS
    @given(documents())
    def check(case):
        text, paths = case
        doc = read_string(text)
        flat = flatten_document(doc, library, expand_definitions=expand)
        assert not any(isinstance(g.parent, NodeGraph) for g in flat.walk() if isinstance(g, NodeGraph))
        original, flattened = Evaluator(doc, library), Evaluator(flat, library)
        for path in paths:
            want = original.evaluate_path(path)
            got = flattened.evaluate_path(path)
            assert got.type == want.type and _same(got.value, want.value), (path, want, got, to_string(flat))

    check()
