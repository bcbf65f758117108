"""color4/vector4 nodedefs, 4th channel included: a recipe for the Colour/Vector socket and its Float companion.

A Cycles link carries three floats, so the importer gives every color4/vector4 port a companion Float socket
``<port>.w`` (types.FOURTH, imp/channels.py). The recipes here name both: ``in`` feeds the red, green and blue
(x, y, z) part and ``in.w`` the 4th channel; an output ``out`` is read from one socket and ``out.w`` from another.
They are tried before a category's own entry (recipe.py: ``recipe_for``), in four forms:

* **lifted**, for the categories that work channel by channel (``COMPONENTWISE``): the recipe of the 3-channel
  sibling nodedef (color4 -> color3, vector4 -> vector3: ``ND_add_color3FA`` for ``ND_add_color4FA``) on the first
  three channels beside the recipe of the float sibling (``ND_add_float``) on the 4th, with float inputs feeding
  both. Where the 3-channel sibling has no recipe (its implementation is a nodegraph: smoothstep), the float
  recipe runs on every channel through Separate/Combine XYZ. Exact when both recipes are.
* **noise**: noise2d/3d and fractal2d/3d compute the 4th channel as the float noise at a shifted point
  (MaterialX's mx_noise*_vector4 and mx_fractal*_noise_vec4: + (19, 73[, 29]) and + (19, 193[, 17])), so the
  float recipe runs on the point plus that offset; the first three channels are the 3-channel recipe (approximate
  in the 2nd and 3rd, as noise.py says).
* **alpha kept**: luminance, hsvtorgb and rgbtohsv change the colour and keep alpha (``ALPHA_KEPT``).
* **written out**: the channel nodes (combine4, separate4, extract, combine2, convert between the 4-channel types),
  the nodes reading a 4th channel natively (image, geomcolor, geompropvalue: the node's Alpha output), the
  vector4 lengths and products over four components (magnitude, distance, dotproduct, normalize)
  and the compositing formulas that mix alpha into colour (premult, unpremult, over, in, out, mask, matte,
  disjointover), as MaterialX's genglsl writes them.

A pass-through (the 4th channel of an input becoming the 4th of an output) is ``x + 0``: a recipe output is a
node's output socket. Domain errors keep Cycles' safe operators (unpremult of alpha 0 gives 0), as math.py says.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Recipe, SocketRef, bnode, math, mix, port_types, recipe, recipe_for, table, vmath
from ..recipe_builder import RecipeBuilder
from ..surface_exprs import I
from ..types import FOUR_CHANNEL_TYPES, companion

COMPONENTWISE = frozenset({
    "add", "subtract", "multiply", "divide", "modulo", "power", "max", "min", "absval", "sign", "floor", "ceil",
    "fract", "round", "sin", "cos", "tan", "asin", "acos", "atan2", "sqrt", "exp", "ln", "invert", "clamp",
    "safepower", "mix", "dot", "constant", "ifequal", "ifgreater", "ifgreatereq", "switch", "splitlr", "splittb",
    "remap", "smoothstep", "ramplr", "ramptb", "blur", "plus", "minus", "difference", "screen", "overlay", "burn",
    "dodge", "inside", "outside",
})
ALPHA_KEPT = frozenset({"luminance", "hsvtorgb", "rgbtohsv"})
# MaterialX's offsets of the point that gives a 4-channel noise its 4th channel, by dimension.
NOISE_OFFSET = {2: (19.0, 73.0, 0.0), 3: (19.0, 73.0, 29.0)}
FRACTAL_OFFSET = {2: (19.0, 193.0, 0.0), 3: (19.0, 193.0, 17.0)}
_POINT = {2: "texcoord", 3: "position"}
EPS = 1e-8  # M_FLOAT_EPS of mx_math.glsl: disjointover's guard

Refs = dict[str, list[SocketRef]]


def has_four_channels(nd: NodeDef) -> bool:
    ins, outs = port_types(nd)
    return any(t in FOUR_CHANNEL_TYPES for t in (*ins.values(), *outs.values()))


def four_channel(nd: NodeDef) -> Recipe | None:
    """The companion-socket recipe of a color4/vector4 nodedef, or None (the category's own entry decides)."""
    if not has_four_channels(nd):
        return None
    category = nd.node
    if category in _WRITTEN:
        return _WRITTEN[category](nd)
    if category in ("noise2d", "noise3d", "fractal2d", "fractal3d"):
        dims = int(category[-2])
        return _lift(nd, shift=(_POINT[dims], (NOISE_OFFSET if category.startswith("noise") else FRACTAL_OFFSET)[dims]))
    if category in ALPHA_KEPT:
        return _alpha_kept(nd)
    if category in COMPONENTWISE:
        return _lift(nd)
    return None


# -- siblings -------------------------------------------------------------------------------------------------------
_BY_CATEGORY: dict[int, tuple[object, dict[str, list[NodeDef]]]] = {}


def sibling(nd: NodeDef, narrow: Mapping[str, str]) -> NodeDef | None:
    """The nodedef of the same category (in the same document) whose ports are ``nd``'s with each 4-channel type
    replaced by ``narrow[type]``: the 3-channel (color3/vector3) or the float variant."""
    doc = nd.document
    if doc is None:
        return None
    cached = _BY_CATEGORY.get(id(doc))
    if cached is None or cached[0] is not doc:
        index: dict[str, list[NodeDef]] = {}
        for el in doc.elements("nodedef"):
            if isinstance(el, NodeDef):
                index.setdefault(el.node, []).append(el)
        cached = _BY_CATEGORY[id(doc)] = (doc, index)
    ins, outs = port_types(nd)
    want = ({n: narrow.get(t, t) for n, t in ins.items()}, {n: narrow.get(t, t) for n, t in outs.items()})
    return next((c for c in cached[1].get(nd.node, ()) if c is not nd and port_types(c) == want), None)


_RGB = {"color4": "color3", "vector4": "vector3"}
_W = {"color4": "float", "vector4": "float"}


def _usable(r: Recipe | None) -> bool:
    return r is not None and not r.hook


# -- embedding one recipe inside another --------------------------------------------------------------------------
class _Parts:
    """Nodes, links, inputs and outputs of a recipe being put together from others."""

    def __init__(self) -> None:
        self.nodes: list[BNode] = []
        self.links: list[tuple[SocketRef, SocketRef]] = []
        self.inputs: Refs = {}
        self.outputs: dict[str, SocketRef] = {}
        self.notes: list[str] = []
        self.exact = True

    def add(self, *nodes: BNode) -> None:
        self.nodes.extend(nodes)

    def feed(self, name: str, refs: Iterable[SocketRef]) -> None:
        refs = list(refs)
        if refs:
            self.inputs.setdefault(name, []).extend(refs)

    def embed(self, r: Recipe, prefix: str) -> tuple[Refs, dict[str, SocketRef]]:
        """Copy a recipe's nodes under ``prefix``; its inputs and outputs, renamed, for the caller to wire."""
        self.nodes.extend(BNode(f"{prefix}{n.key}", n.bl_idname, n.props, n.defaults) for n in r.nodes)
        self.links.extend(((f"{prefix}{a[0]}", a[1]), (f"{prefix}{b[0]}", b[1])) for a, b in r.links)
        if not r.exact:
            self.exact = False
            if r.note not in self.notes:
                self.notes.append(r.note)
        ins = {name: [(f"{prefix}{k}", s) for k, s in refs] for name, refs in r.inputs.items()}
        return ins, {name: (f"{prefix}{k}", s) for name, (k, s) in r.outputs.items()}

    def wire(self, src: SocketRef, targets: Iterable[SocketRef]) -> None:
        self.links.extend((src, t) for t in targets)

    def passthrough(self, key: str, name: str) -> SocketRef:
        """``name`` (a MaterialX input) unchanged on a node output: ``x + 0``."""
        self.add(math(key, "ADD", {"Value_001": 0.0}))
        self.feed(name, [(key, "Value")])
        return key, "Value"

    def done(self) -> Recipe:
        note = "; ".join(self.notes)
        return recipe(self.nodes, self.inputs, self.outputs, self.links, exact=self.exact, note=note)


# -- lifted: the 3-channel recipe beside the float one ------------------------------------------------------------
def _lift(nd: NodeDef, shift: tuple[str, tuple[float, float, float]] | None = None) -> Recipe | None:
    rgb_nd, w_nd = sibling(nd, _RGB), sibling(nd, _W)
    w_recipe = recipe_for(w_nd) if w_nd is not None else None
    if not _usable(w_recipe):
        return None
    rgb_recipe = recipe_for(rgb_nd) if rgb_nd is not None else None
    ins, outs = port_types(nd)
    p = _Parts()
    if _usable(rgb_recipe):
        rgb_in, rgb_out = p.embed(rgb_recipe, "c_")
        for name in ins:
            p.feed(name, rgb_in.get(name, ()))
        for name in outs:
            if name not in rgb_out:
                return None
            p.outputs[name] = rgb_out[name]
    elif shift is not None or _per_channel(p, nd, w_recipe) is None:
        return None
    w_in, w_out = p.embed(w_recipe, "w_")
    for name, mtype in ins.items():
        target = companion(name) if mtype in FOUR_CHANNEL_TYPES else name
        refs = w_in.get(name, [])
        if shift is not None and name == shift[0]:
            p.add(vmath("shift", "ADD", {"Vector_001": shift[1]}))
            p.wire(("shift", "Vector"), refs)
            refs = [("shift", "Vector")]
        p.feed(target, refs)
    for name, mtype in outs.items():
        if name not in w_out:
            return None
        p.outputs[companion(name) if mtype in FOUR_CHANNEL_TYPES else name] = w_out[name]
    return p.done()


def _per_channel(p: _Parts, nd: NodeDef, w_recipe: Recipe) -> Recipe | None:
    """The float recipe on each of the first three channels: Separate XYZ of every 4-channel input, Combine XYZ
    of every 4-channel output (a colour linked into a vector socket, and back, converts exactly)."""
    ins, outs = port_types(nd)
    if any(t not in FOUR_CHANNEL_TYPES for t in outs.values()):
        return None
    for name, mtype in ins.items():
        if mtype in FOUR_CHANNEL_TYPES:
            p.add(bnode(f"sep_{name}", "ShaderNodeSeparateXYZ"))
            p.feed(name, [(f"sep_{name}", "Vector")])
    for name in outs:
        p.add(bnode(f"cmb_{name}", "ShaderNodeCombineXYZ"))
        p.outputs[name] = (f"cmb_{name}", "Vector")
    for axis in "XYZ":
        ch_in, ch_out = p.embed(w_recipe, f"{axis.lower()}_")
        for name, mtype in ins.items():
            if mtype in FOUR_CHANNEL_TYPES:
                p.wire((f"sep_{name}", axis), ch_in.get(name, ()))
            else:
                p.feed(name, ch_in.get(name, ()))
        for name in outs:
            p.links.append((ch_out[name], (f"cmb_{name}", axis)))
    return w_recipe


# -- alpha kept -------------------------------------------------------------------------------------------------------
def _alpha_kept(nd: NodeDef) -> Recipe | None:
    rgb_nd = sibling(nd, _RGB)
    rgb_recipe = recipe_for(rgb_nd) if rgb_nd is not None else None
    ins, outs = port_types(nd)
    if not _usable(rgb_recipe) or ins.get("in") not in FOUR_CHANNEL_TYPES or list(outs) != ["out"]:
        return None
    p = _Parts()
    rgb_in, rgb_out = p.embed(rgb_recipe, "c_")
    for name in ins:
        p.feed(name, rgb_in.get(name, ()))
    p.outputs["out"] = rgb_out["out"]
    p.outputs[companion("out")] = p.passthrough("alpha", companion("in"))
    return p.done()


# -- written out: channels ----------------------------------------------------------------------------------------
def _combine4(nd: NodeDef) -> Recipe | None:
    p = _Parts()
    p.add(bnode("xyz", "ShaderNodeCombineXYZ"))
    for i, axis in enumerate("XYZ"):
        p.feed(f"in{i + 1}", [("xyz", axis)])
    p.outputs["out"] = ("xyz", "Vector")
    p.outputs[companion("out")] = p.passthrough("w", "in4")
    return p.done()


def _separate4(nd: NodeDef) -> Recipe | None:
    outs = list(port_types(nd)[1])
    if len(outs) != 4:
        return None
    p = _Parts()
    p.add(bnode("sep", "ShaderNodeSeparateXYZ"))
    p.feed("in", [("sep", "Vector")])
    for name, axis in zip(outs[:3], "XYZ", strict=True):
        p.outputs[name] = ("sep", axis)
    p.outputs[outs[3]] = p.passthrough("w", companion("in"))
    return p.done()


def _extract(nd: NodeDef) -> Recipe | None:
    """The 3-channel extract (index 0..2, higher reads the 3rd) and, for index > 2.5, the 4th channel."""
    rgb_nd = sibling(nd, _RGB)
    rgb_recipe = recipe_for(rgb_nd) if rgb_nd is not None else None
    if not _usable(rgb_recipe):
        return None
    p = _Parts()
    rgb_in, rgb_out = p.embed(rgb_recipe, "c_")
    p.add(math("g3", "GREATER_THAN", {"Value_001": 2.5}), mix("pick", "FLOAT"))
    p.feed("in", rgb_in["in"])
    p.feed("index", [*rgb_in["index"], ("g3", "Value")])
    p.feed(companion("in"), [("pick", "B_Float")])
    p.links += [(rgb_out["out"], ("pick", "A_Float")), (("g3", "Value"), ("pick", "Factor_Float"))]
    p.outputs["out"] = ("pick", "Result_Float")
    return p.done()


def _combine2(nd: NodeDef) -> Recipe | None:
    """color4CF/vector4VF: a 3-channel value and a float; vector4VV: two vector2s (x, y) and (z, w)."""
    ins, outs = port_types(nd)
    if outs.get("out") not in FOUR_CHANNEL_TYPES:
        return None
    p = _Parts()
    if ins.get("in1") in ("color3", "vector3") and ins.get("in2") == "float":
        p.add(vmath("xyz", "ADD", {"Vector_001": (0.0, 0.0, 0.0)}))
        p.feed("in1", [("xyz", "Vector")])
        p.outputs["out"] = ("xyz", "Vector")
        p.outputs[companion("out")] = p.passthrough("w", "in2")
        return p.done()
    if ins.get("in1") == "vector2" and ins.get("in2") == "vector2":
        p.add(bnode("a", "ShaderNodeSeparateXYZ"), bnode("b", "ShaderNodeSeparateXYZ"),
              bnode("xyz", "ShaderNodeCombineXYZ"))
        p.feed("in1", [("a", "Vector")])
        p.feed("in2", [("b", "Vector")])
        p.links += [(("a", "X"), ("xyz", "X")), (("a", "Y"), ("xyz", "Y")), (("b", "X"), ("xyz", "Z"))]
        p.outputs["out"] = ("xyz", "Vector")
        p.outputs[companion("out")] = ("b", "Y")
        return p.done()
    return None


# Native nodes with an Alpha output beside the colour one: the 4th channel of what they read.
_ALPHA_NODES = frozenset({"ShaderNodeTexImage", "ShaderNodeVertexColor", "ShaderNodeAttribute"})


def _native_alpha(nd: NodeDef) -> Recipe | None:
    """image, geomcolor, geompropvalue: the one node their family builds, its Alpha output as the 4th channel."""
    entry = table().get(nd.node)
    r = entry.recipe(nd) if entry is not None else None
    if r is None or not r.is_single or r.nodes[0].bl_idname not in _ALPHA_NODES or "out" not in r.outputs:
        return None
    key = r.outputs["out"][0]
    return Recipe(r.nodes, r.inputs, MappingProxyType({**r.outputs, companion("out"): (key, "Alpha")}), r.links,
                  r.exact, r.note, r.hook)


# -- written out: 4-dimensional lengths and products ----------------------------------------------------------------
def _dot4(p: _Parts, a: str | SocketRef, b: str | SocketRef, aw: str | SocketRef, bw: str | SocketRef,
          key: str) -> SocketRef:
    """dot(a.xyz, b.xyz) + a.w * b.w; operands are MaterialX inputs (str) or node outputs."""
    p.add(vmath(f"{key}3", "DOT_PRODUCT"), math(key, "MULTIPLY_ADD"))
    for src, dst in ((a, (f"{key}3", "Vector")), (b, (f"{key}3", "Vector_001")), (aw, (key, "Value")),
                     (bw, (key, "Value_001"))):
        if isinstance(src, str):
            p.feed(src, [dst])
        else:
            p.links.append((src, dst))
    p.links.append(((f"{key}3", "Value"), (key, "Value_002")))
    return key, "Value"


def _reduce4(nd: NodeDef) -> Recipe | None:
    """magnitude, distance, dotproduct and normalize of vector4, over all four components."""
    ins, outs = port_types(nd)
    if any(t != "vector4" for n, t in ins.items()) or list(outs) != ["out"]:
        return None
    p = _Parts()
    w = companion
    if nd.node == "dotproduct":
        p.outputs["out"] = _dot4(p, "in1", "in2", w("in1"), w("in2"), "dot")
        return p.done()
    if nd.node == "distance":
        p.add(vmath("d", "SUBTRACT"), math("dw", "SUBTRACT"))
        p.feed("in1", [("d", "Vector")])
        p.feed("in2", [("d", "Vector_001")])
        p.feed(w("in1"), [("dw", "Value")])
        p.feed(w("in2"), [("dw", "Value_001")])
        squared = _dot4(p, ("d", "Vector"), ("d", "Vector"), ("dw", "Value"), ("dw", "Value"), "dot")
    else:
        squared = _dot4(p, "in", "in", w("in"), w("in"), "dot")
    p.add(math("len", "SQRT"))
    p.links.append((squared, ("len", "Value")))
    if nd.node in ("magnitude", "distance"):
        p.outputs["out"] = ("len", "Value")
        return p.done()
    if nd.node != "normalize":
        return None
    p.add(vmath("xyz", "DIVIDE"), math("wn", "DIVIDE"))  # a zero vector gives 0 (MaterialX: nan), as math.py says
    p.feed("in", [("xyz", "Vector")])
    p.feed(w("in"), [("wn", "Value")])
    p.links += [(("len", "Value"), ("xyz", "Vector_001")), (("len", "Value"), ("wn", "Value_001"))]
    p.outputs["out"], p.outputs[w("out")] = ("xyz", "Vector"), ("wn", "Value")
    return p.done()


def _convert(nd: NodeDef) -> Recipe | None:
    """color4 <-> vector4: the same four numbers. Other conversions keep their nodegraphs (combine4, separate4,
    which map here) or their own recipes (dropping the 4th channel: color.py)."""
    ins, outs = port_types(nd)
    if {ins.get("in"), outs.get("out")} != FOUR_CHANNEL_TYPES:
        return None
    p = _Parts()
    p.add(vmath("xyz", "ADD", {"Vector_001": (0.0, 0.0, 0.0)}))
    p.feed("in", [("xyz", "Vector")])
    p.outputs["out"] = ("xyz", "Vector")
    p.outputs[companion("out")] = p.passthrough("w", companion("in"))
    return p.done()


# -- written out: compositing -------------------------------------------------------------------------------------
FA, BA = companion("fg"), companion("bg")
Body = Callable[[RecipeBuilder], tuple[SocketRef, SocketRef]]


def _merge(body: Body, mixed: bool = True) -> Callable[[NodeDef], Recipe]:
    """A color4 merge written with the recipe builder: ``body`` gives the colour (Vector Math, a float operand
    linked into a vector socket is broadcast) and alpha (Math) of the merged value, which is then mixed with
    ``bg`` by ``mix`` (unclamped: MaterialX's ``value * mix + bg * (1 - mix)``) unless ``mixed`` is False."""

    def make(nd: NodeDef) -> Recipe:
        b = RecipeBuilder(nd)
        rgb, alpha = body(b)
        if mixed:
            rgb, alpha = b.mix("color3", I("mix"), I("bg"), rgb), b.mix("float", I("mix"), I(BA), alpha)
        return b.recipe({"out": rgb, companion("out"): alpha})

    return make


def _keep(b: RecipeBuilder, alpha: str) -> SocketRef:
    return b.math("SUBTRACT", 1.0, I(alpha))


def _over(b: RecipeBuilder) -> tuple[SocketRef, SocketRef]:
    keep = _keep(b, FA)  # fg + bg * (1 - fg.a), every channel
    return b.vmath("MULTIPLY_ADD", I("bg"), keep, I("fg")), b.math("MULTIPLY_ADD", I(BA), keep, I(FA))


def _matte(b: RecipeBuilder) -> tuple[SocketRef, SocketRef]:
    # (fg.rgb * fg.a + bg.rgb * (1 - fg.a), fg.a + bg.a * (1 - fg.a))
    keep = _keep(b, FA)
    rgb = b.vmath("MULTIPLY_ADD", I("fg"), I(FA), b.vmath("MULTIPLY", I("bg"), keep))
    return rgb, b.math("MULTIPLY_ADD", I(BA), keep, I(FA))


def _out(b: RecipeBuilder) -> tuple[SocketRef, SocketRef]:
    keep = _keep(b, BA)  # fg * (1 - bg.a)
    return b.vmath("MULTIPLY", I("fg"), keep), b.math("MULTIPLY", I(FA), keep)


def _disjointover(b: RecipeBuilder) -> tuple[SocketRef, SocketRef]:
    """fg.a + bg.a <= 1: fg + bg; else |bg.a| < eps: 0; else fg + bg * (1 - fg.a) / bg.a. Alpha: min(sum, 1).
    Both choices have a factor of exactly 0 or 1."""
    total = b.math("ADD", I(FA), I(BA))
    over = b.math("GREATER_THAN", total, 1.0)
    tiny = b.math("LESS_THAN", b.math("ABSOLUTE", I(BA)), EPS)
    scaled = b.vmath("MULTIPLY_ADD", I("bg"), b.math("DIVIDE", _keep(b, FA), I(BA)), I("fg"))
    guarded = b.vmath("MULTIPLY", scaled, b.math("SUBTRACT", 1.0, tiny))
    return b.mix("color3", over, b.vmath("ADD", I("fg"), I("bg")), guarded), b.math("MINIMUM", total, 1.0)


def _alpha_of(b: RecipeBuilder) -> SocketRef:
    return b.math("ADD", I(companion("in")), 0.0)


_WRITTEN: dict[str, Callable[[NodeDef], Recipe | None]] = {
    "combine4": _combine4, "separate4": _separate4, "extract": _extract, "combine2": _combine2, "convert": _convert,
    "image": _native_alpha, "geomcolor": _native_alpha, "geompropvalue": _native_alpha,
    "magnitude": _reduce4, "distance": _reduce4, "dotproduct": _reduce4, "normalize": _reduce4,
    "premult": _merge(lambda b: (b.vmath("MULTIPLY", I("in"), I(companion("in"))), _alpha_of(b)), mixed=False),
    "unpremult": _merge(lambda b: (b.vmath("DIVIDE", I("in"), I(companion("in"))), _alpha_of(b)), mixed=False),
    "over": _merge(_over), "matte": _merge(_matte), "out": _merge(_out), "disjointover": _merge(_disjointover),
    "in": _merge(lambda b: (b.vmath("MULTIPLY", I("fg"), I(BA)), b.math("MULTIPLY", I(FA), I(BA)))),  # fg * bg.a
    "mask": _merge(lambda b: (b.vmath("MULTIPLY", I("bg"), I(FA)), b.math("MULTIPLY", I(BA), I(FA)))),  # bg * fg.a
}
