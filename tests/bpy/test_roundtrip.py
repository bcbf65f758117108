"""mtlx -> Blender -> mtlx: every sample, test document and corpus file that imports with no placeholder comes back
equal to what was read.

Equality is the core model's structural equality (tags, attribute names, values and order, children in order,
comments), which ignores only whitespace and source lines. No other normalisation is needed for an unedited
import: values keep their spelling unless Blender holds a different number. (The documented normalisations
apply after edits: an edited value is written in canonical number formatting, and an input left at its
type's zero where the document set none stays unset.)
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import ROOT, reset_blender
from tests.conftest import CORPUS, DATA, corpus_files

pytestmark = pytest.mark.bpy
SOURCES = sorted((ROOT / "samples").glob("*.mtlx")) + sorted(DATA.glob("eval/*.mtlx")) + \
    sorted(DATA.glob("flatten/*.mtlx")) + corpus_files()


def _id(path):
    return str(path.relative_to(CORPUS)) if CORPUS in path.parents else str(path.relative_to(ROOT))


@pytest.mark.parametrize("path", SOURCES, ids=_id)
def test_import_then_export_gives_the_document_back(path, tmp_path):
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.roundtrip import anchored
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.upgrade import upgrade_document

    reset_blender()
    report, result = import_materialx(str(path))
    if result is None:
        pytest.skip(f"does not import: {report.errors[0]}")
    if report.unsupported:
        pytest.skip(f"{len(report.unsupported)} unsupported node(s): not covered by the round-trip promise")
    materials, groups = imported_from(report.source)
    out = tmp_path / path.name
    export = export_materialx(out, materials, groups, source=report.source)
    assert export.unsupported == []
    original = read_file(path)
    upgrade_document(original)  # an older document comes back as the 1.39 document the import built
    exported = read_file(out, search_paths=[path.parent])
    # Relative file names are rebased for the export's folder: compare the files they name.
    assert first_difference(anchored(original), anchored(exported)) is None
