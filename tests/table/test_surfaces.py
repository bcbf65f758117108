"""surfaces.py's conversions on concrete values, and forward(inverse(p)) == p on each model's documented domain.

Pure Python (moved from tests/bpy/test_map_shading.py, which still checks that the recipe groups Blender builds
compute these same conversions).
"""

from __future__ import annotations

import math
import random
import zlib

import pytest

from tests.conftest import nodedef_values

TOL = 1e-4
MODEL_NODEDEFS = {"standard_surface": "ND_standard_surface_surfaceshader_100",
                  "open_pbr_surface": "ND_open_pbr_surface_surfaceshader", "gltf_pbr": "ND_gltf_pbr_surfaceshader",
                  "UsdPreviewSurface": "ND_UsdPreviewSurface_surfaceshader",
                  "disney_principled": "ND_disney_principled"}


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _sf():
    from mtlx_bridge.addon.table import surfaces

    return surfaces


def _close(got, want, tol: float = TOL) -> bool:
    return all(abs(g - w) <= tol * max(1.0, abs(w)) for g, w in zip(got, want, strict=True))




# -- pure conversions -----------------------------------------------------------------------------------------
def test_standard_surface_base_times_base_color():
    sf = _sf()
    nd = _library().nodedefs["ND_standard_surface_surfaceshader_100"]
    values = {**nodedef_values(nd), "base": 0.8, "base_color": (1.0, 0.5, 0.25)}
    got = sf.to_principled("standard_surface", values)
    assert _close(got["Base Color"], (0.8, 0.4, 0.2))
    assert got["Specular IOR Level"] == pytest.approx(0.5)  # specular = 1: Principled's neutral level
    assert got["Alpha"] == pytest.approx(1.0)
    values.update(metalness=1.0, specular_anisotropy=0.45, coat=0.5, coat_affect_roughness=1.0, coat_roughness=0.4)
    got = sf.to_principled("standard_surface", values)
    assert _close(got["Base Color"], (0.8, 0.4, 0.2))  # metal reflectivity = base * base_color too
    assert got["Anisotropic"] == pytest.approx(0.5)
    assert got["Roughness"] == pytest.approx(0.2 + (1.0 - 0.2) * 0.2)  # mix toward 1 by 1 * 0.5 * 0.4


def test_anisotropy_reaches_the_same_alpha():
    """Blender's aspect for Anisotropic a/0.9 equals MaterialX roughness_anisotropy's for a <= 0.9."""
    sf = _sf()
    for r, a in ((0.3, 0.0), (0.5, 0.45), (0.5, 0.9), (0.2, 0.6)):
        rs = r * r
        aspect = math.sqrt(1.0 - a)
        want = (min(rs / aspect, 1.0), rs * aspect)
        assert _close(sf.blender_to_alpha(r, sf.mx_anisotropy_to_blender(a)), want, 1e-9)
        rough, aniso, rot = sf.alpha_to_blender(want)
        assert (rough, aniso, rot) == pytest.approx((r, a / 0.9, 0.0))
        assert _close(sf.blender_to_alpha(*sf.alpha_to_blender(want[::-1])), want[::-1], 1e-9)
    assert sf.alpha_to_blender((0.09, 0.09)) == pytest.approx((0.3, 0.0, 0.0))
    assert sf.alpha_to_blender((0.01, 0.04))[2] == 0.25  # ay > ax: a quarter turn puts the long axis on y


def test_openpbr_anisotropy_exact():
    sf = _sf()
    for r, a in ((0.4, 0.0), (0.4, 0.5), (0.8, 0.85)):
        inv = 1.0 - a
        ax = r * r * math.sqrt(2.0 / (1.0 + inv * inv))
        r_b, b = sf.openpbr_roughness_to_blender(r, a)
        assert _close(sf.blender_to_alpha(r_b, b), (ax, inv * ax), 1e-9)
        assert sf.blender_roughness_to_openpbr(r_b, b) == pytest.approx((r, a))


def test_scalar_inverses():
    sf = _sf()
    for s in (0.0, 0.1, 0.5, 1.0, 2.0):
        assert sf.fon_to_oren_nayar_classic(sf.oren_nayar_classic_to_fon(s)) == pytest.approx(s, abs=1e-9)
    assert sf.oren_nayar_classic_to_fon(1.0) == pytest.approx(0.4128440 / 0.6240602, rel=1e-6)
    for ior in (1.1, 1.5, 2.4):
        assert sf.f0_to_ior(sf.ior_to_f0(ior)) == pytest.approx(ior)
    assert sf.ior_to_f0(1.5) == pytest.approx(0.04)
    for lr, ar in ((0.1, 0.2), (0.5, 0.5), (0.8, 0.3), (0.95, 0.9)):
        v, s = sf.blender_hair_to_chiang(lr, ar)
        assert sf.chiang_variance_to_blender(v) == pytest.approx(lr, abs=1e-4)
        assert sf.chiang_scale_to_blender(s) == pytest.approx(ar, abs=1e-4)
    assert sf.offset_to_cuticle_angle(sf.cuticle_angle_to_offset(0.3)) == pytest.approx(0.3)
    assert sf.cuticle_angle_to_offset(0.5) == 0.0
    for r_eff, cr, cw in ((0.3, 0.2, 0.5), (0.6, 0.3, 1.0), (0.1, 0.0, 0.0)):  # above the coat floor
        sr = sf.openpbr_coat_unroughening(r_eff, cr, cw)
        assert sf.openpbr_coat_roughening(sr, cr, cw) == pytest.approx(r_eff, abs=1e-7)


def _principled_sample(rng: random.Random, model: str) -> dict:
    """Principled values inside each model's round-trip domain (see from_principled)."""
    def u(lo=0.0, hi=1.0):
        return rng.uniform(lo, hi)

    def rgb(lo=0.05, hi=0.95):
        return (u(lo, hi), u(lo, hi), u(lo, hi))

    p = {"Base Color": rgb(), "Metallic": u(), "Roughness": u(0.05, 0.95), "IOR": u(1.2, 2.0),
         "Alpha": u(0.2, 1.0), "Diffuse Roughness": u(0.0, 0.85), "Subsurface Weight": u(),
         "Subsurface Radius": rgb(0.1, 2.0), "Subsurface Scale": u(0.01, 1.0), "Subsurface Anisotropy": u(0, 0.9),
         "Specular IOR Level": u(0.1, 1.0), "Specular Tint": rgb(0.2, 1.0), "Anisotropic": u(),
         "Anisotropic Rotation": u(), "Transmission Weight": u(), "Coat Weight": u(), "Coat Roughness": u(),
         "Coat IOR": u(1.3, 2.0), "Coat Tint": rgb(), "Sheen Weight": u(), "Sheen Roughness": u(),
         "Sheen Tint": rgb(), "Emission Color": rgb(), "Emission Strength": u(0.0, 5.0),
         "Thin Film Thickness": u(100.0, 900.0), "Thin Film IOR": u(1.2, 2.0)}
    if model in ("standard_surface", "open_pbr_surface"):  # Blender 5.3's sockets these models have
        p["Thin Wall"] = rng.random() < 0.5
    if model == "open_pbr_surface":  # a coat always roughens OpenPBR's base: keep above that floor
        p.update({"Coat Roughness": u(0.0, 0.2), "Roughness": u(0.3, 0.8), "Anisotropic": u(0.0, 0.5),
                  "Transmission Dispersion Scale": u(), "Transmission Dispersion Abbe Number": u(9.0, 91.0),
                  # under a partial coat some base IORs come from no specular IOR; one at or below is reachable
                  "Coat IOR": u(1.0, p["IOR"])})
    if model == "gltf_pbr":
        tint = list(rgb())
        tint[rng.randrange(3)] = 1.0  # the inverse folds the weight into sheen_color: tint's max is 1
        p["Sheen Tint"] = tuple(tint)
        p["Coat IOR"] = 1.5
    if model == "UsdPreviewSurface":
        p.update({"Metallic": 0.0, "Alpha": 1.0, "Coat IOR": p["IOR"], "Emission Strength": 1.0})
        tint = list(rgb(0.2, 1.0))
        tint[rng.randrange(3)] = 1.0
        p["Specular Tint"] = tuple(tint)
        p["Specular IOR Level"] = u(0.1, 0.5 / sf_f0(p["IOR"]) * 0.9 * 0.5)
    if model == "disney_principled":
        t, t2 = u(), u()  # both tints lie between white and the base colour
        p.update({"Diffuse Roughness": p["Roughness"], "Sheen Roughness": 0.3, "Coat IOR": 1.5,
                  "Subsurface Scale": 1.0, "Specular Tint": tuple(1.0 + (b - 1.0) * t for b in p["Base Color"]),
                  "Sheen Tint": tuple(1.0 + (b - 1.0) * t2 for b in p["Base Color"])})
    return p


def sf_f0(ior: float) -> float:
    return ((ior - 1.0) / (ior + 1.0)) ** 2


@pytest.mark.parametrize("model", ["standard_surface", "open_pbr_surface", "gltf_pbr", "UsdPreviewSurface",
                                   "disney_principled"])
def test_forward_of_inverse_is_identity(model):
    sf = _sf()
    rng = random.Random(zlib.crc32(model.encode()))
    defaults = nodedef_values(_library().nodedefs[MODEL_NODEDEFS[model]])
    for _ in range(20):
        p = _principled_sample(rng, model)
        back = sf.to_principled(model, {**defaults, **sf.from_principled(model, p)})
        for socket, value in back.items():
            if socket in p:
                want = float(p[socket]) if isinstance(p[socket], bool) else p[socket]  # the evaluator's 0/1
                want = tuple(want) if isinstance(value, tuple) and isinstance(want, tuple) else want
                ok = _close(value, want, 1e-6) if isinstance(value, tuple) else value == pytest.approx(want, abs=1e-6)
                assert ok, f"{model} {socket}: {p[socket]} -> {value}"


@pytest.mark.parametrize("model", ["standard_surface", "open_pbr_surface"])
def test_inverse_without_blender_53_sockets_gives_the_defaults(model):
    """Older Blenders' Principled has no Thin Wall or dispersion: the inverse writes the models' defaults."""
    sf = _sf()
    p = _principled_sample(random.Random(7), model)
    for socket in ("Thin Wall", "Transmission Dispersion Scale", "Transmission Dispersion Abbe Number"):
        p.pop(socket, None)
    got = sf.from_principled(model, p)
    defaults = nodedef_values(_library().nodedefs[MODEL_NODEDEFS[model]])
    names = ("thin_walled",) if model == "standard_surface" else (
        "geometry_thin_walled", "transmission_dispersion_scale", "transmission_dispersion_abbe_number")
    for name in names:
        assert got[name] == pytest.approx(defaults[name]), name
