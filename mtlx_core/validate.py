"""Validate a document: every problem found, each with its file, line and name path. Never raises.

One walk over the main document in document order checks each element on its own (names, required attributes,
values, unknown kinds, node definitions) and resolves every connection with ``Resolver.step``, which owns the
scoping rules of nested graphs. The hops it returns become the edges of a dependency graph whose strongly
connected components are the cycles. Everything is iterative and linear, so documents nested thousands of levels
deep or holding tens of thousands of nodes validate quickly. The checks of ports (values, bindings, connections and
their types) are in ``validate_ports.py``, the one-pass checks of the commonest elements in ``validate_fast.py``.

Included documents are context only: their definitions, nodes and graphs are visible to the main document, but a
problem inside an included file is that file's own business. Only include-level problems are reported: an include
that was not loaded, and names an include brings that clash with the document's or an earlier include's.

Issue codes (stable, for tools and tests):

=======================  ========  ==============================================================================
code                     severity  meaning
=======================  ========  ==============================================================================
dangling-nodename        error     ``nodename`` names nothing in the port's scope
dangling-nodegraph       error     ``nodegraph`` names nothing in the port's scope
dangling-output          error     ``output`` names no output of the referenced node/graph (or of the scope)
dangling-interfacename   error     ``interfacename`` names no input of the interface graph or of its nodedef
dangling-nodedef         error     ``nodedef=`` of a node, functional graph or implementation names no nodedef
                                   (a warning in documents older than 1.39: MaterialX's upgrade renames those);
                                   the message names a companion file near the document that defines it
type-mismatch            error     a port's type differs from the type of what it reads
cycle                    error     an element depends on itself, possibly through nested graph boundaries
duplicate-name           error     two children of one element share a name (after includes are merged too)
missing-attribute        error     a required attribute (name, type, node, nodedef, href) is absent
bad-value                error     a value string does not parse as the port's type (a warning with
                                   ``strict=False``: the value is ignored, the input keeps its default)
no-nodedef               warning   no nodedef matches a node (only when a library is given)
undeclared-input         warning   a node input its nodedef does not declare (MaterialX: "Node interface
                                   error"); the rest of the node matches that nodedef and the input is ignored
too-many-bindings        warning   a node input with a value and a connection, or two connections (MaterialX:
                                   "Node input has too many bindings"); the first connection by the Resolver's
                                   precedence wins
unbound-input            warning   a node input with neither value nor connection (MaterialX: "Node input binds
                                   no value or connection"); the nodedef default applies
shadowed-nodedef         warning   a document nodedef named like a different library nodedef; the document's
                                   replaces the library's for every node
unknown-element          warning   an element kind MaterialX does not define in that place (kept, not dropped)
invalid-name             warning   a name with characters MaterialX's ``isValidName`` refuses
include-not-loaded       error     an ``<xi:include>`` whose document is not loaded
unused-input             info      an interface input of a compound nodegraph that nothing inside reads
=======================  ========  ==============================================================================
"""

from __future__ import annotations

import os

from .errors import Issue, Severity
from .library import Library
from .model import (
    Document,
    Element,
    Implementation,
    Include,
    Input,
    Node,
    NodeDef,
    NodeGraph,
    Output,
    Port,
    Token,
    is_unknown_kind,
    paused_collection,
)
from .resolve import Resolver
from .validate_fast import VALID_NAME_RE, fast_node, fast_node_input
from .validate_ports import PortChecks
from .validate_types import (
    companion_definitions,
    cycle_through,
    format_cycle,
    is_legacy_version,
    rough_match,
    strongly_connected,
)
from .values import shorten

ERROR, WARNING, INFO = Severity.ERROR, Severity.WARNING, Severity.INFO


def validate_document(doc: Document, library: Library | None = None, *, strict: bool = True,
                      read_version: str | None = None, matches: dict[int, NodeDef | None] | None = None
                      ) -> list[Issue]:
    """Every problem in ``doc`` (not in the files it includes), in document order.

    With a library, nodes are matched to nodedefs (document-local nodedefs count and win) and ``nodedef=``
    references are checked; without one those checks are skipped, since a miss can't be told from a definition
    the caller simply did not load. ``doc.read_issues`` are not repeated here.

    ``strict=False`` is recovery: a value that does not parse is a warning (the importer ignores it and the input
    keeps its default) instead of an error. ``read_version``: the version the document declared when it was read,
    for a document upgraded since (its missing nodedefs are judged as the old document's were). ``matches``: filled
    with the nodedef each node matched, by ``id(node)``, for a caller that plans the unchanged document next (the
    import: matching is most of what the plan would repeat per node).
    """
    with paused_collection():
        return _Validator(doc, library, strict, read_version, matches).run()


class _Validator(PortChecks):
    def __init__(self, doc: Document, library: Library | None, strict: bool = True, read_version: str | None = None,
                 matches: dict[int, NodeDef | None] | None = None):
        self.doc = doc
        self.matches = matches  # validate_document's: filled as nodes are matched
        self.file = doc.filename
        self.strict = strict
        self.read_version = doc.version if read_version is None else read_version
        self.legacy = is_legacy_version(self.read_version)
        self.base_library = library
        self._companions: dict[str, str] | None = None
        # Without a library, nodedef checks are skipped (a miss can't be told from a library not passed), but the
        # document's own definitions and implementations still resolve.
        self.has_library = library is not None
        self.defs = (library or Library()).with_document(doc)
        self.resolver = Resolver(self.defs)
        # (document-order index, sequence, issue): sorted once at the end.
        self.issues: list[tuple[int, int, Issue]] = []
        # Document-order index by element id, built only when an issue found after the walk needs it.
        self._order_map: dict[int, int] | None = None
        # Whether an element is of an unknown kind depends on its class, tag and parent tag only.
        self._unknown: dict[tuple, bool] = {}
        self._functional: dict[int, bool] = {}  # by graph id
        # The dependency graph: vertex ids by element id, the elements, and each vertex's successors.
        self.vertex: dict[int, int] = {}
        self.elements: list[Element] = []
        self.edges: list[list[int]] = []
        self.used_inputs: set[int] = set()
        self.interface_inputs: list[Input] = []
        self.includes: list[Include] = []
        self.graph_nodedefs: dict[int, NodeDef | None] = {}
        self.value_problems: dict[tuple[str, str], str | None] = {}
        self.valid_names: set[str] = set()

    def run(self) -> list[Issue]:
        doc = self.doc
        walk = doc.walk()
        next(walk)  # the document itself
        check = self._check_element
        # Nodes and their inputs, nearly all of a large document, are first offered to the one-pass checks, which
        # confirm the usual case or leave the element to the general checks untouched.
        for index, el in enumerate(walk, 1):
            cls = el.__class__
            if cls is Input:
                if fast_node_input(self, el):
                    continue
            elif cls is Node and fast_node(self, el):
                continue
            check(el, index)
        self._check_includes()
        self._check_cycles()
        self._check_unused_inputs()
        self.issues.sort(key=lambda item: (item[0], item[1]))
        return [issue for _, _, issue in self.issues]

    # -- reporting --------------------------------------------------------------------------------------------
    def _report(self, el: Element, severity: Severity, code: str, message: str, index: int | None = None) -> None:
        if index is None:
            order = self._order()
            index = order.get(id(el), len(order))
        issue = Issue(severity, message, self.file, el.line, el.name_path or el.tag, code)
        self.issues.append((index, len(self.issues), issue))

    def _order(self) -> dict[int, int]:
        if self._order_map is None:
            self._order_map = {id(el): i for i, el in enumerate(self.doc.walk())}
        return self._order_map

    # -- one element ------------------------------------------------------------------------------------------
    def _check_element(self, el: Element, index: int) -> None:
        parent = el.parent
        key = (el.__class__, el.tag, parent.tag if parent is not None else None)
        unknown = self._unknown.get(key)
        if unknown is None:
            unknown = self._unknown[key] = is_unknown_kind(el)
        if unknown:
            where = f"<{el.parent.tag}>" if el.parent is not None else "the document"
            self._report(el, WARNING, "unknown-element",
                         f"unknown element <{el.tag}> in {where}; kept as is", index)
            return
        if isinstance(el, Include):
            self.includes.append(el)
            if not el.attrs.get("href"):
                self._report(el, ERROR, "missing-attribute", "<xi:include> has no href", index)
            return
        self._check_name(el, index)
        check = self._checks.get(el.__class__)
        if check is None:  # a class of its own: the nearest known base decides
            check = self._checks[el.__class__] = next(
                (c for cls, c in self._checks.items() if cls is not Element and isinstance(el, cls)), _no_check)
        check(self, el, index)

    def _check_name(self, el: Element, index: int) -> None:
        name = el.attrs.get("name")
        if name is None:
            self._report(el, ERROR, "missing-attribute", f"<{el.tag}> has no name", index)
            return
        if name not in self.valid_names:
            if VALID_NAME_RE.match(name):
                self.valid_names.add(name)
            elif "/" in name:
                # Name paths join names with '/': 'a/b' would be the same path as graph b inside graph a.
                self._report(el, ERROR, "invalid-name", f"name '{shorten(name)}' contains '/', the name-path "
                             "separator (MaterialX refuses it)", index)
            else:
                self._report(el, WARNING, "invalid-name", f"name '{name}' has characters MaterialX refuses "
                             "(letters, digits, '_' and the namespace separator ':' only)", index)
        parent = el.parent
        first = parent.child(name) if parent is not None else el
        if first is not None and first is not el:
            where = f" (line {first.line})" if first.line else ""
            self._report(el, ERROR, "duplicate-name",
                         f"duplicate name '{name}': <{first.tag}>{where} has the same name in the same scope", index)

    def match(self, node: Node) -> NodeDef | None:
        """The node's nodedef, recorded in ``matches`` for the caller that asked for them."""
        nodedef = self.defs.match(node)
        if self.matches is not None:
            self.matches[id(node)] = nodedef
        return nodedef

    def _check_node(self, node: Node, index: int) -> None:
        if not node.attrs.get("type"):
            self._report(node, ERROR, "missing-attribute", f"node '{node.name}' has no type", index)
            return  # matching needs the type; the missing attribute is the one issue
        if not self.has_library:
            return
        explicit = node.attrs.get("nodedef")
        if explicit:
            if explicit not in self.defs.nodedefs:
                self._dangling_nodedef(node, explicit, index)
            return
        nodedef = self.match(node)
        if nodedef is None:
            rough = rough_match(self.defs, node)
            if rough is not None:
                nodedef, undeclared = rough
                for inp in undeclared:
                    self._report(inp, WARNING, "undeclared-input",
                                 f"input '{inp.name}' is not declared by nodedef '{nodedef.name}', which matches "
                                 f"the rest of node '{node.name}'; the input is ignored (MaterialX: node interface "
                                 "error)", index)
                return
            category = self.defs.category_of(node)
            known = len(self.defs.nodedefs_for(category))
            why = (f"; none of its {known} nodedefs fits the node's output and input types" if known
                   else "; the category has no nodedef")
            self._report(node, WARNING, "no-nodedef",
                         f"no nodedef for node category '{category}' with output type "
                         f"'{node.attrs.get('type', '')}'{why}", index)

    def _dangling_nodedef(self, el: Element, name: str, index: int) -> None:
        if self._companions is None:
            self._companions = companion_definitions(self.doc)
        companion = self._companions.get(name)
        if companion:
            message = (f"nodedef '{name}' not found: it is defined in '{companion}' near the document, which is "
                       "neither included nor on the library search path (pass its folder with --search-path, "
                       "or add it to the MaterialX library folders)")
        elif self.legacy:
            message = (f"nodedef '{name}' not found in the document or the loaded libraries; the document's "
                       f"version {self.read_version} may name a definition MaterialX has renamed or removed "
                       "since, or one in a library file that is not loaded (--search-path)")
        else:
            message = (f"nodedef '{name}' not found in the document, its includes or the loaded libraries (if "
                       "another file defines it, pass its folder with --search-path)")
        self._report(el, WARNING if self.legacy else ERROR, "dangling-nodedef", message, index)

    def _check_shadowing(self, nodedef: NodeDef, index: int) -> None:
        """A document nodedef named like a library nodedef replaces it for every node; say so when they differ
        (an identical copy changes nothing)."""
        if self.base_library is None or nodedef.parent is not self.doc:
            return
        other = self.base_library.nodedefs.get(nodedef.name)
        if other is None or other is nodedef or other == nodedef:
            return
        where = f" in {os.path.basename(other.source_file)}" if other.source_file else ""
        self._report(nodedef, WARNING, "shadowed-nodedef",
                     f"nodedef '{nodedef.name}' has the name of a different library definition{where}; this "
                     "document's definition replaces the library's for every node that uses it", index)

    def _check_nodedef(self, nodedef: NodeDef, index: int) -> None:
        if not nodedef.attrs.get("node"):
            self._report(nodedef, ERROR, "missing-attribute", f"nodedef '{nodedef.name}' has no node attribute",
                         index)
        self._check_shadowing(nodedef, index)

    def _check_token(self, token: Token, index: int) -> None:
        self._check_value(token, token.attrs.get("type"), index)

    def _check_graph(self, graph: NodeGraph, index: int) -> None:
        name = graph.nodedef_name
        if name and self.has_library and self.resolver.nodedef_of_graph(graph) is None:
            self._dangling_nodedef(graph, name, index)

    def _check_implementation(self, impl: Implementation, index: int) -> None:
        name = impl.attrs.get("nodedef")
        if not name:
            self._report(impl, ERROR, "missing-attribute", f"implementation '{impl.name}' has no nodedef", index)
        elif self.has_library and name not in self.defs.nodedefs:
            self._dangling_nodedef(impl, name, index)

    # -- the dependency graph ---------------------------------------------------------------------------------
    def _vertex_of(self, el: Element) -> int:
        v = self.vertex.setdefault(id(el), len(self.elements))
        if v == len(self.elements):
            self.elements.append(el)
            self.edges.append([])
        return v

    def _add_edge(self, source: Element, target: Element) -> None:
        v = self._vertex_of(source)
        self.edges[v].append(self._vertex_of(target))

    def _check_cycles(self) -> None:
        for component in strongly_connected(self.edges):
            order = self._order()
            start = min(component, key=lambda v: order.get(id(self.elements[v]), len(order)))
            path = [self.elements[v] for v in cycle_through(start, set(component), self.edges)]
            extra = len(component) - (len(path) - 1)
            message = format_cycle(path)
            if extra > 0:
                message += f" ({extra} more element{'s' if extra > 1 else ''} on other cycles through it)"
            self._report(path[0], ERROR, "cycle", message)

    # -- after the walk ---------------------------------------------------------------------------------------
    def _check_unused_inputs(self) -> None:
        for inp in self.interface_inputs:
            if id(inp) not in self.used_inputs:
                graph = inp.parent
                self._report(inp, INFO, "unused-input",
                             f"interface input '{inp.name}' of nodegraph '{graph.name}' is not used inside it")

    def _check_includes(self) -> None:
        """Include-level problems. MaterialX imports the included files first, in order, then reads the document's
        own elements; an element whose name is already taken is dropped silently (XmlIo ``importLibrary`` and
        ``elementFromXml``). So a clash with an include drops the *document's* element, and our tools, which look
        the document up first, would read a different element than MaterialX does: a duplicate name."""
        loaded = {id(inc): d for inc, d in self.doc.included}
        taken: dict[str, tuple[Element, Include]] = {}
        for inc in self.includes:
            included = loaded.get(id(inc))
            if included is None:
                if inc.attrs.get("href"):
                    self._report(inc, ERROR, "include-not-loaded", f"included file '{inc.href}' was not loaded")
                continue
            dropped: list[str] = []
            for d in included.all_documents():
                for el in d.elements():
                    name = el.attrs.get("name")
                    if name is not None and taken.setdefault(name, (el, inc))[0] is not el:
                        dropped.append(name)
            if dropped:
                names = ", ".join(f"'{n}'" for n in dropped[:5]) + (", ..." if len(dropped) > 5 else "")
                self._report(inc, ERROR, "duplicate-name",
                             f"{len(dropped)} top-level element(s) of '{inc.href}' have names an earlier include "
                             f"already defines; MaterialX drops them: {names}")
        for el in self.doc.elements():
            first = taken.get(el.attrs.get("name", ""))
            if first is not None and not isinstance(el, Include):
                inc = first[1]
                where = f" (line {inc.line})" if inc.line else ""
                self._report(el, ERROR, "duplicate-name",
                             f"duplicate name '{el.name}': the included file '{inc.href}'{where} defines it too; "
                             "MaterialX keeps the included element and drops this one")


def _no_check(_validator: _Validator, _el: Element, _index: int) -> None:
    """Elements whose name is all there is to check."""


# What is checked of each kind of element beyond its name, by class (subclasses find their base's).
_Validator._checks = {
    Input: _Validator._check_port, Output: _Validator._check_port, Port: _Validator._check_port,
    Node: _Validator._check_node,
    NodeGraph: _Validator._check_graph, NodeDef: _Validator._check_nodedef,
    Implementation: _Validator._check_implementation, Token: _Validator._check_token, Element: _no_check,
}


__all__ = ["validate_document"]
