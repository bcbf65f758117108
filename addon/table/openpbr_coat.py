"""What OpenPBR's coat does to the base beneath it, as conversions for Principled's independent coat. Pure Python.

Cycles' Principled BSDF lays its coat over a base it leaves as it is (only dimmed by the coat's own reflection and
its tint). MaterialX's bxdf/open_pbr_surface.mtlx changes the base under a coat in three ways, and each is a
conversion here, written once as an Expr (the import recipe, surfaces._OP_TARGETS) with a numeric inverse (the
export, surfaces._op_inverse):

- roughness: the base is roughened, mix(r, min(1, 2·rc⁴ + r⁴)^¼, coat_weight);
- IOR: the base's Fresnel sees the specular IOR relative to the coat's, eta_s = mix(specular_ior,
  specular_ior / coat_ior folded above 1, coat_weight) (the graph's "TIR fix" inverts a ratio below 1);
- darkening: light reflected inside the coat darkens the whole base (diffuse, subsurface, transmission, metal):
  the base is multiplied by mix(1, (1 - K) / (1 - E·K), coat_weight·coat_darkening), with K = 1 - (1 - F0c) / nc²
  the coat's internal reflectance and E the graph's estimate of the base albedo.

Measured on MaterialX's open_pbr_carpaint.mtlx (coat 1, specular and coat IOR 1.6, so eta_s = 1): a Principled
BSDF given eta_s and the darkened base colour renders what MaterialX's OSL renders in Cycles to 116 dB on the lit
sphere (33.5 dB without; fidelity/known_differences.md §4.8). Cycles darkens nothing itself.
"""

from __future__ import annotations

import math

from .surface_exprs import E, Expr, I, gt, lerp, minimum, select

Scalar = Expr | float


def openpbr_coat_roughening(spec_r: Scalar, coat_r: Scalar, coat_w: Scalar) -> Scalar:
    """The base roughness OpenPBR's graph uses under a coat: mix(r, min(1, 2·rc⁴ + r⁴)^¼, coat_weight)."""
    if isinstance(spec_r, Expr) or isinstance(coat_r, Expr):
        return lerp(spec_r, minimum(1.0, 2.0 * E(coat_r) ** 4.0 + E(spec_r) ** 4.0) ** 0.25, coat_w)
    rough = min(1.0, 2.0 * coat_r**4 + spec_r**4) ** 0.25
    return (1.0 - coat_w) * spec_r + coat_w * rough


def openpbr_coat_unroughening(effective: float, coat_r: float, coat_w: float) -> float:
    """Inverse of openpbr_coat_roughening in spec_r (monotonic): bisection, 1e-9. Defined for effective >=
    coat_w·2^¼·coat_r, the roughness a coat alone gives; below that it returns 0."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if openpbr_coat_roughening(mid, coat_r, coat_w) < effective else (lo, mid)
    return 0.5 * (lo + hi)


# -- the base's IOR under the coat -------------------------------------------------------------------------------
def openpbr_base_ior() -> Expr:
    """eta_s, the IOR the graph gives the base's dielectric lobes (reflection and transmission): Principled's IOR."""
    ratio = I("specular_ior") / I("coat_ior")
    folded = select(gt(ratio, 1.0), ratio, I("coat_ior") / I("specular_ior"))
    return lerp(I("specular_ior"), folded, I("coat_weight"))


def openpbr_specular_ior(eta: float, coat_ior: float, coat_w: float) -> float:
    """Inverse of openpbr_base_ior: the specular_ior whose eta_s is Principled's IOR ``eta``.

    eta_s(s) = (1 - w)·s + w·max(s/c, c/s). On s >= c it is s·((1 - w) + w/c), increasing: that branch answers
    whenever eta >= eta_s(c) = (1 - w)·c + w (always for w = 1). Below, (1 - w)·s² - eta·s + w·c = 0 has its
    root under c (w = 1: s = c/eta). An eta below every eta_s (the lower branch's minimum 2·sqrt(w(1 - w)c), at
    s = sqrt(wc/(1 - w))) gets the specular_ior of that minimum, the nearest IOR OpenPBR can give."""
    w, c = min(max(coat_w, 0.0), 1.0), coat_ior
    if w == 0.0 or c <= 0.0:
        return eta
    if eta >= (1.0 - w) * c + w:
        return eta / ((1.0 - w) + w / c)
    if w == 1.0:
        return c / eta if eta > 0.0 else c
    disc = eta * eta - 4.0 * (1.0 - w) * w * c
    if disc < 0.0:
        return min(math.sqrt(w * c / (1.0 - w)), c)
    roots = [(eta + sign * math.sqrt(disc)) / (2.0 * (1.0 - w)) for sign in (1.0, -1.0)]
    return max((r for r in roots if r < c), default=c)  # the one nearer c when both lie under it


# -- the base's darkening under the coat ---------------------------------------------------------------------------
def _coat_internal_reflectance(coat_ior: Scalar) -> Scalar:
    """K of the graph ("Kcoat"): 1 - (1 - F0(nc)) / nc², the coat's approximate internal diffuse reflectance."""
    r = (coat_ior - 1.0) / (coat_ior + 1.0)
    return 1.0 - (1.0 - r * r) / (coat_ior * coat_ior)


def openpbr_base_darkening() -> Expr:
    """The colour the graph multiplies the whole base by under a coat (modulated_base_darkening)."""
    k = _coat_internal_reflectance(I("coat_ior"))
    dielectric = lerp(I("base_color"), I("subsurface_color"), I("subsurface_weight"))
    albedo = lerp(dielectric, I("base_color") * I("specular_weight"), I("base_metalness"))  # the graph's Ebase
    return lerp((1.0, 1.0, 1.0), (1.0 - k) / (1.0 - albedo * k), I("coat_weight") * I("coat_darkening"))


def openpbr_undarkened(colour: float, coat_ior: float, coat_w: float, albedo_scale: float) -> float:
    """The base colour c whose darkened value c·mix(1, (1 - K)/(1 - a·c·K), w) is ``colour`` (per channel), where
    the graph's albedo estimate is a·c (the export writes base, subsurface and transmission colours alike, so
    a = 1 - metalness + metalness·specular_weight) and coat_darkening is 1. With q = a·K it is the root of
    q(1 - w)·c² - (1 - w·K + colour·q)·c + colour = 0 that is continuous in w, in the form safe at q(1 - w) = 0."""
    k = _coat_internal_reflectance(coat_ior)
    w = min(max(coat_w, 0.0), 1.0)
    q = albedo_scale * k
    qa, qb = q * (1.0 - w), 1.0 - w * k + colour * q
    disc = qb * qb - 4.0 * qa * colour
    denom = qb + math.sqrt(max(disc, 0.0))
    return 2.0 * colour / denom if denom > 0.0 else colour


__all__ = ["openpbr_base_darkening", "openpbr_base_ior", "openpbr_coat_roughening", "openpbr_coat_unroughening",
           "openpbr_specular_ior", "openpbr_undarkened"]
