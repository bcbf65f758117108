"""The import pipeline: read -> upgrade -> resolve/validate -> plan -> build, with one ImportContext for every
step.

Used by the operator, the CLI and the USD hook. Recovery is the default: a value that does not parse is a
warning naming its line and the input keeps its nodedef default; ``ImportOptions.strict`` (``--strict``) makes it
an error, as it refuses not-quite-XML. A document older than 1.39 is upgraded first, as MaterialX does when it
reads one; each change is reported. A name Blender had to change because the file already held it is recorded
(``BuildResult.renamed``).

Blender saves only datablocks that have users: a caller that imports for the user (the CLI, the import
operator) calls ``keep_imported`` so every material and top-level group survives a save and reload even before
anything uses it. The USD hook does not: its materials are scratch copies, copied into USD's own and removed.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

# The core is imported relatively, as Blender's extension rules require.
from ...mtlx_core.errors import MtlxError, Severity
from ...mtlx_core.library import load_library
from ...mtlx_core.library_versions import describe, differing_library_versions
from ...mtlx_core.model import paused_collection
from ...mtlx_core.read import read_file
from ...mtlx_core.upgrade import upgrade_document
from ...mtlx_core.validate import validate_document
from ..blender import compat
from ..context import ImportContext, ImportOptions, ImportReport, Progress, is_shared_group, is_top_level
from .filtering import apply_image_filtering
from .lights import plan_lights
from .osl_plan import apply_approximate, definition_preference
from .plan import plan_document
from .source import record_source
from .tint import push_tints


def import_materialx(path: str, options: ImportOptions | None = None,
                     progress: Progress | None = None) -> tuple[ImportReport, object | None]:
    """Import one .mtlx file into bpy.data. Returns the report and the build result (None on errors).

    Nothing is created when the document has errors: they are all collected first, then reported together.
    """
    ctx = ImportContext(path, options or ImportOptions())
    if progress is not None:
        ctx.progress = progress
    # What an import allocates is freed by reference counting when it ends (the document is released, the rest
    # holds no cycles): the cycle collector would only walk it over and over meanwhile, and promote it, so that a
    # full pass over every object in Blender followed every few imports (60-100 ms each, for 5,000 nodes).
    with paused_collection():
        try:
            return _import(ctx, path)
        finally:
            if ctx.document is not None:
                ctx.document.release()


def _import(ctx: ImportContext, path: str) -> tuple[ImportReport, object | None]:
    options, progress = ctx.options, ctx.progress
    report = ImportReport(file=path)
    progress(0.0, "reading")
    try:
        doc = read_file(path, search_paths=options.search_paths, strict=options.strict)
    except MtlxError as exc:
        report.errors.append(str(exc))
        return report, None
    ctx.document = doc
    library = load_library(ctx.library_folders)
    read_version = doc.version
    progress(0.05, "upgrading")
    try:
        _report_upgrade(report, upgrade_document(doc, library))
    except MtlxError as exc:
        report.errors.append(str(exc))
        return report, None
    progress(0.1, "validating")
    matches: dict = {}  # the nodedef of each node, matched once for both validation and plan
    issues = list(doc.read_issues) + validate_document(doc, library, strict=options.strict,
                                                       read_version=read_version, matches=matches)
    report.errors += [str(i) for i in issues if i.severity is Severity.ERROR]
    report.warnings += [str(i) for i in issues if i.severity is Severity.WARNING]
    if report.errors:
        return report, None
    uses = differing_library_versions(doc, library, read_version)
    report.library_versions = [u.as_dict() for u in uses]
    report.info += describe(uses, read_version)
    progress(0.2, "planning")
    plan = plan_document(doc, library, definition_preference(library, options),
                         string_sockets=compat.has_string_sockets(), matches=matches)
    report.info += apply_image_filtering(plan, options)  # the image recipe the options ask for
    osl_lines, report.osl_nodes = apply_approximate(plan, ctx, library)  # Script nodes, if the options ask
    report.info += osl_lines
    report.info += push_tints(plan, library)  # closure tints into the closures' colours, where exact (tint.py)
    # A bad value validation reported already (with its line) is not reported again by the plan skipping it.
    reported = {(i.file, i.line, i.name_path) for i in issues if i.code == "bad-value"}
    plan_issues = [i for i in plan.issues if i.code != "bad-value" or (i.file, i.line, i.name_path) not in reported]
    report.errors += [str(i) for i in plan_issues if i.severity is Severity.ERROR]
    report.warnings += [str(i) for i in plan_issues if i.severity is Severity.WARNING]
    report.info += [str(i) for i in plan_issues if i.severity is Severity.INFO]  # e.g. approximate mappings
    report.unsupported = plan.unsupported
    lights, light_issues = plan_lights(doc, library) if options.lights else ([], [])  # light objects (lights.py)
    report.warnings += [str(i) for i in light_issues]
    if report.errors:
        return report, None
    from ..blender.lights_build import build_rig, mark_source
    from .builder import build_plan

    progress(0.3, "building")
    with _rollback_on_failure():
        result = build_plan(plan, ctx, progress=lambda f, m: progress(0.3 + 0.7 * f, m))
        rig = build_rig(lights, ctx, report)  # None without lights
    report.warnings += ctx.warnings
    report.renamed.update(result.renamed)  # names the file already held; both are kept (not warnings)
    top_level = [g for k, g in result.groups.items() if is_top_level(k)]
    text = _source_text(path, doc, upgraded=doc.version != read_version)
    report.source = record_source(text, path, [*result.materials.values(), *top_level])
    if rig is not None:
        mark_source(rig, report.source)
    report.materials = [m.name for m in result.materials.values()]
    progress(1.0, "done")
    report.node_groups = [g.name for k, g in result.groups.items() if not is_shared_group(k)]
    report.nodes = result.node_count
    report.max_depth = max((t.depth for t in plan.trees), default=0)
    return report, result


def keep_imported(result) -> None:
    """Give the materials and top-level groups of an import (``import_materialx``'s result) a fake user: the
    user asked for them, so they stay in the file until the user deletes them, used or not."""
    if result is None or not hasattr(result, "groups"):
        return
    from .builder import keep_built

    keep_built(result)


def _report_upgrade(report: ImportReport, issues: list) -> None:
    """The upgrade's changes (info) go to the report's ``info`` list; its warnings (a version it can't upgrade)
    are warnings."""
    for issue in issues:
        (report.warnings if issue.severity is not Severity.INFO else report.info).append(str(issue))


def rename_lines(renamed: dict[str, str]) -> list[str]:
    """One line per name Blender changed (the CLI prints them)."""
    return [f"renamed: '{old}' is '{new}' in Blender (the file already held a '{old}'; both are kept)"
            for old, new in renamed.items()]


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


def _source_text(path: str, doc, upgraded: bool) -> str:
    """The document's text for the source record: the file itself when it is UTF-8 (cheap, and exactly what
    was read), else our lossless rewrite of it. An upgraded document's record is the upgraded document: what
    Blender holds is 1.39, and export replaces elements of the record with their export, which must not land in
    a document of the old version."""
    from pathlib import Path

    from ...mtlx_core.write import to_string

    if upgraded:
        return to_string(doc)
    try:
        return Path(path).read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return to_string(doc)
