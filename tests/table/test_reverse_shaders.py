"""Closure types of Blender's shader nodes on export (table/reverse_shaders.py), without Blender: each node is
its natural closure (BSDF, EDF), wrapped in a surface only where what reads it wants a surface shader."""

from __future__ import annotations

import pytest

from tests.bpy.harness import bridge


@pytest.fixture(scope="module")
def api():
    bridge()
    from mtlx_bridge.addon.exp.records import GNode, GSocket, GTree
    from mtlx_bridge.addon.table.reverse import expansion
    from mtlx_bridge.mtlx_core.library import load_library

    return GNode, GSocket, GTree, expansion, load_library()


def _shader(api, name, idname, inputs=(), **props):
    GNode, GSocket = api[0], api[1]
    ins = [GSocket(ident, ident, kind, value, True, [link] if link else []) for ident, kind, value, link in inputs]
    return GNode(name, idname, props=props, inputs=ins, outputs=[GSocket("BSDF", "BSDF", "SHADER", from_kind="SHADER")])


def _tree(api, *nodes):
    return api[2]("material:M", "material", nodes=list(nodes))


def _combiner(api, name, idname, first, second, fac=None):
    node = _shader(api, name, idname, [("Shader", "SHADER", None, (first, "BSDF")),
                                       ("Shader_001", "SHADER", None, (second, "BSDF"))])
    if fac is not None:
        node.inputs.insert(0, api[1]("Fac", "Fac", "VALUE", fac))
    node.outputs[0].identifier = "Shader"
    return node


def _output(api, source, socket="BSDF"):
    return _shader(api, "Out", "ShaderNodeOutputMaterial", [("Surface", "SHADER", None, (source, socket))])


def _nodedefs(exp):
    return {p.key: p.nodedef for p in exp.parts}


def _diffuse(api, name="d"):
    return _shader(api, name, "ShaderNodeBsdfDiffuse", [("Color", "RGBA", (0.5, 0.5, 0.5, 1.0), None),
                                                        ("Roughness", "VALUE", 0.2, None)])


def _emission(api, name="e"):
    node = _shader(api, name, "ShaderNodeEmission", [("Color", "RGBA", (1.0, 0.5, 0.2, 1.0), None),
                                                     ("Strength", "VALUE", 2.0, None)])
    node.outputs[0].identifier = "Emission"
    return node


def test_add_of_bsdfs_is_add_below_the_surface(api):
    expansion, lib = api[3], api[4]
    d, g = _diffuse(api), _shader(api, "g", "ShaderNodeBsdfSheen", [("Roughness", "VALUE", 0.3, None)])
    add = _combiner(api, "a", "ShaderNodeAddShader", "d", "g")
    tree = _tree(api, d, g, add, _output(api, "a", "Shader"))
    assert _nodedefs(expansion(d, lib, tree=tree)) == {"": "ND_oren_nayar_diffuse_bsdf"}
    assert _nodedefs(expansion(g, lib, tree=tree)) == {"": "ND_sheen_bsdf"}
    assert _nodedefs(expansion(add, lib, tree=tree)) == {"closure": "ND_add_bsdf", "": "ND_surface"}
    # Without the tree nothing says what reads the nodes: surfaces everywhere, and no add of them.
    assert _nodedefs(expansion(_diffuse(api), lib)) == {"closure": "ND_oren_nayar_diffuse_bsdf", "": "ND_surface"}
    assert expansion(add, lib) is None


def test_add_of_a_bsdf_and_an_emission_is_one_surface(api):
    expansion, lib = api[3], api[4]
    d, e = _diffuse(api), _emission(api)
    add = _combiner(api, "a", "ShaderNodeAddShader", "e", "d")
    add.inputs[0].links = [("e", "Emission")]
    tree = _tree(api, d, e, add, _output(api, "a", "Shader"))
    got = expansion(add, lib, tree=tree)
    assert _nodedefs(got) == {"": "ND_surface"}
    assert (got.parts[0].inputs["bsdf"].ref, got.parts[0].inputs["edf"].ref) == ("Shader_001", "Shader")
    edf = expansion(e, lib, tree=tree)
    assert _nodedefs(edf) == {"radiance": "ND_multiply_color3FA", "": "ND_uniform_edf"}  # Color x Strength


def test_mix_with_a_surface_shader_wraps_the_bsdf(api):
    expansion, lib = api[3], api[4]
    d, p = _diffuse(api), _shader(api, "p", "ShaderNodeBsdfPrincipled")
    mix = _combiner(api, "m", "ShaderNodeMixShader", "p", "d", fac=1.5)
    tree = _tree(api, d, p, mix, _output(api, "m", "Shader"))
    assert _nodedefs(expansion(d, lib, tree=tree)) == {"closure": "ND_oren_nayar_diffuse_bsdf", "": "ND_surface"}
    got = expansion(mix, lib, tree=tree)
    assert _nodedefs(got) == {"": "ND_mix_surfaceshader"}
    assert got.parts[0].inputs["mix"].value == 1.0  # Cycles clamps the factor
    add = _combiner(api, "a", "ShaderNodeAddShader", "p", "d")
    assert expansion(add, lib, tree=_tree(api, d, p, add, _output(api, "a", "Shader"))) is None


def test_mix_of_bsdfs_through_a_reroute(api):
    GNode, GSocket = api[0], api[1]
    expansion, lib = api[3], api[4]
    d1, d2 = _diffuse(api, "d1"), _diffuse(api, "d2")
    mix = _combiner(api, "m", "ShaderNodeMixShader", "d1", "d2", fac=0.25)
    hop = GNode("r", "NodeReroute", inputs=[GSocket("Input", "Input", "SHADER", None, True, [("m", "Shader")])],
                outputs=[GSocket("Output", "Output", "SHADER")])
    tree = _tree(api, d1, d2, mix, hop, _output(api, "r", "Output"))
    assert _nodedefs(expansion(d1, lib, tree=tree)) == {"": "ND_oren_nayar_diffuse_bsdf"}
    assert _nodedefs(expansion(mix, lib, tree=tree)) == {"closure": "ND_mix_bsdf", "": "ND_surface"}


def test_glossy_and_metallic_roughness_are_ggx_alphas(api):
    expansion, lib = api[3], api[4]
    glossy = _shader(api, "g", "ShaderNodeBsdfAnisotropic", [("Color", "RGBA", (0.9, 0.8, 0.7, 1.0), None),
                                                             ("Roughness", "VALUE", 0.5, None),
                                                             ("Anisotropy", "VALUE", 0.0, None)],
                     distribution="BECKMANN")
    got = expansion(glossy, lib, tree=_tree(api, glossy))
    main = got.parts[0].inputs
    assert got.parts[0].nodedef == "ND_generalized_schlick_bsdf"
    assert main["roughness"].value == pytest.approx((0.25, 0.25))
    assert main["color0"].ref == main["color90"].ref == "Color" and "color82" not in main
    assert any("Beckmann" in w for w in got.warnings)
    conductor = _shader(api, "c", "ShaderNodeBsdfMetallic", [("IOR", "VECTOR", (0.2, 0.9, 1.1), None),
                                                             ("Extinction", "VECTOR", (3.9, 2.4, 2.0), None),
                                                             ("Roughness", "VALUE", 0.3, None)],
                        fresnel_type="PHYSICAL_CONDUCTOR", distribution="MULTI_GGX")
    got = expansion(conductor, lib, tree=_tree(api, conductor))
    assert got.parts[0].nodedef == "ND_conductor_bsdf" and not got.warnings
    assert got.parts[0].inputs["ior"].value == pytest.approx((0.2, 0.9, 1.1))
