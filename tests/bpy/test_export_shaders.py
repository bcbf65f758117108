"""Blender's shader nodes out to MaterialX closures (table/reverse_shaders.py), and back through our import.

One material per shader node and mode, each on the Material Output: exported together into one document, whose
closures are checked (categories, values), then re-imported and rendered on the lit preview ball with Cycles
(fixed seed and sample count, so the same closures render the same pixels). Exact rows agree within EXACT
(relative above 1, as a highlight amplifies float rounding); the approximate ones within their measured bound
(APPROXIMATE), each one's reason in reverse_shaders.py and in the export's warnings. An Add Shader reading a
surface shader (a Principled BSDF) has no MaterialX form: the export names it as lost.
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import reset_blender

pytestmark = pytest.mark.bpy

EXACT = 2e-4
# The rows whose round trip changes the closure (a microfacet distribution or sheen model MaterialX doesn't have,
# a subsurface falloff our import doesn't make), worst pixel relative above 1, measured on 5.3.1 (5.0.1 and
# 4.5.18 the same but Burley 1.52): Glossy GGX 0.024, Glossy Beckmann 0.575, Glass GGX 6.9e-3, Refraction
# Beckmann 0.090, Sheen Ashikhmin 0.43, Subsurface Burley 2.38 (4 samples: the falloffs' noise differs too).
APPROXIMATE = {
    "glossy_ggx": 0.04, "glossy_beckmann": 0.8, "glass_ggx": 0.012, "refraction_beckmann": 0.15,
    "sheen_ashikhmin": 0.6, "subsurface_burley": 3.5,
}


def _new(tree, idname, **props):
    node = tree.nodes.new(idname)
    for key, value in props.items():
        setattr(node, key, value)
    return node


def _set(node, **values):
    for ident, value in values.items():
        socket = next((s for s in node.inputs if s.identifier == ident.replace("__", " ")), None)
        if socket is not None or ident not in _OPENPBR_53:
            socket.default_value = value
    return node


def _material(name):
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    mat.node_tree.nodes.clear()
    return mat, mat.node_tree, mat.node_tree.nodes.new("ShaderNodeOutputMaterial")


def _one(idname, props=None, **values):
    def build(t):
        return _set(_new(t, idname, **(props or {})), **values).outputs[0]

    return build


def _combine(kind, first, second, fac=None):
    def build(t):
        node = _new(t, kind)
        if fac is not None:
            node.inputs["Fac"].default_value = fac
        offset = 1 if kind == "ShaderNodeMixShader" else 0
        t.links.new(first(t), node.inputs[offset])
        t.links.new(second(t), node.inputs[offset + 1])
        return node.outputs[0]

    return build


def _linked(build, ident, value):
    """A shader whose input ``ident`` is fed by a Value node (the export writes the conversion as nodes)."""
    def wrapped(t):
        shader = build(t)
        source = _new(t, "ShaderNodeValue")
        source.outputs[0].default_value = value
        t.links.new(source.outputs[0], next(s for s in shader.node.inputs if s.identifier == ident))
        return shader

    return wrapped


_DIFFUSE = _one("ShaderNodeBsdfDiffuse", Color=(0.7, 0.3, 0.2, 1.0), Roughness=0.4)
_METAL = _one("ShaderNodeBsdfMetallic", {"fresnel_type": "F82", "distribution": "MULTI_GGX"},
              Base__Color=(0.9, 0.6, 0.3, 1.0), Edge__Tint=(0.8, 0.9, 1.0, 1.0), Roughness=0.3)
_EMIT = _one("ShaderNodeEmission", Color=(0.2, 0.5, 0.9, 1.0), Strength=1.5)
_PRINCIPLED = _one("ShaderNodeBsdfPrincipled", Base__Color=(0.3, 0.6, 0.4, 1.0), Roughness=0.5)

_OPENPBR_53 = {"Thin__Wall": True, "Transmission__Dispersion__Scale": 0.6,
               "Transmission__Dispersion__Abbe__Number": 15.0}


# name -> (builder of the shader socket feeding the Material Output, categories the document must hold)
CASES = {
    "diffuse": (_DIFFUSE, {"oren_nayar_diffuse_bsdf", "surface"}),
    **{f"glossy_{d.lower()}": (_one("ShaderNodeBsdfAnisotropic", {"distribution": d}, Color=(0.8, 0.7, 0.5, 1.0),
                                    Roughness=0.35), {"generalized_schlick_bsdf"})
       for d in ("MULTI_GGX", "GGX", "BECKMANN")},
    "glossy_linked_roughness": (_linked(_one("ShaderNodeBsdfAnisotropic", {"distribution": "MULTI_GGX"},
                                             Anisotropy=0.4), "Roughness", 0.45),
                                {"generalized_schlick_bsdf", "multiply", "convert"}),
    "glass": (_one("ShaderNodeBsdfGlass", {"distribution": "MULTI_GGX"}, Color=(0.9, 0.95, 0.8, 1.0),
                   Roughness=0.2, IOR=1.45), {"dielectric_bsdf"}),
    "glass_ggx": (_one("ShaderNodeBsdfGlass", {"distribution": "GGX"}, Roughness=0.2), {"dielectric_bsdf"}),
    "refraction": (_one("ShaderNodeBsdfRefraction", {"distribution": "GGX"}, Roughness=0.25, IOR=1.3),
                   {"dielectric_bsdf"}),
    "refraction_beckmann": (_one("ShaderNodeBsdfRefraction", {"distribution": "BECKMANN"}, Roughness=0.25),
                            {"dielectric_bsdf"}),
    "metallic_f82": (_METAL, {"generalized_schlick_bsdf"}),
    "metallic_f82_aniso": (_one("ShaderNodeBsdfMetallic", {"fresnel_type": "F82", "distribution": "MULTI_GGX"},
                                Roughness=0.4, Anisotropy=0.5), {"generalized_schlick_bsdf"}),
    "metallic_conductor": (_one("ShaderNodeBsdfMetallic", {"fresnel_type": "PHYSICAL_CONDUCTOR",
                                                            "distribution": "MULTI_GGX"},
                                IOR=(0.2, 0.9, 1.1), Extinction=(3.9, 2.4, 2.0), Roughness=0.3),
                           {"conductor_bsdf"}),
    "sheen": (_one("ShaderNodeBsdfSheen", {"distribution": "MICROFIBER"}, Color=(0.9, 0.4, 0.6, 1.0),
                   Roughness=0.4), {"sheen_bsdf"}),
    "sheen_ashikhmin": (_one("ShaderNodeBsdfSheen", {"distribution": "ASHIKHMIN"}), {"sheen_bsdf"}),
    "translucent": (_one("ShaderNodeBsdfTranslucent", Color=(0.4, 0.8, 0.3, 1.0)), {"translucent_bsdf"}),
    "transparent": (_one("ShaderNodeBsdfTransparent", Color=(0.5, 0.8, 0.9, 1.0)), {"surface_unlit"}),
    "subsurface": (_one("ShaderNodeSubsurfaceScattering", {"falloff": "RANDOM_WALK"}, Color=(0.8, 0.5, 0.4, 1.0),
                        Scale=0.1, Radius=(1.0, 0.5, 0.25)), {"subsurface_bsdf"}),
    "subsurface_linked_scale": (_linked(_one("ShaderNodeSubsurfaceScattering", {"falloff": "RANDOM_WALK"},
                                             Radius=(1.0, 0.4, 0.2)), "Scale", 0.2),
                                {"subsurface_bsdf", "multiply", "convert"}),
    "subsurface_burley": (_one("ShaderNodeSubsurfaceScattering", {"falloff": "BURLEY"}, Scale=0.1),
                          {"subsurface_bsdf"}),
    "emission": (_EMIT, {"surface_unlit"}),
    "hair_absorption": (_one("ShaderNodeBsdfHairPrincipled", {"parametrization": "ABSORPTION"}, Roughness=0.4,
                             Radial__Roughness=0.5, Offset=0.05), {"chiang_hair_bsdf"}),
    "hair_color": (_one("ShaderNodeBsdfHairPrincipled", {"parametrization": "COLOR"},
                        Color=(0.5, 0.3, 0.1, 1.0)), {"chiang_hair_bsdf", "chiang_hair_absorption_from_color"}),
    "hair_melanin": (_one("ShaderNodeBsdfHairPrincipled", {"parametrization": "MELANIN"}, Melanin=0.6,
                          Melanin__Redness=0.3, Tint=(0.9, 0.6, 0.5, 1.0)),
                     {"chiang_hair_bsdf", "deon_hair_absorption_from_melanin", "chiang_hair_absorption_from_color"}),
    "add_bsdfs": (_combine("ShaderNodeAddShader", _DIFFUSE, _METAL), {"add", "surface"}),
    "add_bsdf_edf": (_combine("ShaderNodeAddShader", _DIFFUSE, _EMIT), {"surface", "uniform_edf"}),
    "add_edfs": (_combine("ShaderNodeAddShader", _EMIT, _EMIT), {"add", "uniform_edf"}),
    "mix_bsdfs": (_combine("ShaderNodeMixShader", _DIFFUSE, _METAL, fac=0.3), {"mix", "surface"}),
    # Blender 5.3's OpenPBR sockets (older Blenders have none: the material is then a plain Principled)
    "principled_thin_dispersion": (_one("ShaderNodeBsdfPrincipled", Base__Color=(0.8, 0.9, 0.7, 1.0), Roughness=0.1,
                                        Transmission__Weight=1.0, **_OPENPBR_53), {"open_pbr_surface"}),
    "mix_surfaces": (_combine("ShaderNodeMixShader", _PRINCIPLED, _DIFFUSE, fac=0.6),
                     {"mix", "open_pbr_surface", "surface"}),
}


def _principled_inputs():
    import bpy

    mat, t, _out = _material("probe")
    inputs = list(t.nodes.new("ShaderNodeBsdfPrincipled").inputs)
    bpy.data.materials.remove(mat)
    return inputs


def _pixels(mat):
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    return render(setup_recipe_scene(mat, size=16, samples=4, shape="SPHERE")).pixels


def _worst_relative(a, b) -> float:
    return max(abs(x - y) / max(1.0, abs(y)) for x, y in zip(a, b, strict=True))


def _export(path, mats):
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx

    return export_materialx(path, mats, (), ExportOptions())


def _categories(doc, surfacematerial) -> set[str]:
    """The categories of the nodes feeding a material, transitively."""
    seen, stack = set(), [surfacematerial]
    while stack:
        el = stack.pop()
        for i in el.children:
            src = doc.child(i.get("nodename") or "") if getattr(i, "tag", "") == "input" else None
            if src is not None and src.name not in seen:
                seen.add(src.name)
                stack.append(src)
    return {doc.child(n).tag for n in seen}


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mats, before = [], {}
    for name, (build, _cats) in CASES.items():
        mat, t, out = _material(name)
        t.links.new(build(t), out.inputs["Surface"])
        mats.append(mat)
        before[name] = _pixels(mat)
    path = tmp_path_factory.mktemp("shaders") / "shaders.mtlx"
    report = _export(path, mats)
    doc = read_file(path)
    reset_blender()
    again, result = import_materialx(str(path))
    assert result is not None, again.errors
    after = {name: _pixels(result.materials[f"material:{name}"]) for name in CASES}
    return report, doc, before, after


def test_every_shader_node_exports_to_its_closures(round_trip):
    report, doc, _before, _after = round_trip
    assert report.unsupported == [] and report.errors == [], report.as_dict()
    missing = {name: cats - _categories(doc, doc.child(name)) for name, (_b, cats) in CASES.items()}
    assert not {k: v for k, v in missing.items() if v}, missing
    # Values: the inverse conversions of the import entries.
    metal = next(n for n in doc.children if getattr(n, "tag", "") == "conductor_bsdf")
    assert [round(float(c), 4) for c in metal.input("ior").get("value").split(",")] == [0.2, 0.9, 1.1]
    rough = [float(c) for c in metal.input("roughness").get("value").split(",")]
    assert rough == pytest.approx([0.09, 0.09], abs=1e-6)  # GGX alpha = Roughness²
    assert any("distribution Beckmann is written as MaterialX's GGX" in w for w in report.warnings), report.warnings
    shader = doc.child("principled_thin_dispersion").input("surfaceshader").get("nodename")
    values = {i.name: i.get("value") for i in doc.child(shader).children if getattr(i, "tag", "") == "input"}
    if "Thin Wall" in {s.identifier for s in _principled_inputs()}:
        assert (values["geometry_thin_walled"], values["transmission_dispersion_scale"],
                values["transmission_dispersion_abbe_number"]) == ("true", "0.6", "15"), values
    assert not [w for w in report.warnings if "Principled" in w], report.warnings


def test_round_trip_renders_the_same(round_trip):
    _report, _doc, before, after = round_trip
    errors = {name: _worst_relative(after[name], before[name]) for name in CASES}
    bad = {n: e for n, e in errors.items() if e > APPROXIMATE.get(n, EXACT)}
    assert not bad, {n: f"{e:.3g}" for n, e in sorted(errors.items())}


def test_add_of_a_surface_shader_is_lost(tmp_path):
    reset_blender()
    mat, t, out = _material("lost")
    t.links.new(_combine("ShaderNodeAddShader", _PRINCIPLED, _DIFFUSE)(t), out.inputs["Surface"])
    report = _export(tmp_path / "lost.mtlx", [mat])
    assert [u["name"] for u in report.unsupported] == ["lost/Add Shader"], report.as_dict()
    assert any("no add for surface shaders" in w for w in report.warnings), report.warnings
