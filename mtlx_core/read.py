"""Read MaterialX files into the document model, safely.

Security: a MaterialX document never needs a DTD, so any ``<!DOCTYPE``/``<!ENTITY`` is refused before a
parser sees the bytes; that closes entity expansion (billion laughs) and XXE at once. lxml is then run with
entity resolution, DTD loading and the network all off. XIncludes are resolved here, not by libxml2, against
the including file's folder and the search path only (``read_include.py``); URLs are refused.

A plain document (no namespace, no prefixed name, an encoding expat decodes, nothing to recover: nearly every
file) is read by expat straight into the model (``read_fast.py``); anything else, or anything that path gives up
on, is read here. libxml2 refuses documents nested deeper than 2048 elements even with ``huge_tree``. Those (and
only those) are read with the standard library's expat under the same rules; both parsers feed one builder, and
tests prove that the three ways build identical models.

Recovery mode (on by default, off with ``strict=True``): MaterialX's own reader takes two kinds of not-quite-XML
found in real files. An undeclared prefix such as ``<npr_test:toon_shade>`` is MaterialX's namespace syntax, so
it is read as a plain qualified name; an unescaped ``<`` inside an attribute value is read as ``&lt;``. Each
recovery adds a warning with its line to ``Document.read_issues``; nothing is changed silently.
"""

from __future__ import annotations

import codecs
import os
import re
import xml.parsers.expat
from collections.abc import Iterable, Sequence
from pathlib import Path

from .errors import Issue, MtlxParseError, MtlxSecurityError, Severity
from .model import NO_NSDECLS, XINCLUDE_NS, Comment, Document, Element, make_element
from .read_fast import element_text, read_plain, unset_handlers
from .read_include import load_includes, real_path

# lxml.etree, imported when the general reader first runs: plain documents never need it, and its import is a
# tenth of a small document's whole validate process.
etree = None
_SENTINEL_NS = "urn:x-mtlx-undeclared:"
_DTD_RE = re.compile(rb"<!(DOCTYPE|ENTITY)", re.IGNORECASE)
_DECL_RE = re.compile(rb"^\s*(<\?xml[^>]*\?>)")
_PREFIX_RE = re.compile(r"[<\s/]([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*")
_RUN_TOGETHER_RE = re.compile(r"<([A-Za-z_][\w:]*)=")
_ENCODING_RE = re.compile(rb"""^\s*<\?xml[^>]*?\sencoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")
_EXPAT_CODEC_RE = re.compile(r"(utf-?8|(us-)?ascii|iso[-_]?8859[-_]1|latin-?1)$")
_ASCII_SUPERSET_RE = re.compile(r"(utf-?8|(us-)?ascii|iso[-_]?8859[-_]\d+|latin-?\d|(windows|cp)-?125\d)$")
# Start tags and comments, for their lines; '<' can't occur in attribute values or text of well-formed XML.
_MARKUP_RE = re.compile(rb"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>|<(?=[^/!?])", re.DOTALL)
# How libxml2 picks an encoding before the declaration: a byte-order mark, or the shape of '<?' in a wide encoding.
_SNIFFED_CODECS = (
    (codecs.BOM_UTF8, "utf-8"), (codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"),
    (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"), (b"<\0\0\0", "utf-32-le"),
    (b"\0\0\0<", "utf-32-be"), (b"<\0", "utf-16-le"), (b"\0<", "utf-16-be"), (b"\x4c\x6f\xa7\x94", "cp037"),
)


def read_file(path: str | os.PathLike, search_paths: Sequence[str | os.PathLike] = (),
              strict: bool = False) -> Document:
    """Read a .mtlx file and the documents it includes.

    Raises MtlxParseError (with file and line) for bytes that are not a MaterialX document, MtlxSecurityError for
    a DTD or entities, and MtlxIncludeError for an include that is missing, escapes, or loops.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MtlxParseError(f"cannot read file: {exc.strerror or exc}", str(path)) from None
    roots = [real_path(path.parent)] + [real_path(Path(p)) for p in search_paths]
    return _read(data, str(path), roots, strict, stack=[real_path(path)], cache={})


def read_string(text: str | bytes, filename: str | None = None, search_paths: Sequence[str | os.PathLike] = (),
                strict: bool = False) -> Document:
    """Read a document from memory; includes resolve against the filename's folder and the search path."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    base = Path(filename).parent if filename else Path.cwd()
    roots = [real_path(base)] + [real_path(Path(p)) for p in search_paths]
    return _read(data, filename or "<string>", roots, strict, stack=[], cache={})


def _read(data: bytes, filename: str, roots: list[Path], strict: bool, stack: list[Path],
          cache: dict[Path, Document]) -> Document:
    _refuse_dtd(data, filename)
    # Plain documents (nearly all) take the fast path; it gives up, having built nothing, on anything else. Only
    # encodings expat decodes itself go there: others are libxml2's to decode, as they always were.
    doc = read_plain(data, filename) if _EXPAT_CODEC_RE.match(_parser_codec(data)) else None
    plain = doc is not None
    if doc is None:
        builder = _Builder(filename)
        try:
            _parse_with_lxml(data, filename, builder, strict)
        except _TooDeepError:
            builder = _parse_deep(data, filename, strict)
        doc = builder.finish()
    match = _DECL_RE.match(data)
    doc.xml_declaration = match.group(1).decode("ascii", "replace") if match else None
    if not plain:  # an <xi:include> has a prefix: a plain document has none
        load_includes(doc, filename, roots, strict, stack, cache, _read)
    return doc


def _parser_codec(data: bytes) -> str:
    """The encoding the XML parser will decode ``data`` with: a byte-order mark, else the declaration, else UTF-8."""
    for prefix, codec in _SNIFFED_CODECS:
        if data.startswith(prefix):
            return codec
    match = _ENCODING_RE.match(data)
    return match.group(1).decode("ascii").lower() if match else "utf-8"


def _refuse_dtd(data: bytes, filename: str) -> None:
    # The raw bytes are searched first (the common case, and a lying declaration can't hide ASCII markup), then,
    # for any other encoding, the text the parser will actually see: UTF-16, UTF-7 or EBCDIC can spell
    # '<!DOCTYPE' without those bytes.
    match = _DTD_RE.search(data)
    text = data
    codec = _parser_codec(data)
    if match is None and not _ASCII_SUPERSET_RE.match(codec):
        try:
            # surrogatepass: UTF-7 can spell a lone surrogate, which strict UTF-8 encoding refuses.
            text = data.decode(codec, "replace").encode("utf-8", "surrogatepass")
        except LookupError:
            raise MtlxParseError(f"unsupported character encoding '{codec}'", filename, 1) from None
        match = _DTD_RE.search(text)
    if match:
        line = text.count(b"\n", 0, match.start()) + 1
        kind = match.group(1).decode().upper()
        raise MtlxSecurityError(
            f"<!{kind} ...> is not allowed: MaterialX documents have no DTD, and entities are refused "
            "(no entity expansion, no external entities)", filename, line)


class _TooDeepError(Exception):
    pass


# -- the builder both parsers feed ------------------------------------------------------------------------------
class _Builder:
    """Builds model elements from start/end/comment events and records recovery warnings."""

    def __init__(self, filename: str, strict: bool = False):
        self.filename = filename
        self.strict = strict
        self.doc: Document | None = None
        self.stack: list[Element] = []
        self.prolog: list[Comment] = []
        self.declared: list[set[str]] = [{"xml", "xmlns"}]
        # In-scope namespace mappings: lxml can't tell a redundant redeclaration apart, so neither parser keeps one.
        self.scopes: list[dict[str, str]] = [{}]
        self.warned_prefixes: set[str] = set()
        self.issues: list[Issue] = []
        # Character data of each open element, in chunks (expat splits text at line ends).
        self.texts: list[list[str] | None] = []

    def start(self, tag: str, attrs: Iterable[tuple[str, str]], line: int | None) -> None:
        plain: dict[str, str] = {}
        ns: dict[str, str] = {}
        for key, value in attrs:
            if key == "xmlns" or key.startswith("xmlns:"):
                prefix = key[6:]
                if not value.startswith(_SENTINEL_NS):
                    ns[prefix] = value
            else:
                plain[key] = value
        inherited = self.scopes[-1]
        ns = {p: u for p, u in ns.items() if inherited.get(p) != u}
        self.scopes.append({**inherited, **ns} if ns else inherited)
        declared = self.declared[-1] | set(ns) if ns else self.declared[-1]
        self.declared.append(declared)
        for qname in (tag, *plain):
            if ":" in qname:
                self._check_prefix(qname, declared, line)
        if self.doc is None:
            if tag != "materialx":
                raise MtlxParseError(f"not a MaterialX document: the root element is <{tag}>, not <materialx>",
                                     self.filename, line)
            self.doc = Document(tag, plain, line)
            self.doc.filename = self.filename
            el: Element = self.doc
        else:
            el = make_element(tag, plain, self.stack[-1], line)
        el.nsdecls = ns or NO_NSDECLS
        self.stack.append(el)
        self.texts.append(None)

    def _check_prefix(self, qname: str, declared: set[str], line: int | None) -> None:
        prefix = qname.split(":", 1)[0]
        if prefix not in declared and self.strict:
            raise MtlxParseError(f"malformed XML: namespace prefix '{prefix}' in '{qname}' is not declared",
                                 self.filename, line)
        if prefix not in declared and prefix not in self.warned_prefixes:
            self.warned_prefixes.add(prefix)
            self.issues.append(Issue(
                Severity.WARNING,
                f"namespace prefix '{prefix}' in '{qname}' is not declared; read as MaterialX namespace syntax "
                "(recovery mode: the file is not well-formed XML with namespaces)",
                self.filename, line, code="recovered-prefix"))

    def end(self) -> None:
        el = self.stack.pop()
        parts = self.texts.pop()
        if parts:
            el.text = element_text(parts, bool(el.children))
        self.declared.pop()
        self.scopes.pop()

    def data(self, text: str) -> None:
        if self.stack:
            parts = self.texts[-1]
            if parts is None:
                self.texts[-1] = [text]
            else:
                parts.append(text)

    def comment(self, text: str, line: int | None) -> None:
        c = Comment(text, line)
        if self.stack:
            self.stack[-1].add(c)
        elif self.doc is None:
            self.prolog.append(c)
        # Comments after the root element are rare; they are kept as trailing prolog of the document.
        else:
            self.doc.epilog.append(c)

    def finish(self) -> Document:
        if self.doc is None:
            raise MtlxParseError("the document is empty: no <materialx> element", self.filename, 1)
        self.doc.prolog = self.prolog
        self.doc.read_issues.extend(self.issues)
        return self.doc


# -- lxml -------------------------------------------------------------------------------------------------------
def _lxml():  # -> the lxml.etree module
    global etree  # the one lazy import of this module
    if etree is None:
        from lxml import etree as module

        etree = module
    return etree


def _safe_parser() -> etree.XMLParser:
    return _lxml().XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False, huge_tree=True,
        remove_comments=False, remove_pis=True, strip_cdata=True, collect_ids=False)


def _parse_with_lxml(data: bytes, filename: str, builder: _Builder, strict: bool) -> None:
    parsed = data
    _lxml()
    try:
        root = etree.fromstring(data, _safe_parser())
    except etree.XMLSyntaxError as exc:
        if "Excessive depth" in str(exc):
            raise _TooDeepError() from None
        if strict:
            raise _syntax_error(exc, data, filename) from None
        root, parsed = _recover(data, filename, exc, builder)
    _feed_lxml(root, builder, _markup_lines(parsed))


def _markup_lines(data: bytes) -> tuple[list[int], list[int]]:
    """The lines where each start tag and each comment begins, in document order.

    libxml2's sourceline is the line where a start tag or comment ends, and one too high past line 65,535; expat
    gives the line where it starts, which is what a message should point at. Empty lists for encodings that are
    not ASCII supersets: there libxml2's lines are kept.
    """
    elements: list[int] = []
    comments: list[int] = []
    if not _ASCII_SUPERSET_RE.match(_parser_codec(data)):
        return elements, comments
    line, pos = 1, 0
    count = data.count
    for match in _MARKUP_RE.finditer(data):
        start = match.start()
        line += count(b"\n", pos, start)
        pos = start
        kind = data[start + 1:start + 2]
        if kind == b"!":
            if data.startswith(b"<!--", start):
                comments.append(line)
        elif kind != b"?":
            elements.append(line)
    return elements, comments


def _recover(data: bytes, filename: str, first_error: etree.XMLSyntaxError,
             builder: _Builder) -> tuple[etree._Element, bytes]:
    """Apply the two documented repairs, then parse again; if that still fails, report the original error."""
    text = data.decode("utf-8", errors="strict") if _is_utf8(data) else None
    if text is None:
        raise _syntax_error(first_error, data, filename) from None
    fixed, escaped_lines = _escape_lt_in_attributes(text)
    fixed = _declare_undeclared_prefixes(fixed)
    if fixed == text:
        raise _syntax_error(first_error, data, filename) from None
    parsed = fixed.encode("utf-8")
    try:
        root = etree.fromstring(parsed, _safe_parser())
    except etree.XMLSyntaxError:
        raise _syntax_error(first_error, data, filename) from None
    for line in escaped_lines:
        builder.issues.append(Issue(
            Severity.WARNING, "unescaped '<' inside an attribute value; read as '&lt;' (recovery mode)",
            filename, line, code="recovered-lt"))
    return root, parsed


def _is_utf8(data: bytes) -> bool:
    try:
        data.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


def _syntax_error(exc: etree.XMLSyntaxError, data: bytes, filename: str) -> MtlxParseError:
    line = exc.lineno or 1
    message = re.sub(r", line \d+, column \d+$", "", exc.msg or str(exc)).strip()
    column = exc.position[1] if exc.position else None
    text_lines = data.decode("utf-8", "replace").splitlines()
    source_line = text_lines[line - 1] if 0 < line <= len(text_lines) else ""
    hint = ""
    run_together = _RUN_TOGETHER_RE.search(source_line)
    if run_together:
        hint = f"; '<{run_together.group(1)}=' runs a tag name into an attribute: is a space missing?"
    where = f" (column {column})" if column else ""
    return MtlxParseError(f"malformed XML: {message}{where}{hint}", filename, line)


def _escape_lt_in_attributes(text: str) -> tuple[str, list[int]]:
    """Escape '<' inside quoted attribute values of start tags; return the text and the lines touched."""
    out: list[str] = []
    lines: list[int] = []
    i, n, line = 0, len(text), 1
    in_tag = False
    quote = ""
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        if quote:
            if ch == quote:
                quote = ""
            elif ch == "<":
                out.append("&lt;")
                if not lines or lines[-1] != line:
                    lines.append(line)
                i += 1
                continue
        elif in_tag:
            if ch in "\"'":
                quote = ch
            elif ch == ">":
                in_tag = False
        elif ch == "<":
            for opener, closer in (("<!--", "-->"), ("<![CDATA[", "]]>"), ("<?", "?>")):
                if text.startswith(opener, i):
                    end = text.find(closer, i)
                    end = n if end < 0 else end + len(closer)
                    chunk = text[i:end]
                    out.append(chunk)
                    line += chunk.count("\n")
                    i = end
                    break
            else:
                in_tag = True
                out.append(ch)
                i += 1
            continue
        out.append(ch)
        i += 1
    return "".join(out), lines


def _declare_undeclared_prefixes(text: str) -> str:
    used = {m.group(1) for m in _PREFIX_RE.finditer(text)} - {"xml", "xmlns"}
    declared = set(re.findall(r"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
    missing = sorted(used - declared)
    if not missing:
        return text
    match = re.search(r"<materialx\b", text)
    if not match:
        return text
    decls = "".join(f' xmlns:{p}="{_SENTINEL_NS}{p}"' for p in missing)
    return text[: match.end()] + decls + text[match.end():]


def _qname(name: str, nsmap: dict) -> str:
    if name[0] != "{":
        return name
    uri, local = name[1:].split("}", 1)
    if uri.startswith(_SENTINEL_NS):
        return f"{uri[len(_SENTINEL_NS):]}:{local}"
    for prefix, u in nsmap.items():
        if u == uri and prefix:
            return f"{prefix}:{local}"
    if uri == "http://www.w3.org/XML/1998/namespace":
        return f"xml:{local}"
    return local


def _feed_lxml(root: etree._Element, builder: _Builder, lines: tuple[list[int], list[int]] = ([], [])) -> None:
    element_lines, comment_lines = lines
    n_elements = n_comments = 0

    def comment(c: etree._Element) -> None:
        nonlocal n_comments
        line = comment_lines[n_comments] if n_comments < len(comment_lines) else c.sourceline
        n_comments += 1
        builder.comment(c.text or "", line)

    for sibling in reversed(list(root.itersiblings(preceding=True))):
        if isinstance(sibling, etree._Comment):
            comment(sibling)
    parent_ns: dict = {}
    for event, el in etree.iterwalk(root, events=("start", "end", "comment")):
        if event == "comment":
            if el is not root:
                comment(el)
                if el.tail:
                    builder.data(el.tail)
            continue
        if isinstance(el, etree._Entity):
            # Only reachable if a DTD got past _refuse_dtd; an entity is never resolved, nor silently dropped.
            raise MtlxSecurityError(f"entity reference {el.text} is not allowed", builder.filename, el.sourceline)
        if event == "end":
            builder.end()
            if el.tail and el is not root:
                builder.data(el.tail)
            continue
        nsmap = el.nsmap
        parent = el.getparent()
        parent_ns = parent.nsmap if parent is not None else {}
        attrs = [(f"xmlns:{p}" if p else "xmlns", u) for p, u in nsmap.items() if parent_ns.get(p) != u]
        attrs.extend((_qname(k, nsmap), v) for k, v in el.attrib.items())
        line = element_lines[n_elements] if n_elements < len(element_lines) else el.sourceline
        n_elements += 1
        builder.start(_qname(el.tag, nsmap), attrs, line)
        if el.text:
            builder.data(el.text)
    for sibling in root.itersiblings():
        if isinstance(sibling, etree._Comment):
            comment(sibling)


# -- expat, for documents deeper than libxml2 allows ------------------------------------------------------------
def _parse_deep(data: bytes, filename: str, strict: bool) -> _Builder:
    """Parse with expat, with the same recovery of an unescaped '<' as the lxml path (undeclared prefixes need
    none: expat reads without namespaces, and the builder warns or, when strict, refuses)."""
    builder = _Builder(filename, strict)
    try:
        _parse_with_expat(data, filename, builder)
        return builder
    except MtlxSecurityError:
        raise
    except MtlxParseError as exc:
        if strict or not _is_utf8(data):
            raise
        error = exc
    fixed, lines = _escape_lt_in_attributes(data.decode("utf-8"))
    if not lines:
        raise error
    builder = _Builder(filename, strict)
    try:
        _parse_with_expat(fixed.encode("utf-8"), filename, builder)
    except MtlxParseError:
        raise error from None
    builder.issues[:0] = [Issue(Severity.WARNING, "unescaped '<' inside an attribute value; read as '&lt;' "
                                "(recovery mode)", filename, line, code="recovered-lt") for line in lines]
    return builder


def _parse_with_expat(data: bytes, filename: str, builder: _Builder) -> None:
    parser = xml.parsers.expat.ParserCreate()
    parser.ordered_attributes = True
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)

    def start(tag: str, flat: list[str]) -> None:
        builder.start(tag, zip(flat[0::2], flat[1::2], strict=True), parser.CurrentLineNumber)

    def refuse(*_args: object) -> None:
        raise MtlxSecurityError("DTDs and entities are not allowed", filename, parser.CurrentLineNumber)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda _tag: builder.end()
    parser.CharacterDataHandler = builder.data
    parser.CommentHandler = lambda text: builder.comment(text, parser.CurrentLineNumber)
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        message = xml.parsers.expat.ErrorString(exc.code)
        raise MtlxParseError(f"malformed XML: {message} (column {exc.offset + 1})", filename, exc.lineno) from None
    finally:
        unset_handlers(parser)


__all__ = ["XINCLUDE_NS", "read_file", "read_string"]
