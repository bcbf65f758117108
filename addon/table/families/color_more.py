"""Compositing nodes (all but mix): plus, minus, difference, screen, overlay, burn, dodge, inside, outside.

MaterialX blends are ``mix * f(fg, bg) + (1 - mix) * bg`` with an unclamped mix. Blender's Mix node (colour,
clamps off) computes the same blends as ``interp(A, f(A, B), mix)`` with A = bg, B = fg: equal up to float
rounding for subtract, difference, screen and overlay (checked in the tests, factors outside 0..1 included);
plus is a single Vector Math multiply-add. Burn and dodge differ in Blender (they clamp), so they are built
from math nodes, with MaterialX's guard (``|fg| < 1e-8`` resp. ``|1 - fg| < 1e-8`` gives 0). Float variants
use Math nodes: a float through a colour Mix would come back through a lossy colour-to-float conversion.

The color4-only merges (over, in, out, mask, matte, disjointover, premult, unpremult) are written out in
channel4.py, and every color4 blend is lifted there (this module's color3 recipe beside its float one), with
alpha on the companion socket a color4 port gets (types.py); the entries below decline what reaches them.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..recipe import Entry, Recipe, register, single
from .color import FAMILY, RecipeFn, by_output, decline, fixed, math, mix, recipe, vmath

EPS = 1e-8  # M_FLOAT_EPS of mx_math.glsl, the guard of mx_burn_float / mx_dodge_float
_ONE3 = (1.0, 1.0, 1.0)


def _blend(blend: str) -> Recipe:
    return single("ShaderNodeMix", {"bg": "A_Color", "fg": "B_Color", "mix": "Factor_Float"}, {"out": "Result_Color"},
                  props={"data_type": "RGBA", "blend_type": blend, "clamp_factor": False, "clamp_result": False})


# plus: bg + mix * fg; minus: bg - mix * fg (the same sums, factored). plus is one multiply-add node; its
# color3 variant takes the colours on vector sockets, which don't clamp a written negative channel.
_PLUS_FLOAT = single("ShaderNodeMath", {"fg": "Value", "mix": "Value_001", "bg": "Value_002"}, {"out": "Value"},
                     props={"operation": "MULTIPLY_ADD", "use_clamp": False})
_PLUS_COLOR3 = single("ShaderNodeVectorMath", {"fg": "Vector", "mix": "Vector_001", "bg": "Vector_002"},
                      {"out": "Vector"}, props={"operation": "MULTIPLY_ADD"})
_MINUS_FLOAT = recipe(
    nodes=[math("m", "MULTIPLY"), math("out", "SUBTRACT")],
    inputs={"fg": ["m.Value"], "mix": ["m.Value_001"], "bg": ["out.Value"]},
    outputs={"out": "out.Value"},
    links=[("m.Value", "out.Value_001")],
)
_DIFFERENCE_FLOAT = recipe(
    nodes=[math("d", "SUBTRACT"), math("a", "ABSOLUTE"), mix("out", "FLOAT")],
    inputs={"bg": ["d.Value", "out.A_Float"], "fg": ["d.Value_001"], "mix": ["out.Factor_Float"]},
    outputs={"out": "out.Result_Float"},
    links=[("d.Value", "a.Value"), ("a.Value", "out.B_Float")],
)
# screen: mix * (1 - (1 - fg)(1 - bg)) + (1 - mix) * bg == bg + mix * fg * (1 - bg).
_SCREEN_FLOAT = recipe(
    nodes=[math("omb", "SUBTRACT", {"Value": 1.0}), math("p", "MULTIPLY"), math("out", "MULTIPLY_ADD")],
    inputs={"bg": ["omb.Value_001", "out.Value_002"], "fg": ["p.Value"], "mix": ["out.Value_001"]},
    outputs={"out": "out.Value"},
    links=[("omb.Value", "p.Value_001"), ("p.Value", "out.Value")],
)

# burn: |fg| < eps ? 0 : mix * (1 - (1 - bg) / fg) + (1 - mix) * bg. Math DIVIDE gives 0 for fg == 0, and that
# case is zeroed by the guard anyway; the guard is a float Mix towards 0 (factor exactly 0 or 1).
_BURN_FLOAT = recipe(
    nodes=[math("omb", "SUBTRACT", {"Value": 1.0}), math("q", "DIVIDE"), math("b", "SUBTRACT", {"Value": 1.0}),
           mix("m", "FLOAT"), math("af", "ABSOLUTE"), math("lt", "LESS_THAN", {"Value_001": EPS}),
           mix("out", "FLOAT", defaults={"B_Float": 0.0})],
    inputs={"bg": ["omb.Value_001", "m.A_Float"], "fg": ["q.Value_001", "af.Value"], "mix": ["m.Factor_Float"]},
    outputs={"out": "out.Result_Float"},
    links=[("omb.Value", "q.Value"), ("q.Value", "b.Value_001"), ("b.Value", "m.B_Float"), ("af.Value", "lt.Value"),
           ("m.Result_Float", "out.A_Float"), ("lt.Value", "out.Factor_Float")],
)
# dodge: |1 - fg| < eps ? 0 : mix * bg / (1 - fg) + (1 - mix) * bg.
_DODGE_FLOAT = recipe(
    nodes=[math("omf", "SUBTRACT", {"Value": 1.0}), math("q", "DIVIDE"), mix("m", "FLOAT"),
           math("a", "ABSOLUTE"), math("lt", "LESS_THAN", {"Value_001": EPS}),
           mix("out", "FLOAT", defaults={"B_Float": 0.0})],
    inputs={"fg": ["omf.Value_001"], "bg": ["q.Value", "m.A_Float"], "mix": ["m.Factor_Float"]},
    outputs={"out": "out.Result_Float"},
    links=[("omf.Value", "q.Value_001"), ("q.Value", "m.B_Float"), ("omf.Value", "a.Value"), ("a.Value", "lt.Value"),
           ("m.Result_Float", "out.A_Float"), ("lt.Value", "out.Factor_Float")],
)


def _guarded_vector(nodes: list, inputs: Mapping[str, list[str]], links: list, guarded: str = "") -> Recipe:
    """Per-channel version of the float guard: keep = floor(sign(|x| - eps) * 0.5 + 1) is 0 where |x| < eps and
    1 elsewhere (sign gives -1, 0 or 1 exactly), and the blended value ``m`` is multiplied by it. ``x`` is the
    node output named by ``guarded``, or else a MaterialX input that ``inputs`` feeds into ``ax.Vector``."""
    return recipe(
        nodes=[*nodes, vmath("ax", "ABSOLUTE"), vmath("d", "SUBTRACT", {"Vector_001": (EPS,) * 3}),
               vmath("sg", "SIGN"), vmath("k", "MULTIPLY_ADD", {"Vector_001": (0.5,) * 3, "Vector_002": _ONE3}),
               vmath("keep", "FLOOR"), vmath("out", "MULTIPLY")],
        inputs=inputs,
        outputs={"out": "out.Vector"},
        links=[*links, *([(guarded, "ax.Vector")] if guarded else []), ("ax.Vector", "d.Vector"),
               ("d.Vector", "sg.Vector"), ("sg.Vector", "k.Vector"), ("k.Vector", "keep.Vector"),
               ("m.Result_Vector", "out.Vector"), ("keep.Vector", "out.Vector_001")],
    )


_BURN_COLOR3 = _guarded_vector(
    nodes=[vmath("omb", "SUBTRACT", {"Vector": _ONE3}), vmath("q", "DIVIDE"), vmath("b", "SUBTRACT", {"Vector": _ONE3}),
           mix("m", "VECTOR")],
    inputs={"bg": ["omb.Vector_001", "m.A_Vector"], "fg": ["q.Vector_001", "ax.Vector"], "mix": ["m.Factor_Float"]},
    links=[("omb.Vector", "q.Vector"), ("q.Vector", "b.Vector_001"), ("b.Vector", "m.B_Vector")],
)
_DODGE_COLOR3 = _guarded_vector(
    nodes=[vmath("omf", "SUBTRACT", {"Vector": _ONE3}), vmath("q", "DIVIDE"), mix("m", "VECTOR")],
    inputs={"fg": ["omf.Vector_001"], "bg": ["q.Vector", "m.A_Vector"], "mix": ["m.Factor_Float"]},
    links=[("omf.Vector", "q.Vector_001"), ("q.Vector", "m.B_Vector")],
    guarded="omf.Vector",
)

_INSIDE_FLOAT = single("ShaderNodeMath", {"in": "Value", "mask": "Value_001"}, {"out": "Value"},
                       props={"operation": "MULTIPLY", "use_clamp": False})
# A float mask linked into a vector socket is broadcast: in * (mask, mask, mask).
_INSIDE_COLOR3 = single("ShaderNodeVectorMath", {"in": "Vector", "mask": "Vector_001"}, {"out": "Vector"},
                        props={"operation": "MULTIPLY"})
_OUTSIDE_FLOAT = recipe(
    nodes=[math("om", "SUBTRACT", {"Value": 1.0}), math("out", "MULTIPLY")],
    inputs={"in": ["out.Value"], "mask": ["om.Value_001"]},
    outputs={"out": "out.Value"},
    links=[("om.Value", "out.Value_001")],
)
_OUTSIDE_COLOR3 = recipe(
    nodes=[math("om", "SUBTRACT", {"Value": 1.0}), vmath("out", "MULTIPLY")],
    inputs={"in": ["out.Vector"], "mask": ["om.Value_001"]},
    outputs={"out": "out.Vector"},
    links=[("om.Value", "out.Vector_001")],
)


def _per_type(float_recipe: Recipe | None, color3_recipe: Recipe | None) -> RecipeFn:
    table = {}
    if float_recipe is not None:
        table["float"] = fixed(float_recipe)
    if color3_recipe is not None:
        table["color3"] = fixed(color3_recipe)
    return by_output(table)


_MERGES = ("disjointover", "in", "mask", "matte", "out", "over", "premult", "unpremult")


def register_family() -> None:
    e = Entry
    register(
        e("plus", _per_type(_PLUS_FLOAT, _PLUS_COLOR3), "multiply-add", FAMILY),
        e("minus", _per_type(_MINUS_FLOAT, _blend("SUBTRACT")), "Mix Subtract", FAMILY),
        e("difference", _per_type(_DIFFERENCE_FLOAT, _blend("DIFFERENCE")), "Mix Difference", FAMILY),
        e("screen", _per_type(_SCREEN_FLOAT, _blend("SCREEN")), "Mix Screen", FAMILY),
        # overlay float has an exact nodegraph (ifgreatereq); a float Mix node has no Overlay mode.
        e("overlay", _per_type(None, _blend("OVERLAY")), "Mix Overlay", FAMILY),
        e("burn", _per_type(_BURN_FLOAT, _BURN_COLOR3), "math nodes with MaterialX's guard", FAMILY),
        e("dodge", _per_type(_DODGE_FLOAT, _DODGE_COLOR3), "math nodes with MaterialX's guard", FAMILY),
        e("inside", _per_type(_INSIDE_FLOAT, _INSIDE_COLOR3), "in * mask", FAMILY),
        e("outside", _per_type(_OUTSIDE_FLOAT, _OUTSIDE_COLOR3), "in * (1 - mask)", FAMILY),
        *(e(c, decline, "color4 only: written out in channel4.py, alpha on its companion socket", FAMILY)
          for c in _MERGES),
    )
