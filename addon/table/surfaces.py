"""Surface models -> Blender's Principled BSDF (and back): every parameter conversion, written down once.

Pure Python. Each surface model (standard_surface, open_pbr_surface, gltf_pbr, UsdPreviewSurface,
disney_principled) is a table ``Principled socket -> Expr`` over the model's MaterialX inputs, plus an inverse
(Principled values -> model inputs) for the exporter. The same Expr (surface_exprs.py) is evaluated in Python
(the forward function the tests check) and compiled to Blender math nodes by ``recipe_builder.py`` (the
recipe), so the two can't drift apart.

The models differ from Principled by design, so every mapping is approximate (``SurfaceModel.approximations``
says where). The rule followed throughout: read the MaterialX data library's own nodegraph for the model
(bxdf/<model>.mtlx) and reproduce what each lobe receives. Principled stacks its lobes like those graphs do
(metal over transmission over subsurface over diffuse, each tinted by one Base Color), so Base Color blends
the per-lobe colours by those same weights: exact whenever the weights are 0 or 1.

Blender facts the formulas rely on (Cycles ``svm/closure.h``, Blender 4.2-5.0):
- GGX alpha = roughness²; Principled/Metallic anisotropy: aspect = sqrt(1 - 0.9·anisotropic),
  alpha_x = r²/aspect, alpha_y = r²·aspect, tangent rotated by rotation·2π.
- Specular IOR Level l scales the dielectric F0 by 2·l (0.5 = unchanged); Specular Tint multiplies F0 and is
  the F82 tint of the metallic lobe.
- Diffuse Roughness and the Diffuse BSDF's roughness are the Fujii/EON Oren-Nayar sigma (same as MaterialX
  oren_nayar_diffuse_bsdf with energy_compensation=true).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from .openpbr_coat import (  # the coat conversions live there; surfaces re-exports them with the others
    openpbr_base_darkening,
    openpbr_base_ior,
    openpbr_coat_roughening,
    openpbr_coat_unroughening,
    openpbr_specular_ior,
    openpbr_undarkened,
)
from .surface_convert import (  # noqa: F401  (re-exported: the models' conversions)
    BLENDER_ANISO_SCALE,
    CHIANG_SQRT_PI_8,
    MX_FLOAT_EPS,
    Scalar,
    alpha_to_blender,
    blender_anisotropy_to_mx,
    blender_hair_to_chiang,
    blender_roughness_to_openpbr,
    blender_to_alpha,
    chiang_scale_to_blender,
    chiang_variance_to_blender,
    cuticle_angle_to_offset,
    f0_to_ior,
    fon_to_oren_nayar_classic,
    ior_to_f0,
    mx_anisotropy_to_blender,
    offset_to_cuticle_angle,
    openpbr_roughness_to_blender,
    oren_nayar_classic_to_fon,
)
from .surface_exprs import (  # noqa: F401  (re-exported: the conversions' vocabulary)
    LUMA_REC709,
    E,
    Expr,
    ExprLike,
    I,
    InputValue,
    Num,
    clamp,
    evaluate,
    expr_inputs,
    expr_kind,
    gt,
    lerp,
    lt,
    luminance,
    max3,
    maximum,
    minimum,
    op,
    select,
)

# surface_unlit (stdlib genosl/mx_surface_unlit.osl): emission and a tinted transparency, then cutout opacity.
# Keys are (recipe node, socket): exact.
UNLIT_TARGETS: dict[tuple[str, str], Expr] = {
    ("emission", "Color"): I("emission_color") * (1.0 - clamp(I("transmission"))),
    ("emission", "Strength"): I("emission"),
    ("transparency", "Color"): I("transmission_color") * clamp(I("transmission")),
    ("cutout", "Fac"): I("opacity"),
}


# -- the models ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SurfaceModel:
    category: str
    targets: Mapping[str, Expr]  # Principled socket identifier -> expression over the model's inputs
    inverse: Callable[[Mapping[str, Num]], dict[str, Num]]  # Principled socket values -> model input values
    dropped: Mapping[str, str] = field(default_factory=dict)  # model input -> why Principled can't show it
    approximations: tuple[str, ...] = ()
    source: str = ""

    @property
    def note(self) -> str:
        return "; ".join(self.approximations) + ("; ignored: " + ", ".join(self.dropped) if self.dropped else "")


def _lobe_color(diffuse: ExprLike, sss: ExprLike, sss_w: ExprLike, trans: ExprLike, trans_w: ExprLike,
                metal: ExprLike, metal_w: ExprLike) -> Expr:
    """Principled's one Base Color for the stacked lobes, blended by the lobe weights (exact at 0 and 1).

    The transmission tint enters squared: MaterialX's dielectric_bsdf tints at every interface a ray crosses,
    Principled by sqrt(Base Color) at each (Base Color once through a solid). Measured on a rough standard_surface
    glass tinted (1, 1, 0.828): Cycles' OSL dielectric_bsdf with transmission tint sqrt(tint) renders what
    Principled renders with Base Color = tint (164 dB; 38.5 dB with the tint itself)."""
    trans = E(trans)
    return lerp(lerp(lerp(diffuse, sss, sss_w), trans * trans, trans_w), metal, metal_w)


def _root_of_squared_tint(colour: float, weight: float) -> float:
    """c with lerp(c, c², weight) = colour, c >= 0 (the inverse of one shared colour through _lobe_color)."""
    w = min(max(weight, 0.0), 1.0)
    root = math.sqrt((1.0 - w) ** 2 + 4.0 * w * max(colour, 0.0))
    return 2.0 * max(colour, 0.0) / ((1.0 - w) + root) if root > 0.0 else 0.0


def _grey(v: float) -> tuple[float, float, float]:
    return (float(v),) * 3


def _rgb(v: Sequence[float]) -> tuple[float, float, float]:
    return tuple(float(c) for c in tuple(v)[:3])


# standard_surface (Autodesk Standard Surface 1.0; bxdf/standard_surface.mtlx) ---------------------------------
_ss_gamma = 1.0 + clamp(I("coat")) * I("coat_affect_color")  # coat_gamma of the graph
_ss_rough_mix = I("coat_affect_roughness") * I("coat") * I("coat_roughness")
_ss_trans_rough = clamp(I("specular_roughness") + I("transmission_extra_roughness"))
_SS_TARGETS = {
    "Base Color": _lobe_color(I("base") * maximum(I("base_color"), 0.0) ** _ss_gamma,
                              maximum(I("subsurface_color"), 0.0) ** _ss_gamma, I("subsurface"),
                              I("transmission_color"), I("transmission"), I("base") * I("base_color"), I("metalness")),
    "Metallic": I("metalness"),
    "Diffuse Roughness": oren_nayar_classic_to_fon(I("diffuse_roughness")),
    "Roughness": lerp(lerp(I("specular_roughness"), _ss_trans_rough, I("transmission")), 1.0, _ss_rough_mix),
    "IOR": I("specular_IOR"),
    "Specular IOR Level": 0.5 * I("specular"),
    "Specular Tint": I("specular_color"),
    "Anisotropic": mx_anisotropy_to_blender(I("specular_anisotropy")),
    "Anisotropic Rotation": I("specular_rotation"),
    "Transmission Weight": I("transmission"),
    "Subsurface Weight": I("subsurface"),
    "Subsurface Radius": I("subsurface_radius"),
    "Subsurface Scale": I("subsurface_scale"),
    "Subsurface Anisotropy": I("subsurface_anisotropy"),
    "Sheen Weight": I("sheen"),
    "Sheen Tint": I("sheen_color"),
    "Sheen Roughness": I("sheen_roughness"),
    "Coat Weight": I("coat"),
    "Coat Tint": I("coat_color"),
    "Coat Roughness": I("coat_roughness"),
    "Coat IOR": I("coat_IOR"),
    "Coat Normal": I("coat_normal"),
    "Thin Film Thickness": I("thin_film_thickness"),
    "Thin Film IOR": I("thin_film_IOR"),
    "Emission Color": I("emission_color"),
    "Emission Strength": I("emission"),
    "Alpha": luminance(I("opacity")),
    "Normal": I("normal"),
    "Tangent": I("tangent"),
    "Thin Wall": I("thin_walled"),  # Blender 5.3 (older Blenders leave it out)
}


def _ss_inverse(p: Mapping[str, Num]) -> dict[str, Num]:
    bc = _rgb(p["Base Color"])
    return {
        "base": 1.0, "base_color": bc, "metalness": p["Metallic"],
        "diffuse_roughness": fon_to_oren_nayar_classic(p["Diffuse Roughness"]),
        "specular": 2.0 * p["Specular IOR Level"], "specular_color": _rgb(p["Specular Tint"]),
        "specular_roughness": p["Roughness"], "specular_IOR": p["IOR"],
        "specular_anisotropy": blender_anisotropy_to_mx(p["Anisotropic"]),
        "specular_rotation": p["Anisotropic Rotation"],
        "transmission": p["Transmission Weight"], "transmission_extra_roughness": 0.0,
        "transmission_color": tuple(math.sqrt(max(c, 0.0)) for c in bc),  # squared by _lobe_color
        "subsurface": p["Subsurface Weight"], "subsurface_color": bc,
        "subsurface_radius": _rgb(p["Subsurface Radius"]), "subsurface_scale": p["Subsurface Scale"],
        "subsurface_anisotropy": p["Subsurface Anisotropy"],
        "sheen": p["Sheen Weight"], "sheen_color": _rgb(p["Sheen Tint"]), "sheen_roughness": p["Sheen Roughness"],
        "coat": p["Coat Weight"], "coat_color": _rgb(p["Coat Tint"]), "coat_roughness": p["Coat Roughness"],
        "coat_IOR": p["Coat IOR"], "coat_affect_color": 0.0, "coat_affect_roughness": 0.0,
        "thin_film_thickness": p["Thin Film Thickness"], "thin_film_IOR": p["Thin Film IOR"],
        "emission": p["Emission Strength"], "emission_color": _rgb(p["Emission Color"]),
        "opacity": _grey(p["Alpha"]), "thin_walled": bool(p.get("Thin Wall", False)),
    }


# open_pbr_surface (OpenPBR 1.1; bxdf/open_pbr_surface.mtlx). Principled v2 was designed after it. ------------
_op_base = I("base_weight") * I("base_color")
_op_rough, _op_aniso = openpbr_roughness_to_blender(
    openpbr_coat_roughening(I("specular_roughness"), I("coat_roughness"), I("coat_weight")),
    I("specular_roughness_anisotropy"))
_OP_TARGETS = {
    # Under a coat the graph darkens the whole base and gives it the IOR relative to the coat (openpbr_coat.py).
    "Base Color": _lobe_color(_op_base, I("subsurface_color"), I("subsurface_weight"), I("transmission_color"),
                              I("transmission_weight"), _op_base, I("base_metalness")) * openpbr_base_darkening(),
    "Metallic": I("base_metalness"),
    "Diffuse Roughness": I("base_diffuse_roughness"),
    "Roughness": _op_rough,
    "Anisotropic": _op_aniso,
    "IOR": openpbr_base_ior(),
    "Specular IOR Level": 0.5 * I("specular_weight"),
    "Specular Tint": I("specular_color"),
    "Transmission Weight": I("transmission_weight"),
    "Subsurface Weight": I("subsurface_weight"),
    "Subsurface Radius": I("subsurface_radius_scale"),
    "Subsurface Scale": I("subsurface_radius"),
    "Subsurface Anisotropy": I("subsurface_scatter_anisotropy"),
    "Sheen Weight": I("fuzz_weight"),
    "Sheen Tint": I("fuzz_color"),
    "Sheen Roughness": I("fuzz_roughness"),
    "Coat Weight": I("coat_weight"),
    "Coat Tint": I("coat_color"),
    "Coat Roughness": I("coat_roughness"),
    "Coat IOR": I("coat_ior"),
    "Coat Normal": I("geometry_coat_normal"),
    # Blender's thin film has no weight: it is on (thickness in nm) when thin_film_weight >= 0.5.
    "Thin Film Thickness": select(lt(I("thin_film_weight"), 0.5), 0.0, 1000.0 * I("thin_film_thickness")),
    "Thin Film IOR": I("thin_film_ior"),
    "Emission Color": I("emission_color"),
    "Emission Strength": I("emission_luminance"),
    "Alpha": I("geometry_opacity"),
    "Normal": I("geometry_normal"),
    "Tangent": I("geometry_tangent"),
    # Blender 5.3's Principled took these from OpenPBR, names and meaning (older Blenders leave them out).
    "Thin Wall": I("geometry_thin_walled"),
    "Transmission Dispersion Scale": I("transmission_dispersion_scale"),
    "Transmission Dispersion Abbe Number": I("transmission_dispersion_abbe_number"),
}


def _op_inverse(p: Mapping[str, Num]) -> dict[str, Num]:
    # One colour for every lobe, so the graph's base albedo estimate is base_color times this scale; the coat's
    # darkening (coat_darkening left at its default, 1) is undone per channel.
    albedo_scale = 1.0 - p["Metallic"] + p["Metallic"] * 2.0 * p["Specular IOR Level"]
    bc = tuple(openpbr_undarkened(c, p["Coat IOR"], p["Coat Weight"], albedo_scale) for c in _rgb(p["Base Color"]))
    r_eff, aniso = blender_roughness_to_openpbr(p["Roughness"], p["Anisotropic"])
    return {
        "base_weight": 1.0, "base_color": bc, "base_metalness": p["Metallic"],
        "base_diffuse_roughness": p["Diffuse Roughness"],
        "specular_roughness": openpbr_coat_unroughening(r_eff, p["Coat Roughness"], p["Coat Weight"]),
        "specular_roughness_anisotropy": aniso,
        "specular_ior": openpbr_specular_ior(p["IOR"], p["Coat IOR"], p["Coat Weight"]),
        "specular_weight": 2.0 * p["Specular IOR Level"], "specular_color": _rgb(p["Specular Tint"]),
        "transmission_weight": p["Transmission Weight"],
        "transmission_color": tuple(math.sqrt(max(c, 0.0)) for c in bc),  # squared by _lobe_color
        "subsurface_weight": p["Subsurface Weight"], "subsurface_color": bc,
        "subsurface_radius_scale": _rgb(p["Subsurface Radius"]), "subsurface_radius": p["Subsurface Scale"],
        "subsurface_scatter_anisotropy": p["Subsurface Anisotropy"],
        "fuzz_weight": p["Sheen Weight"], "fuzz_color": _rgb(p["Sheen Tint"]), "fuzz_roughness": p["Sheen Roughness"],
        "coat_weight": p["Coat Weight"], "coat_color": _rgb(p["Coat Tint"]), "coat_roughness": p["Coat Roughness"],
        "coat_ior": p["Coat IOR"],
        "thin_film_weight": 1.0 if p["Thin Film Thickness"] > 0.0 else 0.0,
        "thin_film_thickness": p["Thin Film Thickness"] / 1000.0, "thin_film_ior": p["Thin Film IOR"],
        "emission_luminance": p["Emission Strength"], "emission_color": _rgb(p["Emission Color"]),
        "geometry_opacity": p["Alpha"],
        # Blender 5.3's sockets: absent before, where OpenPBR's defaults stand in.
        "geometry_thin_walled": bool(p.get("Thin Wall", False)),
        "transmission_dispersion_scale": p.get("Transmission Dispersion Scale", 0.0),
        "transmission_dispersion_abbe_number": p.get("Transmission Dispersion Abbe Number", 20.0),
    }


# gltf_pbr (glTF 2.0 metallic-roughness + KHR extensions; bxdf/gltf_pbr.mtlx) ---------------------------------
_gl_sheen_max = max3(I("sheen_color"))
_GL_TARGETS = {
    # The graph's transmission is tinted by base_color (squared for Principled: see _lobe_color).
    "Base Color": _lobe_color(I("base_color"), I("base_color"), 0.0, I("base_color"), I("transmission"),
                              I("base_color"), I("metallic")),
    "Metallic": I("metallic"),
    "Roughness": I("roughness"),
    "IOR": I("ior"),
    "Specular IOR Level": 0.5 * I("specular"),
    "Specular Tint": I("specular_color"),
    "Transmission Weight": I("transmission"),
    # alpha_mode OPAQUE (0) ignores alpha, MASK (1) cuts at alpha_cutoff, BLEND (2) uses it.
    "Alpha": select(lt(I("alpha_mode"), 0.5), 1.0,
                    select(lt(I("alpha_mode"), 1.5), 1.0 - lt(I("alpha"), I("alpha_cutoff")), I("alpha"))),
    # The graph splits sheen_color into intensity (its max) and a normalised colour, roughness squared.
    "Sheen Weight": _gl_sheen_max,
    "Sheen Tint": I("sheen_color") / _gl_sheen_max,
    "Sheen Roughness": I("sheen_roughness") * I("sheen_roughness"),
    "Coat Weight": I("clearcoat"),
    "Coat Roughness": I("clearcoat_roughness"),
    "Coat IOR": E(1.5),
    "Coat Normal": I("clearcoat_normal"),
    "Thin Film Thickness": select(lt(I("iridescence"), 0.5), 0.0, I("iridescence_thickness")),
    "Thin Film IOR": I("iridescence_ior"),
    "Emission Color": I("emissive"),
    "Emission Strength": I("emissive_strength"),
    "Normal": I("normal"),
    "Tangent": I("tangent"),
}


def _gl_inverse(p: Mapping[str, Num]) -> dict[str, Num]:
    tint = _rgb(p["Sheen Tint"])
    squared = (1.0 - p["Metallic"]) * p["Transmission Weight"]  # how much of Base Color is base_color²
    return {
        "base_color": tuple(_root_of_squared_tint(c, squared) for c in _rgb(p["Base Color"])),
        "metallic": p["Metallic"], "roughness": p["Roughness"],
        "ior": p["IOR"], "specular": 2.0 * p["Specular IOR Level"], "specular_color": _rgb(p["Specular Tint"]),
        "transmission": p["Transmission Weight"],
        "alpha_mode": 2 if p["Alpha"] < 1.0 else 0, "alpha": p["Alpha"], "alpha_cutoff": 0.5,
        "sheen_color": tuple(p["Sheen Weight"] * c for c in tint), "sheen_roughness": math.sqrt(p["Sheen Roughness"]),
        "clearcoat": p["Coat Weight"], "clearcoat_roughness": p["Coat Roughness"],
        "iridescence": 1.0 if p["Thin Film Thickness"] > 0.0 else 0.0,
        "iridescence_thickness": p["Thin Film Thickness"], "iridescence_ior": p["Thin Film IOR"],
        "emissive": _rgb(p["Emission Color"]), "emissive_strength": p["Emission Strength"],
    }


# UsdPreviewSurface (USD Preview Surface 2.6; bxdf/usd_preview_surface.mtlx) ------------------------------------
_usd_spec = gt(I("useSpecularWorkflow"), 0.5)
_usd_smax = max3(I("specularColor"))
_usd_cut = 1.0 - lt(I("opacity"), I("opacityThreshold"))  # ifgreatereq(opacity, threshold, 1, 0)
# Without a threshold, opacity < 1 is refraction in this graph: mix(diffuse, dielectric T of tint 1, opacity).
_usd_transmission = 1.0 - select(gt(I("opacityThreshold"), 0.0), 1.0, I("opacity"))
_USD_TARGETS = {
    # Principled tints its transmission by Base Color, the graph's dielectric T is white: Base Color goes from
    # diffuseColor (opaque) to white (fully transmissive), exact at both ends (the corpus's glass: a black
    # diffuseColor rendered a black sphere, mean 0.023 against MaterialX's 0.138) and a blend between.
    "Base Color": lerp(I("diffuseColor"), (1.0, 1.0, 1.0), _usd_transmission),
    "Metallic": I("metallic") * (1.0 - _usd_spec),
    # Specular workflow: F0 = specularColor, F90 = 1. Principled's F0 = F0(ior)·2·level·tint: the scalar part
    # carries max(specularColor), the tint its normalised colour.
    "Specular IOR Level": lerp(0.5, 0.5 * _usd_smax / ior_to_f0(I("ior")), _usd_spec),
    "Specular Tint": lerp((1.0, 1.0, 1.0), I("specularColor") / _usd_smax, _usd_spec),
    "Roughness": I("roughness"),
    "IOR": I("ior"),
    "Coat Weight": I("clearcoat"),
    "Coat Roughness": I("clearcoatRoughness"),
    "Coat IOR": I("ior"),  # the graph's coat F0 comes from ior
    "Emission Color": I("emissiveColor"),
    "Emission Strength": E(1.0),
    "Transmission Weight": _usd_transmission,
    # opacityMode presence (1) also removes the surface where opacity is exactly 0.
    "Alpha": _usd_cut * (1.0 - gt(I("opacityMode"), 0.5) * (1.0 - gt(I("opacity"), 0.0))),
    "Normal": op("normalmap", 0.5 * I("normal") + 0.5),  # tangent-space normal in [-1, 1]
}


def _usd_inverse(p: Mapping[str, Num]) -> dict[str, Num]:
    plain = abs(p["Specular IOR Level"] - 0.5) < 1e-9 and all(abs(c - 1.0) < 1e-9 for c in _rgb(p["Specular Tint"]))
    f0 = ior_to_f0(p["IOR"]) * 2.0 * p["Specular IOR Level"]
    clear = p["Transmission Weight"]  # Base Color = lerp(diffuseColor, white, clear); fully clear: no diffuse left
    diffuse = _rgb(p["Base Color"]) if clear >= 1.0 - 1e-6 else tuple(
        (c - clear) / (1.0 - clear) for c in _rgb(p["Base Color"]))
    return {
        "diffuseColor": diffuse, "metallic": p["Metallic"], "roughness": p["Roughness"],
        "ior": p["IOR"], "useSpecularWorkflow": 0 if plain else 1,
        "specularColor": tuple(f0 * c for c in _rgb(p["Specular Tint"])),
        "clearcoat": p["Coat Weight"], "clearcoatRoughness": p["Coat Roughness"],
        "emissiveColor": tuple(p["Emission Strength"] * c for c in _rgb(p["Emission Color"])),
        "opacity": 1.0 - p["Transmission Weight"], "opacityThreshold": 0.0, "opacityMode": 0,
    }


# disney_principled (Burley 2012, as MaterialX's bxdf/disney_principled.mtlx builds it) ------------------------
_DP_TARGETS = {
    "Base Color": I("baseColor"),
    "Metallic": I("metallic"),
    "Roughness": I("roughness"),
    "Diffuse Roughness": I("roughness"),
    "Anisotropic": mx_anisotropy_to_blender(I("anisotropic")),
    "IOR": I("ior"),
    # The graph's dielectric lobe has weight 0.08·specular: F0 = 0.08·specular = F0(ior)·2·level.
    "Specular IOR Level": 0.04 * I("specular") / ior_to_f0(I("ior")),
    "Specular Tint": lerp((1.0, 1.0, 1.0), I("baseColor"), I("specularTint")),
    "Sheen Weight": I("sheen"),
    "Sheen Tint": lerp((1.0, 1.0, 1.0), I("baseColor"), I("sheenTint")),
    "Sheen Roughness": E(0.3),  # sheen_bsdf's default: the graph sets none
    # Coat: weight 0.04·clearcoat over F = 1, i.e. F0 0.04 = Principled coat IOR 1.5; alpha = (1 - gloss)².
    "Coat Weight": I("clearcoat"),
    "Coat IOR": E(1.5),
    "Coat Roughness": clamp(1.0 - I("clearcoatGloss")),
    "Transmission Weight": I("specTrans"),
    "Subsurface Weight": I("subsurface"),
    "Subsurface Radius": I("subsurfaceDistance"),
    "Subsurface Scale": E(1.0),
}


def _dp_inverse(p: Mapping[str, Num]) -> dict[str, Num]:
    bc = _rgb(p["Base Color"])

    def tint_amount(tint: tuple[float, ...]) -> float:
        # tint = 1 + (bc - 1)·t: least squares over the channels where bc differs from white
        num = sum((t - 1.0) * (b - 1.0) for t, b in zip(tint, bc, strict=True))
        den = sum((b - 1.0) ** 2 for b in bc)
        return num / den if den > 1e-12 else 0.0

    return {
        "baseColor": bc, "metallic": p["Metallic"], "roughness": p["Roughness"],
        "anisotropic": blender_anisotropy_to_mx(p["Anisotropic"]), "ior": p["IOR"],
        "specular": p["Specular IOR Level"] * ior_to_f0(p["IOR"]) / 0.04,
        "specularTint": tint_amount(_rgb(p["Specular Tint"])),
        "sheen": p["Sheen Weight"], "sheenTint": tint_amount(_rgb(p["Sheen Tint"])),
        "clearcoat": p["Coat Weight"], "clearcoatGloss": 1.0 - p["Coat Roughness"],
        "specTrans": p["Transmission Weight"], "subsurface": p["Subsurface Weight"],
        "subsurfaceDistance": _rgb(p["Subsurface Radius"]),
    }


_COMMON = ("lobe models differ (MaterialX albedo-scaled layering vs Cycles' multi-scatter GGX and layering)",
           "one Base Color is shared by the diffuse, subsurface, transmission and metal lobes (blended by their "
           "weights: exact when each is 0 or 1)")
MODELS: dict[str, SurfaceModel] = {
    "standard_surface": SurfaceModel(
        "standard_surface", _SS_TARGETS, _ss_inverse,
        dropped={"transmission_depth": "no interior volume on a Principled BSDF",
                 "transmission_scatter": "no interior volume", "transmission_scatter_anisotropy": "no interior volume",
                 "transmission_dispersion": "no dispersion in Principled",
                 "coat_anisotropy": "Principled's coat is isotropic", "coat_rotation": "isotropic coat"},
        approximations=(*_COMMON, "specular weight scales F0 only (Specular IOR Level = specular/2)",
                        "specular_color tints F0 (and is the metal's F82 tint), not the whole lobe",
                        "Conty-Kulla sheen shown with Blender's microfiber sheen",
                        "coat_color uses Cycles' view-dependent Beer tint",
                        "diffuse_roughness converted from classic Oren-Nayar to Fujii/EON sigma (B/A ratio)",
                        "transmission_extra_roughness folds into the one Roughness by transmission"),
        source="Autodesk Standard Surface 1.0.1; MaterialX bxdf/standard_surface.mtlx"),
    "open_pbr_surface": SurfaceModel(
        "open_pbr_surface", _OP_TARGETS, _op_inverse,
        dropped={"transmission_depth": "no interior volume", "transmission_scatter": "no interior volume",
                 "transmission_scatter_anisotropy": "no interior volume",
                 "coat_roughness_anisotropy": "isotropic coat",
                 "geometry_coat_tangent": "isotropic coat"},
        approximations=(*_COMMON, "thin film is on or off (thin_film_weight >= 0.5)",
                        "metal F82 tint is specular_color (not times specular_weight)",
                        "the coat's darkening of the base is applied through Base Color (the graph also darkens "
                        "the base's specular reflection)", "anisotropy exact up to 0.9"),
        source="OpenPBR Surface 1.1; MaterialX bxdf/open_pbr_surface.mtlx"),
    "gltf_pbr": SurfaceModel(
        "gltf_pbr", _GL_TARGETS, _gl_inverse,
        dropped={"occlusion": "ambient occlusion is computed by the renderer",
                 "thickness": "no interior volume", "attenuation_distance": "no interior volume",
                 "attenuation_color": "no interior volume"},
        approximations=(*_COMMON, "dielectric F90 is 1 (the graph scales it by specular)",
                        "iridescence is on or off (>= 0.5)", "Charlie sheen shown with microfiber sheen"),
        source="glTF 2.0 + KHR_materials_*; MaterialX bxdf/gltf_pbr.mtlx"),
    "UsdPreviewSurface": SurfaceModel(
        "UsdPreviewSurface", _USD_TARGETS, _usd_inverse,
        dropped={"displacement": "displacement belongs on the material output", "occlusion": "renderer-computed"},
        approximations=(*_COMMON, "metalness-workflow metal uses plain Schlick (the graph's artistic_ior edge = "
                                  "diffuseColor)", "specular-workflow colour is exact at 0 and 90 degrees"),
        source="USD Preview Surface 2.6; MaterialX bxdf/usd_preview_surface.mtlx"),
    "disney_principled": SurfaceModel(
        "disney_principled", _DP_TARGETS, _dp_inverse,
        approximations=(*_COMMON, "Burley diffuse shown as Oren-Nayar with the same roughness",
                        "specular and coat match the graph's reflectance at normal incidence",
                        "transmission uses Roughness (the graph's is 0)"),
        source="Burley 2012 Disney BRDF; MaterialX bxdf/disney_principled.mtlx"),
}


def to_principled(category: str, values: Mapping[str, InputValue | None]) -> dict[str, Num]:
    """Principled BSDF socket values for a surface model's input values (pass every input: defaults too).
    Sockets whose inputs have no value (normals) or that need geometry are left out."""
    out: dict[str, Num] = {}
    for socket, expr in MODELS[category].targets.items():
        value = evaluate(expr, values)
        if value is not None:
            out[socket] = value
    return out


def from_principled(category: str, principled: Mapping[str, Num]) -> dict[str, Num]:
    """The model's input values that give these Principled values back (for export). Not every Principled
    material is reachable from every model: see each model's inverse for the domain where
    to_principled(from_principled(p)) == p."""
    return MODELS[category].inverse(principled)
