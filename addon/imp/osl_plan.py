"""The ``approximate`` import option on a plan (no bpy): which nodes become Script nodes running MaterialX's OSL.

"native" (the default) keeps every node native: an approximate recipe (cell noise, Worley, the 2nd and 3rd
channels of the vector and colour noises, the hard-edged splits) stays Blender's closest nodes, labelled
approximate with its measured error, and renders in Eevee and every Cycles device. "osl" gives every node whose
recipe is approximate, or that has no recipe (a placeholder), and whose library has a genosl source for its
nodedef, a Script node running that source (table/osl_source.py composes it, imp/osl_fallback.py builds it):
MaterialX's own answer, rendered only by Cycles on the CPU or OptiX with Open Shading Language enabled.

The pass runs on the finished plan, as image filtering does (filtering.py): a converted node keeps its name,
values and links (its geometric inputs are fed by the same helper nodes as before), and becomes kind ``osl``.
Before it, the planner is told (``definition_preference``) to plan an approximate nodedef as its nodegraph
implementation when that graph is exact with the option: MaterialX's colour noises are graphs around the vector
ones, which have a genosl source while the colour ones have none.
"""

from __future__ import annotations

from collections.abc import Callable

from ...mtlx_core.library import Library
from ...mtlx_core.model import NodeDef
from ..context import ImportContext, ImportOptions
from ..table.osl_source import OslShader, OslSourceError, compose, unsupported_reason
from ..table.recipe import recipe_for
from ..table.types import FOUR_CHANNEL_TYPES, companion, is_companion
from .plan import GROUP_INPUT, GROUP_OUTPUT, ImportPlan, LinkPlan, NodePlan, TreePlan

OSL_KIND = "osl"
SHADERS_KEY = "osl_shaders"  # ctx.cache: nodedef name -> OslShader (read by osl_fallback.script_node)
# What the report says of every node imported as OSL, and of the scene the command line saves.
RENDERS_ONLY = ("renders only in Cycles on the CPU or with OptiX, with Open Shading Language enabled (Render "
                "Properties › Open Shading Language); Eevee doesn't run it, and Cycles without OSL reads its "
                "outputs as 1")


def wants_osl(node: NodePlan) -> bool:
    """Whether a planned node is one the option replaces: approximate, or a placeholder, from a library nodedef
    (never a helper the plan generated)."""
    if not node.props.get("mtlx_nodedef") or node.props.get("mtlx_generated") or node.props.get(
            "mtlx_defaultgeomprop"):
        return False
    if node.kind == "placeholder":
        return True
    return node.kind == "recipe" and node.recipe is not None and not node.recipe.exact


def fallback_nodedefs(library: Library) -> list[NodeDef]:
    """Every library nodedef the option makes exact: its recipe is approximate, or it has neither a recipe nor a
    nodegraph implementation (a placeholder), and its shader can be composed; or its recipe is approximate and
    its nodegraph implementation is exact with the option (``definition_preference``)."""
    prefer = definition_preference(library, ImportOptions(approximate="osl"))
    out = []
    for nd in sorted(library.nodedefs.values(), key=lambda n: n.name):
        recipe = recipe_for(nd)
        if recipe is not None and recipe.exact:
            continue
        planned_as_definition = recipe is not None and prefer(nd)
        placeholder_or_approximate = recipe is not None or library.implementation_graph(nd) is None
        if planned_as_definition or (placeholder_or_approximate and _composable(nd)):
            out.append(nd)
    return out


def definition_preference(library: Library, options: ImportOptions) -> Callable[[NodeDef], bool] | None:
    """For the planner (plan_document's ``prefer_definition``): with "osl", a nodedef whose recipe is approximate
    is planned as its nodegraph implementation when every node of that graph is exact, natively or as OSL (the
    colour and float-amplitude noises wrap the vector ones); None with "native"."""
    if options.approximate != "osl":
        return None
    memo: dict[str, bool] = {}

    def exact(nd: NodeDef) -> bool:
        if nd.name not in memo:
            memo[nd.name] = False  # a definition reaching itself is not exact
            recipe = recipe_for(nd)
            if recipe is not None and recipe.exact:
                memo[nd.name] = True
            elif (graph := library.implementation_graph(nd)) is not None and (recipe is None or prefer(nd)):
                memo[nd.name] = graph_exact(graph)
            else:  # an approximate or missing recipe: exact as OSL where a shader can be written (cheap test)
                memo[nd.name] = unsupported_reason(nd) is None
        return memo[nd.name]

    def graph_exact(graph) -> bool:
        return all((inner := library.match(node)) is not None and exact(inner) for node in graph.nodes())

    def prefer(nd: NodeDef) -> bool:
        graph = library.implementation_graph(nd)
        return graph is not None and graph_exact(graph)

    return prefer


def _composable(nd: NodeDef) -> bool:
    if unsupported_reason(nd) is not None:
        return False
    try:
        compose(nd)
    except OslSourceError:
        return False
    return True


def apply_approximate(plan: ImportPlan, ctx: ImportContext, library: Library
                      ) -> tuple[list[str], list[dict[str, str]]]:
    """Turn the plan's approximate and placeholder nodes into OSL nodes when the option asks for it, in place.
    Returns the report's info lines and one record per converted node (name_path, nodedef, text)."""
    if ctx.options.approximate != "osl":
        return [], []
    shaders: dict[str, OslShader | None] = ctx.cache.setdefault(SHADERS_KEY, {})
    trees = {t.key: t for t in plan.trees}
    converted: list[dict[str, str]] = []
    declined: dict[str, str] = {}
    for tree in plan.trees:
        for node in tree.nodes:
            if not wants_osl(node):
                continue
            name = node.props["mtlx_nodedef"]
            if name not in shaders:
                shaders[name] = _shader(library.nodedefs.get(name), declined)
            shader = shaders[name]
            if shader is None:
                continue
            was_placeholder = node.kind == "placeholder"
            _convert(node, shader)
            _restore_companion_links(tree, node, trees)
            path = node.props.get("mtlx_name_path", node.name)
            converted.append({"name_path": path, "nodedef": name, "text": shader.text_name})
            _forget(plan, path, was_placeholder, node.category)
    for key in [k for k, v in shaders.items() if v is None]:
        del shaders[key]  # the cache holds composed shaders only (osl_fallback reads it)
    _drop_unused_placeholders(plan)
    if not converted:
        return [f"approximate: osl (no node needed it{_declined(declined)})"], []
    lines = [f"approximate: osl ({len(converted)} node(s) imported as Script nodes running MaterialX's OSL, "
             f"exact; each {RENDERS_ONLY}{_declined(declined)})"]
    lines += [f"{c['name_path']}: {c['nodedef']} imported as OSL (Script node, text '{c['text']}')"
              for c in converted]
    return lines, converted


def _shader(nodedef, declined: dict[str, str]) -> OslShader | None:
    if nodedef is None:
        return None
    reason = unsupported_reason(nodedef)
    if reason is not None:
        declined[nodedef.name] = reason
        return None
    try:
        return compose(nodedef)
    except OslSourceError as exc:
        declined[nodedef.name] = exc.message
        return None


def _declined(declined: dict[str, str]) -> str:
    if not declined:
        return ""
    return "; kept native or as placeholders: " + ", ".join(f"{n} ({why})" for n, why in sorted(declined.items()))


def _convert(node: NodePlan, shader: OslShader) -> None:
    node.kind = OSL_KIND
    node.recipe = None
    node.group = None
    node.label = ""
    node.interface = ({p.port: p.mtlx_type for p in shader.inputs}, {p.port: p.mtlx_type for p in shader.outputs})
    node.interface_defaults = {p.port: p.default for p in shader.inputs if p.default is not None}


def _ports(node: NodePlan | None, tree: TreePlan, trees: dict[str, TreePlan], name: str, outputs: bool) -> set[str]:
    """The socket names a tree member (or the tree's group input/output) has on one side."""
    if name == (GROUP_INPUT if outputs else GROUP_OUTPUT):
        return {sp.name for sp in (tree.inputs if outputs else tree.outputs)}
    if node is None:
        return set()
    if node.kind == OSL_KIND and node.interface is not None:
        return set(node.interface[1 if outputs else 0])
    if node.recipe is not None:
        return set(node.recipe.outputs if outputs else node.recipe.inputs)
    group = trees.get(node.group or "")
    return {sp.name for sp in (group.outputs if outputs else group.inputs)} if group is not None else set()


def _restore_companion_links(tree: TreePlan, node: NodePlan, trees: dict[str, TreePlan]) -> None:
    """The 4th-channel links of the node's color4/vector4 ports that the plan dropped because the native recipe
    kept them 3-channel (channels.prune_links), where the other end has the companion socket."""
    if node.interface is None:
        return
    members = {n.name: n for n in tree.nodes}
    present = {(lk.from_node, lk.from_port, lk.to_node, lk.to_port) for lk in tree.links}
    ins, outs = node.interface
    added: list[LinkPlan] = []
    for lk in tree.links:
        if is_companion(lk.to_port) or is_companion(lk.from_port):
            continue
        if lk.to_node == node.name and ins.get(lk.to_port) in FOUR_CHANNEL_TYPES:
            other = _ports(members.get(lk.from_node), tree, trees, lk.from_node, True)
            wanted = companion(lk.from_port) in other
        elif lk.from_node == node.name and outs.get(lk.from_port) in FOUR_CHANNEL_TYPES:
            other = _ports(members.get(lk.to_node), tree, trees, lk.to_node, False)
            wanted = companion(lk.to_port) in other
        else:
            continue
        key = (lk.from_node, companion(lk.from_port), lk.to_node, companion(lk.to_port))
        if wanted and key not in present:
            present.add(key)
            added.append(LinkPlan(*key))
    tree.links.extend(added)


def _forget(plan: ImportPlan, name_path: str, was_placeholder: bool, category: str) -> None:
    """Take back what the plan said of a node that now has an exact translation."""
    if was_placeholder:
        plan.unsupported[:] = [u for u in plan.unsupported if u.get("name_path") != name_path]
    said = (f"'{category}' is not supported", f"'{category}' maps to Blender approximately")
    plan.issues[:] = [i for i in plan.issues if i.name_path != name_path or not i.message.startswith(said)]


def _drop_unused_placeholders(plan: ImportPlan) -> None:
    """Placeholder groups no node instances any more (every user became an OSL node) are not built."""
    used = {n.group for t in plan.trees for n in t.nodes if n.group}
    plan.trees[:] = [t for t in plan.trees if not t.props.get("mtlx_placeholder") or t.key in used]
