"""The ``image_filtering`` import option on a plan (no bpy): which image nodes get the exact recipe.

"blender" (the default) keeps every ``image`` node one Image Texture node, filtered by the renderer's sampler, as
an artist edits it. "exact" gives the Linear ones the recipe of table/image_exact.py (four Closest lookups
blended in nodes, the colour decode after the blend), which Cycles, Eevee and MaterialX compute alike. Closest
and Cubic colour or vector images keep the one node (a Closest lookup of a raw or linear file agrees in both
engines; Cubic, the renderer's B-spline, is Cycles' and OSL's filter, and Eevee's is built on the GPU's bilinear
lookups), except a Closest one with a ``constant`` address mode, whose border is the ``default`` value where
Blender's CLIP gives 0, or reading an sRGB file, whose texels Eevee's sampler decodes 1.6e-3 away from the sRGB
curve here (fidelity/known_differences.md §5), where the exact group decodes them in nodes; float and
vector2 images, whose default recipe is a group anyway, take the exact group for every filter type so that one
nodedef keeps one recipe group. The hooks make the per-image copies (imp/image_exact.py).
"""

from __future__ import annotations

from ..context import ImportOptions
from ..table.colorspaces import COLOR_TYPES, blender_colorspace
from ..table.families.texture import IMAGE_HOOK
from ..table.image_exact import exact_recipe
from . import channels
from .plan import ImportPlan

FILTERINGS = ("blender", "exact")


def apply_image_filtering(plan: ImportPlan, options: ImportOptions) -> list[str]:
    """Give the image nodes of ``plan`` the recipe the option asks for, in place; the report's info line
    saying which filtering was used (none when the plan has no image node)."""
    # By category: hextiledimage's recipe has the image hook too (it configures each of its lookups) but
    # filters with its own blend, so it keeps its recipe under either option.
    images = [n for t in plan.trees for n in t.nodes
              if n.category == "image" and n.recipe is not None and n.recipe.hook == IMAGE_HOOK]
    if not images:
        return []
    if options.image_filtering != "exact":
        return [f"image filtering: blender ({len(images)} image node(s) as Image Texture nodes, filtered by the "
                "renderer; Eevee's Linear filter differs from Cycles', see image_filtering='exact')"]
    exact = 0
    for node in images:
        out = (node.interface[1] if node.interface else {}).get("out", "")
        strings = node.props.get("mtlx_strings") or {}
        filtertype = (strings.get("filtertype") or {}).get("value") or "linear"
        constant = any((strings.get(f"{axis}addressmode") or {}).get("value") == "constant" for axis in "uv")
        srgb = out in COLOR_TYPES and blender_colorspace((strings.get("file") or {}).get("colorspace") or "") == "sRGB"
        if filtertype != "linear" and node.recipe.is_single and not (filtertype == "closest" and (constant or srgb)):
            continue  # one node renders it alike in both engines
        found = exact_recipe(out)
        if found is None:
            continue
        node.recipe = found
        if node.interface is not None:
            channels.expand_interface(node.interface, node.interface_defaults,
                                      (set(found.inputs) | set(found.outputs)).__contains__)
        exact += 1
    return [f"image filtering: exact ({exact} of {len(images)} image node(s) filtered in nodes: four Closest "
            "lookups blended bilinearly, the colour decode after the blend; Closest and Cubic colour images "
            "stay one Image Texture node, except Closest ones of sRGB files or with a constant address mode)"]
