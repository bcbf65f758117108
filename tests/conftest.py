"""Shared fixtures: where the repository, samples and the shared corpus are; the `slow` marker; the CLI runner.

Fast feedback: ``pytest -m "not slow" tests/core tests/table`` runs in well under 30 s. Tests that are slow by
nature (5,000-level nesting, long chains, hypothesis properties with many examples, whole-corpus sweeps, the
command line run in a real process) carry ``@pytest.mark.slow``; a plain ``pytest`` (scripts/test.sh, CI) runs
them all, since a marker only deselects when ``-m`` asks it to.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
DATA = ROOT / "tests" / "data"
CORPUS = ROOT.parent / "shared" / "corpus" / "materialx"


def pytest_configure(config: pytest.Config) -> None:
    # Registered here, not in pyproject.toml, so that --strict-markers accepts it wherever the suite is run from.
    config.addinivalue_line(
        "markers", "slow: slow by nature (scale, properties, whole-corpus sweeps, real processes); "
                   "deselect with -m \"not slow\" for fast feedback, a plain run includes them")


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


# -- the core's command line, in a real process or in this one -----------------------------------------------------
CliRunner = Callable[..., subprocess.CompletedProcess]


def _decode(data: bytes) -> str:
    """Bytes a process wrote, read back as ``subprocess.run(text=True, errors="replace")`` reads them (universal
    newlines included)."""
    return io.TextIOWrapper(io.BytesIO(data), encoding="utf-8", errors="replace").read()


def run_mtlx_core_process(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m mtlx_core ARGS`` in a real process, from the repository root."""
    return subprocess.run([sys.executable, "-m", "mtlx_core", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, encoding="utf-8", errors="replace", timeout=timeout, check=False)


def run_addon_cli(*args: str | Path, cwd: str | Path = ROOT, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python addon/cli.py ARGS`` in a real process (what a pipeline runs), from `cwd`."""
    return subprocess.run([sys.executable, str(ROOT / "addon" / "cli.py"), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, check=False)


def run_mtlx_core_in_process(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """The same call through ``mtlx_core.cli.main(argv)`` in this process: same working folder, same exit status
    (argparse's SystemExit included), stdout encoded strictly as UTF-8 and stderr with backslashreplace as a real
    process's streams are, and both read back like ``run_mtlx_core_process`` reads them. An exception escaping
    ``main`` (what a real process would print as a traceback) propagates and fails the test. `timeout` is
    accepted for the same signature and not enforced."""
    from mtlx_core import cli

    out, err = io.BytesIO(), io.BytesIO()
    stdout = io.TextIOWrapper(out, encoding="utf-8", errors="strict", write_through=True)
    stderr = io.TextIOWrapper(err, encoding="utf-8", errors="backslashreplace", write_through=True)
    argv = [str(a) for a in args]
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            status = cli.main(argv)
        except SystemExit as exc:  # argparse: --help (0) and usage errors (2)
            status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        finally:
            stdout.flush()
            stderr.flush()
    return subprocess.CompletedProcess([sys.executable, "-m", "mtlx_core", *argv], status, _decode(out.getvalue()),
                                       _decode(err.getvalue()))


@pytest.fixture(params=[pytest.param(run_mtlx_core_in_process, id="in-process"),
                        pytest.param(run_mtlx_core_process, id="process", marks=pytest.mark.slow)])
def mtlx_core_cli(request) -> CliRunner:
    """Run ``python -m mtlx_core ARGS`` and return the CompletedProcess: each test that takes this runs once through
    ``cli.main`` in this process (fast) and once in a real process (marked slow)."""
    return request.param


def nodedef_values(nd) -> dict:
    """A nodedef's own input defaults as parsed values (strings, filenames and shaders left out): what the
    mapping tests feed the surface and utility conversions."""
    from mtlx_core.values import parse_value

    out = {}
    for inp in nd.inputs():
        if "value" in inp.attrs and inp.type not in ("string", "filename") and not inp.type.endswith("shader"):
            out[inp.name] = parse_value(inp.type, inp.attrs["value"])
    return out
