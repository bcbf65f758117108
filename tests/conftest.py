"""Shared fixtures: where the repository, samples and the shared corpus are."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
DATA = ROOT / "tests" / "data"
CORPUS = ROOT.parent / "shared" / "corpus" / "materialx"


def corpus_files() -> list[Path]:
    """Every corpus document, or an empty list when ../shared is absent (tests then skip)."""
    return sorted(CORPUS.rglob("*.mtlx")) if CORPUS.is_dir() else []


def materialx_library_files() -> list[Path]:
    """Every .mtlx in the PyMaterialX package's libraries/ folder."""
    try:
        import MaterialX
    except ImportError:
        return []
    root = Path(MaterialX.__file__).parent / "libraries"
    return sorted(root.rglob("*.mtlx"))


def require_corpus() -> None:
    if not CORPUS.is_dir():
        pytest.skip("../shared/corpus/materialx is not present")


@pytest.fixture(scope="session")
def library():
    from mtlx_core.library import load_library

    return load_library()
