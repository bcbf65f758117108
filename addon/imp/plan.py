"""Map a resolved MaterialX document onto a build plan: node trees, nodes and links, with no bpy in sight.

Every nodegraph becomes a TreePlan (a node group); a nested nodegraph is a group node in its parent's plan.
Each MaterialX node becomes one Blender node: a native node when the table has a one-node recipe, a shared
group (``mx/<nodedef>``) for a multi-node recipe or a nodegraph implementation from the data library, or a
labelled placeholder group when nothing maps. Materials (``surfacematerial``) become material trees holding
the document-level nodes they reach. Trees are listed in build order, innermost and definitions first,
because every bpy edit costs time proportional to the tree and to every tree that uses it (shared FACTS).
Values written on inputs reach Blender in the working colour space and target units (convert.py), recorded so
export writes them back as read. A color4/vector4 port also gets a companion Float socket for its 4th channel,
in every interface, value and link (channels.py). String and filename values are resolved here, for the build
hooks, and the string nodes are small groups (strings.py). The plan's data types are in plan_data.py, the
materials and the document group in plan_scope.py.

What every node of one nodedef shares (its interface and defaults) and what links ask of a node again (its nodedef,
its default output, its parent's name path) are worked out once (5,000 nodes: 0.51 s -> 0.26 s CPU).
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable

from ...mtlx_core.errors import Issue, MtlxError, Severity
from ...mtlx_core.library import Library
from ...mtlx_core.model import Document, Element, Input, Node, NodeDef, NodeGraph, Output, Port
from ...mtlx_core.resolve import Resolver
from ...mtlx_core.validate_types import rough_match
from ...mtlx_core.values import CLOSURE_TYPES, MtlxValueError, Value, parse_value
from ..context import VIA_OUTPUTS
from ..table.recipe import Recipe, port_types, recipe_for
from ..table.types import FOUR_CHANNEL_TYPES, is_matrix, is_property_only, socket_type
from . import channels, matrices
from .convert import ValueConverter
from .lights import LIGHTS, has_lights, is_light, reads_light, record_as_read
from .plan_data import CONNECTING as _CONNECTING
from .plan_data import (
    GROUP_INPUT,
    GROUP_OUTPUT,
    LOCATION_SCALE,
    MATERIAL_CATEGORIES,
    ImportPlan,
    LinkPlan,
    NodePlan,
    SocketPlan,
    TreePlan,
    element_props,
)
from .plan_scope import DocumentScope
from .strings import StringValues, is_string

MAX_PLACEHOLDER_INPUTS = 256  # sockets on a placeholder group; a node may list more (hostile input)
LIGHT_CATEGORIES = frozenset(LIGHTS)


class Planner(DocumentScope, StringValues):
    """Builds an ImportPlan for one document. ``string_sockets``: the running Blender has String interface
    sockets (strings.py)."""

    def __init__(self, doc: Document, library: Library,
                 prefer_definition: Callable[[NodeDef], bool] | None = None, string_sockets: bool = False,
                 matches: dict[int, NodeDef | None] | None = None):
        self.doc = doc
        self.string_sockets = string_sockets
        # A nodedef with an approximate recipe is planned as its nodegraph implementation where this says so
        # (import option approximate="osl": the colour noises wrap the vector ones, which become exact).
        self.prefer_definition = prefer_definition
        self.library = library.with_document(doc)
        self.resolver = Resolver(self.library)
        self.trees: dict[str, TreePlan] = {}
        self.order: list[str] = []
        self.issues: list[Issue] = []
        self.unsupported: list[dict[str, str]] = []
        self._pending: set[str] = set()  # definitions being planned: guards against self-referencing libraries
        self._instances: list[Node] = []  # node instances whose definitions are being planned, innermost last
        self._geompropdefs: dict[str, Element] | None = None
        self._geomprop_inputs: dict[int, tuple[tuple[str, str], ...]] = {}  # id(nodedef) -> (input, geomprop)
        # id(nodedef) -> (port types, defaults, issues saying them): see _recipe_interface
        self._recipe_interfaces: dict[int, tuple[tuple[dict[str, str], dict[str, str]], dict[str, Value],
                                                 list[Issue]]] = {}
        self._paths: dict[int, str] = {}  # id(element) -> its name path (_path)
        self._depths: dict[int, int] = {}  # id(element) -> its depth (_depth)
        self._graph_records: dict[int, dict] = {}  # id(graph) -> its record, as _graph_props made it
        # id(node) -> its nodedef (_match), starting from the validation's (plan_document's ``matches``)
        self._matched: dict[int, NodeDef | None] = dict(matches) if matches else {}
        self._default_outputs: dict[int, str] = {}  # id(node) -> the output a link without output= reads
        self._graph_keys: dict[int, str] = {}
        self._port_records: dict[tuple, str] = {}  # element_props' memo
        self.converter = ValueConverter(self.library, doc)
        self._lights = has_lights(doc)  # most documents have none: their outputs need no light check

    # -- entry ------------------------------------------------------------------------------------------------
    def plan(self) -> ImportPlan:
        for graph in self._graphs_innermost_first():
            self._plan_graph(graph)
        self._plan_document_scope()
        for tree in self.trees.values():
            channels.prune_links(tree, self.trees, GROUP_INPUT, GROUP_OUTPUT)
        return ImportPlan([self.trees[k] for k in self.order], self.issues, self.unsupported)

    def _graphs_innermost_first(self, roots: list[NodeGraph] | None = None) -> list[NodeGraph]:
        """Compound graphs in post-order (children before parents), iteratively."""
        out: list[NodeGraph] = []
        if roots is None:
            roots = [g for g in self.doc.nodegraphs() if not g.is_functional]
        stack: list[tuple[NodeGraph, bool]] = [(g, False) for g in reversed(roots)]
        while stack:
            graph, done = stack.pop()
            if done:
                out.append(graph)
                continue
            stack.append((graph, True))
            stack.extend((c, False) for c in reversed(graph.nodegraphs()))
        return out

    def _add_tree(self, tree: TreePlan) -> None:
        self.trees[tree.key] = tree
        self.order.append(tree.key)

    # -- nodegraphs -------------------------------------------------------------------------------------------
    def _graph_key(self, graph: NodeGraph) -> str:
        """A compound graph's plan key: its name path, or, inside a definition, below the definition's key."""
        return self._graph_keys.get(id(graph)) or self._path(graph)

    def _plan_graph(self, graph: NodeGraph, prefix: str = "") -> None:
        key = f"{prefix}/{self._path(graph)}" if prefix else self._path(graph)
        self._graph_keys[id(graph)] = key
        tree = TreePlan(key=key, kind="group", name=key, depth=self._depth(graph))
        outputs = [o for o in graph.outputs() if not self._reads_light(o)]  # a light's: no socket (_graph_props)
        tree.props = self._graph_props(graph)
        tree.inputs = [self._socket(i) for i in graph.inputs()]
        for port, sp in zip(graph.inputs(), tree.inputs, strict=True):
            if sp.default is not None and not is_string(port.type):
                sp.default = self.converter.apply(port, sp.default, tree.props, self.issues)
        tree.inputs = channels.expand_sockets(tree.inputs)
        tree.outputs = channels.expand_sockets(self._socket(o) for o in outputs)
        members: list[Element] = [c for c in graph.children if isinstance(c, (Node, NodeGraph))]
        self._plan_members(tree, members)
        for out in outputs:
            self._link_port(tree, out, GROUP_OUTPUT, out.name)
        self._add_tree(tree)

    def _socket(self, port: Port) -> SocketPlan:
        mtype = port.type
        string = self._string_socket_type(mtype)
        default = port.attrs.get("value") if string else self._value(port) if "value" in port.attrs else None
        return SocketPlan(port.name, mtype, socket_type(mtype) or string, default, dict(port.attrs))

    def _value(self, port: Port) -> Value | None:
        text = port.attrs.get("value")
        # Closures carry no value (a displacementshader input may still say value=""), strings are properties.
        if text is None or is_property_only(port.type) or port.type in CLOSURE_TYPES or socket_type(port.type) is None:
            return None
        try:
            return parse_value(port.type, text)
        except MtlxValueError as exc:
            self._issue(Severity.WARNING, f"value '{text}' ignored: {exc.message}", port, code="bad-value")
            return None

    def _plan_members(self, tree: TreePlan, members: list[Element]) -> None:
        for el in members:
            if isinstance(el, NodeGraph):
                node = NodePlan(el.name, "group", "nodegraph", group=self._graph_key(el), props=self._graph_props(el))
                self._place(node, el)
                tree.nodes.append(node)
                for port in el.inputs():
                    self._link_port(tree, port, el.name, port.name, node)
                    if port.get("defaultgeomprop") and not any(a in port.attrs for a in (*_CONNECTING, "value")):
                        # Unconnected and without a value: the graph reads the geometric property it names.
                        self._geomprop_helper(tree, el.name, port.name, port.get("defaultgeomprop"))
            elif not self._scene_light(el):  # a light is an object (lights.py), built beside the trees
                tree.nodes.append(self._plan_node(tree, el))

    def _graph_props(self, graph: NodeGraph) -> dict:
        """A compound graph's record (a copy of its own: the group tree and the group node instancing it both
        take one, and passes edit them apart). A light is an object, not a node (lights.py): the record keeps it,
        and an output reading it, as read, so export writes them back as they were."""
        props = self._graph_records.get(id(graph))
        if props is None:
            if not self._lights:  # nearly every document: no light to keep as read
                props = element_props(graph, self._path(graph), as_read=self._string_output_as_read)
            else:
                lit = {id(o) for o in graph.outputs() if self._reads_light(o)}
                props = element_props(graph, self._path(graph),
                                      as_read=lambda c: id(c) in lit or self._string_output_as_read(c))
                record_as_read(props, graph, self._scene_light)
            self._graph_records[id(graph)] = props
        return dict(props)

    def _scene_light(self, el: Node) -> bool:
        """A MaterialX light outside any definition: the import makes it a light object, no node."""
        return not self._instances and el.category in LIGHT_CATEGORIES and is_light(el, self._match(el))

    def _reads_light(self, port: Port) -> bool:
        """Whether a graph output reads a light (through child graphs' outputs): it has no socket."""
        return self._lights and reads_light(port, self.resolver, self._scene_light)

    def _place(self, node: NodePlan, el: Element) -> None:
        x, y = el.attrs.get("xpos"), el.attrs.get("ypos")
        if x is not None and y is not None:
            with contextlib.suppress(ValueError):  # a bad xpos is only cosmetic: lay the node out instead
                node.location = (float(x) * LOCATION_SCALE, -float(y) * LOCATION_SCALE)

    # -- nodes ------------------------------------------------------------------------------------------------
    def _plan_node(self, tree: TreePlan, el: Node) -> NodePlan:
        nodedef = self._match(el)
        ignored: set[str] = set()
        if nodedef is None:
            # MaterialX's rough match: inputs the nodedef doesn't declare (validation warned) are ignored.
            rough = rough_match(self.library, el)
            if rough is not None:
                nodedef, undeclared = rough
                ignored = {i.name for i in undeclared}
        props = element_props(el, self._path(el), ports=self._port_records)
        if nodedef is not None:
            props["mtlx_nodedef"] = nodedef.name
        node = NodePlan(el.name, "placeholder", el.category, props=props)
        self._place(node, el)
        recipe = recipe_for(nodedef) if nodedef is not None else None
        if recipe is not None and not recipe.exact and self.prefer_definition is not None and \
                self.prefer_definition(nodedef):
            recipe = None
        string_node = False
        if el.category in MATERIAL_CATEGORIES and recipe is not None:
            node.kind = "output"
        if recipe is not None:
            node.kind = node.kind if node.kind == "output" else "recipe"
            node.recipe = recipe
            node.interface, node.interface_defaults = self._recipe_interface(nodedef, recipe)
            if not recipe.exact:
                self._issue(Severity.INFO, f"'{el.category}' maps to Blender approximately: {recipe.note}", el)
        elif nodedef is not None and self.library.implementation_graph(nodedef) is not None:
            node.kind = "group"
            node.group = self._plan_definition(nodedef, el)
        elif string_node := self._string_node(el, nodedef, node):
            pass  # a constant, dot or geompropvalueuniform of a string type: its shared group (strings.py)
        else:
            node.group = self._plan_placeholder(el, nodedef)
            node.label = f"UNSUPPORTED {el.category}"
            self.unsupported.append({"category": el.category, "name_path": el.name_path})
            reason = "no node definition matches it" if nodedef is None else "no Blender mapping exists"
            self._issue(Severity.WARNING, f"'{el.category}' is not supported ({reason}); kept as a placeholder "
                        "group with its data", el)
        for port in el.inputs():
            if port.name not in ignored:
                self._link_port(tree, port, el.name, port.name, node)
        if nodedef is not None:
            self._default_geomprops(tree, el, nodedef)
        if string_node:
            self._label_string_node(node, el)
        return node

    def _recipe_interface(self, nodedef: NodeDef, recipe: Recipe
                          ) -> tuple[tuple[dict[str, str], dict[str, str]], dict[str, Value]]:
        """A recipe node's interface (port types, companions included) and its nodedef defaults: worked out once
        per nodedef, each node getting its own copies (later passes edit a node's in place). A nodedef default
        that doesn't parse is said for every node, as the first one said it."""
        cached = self._recipe_interfaces.get(id(nodedef))
        if cached is None:
            said = len(self.issues)
            interface = port_types(nodedef)
            declared = (self.library.nodedef_input(nodedef, n) for n in interface[0])
            defaults = {i.name: v for i in declared
                        if i is not None and "value" in i.attrs and (v := self._value(i)) is not None}
            carried = set(recipe.inputs) | set(recipe.outputs)
            channels.expand_interface(interface, defaults, carried.__contains__)
            matrices.expand_interface(interface, defaults, nodedef, self.library)  # rows (matrices.py)
            cached = self._recipe_interfaces[id(nodedef)] = (interface, defaults, self.issues[said:])
        else:
            self.issues += cached[2]
        (ins, outs), defaults, _ = cached
        return (dict(ins), dict(outs)), dict(defaults)

    def _path(self, el: Element) -> str:
        """``el.name_path``, remembered for the element and every ancestor on the way up: each costs a walk up to
        the document otherwise, and graphs nested 1,000 deep ask it of every level."""
        paths = self._paths
        found = paths.get(id(el))
        if found is not None:
            return found
        chain: list[Element] = []
        base = ""
        current: Element | None = el
        while current is not None and not isinstance(current, Document):
            known = paths.get(id(current))
            if known is not None:
                base = known
                break
            chain.append(current)
            current = current.parent
        for item in reversed(chain):
            own = item.attrs.get("name") or item.tag
            base = paths[id(item)] = f"{base}/{own}" if base else own
        return base

    def _depth(self, graph: NodeGraph) -> int:
        """``graph.depth`` (its ancestors, the document included), remembered like ``_path``."""
        chain: list[Element] = []
        depth = -1  # of the element above the chain: none yet
        current: Element | None = graph
        while current is not None:
            known = self._depths.get(id(current))
            if known is not None:
                depth = known
                break
            chain.append(current)
            current = current.parent
        for item in reversed(chain):
            depth = self._depths[id(item)] = depth + 1
        return depth

    def _default_geomprops(self, tree: TreePlan, el: Node, nodedef: NodeDef) -> None:
        """An input left unset whose nodedef names a ``defaultgeomprop`` (UV0, Nworld, …) reads that geometric
        node: Blender group sockets can't default to a geometric value, so a group would read 0 instead."""
        reads = self._geomprop_inputs.get(id(nodedef))
        if reads is None:  # once per nodedef (most have none): the walk through inherit= costs per node
            inherited = (self.library.nodedef_input(nodedef, n) for n in port_types(nodedef)[0])
            reads = self._geomprop_inputs[id(nodedef)] = tuple(
                (i.name, i.get("defaultgeomprop")) for i in filter(None, inherited) if i.get("defaultgeomprop"))
        for input_name, name in reads:
            port = el.input(input_name)
            if port is not None and any(a in port.attrs for a in (*_CONNECTING, "value")):
                continue
            self._geomprop_helper(tree, el.name, input_name, name)

    def _geomprop_helper(self, tree: TreePlan, to_node: str, to_port: str, name: str) -> None:
        """A geometric node (marked ``mtlx_defaultgeomprop``: export leaves the input unset again) reading the
        geompropdef ``name`` names, linked into ``to_node.to_port``; nothing when no recipe reads it."""
        definition = self._geompropdef(name)
        if definition is None:
            return
        category = definition.get("geomprop") or ""
        geo_nd = next((d for d in self.library.nodedefs_for(category)
                       if d.outputs() and d.outputs()[0].type == definition.type), None)
        recipe = recipe_for(geo_nd) if geo_nd is not None else None
        if recipe is None:
            return
        helper = NodePlan(f"{to_node}__{to_port}", "recipe", category, recipe=recipe, interface=port_types(geo_nd),
                          props={"mtlx_nodedef": geo_nd.name, "mtlx_defaultgeomprop": name})
        if definition.get("space"):
            helper.props["mtlx_strings"] = {"space": {"type": "string", "value": definition.get("space")}}
        if definition.get("index"):
            helper.values["index"] = ("integer", int(definition.get("index")))
        tree.nodes.append(helper)
        tree.links.append(LinkPlan(helper.name, geo_nd.outputs()[0].name, to_node, to_port))

    def _geompropdef(self, name: str) -> Element | None:
        if self._geompropdefs is None:
            self._geompropdefs = {}
            for d in [*self.doc.all_documents(), *self.library.documents]:
                for g in d.elements("geompropdef"):
                    self._geompropdefs.setdefault(g.name, g)
        return self._geompropdefs.get(name)

    def _plan_definition(self, nodedef: NodeDef, instance: Node) -> str:
        """A node group built from the nodegraph implementing a nodedef, once per nodedef, recursively.

        A nodedef with string or filename inputs gets one group per instance instead: Blender group sockets
        can't carry strings, so each instance's file names are baked into its own copy.
        """
        per_instance = any(is_property_only(i.type) for i in nodedef.inputs())
        key = f"mx/{nodedef.name}" + (f"/{self._path(instance)}" if per_instance else "")
        if key in self._pending:
            self._issue(Severity.ERROR, f"nodedef '{nodedef.name}' is implemented by a graph that uses itself "
                        "(a recursive definition can't be expanded)", instance)
            return key
        if key in self.trees:
            return key
        self._pending.add(key)
        self._instances.append(instance)
        graph = self.library.implementation_graph(nodedef)
        tree = TreePlan(key=key, kind="group", name=key, props={"mtlx_nodedef": nodedef.name,
                                                                 "mtlx_definition": graph.name})
        tree.inputs = channels.expand_sockets(self._socket(i) for i in nodedef.inputs())
        tree.outputs = channels.expand_sockets(self._socket(o) for o in nodedef.outputs())
        for inner in self._graphs_innermost_first(graph.nodegraphs()):  # compound graphs nested in the definition
            self._plan_graph(inner, prefix=key)
        self._plan_members(tree, [c for c in graph.children if isinstance(c, (Node, NodeGraph))])
        for out in graph.outputs():
            self._link_port(tree, out, GROUP_OUTPUT, out.name)
        self._instances.pop()
        self._pending.discard(key)
        self._add_tree(tree)  # after its own dependencies, which _plan_members added first
        return key

    def _plan_placeholder(self, el: Node, nodedef: NodeDef | None) -> str:
        key = f"mx/unsupported/{nodedef.name if nodedef is not None else el.category + ':' + el.type}"
        if key in self.trees:
            return key
        source = nodedef if nodedef is not None else el
        outputs = source.outputs() or [Output("output", {"name": "out", "type": el.type})]
        tree = TreePlan(key=key, kind="group", name=key,
                        props={"mtlx_placeholder": el.category, "mtlx_nodedef": nodedef.name if nodedef else ""})
        inputs = source.inputs()
        if len(inputs) > MAX_PLACEHOLDER_INPUTS:
            # Each interface socket costs time in proportion to the sockets already there (quadratic in total).
            self._issue(Severity.WARNING, f"'{el.category}' has {len(inputs)} inputs; its placeholder shows the "
                        f"first {MAX_PLACEHOLDER_INPUTS} (all are kept for export)", el)
            inputs = inputs[:MAX_PLACEHOLDER_INPUTS]
        tree.inputs = channels.expand_sockets(self._socket(i) for i in inputs)
        tree.outputs = channels.expand_sockets(self._socket(o) for o in outputs)
        self._add_tree(tree)
        return key

    # -- links ------------------------------------------------------------------------------------------------
    def _link_port(self, tree: TreePlan, port: Port, to_node: str, to_port: str, node: NodePlan | None = None
                   ) -> None:
        """Turn one port's connection into a link, or its value into a node input value."""
        try:
            hop = self.resolver.step(port)
        except MtlxError as exc:
            self._issue(Severity.ERROR, exc.message, port)
            return
        ptype = port.type
        if is_property_only(ptype) and not is_matrix(ptype) and self._string_port(port, hop, node):
            return  # strings.py: recorded on the node, or kept in the graph's record
        if hop is None:
            if node is not None and is_matrix(ptype):  # its rows (matrices.py)
                matrices.write_value(node, port)
                return
            if node is not None and "value" in port.attrs:
                value = self._value(port)
                if value is not None:
                    value = self.converter.apply(port, value, node.props, self.issues)
                if value is not None and ptype in ("color3", "color4") and min(value[:3]) < 0:
                    self._negative_colour(tree, node, port, value)
                elif value is not None:
                    node.values[port.name] = (ptype, value)
                fourth = channels.companion_value(value) if ptype in FOUR_CHANNEL_TYPES else None
                if fourth is not None:
                    node.values[channels.companion(port.name)] = ("float", fourth)
            return
        target = hop.element
        if isinstance(target, Output) and target.parent is self.doc:
            # An input reading a document-level <output> by name (output= alone) reads what that output reads;
            # the node remembers the spelling, so export writes output= again (exp/unmap.py).
            hop = self._through_document_output(target)
            if hop is None:
                return
            target = hop.element
            if node is not None and isinstance(target, Node):
                via = json.loads(node.props.get(VIA_OUTPUTS, "{}"))
                via[port.name] = [port.attrs["output"], target.name, hop.output or self._default_output(target)]
                node.props[VIA_OUTPUTS] = json.dumps(via)
        if is_matrix(ptype) and matrices.fold(self, port, node):
            return  # a constant matrix: its value on the rows
        if isinstance(target, Node):
            link = LinkPlan(target.name, hop.output or self._default_output(target), to_node, to_port)
        elif isinstance(target, Output) and isinstance(target.parent, NodeGraph):
            link = LinkPlan(target.parent.name, target.name, to_node, to_port)
        elif isinstance(target, Input) and target.parent is self.doc:
            link = self._document_input(tree, target, to_node, to_port)  # plan_scope.py: a constant node
        elif isinstance(target, Input):
            link = LinkPlan(GROUP_INPUT, target.name, to_node, to_port)
        else:
            link = None
        if link is None:
            return
        tree.links.append(link)
        if ptype in FOUR_CHANNEL_TYPES:  # the 4th channel travels beside it (dropped later where it can't)
            tree.links.append(LinkPlan(link.from_node, channels.companion(link.from_port), to_node,
                                       channels.companion(to_port)))
        elif is_matrix(ptype):  # one link per row
            tree.links.extend(matrices.row_links(link, ptype))

    def _negative_colour(self, tree: TreePlan, node: NodePlan, port: Port, value: tuple) -> None:
        """Blender colour sockets clamp a written value at 0, but a link carries any value: a colour with a
        negative channel is fed by a generated constant node (marked, so export folds it back into the value)."""
        holder = self._constant_node(f"{node.name}.{port.name}", "vector3", tuple(value[:3]), "negative-colour")
        if holder is None:
            self._issue(Severity.WARNING, f"negative colour {value} is clamped to 0 by Blender", port)
            node.values[port.name] = (port.type, value)
            return
        tree.nodes.append(holder)
        tree.links.append(LinkPlan(holder.name, "out", node.name, port.name))

    def _default_output(self, node: Node) -> str:
        name = self._default_outputs.get(id(node))
        if name is None:  # once per node: links from it ask again, and matching a node costs a walk of its ports
            outs = node.outputs()
            if outs:
                name = outs[0].name
            else:
                nd = self._match(node)
                name = nd.outputs()[0].name if nd is not None and nd.outputs() else "out"
            self._default_outputs[id(node)] = name
        return name

    def _match(self, node: Node) -> NodeDef | None:
        """``library.match``, once per node (its node is planned and read by links)."""
        try:
            return self._matched[id(node)]
        except KeyError:
            found = self._matched[id(node)] = self.library.match(node)
            return found

    def _issue(self, severity: Severity, message: str, el: Element, code: str = "") -> None:
        self.issues.append(Issue(severity, message, el.source_file, el.line, el.name_path, code))


def plan_document(doc: Document, library: Library, prefer_definition: Callable[[NodeDef], bool] | None = None,
                  string_sockets: bool = False, matches: dict[int, NodeDef | None] | None = None) -> ImportPlan:
    """The build plan of a document; ``string_sockets``: the running Blender has String interface sockets
    (compat), so string and filename ports of groups become sockets (strings.py). ``matches``: the nodedefs
    ``validate_document`` matched the same, unchanged document's nodes to, with the same library (by ``id(node)``;
    the plan matches the rest itself)."""
    return Planner(doc, library, prefer_definition, string_sockets, matches).plan()
