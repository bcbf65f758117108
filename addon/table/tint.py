"""Where a closure's colour tint can be pushed into the closure (no bpy): one entry per category.

MaterialX ``multiply`` of a closure by a color3 (multiply_bsdfC/edfC/vdfC) scales the closure's colour weight.
Cycles closures carry a colour weight, but only a closure node's own colour inputs set it, so the import pushes
the tint into the upstream closure's colour inputs (imp/tint.py), where our recipe of that closure is linear in
them: the tinted render then equals the tint times the untinted one. Elsewhere the multiply keeps its Mix Shader
weighted by the tint's luminance (families/math.py TINT_NOTE).

``LEAVES``: closure category -> the colour inputs the tint multiplies, and the string inputs (``when``) whose value
must be one of those listed (the nodedef's default when unset) for the recipe to be linear in them. Measured on
the lit sphere of bench/fidelity.py against MaterialX's OSL (tint (0.2, 0.9, 0.5); before: the luminance weight):

* oren_nayar_diffuse_bsdf, burley_diffuse_bsdf, translucent_bsdf, sheen_bsdf: Diffuse/Translucent/Sheen BSDF
  Color, a weight: see the §3.4b table of fidelity/known_differences.md for the numbers.
* uniform_edf: Emission Color at strength 1, radiance = color.
* dielectric_bsdf ``tint``: T and RT feed it to Refraction/Glass Color, a weight: linear. In R our recipe puts it
  on the Principled BSDF's Specular Tint, which tints F0 but not the grazing reflection (F90 stays 1), so it is
  approximate for any non-white tint; pushed, it is that recipe at tint x T (33.7 -> 42.4 dB; T 27.8 -> 41.1 dB).
* generalized_schlick_bsdf ``color0`` + ``color90``, scatter_mode R: MaterialX's Fresnel
  mix(F0, F90, s) - mix(F0, F90, s82) * (1 - F82tint) * k is linear in (F0, F90) with the F82 tint fixed, so
  color82 is NOT scaled. Our recipe is exact (a Glossy BSDF of colour color0) where the Fresnel is constant
  (color90 = color0, color82 = 1), which scaling both keeps; its F82 branch assumes color90 = 1 and is approximate
  either way. T/RT refract with the IOR of mean(color0): not linear.
* Not here, so not pushed: conductor_bsdf (ior/extinction, not linear), subsurface_bsdf (Cycles inverts the
  albedo to a single-scattering one: not linear), every VDF (coefficients), chiang_hair_bsdf, the EDFs with a
  directional factor.

``THROUGH``: closure combinators the tint passes through into the closure inputs listed: MaterialX's closure
algebra, and our recipes of it (Add Shader, Mix Shader), are linear in their closures. A ``multiply`` by a float
passes it to ``in1`` and keeps its own weight; one by a colour pushes its own tint as well.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

CLOSURE_TYPES = frozenset({"BSDF", "EDF", "VDF"})
TINT_TYPE = "color3"


@dataclass(frozen=True)
class TintLeaf:
    """A closure whose recipe is linear in ``inputs`` (color3), given the string inputs of ``when``."""

    category: str
    inputs: tuple[str, ...]
    when: Mapping[str, frozenset[str]] = field(default_factory=lambda: MappingProxyType({}))
    doc: str = ""


def _leaf(category: str, *inputs: str, doc: str = "", **when: tuple[str, ...]) -> TintLeaf:
    return TintLeaf(category, inputs, MappingProxyType({k: frozenset(v) for k, v in when.items()}), doc)


LEAVES: Mapping[str, TintLeaf] = MappingProxyType({e.category: e for e in (
    _leaf("oren_nayar_diffuse_bsdf", "color", doc="Diffuse BSDF Color"),
    _leaf("burley_diffuse_bsdf", "color", doc="Diffuse BSDF Color"),
    _leaf("translucent_bsdf", "color", doc="Translucent BSDF Color"),
    _leaf("sheen_bsdf", "color", doc="Sheen BSDF Color"),
    _leaf("uniform_edf", "color", doc="Emission Color (strength 1)"),
    _leaf("dielectric_bsdf", "tint", doc="Refraction/Glass Color; R: the Principled BSDF's Specular Tint"),
    _leaf("generalized_schlick_bsdf", "color0", "color90", doc="F0 and F90 (the F82 tint stays)",
          scatter_mode=("R",)),
)})

# combinator category -> its closure inputs the tint goes on into
THROUGH: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "layer": ("top", "base"),
    "mix": ("fg", "bg"),
    "add": ("in1", "in2"),
    "multiply": ("in1",),
})

# The mark of a closure multiply whose tint went into its closures (its group is the pass-through variant,
# imp/hooks.py) and of the generated color3 multiply feeding a tinted input (export folds it back, exp/unmap.py).
PUSHED_PROP = "mtlx_tint"
PUSHED = "pushed"
# The build hook a pushed multiply's recipe gets (imp/tint.py gives it; addon/imp/hooks.py runs it): the node
# becomes a pass-through variant of its group, its Mix Shader's factor 1.
TINT_HOOK = "mtlx_tint"
GENERATED_MARK = "tint"
UNSET_PROP = "mtlx_tint_unset"  # on a generated multiply whose input the document left unset: export leaves it so
SOURCE_PROP = "mtlx_tint_source"  # on a generated multiply: the identifier of its in1 socket (what the input read)
