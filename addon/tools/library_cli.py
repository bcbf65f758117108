"""The ``library`` command: ``library SRC… -o LIB.blend [options]`` and ``library merge PART.blend… -o LIB.blend``.

commands.py adds it with ``add_parsers(sub)`` and runs it with ``run(args)``. Progress is one line per document
on stderr (count, rate, ETA), the summary one line on stdout, each failed document's error on stderr. Exit 0 when
every document converted cleanly (warnings allowed), 1 when any failed, 2 on usage errors.
"""

from __future__ import annotations

import argparse
import html
import json
import os
import sys
import time
from pathlib import Path

from .packages import CATALOG_MODES, parse_shard

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


def _shard(text: str) -> tuple[int, int]:
    try:
        return parse_shard(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _jobs(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"jobs must be a whole number of at least 1, not '{text}'")
    return int(text)


def add_parsers(sub) -> argparse.ArgumentParser:
    """Add the ``library`` command to commands.py's subparsers; returns its parser."""
    p = sub.add_parser("library", help="convert MaterialX files, folders and zips into a Blender asset library",
                       description="library SRC... -o LIB.blend converts; library merge PART.blend... -o LIB.blend "
                                   "joins libraries (the shards of one run)")
    p.add_argument("sources", nargs="+", metavar="SRC", help="files, folders (searched recursively) and zips; "
                   "'merge' first joins the library files that follow")
    p.add_argument("-o", "--output", required=True, metavar="LIB.blend")
    p.add_argument("--jobs", type=_jobs, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("--previews", action="store_true", help="render a small Cycles preview of every asset")
    p.add_argument("--catalogs", choices=CATALOG_MODES, default="folders",
                   help="asset catalogs from the folders (default), from each file, or none")
    p.add_argument("--pack-images", action="store_true", help="pack the textures into the .blend")
    p.add_argument("--report", metavar="R.json", help="write the per-document report as JSON")
    p.add_argument("--html", metavar="R.html", help="write a contact sheet: preview, name, catalog, warnings")
    p.add_argument("--shard", type=_shard, default=(1, 1), metavar="I/N",
                   help="convert only the I-th of N deterministic slices (join them with 'library merge')")
    p.add_argument("--search-path", action="append", default=[], metavar="DIR")
    p.add_argument("--preview-size", type=_jobs, default=64, metavar="PX", help="preview size (default 64)")
    p.add_argument("--preview-samples", type=_jobs, default=4, metavar="N", help="preview samples (default 4)")
    return p


class ProgressLine:
    """Prints ``[done/total] rate doc/s, ETA m:ss: KEY (ok|N warnings|error)`` per finished document."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, entry: dict) -> None:
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        rate = done / elapsed
        eta = int((total - done) / rate) if rate > 0 else 0
        state = "error" if entry.get("error") else (f"{len(entry['warnings'])} warnings" if entry.get("warnings")
                                                    else "ok")
        print(f"[{done}/{total}] {rate:.2f} doc/s, ETA {eta // 60}:{eta % 60:02d}: {entry['key']} ({state})",
              file=self.stream, flush=True)


def run(args: argparse.Namespace) -> int:
    """The handler commands.py calls for ``library``."""
    from .library import LibraryOptions, convert, merge

    output = Path(args.output)
    if output.suffix.lower() != ".blend":
        print(f"{args.output}: error: the library must be a .blend file", file=sys.stderr)
        return EXIT_USAGE
    if args.sources[0] == "merge":
        if len(args.sources) < 2:
            print("error: library merge needs at least one PART.blend", file=sys.stderr)
            return EXIT_USAGE
        report = merge(args.sources[1:], output)
    else:
        options = LibraryOptions(jobs=args.jobs, previews=args.previews, catalogs=args.catalogs,
                                 pack_images=args.pack_images, shard=args.shard,
                                 search_paths=tuple(args.search_path), preview_size=args.preview_size,
                                 preview_samples=args.preview_samples)
        report = convert(args.sources, output, options, progress=ProgressLine())
    if not report.documents:
        print(f"error: no MaterialX document found in {' '.join(args.sources)}", file=sys.stderr)
        return EXIT_ERRORS
    for entry in report.failed:
        print(entry["error"], file=sys.stderr)
    if args.report:
        Path(args.report).write_text(json.dumps(report.as_dict(), indent=1))
    if args.html:
        write_html(report, args.html)
    print(report.summary())
    return EXIT_OK if report.ok else EXIT_ERRORS


def write_html(report, path: str | os.PathLike) -> Path:
    """A static contact sheet of a LibraryReport: per asset its preview (when rendered), name, catalog and the
    document's warnings; failed documents with their error."""
    target = Path(path).resolve()
    cards = []
    for entry in report.documents:
        warnings = "".join(f"<li>{html.escape(w)}</li>" for w in entry.get("warnings", []))
        notes = f"<ul class=warn>{warnings}</ul>" if warnings else ""
        if entry.get("error"):
            cards.append(f"<div class='card bad'><b>{html.escape(entry['key'])}</b>"
                         f"<pre>{html.escape(entry['error'])}</pre></div>")
            continue
        for name in [*entry.get("materials", []), *entry.get("groups", [])]:
            png = entry.get("previews", {}).get(name)
            image = (f"<img src='{html.escape(Path(os.path.relpath(png, target.parent)).as_posix())}' alt=''>"
                     if png else "<div class=none>no preview</div>")
            cards.append(f"<div class=card>{image}<b>{html.escape(name)}</b>"
                         f"<span>{html.escape(entry.get('catalog') or '')}</span>{notes}</div>")
    page = ("<!doctype html><meta charset=utf-8><title>MaterialX library</title><style>"
            "body{font:13px sans-serif;background:#222;color:#ddd}.card{display:inline-block;vertical-align:top;"
            "width:160px;margin:6px;padding:6px;background:#333}.card img,.none{width:148px;height:148px;"
            "image-rendering:pixelated}.none{background:#444}.card b,.card span{display:block;overflow-wrap:"
            "anywhere}.card span{color:#999}.warn{color:#db5;padding-left:14px}.bad{background:#522}pre{"
            "white-space:pre-wrap}</style>"
            f"<h1>{html.escape(Path(report.output).name)}</h1><p>{html.escape(report.summary())}</p>"
            + "".join(cards))
    target.write_text(page)
    return target
