"""Exact closure tints (no bpy): a closure times a colour pushed into the closure's own colour inputs.

MaterialX ``multiply`` of a BSDF/EDF/VDF by a color3 has no Blender node: a Mix Shader's factor is one float,
so its recipe (table/families/math.py) weights the closure by the tint's luminance, which keeps the brightness and
loses the hue (14.1 dB for a (0.2, 0.9, 0.5) tint on an Oren-Nayar). Cycles closures carry a colour weight that
only a closure node's colour inputs set, so this pass, run on the finished plan, multiplies the tint into the
colour inputs of every closure under the multiply, through layer/mix/add/multiply, where our recipe is linear in
them (table/tint.py):

* each such input gets a generated color3 ``multiply`` (marked ``mtlx_generated``) between its source and the
  closure: in1 = what fed the input (a link, its value, or its default: then also marked ``mtlx_tint_unset``),
  in2 = the tint. Export folds it back into the input's original source (exp/unmap.py). A value is never folded
  into the input's value, which export would write back tinted;
* a tint written as a value moves into a generated ``constant`` (marked like the negative colours' constants)
  that feeds the multiply's in2 and every generated multiply, so an edit of that one colour in Blender changes
  the render and what export writes alike (export folds the constant back into in2's value). A multiply whose
  tint is unset (white) is exact already and is left alone;
* the multiply is marked ``mtlx_tint`` = "pushed": its build hook swaps it to a pass-through variant of its group
  (Mix Shader factor 1), its in2 still linked, so export writes it back as read.

All or nothing per multiply: where anything under it is outside the table, read by another node too (its other
readers must not change), comes from outside the tree or is not a recipe node, the multiply keeps its luminance
weight and its info line says where the push stopped. Measured: see table/tint.py and known_differences §3.4b.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

from ...mtlx_core.errors import Issue, Severity
from ...mtlx_core.library import Library
from ...mtlx_core.values import Value
from ..table.families.math import TINT_NOTE
from ..table.recipe import Recipe, nodedef_default, port_types, recipe_for
from ..table.tint import (
    CLOSURE_TYPES,
    GENERATED_MARK,
    LEAVES,
    PUSHED,
    PUSHED_PROP,
    SOURCE_PROP,
    THROUGH,
    TINT_HOOK,
    TINT_TYPE,
    UNSET_PROP,
)
from .plan_data import ImportPlan, LinkPlan, NodePlan, TreePlan

_MULTIPLY_NODEDEF = "ND_multiply_color3"
GENERATED_CONSTANT = "tint-value"  # the mark of the constant a value tint moves into (export folds it into in2)


class _KeptError(Exception):
    """Why a tint can't be pushed (the multiply keeps its luminance weight)."""


class _WhiteError(Exception):
    """The tint is unset, so white: the luminance weight (1) is exact already and the multiply stays as it is."""


class _NothingError(Exception):
    """No closure under the multiply: it renders black either way, and stays as it is."""


def push_tints(plan: ImportPlan, library: Library) -> list[str]:
    """Push every closure-by-colour multiply's tint into its closures where exact, in place; the report's info
    line (none when the plan has no such multiply)."""
    nd = library.nodedefs.get(_MULTIPLY_NODEDEF)
    recipe = recipe_for(nd) if nd is not None else None
    pushed, kept, white = 0, [], []
    for tree in plan.trees:
        multiplies = [n for n in tree.nodes if _is_tint(n)]
        if not multiplies or recipe is None:
            kept += [(n, "no color3 multiply recipe") for n in multiplies]
            continue
        pass_ = _TreePass(tree, library, nd, recipe)
        for node in multiplies:
            try:
                pass_.push(node)
                pushed += 1
            except _KeptError as why:
                kept.append((node, str(why)))
            except _NothingError:
                kept.append((node, "its in1 reads no closure"))
            except _WhiteError:
                white.append(node)
    if not pushed and not kept and not white:
        return []
    _say(plan, kept, white)
    if not pushed and not kept:
        return []
    line = f"closure tints: {pushed} of {pushed + len(kept)} multiply node(s) by a colour pushed into their " \
           "closures' colour inputs (the tint exact, the closures as their own mappings)"
    return [line + (f"; {len(kept)} keep the tint's luminance as weight" if kept else "")]


def _is_tint(node: NodePlan) -> bool:
    if node.category != "multiply" or node.kind != "recipe" or node.interface is None:
        return False
    ins = node.interface[0]
    return ins.get("in1") in CLOSURE_TYPES and ins.get("in2") == TINT_TYPE


def _say(plan: ImportPlan, kept: list[tuple[NodePlan, str]], white: list[NodePlan]) -> None:
    """The approximate-mapping info line of a pushed multiply, or of one whose tint is white, goes; a kept one's
    says why it was kept."""
    why = {n.props.get("mtlx_name_path"): reason for n, reason in kept}
    done = {n.props.get("mtlx_name_path") for t in plan.trees for n in t.nodes if n.props.get(PUSHED_PROP) == PUSHED}
    done |= {n.props.get("mtlx_name_path") for n in white}
    issues: list[Issue] = []
    for issue in plan.issues:
        if issue.severity is Severity.INFO and TINT_NOTE in issue.message:
            if issue.name_path in done and issue.name_path not in why:
                continue
            if issue.name_path in why:
                issue = replace(issue, message=f"{issue.message}; its tint was not pushed into the closure: "
                                               f"{why[issue.name_path]}")
        issues.append(issue)
    plan.issues[:] = issues


class _TreePass:
    """The pushes of one tree: its links by target, its readers per node, and the new nodes."""

    def __init__(self, tree: TreePlan, library: Library, nodedef, recipe):
        self.tree, self.library, self.nodedef, self.recipe = tree, library, nodedef, recipe
        self.nodes = {n.name: n for n in tree.nodes}
        self.into = {(lk.to_node, lk.to_port): lk for lk in tree.links}
        self.readers = Counter(lk.from_node for lk in tree.links)
        self.count = 0

    def push(self, multiply: NodePlan) -> None:
        leaves = self._leaves(multiply)
        if not leaves:
            raise _NothingError
        tint = self._tint_source(multiply)
        for leaf, inputs in leaves:
            for name in inputs:
                self._insert(leaf, name, tint)
        multiply.props[PUSHED_PROP] = PUSHED
        multiply.recipe = _with_hook(multiply.recipe)

    # -- what the tint reaches ----------------------------------------------------------------------------------
    def _leaves(self, multiply: NodePlan) -> list[tuple[NodePlan, tuple[str, ...]]]:
        found: list[tuple[NodePlan, tuple[str, ...]]] = []
        work = [(multiply, "in1")]
        seen: set[str] = set()
        while work:
            owner, port = work.pop()
            link = self.into.get((owner.name, port))
            if link is None:
                continue  # nothing there: nothing to tint
            node = self.nodes.get(link.from_node)
            if node is None:
                raise _KeptError(f"'{owner.name}.{port}' reads a closure from outside this graph")
            if self.readers[node.name] != 1 or node.name in seen:
                raise _KeptError(f"'{node.name}' is read by other nodes too, which must not see the tint")
            seen.add(node.name)
            if node.kind != "recipe" or node.recipe is None:
                raise _KeptError(f"'{node.name}' ({node.category}) is not a native recipe")
            leaf = LEAVES.get(node.category)
            if leaf is not None:
                self._check_when(node, leaf.when)
                found.append((node, leaf.inputs))
            elif node.category in THROUGH and _closure_ports(node, THROUGH[node.category]):
                work += [(node, p) for p in _closure_ports(node, THROUGH[node.category])]
            else:
                raise _KeptError(f"'{node.name}' ({node.category}) is not linear in a colour our recipe takes")
        return found

    def _check_when(self, node: NodePlan, when) -> None:
        for name, allowed in when.items():
            record = (node.props.get("mtlx_strings") or {}).get(name)
            value = record.get("value") if record else self._default(node, name)[0]
            if value not in allowed:
                raise _KeptError(f"'{node.name}' ({node.category}) with {name} '{value}' is not linear in its colours")

    def _default(self, node: NodePlan, name: str, mtype: str = "string") -> tuple[str | None, Value | None]:
        """The input's nodedef default, as written and parsed (recipe.nodedef_default's cached lookup)."""
        nd = self.library.nodedefs.get(node.props.get("mtlx_nodedef", ""))
        return nodedef_default(self.library, nd, mtype, name) if nd is not None else (None, None)

    # -- the generated multiply ------------------------------------------------------------------------------------
    def _tint_source(self, multiply: NodePlan) -> tuple[str, str]:
        """(node, output) the tint comes from: the multiply's in2 link, or a generated constant holding its value
        that now feeds in2 too (one place for the colour)."""
        link = self.into.get((multiply.name, "in2"))
        if link is not None:
            return link.from_node, link.from_port
        nd = self.library.nodedefs.get(f"ND_constant_{TINT_TYPE}")
        recipe = recipe_for(nd) if nd is not None else None
        value = multiply.values.get("in2")
        if recipe is None or value is None:
            raise _WhiteError
        const = NodePlan(f"{multiply.name}.in2~tint", "recipe", "constant", recipe=recipe,
                         props={"mtlx_generated": GENERATED_CONSTANT, "mtlx_category": "constant",
                                "mtlx_nodedef": nd.name},
                         interface=tuple(dict(d) for d in port_types(nd)))
        const.values["value"] = multiply.values.pop("in2")
        self.tree.nodes.append(const)
        self.nodes[const.name] = const
        self._link(LinkPlan(const.name, "out", multiply.name, "in2"))
        return const.name, "out"

    def _insert(self, leaf: NodePlan, name: str, tint: tuple[str, str]) -> None:
        """A color3 multiply between ``leaf.name``'s source and the leaf: in1 the source, in2 the tint."""
        self.count += 1
        gen = NodePlan(f"{leaf.name}.{name}~tint{self.count}", "recipe", "multiply", recipe=self.recipe,
                       props={"mtlx_generated": GENERATED_MARK, "mtlx_category": "multiply",
                              "mtlx_nodedef": self.nodedef.name,
                              SOURCE_PROP: self.recipe.inputs["in1"][0][1]},
                       interface=tuple(dict(d) for d in port_types(self.nodedef)))
        source = self.into.pop((leaf.name, name), None)
        if source is not None:
            source.to_node, source.to_port = gen.name, "in1"
            self.into[(gen.name, "in1")] = source
        elif name in leaf.values:
            gen.values["in1"] = leaf.values.pop(name)
        else:
            default = leaf.interface_defaults.get(name)
            if default is None:
                default = self._default(leaf, name, TINT_TYPE)[1]
            gen.values["in1"] = (TINT_TYPE, default if default is not None else (0.0, 0.0, 0.0))
            gen.props[UNSET_PROP] = 1
        self._link(LinkPlan(*tint, gen.name, "in2"))
        self.tree.nodes.append(gen)
        self.nodes[gen.name] = gen
        self._link(LinkPlan(gen.name, "out", leaf.name, name))

    def _link(self, link: LinkPlan) -> None:
        self.tree.links.append(link)
        self.into[(link.to_node, link.to_port)] = link


_HOOKED: dict[int, tuple[Recipe, Recipe]] = {}  # id(table recipe) -> (it, its copy with the hook)


def _with_hook(recipe: Recipe) -> Recipe:
    """The multiply's recipe with the pass-through hook, one copy per table recipe (the builder keeps per-recipe
    facts by id); the table's own recipe has no hook, so a multiply this pass leaves alone builds as before."""
    hit = _HOOKED.get(id(recipe))
    if hit is None or hit[0] is not recipe:
        hit = _HOOKED[id(recipe)] = (recipe, replace(recipe, hook=TINT_HOOK))
    return hit[1]


def _closure_ports(node: NodePlan, ports: tuple[str, ...]) -> tuple[str, ...]:
    """The closure-typed ports of a combinator (``add``/``mix``/``multiply`` of values are not combinators)."""
    ins = node.interface[0] if node.interface else {}
    return tuple(p for p in ports if ins.get(p) in CLOSURE_TYPES)
