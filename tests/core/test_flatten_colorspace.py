"""Flattening keeps colour management and units: every value's active colorspace and unit survive the hoist
(made explicit where a nested graph set them), so the flat document evaluates to the same converted values
and nothing is converted twice."""

from __future__ import annotations

import pytest

from mtlx_core.evaluate import Evaluator
from mtlx_core.flatten import flatten_document
from mtlx_core.library import load_library
from mtlx_core.model import NodeGraph, Output
from mtlx_core.read import read_file, read_string
from tests.conftest import ROOT

DATA = ROOT / "tests" / "data" / "colorspace"
NESTED = """<?xml version="1.0"?>
<materialx version="1.39" colorspace="lin_rec709">
  <nodegraph name="outer" colorspace="srgb_texture">
    <nodegraph name="inner" colorspace="g22_rec709">
      <constant name="c" type="color3"><input name="value" type="color3" value="0.5, 0.25, 0.75" /></constant>
      <output name="o" type="color3" nodename="c" />
    </nodegraph>
    <constant name="d" type="color3"><input name="value" type="color3" value="0.5, 0.25, 0.75" /></constant>
    <add name="sum" type="color3">
      <input name="in1" type="color3" nodegraph="inner" output="o" />
      <input name="in2" type="color3" nodename="d" />
    </add>
    <output name="out" type="color3" nodename="sum" />
    <output name="innerOut" type="color3" nodegraph="inner" output="o" />
  </nodegraph>
</materialx>
"""


def _outputs(doc) -> list[str]:
    return [f"{g.name}/{o.name}" for g in doc.children if isinstance(g, NodeGraph) and not g.is_functional
            for o in g.children if isinstance(o, Output)]


def _values(doc, library) -> dict[str, object]:
    ev = Evaluator(doc, library)
    out = {}
    for path in _outputs(doc):
        try:
            out[path] = ev.evaluate_path(path).value
        except Exception as exc:  # an output that isn't constant is compared by its message
            out[path] = type(exc).__name__
    return out


def _close(a, b) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(abs(x - y) < 1e-6 for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) < 1e-6
    return a == b


@pytest.fixture(scope="module")
def library():
    return load_library()


def test_nested_colorspaces_evaluate_the_same_after_flattening(library):
    doc = read_string(NESTED)
    before = _values(doc, library)
    after = _values(flatten_document(doc, library), library)
    assert before.keys() == after.keys()
    # The inner constant is g22 (0.5 ** 2.2 = 0.2176), the outer one srgb_texture (0.2140): distinct conversions.
    assert abs(before["outer/innerOut"][0] - 0.5 ** 2.2) < 1e-4
    for path in before:
        assert _close(before[path], after[path]), (path, before[path], after[path])


@pytest.mark.parametrize("name", sorted(p.name for p in DATA.glob("*.mtlx")))
def test_colorspace_documents_evaluate_the_same_after_flattening(name, library):
    doc = read_file(str(DATA / name))
    before = _values(doc, library)
    after = _values(flatten_document(doc, library), library)
    assert before.keys() == after.keys()
    for path in before:
        assert _close(before[path], after[path]), (path, before[path], after[path])
