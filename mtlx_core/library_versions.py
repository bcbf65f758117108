"""Which library version defines each category a document uses, where it differs from the document's version.

A document says which MaterialX version it was written for; its nodes are matched against whatever library the
search path found (the extension's bundled one, Blender's, or a folder given with ``--search-path``), whose files
each say their own version on the root. ``info`` and the import report name, per category whose matched nodedef
comes from a file of another version, that version and file, so a user can tell why a node behaves as it does.
The release of a bundled library (``VERSION`` beside its ``stdlib`` folder, written by addon/build.py) is named
too, since every 1.39.x library file says only "1.39".
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .library import Library
from .model import Document, Element, Node


@dataclass(frozen=True)
class LibraryUse:
    category: str
    version: str  # the library file's root version, e.g. "1.39"
    release: str  # the library's release when it records one (VERSION file), e.g. "1.39.5"; else ""
    file: str  # the library file defining the matched nodedef

    def as_dict(self) -> dict[str, str]:
        return {"category": self.category, "version": self.version, "release": self.release, "file": self.file}


def _release(path: str, cache: dict[str, str]) -> str:
    """The release a library root records in a VERSION file, looked for up to three folders above ``path``."""
    for parent in list(Path(path).parents)[:3]:
        key = str(parent)
        if key not in cache:
            version = parent / "VERSION"
            cache[key] = version.read_text(encoding="utf-8").strip() if version.is_file() else ""
        if cache[key]:
            return cache[key]
    return ""


def differing_library_versions(doc: Document, library: Library, version: str | None = None) -> list[LibraryUse]:
    """Per category ``doc`` uses (sorted), the library file of its matched nodedef when that file's version
    differs from ``version`` (by default the document's own). The document's own definitions, and those of what
    it includes, are its own: not listed."""
    version = doc.version if version is None else version
    own = {id(d) for d in doc.all_documents()}
    view = library.with_document(doc)
    found: dict[str, LibraryUse] = {}
    releases: dict[str, str] = {}
    # Nodes of one category, type and explicit nodedef/version match nodedefs of one library file: each such kind
    # is matched once (a 5,000-node document of a few kinds matched every node: 24-48 ms of its import).
    checked: set[tuple[str | None, ...]] = set()
    for el in _nodes(doc):
        if el.category in found:
            continue
        attrs = el.attrs
        kind = (el.category, attrs.get("type"), attrs.get("nodedef"), attrs.get("version"))
        if kind in checked:
            continue
        checked.add(kind)
        nodedef = view.match(el)
        origin = nodedef.document if nodedef is not None else None
        if origin is None or id(origin) in own or not origin.version or origin.version == version:
            continue
        file = origin.filename or ""
        found[el.category] = LibraryUse(el.category, origin.version, _release(file, releases) if file else "",
                                        file)
    return [found[c] for c in sorted(found)]


def _nodes(doc: Document) -> Iterator[Node]:
    """Every node of a document and the documents it includes, in document order. A node holds ports, not
    nodes: the walk doesn't go into nodes (two thirds of the elements of a large document are their ports)."""
    for d in doc.all_documents():
        stack: list[Iterator] = [iter(d.children)]
        while stack:
            for c in stack[-1]:
                if isinstance(c, Node):
                    yield c
                elif isinstance(c, Element) and c.children:
                    stack.append(iter(c.children))
                    break
            else:
                stack.pop()


def describe(uses: list[LibraryUse], version: str) -> list[str]:
    """One line per library version and folder: which categories of a ``version`` document it defines."""
    groups: dict[tuple[str, str, str], list[str]] = {}
    for use in uses:
        # A standard library file's folder (stdlib, pbrlib, ...) sits in the library root: name the root.
        parent = Path(use.file).parent
        folder = str(parent.parent if (parent.parent / "stdlib").is_dir() else parent) if use.file else "(unknown)"
        groups.setdefault((use.version, use.release, folder), []).append(use.category)
    lines = []
    for (lib_version, release, folder), categories in groups.items():
        name = f"MaterialX {lib_version}" + (f" ({release})" if release else "")
        lines.append(f"library {name} at {folder} defines {len(categories)} categor"
                     f"{'y' if len(categories) == 1 else 'ies'} of this {version or 'unversioned'} document: "
                     + ", ".join(categories))
    return lines
