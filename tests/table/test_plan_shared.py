"""What the import shares between its steps (no bpy): the nodedefs validation matched feed the plan, and the plan
writes a port spelling's record once. Neither may change the plan."""

from __future__ import annotations

import json

import pytest

from tests.conftest import corpus_files

REPEATED = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="g">
    <input name="x" type="float" value="0.5" />
    <multiply name="a" type="float"><input name="in1" type="float" interfacename="x" /></multiply>
    <multiply name="b" type="float"><input name="in1" type="float" interfacename="x" /></multiply>
    <add name="c" type="float"><input name="in1" type="float" nodename="a" uiname="caf\u00e9 &quot;q&quot;" />
      <input name="in2" type="float" nodename="b" /></add>
    <add name="d" type="float"><input name="in1" type="float" nodename="a" uiname="caf\u00e9 &quot;q&quot;" />
      <input name="in2" type="float" nodename="b" /></add>
    <output name="y" type="float" nodename="d" />
  </nodegraph>
</materialx>
"""


def _plans(doc):
    """The plan of a document made the import's way (validation's matches) and on its own."""
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.validate import validate_document

    library = load_library()
    matches: dict = {}
    validate_document(doc, library, strict=False, matches=matches)
    return matches, plan_document(doc, library, matches=matches), plan_document(doc, library)


def test_the_plan_is_the_same_from_validations_matches():
    from mtlx_bridge.mtlx_core.read import read_string

    matches, shared, alone = _plans(read_string(REPEATED, "repeated.mtlx"))
    assert len(matches) == 4 and all(nd is not None for nd in matches.values())
    assert shared.trees == alone.trees and shared.issues == alone.issues


@pytest.mark.parametrize("path", corpus_files()[::6] or [None], ids=lambda p: p.name if p else "no-corpus")
def test_the_plan_is_the_same_from_validations_matches_on_the_corpus(path):
    if path is None:
        pytest.skip("../shared/corpus/materialx is not present")
    from mtlx_bridge.mtlx_core.read import read_file

    _matches, shared, alone = _plans(read_file(path))
    assert shared.trees == alone.trees
    assert [str(i) for i in shared.issues] == [str(i) for i in alone.issues]


def test_repeated_port_spellings_get_the_records_json_dumps_writes():
    from mtlx_bridge.mtlx_core.read import read_string

    doc = read_string(REPEATED, "repeated.mtlx")
    _m, plan, _alone = _plans(doc)
    graph = doc.child("g")
    for node in plan.tree("g").nodes:
        el = graph.child(node.name)
        expected = json.dumps([[c.tag, list(c.attrs.items())] for c in el.children])
        assert node.props["mtlx_children"] == expected
    c, d = (n for n in plan.tree("g").nodes if n.name in "cd")
    assert c.props["mtlx_children"] == d.props["mtlx_children"]
