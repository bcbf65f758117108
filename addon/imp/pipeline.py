"""The import pipeline: read -> resolve/validate -> plan -> build, with one ImportContext for every step.

Used by the operator, the CLI and the USD hook.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

# The core is imported relatively, as Blender's extension rules require.
from ...mtlx_core.errors import MtlxError, Severity
from ...mtlx_core.library import load_library
from ...mtlx_core.read import read_file
from ...mtlx_core.validate import validate_document
from ..context import ImportContext, ImportOptions, ImportReport, Progress, is_shared_group, is_top_level
from .plan import plan_document
from .source import record_source


def import_materialx(path: str, options: ImportOptions | None = None,
                     progress: Progress | None = None) -> tuple[ImportReport, object | None]:
    """Import one .mtlx file into bpy.data. Returns the report and the build result (None on errors).

    Nothing is created when the document has errors: they are all collected first, then reported together.
    """
    ctx = ImportContext(path, options or ImportOptions())
    if progress is not None:
        ctx.progress = progress
    options, progress = ctx.options, ctx.progress
    report = ImportReport(file=path)
    progress(0.0, "reading")
    try:
        doc = read_file(path, search_paths=options.search_paths, strict=options.strict)
    except MtlxError as exc:
        report.errors.append(str(exc))
        return report, None
    progress(0.1, "validating")
    library = load_library(ctx.library_folders)
    issues = list(doc.read_issues) + validate_document(doc, library)
    report.errors += [str(i) for i in issues if i.severity is Severity.ERROR]
    report.warnings += [str(i) for i in issues if i.severity is Severity.WARNING]
    if report.errors:
        return report, None
    progress(0.2, "planning")
    plan = plan_document(doc, library)
    report.errors += [str(i) for i in plan.issues if i.severity is Severity.ERROR]
    report.warnings += [str(i) for i in plan.issues if i.severity is Severity.WARNING]
    report.unsupported = plan.unsupported
    if report.errors:
        return report, None
    from .builder import build_plan

    progress(0.3, "building")
    with _rollback_on_failure():
        result = build_plan(plan, ctx, progress=lambda f, m: progress(0.3 + 0.7 * f, m))
    report.warnings += ctx.warnings
    top_level = [g for k, g in result.groups.items() if is_top_level(k)]
    report.source = record_source(_source_text(path, doc), path, [*result.materials.values(), *top_level])
    report.materials = [m.name for m in result.materials.values()]
    progress(1.0, "done")
    report.node_groups = [g.name for k, g in result.groups.items() if not is_shared_group(k)]
    report.nodes = result.node_count
    report.max_depth = max((t.depth for t in plan.trees), default=0)
    return report, result


@contextlib.contextmanager
def _rollback_on_failure() -> Iterator[None]:
    """If building fails half-way, remove what it created so the file is as it was before the import."""
    import bpy

    before = {coll: set(getattr(bpy.data, coll).keys()) for coll in ("node_groups", "materials", "images")}
    try:
        yield
    except BaseException:
        for coll, names in before.items():
            data = getattr(bpy.data, coll)
            for block in [b for b in data if b.name not in names]:
                data.remove(block)
        raise


def _source_text(path: str, doc) -> str:
    """The document's text for the source record: the file itself when it is UTF-8 (cheap, and exactly what
    was read), else our lossless rewrite of it."""
    from pathlib import Path

    from ...mtlx_core.write import to_string

    try:
        return Path(path).read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return to_string(doc)
