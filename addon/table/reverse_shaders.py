"""Blender's shader nodes read backwards: BSDF, EDF and the Add / Mix Shader as pbrlib closures.

A Blender shader socket carries any closure; MaterialX types them: BSDF, EDF, and the surfaceshader a material
takes (``surface`` joins a BSDF and an EDF into one). Each node here is its natural closure, the inverse of the
import entry that maps that closure to it (families/shading.py: DIRECT_CLOSURES for the inputs taken as they
are, surfaces.py for the converted ones), and is wrapped in a ``surface`` only where what reads it wants a
surface shader (the Material Output, a group output, a Mix Shader of surface shaders). So an Add Shader of two
BSDFs is ``add`` of BSDFs, of a BSDF and an Emission ``surface(bsdf, edf)``; a Mix Shader of two BSDFs is
``mix`` of BSDFs, of anything else ``mix`` of surface shaders. MaterialX can't add surface shaders: an Add
Shader reading a Principled BSDF (a whole surface model) is reported as lost.

Telling these apart needs the tree (what feeds a node, what reads it): ``shader_expansion`` gets it when the
export passes give it; without it every closure is wrapped, as a surface shader always fits, and an Add Shader
is lost. Exact (the round trip through our import renders the same) where the docstrings don't say otherwise:
- Diffuse -> oren_nayar_diffuse_bsdf with energy compensation (Blender's EON). Translucent -> translucent_bsdf.
- Sheen (Microfiber) -> sheen_bsdf 'zeltner'; Ashikhmin -> 'conty_kulla' (comes back as Microfiber: warned).
- Subsurface Scattering (Random Walk) -> subsurface_bsdf, radius = Radius x Scale; IOR and Roughness, which
  MaterialX doesn't have, are warned when not Blender's defaults; the other falloffs come back as Random Walk.
- Emission -> uniform_edf (colour x Strength); wrapped, surface_unlit (emission, emission_color) as before.
- Transparent -> surface_unlit with transmission 1 (MaterialX has no transparent BSDF): a surface shader.
- Glass (Multiscatter GGX) -> dielectric_bsdf RT, Refraction (GGX) -> dielectric_bsdf T: tint, ior, roughness
  as the GGX alphas (Roughness², surfaces.blender_to_alpha), thin film.
- Metallic F82 -> generalized_schlick_bsdf (color0 = Base Color, color82 = Edge Tint, color90 1, exponent 5),
  Physical Conductor -> conductor_bsdf (ior, extinction); Multiscatter GGX, anisotropy at rotation 0 or 1/4.
- Glossy -> generalized_schlick_bsdf with color0 = color90 = Color (a constant Fresnel, which is what Glossy
  is); the import reads that form back as a Glossy BSDF (families/shading.py: _constant_fresnel).
- Principled Hair (Chiang) -> chiang_hair_bsdf: absorption as it is, from a colour through
  chiang_hair_absorption_from_color, from melanin through deon_hair_absorption_from_melanin (with Cycles'
  pigment absorptions) plus the Tint's; roughness_R/TT/TRT from Roughness and Radial Roughness as Cycles scales
  them (v/4, 4v), cuticle_angle from Offset. Coat, Random Roughness, Random Color: not exported (warned); the
  Huang model: lost.
- Other microfacet distributions (Beckmann, GGX where the import makes Multiscatter GGX, Ashikhmin-Shirley)
  are written as MaterialX's GGX with a warning.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..exp.records import GNode, GTree, Link
from . import surfaces as sf
from .families.shading import DIRECT_CLOSURES
from .reverse_nodes import Expansion, Feed, Part, linked, part, sock, val, value_of

_BSDF_NODES = frozenset({
    "ShaderNodeBsdfDiffuse", "ShaderNodeBsdfAnisotropic", "ShaderNodeBsdfGlass",
    "ShaderNodeBsdfRefraction", "ShaderNodeBsdfMetallic", "ShaderNodeBsdfSheen", "ShaderNodeBsdfTranslucent",
    "ShaderNodeSubsurfaceScattering", "ShaderNodeBsdfHairPrincipled",
})
_CLOSURES = ("BSDF", "EDF")
SURFACE = "surfaceshader"


# -- closure types over a tree ----------------------------------------------------------------------------------
@dataclass
class Closures:
    """The closure type each shader node of one tree is, and the type it must deliver to what reads it."""

    tree: GTree | None
    by_name: dict[str, GNode] = field(default_factory=dict)
    readers: dict[str, list[tuple[GNode, str]]] = field(default_factory=dict)  # node -> (reader, its input)
    memo: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        nodes = self.tree.nodes if self.tree is not None else []
        self.by_name = {n.name: n for n in nodes}
        for n in nodes:
            for s in n.inputs:
                for src, _ident in s.links[:1]:
                    self.readers.setdefault(src, []).append((n, s.identifier))

    def source(self, node: GNode, ident: str) -> GNode | None:
        """The node feeding an input, through reroutes (None: unlinked, or no tree)."""
        s = node.input(ident)
        link: Link | None = s.links[0] if s is not None and s.links else None
        for _ in range(len(self.by_name) + 1):
            src = self.by_name.get(link[0]) if link else None
            if src is None or src.bl_idname != "NodeReroute":
                return src
            link = src.inputs[0].links[0] if src.inputs and src.inputs[0].links else None
        return None

    def natural(self, node: GNode) -> str:
        """BSDF, EDF, surfaceshader, or "" (an Add Shader MaterialX can't write)."""
        hit = self.memo.get(node.name)
        if hit is None:
            self.memo[node.name] = SURFACE  # a cycle (not valid in Blender either) reads as a surface
            hit = self.memo[node.name] = self._natural(node)
        return hit

    def _natural(self, node: GNode) -> str:
        kind = node.bl_idname
        if kind in _BSDF_NODES:
            return "BSDF"
        if kind == "ShaderNodeEmission":
            return "EDF"
        if kind in ("ShaderNodeAddShader", "ShaderNodeMixShader"):
            if self.tree is None:
                return "" if kind == "ShaderNodeAddShader" else SURFACE
            ins = {self.natural(src) for ident in ("Shader", "Shader_001") if (src := self.source(node, ident))}
            if len(ins) == 1 and next(iter(ins)) in _CLOSURES:
                return next(iter(ins))
            if kind == "ShaderNodeAddShader":
                return SURFACE if ins == set(_CLOSURES) else ""
            return SURFACE
        recorded = _recorded_type(node)
        return recorded if recorded in (*_CLOSURES, "VDF") else SURFACE

    def wants(self, reader: GNode, ident: str, giver: GNode, depth: int = 0) -> set[str]:
        """The types ``reader`` takes from ``giver`` on input ``ident`` (a reroute: what its readers take)."""
        if reader.bl_idname == "NodeReroute":
            if depth > len(self.by_name):
                return {SURFACE}
            return set().union(*(self.wants(r, i, giver, depth + 1) for r, i in self.readers.get(reader.name, [])))
        if reader.bl_idname == "ShaderNodeAddShader":
            return {self.natural(giver)}
        if reader.bl_idname == "ShaderNodeMixShader":
            mixed = self.natural(reader)
            return {mixed if mixed in _CLOSURES else SURFACE}
        return {_recorded_input_type(reader, ident) or SURFACE}

    def delivers(self, node: GNode) -> str:
        """The natural type, unless something reading the node wants a surface shader (always, with no tree)."""
        own = self.natural(node)
        if own not in _CLOSURES:
            return own
        if self.tree is None:
            return SURFACE
        wanted = set().union(*(self.wants(r, ident, node) for r, ident in self.readers.get(node.name, [])))
        return SURFACE if SURFACE in wanted else own


def _recorded_type(node: GNode) -> str:
    """The output type an imported MaterialX node records (mtlx_attrs), or ""."""
    if not node.custom.get("mtlx_category"):
        return ""
    attrs = dict(json.loads(node.custom.get("mtlx_attrs") or "[]"))
    return str(attrs.get("type", ""))


def _recorded_input_type(node: GNode, ident: str) -> str:
    if not node.custom.get("mtlx_category"):
        return ""
    names = {v: k for k, v in (node.custom.get("mtlx_socket_inputs") or {}).items()}
    for _kind, payload in json.loads(node.custom.get("mtlx_children") or "[]"):
        found = dict(payload)
        if found.get("name") == names.get(ident):
            return str(found.get("type", ""))
    return ""


_LAST: list[Closures] = []  # the last tree's types: one export asks for every shader node of a tree in turn


def closures_of(tree: GTree | None) -> Closures:
    """The types of one tree's shader nodes (without a tree, a fresh one: its memo would mix up the names of
    nodes of different trees)."""
    hit = _LAST[0] if _LAST else None
    if tree is not None and hit is not None and hit.tree is tree and len(hit.by_name) == len(tree.nodes):
        return hit
    _LAST[:] = [Closures(tree)]
    return _LAST[0]


# -- building blocks ----------------------------------------------------------------------------------------------
@dataclass
class _Out:
    """Parts being built for one node: the closure, then its surface wrapper when one is wanted."""

    wrap: bool
    parts: list[Part] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def key(self) -> str:
        return "closure" if self.wrap else ""

    def add(self, key: str, nodedef: str, inputs: dict[str, Feed]) -> Feed:
        self.parts.append(Part(key, nodedef, inputs))
        return part(key)

    def finish(self, nodedef: str, inputs: dict[str, Feed], output: str, kind: str = "BSDF") -> Expansion:
        self.parts.append(Part(self.key, nodedef, inputs))
        if self.wrap:
            self.parts.append(Part("", "ND_surface", {kind.lower(): part(self.key)}))
        return Expansion(self.parts, {output: ("", "out")}, self.warnings)


def _direct(category: str) -> dict[str, Feed]:
    """The inputs a DIRECT_CLOSURES entry takes as they are, from the sockets its import feeds."""
    return {name: sock(socket) for name, socket in DIRECT_CLOSURES[category][2].items()}


_DISTRIBUTIONS = {"MULTI_GGX": "Multiscatter GGX", "GGX": "GGX", "BECKMANN": "Beckmann",
                  "ASHIKHMIN_SHIRLEY": "Ashikhmin-Shirley"}


def _distribution(node: GNode, back: str, out: _Out) -> None:
    """Warn where the node's microfacet distribution isn't the one our import makes (``back``)."""
    got = node.props.get("distribution")
    if got is not None and got != back:
        out.warnings.append(f"distribution {_DISTRIBUTIONS.get(got, got)} is written as MaterialX's GGX, which "
                            f"comes back as {_DISTRIBUTIONS[back]}")


def _roughness(node: GNode, out: _Out, aniso: str | None = "Anisotropy", rotation: str | None = "Rotation"
               ) -> Feed:
    """The GGX alphas (vector2) of Blender's Roughness (and anisotropy): surfaces.blender_to_alpha."""
    b = float(value_of(node, aniso, 0.0)) if aniso else 0.0
    turn = float(value_of(node, rotation, 0.0)) if rotation else 0.0
    for ident in (aniso, rotation):
        if ident and linked(node, ident):
            out.warnings.append(f"a linked {ident} has no MaterialX input: its value is exported")
    if rotation and abs(turn) > 1e-6 and abs(turn - 0.25) > 1e-6:
        out.warnings.append(f"Rotation {turn:g} is exported as 0 (MaterialX turns the tangent "
                            "instead, which the export doesn't build)")
        turn = 0.0
    if not linked(node, "Roughness"):
        return val(sf.blender_to_alpha(float(value_of(node, "Roughness", 0.5)), b, turn))
    aspect = math.sqrt(1.0 - sf.BLENDER_ANISO_SCALE * min(max(b, 0.0), 1.0))
    squared = out.add("rough2", "ND_multiply_float", {"in1": sock("Roughness"), "in2": sock("Roughness")})
    pair = out.add("alpha", "ND_convert_float_vector2", {"in": squared})
    if aspect == 1.0:
        return pair
    scale = (aspect, 1.0 / aspect) if abs(turn - 0.25) < 1e-6 else (1.0 / aspect, aspect)
    scaled = out.add("alpha_aniso", "ND_multiply_vector2", {"in1": pair, "in2": val(scale)})
    return out.add("alpha_cap", "ND_min_vector2FA", {"in1": scaled, "in2": val(1.0)})


def _thin_film(node: GNode) -> dict[str, Feed]:
    if node.input("Thin Film Thickness") is None:  # Blender 4.5
        return {}
    return {"thinfilm_thickness": sock("Thin Film Thickness"), "thinfilm_ior": sock("Thin Film IOR")}


# -- the nodes ----------------------------------------------------------------------------------------------------
def _diffuse(node: GNode, out: _Out) -> Expansion:
    return out.finish("ND_oren_nayar_diffuse_bsdf", {**_direct("oren_nayar_diffuse_bsdf"),
                                                     "roughness": sock("Roughness"), "energy_compensation": val(True)},
                      "BSDF")


def _translucent(node: GNode, out: _Out) -> Expansion:
    return out.finish("ND_translucent_bsdf", _direct("translucent_bsdf"), "BSDF")


def _sheen(node: GNode, out: _Out) -> Expansion:
    mode = "zeltner" if node.props.get("distribution", "MICROFIBER") == "MICROFIBER" else "conty_kulla"
    if mode != "zeltner":
        out.warnings.append("Ashikhmin sheen is MaterialX's conty_kulla, which our import shows as "
                            "Microfiber")
    return out.finish("ND_sheen_bsdf", {**_direct("sheen_bsdf"), "mode": val(mode)}, "BSDF")


def _subsurface(node: GNode, out: _Out) -> Expansion:
    falloff = node.props.get("falloff", "RANDOM_WALK")
    if falloff != "RANDOM_WALK":
        out.warnings.append(f"falloff {falloff} comes back as Random Walk")
    for ident, default in (("IOR", 1.4), ("Roughness", 1.0)):
        if linked(node, ident) or abs(float(value_of(node, ident, default)) - default) > 1e-6:
            out.warnings.append(f"subsurface_bsdf has no {ident}: Blender's default comes back")
    inputs = _direct("subsurface_bsdf")
    if linked(node, "Radius") or linked(node, "Scale"):
        scaled = out.add("radius", "ND_multiply_vector3FA", {"in1": sock("Radius"), "in2": sock("Scale")})
        inputs["radius"] = out.add("radius_color", "ND_convert_vector3_color3", {"in": scaled})
    else:
        scale = float(value_of(node, "Scale", 1.0))
        inputs["radius"] = val(tuple(float(c) * scale for c in value_of(node, "Radius", (1.0, 1.0, 1.0))[:3]))
    return out.finish("ND_subsurface_bsdf", inputs, "BSSRDF")


def _glass(node: GNode, out: _Out) -> Expansion:
    glass = node.bl_idname == "ShaderNodeBsdfGlass"
    _distribution(node, "MULTI_GGX" if glass else "GGX", out)
    inputs = {"tint": sock("Color"), "ior": sock("IOR"), "roughness": _roughness(node, out, None, None),
              "scatter_mode": val("RT" if glass else "T"), **(_thin_film(node) if glass else {})}
    if glass and node.input("Anisotropy") is not None and (linked(node, "Anisotropy") or
                                                            float(value_of(node, "Anisotropy", 0.0))):
        out.warnings.append("Glass anisotropy is not exported (our import makes an isotropic Glass)")
    return out.finish("ND_dielectric_bsdf", inputs, "BSDF")


def _metallic(node: GNode, out: _Out) -> Expansion:
    _distribution(node, "MULTI_GGX", out)
    inputs = {"roughness": _roughness(node, out), "normal": sock("Normal"), "tangent": sock("Tangent"),
              **_thin_film(node)}
    if node.props.get("fresnel_type", "F82") == "PHYSICAL_CONDUCTOR":
        for name, ident in (("ior", "IOR"), ("extinction", "Extinction")):  # vector sockets, colour inputs
            inputs[name] = (out.add(name, "ND_convert_vector3_color3", {"in": sock(ident)}) if linked(node, ident)
                            else val(tuple(float(c) for c in value_of(node, ident, (1.0,) * 3)[:3])))
        return out.finish("ND_conductor_bsdf", inputs, "BSDF")
    return out.finish("ND_generalized_schlick_bsdf", {**inputs, "color0": sock("Base Color"),
                                                      "color82": sock("Edge Tint")}, "BSDF")


def _glossy(node: GNode, out: _Out) -> Expansion:
    """A constant Fresnel: color0 = color90 = Color, color82 (a tint of Schlick's value) 1, no thin film."""
    _distribution(node, "MULTI_GGX", out)
    inputs = {"roughness": _roughness(node, out), "normal": sock("Normal"), "tangent": sock("Tangent"),
              "color0": sock("Color"), "color90": sock("Color")}
    return out.finish("ND_generalized_schlick_bsdf", inputs, "BSDF")


# Cycles' absorption of eumelanin and pheomelanin per unit concentration (its melanin parametrization; measured
# equal to the absorption mode with these to 6e-6): MaterialX's deon_hair_absorption_from_melanin takes them as
# the colours exp(-sigma).
CYCLES_MELANIN_SIGMA = ((0.506, 0.841, 1.653), (0.343, 0.733, 1.924))


def _melanin(node: GNode, out: _Out, radial: float) -> Feed:
    """Cycles: sigma = melanin absorption (-ln(1 - Melanin), split by Redness) + the Tint's, as from a colour."""
    if linked(node, "Random Color") or float(value_of(node, "Random Color", 0.0)):
        out.warnings.append("Random Color has no MaterialX input: not exported")
    eu, pheo = (tuple(math.exp(-c) for c in sigma) for sigma in CYCLES_MELANIN_SIGMA)
    melanin = out.add("melanin", "ND_deon_hair_absorption_from_melanin", {
        "melanin_concentration": sock("Melanin"), "melanin_redness": sock("Melanin Redness"),
        "eumelanin_color": val(eu), "pheomelanin_color": val(pheo)})
    if not linked(node, "Tint") and all(float(c) == 1.0 for c in value_of(node, "Tint", (1.0,) * 3)[:3]):
        return melanin  # a white tint absorbs nothing
    tint = out.add("tint", "ND_chiang_hair_absorption_from_color", {"color": sock("Tint"),
                                                                    "azimuthal_roughness": val(radial)})
    return out.add("absorption", "ND_add_vector3", {"in1": melanin, "in2": tint})


def _hair(node: GNode, out: _Out) -> Expansion | None:
    mode = node.props.get("parametrization", "COLOR")
    if node.props.get("model", "CHIANG") != "CHIANG":
        return None  # Huang's elliptical model has no MaterialX closure
    if any(linked(node, s) for s in ("Roughness", "Radial Roughness", "Offset")):
        out.warnings.append("linked hair roughness or offset is exported as its value")
    for ident in ("Coat", "Random Roughness"):
        if linked(node, ident) or float(value_of(node, ident, 0.0)):
            out.warnings.append(f"chiang_hair_bsdf has no {ident}: not exported")
    radial = float(value_of(node, "Radial Roughness", 0.3))
    v, s = sf.blender_hair_to_chiang(float(value_of(node, "Roughness", 0.3)), radial)
    if mode == "ABSORPTION":
        absorption = sock("Absorption Coefficient")
    elif mode == "MELANIN":
        absorption = _melanin(node, out, radial)
    else:
        absorption = out.add("absorption", "ND_chiang_hair_absorption_from_color",
                             {"color": sock("Color"), "azimuthal_roughness": val(radial)})
    inputs = {"absorption_coefficient": absorption, "ior": sock("IOR"),
              "cuticle_angle": val(sf.offset_to_cuticle_angle(float(value_of(node, "Offset", 0.0)))),
              "roughness_R": val((v, s)), "roughness_TT": val((v / 4.0, s)), "roughness_TRT": val((4.0 * v, s))}
    return out.finish("ND_chiang_hair_bsdf", inputs, "BSDF")


def _emission(node: GNode, out: _Out) -> Expansion:
    if out.wrap:  # a surface shader: the one-node form the export always wrote
        return Expansion([Part("", "ND_surface_unlit", {"emission": sock("Strength"),
                                                         "emission_color": sock("Color")})], {"Emission": ("", "out")})
    color = sock("Color")
    if linked(node, "Strength") or float(value_of(node, "Strength", 1.0)) != 1.0:
        color = out.add("radiance", "ND_multiply_color3FA", {"in1": sock("Color"), "in2": sock("Strength")})
    return out.finish("ND_uniform_edf", {**_direct("uniform_edf"), "color": color}, "Emission", "EDF")


def _transparent(node: GNode, out: _Out) -> Expansion:
    return Expansion([Part("", "ND_surface_unlit", {"emission": val(0.0), "transmission": val(1.0),
                                                     "transmission_color": sock("Color")})], {"BSDF": ("", "out")})


def _mix_shader(node: GNode, out: _Out, kind: str) -> Expansion:
    if linked(node, "Fac"):  # Cycles clamps the Mix Shader's factor
        fac = out.add("factor", "ND_clamp_float", {"in": sock("Fac")})
    else:
        fac = val(min(max(float(value_of(node, "Fac", 0.5)), 0.0), 1.0))
    inputs = {"fg": sock("Shader_001"), "bg": sock("Shader"), "mix": fac}
    if kind not in _CLOSURES:
        return Expansion([*out.parts, Part("", "ND_mix_surfaceshader", inputs)], {"Shader": ("", "out")})
    return out.finish(f"ND_mix_{kind.lower()}", inputs, "Shader", kind)


def _add_shader(node: GNode, out: _Out, kind: str, closures: Closures) -> Expansion | None:
    if kind in _CLOSURES:
        return out.finish(f"ND_add_{kind.lower()}", {"in1": sock("Shader"), "in2": sock("Shader_001")}, "Shader", kind)
    if kind != SURFACE:
        return None
    edf = next(i for i in ("Shader", "Shader_001") if (src := closures.source(node, i)) is not None
               and closures.natural(src) == "EDF")
    bsdf = "Shader_001" if edf == "Shader" else "Shader"
    return Expansion([Part("", "ND_surface", {"bsdf": sock(bsdf), "edf": sock(edf)})], {"Shader": ("", "out")})


_NODES: dict[str, Callable[[GNode, _Out], Expansion | None]] = {
    "ShaderNodeBsdfDiffuse": _diffuse, "ShaderNodeBsdfTranslucent": _translucent, "ShaderNodeBsdfSheen": _sheen,
    "ShaderNodeSubsurfaceScattering": _subsurface, "ShaderNodeBsdfGlass": _glass,
    "ShaderNodeBsdfRefraction": _glass, "ShaderNodeBsdfMetallic": _metallic,
    "ShaderNodeBsdfAnisotropic": _glossy,  # the Glossy BSDF
    "ShaderNodeBsdfHairPrincipled": _hair, "ShaderNodeEmission": _emission,
    "ShaderNodeBsdfTransparent": _transparent,
}
SHADER_NODES = frozenset({*_NODES, "ShaderNodeAddShader", "ShaderNodeMixShader"})


def shader_expansion(node: GNode, tree: GTree | None = None) -> Expansion | None:
    """The closures a Blender shader node is, typed for what reads it in ``tree`` (None: no tree, every closure
    a surface shader, and an Add Shader lost)."""
    closures = closures_of(tree)
    natural = closures.natural(node)
    out = _Out(wrap=natural in _CLOSURES and closures.delivers(node) == SURFACE)
    if node.bl_idname == "ShaderNodeMixShader":
        return _mix_shader(node, out, natural)
    if node.bl_idname == "ShaderNodeAddShader":
        return _add_shader(node, out, natural, closures)
    return _NODES[node.bl_idname](node, out)
