"""Read -> write -> read over every real document we have: the corpus, MaterialX's own libraries, our samples.

Three checks per file: the re-read model is equal; the written text is the original after whitespace
normalisation (lxml C14N of both, whitespace-only text stripped); and every element keeps its attribute order.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest
from lxml import etree

from mtlx_core.model import Document, first_difference
from mtlx_core.read import read_file, read_string
from mtlx_core.write import to_string
from tests.conftest import CORPUS, DATA, ROOT, SAMPLES, corpus_files, materialx_library_files


def _params(files: list[Path], root: Path, what: str, marks=()) -> list:
    if not files:
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"{what} not available"))]
    return [pytest.param(p, id=p.relative_to(root).as_posix(), marks=marks) for p in files]


def _common_root(files: list[Path]) -> Path:
    root = files[0].parent
    while not all(root in f.parents for f in files):
        root = root.parent
    return root


CORPUS_FILES = _params(corpus_files(), CORPUS, "the corpus")
_LIBRARY = materialx_library_files()
# The whole of MaterialX's libraries (stdlib_defs.mtlx, stdlib_ng.mtlx, … 3/4 of the time of this file) is a slow sweep.
LIBRARY_FILES = _params(_LIBRARY, _common_root(_LIBRARY) if _LIBRARY else ROOT, "the MaterialX package",
                        marks=pytest.mark.slow)
OUR_FILES = _params(sorted(SAMPLES.glob("*.mtlx")) + sorted(p for p in (DATA / "include").rglob("*.mtlx")
                                                           if p.name in {"main.mtlx", "defs.mtlx", "graphs.mtlx",
                                                                         "leaf.mtlx", "diamond_top.mtlx"}),
                    ROOT, "samples")
ALL_FILES = CORPUS_FILES + LIBRARY_FILES + OUR_FILES

_SAFE = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=True,
                        remove_comments=False)


def _well_formed(data: bytes, prefixes: set[str]) -> bytes:
    """Declare MaterialX namespace prefixes that the file uses undeclared, so that lxml can parse it at all."""
    if not prefixes:
        return data
    decls = "".join(f' xmlns:{p}="urn:test:{p}"' for p in sorted(prefixes))
    return re.sub(rb"<materialx\b", b"<materialx" + decls.encode(), data, count=1)


def _c14n(data: bytes) -> bytes:
    root = etree.fromstring(data, _SAFE)
    for el in root.iter():
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    tree = root.getroottree()
    for sibling in (*root.itersiblings(preceding=True), *root.itersiblings()):
        sibling.tail = None
    return etree.tostring(tree, method="c14n", with_comments=True)


def _attribute_orders(data: bytes) -> list[tuple[str, list[str]]]:
    root = etree.fromstring(data, _SAFE)
    return [(el.tag, list(el.attrib.keys())) for el in root.iter() if isinstance(el.tag, str)]


def _undeclared_prefixes(doc) -> set[str]:
    return {re.search(r"prefix '([^']+)'", i.message).group(1) for i in doc.read_issues if i.code == "recovered-prefix"}


@functools.cache
def _read_and_write(path: Path) -> tuple[Document, str]:
    """A file's model and its written text, read once for the three checks (none of which edits the model)."""
    doc = read_file(path)
    return doc, to_string(doc)


@pytest.fixture(scope="module", autouse=True)
def _forget_the_models():
    yield
    _read_and_write.cache_clear()  # a hundred models kept alive would slow every later garbage collection


@pytest.mark.parametrize("path", ALL_FILES)
def test_read_write_read_gives_an_equal_model(path):
    doc, text = _read_and_write(path)
    again = read_string(text, filename=str(path))
    assert first_difference(doc, again) is None
    assert [str(i) for i in again.read_issues] == [str(i) for i in doc.read_issues]
    # And the second write is the first: writing is a fixed point after one pass.
    assert to_string(again) == text


@pytest.mark.parametrize("path", ALL_FILES)
def test_written_text_is_the_original_after_whitespace_normalisation(path):
    doc, text = _read_and_write(path)
    prefixes = _undeclared_prefixes(doc)  # toon_shade.mtlx: not namespace-well-formed, see below
    original = _well_formed(path.read_bytes(), prefixes)
    written = _well_formed(text.encode("utf-8"), prefixes)
    assert _c14n(written) == _c14n(original)


@pytest.mark.parametrize("path", ALL_FILES)
def test_every_element_keeps_its_attribute_order(path):
    doc, text = _read_and_write(path)
    prefixes = _undeclared_prefixes(doc)
    original = _attribute_orders(_well_formed(path.read_bytes(), prefixes))
    written = _attribute_orders(_well_formed(text.encode("utf-8"), prefixes))
    assert written == original
    # The model agrees with lxml's view of the original, element by element (lxml spells a prefixed attribute
    # '{uri}local', the model 'prefix:local': the local names are compared).
    model = [[k.split(":")[-1] for k in el.attrs] for el in doc.walk()]
    assert model == [[k.split("}")[-1] for k in keys] for _, keys in original]


def test_toon_shade_round_trip_keeps_its_meaning():
    """toon_shade.mtlx uses the prefix ``npr_test:`` without declaring it: lxml can't parse it as it stands, so its
    round trip is judged on the model, which recovery mode reads with one warning."""
    path = CORPUS / "resources" / "Materials" / "TestSuite" / "nprlib" / "toon_shade.mtlx"
    if not path.is_file():
        pytest.skip("corpus absent")
    with pytest.raises(etree.XMLSyntaxError):
        etree.fromstring(path.read_bytes(), _SAFE)
    doc = read_file(path)
    text = to_string(doc)
    with pytest.raises(etree.XMLSyntaxError):  # written back as it was: still the same not-quite-XML
        etree.fromstring(text.encode(), _SAFE)
    again = read_string(text)
    assert again == doc and len(again.read_issues) == 1
    assert again.child("toon_shade1").tag == "npr_test:toon_shade"
    assert [line for line in text.splitlines() if "npr_test" in line] == \
        [line for line in path.read_text().splitlines() if "npr_test" in line]


def test_the_round_trip_checks_can_fail():
    """The normalised comparison is strict enough to catch a one-character change, a dropped comment or a swap."""
    original = (SAMPLES / "nested_seed.mtlx").read_bytes()
    assert _c14n(original.replace(b'value="0.2, 1, 1"', b'value="0.2, 1, 2"')) != _c14n(original)
    assert _c14n(re.sub(rb"<!--.*?-->", b"", original, flags=re.DOTALL)) != _c14n(original)
    swapped = original.replace(b'name="in1" type="color3"', b'type="color3" name="in1"')
    assert _attribute_orders(swapped) != _attribute_orders(original)
    assert _c14n(re.sub(rb">\s+<", b"><", original)) == _c14n(original)


def test_corpus_and_library_are_there_when_expected():
    # Guards against the parametrisations silently collapsing to a skip on a machine that has both.
    if CORPUS.is_dir():
        assert len(corpus_files()) >= 90
    if materialx_library_files():
        assert any(p.name == "stdlib_defs.mtlx" for p in materialx_library_files())
