"""The MaterialX document model.

Every element keeps its tag, all its attributes in document order (known or not), its children in order
(comments included), its parent and its source line. Typed accessors sit on top of that generic store, so
attributes we don't understand still survive a round trip. Tree walks are iterative: documents nested
thousands of levels deep never hit Python's recursion limit.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

from .model_compare import first_difference

# Element kinds MaterialX 1.38/1.39 define. Inside a document or a nodegraph, any other tag is a node whose
# category is the tag.
NODEGRAPH = "nodegraph"
INPUT = "input"
OUTPUT = "output"
INCLUDE_TAG = "xi:include"
XINCLUDE_NS = "http://www.w3.org/2001/XInclude"

# Tags that are never nodes. The value is the set of parent tags where they belong (None: anywhere).
KNOWN_KINDS: dict[str, frozenset[str] | None] = {
    "materialx": frozenset(),
    NODEGRAPH: frozenset({"materialx", NODEGRAPH}),
    INPUT: None,
    OUTPUT: None,
    "token": None,
    "nodedef": frozenset({"materialx"}),
    "implementation": frozenset({"materialx"}),
    "typedef": frozenset({"materialx"}),
    "member": frozenset({"typedef"}),
    "look": frozenset({"materialx"}),
    "lookgroup": frozenset({"materialx"}),
    "materialassign": frozenset({"look"}),
    "visibility": frozenset({"look"}),
    "variantset": frozenset({"materialx"}),
    "variant": frozenset({"variantset"}),
    "variantassign": frozenset({"look", "materialassign"}),
    "propertyset": frozenset({"materialx"}),
    "property": frozenset({"propertyset"}),
    "propertyassign": frozenset({"look"}),
    "propertysetassign": frozenset({"look"}),
    "collection": frozenset({"materialx"}),
    "geominfo": frozenset({"materialx"}),
    "geomprop": frozenset({"geominfo"}),
    "geompropdef": frozenset({"materialx"}),
    "unitdef": frozenset({"materialx"}),
    "unit": frozenset({"unitdef"}),
    "unittypedef": frozenset({"materialx"}),
    "attributedef": frozenset({"materialx"}),
    "targetdef": frozenset({"materialx"}),
    "backdrop": frozenset({"materialx", NODEGRAPH}),
    INCLUDE_TAG: None,
}
# Element kinds of MaterialX 1.37 and older. They are kept whole and written back; upgrading is not our job.
LEGACY_KINDS = frozenset(
    {"parameter", "shaderref", "bindinput", "bindparam", "bindtoken", "material", "override", "materialinherit",
     "shader", "opgraph", "geomattr", "geomattrdef", "constant_float"}
)
# Attributes inherited from the nearest ancestor that sets them (MaterialX spec, "Inherited attributes").
INHERITED_ATTRIBUTES = ("colorspace", "fileprefix", "geomprefix", "namespace", "target")


class _NoDeclarations(dict):
    """The namespace declarations of an element that makes none: one empty mapping shared by all of them (most
    elements of a large document), read-only so that no element's change can reach the others."""

    __slots__ = ()

    def _refuse(self, *_args: object, **_kwargs: object) -> None:
        raise TypeError("an element without namespace declarations shares this mapping; assign a new dict")

    __setitem__ = __delitem__ = __ior__ = clear = pop = popitem = setdefault = update = _refuse  # type: ignore

    def __reduce__(self) -> tuple:
        return (_no_declarations, ())  # one shared mapping after unpickling too


def _no_declarations() -> _NoDeclarations:
    return NO_NSDECLS


NO_NSDECLS = _NoDeclarations()


class Comment:
    """An XML comment, kept in its place among an element's children."""

    __slots__ = ("line", "parent", "text")
    tag = "#comment"

    def __init__(self, text: str, line: int | None = None):
        self.text = text
        self.line = line
        self.parent: Element | None = None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Comment) and other.text == self.text

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<Comment {self.text[:30]!r}>"


class Element:
    """A MaterialX element with a generic, order-keeping attribute store."""

    __slots__ = ("_index", "attrs", "children", "line", "nsdecls", "parent", "tag", "text")

    def __init__(self, tag: str, attrs: dict[str, str] | None = None, line: int | None = None):
        self.tag = tag
        self.attrs: dict[str, str] = dict(attrs) if attrs else {}
        # xmlns declarations made on this element, in order, as written (prefix -> uri); to add one, assign a dict.
        self.nsdecls: dict[str, str] = NO_NSDECLS
        self.children: list[Element | Comment] = []
        self.parent: Element | None = None
        self.line = line
        self.text: str | None = None
        self._index: dict[str, Element] | None = None

    # -- attributes -------------------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.attrs.get("name", "")

    @property
    def type(self) -> str:
        return self.attrs.get("type", "")

    def get(self, attr: str, default: str | None = None) -> str | None:
        return self.attrs.get(attr, default)

    def set(self, attr: str, value: str) -> None:
        if attr == "name" and self.parent is not None:
            self.parent._index = None
        self.attrs[attr] = value

    def remove_attr(self, attr: str) -> None:
        if attr == "name" and self.parent is not None:
            self.parent._index = None
        self.attrs.pop(attr, None)

    def inherited(self, attr: str) -> str | None:
        """The value of an inherited attribute: this element's own, else the nearest ancestor's."""
        el: Element | None = self
        while el is not None:
            value = el.attrs.get(attr)
            if value is not None:
                return value
            el = el.parent
        return None

    # -- tree -------------------------------------------------------------------------------------------------
    def add(self, child: Element | Comment, index: int | None = None) -> Element | Comment:
        child.parent = self
        if index is None:
            self.children.append(child)
        else:
            self.children.insert(index, child)
        self._index = None
        return child

    def remove(self, child: Element | Comment) -> None:
        self.children.remove(child)
        child.parent = None
        self._index = None

    def elements(self, tag: str | None = None) -> Iterator[Element]:
        """Child elements (comments skipped), optionally of one tag."""
        for c in self.children:
            if isinstance(c, Element) and (tag is None or c.tag == tag):
                yield c

    def child(self, name: str) -> Element | None:
        """The first child element with this name (duplicates are a validation issue, not a loss)."""
        index = self._index
        if index is None:
            index = {}
            for c in self.children:
                if isinstance(c, Element) and "name" in c.attrs:
                    index.setdefault(c.attrs["name"], c)
            self._index = index
        return index.get(name)

    def walk(self) -> Iterator[Element]:
        """This element and every descendant element, in document order, without recursion."""
        stack: list[Element] = [self]
        pop, extend = stack.pop, stack.extend
        while stack:
            el = pop()
            yield el
            if el.children:  # most elements of a large document are leaves
                extend([c for c in reversed(el.children) if c.__class__ is not Comment])

    def ancestors(self) -> Iterator[Element]:
        el = self.parent
        while el is not None:
            yield el
            el = el.parent

    @property
    def document(self) -> Document | None:
        el: Element | None = self
        while el is not None and not isinstance(el, Document):
            el = el.parent
        return el

    @property
    def depth(self) -> int:
        return sum(1 for _ in self.ancestors())

    @property
    def name_path(self) -> str:
        """Names from the document down, e.g. ``parentNG/childNG/multiplyNode``."""
        parts = []
        el: Element | None = self
        while el is not None and not isinstance(el, Document):
            parts.append(el.name or el.tag)
            el = el.parent
        return "/".join(reversed(parts))

    @property
    def source_file(self) -> str | None:
        doc = self.document
        return doc.filename if doc is not None else None

    def descendant(self, path: str) -> Element | None:
        """Follow a name path (``a/b/c``) down from this element."""
        el: Element | None = self
        for part in path.strip("/").split("/"):
            if el is None:
                return None
            el = el.child(part)
        return el

    # -- comparison -------------------------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Element):
            return NotImplemented
        return first_difference(self, other) is None

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.tag} {self.name_path!r}>"


class Port(Element):
    """An input or output: something a connection attribute can point from."""

    __slots__ = ()
    CONNECTION_ATTRS = ("nodename", "nodegraph", "output", "interfacename")

    @property
    def nodename(self) -> str | None:
        return self.attrs.get("nodename")

    @property
    def nodegraph(self) -> str | None:
        return self.attrs.get("nodegraph")

    @property
    def output(self) -> str | None:
        return self.attrs.get("output")

    @property
    def interfacename(self) -> str | None:
        return self.attrs.get("interfacename")

    @property
    def value(self) -> str | None:
        return self.attrs.get("value")

    @property
    def is_connected(self) -> bool:
        return any(a in self.attrs for a in ("nodename", "nodegraph", "interfacename")) or (
            "output" in self.attrs and isinstance(self, Input)
        )


class Input(Port):
    __slots__ = ()


class Output(Port):
    __slots__ = ()


class Token(Element):
    __slots__ = ()


class _HasPorts(Element):
    __slots__ = ()

    def inputs(self) -> list[Input]:
        return [c for c in self.children if isinstance(c, Input)]

    def outputs(self) -> list[Output]:
        return [c for c in self.children if isinstance(c, Output)]

    def tokens(self) -> list[Token]:
        return [c for c in self.children if isinstance(c, Token)]

    def input(self, name: str) -> Input | None:
        c = self.child(name)
        return c if isinstance(c, Input) else None

    def output_port(self, name: str) -> Output | None:
        c = self.child(name)
        return c if isinstance(c, Output) else None


class Node(_HasPorts):
    """A node instance; its category is its tag (``multiply``, ``image``, ``npr_test:toon_shade``)."""

    __slots__ = ()

    @property
    def category(self) -> str:
        return self.tag


class _Scope(_HasPorts):
    """Something that holds nodes and nodegraphs: a Document or a NodeGraph."""

    __slots__ = ()

    def nodes(self) -> list[Node]:
        return [c for c in self.children if isinstance(c, Node)]

    def nodegraphs(self) -> list[NodeGraph]:
        return [c for c in self.children if isinstance(c, NodeGraph)]


class NodeGraph(_Scope):
    """A nodegraph: a compound graph, nestable to any depth, or (with ``nodedef=``) a functional graph."""

    __slots__ = ()

    @property
    def nodedef_name(self) -> str | None:
        return self.attrs.get("nodedef")

    @property
    def is_functional(self) -> bool:
        return "nodedef" in self.attrs


class NodeDef(_HasPorts):
    __slots__ = ()

    @property
    def node(self) -> str:
        return self.attrs.get("node", "")

    @property
    def qualified_node(self) -> str:
        """The category a node instance uses for this nodedef, with its namespace prefix if any."""
        ns = self.inherited("namespace")
        return f"{ns}:{self.node}" if ns else self.node


class Implementation(_HasPorts):
    __slots__ = ()


class Include(Element):
    """``<xi:include href=…>``: kept in place; the included document is loaded beside it, never inlined."""

    __slots__ = ()

    @property
    def href(self) -> str:
        return self.attrs.get("href", "")


class Document(_Scope):
    """The ``<materialx>`` root, plus what reading it found out."""

    __slots__ = ("epilog", "filename", "included", "prolog", "read_issues", "xml_declaration")

    def __init__(self, tag: str = "materialx", attrs: dict[str, str] | None = None, line: int | None = None):
        super().__init__(tag, attrs, line)
        self.filename: str | None = None
        self.xml_declaration: str | None = '<?xml version="1.0"?>'
        # (include element, loaded document), in document order; nested includes hang off the child docs.
        self.included: list[tuple[Include, Document]] = []
        self.read_issues: list = []
        # Comments before and after the root element.
        self.prolog: list[Comment] = []
        self.epilog: list[Comment] = []

    @property
    def version(self) -> str:
        return self.attrs.get("version", "")

    def nodedefs(self) -> list[NodeDef]:
        return [c for c in self.children if isinstance(c, NodeDef)]

    def implementations(self) -> list[Implementation]:
        return [c for c in self.children if isinstance(c, Implementation)]

    def all_documents(self) -> Iterator[Document]:
        """This document and every document it includes, transitively, each once."""
        seen: set[int] = set()
        stack: list[Document] = [self]
        while stack:
            doc = stack.pop()
            if id(doc) in seen:
                continue
            seen.add(id(doc))
            yield doc
            stack.extend(reversed([d for _, d in doc.included]))

    def release(self) -> None:
        """Unlink every element of this document and the documents it includes from its parent, for a caller
        that is done with it: children and parents refer to each other, so a document is otherwise freed only by
        a full pass of Python's cycle collector, later and at the cost of every object in the process (75-95 ms in
        Blender after a 5,000-node import; freed at once, it costs about 5 ms). The document can't be used after
        this."""
        for doc in list(self.all_documents()):
            for el in list(doc.walk()):
                for child in el.children:
                    child.parent = None
                el._index = None
            doc.included = []

    def find(self, name: str) -> Element | None:
        """A top-level element by name, in this document or the documents it includes."""
        for doc in self.all_documents():
            el = doc.child(name)
            if el is not None:
                return el
        return None


_CLASS_BY_TAG: dict[str, type[Element]] = {
    NODEGRAPH: NodeGraph,
    INPUT: Input,
    OUTPUT: Output,
    "token": Token,
    "nodedef": NodeDef,
    "implementation": Implementation,
    INCLUDE_TAG: Include,
}
_NODE_SCOPES = ("materialx", NODEGRAPH)


def element_class(tag: str, parent_tag: str | None) -> type[Element]:
    """Which class models a tag found under a parent tag. Unknown tags in a graph scope are nodes."""
    cls = _CLASS_BY_TAG.get(tag)
    if cls is not None:
        return cls
    if tag in KNOWN_KINDS or tag in LEGACY_KINDS:
        return Element
    if parent_tag in _NODE_SCOPES:
        return Node
    return Element


def is_unknown_kind(el: Element) -> bool:
    """An element that is neither a known kind in its place nor a node: reported, never dropped."""
    if isinstance(el, (Node, Document)):
        return False
    allowed = KNOWN_KINDS.get(el.tag, frozenset()) if el.tag in KNOWN_KINDS else None
    if el.tag in LEGACY_KINDS:
        return False
    if el.tag not in KNOWN_KINDS:
        return True
    return allowed is not None and el.parent is not None and el.parent.tag not in allowed


def make_element(tag: str, attrs: dict[str, str] | None = None, parent: Element | None = None,
                 line: int | None = None) -> Element:
    """Create the right element class for a tag and attach it to a parent."""
    cls = element_class(tag, parent.tag if parent is not None else None)
    el = cls(tag, attrs, line)
    if parent is not None:
        parent.add(el)
    return el


@contextlib.contextmanager
def paused_collection() -> Iterator[None]:
    """Pause the cycle collector while a document is built or checked: tens of thousands of new objects in a row
    make it run over and over, and nothing made then is garbage before the whole job is done."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()
