"""The headless commands behind addon/cli.py. Every expected failure is a message, never a traceback."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ..context import ImportOptions, is_shared_group

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="addon/cli.py", description="MaterialX <-> Blender, headless")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("import", help="import a .mtlx file and save a .blend")
    p.add_argument("file", metavar="FILE.mtlx|PACKAGE.zip")
    p.add_argument("-o", "--output", required=True, metavar="OUT.blend")
    p.add_argument("--extract-to", metavar="DIR",
                   help="where a .zip package is extracted (default: OUT_files/<zip name>/ beside OUT.blend)")
    p.add_argument("--pack-images", action="store_true", help="pack the textures into the .blend")
    p.add_argument("--report", metavar="REPORT.json", help="write the import report as JSON")
    p.add_argument("--render", metavar="OUT.png|OUT.exr", help="render a Cycles preview of the result")
    p.add_argument("--search-path", action="append", default=[], metavar="DIR")
    p.add_argument("--strict", action="store_true",
                   help="refuse not-quite-XML and values that don't parse (by default each is a warning naming "
                        "its line, and a bad value leaves the input at its default)")
    p.add_argument("--image-filtering", choices=("blender", "exact"), default="blender",
                   help="Linear image lookups: one Image Texture node filtered by the renderer (blender), or "
                        "bilinear filtering and the colour decode in nodes, alike in Cycles, Eevee and MaterialX "
                        "(exact)")
    p.add_argument("--approximate", choices=("native", "osl"), default="native",
                   help="nodes Blender has no exact node for (cell and Worley noise, the vector noises' 2nd and 3rd "
                        "channels, ...): Blender's closest nodes, which every engine renders (native), or a Script "
                        "node running MaterialX's own OSL, exact but rendered only by Cycles on the CPU or OptiX "
                        "with Open Shading Language on, which the saved scene then enables (osl)")

    p = sub.add_parser("export", help="export materials and node groups of a .blend to MaterialX")
    p.add_argument("blend", metavar="IN.blend")
    p.add_argument("-o", "--output", required=True, metavar="OUT.mtlx")
    p.add_argument("--material", action="append", default=[], metavar="NAME", help="repeatable; default: all")
    p.add_argument("--node-group", action="append", default=[], metavar="NAME", help="repeatable")
    p.add_argument("--flatten", action="store_true", help="no nested nodegraphs, for tools that can't read them")
    p.add_argument("--surface", choices=("open_pbr", "standard"), default="open_pbr",
                   help="what a Principled BSDF becomes (default open_pbr)")
    p.add_argument("--bake", action="store_true",
                   help="bake what MaterialX can't express (Light Path, AO, Bevel, Script, ...) with Cycles over the "
                        "object's UV map to EXR images beside OUT.mtlx, read by image nodes in their place")
    p.add_argument("--bake-size", type=_positive, default=1024, metavar="N",
                   help="with --bake: each image is N x N texels (default 1024)")

    p = sub.add_parser("roundtrip", help="import, export, re-import, render both and compare")
    p.add_argument("file", metavar="FILE.mtlx")
    p.add_argument("--out", required=True, metavar="DIR")

    p = sub.add_parser("publish", help="publish a node group as a nodedef + functional nodegraph")
    p.add_argument("blend", metavar="IN.blend")
    p.add_argument("--node-group", required=True, metavar="NAME")
    p.add_argument("-o", "--output", required=True, metavar="LIB.mtlx")

    from .library_cli import add_parsers as add_library_parsers

    add_library_parsers(sub)
    return parser


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of texels of at least 1, got '{text}'")
    return value


def _library(args: argparse.Namespace) -> int:
    from .library_cli import run

    return run(args)


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    handler = {"import": _import, "export": _export, "roundtrip": _roundtrip, "publish": _publish,
               "library": _library}[args.command]
    from ...mtlx_core.errors import MtlxError

    try:
        return handler(args)
    except MtlxError as exc:
        print(exc, file=sys.stderr)
        return EXIT_ERRORS
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE


def _import(args: argparse.Namespace) -> int:
    import bpy

    from ..imp.pipeline import import_materialx, keep_imported, rename_lines

    if not Path(args.file).is_file():
        print(f"{args.file}: error: no such file", file=sys.stderr)
        return EXIT_USAGE
    documents = _documents(args)
    if documents is None:
        return EXIT_ERRORS
    # An empty scene from the factory startup file. read_factory_settings gives the same data but also resets
    # the preferences and re-registers every add-on (Cycles among them): 0.7 of its 0.9 s on bpy 5.3.1.
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    options = ImportOptions(search_paths=tuple(args.search_path), strict=args.strict,
                            image_filtering=args.image_filtering, approximate=args.approximate)
    reports, results = [], []
    for document in documents:
        report, result = import_materialx(str(document), options)
        for line in [*report.errors, *report.warnings, *rename_lines(report.renamed)]:
            print(line, file=sys.stderr)
        for record in report.osl_nodes:
            print(f"{record['name_path']}: imported as OSL ({record['nodedef']}, text '{record['text']}')")
        for record in report.lights:
            print(f"{record['name']}: imported as the light object '{record['blender_object']}' ({record['type']})")
        reports.append(report)
        if result is not None:
            keep_imported(result)  # Blender saves only datablocks with users: a fake user keeps what was imported
            results.append(result)
    if args.report:
        data = reports[0].as_dict() if len(reports) == 1 else {"documents": [r.as_dict() for r in reports]}
        Path(args.report).write_text(json.dumps(data, indent=2))
    if not results:
        return EXIT_ERRORS
    status = EXIT_OK if len(results) == len(reports) else EXIT_ERRORS
    if args.render:
        from .preview import render_preview

        try:
            print(f"rendered {render_preview(results[0], args.render)}")
        except (ValueError, RuntimeError) as exc:  # nothing renderable, or Blender refused to render
            print(f"{args.file}: error: --render: {exc}; the .blend is written without a render", file=sys.stderr)
            status = EXIT_ERRORS
    if any(r.osl_nodes for r in reports):
        _enable_osl(bpy.context.scene)
    if args.pack_images:
        bpy.ops.file.pack_all()
    out = str(Path(args.output).resolve())
    bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False)
    print(f"wrote {out}")
    return status


def _enable_osl(scene) -> None:
    """The scene the command line saves renders what it imported as OSL: Cycles, on the CPU (Script nodes run
    there and on OptiX only), with Open Shading Language on. The scene is the command's own empty one, so
    nothing of the user's is changed; the import operator leaves the user's render settings alone instead."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.shading_system = True
    print(f"scene '{scene.name}': Cycles on the CPU with Open Shading Language on, for the nodes imported as OSL")


def _documents(args: argparse.Namespace) -> list[Path] | None:
    """The documents to import: the file itself, or every .mtlx of a zip package, extracted (safely) into
    --extract-to or a folder beside the output .blend, ``OUT_files/<zip name>/``."""
    from .packages import PackageError, extract_documents

    path = Path(args.file)
    if path.suffix.lower() != ".zip":
        return [path]
    output = Path(args.output).resolve()
    dest = Path(args.extract_to) if args.extract_to else output.with_name(f"{output.stem}_files") / path.stem
    try:
        documents = extract_documents(path, dest)
    except PackageError as exc:
        print(exc, file=sys.stderr)
        return None
    print(f"extracted {path.name} into {dest} ({len(documents)} document(s))")
    return documents


def _open_blend(path: str) -> bool:
    import bpy

    if not Path(path).is_file():
        print(f"{path}: error: no such file", file=sys.stderr)
        return False
    bpy.ops.wm.open_mainfile(filepath=str(Path(path).resolve()))
    return True


def _pick(collection, names: list[str], what: str) -> list | None:
    picked = []
    for name in names:
        block = collection.get(name)
        if block is None:
            print(f"error: no {what} named '{name}'", file=sys.stderr)
            return None
        picked.append(block)
    return picked


def root_groups() -> list:
    """Node groups nothing else uses (our definition and recipe groups, mx/…, excluded)."""
    import bpy

    used = {n.node_tree.name for t in [*bpy.data.node_groups, *(m.node_tree for m in bpy.data.materials
                                                                   if m.node_tree is not None)]
            for n in t.nodes if n.bl_idname == "ShaderNodeGroup" and n.node_tree is not None}
    return [g for g in bpy.data.node_groups if g.bl_idname == "ShaderNodeTree" and g.name not in used
            and not is_shared_group(g.name)]


def _export(args: argparse.Namespace) -> int:
    import bpy

    from ..context import ExportOptions
    from ..exp.pipeline import export_materialx

    if not _open_blend(args.blend):
        return EXIT_USAGE
    materials = _pick(bpy.data.materials, args.material, "material")
    groups = _pick(bpy.data.node_groups, args.node_group, "node group")
    if materials is None or groups is None:
        return EXIT_USAGE
    if not args.material and not args.node_group:
        materials = [m for m in bpy.data.materials if m.node_tree is not None and m.users]
        groups = [g for g in root_groups() if g.get("mtlx_source") or g.get("mtlx_document")]
    if not materials and not groups:
        print(f"{args.blend}: error: nothing to export: no material with a node tree and no imported MaterialX "
              "node group (name one with --material or --node-group); nothing written", file=sys.stderr)
        return EXIT_ERRORS
    report = export_materialx(args.output, materials, groups,
                              ExportOptions(surface=args.surface, flatten=args.flatten, bake=args.bake,
                                            bake_size=args.bake_size))
    for line in report.info:
        print(f"info: {line}")
    for line in report.warnings:
        print(line, file=sys.stderr)
    for line in report.errors:
        print(line, file=sys.stderr)
    for item in report.unsupported:
        print(f"unsupported: {item['bl_idname']} ({item['name']})", file=sys.stderr)
    for item in report.baked:
        print(f"baked: {item['node']} ({item['output']}) -> {item['file']}")
    print(f"wrote {Path(args.output).resolve()}")
    if not report.materials and not report.nodegraphs and not any(g.get("mtlx_document") for g in groups):
        print(f"{args.blend}: error: nothing was exported: none of the chosen materials or node groups could be "
              "written as MaterialX", file=sys.stderr)
        return EXIT_ERRORS
    return EXIT_ERRORS if report.errors else EXIT_OK


def _publish(args: argparse.Namespace) -> int:
    import bpy

    from ..exp.publish import publish

    if not _open_blend(args.blend):
        return EXIT_USAGE
    group = bpy.data.node_groups.get(args.node_group)
    if group is None:
        print(f"error: no node group named '{args.node_group}'", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {publish(group, args.output)}")
    return EXIT_OK


def _roundtrip(args: argparse.Namespace) -> int:
    from .roundtrip import roundtrip

    report = roundtrip(args.file, args.out)
    print(json.dumps({k: report[k] for k in ("structural_diff", "max_pixel_difference", "passed")}, indent=2))
    for line in report["errors"]:
        print(line, file=sys.stderr)
    print(f"wrote {Path(args.out).resolve() / 'report.json'}")
    return EXIT_OK if report["passed"] else EXIT_ERRORS
