"""The shading family, measured.

- surfaces.py's conversions on concrete values and forward(inverse(p)) == p: tests/table/test_surfaces.py (no bpy).
- Utility nodes (code-only in MaterialX): every nodedef rendered through Emission on the exact-colour plane and
  compared with the core evaluator or, where it has no operator for them, with a transcription of the GLSL.
- Every Principled socket a surface model drives: the value Blender computes in the recipe group (re-routed to
  Emission) equals surfaces.to_principled() for seeded non-default inputs.
- Closures: the Blender node each one becomes, exact emissions on the plane, lit-sphere renders finite and
  non-black; scatter_mode variants; the nested-nodegraph material; every corpus Examples material.
"""

from __future__ import annotations

import math
import random
import zlib
from pathlib import Path

import numpy as np
import pytest

from tests.bpy.harness import clear_data, import_text, reset_blender, unexpected_warnings
from tests.conftest import CORPUS, SAMPLES, nodedef_values

pytestmark = pytest.mark.bpy
TOL = 1e-4
EPS = 1e-8


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _sf():
    from mtlx_bridge.addon.table import surfaces

    return surfaces


def _shading_categories() -> set[str]:
    from mtlx_bridge.addon.table.recipe import table

    return {c for c, e in table().items() if e.family == "shading"}


@pytest.fixture(scope="module", autouse=True)
def _fresh_blender():
    reset_blender()
    yield


@pytest.fixture(autouse=True)
def _clean_data():
    yield
    clear_data()


def _close(got, want, tol: float = TOL) -> bool:
    return all(abs(g - w) <= tol * max(1.0, abs(w)) for g, w in zip(got, want, strict=True))


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return ", ".join(f"{v:.9g}" for v in value)
    return f"{value:.9g}" if isinstance(value, float) else str(value)


def _import(text: str):
    report, result = import_text(text)
    assert result is not None, report.errors
    return report, result


def _render(material, shape: str = "PLANE", size: int = 4, samples: int = 4, world: float = 0.0):
    """Render with the exact-colour recipe (PLANE) or the lit sphere; ``world`` > 0 adds a grey environment, so
    mirrors and glass have something to show."""
    import bpy
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    scene = setup_recipe_scene(material, size=size, samples=samples, shape=shape)
    scene.world = None
    if world > 0.0:
        env = bpy.data.worlds.get("mtlx_test_world") or bpy.data.worlds.new("mtlx_test_world")
        env.color = (world, world, world)
        if env.node_tree is not None:
            env.node_tree.nodes["Background"].inputs["Color"].default_value = (world, world, world, 1.0)
        scene.world = env
    result = render(scene)
    return result, np.array(result.pixels, dtype=np.float64).reshape(result.height, result.width, 4)[:, :, :3]




# -- utility nodes: exact ------------------------------------------------------------------------------------------
def _ref_roughness_anisotropy(v):
    rs = min(max(v["roughness"] ** 2, EPS), 1.0)
    if v["anisotropy"] > 0.0:
        aspect = math.sqrt(1.0 - min(max(v["anisotropy"], 0.0), 0.98))
        return {"out": (min(rs / aspect, 1.0), rs * aspect, 0.0)}
    return {"out": (rs, rs, 0.0)}


def _ref_roughness_dual(v):
    x, y = v["roughness"]
    y = x if y < 0.0 else y
    return {"out": (min(max(x * x, EPS), 1.0), min(max(y * y, EPS), 1.0), 0.0)}


def _ref_blackbody(v):
    temp = min(max(v["temperature"], 1667.0), 25000.0)
    t = 1000.0 / temp
    if temp < 4000.0:
        xc = -0.2661239 * t**3 - 0.2343580 * t**2 + 0.8776956 * t + 0.179910
    else:
        xc = -3.0258469 * t**3 + 2.1070379 * t**2 + 0.2226347 * t + 0.240390
    if temp < 2222.0:
        yc = -1.1063814 * xc**3 - 1.34811020 * xc**2 + 2.18555832 * xc - 0.20219683
    elif temp < 4000.0:
        yc = -0.9549476 * xc**3 - 1.37418593 * xc**2 + 2.09137015 * xc - 0.16748867
    else:
        yc = 3.0817580 * xc**3 - 5.87338670 * xc**2 + 3.75112997 * xc - 0.37001483
    big_x, big_z = xc / yc, (1.0 - xc - yc) / yc
    rgb = (3.2406 * big_x - 1.5372 - 0.4986 * big_z, -0.9689 * big_x + 1.8758 + 0.0415 * big_z,
           0.0557 * big_x - 0.2040 + 1.0570 * big_z)
    return {"out": tuple(max(c, 0.0) for c in rgb)}


def _ref_artistic_ior(v):
    ior, ext = [], []
    for refl, edge in zip(v["reflectivity"], v["edge_color"], strict=True):
        r = min(max(refl, 0.0), 0.99)
        n_min, n_max = (1 - r) / (1 + r), (1 + math.sqrt(r)) / (1 - math.sqrt(r))
        n = n_max * (1 - edge) + n_min * edge
        k2 = max(((n + 1) ** 2 * r - (n - 1) ** 2) / (1 - r), 0.0)
        ior.append(n)
        ext.append(math.sqrt(k2))
    return {"ior": tuple(ior), "extinction": tuple(ext)}


def _ref_deon(v):
    m = -math.log(max(1.0 - v["melanin_concentration"], 0.0001))
    eu, ph = m * (1 - v["melanin_redness"]), m * v["melanin_redness"]
    return {"absorption": tuple(max(eu * -math.log(a) + ph * -math.log(b), 0.0)
                                for a, b in zip(v["eumelanin_color"], v["pheomelanin_color"], strict=True))}


def _ref_chiang_color(v):
    b = v["azimuthal_roughness"]
    fac = 5.969 - 0.215 * b + 2.532 * b**2 - 10.73 * b**3 + 5.574 * b**4 + 0.245 * b**5
    return {"absorption": tuple((math.log(min(max(c, 0.001), 1.0)) / fac) ** 2 for c in v["color"])}


def _ref_chiang_roughness(v):
    lr, ar = min(max(v["longitudinal"], 0.001), 1.0), min(max(v["azimuthal"], 0.001), 1.0)
    var = (0.726 * lr + 0.812 * lr**2 + 3.7 * lr**20) ** 2
    s = 0.265 * ar + 1.194 * ar**2 + 5.372 * ar**22
    return {"roughness_R": (var, s, 0.0), "roughness_TT": (var * v["scale_TT"] ** 2, s, 0.0),
            "roughness_TRT": (var * v["scale_TRT"] ** 2, s, 0.0)}


UTILITY = {  # category -> (reference, {input: sampler})
    "roughness_anisotropy": (_ref_roughness_anisotropy, {"roughness": (0.05, 1.3), "anisotropy": (-0.5, 1.0)}),
    "roughness_dual": (_ref_roughness_dual, {"roughness": ((0.05, 1.3), (-0.6, 1.0))}),
    "blackbody": (_ref_blackbody, {"temperature": (1000.0, 30000.0)}),
    "artistic_ior": (_ref_artistic_ior, {"reflectivity": (0.05, 1.0), "edge_color": (0.0, 1.0)}),
    "deon_hair_absorption_from_melanin": (_ref_deon, {"melanin_concentration": (0.05, 0.95),
                                                      "melanin_redness": (0.0, 1.0),
                                                      "eumelanin_color": (0.2, 0.95),
                                                      "pheomelanin_color": (0.2, 0.95)}),
    "chiang_hair_absorption_from_color": (_ref_chiang_color, {"color": (0.0005, 1.2),
                                                              "azimuthal_roughness": (0.05, 0.9)}),
    "chiang_hair_roughness": (_ref_chiang_roughness, {"longitudinal": (0.0005, 1.1), "azimuthal": (0.0005, 1.1),
                                                      "scale_TT": (0.3, 2.5), "scale_TRT": (0.3, 2.5)}),
}
UTILITY_CASES = [(cat, k) for cat in UTILITY for k in range(4)]


def _utility_inputs(nd, case: int) -> dict:
    rng = random.Random(zlib.crc32(f"{nd.name}/{case}".encode()))
    samplers = UTILITY[nd.node][1]
    values = {}
    for inp in nd.inputs():
        spec = samplers.get(inp.name)
        if spec is None:
            continue
        n = {"float": 1, "vector2": 2}.get(inp.type, 3)
        ranges = spec if isinstance(spec[0], tuple) else (spec,) * n
        parts = tuple(rng.uniform(*r) for r in ranges)
        values[inp.name] = parts[0] if n == 1 else parts
    if nd.node == "blackbody":  # cover every branch of the fit and both clamps
        values["temperature"] = (1200.0, 2000.0, 3100.0, 26000.0)[case]
    return values


def _multi_output_doc(nd, values: dict, output: str, otype: str) -> str:
    types = {i.name: i.type for i in nd.inputs()}
    ins = "".join(f'<input name="{k}" type="{types[k]}" value="{_fmt(v)}" />' for k, v in values.items())
    node_type = nd.outputs()[0].type if len(nd.outputs()) == 1 else "multioutput"
    out_attr = f' output="{output}"' if node_type == "multioutput" else ""
    return (f'<?xml version="1.0"?>\n<materialx version="1.39"><nodegraph name="G">'
            f'<{nd.node} name="n" type="{node_type}">{ins}</{nd.node}>'
            f'<output name="out" type="{otype}" nodename="n"{out_attr} /></nodegraph></materialx>')


def _evaluated(text: str):
    """The core evaluator's value, or None when it has no operator for the node (code-only pbrlib nodes)."""
    try:
        from mtlx_bridge.mtlx_core.errors import MtlxError
        from mtlx_bridge.mtlx_core.evaluate import Evaluator
        from mtlx_bridge.mtlx_core.read import read_string
    except ImportError:
        return None
    try:
        return Evaluator(read_string(text, "case.mtlx"), _library()).evaluate_path("G/out").value
    except MtlxError:
        return None


@pytest.mark.parametrize(("category", "case"), UTILITY_CASES, ids=[f"{c}-{k}" for c, k in UTILITY_CASES])
def test_utility_node_is_exact(category, case):
    from mtlx_bridge.addon.tools.preview import render_group_output

    lib = _library()
    (nd,) = lib.nodedefs_for(category)
    values = _utility_inputs(nd, case)
    expected = UTILITY[category][0]({**nodedef_values(nd), **values})
    for out in nd.outputs():
        text = _multi_output_doc(nd, values, out.name, out.type)
        evaluated = _evaluated(text)
        want = expected[out.name]
        if evaluated is not None:  # the evaluator, when it can, must agree with the transcription
            assert _close((*evaluated, 0.0)[:3], want), (evaluated, want)
        report, result = _import(text)
        assert not report.unsupported
        rendered = render_group_output(result.groups["G"], "out", size=4)
        for x, y in ((0, 0), (3, 2)):
            got = rendered.pixel(x, y)[:3]
            assert _close(got, want), f"{category}.{out.name} {values}: Blender {got}, MaterialX {want}"


# -- Principled models: the recipe computes what surfaces.py says -------------------------------------------------
MODEL_NODEDEFS = {"standard_surface": "ND_standard_surface_surfaceshader_100",
                  "open_pbr_surface": "ND_open_pbr_surface_surfaceshader", "gltf_pbr": "ND_gltf_pbr_surfaceshader",
                  "UsdPreviewSurface": "ND_UsdPreviewSurface_surfaceshader",
                  "disney_principled": "ND_disney_principled"}
_SPECIAL = {"alpha_mode": (0, 2), "useSpecularWorkflow": (0, 1), "opacityMode": (0, 1),
            "thin_film_thickness": None, "iridescence_thickness": (100.0, 900.0), "emission_luminance": (0.1, 5.0),
            "emissive_strength": (0.1, 5.0)}


def _model_inputs(nd, seed: int) -> dict:
    rng = random.Random(zlib.crc32(f"{nd.name}/{seed}".encode()))
    values = {}
    for inp in nd.inputs():
        if inp.type in ("string", "filename", "vector3") or "value" not in inp.attrs:
            continue  # normals and tangents: geometry
        name = inp.name
        if inp.type == "integer":
            lo, hi = _SPECIAL.get(name, (0, 1))
            values[name] = rng.randint(lo, hi)
        elif inp.type == "boolean":
            values[name] = rng.random() < 0.5
        elif inp.type == "float":
            lo, hi = _SPECIAL.get(name) or (0.1, 0.9)
            if name == "thin_film_thickness":
                lo, hi = (0.2, 0.9) if nd.node == "open_pbr_surface" else (100.0, 900.0)
            if name.lower().endswith("ior"):
                lo, hi = 1.2, 2.2
            values[name] = rng.uniform(lo, hi)
        else:
            values[name] = tuple(rng.uniform(0.1, 0.9) for _ in range(3))
    return values


def _measure(material, node_name: str, socket_ids: list[str], target: str = "bsdf") -> dict:
    """What arrives at a recipe group's Principled BSDF sockets, in the material itself (so values and links
    into the group node count): in a copy of the material, the group node gets a copy of its group with one
    more output carrying that socket's source, shown through Emission."""
    import bpy

    out = {}
    for ident in socket_ids:
        mat = material.copy()
        tree = mat.node_tree
        instance = tree.nodes[node_name]
        sock = next((s for s in instance.node_tree.nodes[target].inputs if s.identifier == ident), None)
        if sock is None:  # a socket this Blender lacks (Thin Wall before 5.3)
            bpy.data.materials.remove(mat)
            continue
        if not sock.is_linked:
            value = sock.default_value
            out[ident] = tuple(value)[:3] if hasattr(value, "__len__") else float(value)
            bpy.data.materials.remove(mat)
            continue
        probe = instance.node_tree.copy()
        item = probe.interface.new_socket("probe", in_out="OUTPUT", socket_type="NodeSocketColor")
        link = sock.links[0]
        src = next(s for s in probe.nodes[link.from_node.name].outputs if s.identifier == link.from_socket.identifier)
        gout = next(n for n in probe.nodes if n.bl_idname == "NodeGroupOutput")
        probe.links.new(src, next(s for s in gout.inputs if s.identifier == item.identifier))
        values = {s.identifier: s.default_value[:] if hasattr(s.default_value, "__len__") else s.default_value
                  for s in instance.inputs if hasattr(s, "default_value")}
        instance.node_tree = probe
        for s in instance.inputs:
            if s.identifier in values:
                s.default_value = values[s.identifier]
        emission = tree.nodes.new("ShaderNodeEmission")
        emission.inputs["Strength"].default_value = 1.0
        tree.links.new(next(s for s in instance.outputs if s.identifier == item.identifier), emission.inputs["Color"])
        output = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
        tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
        rendered, _ = _render(mat)
        px = rendered.pixel(1, 1)[:3]
        out[ident] = px if link.from_socket.type in ("RGBA", "VECTOR") else px[0]
        bpy.data.materials.remove(mat)
        bpy.data.node_groups.remove(probe)
    return out


MODEL_CASES = [(m, s) for m in MODEL_NODEDEFS for s in range(2)]


@pytest.mark.parametrize(("model", "seed"), MODEL_CASES, ids=[f"{m}-{s}" for m, s in MODEL_CASES])
def test_principled_recipe_computes_the_conversion(model, seed):
    sf = _sf()
    nd = _library().nodedefs[MODEL_NODEDEFS[model]]
    values = _model_inputs(nd, seed)
    types = {i.name: i.type for i in nd.inputs()}
    ins = "".join(f'<input name="{k}" type="{types[k]}" value="{_fmt(v)}" />' for k, v in values.items())
    text = (f'<?xml version="1.0"?>\n<materialx version="1.39"><{nd.node} name="S" type="surfaceshader">{ins}'
            f'</{nd.node}><surfacematerial name="M" type="material"><input name="surfaceshader" '
            f'type="surfaceshader" nodename="S" /></surfacematerial></materialx>')
    report, result = _import(text)
    assert not report.unsupported
    want = sf.to_principled(model, {**nodedef_values(nd), **values})
    assert want, "nothing to compare"
    got = _measure(result.materials["material:M"], "S", sorted(want))
    for ident, value in want.items():
        if ident not in got:  # a Principled socket this Blender lacks
            continue
        value = value if isinstance(value, tuple) else (value,)
        shown = got[ident] if isinstance(got[ident], tuple) else (got[ident],)
        if ident in ("Base Color", "Specular Tint", "Coat Tint", "Sheen Tint", "Emission Color"):
            value = tuple(max(v, 0.0) for v in value)
        assert _close(shown, value, 2e-4), f"{model} {ident}: Blender {shown}, surfaces.py {value}"


# -- structure ------------------------------------------------------------------------------------------------------
def _closure_doc(category: str, inputs: dict, out_type: str = "BSDF", slot: str = "bsdf", node_type=None) -> str:
    ins = "".join(f'<input name="{k}" type="{t}" value="{v}" />' for k, (t, v) in inputs.items())
    return (f'<?xml version="1.0"?>\n<materialx version="1.39">'
            f'<{category} name="c" type="{node_type or out_type}">{ins}</{category}>'
            f'<surface name="s" type="surfaceshader"><input name="{slot}" type="{out_type}" nodename="c" /></surface>'
            f'<surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            f'nodename="s" /></surfacematerial></materialx>')


STRUCTURE = [  # category, inputs, output type, slot, expected bl_idname (native) or node inside the group
    ("uniform_edf", {"color": ("color3", "0.3, 0.6, 0.9")}, "EDF", "edf", "ShaderNodeEmission", None),
    ("measured_edf", {}, "EDF", "edf", "ShaderNodeEmission", None),
    ("layer", {}, "BSDF", "bsdf", "ShaderNodeAddShader", None),
    ("oren_nayar_diffuse_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeBsdfDiffuse"),
    ("conductor_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeBsdfMetallic"),
    ("sheen_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeBsdfSheen"),
    ("subsurface_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeSubsurfaceScattering"),
    ("chiang_hair_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeBsdfHairPrincipled"),
    ("translucent_bsdf", {}, "BSDF", "bsdf", "ShaderNodeGroup", "ShaderNodeBsdfTranslucent"),
]


@pytest.mark.parametrize(("category", "inputs", "otype", "slot", "bl_idname", "inner"), STRUCTURE,
                         ids=[s[0] for s in STRUCTURE])
def test_structure(category, inputs, otype, slot, bl_idname, inner):
    report, result = _import(_closure_doc(category, inputs, otype, slot))
    assert not report.unsupported
    tree = result.materials["material:M"].node_tree
    node = tree.nodes["c"]
    assert node.bl_idname == bl_idname
    if inner:
        assert node.node_tree.name == f"mx/ND_{category}" and node.node_tree.get("mtlx_recipe") == 1
        assert any(n.bl_idname == inner for n in node.node_tree.nodes)
    assert tree.nodes["M"].bl_idname == "ShaderNodeOutputMaterial"
    assert tree.nodes["M"].inputs["Surface"].links[0].from_node.name == "s"


def test_native_defaults_are_materialx_defaults():
    """A native node starts from MaterialX's defaults, not Blender's (Emission strength 1, no scattering)."""
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<anisotropic_vdf name="v" type="VDF"><input name="absorption" type="vector3" value="0.5, 1, 2" />'
            '</anisotropic_vdf><volume name="vol" type="volumeshader"><input name="vdf" type="VDF" nodename="v" />'
            '</volume><volumematerial name="M" type="material"><input name="volumeshader" type="volumeshader" '
            'nodename="vol" /></volumematerial></materialx>')
    _, result = _import(text)
    tree = result.materials["material:M"].node_tree
    vdf = tree.nodes["v"]
    assert vdf.bl_idname == "ShaderNodeVolumeCoefficients"
    assert tuple(vdf.inputs["Absorption Coefficients"].default_value) == pytest.approx((0.5, 1.0, 2.0))
    assert tuple(vdf.inputs["Scatter Coefficients"].default_value) == (0.0, 0.0, 0.0)
    assert tuple(vdf.inputs["Emission Coefficients"].default_value) == (0.0, 0.0, 0.0)
    assert tree.nodes["vol"].bl_idname == "ShaderNodeAddShader"
    assert tree.nodes["M"].inputs["Volume"].links[0].from_node.name == "vol"


def test_scattering_volume_renders():
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<anisotropic_vdf name="v" type="VDF"><input name="absorption" type="vector3" value="0.1, 0.2, 0.4" />'
            '<input name="scattering" type="vector3" value="3, 3, 3" /><input name="anisotropy" type="float" '
            'value="0.3" /></anisotropic_vdf><uniform_edf name="e" type="EDF"><input name="color" type="color3" '
            'value="0.05, 0.02, 0" /></uniform_edf>'
            '<volume name="vol" type="volumeshader"><input name="vdf" type="VDF" nodename="v" />'
            '<input name="edf" type="EDF" nodename="e" /></volume><volumematerial name="M" type="material">'
            '<input name="volumeshader" type="volumeshader" nodename="vol" /></volumematerial></materialx>')
    report, result = _import(text)
    assert not report.unsupported and not unexpected_warnings(report)
    _, px = _render(result.materials["material:M"], "SPHERE", size=24, samples=8)
    assert np.isfinite(px).all() and px.max() > 0.01


def test_displacement_is_wired_to_the_material_output():
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<displacement name="d" type="displacementshader"><input name="displacement" type="float" value="0.3" />'
            '<input name="scale" type="float" value="0.5" /></displacement>'
            '<surfacematerial name="M" type="material"><input name="displacementshader" type="displacementshader" '
            'nodename="d" /></surfacematerial></materialx>')
    _, result = _import(text)
    tree = result.materials["material:M"].node_tree
    d = tree.nodes["d"]
    assert d.bl_idname == "ShaderNodeDisplacement" and d.space == "OBJECT"
    assert (d.inputs["Height"].default_value, d.inputs["Midlevel"].default_value,
            d.inputs["Scale"].default_value) == pytest.approx((0.3, 0.0, 0.5))
    assert tree.nodes["M"].inputs["Displacement"].links[0].from_node.name == "d"


def test_vector_displacement_is_tangent_space():
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<displacement name="d" type="displacementshader"><input name="scale" type="float" value="2" />'
            '</displacement><surfacematerial name="M" type="material"><input name="displacementshader" '
            'type="displacementshader" nodename="d" /></surfacematerial></materialx>')
    text = text.replace('<input name="scale"', '<input name="displacement" type="vector3" value="0.1, 0.2, 0.3" />'
                        '<input name="scale"')
    _, result = _import(text)
    d = result.materials["material:M"].node_tree.nodes["d"]
    assert d.bl_idname == "ShaderNodeVectorDisplacement" and d.space == "TANGENT"
    assert tuple(d.inputs["Vector"].default_value)[:3] == pytest.approx((0.1, 0.2, 0.3))
    assert (d.inputs["Midlevel"].default_value, d.inputs["Scale"].default_value) == pytest.approx((0.0, 2.0))


def test_lights_are_objects_not_nodes():
    from mtlx_bridge.addon.table.recipe import recipe_for, table

    for category in ("light", "point_light", "directional_light", "spot_light"):
        assert "objects" in table()[category].doc
        assert all(recipe_for(nd) is None for nd in _library().nodedefs_for(category))
    text = ('<?xml version="1.0"?><materialx version="1.39"><nodegraph name="G">'
            '<point_light name="p" type="lightshader"><input name="intensity" type="float" value="2" /></point_light>'
            '<output name="out" type="lightshader" nodename="p" /></nodegraph></materialx>')
    report, result = _import(text)
    assert report.unsupported == [] and [r["type"] for r in report.lights] == ["point_light"]
    assert not any(n.get("mtlx_category") == "point_light" for n in result.groups["G"].nodes)


def test_thin_film_is_left_out_with_a_warning_where_this_blender_lacks_it():
    """5.0+: dielectric_bsdf's thin film reaches the Glass BSDF. 4.5's Glass BSDF has no thin-film inputs: the rest
    of the recipe is built, the value stays on the group for export, and the report names each input left out."""
    from mtlx_bridge.addon.blender import compat

    inputs = {"scatter_mode": ("string", "RT"), "thinfilm_thickness": ("float", "500"),
              "thinfilm_ior": ("float", "1.4")}
    report, result = _import(_closure_doc("dielectric_bsdf", inputs))
    node = result.materials["material:M"].node_tree.nodes["c"]
    assert node.inputs["thinfilm_thickness"].default_value == pytest.approx(500.0)
    glass = [n for n in node.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfGlass"]
    assert glass, [n.bl_idname for n in node.node_tree.nodes]
    sockets = {"thinfilm_thickness": "Thin Film Thickness", "thinfilm_ior": "Thin Film IOR"}
    lacking = [s for s in sockets.values() if not compat.has_input("ShaderNodeBsdfGlass", s)]
    # Said for the inputs this instance sets (a socket fed only from the group's inputs is lost only where used).
    assert sorted(report.warnings) == sorted(
        f"c (ND_dielectric_bsdf): '{name}' is left out: this Blender's ShaderNodeBsdfGlass has no '{s}' input"
        for name, s in sockets.items() if s in lacking)
    if not lacking:
        assert all(g.inputs["Thin Film Thickness"].is_linked for g in glass)


@pytest.mark.parametrize("mode", ["R", "T", "RT"])
def test_dielectric_scatter_mode_variant(mode):
    inputs = {"roughness": ("vector2", "0.2, 0.1"), "ior": ("float", "1.7"), "tint": ("color3", "0.9, 0.8, 0.7")}
    if mode != "R":
        inputs["scatter_mode"] = ("string", mode)
    _, result = _import(_closure_doc("dielectric_bsdf", inputs))
    node = result.materials["material:M"].node_tree.nodes["c"]
    weight = node.node_tree.nodes["weight"]
    source = next(s for s in weight.inputs if s.identifier == "Shader_001").links[0].from_node
    assert source.name == mode
    expect = {"R": "ShaderNodeBsdfPrincipled", "T": "ShaderNodeBsdfRefraction", "RT": "ShaderNodeBsdfGlass"}[mode]
    assert source.bl_idname == expect
    assert node.inputs["ior"].default_value == pytest.approx(1.7)  # values survive the variant swap
    assert node.inputs["weight"].default_value == pytest.approx(1.0)  # nodedef default set by the hook
    _, px = _render(result.materials["material:M"], "SPHERE", size=24, samples=8)
    assert np.isfinite(px).all() and px.max() > 0.005


# -- closures render ----------------------------------------------------------------------------------------------
def _plane_pixel(text: str):
    report, result = _import(text)
    assert not report.unsupported and not unexpected_warnings(report), (report.unsupported, report.warnings)
    rendered, _ = _render(result.materials["material:M"])
    return rendered.pixel(1, 1)[:3]


def test_uniform_edf_emits_its_color_exactly():
    got = _plane_pixel(_closure_doc("uniform_edf", {"color": ("color3", "0.3, 0.6, 0.9")}, "EDF", "edf"))
    assert _close(got, (0.3, 0.6, 0.9))


def test_surface_opacity_is_cutout():
    text = _closure_doc("uniform_edf", {"color": ("color3", "0.4, 0.8, 1.2")}, "EDF", "edf").replace(
        '<input name="edf"', '<input name="opacity" type="float" value="0.25" /><input name="edf"')
    assert _close(_plane_pixel(text), (0.1, 0.2, 0.3))  # the black background shows through 75 %


@pytest.mark.parametrize(("values", "want"), [
    ({"emission": 2.0, "emission_color": (0.1, 0.2, 0.3)}, (0.2, 0.4, 0.6)),
    ({"emission": 1.5, "emission_color": (0.4, 0.5, 0.6), "transmission": 0.25, "opacity": 0.5},
     tuple(0.5 * 0.75 * 1.5 * c for c in (0.4, 0.5, 0.6))),
])
def test_surface_unlit_is_exact(values, want):
    ins = "".join(f'<input name="{k}" type="{"float" if isinstance(v, float) else "color3"}" value="{_fmt(v)}" />'
                  for k, v in values.items())
    text = (f'<?xml version="1.0"?><materialx version="1.39"><surface_unlit name="s" type="surfaceshader">{ins}'
            f'</surface_unlit><surfacematerial name="M" type="material"><input name="surfaceshader" '
            f'type="surfaceshader" nodename="s" /></surfacematerial></materialx>')
    assert _close(_plane_pixel(text), want)


@pytest.mark.parametrize(("inner", "outer", "tilt", "factor"), [
    (60.0, 0.0, 0.0, 1.0), (60.0, 0.0, 70.0, 0.0), (60.0, 80.0, 70.0, 0.5),
    (30.0, 90.0, 40.0, 1 - 16 / 216)])  # smoothstep(1/6) = 16/216
def test_conical_edf_cone(inner, outer, tilt, factor):
    """The camera looks down the plane's normal: tilting the normal input sets the view angle."""
    n = (math.sin(math.radians(tilt)), 0.0, math.cos(math.radians(tilt)))
    inputs = {"color": ("color3", "0.5, 1.0, 2.0"), "inner_angle": ("float", inner), "outer_angle": ("float", outer),
              "normal": ("vector3", _fmt(n))}
    got = _plane_pixel(_closure_doc("conical_edf", inputs, "EDF", "edf"))
    assert _close(got, tuple(factor * c for c in (0.5, 1.0, 2.0)), 1e-3)


def test_generalized_schlick_edf_factor():
    """Seen along the normal the Schlick factor is color0: the base emission is scaled by its mean."""
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<uniform_edf name="e" type="EDF"><input name="color" type="color3" value="1, 0.5, 0.25" /></uniform_edf>'
            '<generalized_schlick_edf name="c" type="EDF"><input name="color0" type="color3" value="0.2, 0.4, 0.6" />'
            '<input name="color90" type="color3" value="1, 1, 1" /><input name="exponent" type="float" value="2" />'
            '<input name="base" type="EDF" nodename="e" /></generalized_schlick_edf>'
            '<surface name="s" type="surfaceshader"><input name="edf" type="EDF" nodename="c" /></surface>'
            '<surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            'nodename="s" /></surfacematerial></materialx>')
    assert _close(_plane_pixel(text), (0.4, 0.2, 0.1), 1e-4)


CLOSURES = [
    ("oren_nayar_diffuse_bsdf", {"color": ("color3", "0.8, 0.5, 0.2"), "roughness": ("float", "0.5")}),
    ("burley_diffuse_bsdf", {"color": ("color3", "0.8, 0.5, 0.2"), "roughness": ("float", "0.5")}),
    ("translucent_bsdf", {"color": ("color3", "0.8, 0.5, 0.2")}),
    ("dielectric_bsdf", {"roughness": ("vector2", "0.2, 0.2")}),
    ("conductor_bsdf", {"roughness": ("vector2", "0.3, 0.1")}),
    ("generalized_schlick_bsdf", {"color0": ("color3", "0.9, 0.6, 0.3"), "roughness": ("vector2", "0.2, 0.2")}),
    ("generalized_schlick_bsdf", {"color0": ("color3", "0.04, 0.04, 0.04"), "scatter_mode": ("string", "RT")}),
    ("subsurface_bsdf", {"color": ("color3", "0.8, 0.5, 0.2"), "radius": ("color3", "0.1, 0.05, 0.02")}),
    ("sheen_bsdf", {"color": ("color3", "0.8, 0.5, 0.2")}),
    ("chiang_hair_bsdf", {"absorption_coefficient": ("vector3", "0.2, 0.5, 1.0")}),
]


@pytest.mark.parametrize(("category", "inputs"), CLOSURES, ids=[f"{c}-{i}" for i, (c, _) in enumerate(CLOSURES)])
def test_closure_renders_lit(category, inputs):
    report, result = _import(_closure_doc(category, inputs))
    assert not report.unsupported and not unexpected_warnings(report)
    _, px = _render(result.materials["material:M"], "SPHERE", size=24, samples=8)
    assert np.isfinite(px).all()
    assert px.max() > 0.01, f"{category} rendered black"


def test_layer_over_diffuse_renders():
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            '<dielectric_bsdf name="top" type="BSDF"><input name="roughness" type="vector2" value="0.1, 0.1" />'
            '</dielectric_bsdf><oren_nayar_diffuse_bsdf name="base" type="BSDF" />'
            '<layer name="c" type="BSDF"><input name="top" type="BSDF" nodename="top" />'
            '<input name="base" type="BSDF" nodename="base" /></layer>'
            '<surface name="s" type="surfaceshader"><input name="bsdf" type="BSDF" nodename="c" /></surface>'
            '<surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            'nodename="s" /></surfacematerial></materialx>')
    _, result = _import(text)
    node = result.materials["material:M"].node_tree.nodes["c"]
    assert node.bl_idname == "ShaderNodeAddShader"
    assert [s.links[0].from_node.name for s in node.inputs if s.is_linked] == ["top", "base"]
    _, px = _render(result.materials["material:M"], "SPHERE", size=24, samples=8)
    assert np.isfinite(px).all() and px.mean() > 0.01


@pytest.mark.parametrize(("category", "inputs", "target", "want"), [
    ("oren_nayar_diffuse_bsdf", {"roughness": ("float", "0.5")}, "bsdf",
     {"Roughness": 0.45 * 0.25 / 0.34 / (1 - 0.5 * 0.25 / 0.58)}),
    ("oren_nayar_diffuse_bsdf", {"roughness": ("float", "0.5"), "energy_compensation": ("boolean", "true")}, "bsdf",
     {"Roughness": 0.5}),
    ("dielectric_bsdf", {"roughness": ("vector2", "0.09, 0.0225"), "ior": ("float", "1.6")}, "R",
     {"Roughness": math.sqrt(0.045), "Anisotropic": 0.75 / 0.9, "Anisotropic Rotation": 0.0, "IOR": 1.6}),
    ("conductor_bsdf", {"roughness": ("vector2", "0.0225, 0.09")}, "bsdf",
     {"Roughness": math.sqrt(0.045), "Anisotropy": 0.75 / 0.9, "Rotation": 0.25}),
    ("chiang_hair_bsdf", {"roughness_R": ("vector2", "0.04, 0.3"), "cuticle_angle": ("float", "0.6")}, "bsdf",
     {"Offset": 0.1 * math.pi}),
])
def test_closure_parameter_conversions(category, inputs, target, want):
    """What the closure's Blender node receives, measured in the built recipe group."""
    sf = _sf()
    if category == "chiang_hair_bsdf":
        want = {**want, "Roughness": sf.chiang_variance_to_blender(0.04), "Radial Roughness":
                sf.chiang_scale_to_blender(0.3)}
    _, result = _import(_closure_doc(category, inputs))
    got = _measure(result.materials["material:M"], "c", sorted(want), target)
    for ident, value in want.items():
        assert got[ident] == pytest.approx(value, abs=1e-4), ident


def test_approximations_are_reported_at_info_level():
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.errors import Severity
    from mtlx_bridge.mtlx_core.read import read_string

    doc = read_string(_closure_doc("sheen_bsdf", {}), "case.mtlx")
    issues = plan_document(doc, _library()).issues
    infos = [i for i in issues if i.severity is Severity.INFO]
    assert any("sheen_bsdf" in str(i) and "zeltner" in str(i) for i in infos), issues
    exact = plan_document(read_string(_closure_doc("uniform_edf", {}, "EDF", "edf"), "c.mtlx"), _library()).issues
    assert not [i for i in exact if i.severity is Severity.INFO]


# -- the nested-nodegraph material and the corpus Examples -------------------------------------------------------
def _reaches(group, from_input: str, to_node: str, to_socket: str) -> bool:
    """Whether the group input named from_input feeds to_node.to_socket (through any internal nodes)."""
    stack = [next(n for n in group.nodes if n.bl_idname == "NodeGroupInput")]
    gin_socket = next(s for s in stack[0].outputs if s.name == from_input)
    frontier = [link.to_socket for link in gin_socket.links]
    seen = set()
    while frontier:
        sock = frontier.pop()
        if sock.node.name == to_node and sock.identifier == to_socket:
            return True
        if sock.node.name in seen:
            continue
        seen.add(sock.node.name)
        for out in sock.node.outputs:
            frontier.extend(link.to_socket for link in out.links)
    return False


def test_nested_material():
    report, result = import_text((SAMPLES / "nested_material.mtlx").read_text(), "nested_material.mtlx",
                                 str(SAMPLES))
    assert result is not None and not report.unsupported, report.errors
    mat = result.materials["material:M_nested"]
    tree = mat.node_tree
    sr = tree.nodes["SR_nested"]
    # standard_surface 1.0.1, the default version, matched through its inherit= of 1.0.0
    assert sr.bl_idname == "ShaderNodeGroup" and sr.node_tree.name == "mx/ND_standard_surface_surfaceshader"
    assert [n.bl_idname for n in sr.node_tree.nodes if n.name == "bsdf"] == ["ShaderNodeBsdfPrincipled"]
    links = {s.name: (s.links[0].from_node.name, s.links[0].from_socket.name) for s in sr.inputs if s.is_linked}
    geometric = {k: v for k, v in links.items() if v[0].startswith("SR_nested__")}  # unset Nworld/Tworld inputs
    assert set(geometric) <= {"normal", "tangent", "coat_normal"}
    assert {k: v for k, v in links.items() if k not in geometric} == {
        "base_color": ("shadingNG", "baseColorOut"), "specular_roughness": ("shadingNG", "roughnessOut")}
    assert tree.nodes["shadingNG"].node_tree is result.groups["shadingNG"]
    assert _reaches(sr.node_tree, "base_color", "bsdf", "Base Color")
    assert _reaches(sr.node_tree, "specular_roughness", "bsdf", "Roughness")
    assert tree.nodes["M_nested"].inputs["Surface"].links[0].from_node.name == "SR_nested"
    assert sr.inputs["base"].default_value == pytest.approx(1.0)
    assert sr.inputs["specular"].default_value == pytest.approx(1.0)  # nodedef default, not the group's 0
    # The value Principled receives: base (1) times the nested graph's colour (0.64, 0.32, 0.16).
    measured = _measure(mat, "SR_nested", ["Base Color", "Roughness"])
    assert _close(measured["Base Color"], (0.64, 0.32, 0.16))
    assert measured["Roughness"] == pytest.approx(0.35, abs=1e-5)
    _, px = _render(mat, "SPHERE", size=48, samples=16)
    assert np.isfinite(px).all()
    lit = px[px.sum(axis=2) > 0.05]
    assert len(lit) > 100, "the sphere is not lit"
    r, g, b = lit.mean(axis=0)
    assert r > g > b, (r, g, b)  # the orange of the nested graph reached the Principled BSDF


EXAMPLE_DIRS = ("StandardSurface", "OpenPbr", "GltfPbr", "UsdPreviewSurface", "DisneyPrincipled", "SimpleHair")
EXAMPLES = sorted(p for d in EXAMPLE_DIRS for p in (CORPUS / "resources" / "Materials" / "Examples" / d).glob("*.mtlx"))
MODEL_OF_DIR = {"StandardSurface": "standard_surface", "OpenPbr": "open_pbr_surface", "GltfPbr": "gltf_pbr",
                "UsdPreviewSurface": "UsdPreviewSurface", "DisneyPrincipled": "disney_principled"}


@pytest.mark.skipif(not EXAMPLES, reason="../shared/corpus/materialx is not present")
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_material(path: Path):
    report, result = import_text(path.read_text(), path.name, str(path.parent))
    assert result is not None, report.errors
    mine = _shading_categories()
    assert [u for u in report.unsupported if u["category"] in mine] == []
    model = MODEL_OF_DIR.get(path.parent.name)
    for mat in result.materials.values():
        if model is not None:
            groups = [n.node_tree for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeGroup" and n.node_tree
                      and n.node_tree.get("mtlx_recipe")]
            assert any(any(x.bl_idname == "ShaderNodeBsdfPrincipled" for x in g.nodes) for g in groups), mat.name
        _, px = _render(mat, "SPHERE", size=16, samples=4, world=0.5)
        assert np.isfinite(px).all(), mat.name
        assert px.max() > 0.005, f"{mat.name} rendered black"


@pytest.mark.parametrize("thin", [False, True])
def test_a_socket_this_blender_lacks_is_warned_only_where_used(thin):
    """OpenPBR's geometry_thin_walled feeds the Principled BSDF's Thin Wall, which only Blender 5.3 has. Left at
    its default nothing is lost, so nothing is said; set, the import says it is left out (older Blenders)."""
    import bpy

    reset_blender()
    value = ' value="true"' if thin else ""
    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n'
            f'  <open_pbr_surface name="S" type="surfaceshader"><input name="geometry_thin_walled" type="boolean"'
            f'{value} /></open_pbr_surface>\n'
            '  <surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            'nodename="S" /></surfacematerial>\n</materialx>\n') if thin else (
            '<?xml version="1.0"?>\n<materialx version="1.39">\n'
            '  <open_pbr_surface name="S" type="surfaceshader" />\n'
            '  <surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            'nodename="S" /></surfacematerial>\n</materialx>\n')
    report, _ = _import(text)
    said = [w for w in report.warnings if "Thin Wall" in w]
    has_socket = "Thin Wall" in {s.identifier for s in bpy.data.node_groups.new("probe", "ShaderNodeTree").nodes.new(
        "ShaderNodeBsdfPrincipled").inputs}
    assert len(said) == (1 if thin and not has_socket else 0), report.warnings


@pytest.mark.parametrize("tint", [(0.5, 0.5, 0.5), (0.9, 0.6, 0.4)])
def test_closure_tinted_by_a_colour(tint):
    """multiply_edfC (and bsdfC): the tint goes into the closure's colour (imp/tint.py), exact for grey and coloured
    tints alike (the luminance weight it replaces scored 21 dB for this tint on an EDF, against MaterialX's OSL);
    tests/bpy/test_tint.py has the cases that keep the luminance weight."""
    colour = (0.8, 0.45, 0.25)
    text = ('<?xml version="1.0"?><materialx version="1.39">'
            f'<uniform_edf name="e" type="EDF"><input name="color" type="color3" value="{_fmt(colour)}" />'
            f'</uniform_edf><multiply name="t" type="EDF"><input name="in1" type="EDF" nodename="e" />'
            f'<input name="in2" type="color3" value="{_fmt(tint)}" /></multiply>'
            '<surface name="s" type="surfaceshader"><input name="edf" type="EDF" nodename="t" /></surface>'
            '<surfacematerial name="M" type="material"><input name="surfaceshader" type="surfaceshader" '
            'nodename="s" /></surfacematerial></materialx>')
    report, result = _import(text)
    assert not report.unsupported
    _, px = _render(result.materials["material:M"])
    assert np.abs(px - np.array(colour) * np.array(tint)).max() < 1e-4
    said = "\n".join(report.info)
    assert "closure tints: 1 of 1" in said and "can't tint a closure" not in said, said


USD_GLASS = """<?xml version="1.0"?>
<materialx version="1.39">
  <UsdPreviewSurface name="SR_glass" type="surfaceshader">
    <input name="diffuseColor" type="color3" value="{diffuse}" />
    <input name="roughness" type="float" value="0.01" />
    <input name="opacity" type="float" value="{opacity}" />
    <input name="ior" type="float" value="1.52" />
  </UsdPreviewSurface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_glass" />
  </surfacematerial>
</materialx>
"""


def test_usd_preview_glass_is_clear_whatever_its_diffuse_colour():
    """UsdPreviewSurface's opacity < 1 (no threshold) mixes in a dielectric transmission of tint 1: at opacity 0
    the diffuse colour has no part in it, so a black and a white diffuseColor render the same clear glass
    (Principled tints transmission by Base Color: ours rendered a black sphere for the corpus's glass). At
    opacity 1 the diffuse colour shows as it is."""
    renders = {}
    for diffuse in ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
        for opacity in (0.0, 1.0):
            _, result = _import(USD_GLASS.format(diffuse=_fmt(diffuse), opacity=_fmt(opacity)))
            _, px = _render(result.materials["material:M"], shape="SPHERE", size=16, samples=16, world=0.5)
            renders[diffuse, opacity] = px
    clear_black, clear_white = renders[(0.0, 0.0, 0.0), 0.0], renders[(1.0, 1.0, 1.0), 0.0]
    assert np.abs(clear_black - clear_white).max() < 1e-5
    assert clear_black.mean() > 2.0 * renders[(0.0, 0.0, 0.0), 1.0].mean()  # the grey world through the glass
    assert renders[(1.0, 1.0, 1.0), 1.0].mean() > 2.0 * renders[(0.0, 0.0, 0.0), 1.0].mean()
