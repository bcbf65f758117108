"""The Principled BSDF out of Blender: one surface shader of the export's model (open_pbr_surface or
standard_surface) through the surface model's inverse (surfaces.py), its links carried where a conversion can
carry them, and a warning for every value that won't come back on import."""

from __future__ import annotations

from collections.abc import Callable

from ...mtlx_core.library import Library
from ...mtlx_core.model import NodeDef
from ...mtlx_core.values import CLOSURE_TYPES, Value
from ..exp.records import GNode, SocketValue
from . import surfaces as sf
from .recipe import nodedef_default, ports_of
from .reverse_nodes import Expansion, Feed, Part, linked, part, sock, val

# -- Principled BSDF -----------------------------------------------------------------------------------------
# Principled socket -> (MaterialX inputs a link into it feeds, conversion): "" the identity, a number a
# constant factor (multiply node), a nodedef a type conversion, None: no exact way (written as a value).
_BASE = ("base_color", "subsurface_color", "transmission_color")  # the inverse gives all three Base Color
_LINKS: dict[str, dict[str, tuple[tuple[str, ...], str | float | None]]] = {
    "open_pbr_surface": {
        "Base Color": (_BASE, ""), "Metallic": (("base_metalness",), ""),
        "Diffuse Roughness": (("base_diffuse_roughness",), ""), "Roughness": (("specular_roughness",), "rough"),
        "Anisotropic": (("specular_roughness_anisotropy",), sf.BLENDER_ANISO_SCALE), "IOR": (("specular_ior",), ""),
        "Specular IOR Level": (("specular_weight",), 2.0), "Specular Tint": (("specular_color",), ""),
        "Transmission Weight": (("transmission_weight",), ""), "Subsurface Weight": (("subsurface_weight",), ""),
        "Subsurface Radius": (("subsurface_radius_scale",), "ND_convert_vector3_color3"),
        "Subsurface Scale": (("subsurface_radius",), ""),
        "Subsurface Anisotropy": (("subsurface_scatter_anisotropy",), ""), "Sheen Weight": (("fuzz_weight",), ""),
        "Sheen Tint": (("fuzz_color",), ""), "Sheen Roughness": (("fuzz_roughness",), ""),
        "Coat Weight": (("coat_weight",), ""), "Coat Tint": (("coat_color",), ""),
        "Coat Roughness": (("coat_roughness",), ""), "Coat IOR": (("coat_ior",), ""),
        "Coat Normal": (("geometry_coat_normal",), ""), "Thin Film Thickness": (("thin_film_thickness",), 0.001),
        "Thin Film IOR": (("thin_film_ior",), ""), "Emission Color": (("emission_color",), ""),
        "Emission Strength": (("emission_luminance",), ""), "Alpha": (("geometry_opacity",), ""),
        "Normal": (("geometry_normal",), ""), "Tangent": (("geometry_tangent",), ""),
        "Thin Wall": (("geometry_thin_walled",), ""),
        "Transmission Dispersion Scale": (("transmission_dispersion_scale",), ""),
        "Transmission Dispersion Abbe Number": (("transmission_dispersion_abbe_number",), ""),
    },
    "standard_surface": {
        "Base Color": (_BASE, ""), "Metallic": (("metalness",), ""), "Diffuse Roughness": ((), None),
        "Roughness": (("specular_roughness",), ""), "IOR": (("specular_IOR",), ""),
        "Specular IOR Level": (("specular",), 2.0), "Specular Tint": (("specular_color",), ""),
        "Anisotropic": (("specular_anisotropy",), sf.BLENDER_ANISO_SCALE),
        "Anisotropic Rotation": (("specular_rotation",), ""), "Transmission Weight": (("transmission",), ""),
        "Subsurface Weight": (("subsurface",), ""),
        "Subsurface Radius": (("subsurface_radius",), "ND_convert_vector3_color3"),
        "Subsurface Scale": (("subsurface_scale",), ""), "Subsurface Anisotropy": (("subsurface_anisotropy",), ""),
        "Sheen Weight": (("sheen",), ""), "Sheen Tint": (("sheen_color",), ""),
        "Sheen Roughness": (("sheen_roughness",), ""), "Coat Weight": (("coat",), ""),
        "Coat Tint": (("coat_color",), ""), "Coat Roughness": (("coat_roughness",), ""),
        "Coat IOR": (("coat_IOR",), ""), "Coat Normal": (("coat_normal",), ""),
        "Thin Film Thickness": (("thin_film_thickness",), ""), "Thin Film IOR": (("thin_film_IOR",), ""),
        "Emission Color": (("emission_color",), ""), "Emission Strength": (("emission",), ""),
        "Alpha": (("opacity",), "ND_convert_float_color3"), "Normal": (("normal",), ""),
        "Tangent": (("tangent",), ""), "Thin Wall": (("thin_walled",), ""),
    },
}
SURFACES = {"open_pbr": "open_pbr_surface", "standard": "standard_surface"}


def principled_expansion(node: GNode, library: Library, surface: str = "open_pbr") -> Expansion | None:
    category = SURFACES.get(surface, surface)
    nd = library.nodedefs.get(f"ND_{category}_surfaceshader")
    if nd is None or category not in _LINKS:
        return None
    model = sf.MODELS[category]
    p = {s.identifier: s.value for s in node.inputs if s.value is not None}
    values = sf.from_principled(category, p)
    inputs: dict[str, Feed] = {name: val(v) for name, v in values.items()}
    parts: list[Part] = []
    warnings: list[str] = []
    for socket, (names, conv) in _LINKS[category].items():
        if not linked(node, socket):
            continue
        if conv == "rough":  # OpenPBR: Blender's roughness = r * k(anisotropy) without a coat
            conv = _roughness_factor(node)
        if conv is None:
            warnings.append(f"Principled '{socket}' is linked, but its conversion to {category} can't carry a link: "
                            "its value is exported")
            continue
        feed = sock(socket)
        if conv not in ("", 1.0):
            key = f"to_{names[0]}"
            inputs_ = {"in1": feed, "in2": val(conv)} if isinstance(conv, float) else {"in": feed}
            parts.append(Part(key, "ND_multiply_float" if isinstance(conv, float) else conv, inputs_))
            feed = part(key, fallback=values.get(names[0]))
        for name in names:
            inputs[name] = feed
        if socket == "Base Color":
            # The import gives Principled the transmission tint squared (surfaces._lobe_color): its root here
            parts.append(Part("to_transmission_color", "ND_power_color3FA", {"in1": feed, "in2": val(0.5)}))
            inputs["transmission_color"] = part("to_transmission_color", fallback=values.get("transmission_color"))
            coat = node.input("Coat Weight")
            if category == "open_pbr_surface" and (linked(node, "Coat Weight") or (coat is not None and coat.value)):
                warnings.append("Principled Base Color is linked under a coat: OpenPBR darkens its base there, "
                                "which the export undoes for a value only (the link is written as it is)")
        if socket == "Thin Film Thickness" and category == "open_pbr_surface":
            inputs["thin_film_weight"] = val(1.0)
        if socket in ("Anisotropic", "Coat Weight") and not linked(node, "Roughness") and category == \
                "open_pbr_surface":
            warnings.append(f"Principled Roughness is converted using the unlinked value of linked '{socket}'")
    parts.append(Part("", nd.name, inputs))
    warnings += _principled_checks(node, library, nd, category, model, p, values)
    return Expansion(parts, {"BSDF": ("", "out")}, warnings)


def _roughness_factor(node: GNode) -> float | None:
    coat = node.input("Coat Weight")
    if linked(node, "Anisotropic") or linked(node, "Coat Weight") or (coat is not None and coat.value):
        return None  # the coat roughening has no closed-form inverse; a linked anisotropy no constant factor
    r_eff, _ = sf.blender_roughness_to_openpbr(1.0, float(node.input("Anisotropic").value or 0.0))
    return r_eff


# Principled inputs only some Blenders have (5.3 adds these), with the values at which they change nothing: they
# are not reported as lost there. The Abbe number (default 20) means nothing while the dispersion scale is 0.
_PRINCIPLED_INERT: dict[str, Callable[[dict[str, SocketValue]], bool]] = {
    "Thin Wall": lambda v: not v.get("Thin Wall"),
    "Transmission Dispersion Scale": lambda v: not v.get("Transmission Dispersion Scale"),
    "Transmission Dispersion Abbe Number": lambda v: not v.get("Transmission Dispersion Scale"),
}


def _principled_checks(node: GNode, library: Library, nd: NodeDef, category: str, model: sf.SurfaceModel,
                       p: dict[str, SocketValue], values: dict[str, Value]) -> list[str]:
    """What won't come back on import: sockets the model has no input for, and values outside the domain
    where to_principled(from_principled(p)) == p (recomputed here with the model's own forward table)."""
    out = []
    if node.props.get("distribution", "MULTI_GGX") != "MULTI_GGX":
        out.append(f"Principled distribution {node.props['distribution']} comes back as Multiscatter GGX")
    defaults = {name: v for name, mtype in ports_of(nd)[0].items()
                if mtype not in CLOSURE_TYPES and (v := nodedef_default(library, nd, mtype, name)[1]) is not None}
    inputs, memo = {**defaults, **values}, {}  # sf.to_principled, one memo for all the targets
    back = {k: v for k, e in model.targets.items() if (v := sf.evaluate(e, inputs, memo)) is not None}
    own = {s.identifier: s.value for s in node.inputs if not s.links}
    for s in node.inputs:
        if not s.enabled or s.value is None or s.identifier in ("Normal", "Tangent", "Coat Normal"):
            continue
        if s.identifier not in model.targets:
            inert = _PRINCIPLED_INERT.get(s.identifier)
            if not s.links and inert is not None and inert(own):
                continue
            if s.links or any(abs(float(c)) > 1e-9 for c in (s.value if isinstance(s.value, tuple) else (s.value,))):
                out.append(f"Principled '{s.identifier}' has no {category} input: not exported")
        elif not s.links and s.identifier in back and not _near(back[s.identifier], s.value):
            out.append(f"Principled '{s.identifier}' = {_fmt(s.value)} comes back as {_fmt(back[s.identifier])} "
                       f"from {category}")
    return out


def _fmt(v: SocketValue | Value) -> str:
    return ", ".join(f"{float(c):.6g}" for c in (tuple(v)[:3] if isinstance(v, (tuple, list)) else (v,)))


def _near(a: SocketValue | Value, b: SocketValue | Value) -> bool:
    xs, ys = (tuple(v)[:3] if isinstance(v, (tuple, list)) else (v,) for v in (a, b))
    if len(xs) != len(ys):
        xs, ys = xs * (3 // len(xs)), ys * (3 // len(ys))
    return all(abs(float(x) - float(y)) <= 1e-4 * max(1.0, abs(float(y))) for x, y in zip(xs, ys, strict=True))
