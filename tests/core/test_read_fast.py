"""The reader's fast path (read_fast.py) against the general reader: the same model, or no model at all."""

from __future__ import annotations

import pickle

import pytest

from mtlx_core.errors import MtlxError
from mtlx_core.model import NO_NSDECLS, Comment, Document, Element, first_difference
from mtlx_core.read import _Builder, _parse_deep, _parse_with_lxml, _TooDeepError, read_string
from mtlx_core.read_fast import LIBXML2_MAX_DEPTH, read_plain
from mtlx_core.write import to_string
from tests.conftest import CORPUS, DATA, SAMPLES


def _general(data: bytes, filename: str = "x.mtlx") -> Document:
    builder = _Builder(filename)
    _parse_with_lxml(data, filename, builder, False)
    return builder.finish()


def _everything(doc: Document) -> list[tuple]:
    """Every element and comment in document order with what first_difference leaves out: lines and classes."""
    out: list[tuple] = [("#prolog", c.text, c.line) for c in doc.prolog]
    stack: list[Element | Comment] = [doc]
    while stack:
        node = stack.pop()
        out.append((type(node).__name__, node.tag, node.line, node.text,
                    node.parent.tag if node.parent is not None else None))
        if isinstance(node, Element):
            stack.extend(reversed(node.children))
    return out + [("#epilog", c.text, c.line) for c in doc.epilog]


def _assert_same(fast: Document | None, general: Document) -> None:
    assert fast is not None, "the fast path declined a plain document"
    assert first_difference(fast, general) is None, first_difference(fast, general)
    assert _everything(fast) == _everything(general)
    assert (fast.filename, fast.read_issues) == (general.filename, general.read_issues)


def _plain_files() -> list:
    files = sorted(SAMPLES.rglob("*.mtlx")) + sorted(DATA.rglob("*.mtlx"))
    if CORPUS.is_dir():
        files += sorted(CORPUS.rglob("*.mtlx"))
    return files


TRICKY = b"""<?xml version="1.0" encoding="UTF-8"?>
<!-- before, with a < inside -->
<?some-pi with <angle> brackets ?>
<materialx version="1.39"
           colorspace="lin_rec709">
  <!-- a comment with <tags> and - nothing else -->
  <nodegraph name="g" doc="a &gt; b and &lt;c&gt; &amp; &#x41;">
    <constant
        name="c"
        type="float">
      <input name="value" type="float" value="0.5" />
    </constant>
    <output name="o" type="float" nodename="c" />
  </nodegraph>
  <typedef name="t">text &amp; more<![CDATA[ raw <b> ]]> end</typedef>
  <typedef name="u">  padded  </typedef>
  <look name="l">  mixed <!-- c -->  <materialassign name="m" /> tail  </look>
</materialx>
<!-- after -->
"""


def test_every_sample_and_corpus_file_reads_the_same_on_both_paths():
    compared = 0
    for path in _plain_files():
        data = path.read_bytes()
        try:
            general = _general(data, str(path))
        except (MtlxError, _TooDeepError):  # malformed, hostile or too deep: the general reader's business
            continue
        fast = read_plain(data, str(path))
        if fast is None:
            continue  # namespaces, prefixes or recovery: the general reader reads those
        _assert_same(fast, general)
        compared += 1
    assert compared >= 20


def test_text_cdata_comments_instructions_and_multiline_tags_match():
    fast, general = read_plain(TRICKY, "x.mtlx"), _general(TRICKY)
    _assert_same(fast, general)
    assert fast.child("t").text == "text & more raw <b>  end"
    assert fast.child("u").text == "  padded  "
    assert fast.child("l").text == "mixed    tail"
    # A start tag over several lines has the line where it begins.
    assert fast.line == 4 and fast.child("g").child("c").line == 8
    assert fast.child("g").get("doc") == "a > b and <c> & A"


def test_deeper_than_libxml2_allows_is_left_to_the_deep_reader():
    def nested(depth: int) -> bytes:
        return ('<?xml version="1.0"?>\n<materialx version="1.39">\n'
                + "".join(f'<nodegraph name="g{i}">\n' for i in range(depth))
                + "</nodegraph>\n" * depth + "</materialx>\n").encode()

    # Up to the limit the fast path reads it, as libxml2 does; one level more, the deep reader reads it, and so
    # does read_string.
    deepest_plain = nested(LIBXML2_MAX_DEPTH - 1)
    _assert_same(read_plain(deepest_plain, "deep.mtlx"), _general(deepest_plain, "deep.mtlx"))
    deeper = nested(LIBXML2_MAX_DEPTH)
    assert read_plain(deeper, "deep.mtlx") is None
    assert first_difference(read_string(deeper), _parse_deep(deeper, "deep.mtlx", False).finish()) is None


@pytest.mark.parametrize("text", [
    b'<materialx version="1.39" xmlns:xi="http://www.w3.org/2001/XInclude"><xi:include href="a.mtlx"/></materialx>',
    b'<materialx version="1.39"><npr:toon name="t" type="color3"/></materialx>',
    b'<materialx version="1.39"><constant name="c" type="float" my:tag="x"/></materialx>',
    b'<materialx version="1.39" xmlns="urn:x"/>',
    # Attribute names are checked once the parse is done: a prefix or a declaration deep inside counts as well.
    b'<materialx version="1.39"><nodegraph name="g"><constant name="c" type="float" />'
    b'<constant name="d" type="float" xml:lang="en" /></nodegraph></materialx>',
    b'<materialx version="1.39"><nodegraph name="g"><constant name="c" xmlns:my="urn:x" /></nodegraph></materialx>',
    b'<materialx version="1.39"><nodegraph name="g" xmlns="urn:x" /></materialx>',
    b'<materialx version="1.39"><constant name="c" type="float" doc="a <b"/></materialx>',
    b'<materialx version="1.39"><constant name="c"></materialx>',
    b'<notmaterialx version="1.39"/>',
    b"",
])
def test_anything_but_a_plain_document_is_left_to_the_general_reader(text):
    assert read_plain(text, "x.mtlx") is None


def test_the_fast_path_sets_every_field_of_every_element_class():
    doc = read_plain(TRICKY, "x.mtlx")
    for el in doc.walk():
        slots = {name for cls in type(el).__mro__ for name in getattr(cls, "__slots__", ())}
        assert all(hasattr(el, name) for name in slots), (el, [n for n in slots if not hasattr(el, n)])


def test_read_elements_share_one_read_only_empty_declaration_mapping():
    doc = read_string(TRICKY)
    assert all(el.nsdecls is NO_NSDECLS for el in doc.walk())
    with pytest.raises(TypeError):
        doc.nsdecls["xi"] = "urn:x"
    assert NO_NSDECLS == {}
    # Pickled (the library's disk cache) and copied, it stays the one shared mapping.
    assert pickle.loads(pickle.dumps(doc)).child("g").nsdecls is NO_NSDECLS


def test_a_fast_read_writes_back_as_the_general_read_does():
    fast, general = read_plain(TRICKY, "x.mtlx"), _general(TRICKY)
    fast.xml_declaration = general.xml_declaration = '<?xml version="1.0" encoding="UTF-8"?>'
    assert to_string(fast) == to_string(general)
