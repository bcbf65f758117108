"""Rebase the document's relative file names when an export is written away from the document it started from.

A relative ``file`` value (or ``fileprefix``) means a path from the folder of the document that holds it. The
export starts from the imported document (pipeline._base_document), so when it is written in another folder the
same text would name another file. Each relative value is rewritten relative to the export's folder, or made
absolute when no relative path leads there (another drive). MaterialX concatenates ``fileprefix`` and a relative
value as strings and the nearest prefix wins (resolve.resolved_filename), so a relative prefix is rebased in
place and the values it applies to are left alone; a value under no prefix is rebased itself. Only the folder
part moves: a prefix such as ``textures/wood_`` keeps its ``wood_``. Absolute paths and URLs stay as they are.
"""

from __future__ import annotations

import os
import re

from ...mtlx_core.model import Document, Element, Input

# A scheme or drive letter (``C:``, ``https:``) or a leading slash: not relative to any folder.
_NOT_RELATIVE = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*:|/|\\)")


def _relative(value: str) -> bool:
    return bool(value) and not _NOT_RELATIVE.match(value) and not os.path.isabs(value)


def _moved(value: str, source_folder: str, target_folder: str) -> str:
    """``value`` (relative to ``source_folder``) as seen from ``target_folder``; its last part is kept as is."""
    folder, sep, tail = value.replace("\\", "/").rpartition("/")
    absolute = os.path.normpath(os.path.join(source_folder, folder))
    try:
        rel = os.path.relpath(absolute, target_folder).replace("\\", "/")
    except ValueError:  # another drive: no relative path exists
        return absolute.replace("\\", "/") + "/" + tail
    if rel == ".":
        return ("./" if sep and not tail else "") + tail
    return f"{rel}/{tail}"


def rebase_filenames(doc: Document, export_path: str) -> list[str]:
    """Rewrite the relative file names (and fileprefixes) of ``doc`` for a file written at ``export_path``.
    Returns the info lines to report (none when the export sits in the document's own folder)."""
    if not doc.filename:
        return []  # a new document: every file name in it was written by this export
    source = os.path.dirname(os.path.abspath(doc.filename))
    target = os.path.dirname(os.path.abspath(export_path))
    if os.path.normcase(os.path.normpath(source)) == os.path.normcase(os.path.normpath(target)):
        return []
    changed: list[tuple[str, str]] = []
    for el in list(doc.walk()):
        if not isinstance(el, Element):
            continue
        prefix = el.attrs.get("fileprefix")
        if prefix is not None and _relative(prefix):
            changed.append((prefix, _moved(prefix, source, target)))
            el.set("fileprefix", changed[-1][1])
        if (isinstance(el, Input) and el.type == "filename" and "fileprefix" not in el.attrs
                and el.inherited("fileprefix") is None and _relative(el.value or "")):
            changed.append((el.value, _moved(el.value, source, target)))
            el.set("value", changed[-1][1])
    changed = [(old, new) for old, new in changed if old != new]
    if not changed:
        return []
    example = ", ".join(f"'{old}' -> '{new}'" for old, new in changed[:3])
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return [f"{len(changed)} relative file name(s) rewritten for the export's folder {target} (they were "
            f"relative to {source}): {example}{more}"]
