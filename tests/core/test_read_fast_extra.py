"""The fast reader (read_fast.py) on what its shortcuts must not change: each element's line (the line its start
tag begins on, as expat counts it: LF, CR LF and a lone CR each end a line) and its class in every kind of parent."""

from __future__ import annotations

import xml.parsers.expat

import pytest

from mtlx_core.model import Comment, Element
from mtlx_core.read_fast import LIBXML2_MAX_DEPTH, read_plain
from tests.core.test_read_fast import _everything, _general

BODY = (
    '<?xml version="1.0"?>\n<!-- top -->\n<materialx version="1.39">\n'
    '  <nodegraph name="g">\n    <constant\n        name="c"\n        type="float">\n'
    '      <input name="value" type="float" value="0.5" />\n    </constant>\n'
    '    <!-- inside -->\n\n\n    <output name="o" type="float" nodename="c" /></nodegraph>'
    '<look name="l"><materialassign name="m" /></look>\n</materialx>\n'
)


def _expat_lines(data: bytes) -> list[tuple[str, int]]:
    """Each start tag and comment with the line expat reports while it parses."""
    out: list[tuple[str, int]] = []
    parser = xml.parsers.expat.ParserCreate()
    parser.StartElementHandler = lambda tag, _attrs: out.append((tag, parser.CurrentLineNumber))
    parser.CommentHandler = lambda _text: out.append(("#comment", parser.CurrentLineNumber))
    parser.Parse(data, True)
    return out


def _model_lines(data: bytes) -> list[tuple[str, int]]:
    doc = read_plain(data, "x.mtlx")
    assert doc is not None
    out = [("#comment", c.line) for c in doc.prolog]
    stack: list[Element | Comment] = [doc]
    while stack:
        node = stack.pop()
        out.append(("#comment" if isinstance(node, Comment) else node.tag, node.line))
        if isinstance(node, Element):
            stack.extend(reversed(node.children))
    return out + [("#comment", c.line) for c in doc.epilog]


@pytest.mark.parametrize("ending", ["\n", "\r\n", "\r"])
def test_every_element_and_comment_has_the_line_expat_counts(ending):
    data = BODY.replace("\n", ending).encode()
    assert _model_lines(data) == _expat_lines(data)


def test_mixed_line_ends_and_a_multiline_tag():
    data = BODY.replace("\n", "\r\n", 3).replace("\n\n", "\r\r").encode()
    lines = _model_lines(data)
    assert lines == _expat_lines(data)
    # The constant's start tag spans three lines; its line is the first.
    assert ("constant", 5) in lines


def test_lines_past_65535_and_with_text():
    # Many lines, text in an element (the reader's other handler) and one long last line.
    filler = "".join(f'    <input name="i{i}" type="float" value="{i}" />\n' for i in range(70_000))
    looks = '<look name="l" />' * 3
    data = (f'<materialx version="1.39">\n  <constant name="c" type="float">\n{filler}  </constant>\n'
            f'  <typedef name="t">some text</typedef>{looks}\n</materialx>\n').encode()
    lines = _model_lines(data)
    assert lines == _expat_lines(data)
    assert lines[-1] == ("look", 70_004)


def test_classes_by_parent_match_the_general_reader():
    # Nodes under the document and graphs, ports under nodes, nodedefs and graphs; elements under plain elements,
    # including a stray <materialx> inside another element, whose children are nodes by its tag (<custom> is a
    # plain element under a look, a node there).
    data = (b'<materialx version="1.39">\n'
            b'  <multiply name="m" type="float"><input name="in1" type="float" value="1" /></multiply>\n'
            b'  <nodegraph name="g"><add name="a" type="float" /><output name="o" type="float" nodename="a" />'
            b'<token name="t" type="string" value="x" /></nodegraph>\n'
            b'  <nodedef name="ND_x" node="x"><input name="i" type="float" /><output name="out" type="float" />'
            b'</nodedef>\n'
            b'  <look name="l"><materialassign name="ma" /><custom name="c" /></look>\n'
            b'  <typedef name="t2"><member name="m1" type="float" /></typedef>\n'
            b'  <look name="l2"><materialx><custom name="m2" type="float" /><input name="i2" type="float" />'
            b'</materialx><custom name="c2" /></look>\n'
            b'  <material name="legacy"><shaderref name="s"><bindinput name="b" type="float" value="1" /></shaderref>'
            b'</material>\n'
            b'</materialx>\n')
    fast = read_plain(data, "x.mtlx")
    general = _general(data)
    assert _everything(fast) == _everything(general)
    stray = fast.child("l2").children[0]
    assert [type(c).__name__ for c in stray.children] == ["Node", "Input"]
    assert type(fast.child("l").child("c")).__name__ == "Element"


def test_repeated_input_values_are_one_string():
    # What keeps a large document's peak memory down: an input's name, type and connections, repeated thousands
    # of times, are one string object each; values are read as written all the same.
    data = (b'<materialx version="1.39">\n  <nodegraph name="g">\n'
            + b"".join(b'    <multiply name="m%d" type="color3"><input name="in1" type="color3" interfacename="tint" />'
                       b'</multiply>\n' % i for i in range(3))
            + b"  </nodegraph>\n</materialx>\n")
    inputs = [node.children[0] for node in read_plain(data, "x.mtlx").child("g").children]
    assert [i.attrs for i in inputs] == [{"name": "in1", "type": "color3", "interfacename": "tint"}] * 3
    for key in ("name", "type", "interfacename"):
        assert len({id(i.attrs[key]) for i in inputs}) == 1, key


@pytest.mark.parametrize("closed_before", [False, True])
def test_the_depth_limit_holds_after_closed_siblings_too(closed_before):
    # The depth is checked only on a start tag that follows no end tag (only those go deeper): a deepest element
    # after a closed sibling at its level is held to the same limit.
    def nested(depth: int) -> bytes:
        sibling = '<nodegraph name="s" />\n' if closed_before else ""
        return ('<?xml version="1.0"?>\n<materialx version="1.39">\n'
                + "".join(f'<nodegraph name="g{i}">\n' for i in range(depth - 1)) + sibling
                + f'<nodegraph name="g{depth - 1}">\n' + "</nodegraph>\n" * depth + "</materialx>\n").encode()

    assert read_plain(nested(LIBXML2_MAX_DEPTH - 1), "deep.mtlx") is not None
    assert read_plain(nested(LIBXML2_MAX_DEPTH), "deep.mtlx") is None
