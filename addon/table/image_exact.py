"""The "exact" image recipe (import option ``image_filtering="exact"``): bilinear filtering written in nodes.

Blender's Image Texture node filters in the renderer's sampler, and Eevee's sampler is the GPU's (on software
OpenGL an elliptical weighted average) that also decodes sRGB texels *before* filtering, where Cycles and
MaterialX convert after (fidelity/known_differences.md §5). This recipe gives the same numbers in Cycles, Eevee
and MaterialX instead: four Closest lookups at the centres of the texels around the point, blended by the
point's fractions, then the colour decode, all in nodes:

* ``p = uv * size - 0.5`` (texels), ``f = fract(p)``; the lower texel centre ``floor(p) + 0.5`` and the upper one
  ``+ 1``, divided by the size, are the lookup points: (low x, low y), (high x, low y), (low x, high y), (high,
  high). The lookups are Closest at exact texel centres, so the sampler's extension wraps the texel *index*:
  REPEAT periodic, EXTEND clamp, MIRROR mirror (both engines implement MaterialX's index rules for Closest), and
  CLIP reads 0 beyond the edge for constant.
* ``constant``: texels beyond the edge are the ``default`` value. A centre ``c`` is inside when
  ``|c - size/2| <= size/2 - 0.5``; Map Range (clamped) turns that distance into 1 inside and 0 outside per axis
  (constant 1 on the other axes), and ``default * (1 - inside weight)`` is added to the blend. Off the image
  (``uv`` outside [0, 1] on a constant axis) the result is ``default`` itself, as the core and MaterialX's OSL
  give.
* The sRGB decode of the colour family (``srgb_texture_to_lin_rec709`` in vector nodes) follows the blend, on
  by a Mix factor for a file in sRGB that the hook loads as Non-Color; linear colour spaces are loaded as they
  are (a matrix commutes with the blend).

The image's size, the lookups' image and extension and the per-axis switches differ per image: the build hook
(imp/image_exact.py) sets them in a copy of the group made per image and settings. Node keys are named here
for it. ``closest`` (``linear = 0``: no half-texel offset, the blend weights zeroed) and ``cubic``
(the first lookup Cubic on the point itself) use the same group for float and vector2 images, whose default
recipe is a group too; a colour or vector image with those filters keeps the one Image Texture node.
"""

from __future__ import annotations

from functools import cache

from .families.color import _srgb_decode
from .recipe import BNode, Recipe, SocketRef, bnode, math, mix, recipe, vmath
from .types import FOUR_CHANNEL_TYPES, companion

EXACT_HOOK = "image_exact"
LOOKUPS = ("t00", "t10", "t01", "t11")  # the four Closest Image Texture nodes: (x, y) low 0 / high 1
OUTPUT_TYPES = frozenset({"color3", "color4", "vector3", "vector4", "float", "vector2"})


def _map_range(key: str, to: float) -> BNode:
    """A clamped vector Map Range giving ``to`` everywhere until the hook sets an axis's ranges."""
    return bnode(key, "ShaderNodeMapRange", {"To_Min_FLOAT3": (to,) * 3, "To_Max_FLOAT3": (to,) * 3},
                 data_type="FLOAT_VECTOR", interpolation_type="LINEAR", clamp=True)


@cache
def exact_recipe(out: str) -> Recipe | None:
    """The exact recipe of an ``image`` nodedef by its output type, or None for a type it doesn't cover."""
    if out not in OUTPUT_TYPES:
        return None
    four = out in FOUR_CHANNEL_TYPES
    decode_nodes, decode_inputs, decode_links, decoded = _srgb_decode()
    nodes: list[BNode] = [
        vmath("p", "MULTIPLY_ADD", {"Vector_001": (1.0, 1.0, 0.0), "Vector_002": (-0.5, -0.5, 0.0)}),
        vmath("frac", "FRACTION"),
        vmath("f", "MULTIPLY", {"Vector_001": (1.0, 1.0, 0.0)}),  # (linear, linear, 0): closest zeroes it
        vmath("floor", "FLOOR"),
        vmath("cL", "ADD", {"Vector_001": (0.5, 0.5, 0.0)}),
        vmath("cH", "ADD", {"Vector_001": (1.5, 1.5, 0.0)}),
        vmath("tL", "DIVIDE", {"Vector_001": (1.0, 1.0, 1.0)}),
        vmath("tH", "DIVIDE", {"Vector_001": (1.0, 1.0, 1.0)}),
        bnode("sL", "ShaderNodeSeparateXYZ"), bnode("sH", "ShaderNodeSeparateXYZ"),
        bnode("c10", "ShaderNodeCombineXYZ"), bnode("c01", "ShaderNodeCombineXYZ"),
        *(bnode(k, "ShaderNodeTexImage", interpolation="Closest", extension="REPEAT") for k in LOOKUPS),
        bnode("sf", "ShaderNodeSeparateXYZ"),
        mix("m0", "VECTOR", factor_mode="UNIFORM"), mix("m1", "VECTOR", factor_mode="UNIFORM"),
        mix("m", "VECTOR", factor_mode="UNIFORM"),
        # constant: inside weight per axis, from each centre's distance to the image's middle
        vmath("dL", "SUBTRACT", {"Vector_001": (0.5, 0.5, 0.0)}), vmath("aL", "ABSOLUTE"), _map_range("inL", 1.0),
        vmath("dH", "SUBTRACT", {"Vector_001": (0.5, 0.5, 0.0)}), vmath("aH", "ABSOLUTE"), _map_range("inH", 1.0),
        mix("inside", "VECTOR", factor_mode="NON_UNIFORM"), bnode("sI", "ShaderNodeSeparateXYZ"),
        math("I", "MULTIPLY"), math("O", "SUBTRACT", {"Value": 1.0}),
        vmath("border", "MULTIPLY_ADD"),
        # the colour decode after the blend, on by the Mix factor (the hook: 1 for an sRGB file)
        *decode_nodes, mix("dec", "VECTOR", defaults={"Factor_Float": 0.0}, factor_mode="UNIFORM"),
        # off the image on a constant axis: the default itself
        vmath("du", "SUBTRACT", {"Vector_001": (0.5, 0.5, 0.0)}), vmath("au", "ABSOLUTE"), _map_range("off", 0.0),
        bnode("so", "ShaderNodeSeparateXYZ"), math("om", "MAXIMUM"),
        mix("final", "VECTOR", factor_mode="UNIFORM"),
    ]
    links: list[tuple[str, str]] = [
        ("p.Vector", "frac.Vector"), ("frac.Vector", "f.Vector"), ("p.Vector", "floor.Vector"),
        ("floor.Vector", "cL.Vector"), ("floor.Vector", "cH.Vector"),
        ("cL.Vector", "tL.Vector"), ("cH.Vector", "tH.Vector"), ("tL.Vector", "sL.Vector"),
        ("tH.Vector", "sH.Vector"), ("sH.X", "c10.X"), ("sL.Y", "c10.Y"), ("sL.X", "c01.X"), ("sH.Y", "c01.Y"),
        ("tL.Vector", "t00.Vector"), ("c10.Vector", "t10.Vector"), ("c01.Vector", "t01.Vector"),
        ("tH.Vector", "t11.Vector"),
        ("f.Vector", "sf.Vector"),
        ("t00.Color", "m0.A_Vector"), ("t10.Color", "m0.B_Vector"), ("sf.X", "m0.Factor_Float"),
        ("t01.Color", "m1.A_Vector"), ("t11.Color", "m1.B_Vector"), ("sf.X", "m1.Factor_Float"),
        ("m0.Result_Vector", "m.A_Vector"), ("m1.Result_Vector", "m.B_Vector"), ("sf.Y", "m.Factor_Float"),
        ("cL.Vector", "dL.Vector"), ("dL.Vector", "aL.Vector"), ("aL.Vector", "inL.Vector"),
        ("cH.Vector", "dH.Vector"), ("dH.Vector", "aH.Vector"), ("aH.Vector", "inH.Vector"),
        ("inL.Vector", "inside.A_Vector"), ("inH.Vector", "inside.B_Vector"), ("f.Vector", "inside.Factor_Vector"),
        ("inside.Result_Vector", "sI.Vector"), ("sI.X", "I.Value"), ("sI.Y", "I.Value_001"),
        ("I.Value", "O.Value_001"),
        ("O.Value", "border.Vector_001"), ("m.Result_Vector", "border.Vector_002"),
        *decode_links, *(("border.Vector", target) for target in decode_inputs),
        ("border.Vector", "dec.A_Vector"), (decoded, "dec.B_Vector"),
        ("du.Vector", "au.Vector"), ("au.Vector", "off.Vector"), ("off.Vector", "so.Vector"),
        ("so.X", "om.Value"), ("so.Y", "om.Value_001"),
        ("dec.Result_Vector", "final.A_Vector"), ("om.Value", "final.Factor_Float"),
    ]
    inputs: dict[str, list[SocketRef | str]] = {
        "texcoord": ["p.Vector", "du.Vector"],
        "default": ["border.Vector", "final.B_Vector"],
    }
    outputs: dict[str, SocketRef | str] = {}
    if out in ("color3", "vector3", "color4", "vector4"):
        outputs["out"] = "final.Result_Vector"
    elif out == "float":
        nodes.append(bnode("sx", "ShaderNodeSeparateXYZ"))
        links.append(("final.Result_Vector", "sx.Vector"))
        outputs["out"] = "sx.X"
    else:  # vector2: x and y, z = 0
        nodes.append(vmath("xy", "MULTIPLY", {"Vector_001": (1.0, 1.0, 0.0)}))
        links.append(("final.Result_Vector", "xy.Vector"))
        outputs["out"] = "xy.Vector"
    if four:  # alpha: the same blend of the lookups' Alpha, the same border and off-image rules
        nodes += [mix("a0", "FLOAT"), mix("a1", "FLOAT"), mix("a", "FLOAT"), math("ab", "MULTIPLY_ADD", {"Value": 0.0}),
                  mix("af", "FLOAT", defaults={"B_Float": 0.0})]
        links += [("t00.Alpha", "a0.A_Float"), ("t10.Alpha", "a0.B_Float"), ("sf.X", "a0.Factor_Float"),
                  ("t01.Alpha", "a1.A_Float"), ("t11.Alpha", "a1.B_Float"), ("sf.X", "a1.Factor_Float"),
                  ("a0.Result_Float", "a.A_Float"), ("a1.Result_Float", "a.B_Float"), ("sf.Y", "a.Factor_Float"),
                  ("O.Value", "ab.Value_001"), ("a.Result_Float", "ab.Value_002"),
                  ("ab.Value", "af.A_Float"), ("om.Value", "af.Factor_Float")]
        inputs[companion("default")] = ["ab.Value", "af.B_Float"]
        outputs[companion("out")] = "af.Result_Float"
    return recipe(nodes, inputs, outputs, links, hook=EXACT_HOOK)

