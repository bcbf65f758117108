"""XIncludes of a document being read: resolved here, not by libxml2, against the including file's folder and the
search path only. URLs, files outside those folders, missing files and include cycles are refused with an
MtlxIncludeError naming the including file and the include's line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

from .errors import MtlxIncludeError
from .model import Document, Include

_URL_RE = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]+:")
# read.py's _read: (data, filename, roots, strict, stack, cache) -> Document.
Reader = Callable[[bytes, str, list[Path], bool, list[Path], dict[Path, Document]], Document]


def real_path(path: Path) -> Path:
    return Path(os.path.realpath(path))


def load_includes(doc: Document, filename: str, roots: list[Path], strict: bool, stack: list[Path],
                  cache: dict[Path, Document], read: Reader) -> None:
    """Load the document each ``<xi:include>`` of ``doc`` names, with ``read`` (the reader's own entry, which
    loads that document's includes in turn), into ``doc.included``; each file once per top-level read."""
    includes = [el for el in doc.walk() if isinstance(el, Include)]
    if not includes:
        return
    base = Path(filename).parent if filename and not filename.startswith("<") else roots[0]
    for inc in includes:
        target = _resolve_href(inc, filename, base, roots)
        if target in stack:
            chain = " -> ".join(p.name for p in [*stack, target])
            raise MtlxIncludeError(f"include cycle: {chain}", filename, inc.line, inc.name_path)
        if target not in cache:
            try:
                data = target.read_bytes()
            except OSError as exc:
                raise MtlxIncludeError(f"cannot read included file '{inc.href}': {exc.strerror or exc}", filename,
                                       inc.line, inc.name_path) from None
            cache[target] = read(data, str(target), roots, strict, [*stack, target], cache)
        doc.included.append((inc, cache[target]))


def _resolve_href(inc: Include, filename: str, base: Path, roots: list[Path]) -> Path:
    href = inc.href
    if not href:
        raise MtlxIncludeError("<xi:include> has no href", filename, inc.line)
    if _URL_RE.match(href) and not re.match(r"^[A-Za-z]:[\\/]", href):
        raise MtlxIncludeError(f"include '{href}' is a URL; only files beside the document or on the search "
                               "path can be included", filename, inc.line)
    candidates = [base / href] + [r / href for r in roots[1:]]
    for cand in candidates:
        real = real_path(cand)
        if not any(real == r or r in real.parents for r in roots):
            continue
        if _is_file(real):
            return real
    # Distinguish "escapes the allowed folders" from "missing" for a precise message.
    for cand in candidates:
        real = real_path(cand)
        if _is_file(real) and not any(real == r or r in real.parents for r in roots):
            raise MtlxIncludeError(
                f"include '{href}' resolves to {real}, outside the document's folder and the search path",
                filename, inc.line)
    looked = ", ".join(str(c.parent) for c in candidates)
    raise MtlxIncludeError(f"included file '{href}' not found (looked in {looked})", filename, inc.line)


def _is_file(path: Path) -> bool:
    # A name too long for the file system (ENAMETOOLONG) or an unreadable folder is simply not a file to include.
    try:
        return path.is_file()
    except OSError:
        return False
