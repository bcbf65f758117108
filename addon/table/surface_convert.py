"""The scalar conversions between MaterialX's surface parameters and Blender's, each with its inverse; they
compute on numbers (the tests, export) and on Exprs (the recipes) alike. surfaces.py builds the models from
them and re-exports them."""

from __future__ import annotations

import math
from collections.abc import Sequence

from .surface_exprs import E, Expr, clamp, gt, maximum, minimum, op

Scalar = Expr | float
MX_FLOAT_EPS = 1e-8  # M_FLOAT_EPS of MaterialX's shader libraries
BLENDER_ANISO_SCALE = 0.9  # Principled/Metallic: aspect = sqrt(1 - 0.9 * anisotropic)


# -- scalar conversions, each with its inverse --------------------------------------------------------------
def ior_to_f0(ior: Scalar) -> Scalar:
    """Normal-incidence reflectance of a dielectric: ((n - 1) / (n + 1))² (Fresnel; MaterialX mx_ior_to_f0)."""
    if isinstance(ior, Expr):
        r = (ior - 1.0) / (ior + 1.0)
        return r * r
    return ((ior - 1.0) / (ior + 1.0)) ** 2


def f0_to_ior(f0: float) -> float:
    """Inverse of ior_to_f0 for n >= 1: (1 + √F0) / (1 - √F0)."""
    s = math.sqrt(min(max(f0, 0.0), 0.9999))
    return (1.0 + s) / (1.0 - s)


def mx_anisotropy_to_blender(aniso: Scalar) -> Scalar:
    """MaterialX roughness_anisotropy (aspect = sqrt(1 - a)) -> Blender Anisotropic (aspect = sqrt(1 - 0.9 b)):
    b = a / 0.9, exact for a <= 0.9 (Blender saturates beyond; MaterialX goes to 0.98)."""
    return clamp(E(aniso) / BLENDER_ANISO_SCALE) if isinstance(aniso, Expr) else min(max(aniso / 0.9, 0.0), 1.0)


def blender_anisotropy_to_mx(b: float) -> float:
    return BLENDER_ANISO_SCALE * min(max(b, 0.0), 1.0)


def alpha_to_blender(alpha: Expr | Sequence[float]) -> tuple[Scalar, Scalar, Scalar]:
    """MaterialX BSDF roughness (alpha_x, alpha_y, already squared) -> Blender (Roughness, Anisotropic, Rotation).

    Blender: alpha_x·alpha_y = r⁴ and alpha_y/alpha_x = 1 - 0.9·b, with alpha_x along the tangent; so
    r = (ax·ay)^¼, b = (1 - min/max) / 0.9, and a quarter turn when ay > ax. Both clamp alpha to [eps, 1]
    first (MaterialX safeAlpha). Exact while min/max >= 0.1 (b <= 1). Works on Exprs and on numbers.
    """
    if isinstance(alpha, Expr):
        ax, ay = clamp(op("x", alpha), MX_FLOAT_EPS, 1.0), clamp(op("y", alpha), MX_FLOAT_EPS, 1.0)
        ratio = minimum(ax, ay) / maximum(ax, ay)
        return (ax * ay) ** 0.25, clamp((1.0 - ratio) / BLENDER_ANISO_SCALE), gt(ay, ax) * 0.25
    ax, ay = (min(max(a, MX_FLOAT_EPS), 1.0) for a in alpha[:2])
    ratio = min(ax, ay) / max(ax, ay)
    return (ax * ay) ** 0.25, min(max((1.0 - ratio) / 0.9, 0.0), 1.0), 0.25 if ay > ax else 0.0


def blender_to_alpha(roughness: float, anisotropic: float = 0.0, rotation: float = 0.0) -> tuple[float, float]:
    """Inverse of alpha_to_blender (rotation 0 or 0.25): the alphas Cycles uses, saturated to 1 as its GGX
    setup does (MaterialX caps alpha_x at 1 the same way)."""
    aspect = math.sqrt(1.0 - BLENDER_ANISO_SCALE * min(max(anisotropic, 0.0), 1.0))
    big, small = min(roughness**2 / aspect, 1.0), min(roughness**2 * aspect, 1.0)
    return (small, big) if abs(rotation - 0.25) < 1e-6 else (big, small)


def oren_nayar_classic_to_fon(sigma: Scalar) -> Scalar:
    """Classic Oren-Nayar sigma (MaterialX oren_nayar_diffuse_bsdf, energy_compensation=false; standard_surface
    diffuse_roughness) -> Fujii/EON sigma (Blender Diffuse Roughness). Both are A + B·s/t (Oren & Nayar 1994,
    qualitative form; Fujii 2012), so matching the ratio B/A keeps the lobe's shape:
    A = 1 - 0.5σ²/(σ² + 0.33), B = 0.45σ²/(σ² + 0.09), sigma_fon = B/A (< 0.9 for every σ)."""
    s2 = sigma * sigma
    a = 1.0 - 0.5 * s2 / (s2 + 0.33)
    b = 0.45 * s2 / (s2 + 0.09)
    return b / a


def fon_to_oren_nayar_classic(ratio: float) -> float:
    """Inverse of oren_nayar_classic_to_fon: with u = σ², B/A = ρ gives
    (0.5ρ - 0.45)u² + (0.375ρ - 0.1485)u + 0.0297ρ = 0; the root with u >= 0. ρ >= 0.9 has no classic σ."""
    rho = min(max(ratio, 0.0), 0.8999)
    if rho == 0.0:
        return 0.0
    qa, qb, qc = 0.5 * rho - 0.45, 0.375 * rho - 0.1485, 0.0297 * rho
    disc = math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
    roots = [r for r in ((-qb + disc) / (2 * qa), (-qb - disc) / (2 * qa)) if r >= 0.0]
    return math.sqrt(min(roots))


def openpbr_roughness_to_blender(roughness: Scalar, aniso: Scalar) -> tuple[Scalar, Scalar]:
    """OpenPBR anisotropy (open_pbr_anisotropy: alpha_t = r²·sqrt(2/(1+(1-a)²)), alpha_b = (1-a)·alpha_t) ->
    Blender (Roughness, Anisotropic): same aspect alpha_b/alpha_t = 1 - a = 1 - 0.9·b and same product, so
    b = a/0.9 and r_b = r·(2(1-a)/(1+(1-a)²))^¼. Exact for a <= 0.9 (clamped there)."""
    a = clamp(aniso, 0.0, BLENDER_ANISO_SCALE) if isinstance(aniso, Expr) else min(max(aniso, 0.0), 0.9)
    inv = 1.0 - a
    return roughness * (2.0 * inv / (1.0 + inv * inv)) ** 0.25, a / BLENDER_ANISO_SCALE


def blender_roughness_to_openpbr(r_b: float, b: float) -> tuple[float, float]:
    a = BLENDER_ANISO_SCALE * min(max(b, 0.0), 1.0)
    inv = 1.0 - a
    return r_b / (2.0 * inv / (1.0 + inv * inv)) ** 0.25, a


CHIANG_SQRT_PI_8 = math.sqrt(math.pi / 8.0)  # Cycles scales the azimuthal logistic s by it; MaterialX doesn't


def _sqrt(v: Scalar) -> Scalar:
    return op("sqrt", v) if isinstance(v, Expr) else math.sqrt(max(v, 0.0))


def _poly_inverse(target: Scalar, a1: float, a2: float, a_n: float, n: int, steps: int = 5) -> Scalar:
    """x in [0, 1] with a1·x + a2·x² + a_n·xⁿ = target: the quadratic's root capped at 1, then Newton steps on
    the whole polynomial (convex, and the start lies above the answer, so Newton approaches from above)."""
    x = (_sqrt(a1 * a1 + 4.0 * a2 * target) - a1) / (2.0 * a2)
    x = minimum(x, 1.0) if isinstance(x, Expr) else min(x, 1.0)
    for _ in range(steps):
        f = a1 * x + a2 * x * x + a_n * x**float(n) - target
        x = x - f / (a1 + 2.0 * a2 * x + n * a_n * x ** float(n - 1))
    return x


def chiang_variance_to_blender(v: Scalar) -> Scalar:
    """MaterialX chiang_hair_bsdf roughness.x (longitudinal variance v = (0.726 l + 0.812 l² + 3.7 l²⁰)², the
    mapping of chiang_hair_roughness and of Cycles) -> Blender Principled Hair Roughness l."""
    return clamp(_poly_inverse(_sqrt(v), 0.726, 0.812, 3.7, 20)) if isinstance(v, Expr) else \
        min(max(_poly_inverse(math.sqrt(max(v, 0.0)), 0.726, 0.812, 3.7, 20), 0.0), 1.0)


def chiang_scale_to_blender(s: Scalar) -> Scalar:
    """MaterialX roughness.y (azimuthal s = 0.265 a + 1.194 a² + 5.372 a²²) -> Blender Radial Roughness a,
    whose s Cycles multiplies by sqrt(pi/8)."""
    inv = _poly_inverse(s / CHIANG_SQRT_PI_8, 0.265, 1.194, 5.372, 22)
    return clamp(inv) if isinstance(inv, Expr) else min(max(inv, 0.0), 1.0)


def blender_hair_to_chiang(roughness: float, radial: float) -> tuple[float, float]:
    """Inverse of the two above: Blender (Roughness, Radial Roughness) -> MaterialX (v, s)."""
    v = (0.726 * roughness + 0.812 * roughness**2 + 3.7 * roughness**20) ** 2
    s = (0.265 * radial + 1.194 * radial**2 + 5.372 * radial**22) * CHIANG_SQRT_PI_8
    return v, s


def cuticle_angle_to_offset(cuticle: Scalar) -> Scalar:
    """MaterialX cuticle_angle in [0, 1] means alpha = cuticle·π - π/2 radians; Blender's Offset is alpha."""
    return (cuticle - 0.5) * math.pi


def offset_to_cuticle_angle(offset: float) -> float:
    return offset / math.pi + 0.5
