"""The document model: tree links, name paths, the order-keeping attribute store, element kinds and equality."""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtlx_core.model import (
    Comment,
    Document,
    Element,
    Implementation,
    Include,
    Input,
    Node,
    NodeDef,
    NodeGraph,
    Output,
    Token,
    element_class,
    first_difference,
    is_unknown_kind,
    make_element,
)
from mtlx_core.read import read_file, read_string
from mtlx_core.write import to_string
from tests.conftest import DATA, SAMPLES

# Every element kind MaterialX defines outside graphs, plus a legacy one and two we don't know: all kept whole.
EVERY_KIND = """<?xml version="1.0"?>
<materialx version="1.39" colorspace="lin_rec709" studio:flag="1">
  <typedef name="spectrum" semantic="color" context="render">
    <member name="r" type="float" />
  </typedef>
  <nodedef name="ND_tint" node="tint" nodegroup="adjustment">
    <input name="in" type="color3" value="1, 1, 1" />
    <token name="suffix" type="string" value="_v1" />
    <output name="out" type="color3" />
  </nodedef>
  <implementation name="IM_tint_glsl" nodedef="ND_tint" target="genglsl" function="mx_tint" />
  <look name="lookA">
    <materialassign name="ma1" material="M_a" geom="/a/b">
      <variantassign name="va" variantset="vs" variant="v1" />
    </materialassign>
    <visibility name="vis" vistype="shadow" visible="false" />
    <propertyassign name="pa" property="twosided" value="true" />
  </look>
  <lookgroup name="lg" looks="lookA" default="lookA" />
  <variantset name="vs">
    <variant name="v1">
      <token name="t" type="string" value="a" />
    </variant>
  </variantset>
  <propertyset name="ps">
    <property name="p" type="boolean" value="true" />
  </propertyset>
  <collection name="col" includegeom="/a" excludegeom="/a/c" />
  <geominfo name="gi" geom="/a">
    <geomprop name="udimset" type="stringarray" value="1001, 1002" />
    <token name="tok" type="string" value="x" />
  </geominfo>
  <geompropdef name="GPD_uv" type="vector2" geomprop="texcoord" />
  <unitdef name="UD_distance" unittype="distance">
    <unit name="meter" scale="1.0" />
  </unitdef>
  <unittypedef name="distance" />
  <attributedef name="AD_note" attrname="note" type="string" />
  <targetdef name="mytarget" inherit="genglsl" />
  <backdrop name="bd" contains="n1" width="2" />
  <parameter name="legacyParam" type="float" value="1" />
  <customthing name="unknownKind" foo="bar">
    <deeper name="x" />
  </customthing>
  <nodegraph name="outerNG">
    <backdrop name="innerBackdrop" />
    <image name="img" type="color3">
      <token name="tok" type="string" value="t" />
    </image>
    <look name="misplacedLook" />
  </nodegraph>
</materialx>
"""


def test_parent_name_path_line_and_document_of_every_element():
    doc = read_file(SAMPLES / "nested_three_level.mtlx")
    for el in doc.walk():
        if el is doc:
            assert el.parent is None and el.name_path == "" and el.depth == 0
            continue
        assert el.parent is not None and el in el.parent.children
        assert el.name_path == (f"{el.parent.name_path}/{el.name}" if el.parent.name_path else el.name)
        assert el.document is doc and isinstance(el.line, int) and el.line > 0
        assert doc.descendant(el.name_path) is el
    scaled = doc.descendant("topNG/midNG/leafNG/scaled")
    assert [a.name for a in scaled.ancestors()] == ["leafNG", "midNG", "topNG", ""]
    assert scaled.depth == 4 and scaled.line == 21


def test_name_path_of_an_unnamed_element_uses_its_tag():
    doc = read_string('<materialx><look name="L"><visibility vistype="camera" /></look></materialx>')
    assert next(doc.child("L").elements()).name_path == "L/visibility"


def test_every_attribute_in_document_order_unknown_ones_included():
    doc = read_string(EVERY_KIND)
    assert list(doc.attrs.items()) == [("version", "1.39"), ("colorspace", "lin_rec709"), ("studio:flag", "1")]
    ma = doc.descendant("lookA/ma1")
    assert list(ma.attrs) == ["name", "material", "geom"]
    assert doc.child("unknownKind").get("foo") == "bar"
    assert doc.child("unknownKind").get("missing", "dflt") == "dflt"


def test_every_kind_is_kept_whole_and_round_trips():
    doc = read_string(EVERY_KIND)
    again = read_string(to_string(doc))
    assert first_difference(doc, again) is None
    # Nothing dropped: the element count matches the number of start tags.
    assert sum(1 for _ in doc.walk()) == EVERY_KIND.count("<") - EVERY_KIND.count("</") - 1  # minus <?xml


@pytest.mark.parametrize(("path", "cls"), [
    ("ND_tint", NodeDef), ("ND_tint/in", Input), ("ND_tint/suffix", Token), ("ND_tint/out", Output),
    ("IM_tint_glsl", Implementation), ("lookA", Element), ("lookA/ma1", Element), ("vs/v1", Element),
    ("vs/v1/t", Token), ("spectrum", Element), ("spectrum/r", Element), ("gi/tok", Token), ("bd", Element),
    ("legacyParam", Element), ("unknownKind", Node), ("unknownKind/x", Element), ("outerNG", NodeGraph),
    ("outerNG/img", Node), ("outerNG/img/tok", Token), ("outerNG/innerBackdrop", Element),
])
def test_element_classes(path, cls):
    el = read_string(EVERY_KIND).descendant(path)
    assert type(el) is cls


@pytest.mark.parametrize(("path", "unknown"), [
    ("lookA", False), ("lookA/ma1", False), ("lookA/ma1/va", False), ("vs/v1", False), ("spectrum/r", False),
    ("legacyParam", False), ("outerNG/innerBackdrop", False), ("outerNG/img", False), ("outerNG/misplacedLook", True),
    ("unknownKind", False), ("unknownKind/x", True), ("gi/udimset", False),
])
def test_unknown_kinds_are_flagged_not_dropped(path, unknown):
    assert is_unknown_kind(read_string(EVERY_KIND).descendant(path)) is unknown


def test_nodegraphs_nest_at_any_depth_inside_documents_and_nodegraphs():
    depth = 40
    text = "<materialx>" + "".join(f'<nodegraph name="g{i}">' for i in range(depth)) + "</nodegraph>" * depth
    doc = read_string(text + "</materialx>")
    el: Element = doc
    for i in range(depth):
        (el,) = el.nodegraphs()
        assert isinstance(el, NodeGraph) and el.name == f"g{i}" and el.depth == i + 1
    assert element_class("nodegraph", "materialx") is NodeGraph
    assert element_class("nodegraph", "nodegraph") is NodeGraph
    assert element_class("multiply", "nodegraph") is Node and element_class("multiply", "materialx") is Node
    assert element_class("multiply", "nodedef") is Element
    assert element_class("xi:include", "materialx") is Include


def test_scope_accessors_list_only_their_kind():
    graph = read_file(SAMPLES / "nested_three_level.mtlx").descendant("topNG")
    assert [n.name for n in graph.nodes()] == ["base", "final"]
    assert [g.name for g in graph.nodegraphs()] == ["midNG"]
    assert [i.name for i in graph.inputs()] == ["tint", "gain"]
    assert [o.name for o in graph.outputs()] == ["topOut", "topPass"]
    assert graph.input("tint").value == "0.5, 0.25, 1" and graph.input("topOut") is None
    assert graph.output_port("topPass").nodegraph == "midNG" and graph.output_port("tint") is None
    assert graph.child("final").category == "multiply"


def test_port_connection_accessors():
    doc = read_file(SAMPLES / "nested_three_level.mtlx")
    mid_in = doc.descendant("topNG/midNG/midIn")
    assert (mid_in.nodename, mid_in.nodegraph, mid_in.output, mid_in.interfacename) == ("base", None, None, None)
    assert mid_in.is_connected
    leaf_in = doc.descendant("topNG/midNG/leafNG/leafIn")
    assert leaf_in.interfacename == "midIn" and leaf_in.is_connected
    assert not doc.descendant("topNG/tint").is_connected
    # An output's own output= (which one of a node) is not a connection by itself; an input's is.
    lone = read_string('<materialx><nodegraph name="g"><output name="o" output="x" /></nodegraph>'
                       '<multiply name="m"><input name="i" output="o" /></multiply></materialx>')
    assert not lone.descendant("g/o").is_connected and lone.descendant("m/i").is_connected


def test_nodedef_and_functional_graph_accessors():
    doc = read_string('<materialx><nodedef name="ND_x" node="x" namespace="ns"><output name="out" type="float" />'
                      '</nodedef><nodegraph name="NG_x" nodedef="ND_x" /></materialx>')
    nd = doc.child("ND_x")
    assert nd.node == "x" and nd.qualified_node == "ns:x"
    assert doc.nodedefs() == [nd]
    assert doc.child("NG_x").is_functional and doc.child("NG_x").nodedef_name == "ND_x"


def test_inherited_attributes_come_from_the_nearest_ancestor():
    doc = read_file(SAMPLES / "nested_inherited_image.mtlx")
    plain = doc.descendant("textureNG/plainNG/img/file")
    raw = doc.descendant("textureNG/rawNG/img/file")
    assert plain.inherited("colorspace") == "srgb_texture" and raw.inherited("colorspace") == "raw"
    assert plain.inherited("fileprefix") == raw.inherited("fileprefix") == "textures/"
    assert plain.inherited("namespace") is None


def test_set_and_remove_keep_order_and_refresh_the_name_index():
    doc = read_string('<materialx><constant name="a" type="float" value="1" /></materialx>')
    el = doc.child("a")
    el.set("value", "2")
    el.set("uiname", "A")
    assert list(el.attrs.items()) == [("name", "a"), ("type", "float"), ("value", "2"), ("uiname", "A")]
    el.set("name", "renamed")
    assert doc.child("a") is None and doc.child("renamed") is el
    el.remove_attr("type")
    assert list(el.attrs) == ["name", "value", "uiname"]
    el.remove_attr("name")
    assert doc.child("renamed") is None


def test_add_and_remove_children_keep_links_and_order():
    doc = Document(attrs={"version": "1.39"})
    b = make_element("constant", {"name": "b"}, doc)
    a = make_element("constant", {"name": "a"}, None)
    doc.add(a, 0)
    c = doc.add(Comment(" note "), 1)
    assert [x.name if isinstance(x, Element) else x.text for x in doc.children] == ["a", " note ", "b"]
    assert a.parent is doc and c.parent is doc and doc.child("a") is a and isinstance(b, Node)
    doc.remove(a)
    assert a.parent is None and doc.child("a") is None and doc.children[0] is c


def test_child_returns_the_first_of_duplicates_and_keeps_both():
    doc = read_file(DATA / "hostile" / "duplicate_names.mtlx")
    graph = doc.child("parentNG")
    first, second = (n for n in graph.nodes())
    assert graph.child("mul") is first and first is not second
    assert (first.line, second.line) == (6, 9)


def test_walk_is_document_order_and_iterative():
    doc = read_file(SAMPLES / "nested_seed.mtlx")
    assert [e.name for e in doc.walk()][:5] == ["", "parentNG", "parentNGInput", "childNG", "childNGInput"]
    # 3,000 levels: far past the recursion limit, so any recursive walk would fail here.
    deep = Document()
    el: Element = deep
    for i in range(3000):
        el = make_element("nodegraph", {"name": f"g{i}"}, el)
    assert sum(1 for _ in deep.walk()) == 3001
    assert el.depth == 3000 and el.name_path.count("/") == 2999 and el.document is deep
    copy = read_string(to_string(deep))
    assert copy == deep


def test_all_documents_and_find_look_beside_each_document_once():
    doc = read_file(DATA / "include" / "diamond_top.mtlx")
    docs = list(doc.all_documents())
    assert len(docs) == 4 and docs[0] is doc
    assert doc.find("ND_double_float") is not None and doc.find("leftConstant") is not None
    assert doc.find("nothing") is None


# -- equality ------------------------------------------------------------------------------------------------------
SEED = (SAMPLES / "nested_seed.mtlx").read_text()


def test_equality_ignores_lines_and_whitespace():
    # Whitespace inside a comment is its content, so the comment goes; whitespace between and inside tags is not.
    base = re.sub(r"<!--.*?-->", "", SEED, flags=re.DOTALL)
    squashed = read_string(re.sub(r">\s+<", "><", base))
    spread = read_string(base.replace("\n", "\n\n").replace(" />", "\n/>").replace('" ', '"\n    '))
    original = read_string(base)
    assert original.child("parentNG").line != spread.child("parentNG").line
    assert first_difference(original, squashed) is None and original == squashed == spread


@pytest.mark.parametrize(("edit", "expected"), [
    (lambda s: s.replace('type="color3" value="1, 1, 0.2"', 'value="1, 1, 0.2" type="color3"'), "order"),
    (lambda s: s.replace('value="1, 1, 0.2"', 'value="1, 1, 0.25"'), "value="),
    (lambda s: s.replace('value="1, 1, 0.2"', 'value="1,1,0.2"'), "value="),
    (lambda s: s.replace('<multiply name="multiplyNode" type="color3">',
                         '<multiply name="multiplyNode" type="color3" extra="1">'), "extra="),
    (lambda s: s.replace("<multiply ", "<add ").replace("</multiply>", "</add>"), "tag"),
    (lambda s: s.replace("(typo fixed)", "(typo kept)"), "comments outside"),
    (lambda s: s.replace('<nodegraph name="childNG">', '<nodegraph name="childNG"><!-- hi -->'), "children"),
    (lambda s: s.replace('<input name="in2" type="color3" value="0.2, 1, 1" />', ""), "children"),
    (lambda s: s.replace('<materialx version="1.39">', '<materialx version="1.39" xmlns:x="urn:x">'), "namespace"),
])
def test_equality_sees_attribute_order_values_comments_children_and_tags(edit, expected):
    a, b = read_string(SEED), read_string(edit(SEED))
    difference = first_difference(a, b)
    assert difference is not None and expected in difference
    assert a != b and not a == b  # noqa: SIM201 - both operators are under test


def test_reordered_children_differ():
    a = read_string('<materialx><constant name="a" /><constant name="b" /></materialx>')
    b = read_string('<materialx><constant name="b" /><constant name="a" /></materialx>')
    assert "name=" in first_difference(a, b)


def test_comment_text_and_position_matter():
    a = read_string("<materialx><!-- x --><constant name='a' /></materialx>")
    b = read_string("<materialx><constant name='a' /><!-- x --></materialx>")
    c = read_string("<materialx><!-- y --><constant name='a' /></materialx>")
    assert a != b and a != c and "comment" in first_difference(a, c)
    assert Comment("x") == Comment("x", line=9) and Comment("x") != Comment("y")
    assert Comment("x") != Element("x")


def test_text_is_compared():
    a = read_string('<materialx><doc name="d">hello</doc></materialx>')
    b = read_string('<materialx><doc name="d">world</doc></materialx>')
    assert "text" in first_difference(a, b)


def test_equality_with_other_types_is_not_implemented():
    el = Element("x")
    assert el.__eq__(3) is NotImplemented and el != 3
    with pytest.raises(TypeError):
        hash(el)


def test_sub_trees_compare_on_their_own():
    a = read_file(SAMPLES / "nested_seed.mtlx").descendant("parentNG/childNG")
    b = read_string(SEED.replace("parentNGInput", "renamed")).descendant("parentNG/childNG")
    assert "interfacename" in first_difference(a, b)
    assert a == read_string(SEED).descendant("parentNG/childNG")


# -- property: any model the API can build survives write -> read -------------------------------------------------
_XML_CHARS = st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00\ufffe\uffff",
                           min_codepoint=0x09).filter(lambda c: c in "\t\n\r" or ord(c) >= 0x20)
_NAMES = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True).filter(lambda n: not n.startswith("xml"))
_TAGS = st.sampled_from(["nodegraph", "input", "output", "multiply", "constant", "look", "token", "custom"])
# Comment text that XML can hold: no "--" and no trailing "-" (the writer's handling of those is tested apart),
# and no "\r": every XML parser turns a carriage return in a comment into "\n", and a comment has no escapes.
_COMMENTS = st.text(_XML_CHARS, max_size=20).filter(lambda t: "--" not in t and not t.endswith("-") and "\r" not in t)


@st.composite
def _trees(draw) -> Document:
    doc = Document(attrs={"version": "1.39"})
    open_elements: list[Element] = [doc]
    for _ in range(draw(st.integers(0, 25))):
        parent = draw(st.sampled_from(open_elements))
        if draw(st.booleans()) and draw(st.booleans()):
            parent.add(Comment(draw(_COMMENTS)))
            continue
        attrs = draw(st.dictionaries(_NAMES, st.text(_XML_CHARS, max_size=12), max_size=4))
        el = make_element(draw(_TAGS), attrs, parent)
        open_elements.append(el)
    return doc


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_trees())
def test_any_built_model_round_trips_through_text(doc):
    text = to_string(doc)
    again = read_string(text, strict=True)
    assert first_difference(doc, again) is None
    assert to_string(again) == text
