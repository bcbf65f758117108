"""MaterialX colour space names -> Blender 5.0 OCIO colour space names, for image files.

MaterialX names (spec "Color Spaces and Color Management Systems", ACES 1.2 based) are matched to the colour
spaces Blender 5.0's default OCIO config offers (``ColorManagedInputColorspaceSettings.name``), only where
both mean the same primaries, white point and transfer function:

====================  ======================  =======================================================
MaterialX             Blender 5.0             why it is the same
====================  ======================  =======================================================
srgb_texture          sRGB                    Rec.709 primaries, piecewise sRGB transfer
lin_rec709, lin_srgb  Linear Rec.709          Rec.709/sRGB primaries, linear (Blender's default scene linear)
acescg, lin_ap1       ACEScg                  AP1 primaries, linear
srgb_displayp3        Display P3              P3-D65 primaries, piecewise sRGB transfer
lin_displayp3         Linear DCI-P3 D65       P3-D65 primaries, linear
lin_rec2020           Linear Rec.2020         Rec.2020 primaries, linear (OCIO config name, not in the spec list)
lin_ap0, aces2065-1   ACES2065-1              AP0 primaries, linear (OCIO config names)
raw, none             Non-Color               no conversion ("none" is the spec's reserved name)
====================  ======================  =======================================================

Not available in Blender's config, so not mapped (the importer warns and leaves Blender's own guess):
g22_rec709, g18_rec709, g22_ap1, g18_ap1 (pure gamma 2.2/1.8 curves), adobergb, lin_adobergb, and the
MaterialX 1.37 names gamma18/gamma22/gamma24. MaterialX's cmlib has nodegraphs converting those to
lin_rec709; the planner could load such files as Non-Color and insert that graph after the image.

Names are matched case-insensitively, and a Blender colour space name used directly passes through.
Only colour images (color3/color4 outputs) are converted, as MaterialX's shader generators do; float and
vector images read raw numbers and load as Non-Color whatever colour space is inherited. A colour image with
no colour space anywhere in scope is also read as is (MaterialX converts nothing then), so it loads as
Non-Color too, not as Blender's usual sRGB guess for 8-bit files.
"""

from __future__ import annotations

from collections.abc import Iterable

NON_COLOR = "Non-Color"

MATERIALX_TO_BLENDER: dict[str, str] = {
    "srgb_texture": "sRGB",
    "lin_rec709": "Linear Rec.709",
    "lin_srgb": "Linear Rec.709",
    "acescg": "ACEScg",
    "lin_ap1": "ACEScg",
    "srgb_displayp3": "Display P3",
    "lin_displayp3": "Linear DCI-P3 D65",
    "lin_rec2020": "Linear Rec.2020",
    "lin_ap0": "ACES2065-1",
    "aces2065-1": "ACES2065-1",
    "raw": NON_COLOR,
    "none": NON_COLOR,
}
# Spec colour spaces Blender has no equivalent for (documented above): a warning, not a silent guess.
UNAVAILABLE = frozenset({"g22_rec709", "g18_rec709", "g22_ap1", "g18_ap1", "adobergb", "lin_adobergb",
                         "gamma18", "gamma22", "gamma24"})
COLOR_TYPES = frozenset({"color3", "color4"})


# Blender 5.0's working spaces (bpy.data.colorspace.working_space) and the MaterialX document colour spaces that
# are the same: a document in another working space computes in different primaries than Blender does.
WORKING_SPACES: dict[str, str] = {"lin_rec709": "Linear Rec.709", "lin_srgb": "Linear Rec.709",
                                  "acescg": "ACEScg", "lin_ap1": "ACEScg", "lin_rec2020": "Linear Rec.2020"}


def working_space_differs(document_colorspace: str | None, blender_working_space: str) -> bool:
    """Whether a document's working colour space (root ``colorspace``, MaterialX's default lin_rec709) is not
    Blender's: then colour values and converted textures land in different primaries than MaterialX intends."""
    name = (document_colorspace or "lin_rec709").strip().lower()
    return WORKING_SPACES.get(name) != blender_working_space


def blender_colorspace(name: str, available: Iterable[str] = ()) -> str | None:
    """The Blender colour space for a MaterialX colour space name, or None when Blender has none.

    ``available`` is the list Blender offers at run time; a name already spelled the Blender way is accepted
    when it is in that list.
    """
    key = name.strip().lower()
    if key in MATERIALX_TO_BLENDER:
        return MATERIALX_TO_BLENDER[key]
    for candidate in available:
        if candidate.lower() == key:
            return candidate
    return None


def image_colorspace(output_type: str, name: str | None, available: Iterable[str] = ()) -> tuple[str | None, str]:
    """The colour space to load an image file in, for an image node of ``output_type``.

    Returns (Blender name or None, reason). None means the named colour space has no Blender equivalent:
    the caller keeps Blender's default for the file (sRGB for 8-bit files, the closest guess for the gamma
    curves) and warns.
    """
    if output_type not in COLOR_TYPES:
        return NON_COLOR, f"{output_type} image: raw data, no colour conversion"
    if not name:
        return NON_COLOR, "no colour space in scope: values used as read"
    found = blender_colorspace(name, available)
    if found is None:
        return None, f"colour space '{name}' has no Blender equivalent: Blender's default for the file"
    return found, f"'{name}' as '{found}'"
