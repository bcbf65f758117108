"""Build an ImportPlan with bpy: node groups innermost first, then materials that instance them.

Every RNA write costs time proportional to the tree being edited and to every tree using it (shared FACTS),
so each tree is finished before anything instances it, locations are written in one ``foreach_set``, and
recipe groups are built once per nodedef and shared.

Blender saves only datablocks that have users (shared FACTS): ``keep_built`` gives the materials and top-level
groups a build made a fake user, so they survive a save before anything uses them (nested and shared groups
are kept by the trees that use them). The pipeline's callers that import for the user call it (see
``pipeline.keep_imported``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import bpy

from ..blender import compat
from ..context import ImportContext, Progress, is_shared_group, is_top_level
from ..table.recipe import Recipe
from ..table.types import socket_type
from . import hooks
from .layout import layout_tree
from .plan import GROUP_INPUT, GROUP_OUTPUT, ImportPlan, NodePlan, SocketPlan, TreePlan
from .sockets import by_identifier, set_socket_value


@dataclass
class BuiltNode:
    node: bpy.types.Node
    inputs: dict[str, list[bpy.types.NodeSocket]] = field(default_factory=dict)  # MaterialX input -> Blender sockets
    outputs: dict[str, bpy.types.NodeSocket] = field(default_factory=dict)  # MaterialX output -> Blender socket


@dataclass
class BuildResult:
    groups: dict[str, bpy.types.ShaderNodeTree] = field(default_factory=dict)  # plan key -> node group
    materials: dict[str, bpy.types.Material] = field(default_factory=dict)  # plan key -> material
    node_count: int = 0
    warnings: list[str] = field(default_factory=list)
    # planned name -> the name Blender gave, for materials and non-shared groups whose name the file already held
    renamed: dict[str, str] = field(default_factory=dict)


class TreeBuilder:
    def __init__(self, plan: ImportPlan, ctx: ImportContext):
        self.plan = plan
        self.ctx = ctx
        self.result = BuildResult(warnings=ctx.warnings)
        # plan key -> (group, {input name: identifier}, {output name: identifier})
        self._interfaces: dict[str, tuple[bpy.types.ShaderNodeTree, dict[str, str], dict[str, str]]] = {}
        self._recipe_groups: dict[str, tuple[bpy.types.ShaderNodeTree, dict[str, str], dict[str, str]]] = {}
        # (node type, socket) this Blender lacks and (nodedef, render gap), each reported once
        self._missing: set[tuple[str, str]] = set()
        # group name -> how many levels of groups it holds, itself included (recipe groups and placeholders: 1)
        self._levels: dict[str, int] = {}

    def build(self, progress: Progress) -> BuildResult:
        count = len(self.plan.trees)
        for i, tree_plan in enumerate(self.plan.trees):
            if i % 8 == 0:
                progress(i / count, f"building {tree_plan.name}")
            if tree_plan.kind == "material":
                self._build_material(tree_plan)
            else:
                self._build_group(tree_plan)
        self._check_nesting()
        return self.result

    def _check_nesting(self) -> None:
        """Warn when groups nest deeper than this Blender's Cycles evaluates (5.3 stops at 101 levels and reads
        the deeper ones as 0, silently): the import is complete, only renders of the deepest graphs are wrong."""
        limit = compat.max_group_nesting()
        if limit is None or not self._levels:
            return
        name, deepest = max(self._levels.items(), key=lambda item: item[1])
        if deepest > limit:
            self.ctx.warn(f"node group '{name}' nests {deepest} levels of groups; Cycles in this Blender "
                          f"({'.'.join(map(str, compat.version()))}) evaluates at most {limit} and renders the "
                          "deeper levels as 0 (the groups are all built and export back whole)")

    # -- trees ------------------------------------------------------------------------------------------------
    def _new_group(self, name: str, inputs: list[SocketPlan], outputs: list[SocketPlan]
                   ) -> tuple[bpy.types.ShaderNodeTree, dict[str, str], dict[str, str]]:
        group = bpy.data.node_groups.new(name, "ShaderNodeTree")
        in_ids: dict[str, str] = {}
        out_ids: dict[str, str] = {}
        for sp in outputs:
            if sp.socket_type:
                out_ids[sp.name] = group.interface.new_socket(sp.name, in_out="OUTPUT",
                                                              socket_type=sp.socket_type).identifier
        for sp in inputs:
            if not sp.socket_type:
                continue
            item = group.interface.new_socket(sp.name, in_out="INPUT", socket_type=sp.socket_type)
            if sp.default is not None:
                set_socket_value(item, sp.mtlx_type, sp.default)
            in_ids[sp.name] = item.identifier
        return group, in_ids, out_ids

    def _build_group(self, tp: TreePlan) -> None:
        group, in_ids, out_ids = self._new_group(tp.name, tp.inputs, tp.outputs)
        for key, value in tp.props.items():
            group[key] = value
        self._interfaces[tp.key] = (group, in_ids, out_ids)
        self.result.groups[tp.key] = group
        if group.name != tp.name and not is_shared_group(tp.key):
            self.result.renamed[tp.name] = group.name
        if tp.props.get("mtlx_placeholder"):
            self._fill_placeholder(group, in_ids, out_ids)
            self._levels[group.name] = 1
            return
        gin = group.nodes.new("NodeGroupInput")
        gout = group.nodes.new("NodeGroupOutput")
        io = {GROUP_INPUT: BuiltNode(gin, outputs={n: s for n, s in self._map_ids(gin.outputs, in_ids).items()}),
              GROUP_OUTPUT: BuiltNode(gout, inputs={n: [s] for n, s in self._map_ids(gout.inputs, out_ids).items()})}
        self._fill(group, tp, io)
        self._levels[group.name] = 1 + self._inner_levels(io)

    def _inner_levels(self, built: dict[str, BuiltNode]) -> int:
        """The deepest nesting among the group nodes a tree just got (every child group is built before)."""
        return max((self._levels.get(b.node.node_tree.name, 1) for b in built.values()
                    if b.node.bl_idname == "ShaderNodeGroup" and b.node.node_tree is not None), default=0)

    def _build_material(self, tp: TreePlan) -> None:
        mat = bpy.data.materials.new(tp.name)
        if mat.name != tp.name:
            self.result.renamed[tp.name] = mat.name
        tree = compat.material_tree(mat)
        tree.nodes.clear()
        for key, value in tp.props.items():
            mat[key] = value
        self.result.materials[tp.key] = mat
        self._fill(tree, tp, {}, owner=mat)

    @staticmethod
    def _map_ids(sockets, ids: dict[str, str]) -> dict[str, bpy.types.NodeSocket]:
        by_id = by_identifier(sockets)
        return {name: by_id[ident] for name, ident in ids.items() if ident in by_id}

    def _fill(self, tree, tp: TreePlan, built: dict[str, BuiltNode], owner=None) -> None:
        linked: dict[str, set[str]] = {}
        for link in tp.links:
            linked.setdefault(link.to_node, set()).add(link.to_port)
        for np_ in tp.nodes:
            built[np_.name] = self._make_node(tree, np_, frozenset(linked.get(np_.name, ())))
        self.result.node_count += len(tp.nodes)
        unlinked: list[str] = []
        for link in tp.links:
            src = built.get(link.from_node)
            dst = built.get(link.to_node)
            out_socket = src.outputs.get(link.from_port) if src is not None else None
            in_sockets = dst.inputs.get(link.to_port, []) if dst is not None else []
            if out_socket is None or not in_sockets:
                # A connection Blender can't draw (a material-typed graph output, a document-level interface
                # input): the element keeps it, and export writes it back while Blender adds no link there.
                unlinked.append(f"{link.to_node}.{link.to_port}")
                self.ctx.warn(
                    f"{tp.name}: link {link.from_node}.{link.from_port} -> {link.to_node}.{link.to_port} "
                    "has no Blender socket; kept for export")
                continue
            for sock in in_sockets:
                tree.links.new(out_socket, sock)
        if unlinked:
            (owner or tree)["mtlx_unlinked"] = json.dumps(unlinked)
        layout_tree(tree, tp, built)

    # -- nodes ------------------------------------------------------------------------------------------------
    def _make_node(self, tree, np_: NodePlan, linked: frozenset[str] = frozenset()) -> BuiltNode:
        if np_.recipe is not None and np_.recipe.is_single:
            built = self._native(tree, np_.recipe, set(np_.values) | linked)
        elif np_.recipe is not None:
            group, in_ids, out_ids = self._recipe_group(np_)
            built = self._group_node(tree, group, in_ids, out_ids)
        else:
            group, in_ids, out_ids = self._interfaces[np_.group]
            built = self._group_node(tree, group, in_ids, out_ids)
        if np_.recipe is not None and np_.interface is not None:
            self._report_render_gaps(np_)
        node = built.node
        node.name = np_.name
        if np_.label:
            node.label = np_.label
        for key, value in np_.props.items():
            node[key] = value if not isinstance(value, dict) else _json(value)
        for name, (mtype, value) in np_.values.items():
            for sock in built.inputs.get(name, []):
                set_socket_value(sock, mtype, value)
        if np_.recipe is not None and np_.recipe.hook:
            hooks.run(np_.recipe.hook, node, np_, self.ctx)
        return built

    def _report_render_gaps(self, np_: NodePlan) -> None:
        """Say once per nodedef what this Blender renders wrong for a recipe it has no better one for
        (compat.render_gap: 4.5 reads boolean attributes as 0); the node is built as everywhere else."""
        nodedef = np_.props.get("mtlx_nodedef", np_.category)
        for spec in np_.recipe.nodes:
            for mtype in dict.fromkeys(np_.interface[1].values()):
                reason = compat.render_gap(spec.bl_idname, mtype)
                if reason is not None and (nodedef, reason) not in self._missing:
                    self._missing.add((nodedef, reason))
                    self.ctx.warn(f"{np_.name} ({nodedef}): {reason}")

    def _native(self, tree, recipe: Recipe, overridden: set[str]) -> BuiltNode:
        """A one-node recipe. Its fixed defaults are written only where no value or link replaces them: every
        socket write updates the whole tree (shared FACTS), and most nodes set or link most inputs."""
        spec = recipe.nodes[0]
        node = tree.nodes.new(spec.bl_idname)
        _set_props(node, spec.props)
        ins = self._present(node, by_identifier(node.inputs), [i for refs in recipe.inputs.values() for _, i in refs]
                            + list(spec.defaults))
        outs = by_identifier(node.outputs)
        skip = {ref[1] for name, refs in recipe.inputs.items() if name in overridden for ref in refs}
        for ident, value in spec.defaults.items():
            if ident not in skip and ident in ins:
                ins[ident].default_value = value
        inputs = {n: [ins[r[1]] for r in refs if r[1] in ins] for n, refs in recipe.inputs.items()}
        return BuiltNode(node, inputs=inputs,
                         outputs={n: outs[ref[1]] for n, ref in recipe.outputs.items()})

    def _present(self, node: bpy.types.Node, sockets: dict[str, bpy.types.NodeSocket], wanted: list[str]
                 ) -> dict[str, bpy.types.NodeSocket]:
        """The node's input sockets by identifier; a socket the recipe wants that this Blender's node lacks (4.5's
        Glass and Metallic BSDFs have no thin-film inputs) is left out of the recipe, said once per node type."""
        for ident in dict.fromkeys(w for w in wanted if w not in sockets):
            key = (node.bl_idname, ident)
            if key not in self._missing:
                self._missing.add(key)
                self.ctx.warn(f"this Blender's {node.bl_idname} has no '{ident}' input: that part of the MaterialX "
                              "node is left out (the rest of the recipe is built)")
        return sockets

    def _group_node(self, tree, group, in_ids: dict[str, str], out_ids: dict[str, str]) -> BuiltNode:
        node = tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        ins = self._map_ids(node.inputs, in_ids)
        return BuiltNode(node, inputs={n: [s] for n, s in ins.items()}, outputs=self._map_ids(node.outputs, out_ids))

    def _recipe_group(self, np_: NodePlan) -> tuple[bpy.types.ShaderNodeTree, dict[str, str], dict[str, str]]:
        """A multi-node recipe becomes a shared group named after its nodedef."""
        recipe = np_.recipe
        nodedef_name = np_.props.get("mtlx_nodedef", np_.category)
        cached = self._recipe_groups.get(nodedef_name)
        if cached is not None:
            return cached
        in_types, out_types = np_.interface or ({}, {})
        inputs = [SocketPlan(n, t, socket_type(t), np_.interface_defaults.get(n)) for n, t in in_types.items()]
        outputs = [SocketPlan(n, t, socket_type(t)) for n, t in out_types.items()]
        group, in_ids, out_ids = self._new_group(f"mx/{nodedef_name}", inputs, outputs)
        group["mtlx_nodedef"] = nodedef_name
        group["mtlx_recipe"] = 1
        gin = group.nodes.new("NodeGroupInput")
        gout = group.nodes.new("NodeGroupOutput")
        made: dict[str, bpy.types.Node] = {}
        for spec in recipe.nodes:
            node = group.nodes.new(spec.bl_idname)
            node.name = spec.key
            _set_props(node, spec.props)
            wanted = [*spec.defaults, *(ts for _, (tk, ts) in recipe.links if tk == spec.key),
                      *(i for refs in recipe.inputs.values() for k, i in refs if k == spec.key)]
            ins = self._present(node, by_identifier(node.inputs), wanted)
            for ident, value in spec.defaults.items():
                if ident in ins:
                    ins[ident].default_value = value
            made[spec.key] = node
        for (fk, fs), (tk, ts) in recipe.links:
            target = by_identifier(made[tk].inputs).get(ts)
            if target is not None:
                group.links.new(by_identifier(made[fk].outputs)[fs], target)
        gin_out = self._map_ids(gin.outputs, in_ids)
        for name, refs in recipe.inputs.items():
            if name in gin_out:
                for key, ident in refs:
                    target = by_identifier(made[key].inputs).get(ident)
                    if target is not None:
                        group.links.new(gin_out[name], target)
        gout_in = self._map_ids(gout.inputs, out_ids)
        for name, (key, ident) in recipe.outputs.items():
            if name in gout_in:
                group.links.new(by_identifier(made[key].outputs)[ident], gout_in[name])
        self._recipe_groups[nodedef_name] = (group, in_ids, out_ids)
        self._levels[group.name] = 1
        return group, in_ids, out_ids

    @staticmethod
    def _fill_placeholder(group, in_ids: dict[str, str], out_ids: dict[str, str]) -> None:
        """A labelled, empty group: typed like the nodedef, its outputs at their defaults."""
        frame = group.nodes.new("NodeFrame")
        frame.label = "UNSUPPORTED: kept for export"
        group.nodes.new("NodeGroupInput").location = (-300, 0)
        group.nodes.new("NodeGroupOutput").location = (300, 0)


def _set_props(node, props) -> None:
    # Each RNA write updates the whole tree (shared FACTS); a read is cheap, so skip writes that change nothing.
    for prop, value in props.items():
        if getattr(node, prop) != value:
            setattr(node, prop, value)


def _json(value: dict) -> str:
    return json.dumps(value)


def keep_built(result: BuildResult) -> None:
    """A fake user on every material and top-level group of a build (what an asset mark also gives)."""
    for key, group in result.groups.items():
        if is_top_level(key):
            group.use_fake_user = True
    for material in result.materials.values():
        material.use_fake_user = True


def build_plan(plan: ImportPlan, ctx: ImportContext, progress: Progress | None = None) -> BuildResult:
    """Build every tree of a plan; ``progress(fraction, message)`` is called as trees are built (an exception
    it raises stops the build, and the importer rolls back what was made)."""
    return TreeBuilder(plan, ctx).build(progress or ctx.progress)
