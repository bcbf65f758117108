"""What the plan records of each element for export (no bpy): the JSON text of its attributes and children, its
name path and its graph's depth, which the planner works out without json.dumps and remembers per element."""

from __future__ import annotations

import json

# Awkward text everywhere JSON must escape it: quotes, backslashes, non-ASCII, tabs (as entities), a comment, a
# token and an unknown element (kept as XML), nested graphs three deep and two nodes of one nodedef.
DOCUMENT = """<?xml version="1.0" encoding="UTF-8"?>
<materialx version="1.39" colorspace="lin_rec709">
  <nodegraph name="outer" doc="a &quot;quoted&quot; \\back\\slash">
    <input name="x" type="float" value="0.5" />
    <nodegraph name="middle">
      <input name="x" type="float" interfacename="x" />
      <nodegraph name="inner" doc="caf\u00e9 \u2013 \u65e5\u672c&#9;tab">
        <input name="x" type="float" interfacename="x" />
        <multiply name="m" type="float" doc="&lt;not a tag&gt; &amp; \u00fc">
          <!-- a comment with "quotes" and \\ -->
          <input name="in1" type="float" interfacename="x" />
          <input name="in2" type="float" value="2" uiname="two \u00b2" />
          <token name="t" type="string" value="\u00e9" />
          <unknownthing name="u" note="kept" />
        </multiply>
        <multiply name="m2" type="float">
          <input name="in1" type="float" nodename="m" />
        </multiply>
        <output name="y" type="float" nodename="m2" />
      </nodegraph>
      <output name="y" type="float" nodegraph="inner" output="y" />
    </nodegraph>
    <output name="y" type="float" nodegraph="middle" output="y" />
  </nodegraph>
</materialx>
"""


def _plan():
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_string

    doc = read_string(DOCUMENT, "record.mtlx")
    return doc, plan_document(doc, load_library())


def _expected(el) -> dict[str, str]:
    """The record as json.dumps writes it, from the element itself."""
    from mtlx_bridge.mtlx_core.model import Comment, Input, Node, NodeGraph, Output
    from mtlx_bridge.mtlx_core.write import to_string

    layout = []
    for c in el.children:
        if isinstance(c, Comment):
            layout.append(["comment", c.text])
        elif isinstance(c, (Input, Output)):
            layout.append([c.tag, list(c.attrs.items())])
        elif isinstance(c, (Node, NodeGraph)):
            layout.append(["ref", c.name])
        else:
            layout.append(["xml", to_string(c)])
    return {"mtlx_category": el.tag, "mtlx_name_path": el.name_path,
            "mtlx_attrs": json.dumps(list(el.attrs.items())), "mtlx_children": json.dumps(layout)}


def test_every_record_is_the_text_json_dumps_writes():
    doc, plan = _plan()
    by_path = {el.name_path: el for el in doc.walk()}
    checked = 0
    for tree in plan.trees:
        records = [tree.props] + [n.props for n in tree.nodes if "mtlx_name_path" in n.props]
        for props in records:
            if "mtlx_name_path" not in props:
                continue
            el = by_path[props["mtlx_name_path"]]
            assert {k: props[k] for k in _expected(el)} == _expected(el)
            json.loads(props["mtlx_attrs"])  # and it reads back
            checked += 1
    # the three graphs (as trees and as group nodes in their parents) and both multiply nodes
    assert checked == 3 + 2 + 2
    inner = plan.tree("outer/middle/inner")
    m = next(n for n in inner.nodes if n.name == "m")
    children = json.loads(m.props["mtlx_children"])
    assert [c[0] for c in children] == ["comment", "input", "input", "xml", "xml"]
    assert children[2][1][-1] == ["uiname", "two \u00b2"]


def test_name_paths_and_depths_are_the_elements_own():
    doc, plan = _plan()
    graphs = {g.name_path: g for g in doc.walk() if g.tag == "nodegraph"}
    trees = {t.key: t for t in plan.trees if t.key in graphs}
    assert set(trees) == {"outer", "outer/middle", "outer/middle/inner"}
    for key, tree in trees.items():
        assert tree.depth == graphs[key].depth
        assert tree.props["mtlx_name_path"] == key
    inner = plan.tree("outer/middle/inner")
    assert [n.props["mtlx_name_path"] for n in inner.nodes] == ["outer/middle/inner/m", "outer/middle/inner/m2"]


def test_nodes_of_one_nodedef_get_their_own_interface():
    """The interface worked out once per nodedef is copied to each node: a later pass may edit one in place."""
    _doc, plan = _plan()
    m, m2 = plan.tree("outer/middle/inner").nodes
    assert m.interface == m2.interface and m.interface_defaults == m2.interface_defaults
    assert m.interface[0] is not m2.interface[0] and m.interface_defaults is not m2.interface_defaults
    m.interface[0]["extra"] = "float"
    assert "extra" not in m2.interface[0]
