"""String and filename values in the import plan (no bpy): resolved at plan time, held where Blender can hold them.

A part of plan.py's Planner (``StringValues`` is one of its bases), kept apart by its job; it uses the Planner's
members (``resolver``, ``library``, ``_instances``, ``_issue``, ``_socket``, ``_add_tree``, …).

Blender's shader nodes carry no string values while rendering: an Image Texture's file, an Attribute node's
name or a Vector Transform's spaces are properties of the node, set when it is built. So every string or filename
input is resolved here, to the value it finally reads, and recorded on the node (``mtlx_strings``) for the build
hooks:

* through graph interfaces and definition instances (the instance's own value wins, else the nodedef default);
* through the nodes that pass a string on unchanged: ``constant`` (its ``value``), ``dot`` (its ``in``) and
  ``geompropvalueuniform`` (its ``default``, see below), and through definitions built from them
  (``UsdPrimvarReader`` string/filename is a graph over ``geompropvalueuniform``);
* the filename's ``fileprefix`` (the nearest one, core ``resolved_filename``) and ``colorspace`` (on the value's
  element or above it, else on the consumer's input) are those of the element holding the value.

The nodes themselves are not placeholders: each becomes a small shared group per nodedef (``mx/ND_constant_filename``)
labelled with the value it passes on, so nothing is reported unsupported and export writes the node back from its
record. Where the running Blender has String sockets on shader group interfaces (5.3; not 5.0 or 4.5), the caller
says so (``string_sockets``): interface inputs and outputs of those types become String sockets holding their
values and string links are planned, so a group node shows and passes its file name. Without them, nothing string
is a socket; a nodegraph's string output is kept in its record as the element read (export writes it back as it
was) and its connection is not planned, so the build has nothing to warn about.

``geompropvalueuniform`` string/filename: MaterialX reads a uniform property of the geometry and falls back to
``default`` when the geometry has none. Blender can't look a string up per object at render time (the Attribute
node reads numbers, vectors and colours only; an Image Texture's image is one datablock per node), so the value is
``default``, what MaterialX gives on geometry without that property, and the import says so (an info line).
"""

from __future__ import annotations

import os
import re

from ...mtlx_core.errors import MtlxError, Severity
from ...mtlx_core.model import Element, Node, NodeDef, Port
from ...mtlx_core.resolve import Step, resolved_filename
from ...mtlx_core.values import STRING_TYPES
from .plan_data import GROUP_INPUT, GROUP_OUTPUT, LinkPlan, NodePlan, TreePlan

STRING_SOCKET = "NodeSocketString"  # the interface socket type, where the running Blender has it
# Nodes whose string or filename output is one of their inputs unchanged (geompropvalueuniform: see above).
STRING_NODES = {"constant": "value", "dot": "in", "geompropvalueuniform": "default"}
STRING_HOLDER = "mtlx_string_node"  # tree property of the shared group a string node instances
_LABEL_MAX = 63  # Blender keeps this many characters of a node label (measured: a longer one is cut)
# An absolute Windows path (drive letter or UNC share): on another system it names a file of the machine that
# wrote the document, and joining it to the document's folder would only make a path that exists nowhere.
_WINDOWS_ABSOLUTE = re.compile(r"^(?:[A-Za-z]:[\\/]|\\\\[^\\/]+[\\/])")
_GROUP_KINDS = frozenset({"group", "placeholder"})  # nodes whose inputs are their group's interface sockets


def is_string(mtype: str) -> bool:
    return mtype in STRING_TYPES


class StringValues:
    """String and filename ports, for the Planner."""

    string_sockets: bool = False  # the running Blender has String interface sockets (the Planner's option)

    def _string_socket_type(self, mtype: str) -> str | None:
        return STRING_SOCKET if self.string_sockets and is_string(mtype) else None

    def _string_output_as_read(self, el: Element) -> bool:
        """A graph's string or filename output that no socket can hold: its record keeps the element as read."""
        return not self.string_sockets and el.tag == "output" and is_string(el.attrs.get("type", ""))

    # -- string nodes -----------------------------------------------------------------------------------------
    def _string_node(self, el: Node, nodedef: NodeDef | None, node: NodePlan) -> bool:
        """Plan a constant, dot or geompropvalueuniform of a string type as an instance of its shared group
        (True), or leave the node to the caller (False)."""
        through = STRING_NODES.get(el.category)
        outputs = nodedef.outputs() if nodedef is not None else []
        if through is None or len(outputs) != 1 or not is_string(outputs[0].type):
            return False
        key = f"mx/{nodedef.name}"
        if key not in self.trees:
            tree = TreePlan(key=key, kind="group", name=key, props={"mtlx_nodedef": nodedef.name, STRING_HOLDER: 1})
            tree.inputs = [self._socket(i) for i in nodedef.inputs()]
            tree.outputs = [self._socket(o) for o in outputs]
            if self.string_sockets:
                tree.links.append(LinkPlan(GROUP_INPUT, through, GROUP_OUTPUT, outputs[0].name))
            self._add_tree(tree)
        node.kind, node.group = "group", key
        if el.category == "geompropvalueuniform":
            # Said on the instance a definition (UsdPrimvarReader) was expanded for, where the user can find it.
            where = self._instances[0] if self._instances else el
            self._issue(Severity.INFO, f"'{where.category}' reads a string geometric property, which Blender can't "
                        "look up per object: its default is used, as MaterialX does on geometry without that "
                        "property", where)
        return True

    def _label_string_node(self, node: NodePlan, el: Node) -> None:
        """A string node's label: the value it passes on (no socket shows it where Blender has no String
        sockets)."""
        record = (node.props.get("mtlx_strings") or {}).get(STRING_NODES[el.category])
        if record is None and el.input(STRING_NODES[el.category]) is None:
            nodedef = self._match(el)
            default = self.library.nodedef_input(nodedef, STRING_NODES[el.category]) if nodedef else None
            record = {"value": default.get("value")} if default is not None else None
        value = (record or {}).get("written") or (record or {}).get("value")
        if value:
            node.label = value if len(value) <= _LABEL_MAX else "…" + value[-(_LABEL_MAX - 1):]

    # -- string ports -----------------------------------------------------------------------------------------
    def _string_port(self, port: Port, hop: Step | None, node: NodePlan | None) -> bool:
        """A string, filename or array port (``is_property_only``, matrices aside) about to be linked into
        ``node`` (None: a graph output). True: it is done with (its value recorded); False: plan its link too
        (a String socket on both ends)."""
        if node is None:
            return not self.string_sockets and is_string(port.type)  # arrays keep the general path
        self._property_value(port, node)
        if not self.string_sockets or not is_string(port.type) or node.kind not in _GROUP_KINDS:
            return True
        if hop is not None:
            return False  # a group node's String socket, linked from what it reads
        if "value" in port.attrs:
            node.values[port.name] = (port.type, port.attrs["value"])  # as written, like an interface default
        return True

    def _property_value(self, port: Port, node: NodePlan) -> None:
        """Strings and filenames are node properties in Cycles: resolve them now (through interfaces, definition
        instances and string nodes) and record the value, with fileprefix applied and its colorspace, for the
        build hooks. A string computed by any other node can't be known before rendering: a warning."""
        source = self._constant_source(port)
        if source is None:
            return
        value = resolved_filename(source) if source.type == "filename" else source.get("value")
        if value is None:
            return
        record = {"type": port.type, "value": value}
        origin = source.source_file or self.doc.filename
        if origin:
            record["folder"] = os.path.dirname(os.path.abspath(origin))
        colorspace = source.inherited("colorspace") or port.inherited("colorspace")
        if colorspace:
            record["colorspace"] = colorspace
        if port.type == "filename" and os.name != "nt" and _WINDOWS_ABSOLUTE.match(value):
            # Looked for by its file name in the document's and the texture folders, never joined whole to them.
            base = re.split(r"[\\/]", value)[-1]
            self._issue(Severity.WARNING, f"file '{value}' is an absolute Windows path, from the machine that "
                        f"wrote the document; it is looked for here by its name '{base}' (beside the document "
                        "and in the texture folders)", source)
            record["value"] = base
            record["written"] = value
        node.props.setdefault("mtlx_strings", {})[port.name] = record

    def _constant_source(self, port: Port) -> Port | None:
        """The port holding a string or filename input's value (or its nodedef default), followed through
        interfaces, definition instances and string nodes; None (with a warning or an error) when the value
        comes from a node that computes it."""
        source: Element = port
        # The definition instances around the port, innermost last: each interface hop leaves one outwards, each
        # definition the chain enters (an instance read from outside) is one more inwards.
        instances: list[Node] = list(self._instances)
        frame = len(instances)
        seen: set[int] = set()
        while True:
            try:
                found = self.resolver.source(source)
            except MtlxError as exc:
                self._issue(Severity.ERROR, exc.message, port)
                return None
            if found.kind == "interface":
                frame -= 1
                outer = instances[frame].input(found.element.name) if frame >= 0 else None
                if outer is not None:
                    source = outer
                    continue
                return found.element  # the nodedef's default
            if found.kind != "node":
                return found.element  # a value, or an unconnected port
            node = found.element
            if id(node) in seen:
                break
            seen.add(id(node))
            nodedef = self._match(node)
            through = STRING_NODES.get(node.category)
            if through is not None:
                inner = node.input(through)
                if inner is None:
                    return self.library.nodedef_input(nodedef, through) if nodedef is not None else None
                source = inner
                continue
            graph = self.library.implementation_graph(nodedef) if nodedef is not None else None
            outputs = graph.outputs() if graph is not None else []
            out = next((o for o in outputs if o.name == found.output), outputs[0] if outputs else None)
            if out is None:
                break  # a node computing its string
            instances[frame:] = [node]  # into the definition: its interface is this node's inputs
            frame = len(instances)
            source = out
        self._issue(Severity.WARNING, f"{port.type} input '{port.name}' reads node '{node.name}' "
                    f"({node.category}), whose value can't be known before rendering; the input is left unset",
                    port)
        return None
