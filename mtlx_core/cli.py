"""``python -m mtlx_core``: validate, format, info, eval, flatten and upgrade MaterialX documents.

Exit codes: 0 clean, 1 a document has errors (or a value can't be computed), 2 usage errors or unreadable files.
Bad input never produces a traceback: every expected failure is an MtlxError printed as
``FILE:LINE: error: MESSAGE (name_path)``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import Issue, MtlxError, MtlxUsageError, Severity
from .model import Document, Node, NodeGraph
from .read import read_file
from .write import to_string, write_bytes_atomic

if TYPE_CHECKING:
    from .library import Library

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits with 2 on usage errors; keep that, say it plainly
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m mtlx_core", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--search-path", action="append", default=[], metavar="DIR",
                       help="extra folder for XIncludes and node definitions (repeatable)")
        p.add_argument("--strict", action="store_true",
                       help="refuse not-quite-XML instead of reading it in recovery mode with a warning")

    p = sub.add_parser("validate", help="check documents; one line per problem")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--no-info", action="store_true", help="hide info-level findings")
    common(p)

    p = sub.add_parser("format", help="lossless rewrite")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file, or - for stdout")
    p.add_argument("--canonical-values", action="store_true", help="re-spell numbers canonically")
    common(p)

    p = sub.add_parser("info", help="the nodegraph tree, node counts, depth, version, and the library versions "
                       "used where they differ from the document's")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    common(p)

    p = sub.add_parser("eval", help="evaluate an output or node to a constant value")
    p.add_argument("file", metavar="FILE")
    p.add_argument("path", metavar="PATH", help="name path, e.g. parentNG/parentNGOutput")
    p.add_argument("--at", metavar="U,V", help="evaluate at a surface point with texcoord (u, v)")
    common(p)

    p = sub.add_parser("flatten", help="write an equivalent document without nested nodegraphs")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file, or - for stdout")
    p.add_argument("--expand-definitions", action="store_true", help="also inline functional nodegraphs")
    common(p)

    p = sub.add_parser("upgrade", help="upgrade an older document to MaterialX 1.39; one line per change")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file, or - for stdout")
    common(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = {"validate": _validate, "format": _format, "info": _info, "eval": _eval, "flatten": _flatten,
               "upgrade": _upgrade}
    try:
        return handler[args.command](args)
    except MtlxUsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except MtlxError as exc:
        print(exc, file=sys.stderr)
        return EXIT_ERRORS
    except BrokenPipeError:
        return EXIT_OK


def _read(path: str, args: argparse.Namespace) -> Document:
    """Read one file; an unreadable file (missing, a folder, no permission) is a usage-level failure."""
    p = Path(path)
    if not p.is_file():
        raise MtlxUsageError("no such file" if not p.exists() else "not a regular file", path)
    return read_file(p, search_paths=args.search_path, strict=args.strict)


def _library(args: argparse.Namespace):
    from .library import load_library

    return load_library(args.search_path)


def _validate(args: argparse.Namespace) -> int:
    from .validate import validate_document

    library = _library(args)
    status = EXIT_OK
    for path in args.files:
        try:
            doc = _read(path, args)
        except MtlxUsageError as exc:
            print(exc, file=sys.stderr)
            status = max(status, EXIT_USAGE)
            continue
        except MtlxError as exc:  # unreadable XML or a failed include: this file's error, then the next file
            print(exc)
            status = max(status, EXIT_ERRORS)
            continue
        issues: list[Issue] = list(doc.read_issues) + validate_document(doc, library)
        for issue in issues:
            if args.no_info and issue.severity is Severity.INFO:
                continue
            print(issue)
        if any(i.severity is Severity.ERROR for i in issues):
            status = max(status, EXIT_ERRORS)
    return status


def _emit(text: str, output: str) -> None:
    if output == "-":
        sys.stdout.write(text)
        return
    try:
        write_bytes_atomic(text.encode("utf-8"), output)
    except OSError as exc:  # a missing folder, a directory, no permission: the user's to fix, not a traceback
        raise MtlxUsageError(f"cannot write: {exc.strerror or exc}", output) from None


def _warn_read_issues(doc: Document) -> None:
    for issue in doc.read_issues:
        print(issue, file=sys.stderr)


def _format(args: argparse.Namespace) -> int:
    doc = _read(args.file, args)
    _warn_read_issues(doc)
    _emit(to_string(doc, canonical_values=args.canonical_values), args.output)
    return EXIT_OK


def document_info(doc: Document, library: Library | None = None) -> dict:
    """The nodegraph tree with node counts per graph, maximum nesting depth and version, and per category whose
    library nodedef comes from a file of another version, that version and file (``library``: by default the
    standard one)."""
    from .library import load_library
    from .library_versions import differing_library_versions

    def graph_entry(graph: NodeGraph, depth: int) -> dict:
        return {"name": graph.name, "name_path": graph.name_path, "depth": depth, "nodes": len(graph.nodes()),
                "inputs": len(graph.inputs()), "outputs": len(graph.outputs()),
                "functional": graph.is_functional, "nodegraphs": []}

    roots: list[dict] = []
    max_depth = 0
    total_nodes = len(doc.nodes())
    total_graphs = 0
    stack: list[tuple[NodeGraph, int, list]] = [(g, 1, roots) for g in reversed(doc.nodegraphs())]
    while stack:
        graph, depth, siblings = stack.pop()
        entry = graph_entry(graph, depth)
        siblings.append(entry)
        total_graphs += 1
        total_nodes += entry["nodes"]
        max_depth = max(max_depth, depth)
        stack.extend((g, depth + 1, entry["nodegraphs"]) for g in reversed(graph.nodegraphs()))
    return {
        "file": doc.filename,
        "version": doc.version,
        "max_depth": max_depth,
        "nodegraph_count": total_graphs,
        "node_count": total_nodes,
        "document_nodes": len([n for n in doc.children if isinstance(n, Node)]),
        "nodedefs": len(doc.nodedefs()),
        "includes": [inc.href for inc, _ in doc.included],
        "nodegraphs": roots,
        "library_versions": [u.as_dict() for u in differing_library_versions(doc, library or load_library())],
    }


def _json_dumps(value: object, indent: int = 2) -> str:
    """``json.dumps(value, indent=indent)``, without recursion: the tree of a deep document nests thousands deep."""
    out: list[str] = []
    stack: list = [(value, 0)]  # (value, depth) to write, or a str to emit as is
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        obj, depth = item
        if not isinstance(obj, (dict, list)) or not obj:
            out.append(json.dumps(obj))
            continue
        is_dict = isinstance(obj, dict)
        inner = "\n" + " " * (indent * (depth + 1))
        pending: list = []
        for i, (key, child) in enumerate(obj.items() if is_dict else enumerate(obj)):
            pending.append(("" if i == 0 else ",") + inner + (json.dumps(key) + ": " if is_dict else ""))
            pending.append((child, depth + 1))
        pending.append("\n" + " " * (indent * depth) + ("}" if is_dict else "]"))
        out.append("{" if is_dict else "[")
        stack.extend(reversed(pending))
    return "".join(out)


def _info(args: argparse.Namespace) -> int:
    from .library_versions import LibraryUse, describe

    doc = _read(args.file, args)
    _warn_read_issues(doc)
    info = document_info(doc, _library(args))
    if args.json:
        print(_json_dumps(info))
        return EXIT_OK
    print(f"{args.file}: MaterialX {info['version'] or '(no version)'}")
    print(f"  nodegraphs: {info['nodegraph_count']}, nodes: {info['node_count']}, max depth: {info['max_depth']}")
    if info["document_nodes"]:
        print(f"  document-level nodes: {info['document_nodes']}")
    if info["includes"]:
        print(f"  includes: {', '.join(info['includes'])}")
    stack = [(g, 0) for g in reversed(info["nodegraphs"])]
    while stack:
        entry, indent = stack.pop()
        kind = " (functional)" if entry["functional"] else ""
        print(f"  {'  ' * indent}{entry['name']}{kind}: {entry['nodes']} nodes, "
              f"{entry['inputs']} inputs, {entry['outputs']} outputs")
        stack.extend((g, indent + 1) for g in reversed(entry["nodegraphs"]))
    for line in describe([LibraryUse(**u) for u in info["library_versions"]], doc.version):
        print(f"  {line}")
    return EXIT_OK


def _parse_at(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        u, v = (float(x) for x in text.split(","))
    except ValueError:
        raise MtlxUsageError(f"--at expects U,V (two numbers), got '{text}'") from None
    return (u, v)


def _eval(args: argparse.Namespace) -> int:
    from .evaluate import Evaluator
    from .values import format_value

    doc = _read(args.file, args)
    _warn_read_issues(doc)
    result = Evaluator(doc, _library(args)).evaluate_path(args.path, at=_parse_at(args.at))
    print(format_value(result.type, result.value))
    return EXIT_OK


def _flatten(args: argparse.Namespace) -> int:
    from .flatten import flatten_document

    doc = _read(args.file, args)
    _warn_read_issues(doc)
    flat = flatten_document(doc, _library(args), expand_definitions=args.expand_definitions)
    _emit(to_string(flat), args.output)
    return EXIT_OK


def _upgrade(args: argparse.Namespace) -> int:
    from .upgrade import upgrade_document

    doc = _read(args.file, args)
    _warn_read_issues(doc)
    # The library only resolves legacy shaderrefs; without --search-path it is loaded only if one needs it.
    library = _library(args) if args.search_path else None
    for issue in upgrade_document(doc, library):
        print(issue, file=sys.stderr)
    _emit(to_string(doc), args.output)
    return EXIT_OK
