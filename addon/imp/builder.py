"""Build an ImportPlan with bpy: node groups innermost first, then materials that instance them.

Every RNA write costs time proportional to the tree being edited and to every tree using it (shared FACTS),
so every group's interface is made before any group node exists, each tree is finished before anything
instances it, a node's input values are written in one ``foreach_set`` (sockets.write_inputs) and its links
after all the tree's nodes, locations are written in one ``foreach_set`` per tree, and recipe groups are built
once per nodedef and shared. bench/import.py measures the result against raw bpy.

Blender saves only datablocks that have users (shared FACTS): ``keep_built`` gives the materials and top-level
groups a build made a fake user, so they survive a save before anything uses them (nested and shared groups
are kept by the trees that use them). The pipeline's callers that import for the user call it (see
``pipeline.keep_imported``).
"""

from __future__ import annotations

import json
from collections.abc import Set
from dataclasses import dataclass, field

import bpy

from ..blender import compat
from ..context import ImportContext, Progress, is_shared_group, is_top_level
from ..table.recipe import Recipe
from ..table.types import socket_type
from . import hooks, osl_fallback
from .layout import layout_tree
from .osl_plan import OSL_KIND
from .plan import GROUP_INPUT, GROUP_OUTPUT, ImportPlan, NodePlan, SocketPlan, TreePlan
from .sockets import SocketLayout, by_identifier, read_inputs, set_socket_value, socket_layout, write_inputs


@dataclass(slots=True)
class BuiltNode:
    node: bpy.types.Node
    # Sockets by index into node.inputs / node.outputs: a socket proxy is made only for the links that need it.
    inputs: dict[str, list[int]] = field(default_factory=dict)  # MaterialX input -> Blender input sockets
    outputs: dict[str, int] = field(default_factory=dict)  # MaterialX output -> Blender output socket
    layout: SocketLayout | None = None


_NONE: frozenset[str] = frozenset()  # a node no link reaches


@dataclass(slots=True)
class _NativeKind:
    """What every node of a one-node recipe shares (TreeBuilder._native_kind)."""

    layout: SocketLayout
    inputs: dict[str, list[int]]  # as BuiltNode's; BuiltNodes only read them
    outputs: dict[str, int]
    writes: tuple[tuple[str, object], ...]  # the recipe's props a fresh node doesn't hold already, in order
    # (input index, the recipe's fixed default, the MaterialX inputs whose value or link replaces it)
    defaults: tuple[tuple[int, object, frozenset[str]], ...]
    fresh: list[float] | None = None  # a fresh node's input values (read_inputs), once a node needs them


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
        # nodedef -> {MaterialX input: (node type, socket)} of recipe-group sockets this Blender lacks (_present)
        self._dropped: dict[str, dict[str, tuple[str, str]]] = {}
        # plan key -> how many levels of groups the group holds, itself included (recipe groups and placeholders: 1)
        self._levels: dict[str, int] = {}
        self._natives: dict[int, _NativeKind] = {}  # id(one-node recipe) -> what its nodes share (_native_kind)
        self._gaps_checked: set[tuple] = set()  # (nodedef, id(recipe), output types) whose render gaps were said
        self._single: dict[int, bool] = {}  # id(recipe) -> recipe.is_single
        # (node type, node group, inputs, outputs) -> the node's socket layout, read once
        self._layouts: dict[tuple[str, int, int, int], SocketLayout] = {}

    def build(self, progress: Progress) -> BuildResult:
        count = len(self.plan.trees)
        # Every group and its interface first, while no group node exists: an interface edit costs time in
        # proportion to the group nodes already nesting other groups (bpy 5.3.1: 2 ms per socket beside a chain of
        # 1,000 nested groups, 0.1 ms beside 1,000 groups nothing uses yet). Trees are then filled innermost first.
        for tree_plan in self.plan.trees:
            if tree_plan.kind != "material":
                self._declare_group(tree_plan)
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
        key, deepest = max(self._levels.items(), key=lambda item: item[1])
        name = self._interfaces[key][0].name if key in self._interfaces else key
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

    def _declare_group(self, tp: TreePlan) -> None:
        """A plan group and its interface, still empty (``_build_group`` fills it)."""
        group, in_ids, out_ids = self._new_group(tp.name, tp.inputs, tp.outputs)
        for key, value in tp.props.items():
            group[key] = value
        self._interfaces[tp.key] = (group, in_ids, out_ids)
        self.result.groups[tp.key] = group
        if group.name != tp.name and not is_shared_group(tp.key):
            self.result.renamed[tp.name] = group.name

    def _build_group(self, tp: TreePlan) -> None:
        group, in_ids, out_ids = self._interfaces[tp.key]
        if tp.props.get("mtlx_placeholder"):
            self._fill_placeholder(group, in_ids, out_ids)
            self._levels[tp.key] = 1
            return
        gin = group.nodes.new("NodeGroupInput")
        gout = group.nodes.new("NodeGroupOutput")
        io = {GROUP_INPUT: BuiltNode(gin, outputs=self._map_indices(gin.outputs, in_ids)),
              GROUP_OUTPUT: BuiltNode(gout, inputs={n: [i] for n, i in self._map_indices(gout.inputs,
                                                                                          out_ids).items()})}
        self._fill(group, tp, io)
        self._levels[tp.key] = 1 + self._inner_levels(tp)

    def _inner_levels(self, tp: TreePlan) -> int:
        """The deepest nesting among the group nodes of a tree (every group it instances is built before)."""
        return max((self._levels.get(np_.group, 1) if np_.recipe is None else 1
                    for np_ in tp.nodes if np_.recipe is None or not self._is_single(np_.recipe)), default=0)

    def _is_single(self, recipe: Recipe) -> bool:
        """``recipe.is_single``, worked out once per recipe (a property that walks the recipe's inputs)."""
        single = self._single.get(id(recipe))
        if single is None:
            single = self._single[id(recipe)] = recipe.is_single
        return single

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

    @staticmethod
    def _map_indices(sockets, ids: dict[str, str]) -> dict[str, int]:
        index = {s.identifier: i for i, s in enumerate(sockets)}
        return {name: index[ident] for name, ident in ids.items() if ident in index}

    def _layout(self, node: bpy.types.Node, group: bpy.types.ShaderNodeTree | None = None) -> SocketLayout:
        inputs, outputs = node.inputs, node.outputs
        key = (node.bl_idname, group.as_pointer() if group is not None else 0, len(inputs), len(outputs))
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layouts[key] = socket_layout(node)
        return layout

    def _fill(self, tree, tp: TreePlan, built: dict[str, BuiltNode], owner=None) -> None:
        linked: dict[str, set[str]] = {}
        for link in tp.links:
            linked.setdefault(link.to_node, set()).add(link.to_port)
        for np_ in tp.nodes:
            built[np_.name] = self._make_node(tree, np_, linked.get(np_.name, _NONE))
        self.result.node_count += len(tp.nodes)
        unlinked: list[str] = []
        new_link = tree.links.new
        for link in tp.links:
            src = built.get(link.from_node)
            dst = built.get(link.to_node)
            out_index = src.outputs.get(link.from_port) if src is not None else None
            in_indices = dst.inputs.get(link.to_port, ()) if dst is not None else ()
            if out_index is None or not in_indices:
                # A connection Blender can't draw (a material-typed graph output, a document-level interface
                # input): the element keeps it, and export writes it back while Blender adds no link there.
                unlinked.append(f"{link.to_node}.{link.to_port}")
                self.ctx.warn(
                    f"{tp.name}: link {link.from_node}.{link.from_port} -> {link.to_node}.{link.to_port} "
                    "has no Blender socket; kept for export")
                continue
            out_socket = src.node.outputs[out_index]
            dst_inputs = dst.node.inputs
            for index in in_indices:
                new_link(out_socket, dst_inputs[index])
        if unlinked:
            (owner or tree)["mtlx_unlinked"] = json.dumps(unlinked)
        layout_tree(tree, tp, built)

    # -- nodes ------------------------------------------------------------------------------------------------
    def _make_node(self, tree, np_: NodePlan, linked: Set[str] = _NONE) -> BuiltNode:
        # input index -> (MaterialX type, or None for a socket value, value): written at once, after the props
        pending: dict[int, tuple[str | None, object]] = {}
        single = np_.recipe is not None and self._is_single(np_.recipe)
        if np_.kind == OSL_KIND:  # the approximate="osl" option: a Script node running MaterialX's OSL
            node, inputs, outputs, layout = osl_fallback.script_node(tree, np_, self.ctx)
            built = BuiltNode(node, inputs=inputs, outputs=outputs, layout=layout)
        elif single:
            built = self._native(tree, np_.recipe, np_.values, linked, pending)
        elif np_.recipe is not None:
            group, in_ids, out_ids = self._recipe_group(np_)
            built = self._group_node(tree, group, in_ids, out_ids)
        else:
            group, in_ids, out_ids = self._interfaces[np_.group]
            built = self._group_node(tree, group, in_ids, out_ids)
        if np_.recipe is not None and np_.interface is not None:
            self._report_render_gaps(np_)
            self._say_dropped(np_, linked)
        node = built.node
        node.name = np_.name
        if np_.label:
            node.label = np_.label
        for key, value in np_.props.items():
            node[key] = value if not isinstance(value, dict) else _json(value)
        for name, typed in np_.values.items():
            for index in built.inputs.get(name, ()):
                pending[index] = typed
        current = None
        if pending and single and built.layout.bulk:
            # Every fresh node of a recipe holds the same values here (its type's defaults): read them once.
            kind = self._natives[id(np_.recipe)]
            current = kind.fresh
            if current is None:
                current = kind.fresh = read_inputs(node, built.layout)
        write_inputs(node, built.layout, pending, current)
        if np_.recipe is not None and np_.recipe.hook:
            hooks.run(np_.recipe.hook, node, np_, self.ctx)
        return built

    def _say_dropped(self, np_: NodePlan, linked: Set[str]) -> None:
        """Warn, once per nodedef and input, where an instance sets an input whose socket this Blender lacks."""
        nodedef = np_.props.get("mtlx_nodedef", np_.category)
        for name, (bl_idname, ident) in self._dropped.get(nodedef, {}).items():
            value = np_.values.get(name)
            used = name in linked or (value is not None and value[1] != np_.interface_defaults.get(name))
            if used and (nodedef, name) not in self._missing:
                self._missing.add((nodedef, name))
                self.ctx.warn(f"{np_.name} ({nodedef}): '{name}' is left out: this Blender's {bl_idname} has no "
                              f"'{ident}' input")

    def _report_render_gaps(self, np_: NodePlan) -> None:
        """Say once per nodedef what this Blender renders wrong for a recipe it has no better one for
        (compat.render_gap: 4.5 reads boolean attributes as 0); the node is built as everywhere else."""
        nodedef = np_.props.get("mtlx_nodedef", np_.category)
        checked = (nodedef, id(np_.recipe), *np_.interface[1].values())
        if checked in self._gaps_checked:  # the same answer for every node of a nodedef
            return
        self._gaps_checked.add(checked)
        for spec in np_.recipe.nodes:
            for mtype in dict.fromkeys(checked[2:]):
                reason = compat.render_gap(spec.bl_idname, mtype)
                if reason is not None and (nodedef, reason) not in self._missing:
                    self._missing.add((nodedef, reason))
                    self.ctx.warn(f"{np_.name} ({nodedef}): {reason}")

    def _native(self, tree, recipe: Recipe, values: dict[str, tuple], linked: Set[str],
                pending: dict[int, tuple]) -> BuiltNode:
        """A one-node recipe. Its fixed defaults go into ``pending`` only where no value (``values``, by MaterialX
        input) or link (``linked``) replaces them."""
        spec = recipe.nodes[0]
        node = tree.nodes.new(spec.bl_idname)
        kind = self._natives.get(id(recipe))
        if kind is None:  # the first node of a recipe: what every later one repeats is worked out on it
            kind = self._natives[id(recipe)] = self._native_kind(node, recipe)
        else:
            for prop, value in kind.writes:
                setattr(node, prop, value)
        for index, value, replaced_by in kind.defaults:
            if replaced_by.isdisjoint(values) and replaced_by.isdisjoint(linked):
                pending[index] = (None, value)
        return BuiltNode(node, inputs=kind.inputs, outputs=kind.outputs, layout=kind.layout)

    def _native_kind(self, node: bpy.types.Node, recipe: Recipe) -> _NativeKind:
        """What every node of a one-node recipe shares, read from its first, fresh node (after its props are
        written): a fresh node of one type holds the same values, so the writes a recipe's props need, the socket
        layout and what this Blender's node lacks are the same for all of them (each RNA read and write is a bpy
        call, and writes update the whole tree)."""
        spec = recipe.nodes[0]
        writes = tuple((prop, value) for prop, value in spec.props.items() if _set_prop(node, prop, value))
        layout = self._layout(node)
        ins, outs = layout.inputs, layout.outputs
        self._present(node, ins, [i for refs in recipe.inputs.values() for _, i in refs] + list(spec.defaults))
        defaults = tuple((ins[ident], value, frozenset(n for n, refs in recipe.inputs.items()
                                                        if any(r[1] == ident for r in refs)))
                         for ident, value in spec.defaults.items() if ident in ins)
        return _NativeKind(layout, {n: [ins[r[1]] for r in refs if r[1] in ins] for n, refs in recipe.inputs.items()},
                           {n: outs[ref[1]] for n, ref in recipe.outputs.items()}, writes, defaults)

    def _present(self, node: bpy.types.Node, sockets: dict[str, object], wanted: list[str],
                 group: tuple[str, Recipe, str] | None = None) -> dict[str, object]:
        """The node's input sockets by identifier; a socket the recipe wants that this Blender's node lacks (4.5's
        Glass and Metallic BSDFs have no thin-film inputs) is left out of the recipe, said once per node type.
        In a recipe group (``group``: nodedef, recipe, node key), a missing socket fed only straight from group
        inputs (5.0's Principled BSDF has no Thin Wall) is said only where an instance sets one of those inputs:
        left at its default, nothing is lost (``_say_dropped``)."""
        for ident in dict.fromkeys(w for w in wanted if w not in sockets):
            if group is not None:
                nodedef, recipe, key = group
                direct = [n for n, refs in recipe.inputs.items() if (key, ident) in refs]
                if direct and not any(to == (key, ident) for _, to in recipe.links):
                    for name in direct:
                        self._dropped.setdefault(nodedef, {})[name] = (node.bl_idname, ident)
                    continue
            key = (node.bl_idname, ident)
            if key not in self._missing:
                self._missing.add(key)
                self.ctx.warn(f"this Blender's {node.bl_idname} has no '{ident}' input: that part of the MaterialX "
                              "node is left out (the rest of the recipe is built)")
        return sockets

    def _group_node(self, tree, group, in_ids: dict[str, str], out_ids: dict[str, str]) -> BuiltNode:
        node = tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        layout = self._layout(node, group)
        ins, outs = layout.inputs, layout.outputs
        return BuiltNode(node, inputs={n: [ins[i]] for n, i in in_ids.items() if i in ins},
                         outputs={n: outs[i] for n, i in out_ids.items() if i in outs}, layout=layout)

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
            ins = self._present(node, by_identifier(node.inputs), wanted, (nodedef_name, recipe, spec.key))
            for ident, value in spec.defaults.items():
                if ident in ins:
                    set_socket_value(ins[ident], None, value)  # a 4-value colour default into a 3-value socket too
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
        return group, in_ids, out_ids

    @staticmethod
    def _fill_placeholder(group, in_ids: dict[str, str], out_ids: dict[str, str]) -> None:
        """A labelled, empty group: typed like the nodedef, its outputs at their defaults."""
        frame = group.nodes.new("NodeFrame")
        frame.label = "UNSUPPORTED: kept for export"
        group.nodes.new("NodeGroupInput").location = (-300, 0)
        group.nodes.new("NodeGroupOutput").location = (300, 0)


def _set_props(node, props) -> None:
    for prop, value in props.items():
        _set_prop(node, prop, value)


def _set_prop(node, prop: str, value) -> bool:
    """Write a node property unless it holds the value already (each RNA write updates the whole tree, shared
    FACTS; a read is cheap); whether it wrote."""
    if getattr(node, prop) == value:
        return False
    setattr(node, prop, value)
    return True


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
