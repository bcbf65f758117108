"""Every corpus document imports into Blender with success or a clear error, never a crash."""

from __future__ import annotations

import pytest

from tests.bpy.harness import bridge, reset_blender
from tests.conftest import CORPUS, corpus_files

pytestmark = pytest.mark.bpy
_results: dict[str, int] = {}


@pytest.mark.parametrize("path", corpus_files(), ids=lambda p: str(p.relative_to(CORPUS)))
def test_corpus_file_imports_or_fails_clearly(path):
    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    report, result = import_materialx(str(path))
    if result is None:
        assert report.errors, "a failed import must say why"
        assert all(":" in line and "error" in line for line in report.errors)
        _results[str(path)] = -1
    else:
        _results[str(path)] = len(report.unsupported)


def test_corpus_summary(capsys):
    if not _results:
        pytest.skip("corpus not present or not run")
    clean = sum(1 for v in _results.values() if v == 0)
    failed = sum(1 for v in _results.values() if v < 0)
    with capsys.disabled():
        print(f"\ncorpus import: {len(_results)} files, {clean} with zero unsupported nodes, "
              f"{failed} refused with a clear error")
