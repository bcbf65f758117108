"""Benchmark the core against PyMaterialX on one large nested document.

Generates a document of ``--nodes`` nodes (default 20,000) in nodegraphs nested ``--depth`` levels deep
(default 6), with a realistic mix of stdlib nodes (constant, multiply, add, mix) wired by ``nodename``, child
graphs reading their parent's interface through ``interfacename``, and parents reading their children through
``nodegraph=``/``output=``. The document is valid for us (the script checks that validation finds no errors).

Then it measures wall and CPU time, as medians of ``--runs`` alternating runs (default 5; each side runs once per
round, so both see the same machine load; on a shared machine the CPU ratio is the steadier one). In one process,
garbage is collected before each run and a run's result is freed only after its clock stops, so no run pays for
collecting another's objects (our model's parent links make it cyclic garbage, which the collector frees at
whatever moment its thresholds pick):

* whole processes, Python start to exit: ``python -m mtlx_core validate FILE`` (library load from its disk cache,
  read, resolve, validate) against a PyMaterialX script that imports MaterialX, loads the data libraries, reads
  and validates the file. That script runs two ways:

  - with the libraries set as the document's data library: **the comparison the goal (ours at most 0.5x) is
    about**. Only then does PyMaterialX's validate match nodes to their nodedefs, as ours always does: without
    it, a node with an input its nodedef does not declare passes (``multiply`` with an input ``bogus`` validates
    clean without the data library and reports "Node interface error" with it), so the two would not be doing
    the same job. Its validate is slow then (tens of seconds here), so it runs once, between two of ours;
  - without a data library, for reference: PyMaterialX checking only the document's own structure;

* in one process: ``read_file`` against ``lxml.etree.parse`` alone (goal: at most 3x; with ``--instructions``
  also as instructions counted by callgrind, which a busy machine does not change) and PyMaterialX's reader,
  ``validate_document`` against PyMaterialX's ``Document.validate``, the library loads, and resolving every port.
  PyMaterialX 1.39.5 does not understand nested nodegraphs, so its validation complains about this document; it
  is timed all the same;
* peak memory: the resident set of a whole ``validate`` process on a generated document of ``--memory-mb`` MB
  (default 100), against the file size (goal: at most 10x).

Run from the repository root: ``.venv/bin/python bench/core.py``.
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# A script run as bench/core.py has bench/ on sys.path, not the repository; the package lives at the root.
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BRANCHING = 2  # child graphs per graph, so 6 levels hold 2 + 4 + ... + 64 = 126 graphs


# -- the document -------------------------------------------------------------------------------------------------
def _graph_count(depth: int) -> int:
    return sum(BRANCHING**level for level in range(1, depth + 1))


def _graph(name: str, depth: int, sizes: list[int], out: list[str], counter: list[int]) -> None:
    """Append a top-level nodegraph and all the graphs nested in it to ``out``; ``sizes`` are node counts per graph,
    taken in document order."""
    # An explicit stack, like the code under test: each entry opens a graph or closes one.
    level = 1
    stack: list[tuple[str, str, int, bool]] = [(name, "", level, False)]
    while stack:
        graph, parent_base, lvl, closing = stack.pop()
        pad = "  " * lvl
        if closing:
            out.append(f"{pad}</nodegraph>\n")
            continue
        children = [f"{graph}_{i}" for i in range(BRANCHING)] if lvl < depth else []
        out.append(f'{pad}<nodegraph name="{graph}">\n')
        inner = pad + "  "
        if lvl == 1:
            out.append(f'{inner}<input name="tint" type="color3" value="0.9, 0.8, 0.7" />\n')
            out.append(f'{inner}<input name="scale" type="float" value="0.75" />\n')
            out.append(f'{inner}<input name="base" type="color3" value="0.2, 0.3, 0.4" />\n')
        else:
            # Configuration 3: a child graph's inputs read the parent's interface; configuration 1: one reads a
            # sibling node of the parent graph.
            out.append(f'{inner}<input name="tint" type="color3" interfacename="tint" />\n')
            out.append(f'{inner}<input name="scale" type="float" interfacename="scale" />\n')
            out.append(f'{inner}<input name="base" type="color3" nodename="{parent_base}" />\n')
        base = f"{graph}_n0"
        out.append(f'{inner}<constant name="{base}" type="color3">\n'
                   f'{inner}  <input name="value" type="color3" value="0.5, 0.5, 0.5" />\n{inner}</constant>\n')
        counter[0] += 1
        previous = base
        reads_child = iter(children)
        for i in range(1, sizes.pop()):
            node = f"{graph}_n{i}"
            kind = i % 4
            child = next(reads_child, None) if kind == 2 else None
            if child is not None:
                # Configuration 2: a node reads a child graph's output.
                out.append(f'{inner}<add name="{node}" type="color3">\n'
                           f'{inner}  <input name="in1" type="color3" nodename="{previous}" />\n'
                           f'{inner}  <input name="in2" type="color3" nodegraph="{child}" output="out" />\n'
                           f"{inner}</add>\n")
            elif kind == 1:
                out.append(f'{inner}<multiply name="{node}" type="color3">\n'
                           f'{inner}  <input name="in1" type="color3" nodename="{previous}" />\n'
                           f'{inner}  <input name="in2" type="color3" interfacename="tint" />\n'
                           f"{inner}</multiply>\n")
            elif kind == 2:
                out.append(f'{inner}<add name="{node}" type="color3">\n'
                           f'{inner}  <input name="in1" type="color3" nodename="{previous}" />\n'
                           f'{inner}  <input name="in2" type="color3" interfacename="base" />\n'
                           f"{inner}</add>\n")
            elif kind == 3:
                out.append(f'{inner}<mix name="{node}" type="color3">\n'
                           f'{inner}  <input name="fg" type="color3" nodename="{previous}" />\n'
                           f'{inner}  <input name="bg" type="color3" nodename="{base}" />\n'
                           f'{inner}  <input name="mix" type="float" interfacename="scale" />\n'
                           f"{inner}</mix>\n")
            else:
                out.append(f'{inner}<multiply name="{node}" type="color3">\n'
                           f'{inner}  <input name="in1" type="color3" nodename="{previous}" />\n'
                           f'{inner}  <input name="in2" type="float" interfacename="scale" />\n'
                           f"{inner}</multiply>\n")
            counter[0] += 1
            previous = node
        # Children not read by a node yet (a graph too small for all of them) feed the output through an add.
        for child in reads_child:
            node = f"{graph}_tail_{child}"
            out.append(f'{inner}<add name="{node}" type="color3">\n'
                       f'{inner}  <input name="in1" type="color3" nodename="{previous}" />\n'
                       f'{inner}  <input name="in2" type="color3" nodegraph="{child}" output="out" />\n'
                       f"{inner}</add>\n")
            counter[0] += 1
            previous = node
        out.append(f'{inner}<output name="out" type="color3" nodename="{previous}" />\n')
        stack.append((graph, parent_base, lvl, True))
        stack.extend((child, base, lvl + 1, False) for child in reversed(children))


def generate(nodes: int, depth: int) -> tuple[str, int, int]:
    """The document text, its node count and its graph count."""
    top = BRANCHING
    graphs = _graph_count(depth)
    # Each top-level graph is used by a standard_surface and a surfacematerial: 2 nodes per top graph. The rest is
    # spread over the graphs, the first ones taking one node more, so that the total is exactly what was asked.
    per_graph, extra = divmod(max(nodes - 2 * top, 2 * graphs), graphs)
    sizes = [per_graph + (i < extra) for i in range(graphs)][::-1]  # popped from the end
    out = ['<?xml version="1.0"?>\n<!-- Generated by bench/core.py -->\n<materialx version="1.39">\n']
    counter = [0]
    for t in range(top):
        _graph(f"ng{t}", depth, sizes, out, counter)
    for t in range(top):
        out.append(f'  <standard_surface name="SR_{t}" type="surfaceshader">\n'
                   f'    <input name="base_color" type="color3" nodegraph="ng{t}" output="out" />\n'
                   f"  </standard_surface>\n"
                   f'  <surfacematerial name="M_{t}" type="material">\n'
                   f'    <input name="surfaceshader" type="surfaceshader" nodename="SR_{t}" />\n'
                   f"  </surfacematerial>\n")
        counter[0] += 2
    out.append("</materialx>\n")
    return "".join(out), counter[0], graphs


# -- timing -------------------------------------------------------------------------------------------------------
def _cpu() -> float:
    """CPU seconds of this process and of its finished children: unlike wall time, no waiting for a busy core."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def alternate(runs: int, pairs: dict[str, Callable[[], object]]) -> dict[str, list[tuple[float, float]]]:
    """Run each function once per round, in turn, ``runs`` rounds; every function's (wall, CPU) seconds per run.
    Alternating keeps both sides under the same machine load, so their ratio holds on a busy machine too. Garbage
    is collected before each run, and each result freed after its clock stops: a run pays for its own work only."""
    times: dict[str, list[tuple[float, float]]] = {label: [] for label in pairs}
    for _ in range(runs):
        for label, fn in pairs.items():
            gc.collect()
            start, cpu = time.perf_counter(), _cpu()
            result = fn()
            times[label].append((time.perf_counter() - start, _cpu() - cpu))
            del result
    return times


def _process(argv: list[str]) -> Callable[[], object]:
    """A whole process, Python start included; its output is discarded, a failure to start is not."""
    def run() -> None:
        done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT, check=False)
        if done.returncode not in (0, 1):  # 1: the document has findings, which PyMaterialX's script reports too
            raise RuntimeError(f"{argv[:3]} failed ({done.returncode}): {done.stderr.decode()[-500:]}")
    return run


# The whole-process rows. The goal compares ours with PyMaterialX's validate against its data library (see the
# module's doc); the run without it is for reference.
OURS_WHOLE = "ours: python -m mtlx_core validate"
THEIRS_BARE = "PyMaterialX, no data library (reference)"
OURS_BESIDE = "ours, the 2 runs around the next one"
THEIRS_LIBRARY = "PyMaterialX, data library set (the goal's)"

# PyMaterialX's whole process: import, load the data libraries, read, validate; with or without the libraries
# set as the document's data library (without it, its validate checks no node against a nodedef).
_THEIRS_SCRIPT = """
import sys
import MaterialX as mx
lib = mx.createDocument()
mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
doc = mx.createDocument()
mx.readFromXmlFile(doc, sys.argv[1])
if sys.argv[2] == "library":
    doc.setDataLibrary(lib)
valid, message = doc.validate()
print(message)
sys.exit(0 if valid else 1)
"""

# Peak resident memory of a child process, read by a parent that runs only it (RUSAGE_CHILDREN then covers it
# alone). ru_maxrss is in KiB on Linux.
_PEAK_SCRIPT = """
import resource, subprocess, sys
subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, check=False)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
"""


def _in_process(path: Path, runs: int) -> tuple[dict[str, list[float]], dict]:
    """Read, validate and parse side by side in this process: ours against lxml and PyMaterialX."""
    import MaterialX as mx  # noqa: N813 - the package's own conventional alias
    from lxml import etree

    from mtlx_core import library as library_mod
    from mtlx_core.errors import MtlxReferenceError, Severity
    from mtlx_core.model import Port
    from mtlx_core.read import read_file
    from mtlx_core.resolve import Resolver
    from mtlx_core.validate import validate_document

    library_mod.load_library()  # the disk cache exists after any first run

    def our_library():
        library_mod._memory_cache.clear()  # what a fresh process pays: the on-disk cache is read
        return library_mod.load_library()

    library = our_library()
    doc = read_file(path)
    mx_lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), mx_lib)
    mx_doc = mx.createDocument()
    mx.readFromXmlFile(mx_doc, str(path))
    mx_doc.setDataLibrary(mx_lib)

    def resolve_all():
        resolver, counts = Resolver(library), [0, 0]
        for el in doc.walk():
            if isinstance(el, Port):
                try:
                    resolver.source(el)
                    counts[0] += 1
                except MtlxReferenceError:
                    counts[1] += 1
        return counts

    def their_library():
        lib = mx.createDocument()
        mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)

    times = alternate(runs, {
        "read_file": lambda: read_file(path),
        "lxml.etree.parse": lambda: etree.parse(str(path)),
        "mx.readFromXmlFile": lambda: mx.readFromXmlFile(mx.createDocument(), str(path)),
        "load_library": our_library,
        "mx.loadLibraries": their_library,
        "resolve every port": resolve_all,
        "validate_document": lambda: validate_document(doc, library),
        # Its validate with the data library takes ten times as long as without; one run of it is enough.
    })
    times["mx validate (data library)"] = alternate(1, {"v": mx_doc.validate})["v"]
    mx_doc.setDataLibrary(mx.createDocument())
    times["mx validate (no library)"] = alternate(runs, {"v": mx_doc.validate})["v"]
    issues = validate_document(doc, library)
    sources, dangling = resolve_all()
    facts = {"elements": sum(1 for _ in doc.walk()), "issues": len(issues), "sources": sources,
             "dangling": dangling, "errors": [i for i in issues if i.severity is Severity.ERROR],
             "version": mx.getVersionString()}
    return times, facts


def _whole_process(path: Path, runs: int) -> dict[str, list[tuple[float, float]]]:
    python = sys.executable
    ours = _process([python, "-m", "mtlx_core", "validate", str(path)])
    times = alternate(runs, {
        OURS_WHOLE: ours,
        THEIRS_BARE: _process([python, "-c", _THEIRS_SCRIPT, str(path), "none"]),
    })
    # With the data library its validate takes ten times as long: one run, between two of ours.
    slow = alternate(1, {"ours": ours, "theirs": _process([python, "-c", _THEIRS_SCRIPT, str(path), "library"]),
                         "ours again": ours})
    times[OURS_BESIDE] = slow["ours"] + slow["ours again"]
    times[THEIRS_LIBRARY] = slow["theirs"]
    return times


# One read in a child process under callgrind, after the imports and a warm-up read of each kind, which a run with
# "none" makes too: the difference of two runs' totals is the instructions of one read. The results are kept and the
# process ends with os._exit, so no freeing is counted (as in the timed runs, which free after the clock).
_READ_ONCE_SCRIPT = """
import gc, os, sys
from lxml import etree
from mtlx_core.read import read_file
keep = [read_file(sys.argv[2]), etree.parse(sys.argv[2])]
gc.collect()
if sys.argv[1] == "ours":
    keep.append(read_file(sys.argv[2]))
elif sys.argv[1] == "lxml":
    keep.append(etree.parse(sys.argv[2]))
sys.stdout.flush()
os._exit(0)
"""


def _instructions(path: Path) -> dict[str, int] | None:
    """Instructions of one ``read_file`` and of one ``lxml.etree.parse`` (callgrind; None without valgrind).
    Unlike time, the count does not depend on what else the machine runs."""
    if shutil.which("valgrind") is None:
        return None
    # Byte-compile the modules first: otherwise the first run counted would compile them, and the others not.
    subprocess.run([sys.executable, "-c", "import lxml.etree, mtlx_core.read"], cwd=ROOT, check=True)
    totals = {}
    for mode in ("none", "ours", "lxml"):
        done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c",
                               _READ_ONCE_SCRIPT, mode, str(path)], capture_output=True, text=True, cwd=ROOT,
                              check=True)
        match = re.search(r"Collected : (\d+)", done.stderr)
        if match is None:
            raise RuntimeError(f"callgrind printed no total: {done.stderr[-500:]}")
        totals[mode] = int(match.group(1))
    return {"read_file": totals["ours"] - totals["none"], "lxml.etree.parse": totals["lxml"] - totals["none"]}


def _peak_rss(argv: list[str]) -> int:
    done = subprocess.run([sys.executable, "-c", _PEAK_SCRIPT, *argv], capture_output=True, text=True, cwd=ROOT,
                          check=True)
    return int(done.stdout.split()[-1])


def _memory(megabytes: float, depth: int) -> dict[str, float]:
    """Peak RSS of whole ``validate`` processes on a generated document of about ``megabytes`` MB."""
    bytes_per_node = len(generate(20_000, depth)[0]) / 20_000
    text, _, _ = generate(int(megabytes * 1e6 / bytes_per_node), depth)
    fd, name = tempfile.mkstemp(prefix="bench_core_big_", suffix=".mtlx")
    path = Path(name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        size = path.stat().st_size
        del text
        ours = _peak_rss([sys.executable, "-m", "mtlx_core", "validate", str(path)])
        # PyMaterialX without the data library: with it, validating this document would take many minutes.
        theirs = _peak_rss([sys.executable, "-c", _THEIRS_SCRIPT, str(path), "none"])
        floor = _peak_rss([sys.executable, "-c", "import mtlx_core.cli, mtlx_core.validate, mtlx_core.library as lib; "
                           "lib.load_library()"])
    finally:
        path.unlink(missing_ok=True)
    return {"size": size, "ours": ours, "theirs": theirs, "floor": floor}


def _load() -> str:
    """The load averages, printed with the measurements: on a shared machine they say how busy it was."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f}"


def _median(runs: list[tuple[float, float]], which: int) -> float:
    return statistics.median(run[which] for run in runs)


def _table(title: str, times: dict[str, list[tuple[float, float]]]) -> None:
    width = max(len(label) for label in times)
    print(f"\n{title.ljust(width)}  {'wall s':>8}  {'CPU s':>8}  runs  (medians)")
    print(f"{'-' * width}  {'-' * 8}  {'-' * 8}  ----")
    for label, runs in times.items():
        print(f"{label.ljust(width)}  {_median(runs, 0):8.4f}  {_median(runs, 1):8.4f}  {len(runs):4d}")


def _ratio(label: str, ours: list[tuple[float, float]], theirs: list[tuple[float, float]],
           goal: float | None, note: str = "") -> None:
    wall = _median(ours, 0) / _median(theirs, 0)
    cpu = _median(ours, 1) / _median(theirs, 1)
    if goal is not None:  # the goals are stated for wall time
        note = f"goal <= {goal:.2f}x: {'met' if wall <= goal else 'NOT met'}"
    print(f"{label:58s} {wall:6.2f}x {cpu:6.2f}x{'  (' + note + ')' if note else ''}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=20_000, help="nodes in the generated document (default 20000)")
    parser.add_argument("--depth", type=int, default=6, help="nodegraph nesting depth (default 6)")
    parser.add_argument("--runs", type=int, default=5, help="alternating runs per measurement (default 5)")
    parser.add_argument("--memory-mb", type=float, default=100.0,
                        help="size of the document for the peak-memory case, in MB (default 100; 0 skips it)")
    parser.add_argument("--keep", metavar="FILE", help="also write the generated document here")
    parser.add_argument("--instructions", action="store_true",
                        help="also count the instructions of one read and one lxml parse with callgrind (minutes)")
    args = parser.parse_args(argv)
    if args.nodes < 10 or args.depth < 1 or args.runs < 1 or args.memory_mb < 0:
        parser.error("--nodes must be at least 10, --depth and --runs at least 1, --memory-mb at least 0")
    if importlib.util.find_spec("MaterialX") is None:
        print("bench/core.py: the MaterialX Python package is not installed (it is in requirements.txt)",
              file=sys.stderr)
        return 2

    text, node_count, graph_count = generate(args.nodes, args.depth)
    fd, name = tempfile.mkstemp(prefix="bench_core_", suffix=".mtlx")
    path = Path(name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        if args.keep:
            Path(args.keep).write_text(text, encoding="utf-8")
        print(f"document: {node_count} nodes in {graph_count} nodegraphs nested {args.depth} deep, "
              f"{text.count(chr(10))} lines, {len(text) / 1e6:.1f} MB; {args.runs} alternating runs; {_load()}")
        inside, facts = _in_process(path, args.runs)
        if facts["errors"]:
            print("our validation found errors in the generated document; it must be valid:", file=sys.stderr)
            for issue in facts["errors"][:10]:
                print(f"  {issue}", file=sys.stderr)
            return 1
        whole = _whole_process(path, args.runs)
        counts = _instructions(path) if args.instructions else None
    finally:
        path.unlink(missing_ok=True)

    _table("whole process (python start to exit)", whole)
    _table("in one process", inside)
    print(f"\nours: {facts['elements']} elements, {facts['sources']} ports resolved, {facts['dangling']} dangling, "
          f"{facts['issues']} validation findings (0 errors); PyMaterialX {facts['version']}, which does not "
          "understand nested nodegraphs and complains about them")
    print(f"\n{_load()} (the machine may be shared: the ratios come from alternating runs)")
    print(f"{'ratio ours/theirs':58s} {'wall':>7} {'CPU':>7}")
    _ratio("whole validate vs PyMaterialX's, its data library set", whole[OURS_BESIDE], whole[THEIRS_LIBRARY], 0.5)
    _ratio("whole validate vs PyMaterialX's, no data library", whole[OURS_WHOLE], whole[THEIRS_BARE], None,
           "reference: it then matches no node to a nodedef")
    _ratio("read_file vs lxml.etree.parse", inside["read_file"], inside["lxml.etree.parse"], 3.0)
    _ratio("read_file vs mx.readFromXmlFile", inside["read_file"], inside["mx.readFromXmlFile"], None)
    _ratio("validate_document vs mx validate (data library set)", inside["validate_document"],
           inside["mx validate (data library)"], None)
    _ratio("validate_document vs mx validate (no library)", inside["validate_document"],
           inside["mx validate (no library)"], None)
    _ratio("load_library vs mx.loadLibraries", inside["load_library"], inside["mx.loadLibraries"], None)
    if counts is not None:
        ours, theirs = counts["read_file"], counts["lxml.etree.parse"]
        verdict = "met" if ours <= 3 * theirs else "NOT met"
        print(f"{'read_file vs lxml.etree.parse, instructions (callgrind)':58s} {ours / theirs:6.2f}x  "
              f"({ours / 1e6:.0f}M vs {theirs / 1e6:.0f}M; goal <= 3.00x: {verdict})")
    elif args.instructions:
        print("instructions: valgrind is not installed")

    if args.memory_mb:
        mem = _memory(args.memory_mb, args.depth)
        size = mem["size"]
        print(f"\npeak RSS, validate of a generated {size / 1e6:.0f} MB document (whole process):")
        print(f"  ours:        {mem['ours'] / 1e6:7.0f} MB = {mem['ours'] / size:5.2f}x the file  (goal <= 10x)")
        print(f"  PyMaterialX: {mem['theirs'] / 1e6:7.0f} MB = {mem['theirs'] / size:5.2f}x the file  "
              "(no data library)")
        print(f"  floor:       {mem['floor'] / 1e6:7.0f} MB (our modules imported and the library loaded, no document)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
