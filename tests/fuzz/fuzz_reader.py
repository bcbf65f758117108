"""Fuzz target for the MaterialX reader: any bytes give a Document or an MtlxError, nothing else.

With atheris (coverage-guided, libFuzzer flags after the script name)::

    python tests/fuzz/fuzz_reader.py FUZZ_CORPUS_DIR -max_total_time=900 -timeout=10 -rss_limit_mb=4096

FUZZ_CORPUS_DIR is a writable folder; ``--seed-corpus DIR`` first copies the samples, the hostile and include
test files and (when present) the shared MaterialX corpus into it. Without atheris, ``--replay FILE...`` runs the
same check on saved inputs (a crash file libFuzzer wrote, a reproducer under tests/data/hostile/).

The check (``check_input``), for every input:

1. ``read_string`` returns a Document or raises MtlxError; any other exception is a bug;
2. a Document writes (``to_string``) and reads back to an equal model, and the second write is the first.

Includes resolve inside an empty temporary folder, so no input can make the reader open files elsewhere.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # run as a script: make the core importable (tests may do this, the add-on never)
    sys.path.insert(0, str(ROOT))

# The core is imported on first use, not here: under atheris, main() imports it inside instrument_imports so that
# only the core's bytecode carries coverage instrumentation (instrumenting everything is five times slower).
_core: dict = {}


def _load_core() -> dict:
    if not _core:
        from mtlx_core.errors import MtlxError
        from mtlx_core.model import first_difference
        from mtlx_core.read import read_string
        from mtlx_core.write import to_string

        _core.update(MtlxError=MtlxError, first_difference=first_difference, read_string=read_string,
                     to_string=to_string)
    return _core

_SANDBOX = tempfile.mkdtemp(prefix="mtlx_fuzz_")
FUZZ_FILENAME = os.path.join(_SANDBOX, "fuzz.mtlx")


class RoundTripError(AssertionError):
    """A document read from fuzzed bytes did not survive write -> read."""


# Bugs found and reported but not fixed yet, each with an xfail reproducer: inputs that show them skip the
# round-trip oracle (with known=False they don't), so a campaign keeps looking for new ones. Both bugs found so
# far (mixed content gaining indentation; a UTF-7 lone surrogate) are fixed, and their reproducers now live in
# tests/data/hostile/ as ordinary hostile inputs.
KNOWN_BUGS: dict = {}
# The same for exceptions the reader raises instead of MtlxError: name -> (exception type, text in its message).
KNOWN_READ_ERRORS: dict = {}


def _known_read_error(exc: Exception) -> str | None:
    for name, (kind, text) in KNOWN_READ_ERRORS.items():
        if isinstance(exc, kind) and text in str(exc):
            return name
    return None


def check_input(data: bytes, round_trip: bool = True, known: bool = True) -> str:
    """Run the reader's contract on one input; returns "document", "refused" or "known:<bug>" (a bug already
    reported, only when `known`), and raises on any other bug."""
    core = _load_core()
    read_string, to_string, first_difference = core["read_string"], core["to_string"], core["first_difference"]
    try:
        doc = read_string(data, filename=FUZZ_FILENAME)
    except core["MtlxError"]:
        return "refused"
    except Exception as exc:
        name = _known_read_error(exc) if known else None
        if name is None:
            raise
        return f"known:{name}"
    if not round_trip:
        return "document"
    for name, shows in KNOWN_BUGS.items():
        if known and shows(doc):
            return f"known:{name}"
    written = to_string(doc)
    try:
        again = read_string(written.encode("utf-8"), filename=FUZZ_FILENAME)
    except core["MtlxError"] as exc:
        raise RoundTripError(f"the written document does not read back: {exc}\n{written[:2000]}") from None
    difference = first_difference(doc, again)
    if difference is not None:
        raise RoundTripError(f"write -> read changed the model: {difference}")
    if to_string(again) != written:
        raise RoundTripError("writing is not a fixpoint: the second write differs from the first")
    return "document"


def seed_files() -> list[Path]:
    """Real documents to start from: samples, test data, the shared corpus when present."""
    files = sorted((ROOT / "samples").glob("*.mtlx"))
    files += sorted((ROOT / "tests" / "data").rglob("*.mtlx"))
    corpus = ROOT.parent / "shared" / "corpus" / "materialx"
    if corpus.is_dir():
        files += sorted(corpus.rglob("*.mtlx"))
    return files


def _seed(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, path in enumerate(seed_files()):
        shutil.copyfile(path, folder / f"seed_{i:04d}_{path.name}")


def _replay(paths: list[str]) -> int:
    failures = 0
    for name in paths:
        try:
            outcome = check_input(Path(name).read_bytes())
            print(f"{name}: {outcome}")
        except Exception as exc:  # report every file, then fail
            failures += 1
            print(f"{name}: BUG {type(exc).__name__}: {exc}")
    return 1 if failures else 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--replay"]:
        return _replay(argv[1:])
    if argv[:1] == ["--seed-corpus"]:
        _seed(Path(argv[1]))
        argv = argv[1:]
    try:
        import atheris
    except ImportError:
        print("atheris is not installed; use --replay FILE... or the hypothesis test tests/fuzz/test_fuzz_reader.py",
              file=sys.stderr)
        return 2
    if "mtlx_core" in sys.modules:  # imported by someone else first: instrument whatever is loaded instead
        atheris.instrument_all()
    else:
        with atheris.instrument_imports(include=["mtlx_core"]):
            _load_core()

    def one(data: bytes) -> None:
        check_input(data)

    atheris.Setup([sys.argv[0], *argv], one)
    atheris.Fuzz()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
