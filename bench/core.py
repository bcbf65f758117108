"""Benchmark the core against PyMaterialX on one large nested document.

Generates a document of ``--nodes`` nodes (default 20,000) in nodegraphs nested ``--depth`` levels deep
(default 6), with a realistic mix of stdlib nodes (constant, multiply, add, mix) wired by ``nodename``, child
graphs reading their parent's interface through ``interfacename``, and parents reading their children through
``nodegraph=``/``output=``. The document is valid for us (the script checks that validation finds no errors).

Then it times, best of ``--repeat`` runs (default 5):

* ours:   ``read_file`` + ``Resolver.source`` on every port + ``validate_document``; the library load
  (``load_library``, from its disk cache as a fresh process would) is timed on its own;
* theirs: ``MaterialX.readFromXmlFile`` + ``Document.validate`` with the data libraries loaded and set with
  ``setDataLibrary``; the library load is timed on its own too. PyMaterialX 1.39.5 does not understand nested
  nodegraphs, so its validation complains about this document; it is timed all the same.

It prints a table and two ratios, ours/theirs: the per-document work alone, and with the library loads added
(goal: at most 1.0x). Run from the repository root: ``.venv/bin/python bench/core.py``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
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
def best_of(repeat: int, fn: Callable[[], object]) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def ours(path: Path, repeat: int) -> dict:
    from mtlx_core import library as library_mod
    from mtlx_core.errors import MtlxReferenceError, Severity
    from mtlx_core.model import Port
    from mtlx_core.read import read_file
    from mtlx_core.resolve import Resolver
    from mtlx_core.validate import validate_document

    def load():
        # What a fresh process pays: the in-memory cache is cleared, the on-disk cache is used.
        library_mod._memory_cache.clear()
        return library_mod.load_library()

    load()  # make sure the disk cache exists, as it does after any first run
    lib_time, library = best_of(repeat, load)

    def run():
        doc = read_file(path)
        resolver = Resolver(library)
        sources = dangling = 0
        for el in doc.walk():
            if isinstance(el, Port):
                try:
                    resolver.source(el)
                    sources += 1
                except MtlxReferenceError:
                    dangling += 1
        issues = validate_document(doc, library)
        return doc, sources, dangling, issues

    doc_time, (doc, sources, dangling, issues) = best_of(repeat, run)
    read_time, _ = best_of(repeat, lambda: read_file(path))
    errors = [i for i in issues if i.severity is Severity.ERROR]
    return {"lib": lib_time, "doc": doc_time, "read": read_time, "sources": sources, "dangling": dangling,
            "errors": errors,
            "issues": len(issues), "elements": sum(1 for _ in doc.walk())}


def theirs(path: Path, repeat: int) -> dict:
    import MaterialX as mx  # noqa: N813 - the package's own conventional alias

    search_path = mx.getDefaultDataSearchPath()
    folders = mx.getDefaultDataLibraryFolders()

    def load():
        lib = mx.createDocument()
        mx.loadLibraries(folders, search_path, lib)
        return lib

    lib_time, library = best_of(repeat, load)

    def run():
        doc = mx.createDocument()
        mx.readFromXmlFile(doc, str(path))
        doc.setDataLibrary(library)
        return doc.validate()

    doc_time, (valid, message) = best_of(repeat, run)
    read_time, _ = best_of(repeat, lambda: mx.readFromXmlFile(mx.createDocument(), str(path)))
    return {"lib": lib_time, "doc": doc_time, "read": read_time, "valid": valid,
            "complaints": len(message.splitlines()), "version": mx.getVersionString(),
            "nodedefs": len(library.getNodeDefs())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=20_000, help="nodes in the generated document (default 20000)")
    parser.add_argument("--depth", type=int, default=6, help="nodegraph nesting depth (default 6)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement; the best is kept (default 5)")
    parser.add_argument("--keep", metavar="FILE", help="also write the generated document here")
    args = parser.parse_args(argv)
    if args.nodes < 10 or args.depth < 1 or args.repeat < 1:
        parser.error("--nodes must be at least 10, --depth and --repeat at least 1")
    if importlib.util.find_spec("mtlx_core.validate") is None:
        print("bench/core.py: mtlx_core/validate.py is not there yet: nothing to benchmark validation with",
              file=sys.stderr)
        return 2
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
              f"{text.count(chr(10))} lines, {len(text) / 1e6:.1f} MB; best of {args.repeat}")
        a = ours(path, args.repeat)
        b = theirs(path, args.repeat)
    finally:
        path.unlink(missing_ok=True)

    if a["errors"]:
        print("our validation found errors in the generated document; it must be valid:", file=sys.stderr)
        for issue in a["errors"][:10]:
            print(f"  {issue}", file=sys.stderr)
        return 1
    rows = [
        ("ours: load_library (disk cache)", a["lib"]),
        ("ours: read + resolve all ports + validate", a["doc"]),
        ("  of which read_file (timed alone)", a["read"]),
        (f"PyMaterialX {b['version']}: loadLibraries", b["lib"]),
        ("PyMaterialX: readFromXmlFile + validate", b["doc"]),
        ("  of which readFromXmlFile (timed alone)", b["read"]),
    ]
    width = max(len(label) for label, _ in rows)
    print(f"\n{'step'.ljust(width)}  {'seconds':>9}")
    print(f"{'-' * width}  {'-' * 9}")
    for label, seconds in rows:
        print(f"{label.ljust(width)}  {seconds:9.4f}")
    print(f"\nours: {a['elements']} elements, {a['sources']} ports resolved, {a['dangling']} dangling, "
          f"{a['issues']} validation findings (0 errors)")
    print(f"PyMaterialX: validate() returned {b['valid']} with {b['complaints']} complaint lines "
          "(it does not understand nested nodegraphs)")
    ratio_doc = a["doc"] / b["doc"]
    ratio_all = (a["doc"] + a["lib"]) / (b["doc"] + b["lib"])
    print(f"\nratio ours/theirs, document work only:      {ratio_doc:5.2f}x  (goal <= 1.00x)")
    print(f"ratio ours/theirs, library loads included:  {ratio_all:5.2f}x  (goal <= 1.00x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
