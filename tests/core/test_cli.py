"""The command-line contract of ``python -m mtlx_core``: exit codes, the one-line message format, no tracebacks.

Exit codes: 0 clean, 1 a document has errors, 2 usage errors and unreadable files. Every message a user sees is
``FILE:LINE: error|warning|info: MESSAGE (name_path)``.

Each contract test runs twice (the ``run`` fixture): through ``cli.main(argv)`` in this process, which is fast, and
in a real ``python -m mtlx_core`` process, marked slow. Two fast tests (``test_the_real_process_*``) always run in a
real process, so the fast run still sees the real exit codes and the absence of tracebacks; the 5,000-level ones run
only in a real process, and are slow.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from mtlx_core import cli
from mtlx_core.read import read_file
from mtlx_core.write import to_string
from tests.conftest import CORPUS, DATA, ROOT, SAMPLES, run_mtlx_core_process

HOSTILE = DATA / "hostile"
INCLUDE = DATA / "include"
TOON_SHADE = CORPUS / "resources" / "Materials" / "TestSuite" / "nprlib" / "toon_shade.mtlx"
ISSUE_RE = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<severity>error|warning|info): (?P<message>.+?)"
                      r"(?: \((?P<name_path>[^()]*)\))?$")


@pytest.fixture
def run(mtlx_core_cli):
    """``python -m mtlx_core ARGS``: through ``cli.main`` in this process, and again in a real process (slow)."""
    return mtlx_core_cli


def rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _needs_validate():
    pytest.importorskip("mtlx_core.validate")


def _issue_lines(text: str) -> list[re.Match]:
    lines = [line for line in text.splitlines() if line.strip()]
    matches = [ISSUE_RE.match(line) for line in lines]
    assert all(matches), f"lines not in FILE:LINE: severity: MESSAGE form: {lines}"
    return matches


def _no_traceback(proc: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr[-2000:]


def _hostile_params(folder: Path) -> list:
    params = []
    for path in sorted(folder.rglob("*.mtlx")):
        params.append(pytest.param(path, id=path.relative_to(DATA).as_posix()))
    return params


# -- validate ------------------------------------------------------------------------------------------------------
def test_samples_validate_clean(run):
    _needs_validate()
    proc = run("validate", *sorted(rel(p) for p in SAMPLES.glob("*.mtlx")))
    _no_traceback(proc)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert not [m for m in _issue_lines(proc.stdout) if m["severity"] == "error"]


def test_validate_reports_duplicate_sibling_names_with_line_and_name_path(run):
    _needs_validate()
    proc = run("validate", rel(HOSTILE / "duplicate_names.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 1
    errors = [m for m in _issue_lines(proc.stdout) if m["severity"] == "error"]
    assert errors, proc.stdout
    dup = next(m for m in errors if "mul" in m["message"])
    assert dup["file"] == rel(HOSTILE / "duplicate_names.mtlx")
    assert dup["line"] in {"6", "9"} and dup["name_path"] == "parentNG/mul"


def test_validate_reports_the_seed_typo_at_its_line(run):
    _needs_validate()
    proc = run("validate", rel(HOSTILE / "seed_typo.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 1
    (issue,) = _issue_lines(proc.stdout)
    assert (issue["file"], issue["line"], issue["severity"]) == (rel(HOSTILE / "seed_typo.mtlx"), "16", "error")
    assert "space" in issue["message"]


def test_validate_prints_recovery_warnings_and_strict_refuses(run):
    _needs_validate()
    proc = run("validate", rel(HOSTILE / "unescaped_lt.mtlx"))
    _no_traceback(proc)
    warnings = [m for m in _issue_lines(proc.stdout) if m["severity"] == "warning"]
    assert [(m["line"], "'<'" in m["message"]) for m in warnings][:1] == [("6", True)]
    strict = run("validate", "--strict", rel(HOSTILE / "unescaped_lt.mtlx"))
    assert strict.returncode == 1
    assert _issue_lines(strict.stdout)[0]["line"] == "6"


def test_validate_toon_shade_warns_and_strict_refuses(run):
    _needs_validate()
    if not TOON_SHADE.is_file():
        pytest.skip("corpus absent")
    proc = run("validate", TOON_SHADE)
    _no_traceback(proc)
    assert any(m["line"] == "19" and m["severity"] == "warning" and "npr_test" in m["message"]
               for m in _issue_lines(proc.stdout))
    strict = run("validate", "--strict", TOON_SHADE)
    assert strict.returncode == 1 and _issue_lines(strict.stdout)[0]["line"] == "19"


@pytest.mark.parametrize("target", ["tests/data/no_such_file.mtlx", "tests/data"])
def test_validate_unreadable_files_are_usage_errors(target, run):
    _needs_validate()
    proc = run("validate", target)
    _no_traceback(proc)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"{target}: error: ")


def test_validate_keeps_going_and_exits_with_the_worst_status(run):
    _needs_validate()
    proc = run("validate", rel(SAMPLES / "nested_seed.mtlx"), "tests/data/no_such_file.mtlx",
               rel(HOSTILE / "seed_typo.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 2
    assert rel(HOSTILE / "seed_typo.mtlx") + ":16: error:" in proc.stdout


def test_validate_reports_an_include_error_and_goes_on_to_the_next_file(run):
    _needs_validate()
    proc = run("validate", rel(INCLUDE / "missing.mtlx"), rel(HOSTILE / "duplicate_names.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 1
    files = {m["file"] for m in _issue_lines(proc.stdout)}
    assert files == {rel(INCLUDE / "missing.mtlx"), rel(HOSTILE / "duplicate_names.mtlx")}


def test_validate_with_a_search_path_resolves_includes(run):
    _needs_validate()
    assert run("validate", rel(INCLUDE / "uses_search_path.mtlx")).returncode == 1
    proc = run("validate", "--search-path", rel(INCLUDE / "searchpath"), rel(INCLUDE / "uses_search_path.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow  # a real process only: its own stack, as a user's
def test_validate_a_document_5000_levels_deep(tmp_path):
    _needs_validate()
    path = tmp_path / "deep.mtlx"
    path.write_text(_nested_document(5000))
    proc = run_mtlx_core_process("validate", path)
    _no_traceback(proc)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]


@pytest.mark.parametrize("path", _hostile_params(HOSTILE) + _hostile_params(INCLUDE))
def test_validate_never_shows_a_traceback(path, run):
    _needs_validate()
    proc = run("validate", rel(path))
    _no_traceback(proc)
    assert proc.returncode in (0, 1), proc.stderr
    for line in (proc.stdout + proc.stderr).splitlines():
        assert ISSUE_RE.match(line), line
    # Nothing from the files the attacks point at is ever printed.
    assert "root:x:" not in proc.stdout + proc.stderr


@pytest.mark.slow  # a real process
def test_the_real_process_validates_every_hostile_file_without_a_traceback():
    """The whole of test_validate_never_shows_a_traceback in one real process: validate keeps going file after file
    and exits with the worst status, so 1 here means no file was a usage error and none escaped as a traceback."""
    _needs_validate()
    files = [rel(p.values[0]) for p in _hostile_params(HOSTILE) + _hostile_params(INCLUDE)]
    proc = run_mtlx_core_process("validate", *files)
    _no_traceback(proc)
    assert proc.returncode == 1, proc.stderr
    lines = (proc.stdout + proc.stderr).splitlines()
    for line in lines:
        assert ISSUE_RE.match(line), line
    assert {ISSUE_RE.match(line)["file"] for line in lines} >= {rel(HOSTILE / "seed_typo.mtlx"),
                                                                  rel(INCLUDE / "missing.mtlx")}
    assert "root:x:" not in proc.stdout + proc.stderr


@pytest.mark.slow  # a real process
def test_the_real_process_exits_0_on_a_clean_file_and_2_on_a_usage_error():
    clean = run_mtlx_core_process("info", rel(SAMPLES / "nested_seed.mtlx"))
    _no_traceback(clean)
    assert clean.returncode == 0 and clean.stdout.startswith(f"{rel(SAMPLES / 'nested_seed.mtlx')}: MaterialX ")
    usage = run_mtlx_core_process("frobnicate")
    _no_traceback(usage)
    assert usage.returncode == 2 and "usage:" in usage.stderr and "error:" in usage.stderr


@pytest.mark.parametrize("path", _hostile_params(HOSTILE) + _hostile_params(INCLUDE))
def test_info_and_format_never_raise(path, capsys):
    # In-process for speed: an exception escaping cli.main is exactly what would print a traceback.
    for argv in (["info", str(path)], ["info", "--json", str(path)], ["format", str(path), "-o", "-"]):
        status = cli.main(argv)
        _, err = capsys.readouterr()
        assert status in (0, 1), (argv, err)
        if status == 1:
            assert ISSUE_RE.match(err.strip().splitlines()[-1]), err


# -- usage errors --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [[], ["frobnicate"], ["validate"], ["format", "samples/nested_seed.mtlx"],
                                  ["info"], ["info", "samples/nested_seed.mtlx", "--bogus"]])
def test_usage_errors_exit_2(args, run):
    proc = run(*args)
    _no_traceback(proc)
    assert proc.returncode == 2
    assert "usage:" in proc.stderr and "error:" in proc.stderr


@pytest.mark.parametrize("command", ["info", "format"])
def test_unreadable_files_exit_2(command, tmp_path, run):
    extra = ["-o", "-"] if command == "format" else []
    for target in (tmp_path / "missing.mtlx", tmp_path):
        proc = run(command, target, *extra)
        _no_traceback(proc)
        assert proc.returncode == 2
        assert proc.stderr.startswith(f"{target}: error: ")


def test_help_exits_0(run):
    proc = run("--help")
    assert proc.returncode == 0 and "validate" in proc.stdout and "format" in proc.stdout


# -- format --------------------------------------------------------------------------------------------------------
def test_format_to_a_file_writes_the_lossless_text(tmp_path, run):
    out = tmp_path / "out.mtlx"
    proc = run("format", rel(SAMPLES / "nested_three_level.mtlx"), "-o", out)
    _no_traceback(proc)
    assert proc.returncode == 0 and proc.stdout == ""
    assert out.read_text() == to_string(read_file(SAMPLES / "nested_three_level.mtlx"))
    assert [p.name for p in tmp_path.iterdir()] == ["out.mtlx"]


def test_format_to_stdout(run):
    proc = run("format", rel(SAMPLES / "nested_seed.mtlx"), "-o", "-")
    assert proc.returncode == 0
    assert proc.stdout == (SAMPLES / "nested_seed.mtlx").read_text()


def test_format_canonical_values(tmp_path, run):
    src = tmp_path / "in.mtlx"
    src.write_text('<?xml version="1.0"?>\n<materialx version="1.39">\n  <constant name="c" type="color3">\n'
                   '    <input name="value" type="color3" value="1.0, 0.50, 2" />\n  </constant>\n</materialx>\n')
    plain = run("format", src, "-o", "-")
    assert 'value="1.0, 0.50, 2"' in plain.stdout
    canonical = run("format", "--canonical-values", src, "-o", "-")
    assert canonical.returncode == 0 and 'value="1, 0.5, 2"' in canonical.stdout


def test_format_prints_recovery_warnings_on_stderr_and_keeps_stdout_clean(run):
    proc = run("format", rel(HOSTILE / "unescaped_lt.mtlx"), "-o", "-")
    assert proc.returncode == 0
    (warning,) = _issue_lines(proc.stderr)
    assert warning["severity"] == "warning" and warning["line"] == "6"
    assert 'value="grid.&lt;UDIM>.png"' in proc.stdout


def test_format_of_a_malformed_file_exits_1_without_writing(tmp_path, run):
    out = tmp_path / "out.mtlx"
    proc = run("format", rel(HOSTILE / "seed_typo.mtlx"), "-o", out)
    _no_traceback(proc)
    assert proc.returncode == 1 and not out.exists()
    assert _issue_lines(proc.stderr)[0]["line"] == "16"


def test_format_over_an_existing_file_replaces_it(tmp_path, run):
    out = tmp_path / "out.mtlx"
    out.write_text("old")
    assert run("format", rel(SAMPLES / "nested_seed.mtlx"), "-o", out).returncode == 0
    assert out.read_text() == (SAMPLES / "nested_seed.mtlx").read_text()


@pytest.mark.parametrize("where", ["missing_folder/out.mtlx", "."])
def test_format_to_an_unwritable_output_is_a_clean_error(tmp_path, where, run):
    out = tmp_path / where
    proc = run("format", rel(SAMPLES / "nested_seed.mtlx"), "-o", out)
    _no_traceback(proc)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"{out}: error: ")


# -- info ----------------------------------------------------------------------------------------------------------
def test_info_text_shows_version_counts_depth_and_the_nesting_tree(run):
    proc = run("info", rel(SAMPLES / "nested_three_level.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 0
    assert proc.stdout.splitlines() == [
        f"{rel(SAMPLES / 'nested_three_level.mtlx')}: MaterialX 1.39",
        "  nodegraphs: 3, nodes: 5, max depth: 3",
        "  topNG: 2 nodes, 2 inputs, 2 outputs",
        "    midNG: 1 nodes, 2 inputs, 2 outputs",
        "      leafNG: 2 nodes, 2 inputs, 2 outputs",
    ]


def test_info_json_fields(run):
    proc = run("info", "--json", rel(SAMPLES / "nested_material.mtlx"))
    _no_traceback(proc)
    assert proc.returncode == 0
    info = json.loads(proc.stdout)
    assert info == {
        "file": rel(SAMPLES / "nested_material.mtlx"),
        "version": "1.39",
        "max_depth": 2,
        "nodegraph_count": 2,
        "node_count": 4,
        "document_nodes": 2,
        "nodedefs": 0,
        "library_versions": [],
        "includes": [],
        "nodegraphs": [{
            "name": "shadingNG", "name_path": "shadingNG", "depth": 1, "nodes": 1, "inputs": 2, "outputs": 2,
            "functional": False,
            "nodegraphs": [{"name": "colorNG", "name_path": "shadingNG/colorNG", "depth": 2, "nodes": 1,
                            "inputs": 1, "outputs": 1, "functional": False, "nodegraphs": []}],
        }],
    }
    # The JSON is document_info(), exactly.
    assert info == cli.document_info(read_file(rel(SAMPLES / "nested_material.mtlx")))


def test_info_json_of_includes_and_functional_graphs(run):
    info = json.loads(run("info", "--json", rel(INCLUDE / "main.mtlx")).stdout)
    assert info["includes"] == ["defs.mtlx", "sub/graphs.mtlx"]
    assert info["nodegraph_count"] == 0 and info["document_nodes"] == 1
    defs = json.loads(run("info", "--json", rel(INCLUDE / "defs.mtlx")).stdout)
    assert defs["nodedefs"] == 1
    assert [(g["name"], g["functional"]) for g in defs["nodegraphs"]] == [("NG_double_float", True)]
    text = run("info", rel(INCLUDE / "defs.mtlx")).stdout
    assert "NG_double_float (functional): 1 nodes" in text


def test_info_of_older_documents_shows_their_version(run):
    path = CORPUS / "resources" / "Materials" / "TestSuite" / "stdlib" / "upgrade" / "syntax_1_38.mtlx"
    if not path.is_file():
        pytest.skip("corpus absent")
    assert json.loads(run("info", "--json", path).stdout)["version"] == "1.38"


@pytest.mark.slow  # prints 25 MB (the tree's indentation grows with the depth): a real process only
def test_info_of_a_document_5000_levels_deep(tmp_path):
    path = tmp_path / "deep.mtlx"
    path.write_text(_nested_document(5000))
    proc = run_mtlx_core_process("info", path)
    _no_traceback(proc)
    assert proc.returncode == 0 and "nodegraphs: 5000, nodes: 1, max depth: 5000" in proc.stdout
    assert proc.stdout.splitlines()[-1] == "  " + "  " * 4999 + "ng4999: 1 nodes, 0 inputs, 1 outputs"


@pytest.mark.slow  # prints 630 MB of indented JSON: a real process only, not 630 MB held in this one
def test_info_json_of_a_document_5000_levels_deep(tmp_path):
    path = tmp_path / "deep.mtlx"
    path.write_text(_nested_document(5000))
    proc = run_mtlx_core_process("info", "--json", path)
    _no_traceback(proc)
    assert proc.returncode == 0
    info = _deep_json_summary(proc.stdout)
    assert (info["max_depth"], info["nodegraph_count"], info["node_count"]) == (5000, 5000, 1)


def _deep_json_summary(text: str) -> dict:
    """The top-level counts of an info JSON too deep for json.loads, which recurses once per level too."""
    return {key: int(re.search(rf'^  "{key}": (\d+),$', text, re.MULTILINE).group(1))
            for key in ("max_depth", "nodegraph_count", "node_count")}


def _nested_document(depth: int) -> str:
    parts = ['<?xml version="1.0"?>\n<materialx version="1.39">\n']
    parts.extend(f'<nodegraph name="ng{i}">\n' for i in range(depth))
    parts.append('<constant name="c" type="float">\n<input name="value" type="float" value="0.5" />\n</constant>\n'
                 '<output name="out" type="float" nodename="c" />\n')
    for i in reversed(range(depth - 1)):
        parts.append(f'</nodegraph>\n<output name="out" type="float" nodegraph="ng{i + 1}" output="out" />\n')
    parts.append("</nodegraph>\n</materialx>\n")
    return "".join(parts)
