"""Compile surfaces.Expr trees into recipes, and the pbrlib utility nodes built that way.

The utility nodes (roughness_anisotropy, roughness_dual, blackbody, artistic_ior, the hair helpers) are
implemented only in shading-language source (pbrlib/genglsl), so without a recipe they would be placeholders.
Each is transcribed here from its GLSL as an Expr and compiled to Math / Vector Math / Mix / Separate /
Combine XYZ nodes by the table's recipe builder (recipe_builder.RecipeBuilder): exact up to float32.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe
from ..recipe_builder import RecipeBuilder
from ..surfaces import MX_FLOAT_EPS, E, Expr, ExprLike, I, clamp, lerp, lt, maximum, minimum, op, select


def compiled(nd: NodeDef, outputs: Mapping[str, Expr], exact: bool = True, note: str = "") -> Recipe:
    """A recipe whose outputs are expressions over the nodedef's inputs (a group: no socket defaults)."""
    return RecipeBuilder(nd, input_defaults=False).recipe(outputs, exact=exact, note=note)


# -- the utility nodes, transcribed from pbrlib/genglsl ---------------------------------------------------------
def vln(v: ExprLike) -> Expr:
    """Natural log per component (Vector Math has no log)."""
    return op("vec", op("ln", op("x", v)), op("ln", op("y", v)), op("ln", op("z", v)))


def roughness_anisotropy(roughness: ExprLike, anisotropy: ExprLike) -> Expr:
    """mx_roughness_anisotropy.glsl. For anisotropy <= 0 the clamp makes aspect 1: the GLSL's else branch."""
    rs = clamp(E(roughness) * roughness, MX_FLOAT_EPS, 1.0)
    aspect = op("sqrt", 1.0 - clamp(anisotropy, 0.0, 0.98))
    return op("vec", minimum(rs / aspect, 1.0), rs * aspect, 0.0)


def _roughness_dual() -> Expr:
    """mx_roughness_dual.glsl: a negative y means 'same as x'."""
    rx, ry = op("x", I("roughness")), op("y", I("roughness"))
    ry = select(lt(ry, 0.0), rx, ry)
    return op("vec", clamp(rx * rx, MX_FLOAT_EPS, 1.0), clamp(ry * ry, MX_FLOAT_EPS, 1.0), 0.0)


def _poly(x: Expr, coeffs: tuple[float, ...]) -> Expr:
    """c0·x³ + c1·x² + c2·x + c3, Horner form."""
    acc: Expr = E(coeffs[0])
    for c in coeffs[1:]:
        acc = acc * x + c
    return acc


def _blackbody() -> Expr:
    """mx_blackbody.glsl: Planckian locus cubic spline (Kim et al.) in xy, Y = 1, XYZ -> Rec.709, clamped >= 0.
    Temperatures are clamped to [1667, 25000] K first, where yc > 0, so the GLSL's yc <= 0 branch never runs."""
    temp = clamp(I("temperature"), 1667.0, 25000.0)
    t = 1000.0 / temp
    xc = select(lt(temp, 4000.0), _poly(t, (-0.2661239, -0.2343580, 0.8776956, 0.179910)),
                _poly(t, (-3.0258469, 2.1070379, 0.2226347, 0.240390)))
    yc = select(lt(temp, 2222.0), _poly(xc, (-1.1063814, -1.34811020, 2.18555832, -0.20219683)),
                select(lt(temp, 4000.0), _poly(xc, (-0.9549476, -1.37418593, 2.09137015, -0.16748867)),
                       _poly(xc, (3.0817580, -5.87338670, 3.75112997, -0.37001483))))
    xyz = op("vec", xc / yc, 1.0, (1.0 - xc - yc) / yc)
    rows = ((3.2406, -1.5372, -0.4986), (-0.9689, 1.8758, 0.0415), (0.0557, -0.2040, 1.0570))
    return maximum(op("vec", *(op("dot", xyz, row) for row in rows)), 0.0)


def _artistic_ior() -> tuple[Expr, Expr]:
    """mx_artistic_ior.glsl (Gulbrandsen 2014, 'Artist Friendly Metallic Fresnel')."""
    r = clamp(I("reflectivity"), 0.0, 0.99)
    r_sqrt = r**0.5
    n_min = (1.0 - r) / (1.0 + r)
    n_max = (1.0 + r_sqrt) / (1.0 - r_sqrt)
    ior = lerp(n_max, n_min, I("edge_color"))
    np1, nm1 = ior + 1.0, ior - 1.0
    k2 = maximum((np1 * np1 * r - nm1 * nm1) / (1.0 - r), 0.0)
    return ior, k2**0.5


def _deon_melanin() -> Expr:
    """mx_deon_hair_absorption_from_melanin (mx_chiang_hair_bsdf.glsl; d'Eon et al. 2011)."""
    melanin = -1.0 * op("ln", maximum(1.0 - I("melanin_concentration"), 0.0001))
    eu, pheo = melanin * (1.0 - I("melanin_redness")), melanin * I("melanin_redness")
    return maximum(eu * (-1.0 * vln(I("eumelanin_color"))) + pheo * (-1.0 * vln(I("pheomelanin_color"))), 0.0)


def _chiang_from_color() -> Expr:
    """mx_chiang_hair_absorption_from_color (Chiang et al. 2016, eq. 9)."""
    b = I("azimuthal_roughness")
    b2 = b * b
    b4 = b2 * b2
    b_fac = 5.969 - 0.215 * b + 2.532 * b2 - 10.73 * b2 * b + 5.574 * b4 + 0.245 * b4 * b
    sigma = vln(clamp(I("color"), 0.001, 1.0)) / b_fac
    return sigma * sigma


def chiang_variance(lr: ExprLike) -> Expr:
    lr = clamp(lr, 0.001, 1.0)
    v = 0.726 * lr + 0.812 * lr * lr + 3.7 * lr**20.0
    return v * v


def chiang_scale(ar: ExprLike) -> Expr:
    ar = clamp(ar, 0.001, 1.0)
    return 0.265 * ar + 1.194 * ar * ar + 5.372 * ar**22.0


def _chiang_roughness() -> dict[str, Expr]:
    """mx_chiang_hair_roughness: longitudinal variance v and azimuthal scale s, TT and TRT scaled."""
    v, s = chiang_variance(I("longitudinal")), chiang_scale(I("azimuthal"))
    return {"roughness_R": op("vec", v, s, 0.0),
            "roughness_TT": op("vec", v * I("scale_TT") * I("scale_TT"), s, 0.0),
            "roughness_TRT": op("vec", v * I("scale_TRT") * I("scale_TRT"), s, 0.0)}


def _utility(outputs_of: Callable[[], Expr | dict[str, Expr]]) -> Callable[[NodeDef], Recipe | None]:
    def recipe(nd: NodeDef) -> Recipe | None:
        outs = outputs_of()
        if not isinstance(outs, dict):
            outs = {nd.outputs()[0].name: outs}
        if set(outs) != {o.name for o in nd.outputs()}:
            return None
        return compiled(nd, outs)

    return recipe


def utility_entries() -> list[Entry]:
    """Registered by shading.register_family (this module is not a family of its own)."""
    def ior_pair() -> dict[str, Expr]:
        ior, ext = _artistic_ior()
        return {"ior": ior, "extinction": ext}

    return [
        Entry("roughness_anisotropy", _utility(lambda: roughness_anisotropy(I("roughness"), I("anisotropy"))),
              doc="exact: Math nodes transcribing mx_roughness_anisotropy.glsl", family="shading"),
        Entry("roughness_dual", _utility(_roughness_dual), doc="exact: mx_roughness_dual.glsl", family="shading"),
        Entry("blackbody", _utility(_blackbody),
              doc="exact: MaterialX's Planckian-locus fit (Blender's Blackbody node differs by up to 0.3)",
              family="shading"),
        Entry("artistic_ior", _utility(ior_pair), doc="exact: Gulbrandsen 2014 as mx_artistic_ior.glsl",
              family="shading"),
        Entry("deon_hair_absorption_from_melanin", _utility(_deon_melanin), doc="exact", family="shading"),
        Entry("chiang_hair_absorption_from_color", _utility(_chiang_from_color), doc="exact", family="shading"),
        Entry("chiang_hair_roughness", _utility(_chiang_roughness), doc="exact", family="shading"),
    ]

