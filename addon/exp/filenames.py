"""Image file names in an exported document: ``finish_filenames`` makes the image files an export wrote (baked
textures, images natives.expand_natives met) relative to the document and factors their common folder into
``fileprefix``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable

from ...mtlx_core.model import Document, Element, Input, NodeGraph


# -- image file names: relative paths and fileprefix ----------------------------------------------------------
def finish_filenames(doc: Document, export_path: str, mode: str, ours: Iterable[str]) -> None:
    """Post-pass on the exported document, for the image files this export wrote (``ours``: absolute paths):
    with ``mode`` "relative" they become relative to the exported file's folder (when on the same drive); then a
    scope (the document, else each nodegraph, outermost first) whose relative filename inputs are all ours and
    share a folder gets that folder as its ``fileprefix``, stripped from the inputs. A scope that already has a
    fileprefix, or holds file names it didn't write, is left alone."""
    ours = {p.replace("\\", "/") for p in ours}
    if not ours:
        return  # no file of this export's to make relative or to factor (a walk of every element saved)
    folder = os.path.dirname(os.path.abspath(export_path))
    mine: list[Input] = []
    for el in doc.walk():
        if isinstance(el, Input) and el.type == "filename" and (el.value or "").replace("\\", "/") in ours:
            mine.append(el)
            if mode == "relative" and os.path.isabs(el.value) and el.inherited("fileprefix") is None:
                with contextlib.suppress(ValueError):  # another drive: stays absolute
                    el.set("value", os.path.relpath(el.value, folder).replace("\\", "/"))
    _factor(doc, {id(i) for i in mine})


def _factor(scope: Element, mine: set[int]) -> None:
    if scope.get("fileprefix") is None:
        inputs = list(_scoped_filenames(scope))
        values = [i.value or "" for i in inputs]
        prefix = _common_folder(values)
        if inputs and all(id(i) in mine for i in inputs) and prefix:
            scope.set("fileprefix", prefix)
            for i in inputs:
                i.set("value", i.value[len(prefix):])
            return
    for child in scope.children:
        if isinstance(child, NodeGraph) and child.get("fileprefix") is None:
            _factor(child, mine)


def _scoped_filenames(scope: Element):
    """Filename inputs a fileprefix on ``scope`` would apply to (stopping at scopes with their own); nodedef
    defaults too, so a document holding definitions with file names gets no prefix."""
    for child in scope.children:
        if not isinstance(child, Element) or child.get("fileprefix") is not None:
            continue
        if isinstance(child, Input) and child.type == "filename" and child.value:
            yield child
        elif isinstance(child, Element):
            yield from _scoped_filenames(child)


def _common_folder(values: list[str]) -> str:
    """The folder (ending in '/') every value starts with; '' when none, or only the root of absolute paths."""
    if not values:
        return ""
    split = [v.split("/")[:-1] for v in values]
    common: list[str] = []
    for parts in zip(*split, strict=False):
        if any(p != parts[0] for p in parts):
            break
        common.append(parts[0])
    if not any(common):
        return ""  # nothing shared, or only the root of absolute paths
    return "/".join(common) + "/"
