"""Write the document model back to MaterialX XML, deterministically and atomically.

The same model always gives the same bytes: attributes and children in their order, comments in place,
two-space indentation, ``<tag ... />`` for empty elements. Values keep the spelling they were read with unless
``canonical_values`` asks for MaterialX's canonical number formatting.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from pathlib import Path

from .model import Comment, Document, Element
from .values import canonical

# Past this depth lines stop growing: a document nested 5,000 levels deep stays a few MB, not hundreds.
_MAX_INDENT_DEPTH = 64
_VALUE_ATTRS = ("value",)


_ATTR_SPECIAL = re.compile('[&<"\n\r\t]')


def escape_attr(value: str) -> str:
    if _ATTR_SPECIAL.search(value) is None:  # nearly every value: one scan instead of six replaces
        return value
    return (value.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
            .replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;"))


def _escape_text(text: str) -> str:
    # A raw carriage return would be read back as a line feed.
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("\r", "&#13;")


def _comment(c: Comment) -> str:
    # '--' can't appear inside an XML comment, nor can it end with '-'; a model edited by code might do either.
    text = c.text
    while "--" in text:
        text = text.replace("--", "- -")
    if text.endswith("-"):
        text += " "
    return "<!--" + text + "-->"


_ENCODING_RE = re.compile(r"""encoding\s*=\s*(["'])([^"']*)\1""")


def _declaration(decl: str) -> str:
    # The writer always writes UTF-8; a declaration naming another encoding would make readers decode wrongly.
    match = _ENCODING_RE.search(decl)
    if match and match.group(2).lower().replace("_", "-") not in ("utf-8", "utf8"):
        return decl[: match.start()] + 'encoding="UTF-8"' + decl[match.end():]
    return decl


def _start_tag(el: Element, canonical_values: bool) -> str:
    parts = [el.tag]
    for key, value in el.attrs.items():
        if canonical_values and key in _VALUE_ATTRS and el.type:
            value = canonical(el.type, value)
        parts.append(f'{key}="{escape_attr(value)}"')
    for prefix, uri in el.nsdecls.items():
        parts.append(f'xmlns:{prefix}="{escape_attr(uri)}"' if prefix else f'xmlns="{escape_attr(uri)}"')
    return "<" + " ".join(parts)


def to_string(doc: Element, canonical_values: bool = False) -> str:
    """Serialize a document (or any element) to a string. Iterative, so depth is unlimited."""
    out: list[str] = []
    if isinstance(doc, Document):
        if doc.xml_declaration:
            out.append(_declaration(doc.xml_declaration) + "\n")
        out.extend(_comment(c) + "\n" for c in doc.prolog)
    # Stack items: (node, depth, closing) where closing marks the end tag of an element already opened.
    stack: list[tuple[Element | Comment, int, bool]] = [(doc, 0, False)]
    while stack:
        node, depth, closing = stack.pop()
        pad = "  " * min(depth, _MAX_INDENT_DEPTH)
        if isinstance(node, Comment):
            out.append(pad + _comment(node) + "\n")
            continue
        if closing:
            out.append(f"{pad}</{node.tag}>\n")
            continue
        start = _start_tag(node, canonical_values)
        if not node.children and not node.text:
            out.append(f"{pad}{start} />\n")
            continue
        if not node.children:
            out.append(f"{pad}{start}>{_escape_text(node.text or '')}</{node.tag}>\n")
            continue
        out.append(f"{pad}{start}>" + (_escape_text(node.text) if node.text else "") + "\n")
        stack.append((node, depth, True))
        stack.extend((c, depth + 1, False) for c in reversed(node.children))
    if isinstance(doc, Document):
        out.extend(_comment(c) + "\n" for c in doc.epilog)
    return "".join(out)


def write_file(doc: Document, path: str | os.PathLike, canonical_values: bool = False, backup: bool = False) -> Path:
    """Write atomically: a temporary file in the target folder, then a rename over the destination.

    A failure at any point leaves an existing file untouched. With ``backup``, an existing file is first copied
    to ``<path>.bak``.
    """
    return write_bytes_atomic(to_string(doc, canonical_values).encode("utf-8"), path, backup)


def write_bytes_atomic(data: bytes, path: str | os.PathLike, backup: bool = False) -> Path:
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if path.exists():
            shutil.copymode(path, tmp)
            if backup:
                shutil.copy2(path, path.with_name(path.name + ".bak"))
        else:
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
