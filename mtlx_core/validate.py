"""Validate a document: every problem found, each with its file, line and name path. Never raises.

One walk over the main document in document order checks each element on its own (names, required attributes,
values, unknown kinds, node definitions) and resolves every connection with ``Resolver.step``, which owns the
scoping rules of nested graphs. The hops it returns become the edges of a dependency graph whose strongly
connected components are the cycles. Everything is iterative and linear, so documents nested thousands of levels
deep or holding tens of thousands of nodes validate quickly.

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
                                   (a warning in documents older than 1.39: MaterialX's upgrade renames those)
type-mismatch            error     a port's type differs from the type of what it reads
cycle                    error     an element depends on itself, possibly through nested graph boundaries
duplicate-name           error     two children of one element share a name (after includes are merged too)
missing-attribute        error     a required attribute (name, type, node, nodedef, href) is absent
bad-value                error     a value string does not parse as the port's type
no-nodedef               warning   no nodedef matches a node (only when a library is given)
unknown-element          warning   an element kind MaterialX does not define in that place (kept, not dropped)
invalid-name             warning   a name with characters MaterialX's ``isValidName`` refuses
include-not-loaded       error     an ``<xi:include>`` whose document is not loaded
unused-input             info      an interface input of a compound nodegraph that nothing inside reads
=======================  ========  ==============================================================================
"""

from __future__ import annotations

import re

from .errors import Issue, MtlxError, Severity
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
    Port,
    Token,
    is_unknown_kind,
)
from .resolve import Resolver, Step, interface_graph_of, scope_of
from .validate_types import (
    compatible_types,
    cycle_through,
    describe_target,
    format_cycle,
    invalid_value,
    is_legacy_version,
    strongly_connected,
)
from .values import shorten

ERROR, WARNING, INFO = Severity.ERROR, Severity.WARNING, Severity.INFO
# MaterialX's isValidName: letters, digits, '_' and ':' (the namespace separator).
_VALID_NAME_RE = re.compile(r"^[A-Za-z0-9_:]+$")
_CONNECTION_ATTRS = Port.CONNECTION_ATTRS


def validate_document(doc: Document, library: Library | None = None) -> list[Issue]:
    """Every problem in ``doc`` (not in the files it includes), in document order.

    With a library, nodes are matched to nodedefs (document-local nodedefs count and win) and ``nodedef=``
    references are checked; without one those checks are skipped, since a miss can't be told from a definition
    the caller simply did not load. ``doc.read_issues`` are not repeated here.
    """
    return _Validator(doc, library).run()


class _Validator:
    def __init__(self, doc: Document, library: Library | None):
        self.doc = doc
        self.file = doc.filename
        self.legacy = is_legacy_version(doc.version)
        # Without a library, nodedef checks are skipped (a miss can't be told from a library not passed), but the
        # document's own definitions and implementations still resolve.
        self.has_library = library is not None
        self.defs = (library or Library()).with_document(doc)
        self.resolver = Resolver(self.defs)
        # (document-order index, sequence, issue): sorted once at the end.
        self.issues: list[tuple[int, int, Issue]] = []
        self.order: dict[int, int] = {}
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
        for index, el in enumerate(doc.walk()):
            self.order[id(el)] = index
            if el is not doc:
                self._check_element(el, index)
        self._check_includes()
        self._check_cycles()
        self._check_unused_inputs()
        self.issues.sort(key=lambda item: (item[0], item[1]))
        return [issue for _, _, issue in self.issues]

    # -- reporting --------------------------------------------------------------------------------------------
    def _report(self, el: Element, severity: Severity, code: str, message: str, index: int | None = None) -> None:
        if index is None:
            index = self.order.get(id(el), len(self.order))
        issue = Issue(severity, message, self.file, el.line, el.name_path or el.tag, code)
        self.issues.append((index, len(self.issues), issue))

    # -- one element ------------------------------------------------------------------------------------------
    def _check_element(self, el: Element, index: int) -> None:
        if is_unknown_kind(el):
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
        if isinstance(el, Port):
            self._check_port(el, index)
        elif isinstance(el, Node):
            self._check_node(el, index)
        elif isinstance(el, NodeGraph):
            self._check_graph(el, index)
        elif isinstance(el, NodeDef):
            if not el.attrs.get("node"):
                self._report(el, ERROR, "missing-attribute", f"nodedef '{el.name}' has no node attribute", index)
        elif isinstance(el, Implementation):
            self._check_implementation(el, index)
        elif isinstance(el, Token):
            self._check_value(el, el.attrs.get("type"), index)

    def _check_name(self, el: Element, index: int) -> None:
        name = el.attrs.get("name")
        if name is None:
            self._report(el, ERROR, "missing-attribute", f"<{el.tag}> has no name", index)
            return
        if name not in self.valid_names:
            if _VALID_NAME_RE.match(name):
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
        if self.defs.match(node) is None:
            category = self.defs.category_of(node)
            known = len(self.defs.nodedefs_for(category))
            why = (f"; none of its {known} nodedefs fits the node's output and input types" if known
                   else "; the category has no nodedef")
            self._report(node, WARNING, "no-nodedef",
                         f"no nodedef for node category '{category}' with output type "
                         f"'{node.attrs.get('type', '')}'{why}", index)

    def _dangling_nodedef(self, el: Element, name: str, index: int) -> None:
        if self.legacy:
            self._report(el, WARNING, "dangling-nodedef",
                         f"nodedef '{name}' not found; the document's version {self.doc.version} predates the "
                         "library's, whose upgrade renames or removes such definitions", index)
        else:
            self._report(el, ERROR, "dangling-nodedef", f"nodedef '{name}' not found", index)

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

    # -- ports ------------------------------------------------------------------------------------------------
    def _check_port(self, port: Port, index: int) -> None:
        owner = port.parent
        port_type = port.attrs.get("type")
        if not port_type:
            port_type = self._check_missing_type(port, owner, index)
        if "value" in port.attrs and port_type:
            self._check_value(port, port_type, index)
        if isinstance(owner, NodeGraph) and isinstance(port, Input) and not self.resolver.is_functional(owner):
            self.interface_inputs.append(port)
        if isinstance(owner, (Node, NodeGraph, Document)) and not port.attrs.keys().isdisjoint(_CONNECTION_ATTRS):
            self._check_connection(port, owner, index)

    def _check_missing_type(self, port: Port, owner: Element | None, index: int) -> str | None:
        """A port without type: a node's port may take it from the nodedef; elsewhere type is required."""
        kind = "input" if isinstance(port, Input) else "output"
        if isinstance(owner, Node):
            if not self.has_library:
                return None  # can't tell whether a nodedef would declare it
            nodedef = self.defs.match(owner)
            declared = None
            if nodedef is not None:
                declared = (self.defs.nodedef_input(nodedef, port.name) if isinstance(port, Input)
                            else self.defs.nodedef_output(nodedef, port.name))
            if declared is not None and declared.type:
                return declared.type
            self._report(port, ERROR, "missing-attribute",
                         f"{kind} '{port.name}' has no type and no nodedef of '{owner.tag}' declares one", index)
        elif isinstance(owner, (NodeGraph, NodeDef, Document, Implementation)):
            self._report(port, ERROR, "missing-attribute", f"{kind} '{port.name}' has no type", index)
        return None

    def _check_value(self, el: Element, type_name: str | None, index: int) -> None:
        text = el.attrs.get("value")
        if text is None or not type_name:
            return
        key = (type_name, text)
        problem = self.value_problems.get(key, "?")
        if problem == "?":  # the same few value strings recur thousands of times in big documents
            problem = self.value_problems[key] = invalid_value(type_name, text)
        if problem:
            self._report(el, ERROR, "bad-value", f"invalid {type_name} value '{shorten(text)}': {problem}", index)

    def _check_connection(self, port: Port, owner: Element, index: int) -> None:
        attrs = port.attrs
        if "interfacename" in attrs and self._unknowable_interface(port):
            return
        try:
            step = self.resolver.step(port)
        except MtlxError as exc:
            self._report(port, ERROR, _dangling_code(port), exc.message, index)
            return
        if step is None:
            return
        target = step.element
        if "interfacename" in attrs and isinstance(target, Input) and isinstance(target.parent, NodeGraph):
            self.used_inputs.add(id(target))
        self._check_types(port, step, index)
        if not isinstance(target.parent, NodeDef):  # a nodedef's input is a sink: nothing to follow
            self._add_edge(owner if isinstance(owner, Node) else port, target)

    def _unknowable_interface(self, port: Port) -> bool:
        """Inside a functional graph whose nodedef can't be found, interface names can't be checked: the graph's
        own dangling-nodedef issue (or a library the caller did not pass) is the one thing to report."""
        graph = interface_graph_of(port)
        if graph is None or not graph.is_functional or graph.input(port.attrs["interfacename"]) is not None:
            return False
        return self.resolver.nodedef_of_graph(graph) is None

    def _check_types(self, port: Port, step: Step, index: int) -> None:
        port_type = port.attrs.get("type")
        # 'channels' is the 1.37/1.38 swizzle on a connection: it legally changes the type.
        if not port_type or "channels" in port.attrs:
            return
        source_type = self._source_type(step)
        if source_type and not compatible_types(port_type, source_type):
            kind = "input" if isinstance(port, Input) else "output"
            self._report(port, ERROR, "type-mismatch",
                         f"type mismatch: {kind} '{port.name}' is {port_type} but reads {source_type} from "
                         f"{describe_target(step)}", index)

    def _source_type(self, step: Step) -> str | None:
        target = step.element
        if not isinstance(target, Node):
            return target.attrs.get("type")
        node_type = target.attrs.get("type")
        if node_type and node_type != "multioutput":
            return node_type  # output= on a single-output node is ignored (spec, "Inputs")
        if step.output is None:
            return None
        declared = target.output_port(step.output)
        if declared is None:
            nodedef = self.defs.match(target)
            declared = self.defs.nodedef_output(nodedef, step.output) if nodedef is not None else None
        return declared.attrs.get("type") if declared is not None else None

    # -- the dependency graph ---------------------------------------------------------------------------------
    def _vertex_of(self, el: Element) -> int:
        key = id(el)
        v = self.vertex.get(key)
        if v is None:
            v = self.vertex[key] = len(self.elements)
            self.elements.append(el)
            self.edges.append([])
        return v

    def _add_edge(self, source: Element, target: Element) -> None:
        self.edges[self._vertex_of(source)].append(self._vertex_of(target))

    def _check_cycles(self) -> None:
        order = self.order
        for component in strongly_connected(self.edges):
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


def _dangling_code(port: Port) -> str:
    """Which reference failed, by the Resolver's precedence: interfacename, nodegraph, nodename, lone output."""
    attrs = port.attrs
    if "interfacename" in attrs:
        return "dangling-interfacename"
    scope = scope_of(port)
    for attr in ("nodegraph", "nodename"):
        if attr in attrs:
            target = scope.child(attrs[attr]) if scope is not None else None
            if target is not None and target is port.parent:
                return "cycle"  # a graph input reading its own graph's output
            if isinstance(target, (Node, NodeGraph)):
                return "dangling-output"
            return f"dangling-{attr}"
    return "dangling-output"


__all__ = ["validate_document"]
