"""The reader's fast path: a plain document read by expat straight into the model, with no XML tree in between.

Plain means what nearly every MaterialX file is: an encoding expat decodes itself, no namespace declaration, no
prefixed tag or attribute name, nesting within libxml2's limit, and nothing to recover. Such a document needs none
of the general reader's namespace bookkeeping, so each start tag becomes a model element in one step, taking its
line from expat (the line where the tag begins, as messages want). No XML tree is built beside the model, and
the repeated attribute values of inputs share one string, which together cut the peak memory of validating a large
document to a third.

Anything else (a namespace, a prefix, malformed XML, deeper nesting) makes ``read_plain`` return None before the
caller sees a model, and the general reader in ``read.py`` reads the document as it always has, with libxml2's
messages and the recovery rules; so this path changes no result, only the time. The caller refuses DTDs before
either path runs; one that slips through to expat still ends this path.
"""

from __future__ import annotations

import re
import xml.parsers.expat

from .model import NO_NSDECLS, Comment, Document, Element, Input, element_class, paused_collection

# libxml2's nesting limit. A deeper document is the general reader's too: it reads those with expat on its own
# (and a test holds it to that).
LIBXML2_MAX_DEPTH = 2048
# A '>' followed, after any XML whitespace, by something other than '<': text (possessive, so that a long run of
# whitespace is scanned once).
_TEXT_AFTER_TAG_RE = re.compile(rb">[ \t\r\n]*+[^< \t\r\n]")


_HANDLERS = ("StartElementHandler", "EndElementHandler", "CommentHandler", "StartDoctypeDeclHandler",
             "EntityDeclHandler", "CharacterDataHandler")


class _NotPlainError(Exception):
    """The document needs the general reader."""


def read_plain(data: bytes, filename: str) -> Document | None:
    """The model of a plain document, or None when the general reader must read it."""
    parser = xml.parsers.expat.ParserCreate()
    parser.buffer_text = True
    parser.buffer_size = 1 << 16
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[Element] = []  # the open elements
    root: list[Document] = []  # the document, once its start tag is read
    prolog: list[Comment] = []
    epilog: list[Comment] = []
    # The element class of each (parent tag, tag): a few dozen pairs repeat over the whole document, so each is
    # classified once.
    classes: dict[str, dict[str, type[Element]]] = {}
    new = object.__new__
    push = stack.append

    # One string object per distinct attribute value of an input: its names, types, interface names and the node
    # names its connections repeat recur thousands of times in a large document. Other elements' values are
    # mostly unique names: interning them too saved 5% of the peak memory of validating a 100,000-node document
    # and cost 6% more instructions per read.
    values: dict[str, str] = {}
    same = values.setdefault

    # The root is the one start tag with no open element: a handler of its own, which hands over to ``start``,
    # keeps that test out of the handler every other element runs.
    def start_root(tag: str, attrs: dict[str, str]) -> None:
        if tag != "materialx":
            raise _NotPlainError  # the general reader words the error
        for key, value in attrs.items():
            attrs[key] = same(value, value)
        doc = Document(tag, attrs, parser.CurrentLineNumber)
        root.append(doc)
        push(doc)
        parser.StartElementHandler = start

    def start(tag: str, attrs: dict[str, str]) -> None:
        if ends:  # close the elements that ended since the last start tag (inline: this runs for nearly every tag)
            del stack[-len(ends):]
            ends.clear()
        # Only a start tag that closes nothing since the last one goes deeper: the depth is checked there alone.
        elif len(stack) >= LIBXML2_MAX_DEPTH:
            raise _NotPlainError
        parent = stack[-1]
        try:
            cls = classes[parent.tag][tag]
        except KeyError:
            cls = _classify(classes, tag, parent.tag)
        # The fields Element.__init__ sets (a test checks that every slot is), without its copy of the attributes:
        # expat's dict is new and ours. Inputs, most elements of a document, have a branch of their own: each
        # attribute store then always sees one class, which Python's specializing interpreter makes cheap (mixed
        # classes at one store make it fall back to a generic lookup every time).
        if cls is Input:
            for key in attrs:  # (not over items(): no tuple per attribute)
                value = attrs[key]
                attrs[key] = same(value, value)
            el = new(Input)
            el.tag = tag
            el.attrs = attrs
            el.nsdecls = NO_NSDECLS
            el.children = []
            el.parent = parent
            el.line = parser.CurrentLineNumber
            el.text = None
            el._index = None
        else:
            el = new(cls)
            el.tag = tag
            el.attrs = attrs
            el.nsdecls = NO_NSDECLS
            el.children = []
            el.parent = parent
            el.line = parser.CurrentLineNumber
            el.text = None
            el._index = None
        parent.children.append(el)
        push(el)

    # Expat hands each end tag to ``ends.append`` (a C call, where a Python handler would cost as much as a start
    # tag's), and whatever comes next (a start tag, a comment, text) first closes the elements that ended.
    ends: list[str] = []

    def close() -> None:
        del stack[-len(ends):]
        ends.clear()

    def comment(text: str) -> None:
        if ends:
            close()
        c = Comment(text, parser.CurrentLineNumber)
        if stack:
            c.parent = stack[-1]
            stack[-1].children.append(c)
        elif root:
            epilog.append(c)
        else:
            prolog.append(c)

    def refuse(*_args: object) -> None:
        raise _NotPlainError

    texts: dict[int, tuple[Element, list[str]]] = {}

    def character_data(text: str) -> None:
        if ends:
            close()
        if stack:
            entry = texts.get(id(stack[-1]))
            if entry is None:
                texts[id(stack[-1])] = (stack[-1], [text])
            else:
                entry[1].append(text)

    parser.StartElementHandler = start_root
    parser.EndElementHandler = ends.append
    parser.CommentHandler = comment
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    if _may_have_text(data):
        parser.CharacterDataHandler = character_data
    try:
        with paused_collection():
            parser.Parse(data, True)
    except (xml.parsers.expat.ExpatError, _NotPlainError, ValueError, LookupError):  # an encoding expat lacks
        return _given_up(root)
    finally:
        unset_handlers(parser)
    # Every tag and attribute name went through the parser's intern table, each once: a prefix (``xml:lang``,
    # MaterialX's ``npr:node``) or a namespace declaration anywhere is the general reader's. (A prefixed tag has
    # already ended the parse, in _classify.)
    if not root or any(":" in name or name == "xmlns" for name in parser.intern):
        return _given_up(root)
    doc = root[0]
    for el, parts in texts.values():
        el.text = element_text(parts, bool(el.children))
    doc.filename = filename
    doc.prolog = prolog
    doc.epilog = epilog
    return doc


def unset_handlers(parser: xml.parsers.expat.XMLParserType) -> None:
    """Unset an expat parser's handlers once it is done. They close over the parser, which holds them: unset, the
    parser goes as soon as its reader returns instead of waiting, with everything the handlers reach (the whole
    document), for the cycle collector."""
    for handler in _HANDLERS:
        setattr(parser, handler, None)


def _given_up(root: list[Document]) -> None:
    """None, for the general reader, having released what was built (freed now, not by the cycle collector)."""
    if root:
        root[0].release()


def element_text(parts: list[str], has_children: bool) -> str | None:
    """An element's text from its character data in document order, as both readers keep it."""
    text = "".join(parts)
    # Indentation is not content: only text with something in it is kept. Beside child elements, the whitespace
    # around it is the layout's (the writer indents children), so it is stripped there; otherwise writing and
    # reading again would grow it every time.
    if not text.strip():
        return None
    return text.strip() if has_children else text


def _classify(classes: dict[str, dict[str, type[Element]]], tag: str, parent_tag: str) -> type[Element]:
    if ":" in tag:
        raise _NotPlainError
    cls = classes.setdefault(parent_tag, {})[tag] = element_class(tag, parent_tag)
    return cls


def _may_have_text(data: bytes) -> bool:
    """Whether any element may hold text other than whitespace (a false yes only costs time).

    In a document without text, each '>' is followed by XML whitespace (space, tab, CR, LF) up to a '<' or the end;
    a '>' inside a comment or an attribute value can only give a false yes. CDATA sections are text too.
    """
    return b"<![CDATA[" in data or _TEXT_AFTER_TAG_RE.search(data) is not None


__all__ = ["element_text", "read_plain", "unset_handlers"]
