"""The validator's checks of a port (an input or output): its type and value, a node input's bindings, and where
each connection leads (``Resolver.step``), with the type of what it reads.

``PortChecks`` is a part of ``validate._Validator``, which owns the reporting, the library view and the
dependency graph these checks add to; split out to keep each module readable.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from .errors import MtlxError, Severity
from .model import Document, Element, Implementation, Input, Node, NodeDef, NodeGraph, Port
from .resolve import Step, interface_graph_of, scope_of
from .validate_types import compatible_types, describe_target, invalid_value
from .values import shorten

if TYPE_CHECKING:
    from .library import Library
    from .resolve import Resolver

ERROR, WARNING = Severity.ERROR, Severity.WARNING
_CONNECTION_ATTRS = Port.CONNECTION_ATTRS


class PortChecks:
    """The port checks of ``validate._Validator`` (a base class of it: every attribute used here is its)."""

    defs: Library
    resolver: Resolver
    has_library: bool
    strict: bool
    used_inputs: set[int]
    interface_inputs: list[Input]
    value_problems: dict[tuple[str, str], str | None]
    _functional: dict[int, bool]
    _report: Callable[..., None]
    match: Callable[[Node], NodeDef | None]
    _add_edge: Callable[[Element, Element], None]

    # -- ports ------------------------------------------------------------------------------------------------
    def _check_port(self, port: Port, index: int) -> None:
        owner = port.parent
        port_type = port.attrs.get("type")
        if not port_type:
            port_type = self._check_missing_type(port, owner, index)
        if "value" in port.attrs and port_type:
            self._check_value(port, port_type, index)
        if isinstance(owner, Node) and isinstance(port, Input):
            self._check_bindings(port, index)
        if isinstance(owner, NodeGraph) and isinstance(port, Input) and not self._is_functional(owner):
            self.interface_inputs.append(port)
        if isinstance(owner, (Node, NodeGraph, Document)) and not port.attrs.keys().isdisjoint(_CONNECTION_ATTRS):
            self._check_connection(port, owner, index)

    def _is_functional(self, graph: NodeGraph) -> bool:
        functional = self._functional.get(id(graph))
        if functional is None:
            functional = self._functional[id(graph)] = self.resolver.is_functional(graph)
        return functional

    def _check_missing_type(self, port: Port, owner: Element | None, index: int) -> str | None:
        """A port without type: a node's port may take it from the nodedef; elsewhere type is required."""
        kind = "input" if isinstance(port, Input) else "output"
        if isinstance(owner, Node):
            if not self.has_library:
                return None  # can't tell whether a nodedef would declare it
            nodedef = self.match(owner)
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
        if problem and self.strict:
            self._report(el, ERROR, "bad-value", f"invalid {type_name} value '{shorten(text)}': {problem}", index)
        elif problem:
            self._report(el, WARNING, "bad-value", f"invalid {type_name} value '{shorten(text)}': {problem}; "
                         "ignored, the input keeps its default (strict mode refuses it)", index)

    def _check_bindings(self, port: Input, index: int) -> None:
        """MaterialX's rule for node inputs: exactly one binding (a value, or one connection)."""
        attrs = port.attrs
        count = ("interfacename" in attrs) + ("nodegraph" in attrs) + ("nodename" in attrs) + ("value" in attrs)
        if count == 1 and "output" not in attrs:
            return  # the common case: one binding
        bindings = [a for a in ("interfacename", "nodegraph", "nodename") if a in attrs]
        if "output" in attrs and not ("nodegraph" in attrs or "nodename" in attrs):
            bindings.append("output")
        if not bindings and "value" not in attrs:
            self._report(port, WARNING, "unbound-input",
                         f"input '{port.name}' binds no value or connection; the nodedef default applies "
                         "(MaterialX: node input binds no value or connection)", index)
        elif len(bindings) + ("value" in attrs) > 1:
            used = bindings[0] if bindings else "value"
            ignored = [*bindings[1:], *(["value"] if "value" in attrs and bindings else [])]
            self._report(port, WARNING, "too-many-bindings",
                         f"input '{port.name}' has {len(ignored) + 1} bindings: {used}='{shorten(attrs[used])}' "
                         f"is used, {', '.join(ignored)} ignored (MaterialX: node input has too many bindings)",
                         index)

    def _check_connection(self, port: Port, owner: Element, index: int) -> None:
        attrs = port.attrs
        if "interfacename" in attrs and self._unknowable_interface(port):
            return
        if "interfacename" in attrs and self._interface_outside_graph(port, owner, index):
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

    def _interface_outside_graph(self, port: Port, owner: Element, index: int) -> bool:
        """``interfacename`` where no graph interface is in reach: on an input of a top-level nodegraph (its
        interface is the graph's own inputs; there is no parent graph), or on a document-level node's input with
        no document ``<input>`` of that name. Reported with the real cause; True when reported."""
        name = port.attrs["interfacename"]
        if not isinstance(port, Input) or not isinstance(owner.parent, Document) or owner.parent.input(name):
            return False
        if isinstance(owner, NodeGraph):
            message = (f"interfacename '{name}' on input '{port.name}' of top-level nodegraph '{owner.name}': a "
                       "graph's input reads its parent graph's interface, and a top-level graph has no parent "
                       "graph (give the input a value, or connect it with nodename/nodegraph)")
        elif isinstance(owner, Node):
            message = (f"interfacename '{name}' on input '{port.name}' of document-level node '{owner.name}': "
                       "only a node inside a nodegraph reads an interface, and the document declares no "
                       f"<input name=\"{name}\"> of its own")
        else:
            return False
        self._report(port, ERROR, "dangling-interfacename", message, index)
        return True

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
            nodedef = self.match(target)
            declared = self.defs.nodedef_output(nodedef, step.output) if nodedef is not None else None
        return declared.attrs.get("type") if declared is not None else None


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
