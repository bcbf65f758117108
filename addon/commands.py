"""The headless commands behind addon/cli.py. Every expected failure is a message, never a traceback."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from .options import ImportOptions

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="addon/cli.py", description="MaterialX <-> Blender, headless")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("import", help="import a .mtlx file and save a .blend")
    p.add_argument("file", metavar="FILE.mtlx")
    p.add_argument("-o", "--output", required=True, metavar="OUT.blend")
    p.add_argument("--report", metavar="REPORT.json", help="write the import report as JSON")
    p.add_argument("--render", metavar="OUT.png|OUT.exr", help="render a Cycles preview of the result")
    p.add_argument("--search-path", action="append", default=[], metavar="DIR")
    p.add_argument("--strict", action="store_true")
    return parser


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    if args.command == "import":
        return _import(args)
    return EXIT_USAGE


def _import(args: argparse.Namespace) -> int:
    import bpy

    from .importer import import_materialx

    if not Path(args.file).is_file():
        print(f"{args.file}: error: no such file", file=sys.stderr)
        return EXIT_USAGE
    bpy.ops.wm.read_factory_settings(use_empty=True)
    report, result = import_materialx(args.file, ImportOptions(search_paths=tuple(args.search_path),
                                                               strict=args.strict))
    for line in report.errors:
        print(line, file=sys.stderr)
    for line in report.warnings:
        print(line, file=sys.stderr)
    if args.report:
        Path(args.report).write_text(json.dumps(report.as_dict(), indent=2))
    if result is None:
        return EXIT_ERRORS
    if args.render:
        from .preview import render_preview

        written = render_preview(result, args.render)
        print(f"rendered {written}")
    out = str(Path(args.output).resolve())
    bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False)
    print(f"wrote {out}")
    return EXIT_OK
