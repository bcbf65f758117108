"""The document scope of an import plan (no bpy): a tree per material, holding the document-level nodes it reads,
and one group for the document's loose nodes, outputs and top-level graphs.

A part of plan.py's Planner (``DocumentScope`` is one of its bases), kept apart by its job; it uses the
Planner's members (``_plan_members``, ``_link_port``, ``_socket``, ``resolver``, …).
"""

from __future__ import annotations

from ...mtlx_core.errors import MtlxError, Severity
from ...mtlx_core.model import Element, Input, Node, NodeGraph, Output
from ...mtlx_core.values import Value
from ..context import DOCUMENT_KEY
from ..table.recipe import recipe_for
from . import channels
from .plan_data import (
    CONNECTING,
    GROUP_INPUT,
    GROUP_OUTPUT,
    MATERIAL_CATEGORIES,
    LinkPlan,
    NodePlan,
    TreePlan,
    element_props,
)

# The mark of a constant node standing for a document-level <input> (exp/unmap.py writes interfacename= back).
DOCUMENT_INPUT = "document-input"


class DocumentScope:
    """Materials and loose document-level nodes, for the Planner."""

    def _plan_document_scope(self) -> None:
        doc_nodes = [n for n in self.doc.children if isinstance(n, Node)]
        covered: set[int] = set()
        for mat in [n for n in doc_nodes if n.category in MATERIAL_CATEGORIES]:
            members = self._upstream_members(mat)
            covered.update(id(m) for m in members)
            tree = TreePlan(key=f"material:{mat.name}", kind="material", name=mat.name, props=element_props(mat))
            self._plan_members(tree, members)
            self._add_tree(tree)
        # A light is an object, not a node (lights.py): no document group for it, no socket for an output reading it.
        loose = [n for n in doc_nodes if id(n) not in covered and not self._scene_light(n)]
        outputs = [o for o in self.doc.children if isinstance(o, Output) and not self._reads_light(o)]
        # A top-level graph input left to its defaultgeomprop reads the geometry only where the graph is used:
        # the document group is where it is used as the document means it (a helper node feeds the input).
        reads_geometry = any(i.get("defaultgeomprop") and not any(a in i.attrs for a in (*CONNECTING, "value"))
                             for g in self.doc.nodegraphs() if not g.is_functional for i in g.inputs())
        if loose or outputs or reads_geometry:
            stem = (self.doc.filename or "document").replace("\\", "/").rsplit("/", 1)[-1].rsplit(".", 1)[0]
            tree = TreePlan(key=DOCUMENT_KEY, kind="group", name=f"{stem} (document)", props={"mtlx_document": 1})
            graphs = [g for g in self.doc.nodegraphs() if not g.is_functional]
            self._plan_members(tree, [*loose, *graphs])
            tree.outputs = channels.expand_sockets(self._socket(o) for o in outputs)
            for out in outputs:
                self._link_port(tree, out, GROUP_OUTPUT, out.name)
            self._add_tree(tree)

    def _upstream_members(self, start: Node) -> list[Element]:
        """Document-level nodes and nodegraphs a material reads, in document order."""
        seen: dict[int, Element] = {id(start): start}
        stack: list[Element] = [start]
        while stack:
            el = stack.pop()
            for port in el.inputs() if isinstance(el, (Node, NodeGraph)) else ():
                try:
                    hop = self.resolver.step(port)
                except MtlxError:
                    continue
                if hop is None:
                    continue
                target = hop.element
                if isinstance(target, Output) and target.parent is self.doc:
                    try:
                        hop = self.resolver.step(target)
                    except MtlxError:
                        continue  # said where the link is planned
                    if hop is None:
                        continue
                    target = hop.element
                owner = target if isinstance(target, Node) else target.parent
                if isinstance(owner, (Node, NodeGraph)) and owner.parent is self.doc and id(owner) not in seen:
                    seen[id(owner)] = owner
                    stack.append(owner)
        return [c for c in self.doc.children if id(c) in seen]

    def _through_document_output(self, out: Output):
        """The step a document-level <output> takes (None: it holds no connection, or it dangles: said once)."""
        try:
            return self.resolver.step(out)
        except MtlxError as exc:
            self._issue(Severity.ERROR, exc.message, out)
            return None

    def _document_input(self, tree: TreePlan, port: Input, to_node: str, to_port: str) -> LinkPlan:
        """A link from a document-level <input> (read through interfacename): no Blender tree has an interface
        for it (a material's has none), so a generated constant node holds its value, one per tree and input,
        marked so that export writes the interfacename back instead of the node."""
        name = f"{DOCUMENT_INPUT}:{port.name}"
        if not any(n.name == name for n in tree.nodes):
            holder = self._constant_node(name, port.type, None, DOCUMENT_INPUT, mtlx_document_input=port.name)
            if holder is None:  # no constant of its type: the link stays undrawn and kept for export (builder)
                return LinkPlan(GROUP_INPUT, port.name, to_node, to_port)
            holder.label = port.name
            value = self._value(port)
            if value is not None:  # colour-managed and unit-converted as any input's value
                value = self.converter.apply(port, value, holder.props, self.issues)
            if value is not None:
                holder.values["value"] = (port.type, value)
            tree.nodes.append(holder)
        return LinkPlan(name, "out", to_node, to_port)

    def _constant_node(self, name: str, mtype: str, value: Value | None, mark: str, **props: str) -> NodePlan | None:
        """A generated ``constant`` of ``mtype`` holding ``value`` (its nodedef default when None), marked
        ``mtlx_generated`` so that export folds it back; None where this type's constant has no recipe."""
        nd = self.library.nodedefs.get(f"ND_constant_{mtype}")
        recipe = recipe_for(nd) if nd is not None else None
        if recipe is None:
            return None
        holder = NodePlan(name, "recipe", "constant", recipe=recipe,
                          props={"mtlx_generated": mark, "mtlx_category": "constant", "mtlx_nodedef": nd.name, **props})
        holder.interface, holder.interface_defaults = self._recipe_interface(nd, recipe)
        if value is not None:
            holder.values["value"] = (mtype, value)
        return holder
