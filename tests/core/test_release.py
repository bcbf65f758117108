"""A released document is freed by reference counting alone: nothing a read makes holds a cycle once the document
is released (the import releases it, so that no pass of the cycle collector has to find it later)."""

from __future__ import annotations

import gc

import pytest

from mtlx_core.model import paused_collection
from mtlx_core.read import read_file

PLAIN = '<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="g">\n' \
        '    <constant name="c" type="float"><input name="value" type="float" value="0.5" /></constant>\n' \
        '    <!-- a comment -->\n    <output name="o" type="float" nodename="c" />\n  </nodegraph>\n</materialx>\n'
# A namespace declaration sends the document to the general reader (libxml2).
GENERAL = PLAIN.replace('<materialx version="1.39">', '<materialx version="1.39" xmlns:x="urn:x">')


def _deep(levels: int) -> str:
    # Deeper than libxml2 reads: the general reader's own expat path.
    opened = "".join(f'<nodegraph name="g{i}">' for i in range(levels))
    return f'<?xml version="1.0"?>\n<materialx version="1.39">{opened}{"</nodegraph>" * levels}</materialx>\n'


@pytest.mark.parametrize("text", [PLAIN, GENERAL, _deep(2100)], ids=["plain", "general", "deeper-than-libxml2"])
def test_a_released_document_leaves_no_cycle(tmp_path, text):
    (tmp_path / "inc.mtlx").write_text(PLAIN.replace('"g"', '"h"'))
    path = tmp_path / "doc.mtlx"
    include = '<xi:include href="inc.mtlx" xmlns:xi="http://www.w3.org/2001/XInclude" /></materialx>'
    path.write_text(text.replace("</materialx>", include) if text is GENERAL else text)
    gc.collect()
    with paused_collection():
        doc = read_file(str(path))
        assert doc.children
        doc.release()
        del doc
        assert gc.collect() == 0


def test_an_unreleased_document_is_a_cycle(tmp_path):
    """What release() is for (and that the test above can fail): children and parents refer to each other."""
    path = tmp_path / "doc.mtlx"
    path.write_text(PLAIN)
    gc.collect()
    with paused_collection():
        doc = read_file(str(path))
        del doc
        assert gc.collect() > 0
