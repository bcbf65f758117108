"""The main job: take a nested sample through the whole bridge and print the paths of everything written.

1. core: read, validate, evaluate every graph output, flatten (for tools that can't read nesting);
2. Blender: import as nested node groups, save a .blend, render a Cycles preview (EXR + PNG);
3. export it back to MaterialX and check the export equals the original (core model equality).

Usage: python scripts/main_job.py [SAMPLE.mtlx] [--out DIR]
"""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _load_bridge():
    return runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()  # the loader addon/cli.py uses itself


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sample", nargs="?", default=str(ROOT / "samples" / "nested_material.mtlx"))
    parser.add_argument("--out", default=str(ROOT / "out"), help="folder for everything written (default: out/)")
    args = parser.parse_args()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.sample).stem

    _load_bridge()
    from mtlx_bridge.mtlx_core.errors import MtlxError, MtlxEvalError, Severity
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.flatten import flatten_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.validate import validate_document
    from mtlx_bridge.mtlx_core.values import format_value
    from mtlx_bridge.mtlx_core.write import write_file

    try:
        doc = read_file(args.sample)
    except MtlxError as exc:
        print(exc, file=sys.stderr)
        return 1
    library = load_library()
    issues = validate_document(doc, library)
    for issue in issues:
        print(issue)
    if any(i.severity is Severity.ERROR for i in issues):
        return 1
    print(f"read {args.sample}: valid, MaterialX {doc.version}")
    evaluator = Evaluator(doc, library)
    for graph in doc.nodegraphs():
        for port in graph.outputs():
            try:
                result = evaluator.evaluate_path(port.name_path)
                print(f"  eval {port.name_path} = {format_value(result.type, result.value)}")
            except MtlxEvalError as exc:
                print(f"  eval {port.name_path}: not constant ({exc.message})")
    flat_path = write_file(flatten_document(doc, library), out / f"{stem}.flat.mtlx")
    print(f"wrote {flat_path}")

    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_preview

    bpy.ops.wm.read_factory_settings(use_empty=True)
    report, built = import_materialx(args.sample)
    for line in report.errors + report.warnings:
        print(line)
    if built is None:
        return 1
    print(f"imported: {len(report.materials)} material(s), node groups {report.node_groups}, "
          f"{report.nodes} nodes, max depth {report.max_depth}, unsupported {len(report.unsupported)}")
    blend = out / f"{stem}.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), check_existing=False)
    print(f"wrote {blend}")
    for suffix in (".exr", ".png"):
        print(f"wrote {render_preview(built, str(out / (stem + suffix)))}")

    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.addon.tools.roundtrip import anchored
    from mtlx_bridge.mtlx_core.model import first_difference

    materials, groups = imported_from(report.source)
    exported = out / f"{stem}.export.mtlx"
    export = export_materialx(exported, materials, groups, source=report.source)
    for line in export.info:
        print(f"info: {line}")
    for line in export.warnings:  # only what the export loses
        print(line)
    # File names compare by the file they name: the export rebases relative ones for its own folder.
    again = read_file(exported, search_paths=[str(Path(args.sample).parent)])
    difference = first_difference(anchored(read_file(args.sample)), anchored(again))
    rebased = " (file names rebased for its folder)" if export.info else ""
    print(f"wrote {exported}")
    print(f"round trip: the export equals the original{rebased}" if difference is None
          else f"round trip: {difference}")
    return 0 if difference is None else 1


if __name__ == "__main__":
    sys.exit(main())
