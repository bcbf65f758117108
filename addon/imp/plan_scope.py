"""The document scope of an import plan (no bpy): a tree per material, holding the document-level nodes it reads,
and one group for the document's loose nodes, outputs and top-level graphs.

A part of plan.py's Planner (``DocumentScope`` is one of its bases), kept apart by its job; it uses the
Planner's members (``_plan_members``, ``_link_port``, ``_socket``, ``resolver``, …).
"""

from __future__ import annotations

from ...mtlx_core.errors import MtlxError, Severity
from ...mtlx_core.model import Element, Node, NodeGraph, Output
from ..context import DOCUMENT_KEY
from . import channels
from .plan_data import CONNECTING, GROUP_OUTPUT, MATERIAL_CATEGORIES, TreePlan, element_props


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
