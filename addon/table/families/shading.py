"""Shading: materials, surface shaders, BSDF/EDF/VDF closures, displacement, lights.

Decisions (each Entry's doc repeats its own):
- Materials are Material Output nodes (the plan marks them kind "output").
- The big surface models (standard_surface, open_pbr_surface, gltf_pbr, UsdPreviewSurface, disney_principled)
  have nodegraph implementations in the data library, but map DIRECTLY to a Principled BSDF, because that is
  what artists expect: the conversions live in ``surfaces.py`` and compile to math nodes in the recipe group.
- pbrlib closures map to the nearest Cycles closure. MaterialX ``weight`` becomes a Mix Shader whose other
  input is empty (that scales a closure exactly; the factor is clamped to [0, 1], MaterialX's UI range).
  ``scatter_mode`` (a string, so not a socket) picks one of three branches built into the recipe group: the
  build hook swaps an instance to a variant of the group wired to its branch.
- ``layer`` has no Blender equivalent: Add Shader (top + base) is its first-order approximation: MaterialX
  scales the base by the top's albedo complement, 1 - albedo(top); adding keeps both lobes visible and
  overestimates the base by albedo(top) (a few % for a dielectric coat; wrong for an opaque top). A VDF base
  (the interior medium) is kept on the Add Shader, where Cycles ignores volume closures in a surface.
- Lights: point_light, directional_light, spot_light and pbrlib's ``light`` (an EDF, intensity and exposure, which
  the renderer places: a point at the origin) become Blender light objects, not nodes (the import's imp/lights.py;
  their entries here have no recipe, which a light inside a definition's graph still meets).
- Lama* nodes, glossiness_anisotropy and open_pbr_anisotropy expand from their nodegraphs (no entry here);
  add/multiply/mix closures belong to the math family, convert to the colour family.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ....mtlx_core.model import NodeDef
from ....mtlx_core.values import Value
from .. import surfaces as sf
from ..recipe import Entry, PropValue, Recipe, SocketRef, port_types, register, single
from ..recipe_builder import RecipeBuilder, input_default
from ..surfaces import E, Expr, ExprLike, I, clamp, gt, lerp, lt, op, select
from .shading_utils import utility_entries

HOOK = "mtlx_shading"  # per-instance scatter_mode variants (addon/imp/hooks.py)
# Principled BSDF socket identifier -> feed kind ("c" colour, "v" vector, "f" float).
PRINCIPLED_KINDS = {"Base Color": "c", "Specular Tint": "c", "Coat Tint": "c", "Sheen Tint": "c",
                    "Emission Color": "c", "Subsurface Radius": "v", "Normal": "v", "Tangent": "v",
                    "Coat Normal": "v"}


def _native(bl_idname: str, inputs: Mapping[str, tuple[str, str]], outputs: Mapping[str, str],
            props: Mapping[str, PropValue] | None = None, fixed: Mapping[str, Value] | None = None, exact: bool = True,
            note: str = "") -> Callable[[NodeDef], Recipe | None]:
    """A one-node recipe whose unset inputs take the nodedef's defaults (a Blender node has its own)."""

    def recipe(nd: NodeDef) -> Recipe | None:
        ins, _ = port_types(nd)
        if any(name not in ins for name in inputs):
            return None
        defaults = dict(fixed or {})
        for name, (ident, kind) in inputs.items():
            value = input_default(nd, name, kind)
            if value is not None:
                defaults[ident] = value
        return single(bl_idname, {k: v[0] for k, v in inputs.items()}, outputs, props=props or {},
                      defaults=defaults, exact=exact, note=note)

    return recipe


def _weighted(b: RecipeBuilder, shader: SocketRef) -> SocketRef:
    """MaterialX weight: a Mix Shader between nothing and the closure."""
    key = b.node("ShaderNodeMixShader", key="weight")
    b.feed(I("weight"), key, "Fac", "f")
    b.link(shader, (key, "Shader_001"))
    return (key, "Shader")


def _closure(build: Callable[[RecipeBuilder], SocketRef], exact: bool = False, note: str = "",
             weighted: bool = True) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        b = RecipeBuilder(nd, input_defaults=False)
        out = build(b)
        if weighted:
            out = _weighted(b, out)
        return b.recipe({nd.outputs()[0].name: out}, exact=exact, note=note, hook=HOOK)

    return recipe


def _feed_all(b: RecipeBuilder, key: str, feeds: Mapping[str, tuple[ExprLike, str]]) -> None:
    for socket, (expr, kind) in feeds.items():
        b.feed(expr, key, socket, kind)


# The closures a Blender node takes input for input: category -> (node type, its properties, MaterialX input ->
# Blender socket). The import recipes below feed these sockets so, and the export (table/reverse_shaders.py)
# reads the same sockets back into the same inputs: one table, both directions.
DIRECT_CLOSURES: dict[str, tuple[str, dict[str, PropValue], dict[str, str]]] = {
    "oren_nayar_diffuse_bsdf": ("ShaderNodeBsdfDiffuse", {}, {"color": "Color", "normal": "Normal"}),
    "translucent_bsdf": ("ShaderNodeBsdfTranslucent", {}, {"color": "Color", "normal": "Normal"}),
    "sheen_bsdf": ("ShaderNodeBsdfSheen", {"distribution": "MICROFIBER"},
                   {"color": "Color", "roughness": "Roughness", "normal": "Normal"}),
    "subsurface_bsdf": ("ShaderNodeSubsurfaceScattering", {"falloff": "RANDOM_WALK"},
                        {"color": "Color", "radius": "Radius", "anisotropy": "Anisotropy", "normal": "Normal"}),
    "uniform_edf": ("ShaderNodeEmission", {}, {"color": "Color"}),
}
_KIND_OF_INPUT = {"color": "c", "normal": "v", "radius": "v"}


def _direct(b: RecipeBuilder, category: str, defaults: Mapping[str, Value] | None = None) -> str:
    """The node of a DIRECT_CLOSURES entry, fed its inputs as they are."""
    bl_idname, props, sockets = DIRECT_CLOSURES[category]
    key = b.node(bl_idname, dict(props), dict(defaults or {}), key="bsdf")
    _feed_all(b, key, {socket: (I(name), _KIND_OF_INPUT.get(name, "f")) for name, socket in sockets.items()})
    return key


def tangent_or_default(tangent: ExprLike) -> Expr:
    """An unconnected tangent input arrives in a group as (0, 0, 0), which makes Cycles' anisotropic closures
    black; Blender's own default tangent (Geometry > Tangent) stands in for it, as for an unlinked socket."""
    return select(gt(op("length", tangent), 0.5), tangent, op("geo_tangent"))


def _microfacet_feeds(alpha: ExprLike) -> dict[str, tuple[ExprLike, str]]:
    rough, aniso, rotation = sf.alpha_to_blender(E(alpha))
    return {"Roughness": (rough, "f"), "Anisotropic": (aniso, "f"), "Anisotropic Rotation": (rotation, "f"),
            "Normal": (I("normal"), "v"), "Tangent": (tangent_or_default(I("tangent")), "v")}


# -- BSDFs ----------------------------------------------------------------------------------------------------
def _oren_nayar(b: RecipeBuilder) -> SocketRef:
    key = _direct(b, "oren_nayar_diffuse_bsdf")
    # Blender's roughness is the Fujii/EON sigma: MaterialX's with energy_compensation; else converted.
    rough = lerp(sf.oren_nayar_classic_to_fon(I("roughness")), I("roughness"), I("energy_compensation"))
    b.feed(rough, key, "Roughness", "f")
    return (key, "BSDF")


def _burley(b: RecipeBuilder) -> SocketRef:
    key = b.node("ShaderNodeBsdfDiffuse", key="bsdf")
    _feed_all(b, key, {"Color": (I("color"), "c"), "Roughness": (I("roughness"), "f"), "Normal": (I("normal"), "v")})
    return (key, "BSDF")


def _translucent(b: RecipeBuilder) -> SocketRef:
    return (_direct(b, "translucent_bsdf"), "BSDF")


def _transmission_branches(b: RecipeBuilder, color: ExprLike, ior: ExprLike, thin_film: bool) -> None:
    """T: Refraction BSDF (no Fresnel); RT: Glass BSDF. Both isotropic: roughness is the alpha mean."""
    rough = sf.alpha_to_blender(I("roughness"))[0]
    common = {"Color": (color, "c"), "Roughness": (rough, "f"), "IOR": (ior, "f"), "Normal": (I("normal"), "v")}
    _feed_all(b, b.node("ShaderNodeBsdfRefraction", {"distribution": "GGX"}, key="T"), common)
    glass = b.node("ShaderNodeBsdfGlass", {"distribution": "MULTI_GGX"}, key="RT")
    _feed_all(b, glass, common)
    if thin_film:
        _feed_all(b, glass, {"Thin Film Thickness": (I("thinfilm_thickness"), "f"),
                             "Thin Film IOR": (I("thinfilm_ior"), "f")})


def _dielectric(b: RecipeBuilder) -> SocketRef:
    # R: a Principled BSDF with a black base is exactly a GGX dielectric specular layer with real Fresnel.
    key = b.node("ShaderNodeBsdfPrincipled", {"distribution": "MULTI_GGX"}, {"Base Color": (0.0, 0.0, 0.0, 1.0)},
                 key="R")
    _feed_all(b, key, {**_microfacet_feeds(I("roughness")), "IOR": (I("ior"), "f"),
                       "Specular Tint": (I("tint"), "c"), "Thin Film Thickness": (I("thinfilm_thickness"), "f"),
                       "Thin Film IOR": (I("thinfilm_ior"), "f")})
    _transmission_branches(b, I("tint"), I("ior"), thin_film=True)
    return (key, "BSDF")


def _metallic(b: RecipeBuilder, key: str, fresnel_type: str, colours: Mapping[str, tuple[ExprLike, str]]) -> str:
    """A Metallic BSDF (multiscatter GGX) fed MaterialX's microfacet, colour and thin-film inputs."""
    node = b.node("ShaderNodeBsdfMetallic", {"fresnel_type": fresnel_type, "distribution": "MULTI_GGX"}, key=key)
    feeds = _microfacet_feeds(I("roughness"))
    feeds["Rotation"] = feeds.pop("Anisotropic Rotation")  # the Metallic BSDF's names for them
    feeds["Anisotropy"] = feeds.pop("Anisotropic")
    _feed_all(b, node, {**feeds, **colours, "Thin Film Thickness": (I("thinfilm_thickness"), "f"),
                        "Thin Film IOR": (I("thinfilm_ior"), "f")})
    return node


def _conductor(b: RecipeBuilder) -> SocketRef:
    key = _metallic(b, "bsdf", "PHYSICAL_CONDUCTOR", {"IOR": (I("ior"), "v"), "Extinction": (I("extinction"), "v")})
    return (key, "BSDF")


def _constant_fresnel() -> Expr:
    """1 where generalized Schlick's Fresnel is the constant color0 (color90 = color0, color82 tint 1, no thin
    film): that is exactly a Glossy BSDF of colour color0 (and what the export writes for one), else 0."""
    d90, d82 = I("color90") - I("color0"), I("color82") - 1.0
    return lt(op("dot", d90, d90) + op("dot", d82, d82) + op("abs", I("thinfilm_thickness")), 1e-12)


def _schlick(b: RecipeBuilder) -> SocketRef:
    # R: Metallic BSDF in F82-tint mode is MaterialX's generalized Schlick with color90 = 1, exponent 5; a
    # constant Fresnel is a Glossy BSDF, which a Mix Shader picks (factor exactly 0 or 1).
    metal = _metallic(b, "R_metal", "F82", {"Base Color": (I("color0"), "c"), "Edge Tint": (I("color82"), "c")})
    glossy = b.node("ShaderNodeBsdfAnisotropic", {"distribution": "MULTI_GGX"}, key="R_glossy")
    feeds = _microfacet_feeds(I("roughness"))
    feeds["Rotation"], feeds["Anisotropy"] = feeds.pop("Anisotropic Rotation"), feeds.pop("Anisotropic")
    _feed_all(b, glossy, {**feeds, "Color": (I("color0"), "c")})
    key = b.node("ShaderNodeMixShader", key="R")
    b.feed(_constant_fresnel(), key, "Fac", "f")
    b.link((metal, "BSDF"), (key, "Shader"))
    b.link((glossy, "BSDF"), (key, "Shader_001"))
    # Transmission: MaterialX refracts with the IOR of the mean F0, untinted.
    root = op("sqrt", clamp(op("dot", I("color0"), (1 / 3, 1 / 3, 1 / 3)), 0.0, 0.9999))
    _transmission_branches(b, (1.0, 1.0, 1.0), (1.0 + root) / (1.0 - root), thin_film=False)
    return (key, "Shader")


def _subsurface(b: RecipeBuilder) -> SocketRef:
    return (_direct(b, "subsurface_bsdf", {"Scale": 1.0}), "BSSRDF")


def _sheen(b: RecipeBuilder) -> SocketRef:
    return (_direct(b, "sheen_bsdf"), "BSDF")


def _hair(b: RecipeBuilder) -> SocketRef:
    key = b.node("ShaderNodeBsdfHairPrincipled", {"model": "CHIANG", "parametrization": "ABSORPTION"},
                 {"Random Roughness": 0.0, "Coat": 0.0}, key="bsdf")
    _feed_all(b, key, {"Absorption Coefficient": (I("absorption_coefficient"), "v"), "IOR": (I("ior"), "f"),
                       "Offset": (sf.cuticle_angle_to_offset(I("cuticle_angle")), "f"),
                       "Roughness": (sf.chiang_variance_to_blender(op("x", I("roughness_R"))), "f"),
                       "Radial Roughness": (sf.chiang_scale_to_blender(op("y", I("roughness_R"))), "f")})
    return (key, "BSDF")


# -- EDFs -----------------------------------------------------------------------------------------------------
def _view_cosine() -> Expr:
    """cos(angle between the normal input, or the shading normal when unconnected, and the view direction)."""
    n = select(gt(op("length", I("normal")), 0.5), I("normal"), op("geo_normal"))
    return op("dot", n, op("geo_incoming"))


def _conical(b: RecipeBuilder) -> SocketRef:
    theta = op("degrees", op("acos", _view_cosine()))
    inner, outer = I("inner_angle"), I("outer_angle")
    hard = 1.0 - gt(theta, inner)  # outer <= inner: no falloff
    t = clamp((theta - inner) / (outer - inner))
    soft = 1.0 - t * t * (3.0 - 2.0 * t)
    key = b.node("ShaderNodeEmission", defaults={"Strength": 1.0}, key="edf")
    b.feed(I("color") * select(gt(outer, inner), soft, hard), key, "Color", "c")
    return (key, "Emission")


def _schlick_edf(b: RecipeBuilder) -> SocketRef:
    factor = I("color0") + (I("color90") - I("color0")) * (1.0 - _view_cosine()) ** I("exponent")
    key = b.node("ShaderNodeMixShader", key="edf")
    b.feed(op("dot", factor, (1 / 3, 1 / 3, 1 / 3)), key, "Fac", "f")
    b.feed(I("base"), key, "Shader_001", "s")
    return (key, "Shader")


# -- surface shaders ---------------------------------------------------------------------------------------------
def _principled(model: sf.SurfaceModel) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        if list(outs.values()) != ["surfaceshader"]:
            return None
        b = RecipeBuilder(nd, input_defaults=False)
        b.node("ShaderNodeBsdfPrincipled", {"distribution": "MULTI_GGX", "subsurface_method": "RANDOM_WALK"},
               key="bsdf")
        for socket, expr in model.targets.items():
            if sf.expr_inputs(expr) <= set(ins):
                expr = tangent_or_default(expr) if socket == "Tangent" else expr
                b.feed(expr, "bsdf", socket, PRINCIPLED_KINDS.get(socket, "f"))
        return b.recipe({"out": ("bsdf", "BSDF")}, exact=False, note=model.note, hook=HOOK)

    return recipe


def _cutout(b: RecipeBuilder, shader: SocketRef) -> SocketRef:
    """MaterialX opacity is cutout: mix with a clear Transparent BSDF (Mix Shader clamps, as MaterialX does)."""
    hole = b.node("ShaderNodeBsdfTransparent", defaults={"Color": (1.0, 1.0, 1.0, 1.0)}, key="hole")
    key = b.node("ShaderNodeMixShader", key="cutout")
    b.link((hole, "BSDF"), (key, "Shader"))
    b.link(shader, (key, "Shader_001"))
    return (key, "Shader")


def _surface(b: RecipeBuilder) -> SocketRef:
    add = b.node("ShaderNodeAddShader", key="add")
    b.feed(I("bsdf"), add, "Shader", "s")
    b.feed(I("edf"), add, "Shader_001", "s")
    out = _cutout(b, (add, "Shader"))
    b.feed(I("opacity"), "cutout", "Fac", "f")
    return out


def _unlit(b: RecipeBuilder) -> SocketRef:
    b.node("ShaderNodeEmission", key="emission")
    b.node("ShaderNodeBsdfTransparent", key="transparency")
    add = b.node("ShaderNodeAddShader", key="add")
    b.link(("emission", "Emission"), (add, "Shader"))
    b.link(("transparency", "BSDF"), (add, "Shader_001"))
    out = _cutout(b, (add, "Shader"))
    for (key, socket), expr in sf.UNLIT_TARGETS.items():
        b.feed(expr, key, socket, "f" if socket in ("Strength", "Fac") else "c")
    return out


# -- the table ----------------------------------------------------------------------------------------------------
def _unsupported(reason: str) -> Callable[[NodeDef], None]:
    def recipe(nd: NodeDef) -> None:
        return None

    recipe.__doc__ = reason
    return recipe


def _displacement(nd: NodeDef) -> Recipe | None:
    ins, _ = port_types(nd)
    note = "applies when the material's displacement method is Displacement or Both (Blender defaults to Bump)"
    if ins.get("displacement") == "vector3":
        return _native("ShaderNodeVectorDisplacement", {"displacement": ("Vector", "c"), "scale": ("Scale", "f")},
                       {"out": "Displacement"}, {"space": "TANGENT"}, {"Midlevel": 0.0}, note=note)(nd)
    return _native("ShaderNodeDisplacement", {"displacement": ("Height", "f"), "scale": ("Scale", "f")},
                   {"out": "Displacement"}, {"space": "OBJECT"}, {"Midlevel": 0.0}, note=note)(nd)


def _layer(nd: NodeDef) -> Recipe | None:
    ins, _ = port_types(nd)
    note = ("Add Shader: MaterialX scales the base by 1 - albedo(top); the sum overestimates it by albedo(top)"
            + ("; a VDF base (interior medium) is ignored on a surface: connect it to the material's Volume"
               if ins.get("base") == "VDF" else ""))
    return single("ShaderNodeAddShader", {"top": "Shader", "base": "Shader_001"}, {"out": "Shader"}, exact=False,
                  note=note)


_APPROX_DIFFUSE = "Blender's diffuse is energy-compensated Oren-Nayar (EON)"
_LIGHT_OBJECT = "imported as Blender light objects (imp/lights.py), no node; in a definition's graph: unsupported"


def register_family() -> None:
    entries = [
        Entry("surfacematerial", _native("ShaderNodeOutputMaterial", {"surfaceshader": ("Surface", "s"),
                                                                     "displacementshader": ("Displacement", "v")}, {}),
              doc="Material Output (backsurfaceshader has no socket)"),
        Entry("volumematerial", _native("ShaderNodeOutputMaterial", {"volumeshader": ("Volume", "s")}, {}),
              doc="Material Output, Volume"),
        *(Entry(cat, _principled(model), doc=f"Principled BSDF ({model.source})")
          for cat, model in sf.MODELS.items()),
        Entry("surface", _closure(_surface, exact=True, weighted=False), doc="Add (bsdf + edf), cutout opacity"),
        Entry("surface_unlit", _closure(_unlit, exact=True, weighted=False), doc="Emission + Transparent, cutout"),
        Entry("volume", _native("ShaderNodeAddShader", {"vdf": ("Shader", "s"), "edf": ("Shader_001", "s")},
                                {"out": "Shader"}), doc="Add Shader (Emission in a volume is volume emission)"),
        Entry("displacement", _displacement, doc="Displacement / Vector Displacement (tangent space), midlevel 0"),
        Entry("oren_nayar_diffuse_bsdf", _closure(_oren_nayar, note=_APPROX_DIFFUSE + ": classic sigma (energy_"
                                                                  "compensation=false) converted by its B/A ratio")),
        Entry("burley_diffuse_bsdf", _closure(_burley, note="Burley shown as " + _APPROX_DIFFUSE)),
        Entry("translucent_bsdf", _closure(_translucent, exact=True), doc="Translucent BSDF: same Lambertian "
                                                                          "transmission"),
        Entry("dielectric_bsdf", _closure(_dielectric, note=(
            "R: Principled with black base (tint tints F0 only); T: Refraction BSDF (no 1-F loss); RT: Glass "
            "BSDF; T and RT are isotropic"))),
        Entry("conductor_bsdf", _closure(_conductor, note="Metallic BSDF (physical conductor): energy "
                                                          "compensation differs; anisotropy exact to 0.9")),
        Entry("generalized_schlick_bsdf", _closure(_schlick, note=(
            "R: Metallic BSDF F82 tint, which assumes color90 = 1 and exponent 5 (a constant Fresnel, color90 = "
            "color0: Glossy BSDF, exact); T/RT: Refraction/Glass with the IOR of mean(color0)"))),
        Entry("subsurface_bsdf", _closure(_subsurface, note="random-walk subsurface with radius = mean free path")),
        Entry("sheen_bsdf", _closure(_sheen, note="Blender's microfiber sheen is the 'zeltner' mode; "
                                                  "'conty_kulla' is approximated by it")),
        Entry("chiang_hair_bsdf", _closure(_hair, weighted=False, note=(
            "Principled Hair (Chiang): roughness_R converted back to Blender's roughness; TT/TRT roughness "
            "fixed at 1/4 and 4x; lobe tints ignored"))),
        Entry("uniform_edf", _native("ShaderNodeEmission", {"color": (DIRECT_CLOSURES["uniform_edf"][2]["color"], "c")},
                                     {"out": "Emission"}, fixed={"Strength": 1.0}),
              doc="Emission, strength 1: radiance = color"),
        Entry("conical_edf", _closure(_conical, weighted=False, note="cone by the view angle; the falloff "
                                                                     "between the angles is smoothstep")),
        Entry("measured_edf", _native("ShaderNodeEmission", {"color": ("Color", "c")}, {"out": "Emission"},
                                      fixed={"Strength": 1.0}, exact=False,
                                      note="IES profile ignored (Blender's IES Texture drives lights)")),
        Entry("generalized_schlick_edf", _closure(_schlick_edf, weighted=False, note=(
            "the directional colour factor is reduced to its mean (a closure can't be tinted)"))),
        Entry("absorption_vdf", _native("ShaderNodeVolumeCoefficients",
                                        {"absorption": ("Absorption Coefficients", "v")}, {"out": "Volume"},
                                        fixed={"Scatter Coefficients": (0.0, 0.0, 0.0),
                                               "Emission Coefficients": (0.0, 0.0, 0.0)}),
              doc="Volume Coefficients: the same absorption coefficient"),
        Entry("anisotropic_vdf", _native("ShaderNodeVolumeCoefficients",
                                         {"absorption": ("Absorption Coefficients", "v"),
                                          "scattering": ("Scatter Coefficients", "v"),
                                          "anisotropy": ("Anisotropy", "f")}, {"out": "Volume"},
                                         {"phase": "HENYEY_GREENSTEIN"},
                                         fixed={"Emission Coefficients": (0.0, 0.0, 0.0)}),
              doc="Volume Coefficients, Henyey-Greenstein: same coefficients"),
        Entry("layer", _layer, doc="Add Shader (approximation, see module doc)"),
        *(Entry(cat, _unsupported(_LIGHT_OBJECT), doc=_LIGHT_OBJECT) for cat in
          ("light", "point_light", "directional_light", "spot_light")),
        *utility_entries(),
    ]
    register(*(Entry(e.category, e.recipe, e.doc, "shading", e.tags) for e in entries))


__all__ = ["HOOK", "PRINCIPLED_KINDS", "register_family"]
