"""A bounded fuzz run in CI: hypothesis mutates real documents' bytes and feeds them to the reader.

Every input must give a Document (that writes and reads back equal) or an MtlxError, never another exception,
and never hang: a watchdog alarm fails an input that runs longer than WATCHDOG_SECONDS (a hang guard, not a
timing assertion: normal inputs take milliseconds). The long, coverage-guided campaign is fuzz_reader.py with
atheris (see its docstring).
"""

from __future__ import annotations

import contextlib
import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz.fuzz_reader import KNOWN_BUGS, KNOWN_READ_ERRORS, check_input, seed_files

EXAMPLES = 300
WATCHDOG_SECONDS = 20
HOSTILE = Path(__file__).resolve().parents[1] / "data" / "hostile"
# Reproducers that still crash the reader live here, not in tests/data/hostile/ (whose every file the CLI tests
# run unmarked); each moves there with its fix.
PENDING = Path(__file__).resolve().parent / "reproducers"
# Bugs the fuzzers found, already reported: CI stays green on them while their reproducers (below) are xfail.
KNOWN = tuple(f"known:{name}" for name in [*KNOWN_BUGS, *KNOWN_READ_ERRORS])
REPRODUCER_BUGS: dict = {}  # name -> (exception, reason) for reproducers of bugs not fixed yet
_SEEDS = [p.read_bytes() for p in seed_files() if p.stat().st_size < 200_000]

# Fragments that reach the reader's special paths: markup, encodings, DTD spellings, includes, depth, recovery.
TOKENS = [
    b"<", b">", b"/>", b"</", b"&", b"&amp;", b"&#0;", b"&#x110000;", b"&lt;", b'"', b"'", b"=", b"\x00", b"\xff",
    b"\xfe\xff", b"\xff\xfe", b"\xef\xbb\xbf", b"<!DOCTYPE x>", b"<!ENTITY e 'x'>", b"<!-- c -->", b"<!--", b"-->",
    b"<![CDATA[x]]>", b"]]>", b"<?xml version='1.0' encoding='utf-16'?>", b"<?xml version=\"1.0\" encoding=\"x\"?>",
    b"<?pi x?>", b"+ADw-!DOCTYPE", b'<xi:include href="x.mtlx" />', b'<xi:include href="http://h/x" />',
    b'xmlns:xi="http://www.w3.org/2001/XInclude"', b"<npr:toon name='t' type='float'/>", b'value="<UDIM>"',
    b"<nodegraph name='g'>", b"</nodegraph>", b"<input name='i' type='float' value='nan'/>", b"\r\n", b"\r",
    b"<nodegraph>" * 2100, "é".encode(), "é".encode("utf-16"), b"\xc3\x28", b"\xed\xa0\x80",
]


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(draw(st.sampled_from(_SEEDS)))
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["flip", "insert", "token", "delete", "duplicate", "splice", "truncate"]))
        at = draw(st.integers(0, len(data)))
        if kind == "flip" and data:
            i = min(at, len(data) - 1)
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "token":
            data[at:at] = draw(st.sampled_from(TOKENS))
        elif kind == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif kind == "duplicate":
            data[at:at] = data[at:at + draw(st.integers(1, 256))]
        elif kind == "splice":
            other = draw(st.sampled_from(_SEEDS))
            cut = draw(st.integers(0, len(other)))
            data = data[:at] + other[cut:]
        elif kind == "truncate":
            data = data[:at]
    return bytes(data)


class _HangError(Exception):
    pass


@contextlib.contextmanager
def _watchdog(seconds: int):
    def fire(*_args):
        raise _HangError(f"an input ran longer than {seconds} s")

    previous = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_seeds_are_real_documents():
    assert len(_SEEDS) > 20
    outcomes = {check_input(s) for s in _SEEDS}
    # The hostile files (and the saved reproducers) are among the seeds.
    assert {"document", "refused"} <= outcomes <= {"document", "refused", *KNOWN}


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                      HealthCheck.data_too_large])
@given(mutated())
def test_reader_returns_a_document_or_raises_mtlx_error(data):
    with _watchdog(WATCHDOG_SECONDS):
        assert check_input(data, round_trip=False) in ("document", "refused", *KNOWN)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                      HealthCheck.data_too_large])
@given(mutated())
def test_documents_read_from_mutated_bytes_round_trip(data):
    """A second oracle: whatever the reader accepts, the writer gives back (known bugs excepted, see
    fuzz_reader.KNOWN_BUGS and their reproducers below)."""
    with _watchdog(WATCHDOG_SECONDS):
        assert check_input(data) in ("document", "refused", *KNOWN)


def _reproducers() -> list:
    params = []
    for path in sorted([*HOSTILE.glob("fuzz_*.mtlx"), *PENDING.glob("fuzz_*.mtlx")]):
        bug = REPRODUCER_BUGS.get(path.name)
        marks = [pytest.mark.xfail(strict=True, raises=bug[0], reason=bug[1])] if bug else []
        params.append(pytest.param(path, marks=marks, id=path.name))
    return params


def test_every_known_bug_has_a_reproducer():
    saved = {p.name for p in [*HOSTILE.glob("fuzz_*.mtlx"), *PENDING.glob("fuzz_*.mtlx")]}
    assert set(REPRODUCER_BUGS) <= saved
    assert len(REPRODUCER_BUGS) == len(KNOWN)


@pytest.mark.parametrize("path", _reproducers())
def test_saved_fuzz_reproducers(path):
    """Inputs the fuzzers found; each must behave, with the known-bug escape hatch off."""
    with _watchdog(WATCHDOG_SECONDS):
        assert check_input(path.read_bytes(), known=False) in ("document", "refused")
