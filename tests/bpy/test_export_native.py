"""Blender-native materials -> MaterialX -> Blender: hand-built materials (nested groups three levels deep with
several outputs, a group used twice, Math, Mix, Map Range, Clamp, Invert, Gamma, RGB to BW, Separate/Combine,
RGB and Value nodes, an implicit colour -> float link) feeding a Principled BSDF, an Image Texture through
Texture Coordinate and Mapping, and an Emission material export with both surface models; the documents
validate (our core, and PyMaterialX once flattened); re-importing gives the same group nesting and renders the
same: graph outputs and emission materials within 1e-4 on the exact-colour plane, the Principled material on a
lit sphere within PRINCIPLED_TOLERANCE (relative above 1).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, reset_blender

pytestmark = pytest.mark.bpy

CHECKER = ROOT / "samples" / "textures" / "checker.png"
# Principled -> open_pbr/standard -> Principled gives back the same socket values here (see
# test_principled_values_come_back), so the sphere renders differ only by float rounding in the conversions,
# which a specular highlight amplifies: relative to the pixel above 1 (measured: 2e-5 on 5.0; on 4.5, 1.01e-4
# relative at a 5.39 highlight, absolute 5.5e-4, every pixel below 1 within 7.2e-5).
PRINCIPLED_TOLERANCE = 2e-4


def export(path, materials=(), groups=(), **options):
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx

    return export_materialx(path, materials, groups, ExportOptions(**options))


# -- building the Blender side -------------------------------------------------------------------------------
def _group(name, inputs, outputs):
    import bpy

    g = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for n, t in outputs:
        g.interface.new_socket(n, in_out="OUTPUT", socket_type=t)
    for n, t, default in inputs:
        item = g.interface.new_socket(n, in_out="INPUT", socket_type=t)
        item.default_value = default
    return g, g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")


def _new(tree, idname, name=None, **props):
    node = tree.nodes.new(idname)
    if name:
        node.name = name
    for key, value in props.items():
        setattr(node, key, value)
    return node


def _in(node, ident):
    return next(s for s in node.inputs if s.identifier == ident)


def _out(node, ident):
    return next(s for s in node.outputs if s.identifier == ident)


def _link(tree, src, dst):
    tree.links.new(src, dst)


def build_groups():
    """leaf(a, c) -> (sum, tint); mid(x) uses leaf twice -> (color, value); top(x) uses mid and many native
    nodes -> (color, value, vec)."""
    f, c = "NodeSocketFloat", "NodeSocketColor"
    leaf, gin, gout = _group("leaf", [("a", f, 0.0), ("c", c, (1, 1, 1, 1))], [("sum", f), ("tint", c)])
    add = _new(leaf, "ShaderNodeMath", "add", operation="ADD")
    _in(add, "Value_001").default_value = 0.25
    mul = _new(leaf, "ShaderNodeVectorMath", "tint", operation="MULTIPLY")
    _in(mul, "Vector_001").default_value = (0.5, 0.75, 1.0)
    _link(leaf, gin.outputs["a"], _in(add, "Value"))
    _link(leaf, gin.outputs["c"], _in(mul, "Vector"))
    _link(leaf, add.outputs[0], gout.inputs["sum"])
    _link(leaf, mul.outputs[0], gout.inputs["tint"])

    mid, gin, gout = _group("mid", [("x", f, 0.3)], [("color", c), ("value", f)])
    first, second = _new(mid, "ShaderNodeGroup", "leafA"), _new(mid, "ShaderNodeGroup", "leafB")
    first.node_tree = second.node_tree = leaf
    first.inputs["c"].default_value = (0.2, 0.4, 0.6, 1.0)
    second.inputs["c"].default_value = (0.8, 0.1, 0.3, 1.0)
    second.inputs["a"].default_value = 0.5
    _link(mid, gin.outputs["x"], first.inputs["a"])
    blend = _new(mid, "ShaderNodeMix", "blend", data_type="RGBA")
    _in(blend, "Factor_Float").default_value = 0.3
    _link(mid, first.outputs["tint"], _in(blend, "A_Color"))
    _link(mid, second.outputs["tint"], _in(blend, "B_Color"))
    prod = _new(mid, "ShaderNodeMath", "prod", operation="MULTIPLY")
    _link(mid, first.outputs["sum"], _in(prod, "Value"))
    _link(mid, second.outputs["sum"], _in(prod, "Value_001"))
    _link(mid, _out(blend, "Result_Color"), gout.inputs["color"])
    _link(mid, prod.outputs[0], gout.inputs["value"])

    top, gin, gout = _group("top", [("x", f, 0.3)], [("color", c), ("value", f), ("vec", "NodeSocketVector")])
    inner = _new(top, "ShaderNodeGroup", "mid")
    inner.node_tree = mid
    _link(top, gin.outputs["x"], inner.inputs["x"])
    inv = _new(top, "ShaderNodeInvert", "inv")
    _in(inv, "Fac").default_value = 0.6
    _link(top, inner.outputs["color"], _in(inv, "Color"))
    gam = _new(top, "ShaderNodeGamma", "gam")
    _in(gam, "Gamma").default_value = 1.5
    _link(top, inv.outputs[0], _in(gam, "Color"))
    rgb = _new(top, "ShaderNodeRGB", "rgb")
    rgb.outputs[0].default_value = (0.9, 0.2, 0.4, 1.0)
    tint = _new(top, "ShaderNodeMix", "tint", data_type="RGBA", blend_type="MULTIPLY", clamp_result=True)
    _in(tint, "Factor_Float").default_value = 0.7
    _link(top, gam.outputs[0], _in(tint, "A_Color"))
    _link(top, rgb.outputs[0], _in(tint, "B_Color"))
    _link(top, _out(tint, "Result_Color"), gout.inputs["color"])
    bw = _new(top, "ShaderNodeRGBToBW", "bw")
    _link(top, _out(tint, "Result_Color"), bw.inputs[0])
    remap = _new(top, "ShaderNodeMapRange", "remap")  # linear, clamped: Blender's defaults
    _in(remap, "To Min").default_value, _in(remap, "To Max").default_value = 0.2, 0.9
    _in(remap, "From Max").default_value = 0.8
    _link(top, inner.outputs["value"], _in(remap, "Value"))
    clamp = _new(top, "ShaderNodeClamp", "clamp", clamp_type="RANGE")
    _in(clamp, "Min").default_value, _in(clamp, "Max").default_value = 0.8, 0.1
    _link(top, bw.outputs[0], _in(clamp, "Value"))
    amount = _new(top, "ShaderNodeValue", "amount")
    amount.outputs[0].default_value = 0.35
    total = _new(top, "ShaderNodeMath", "total", operation="ADD")
    _link(top, _out(remap, "Result"), _in(total, "Value"))
    _link(top, clamp.outputs[0], _in(total, "Value_001"))
    scaled = _new(top, "ShaderNodeMath", "scaled", operation="MULTIPLY", use_clamp=True)
    _link(top, total.outputs[0], _in(scaled, "Value"))
    _link(top, amount.outputs[0], _in(scaled, "Value_001"))
    luma = _new(top, "ShaderNodeMath", "luma", operation="SUBTRACT")  # a colour into a float: luminance
    _link(top, rgb.outputs[0], _in(luma, "Value"))
    _link(top, amount.outputs[0], _in(luma, "Value_001"))
    value = _new(top, "ShaderNodeMath", "value", operation="ADD")
    _link(top, scaled.outputs[0], _in(value, "Value"))
    _link(top, luma.outputs[0], _in(value, "Value_001"))
    _link(top, value.outputs[0], gout.inputs["value"])
    sep = _new(top, "ShaderNodeSeparateColor", "sep")
    _link(top, gam.outputs[0], sep.inputs[0])
    comb = _new(top, "ShaderNodeCombineXYZ", "comb")
    _link(top, sep.outputs["Red"], comb.inputs["X"])
    _link(top, _out(remap, "Result"), comb.inputs["Y"])
    _link(top, sep.outputs["Blue"], comb.inputs["Z"])
    _link(top, comb.outputs[0], gout.inputs["vec"])
    _build_mapped(top, gout, comb, luma)
    return {"leaf": leaf, "mid": mid, "top": top}


def _build_mapped(top, gout, comb, luma):
    """Mappings (texture and point types, all three rotations), smoothstep Map Range, Mix with linked (clamped)
    factors, Vector Math Scale and a vector -> float link (an average)."""
    top.interface.new_socket("mapped", in_out="OUTPUT", socket_type="NodeSocketVector")
    inverse = _new(top, "ShaderNodeMapping", "inverse", vector_type="TEXTURE")
    _in(inverse, "Location").default_value = (0.1, -0.2, 0.3)
    _in(inverse, "Rotation").default_value = (0.2, 0.1, 0.4)
    _in(inverse, "Scale").default_value = (1.5, 2.0, 0.5)
    _link(top, comb.outputs[0], _in(inverse, "Vector"))
    forward = _new(top, "ShaderNodeMapping", "forward")
    _in(forward, "Location").default_value = (0.05, 0.0, 0.0)
    _in(forward, "Rotation").default_value = (0.3, -0.2, 0.5)
    _in(forward, "Scale").default_value = (0.5, 1.0, 2.0)
    _link(top, inverse.outputs[0], _in(forward, "Vector"))
    smooth = _new(top, "ShaderNodeMapRange", "smooth", interpolation_type="SMOOTHSTEP")
    _in(smooth, "To Min").default_value, _in(smooth, "To Max").default_value = -0.5, 1.5
    _link(top, luma.outputs[0], _in(smooth, "Value"))
    mixv = _new(top, "ShaderNodeMix", "mixv", data_type="VECTOR", factor_mode="NON_UNIFORM")
    _in(mixv, "B_Vector").default_value = (1.0, 0.5, 0.2)
    _link(top, forward.outputs[0], _in(mixv, "Factor_Vector"))
    _link(top, comb.outputs[0], _in(mixv, "A_Vector"))
    mixf = _new(top, "ShaderNodeMix", "mixf")
    _in(mixf, "A_Float").default_value, _in(mixf, "B_Float").default_value = 0.1, 0.9
    _link(top, _out(smooth, "Result"), _in(mixf, "Factor_Float"))
    avg = _new(top, "ShaderNodeMath", "avg", operation="MULTIPLY")  # a vector into a float: the average
    _in(avg, "Value_001").default_value = 2.0
    _link(top, _out(mixv, "Result_Vector"), _in(avg, "Value"))
    both = _new(top, "ShaderNodeMath", "both", operation="ADD")
    _link(top, avg.outputs[0], _in(both, "Value"))
    _link(top, _out(mixf, "Result_Float"), _in(both, "Value_001"))
    scale = _new(top, "ShaderNodeVectorMath", "scale", operation="SCALE")
    _link(top, _out(mixv, "Result_Vector"), _in(scale, "Vector"))
    _link(top, both.outputs[0], _in(scale, "Scale"))
    _link(top, scale.outputs[0], gout.inputs["mapped"])


def _material(name):
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    mat.node_tree.nodes.clear()
    return mat, mat.node_tree, mat.node_tree.nodes.new("ShaderNodeOutputMaterial")


def build_materials(groups):
    painted, t, out = _material("Painted")
    top = _new(t, "ShaderNodeGroup", "top")
    top.node_tree = groups["top"]
    mid2 = _new(t, "ShaderNodeGroup", "mid2")
    mid2.node_tree = groups["mid"]
    bsdf = _new(t, "ShaderNodeBsdfPrincipled", "Principled")
    # The exact domain of the conversions: no coat, no anisotropy, Specular IOR Level 0.5, one Base Color. Some
    # transmission: its tint is the linked Base Color's root in MaterialX (squared again on import).
    for ident, value in {"Metallic": 0.2, "IOR": 1.45, "Specular Tint": (0.9, 0.95, 1.0, 1.0),
                         "Emission Strength": 0.5, "Diffuse Roughness": 0.3, "Transmission Weight": 0.4}.items():
        _in(bsdf, ident).default_value = value
    rough = _new(t, "ShaderNodeMath", "rough", operation="MULTIPLY")
    _in(rough, "Value_001").default_value = 0.8
    _link(t, top.outputs["color"], _in(bsdf, "Base Color"))
    _link(t, top.outputs["value"], _in(rough, "Value"))
    _link(t, rough.outputs[0], _in(bsdf, "Roughness"))
    _link(t, mid2.outputs["color"], _in(bsdf, "Emission Color"))
    _link(t, bsdf.outputs[0], out.inputs["Surface"])

    textured, t, out = _material("Textured")
    coords = _new(t, "ShaderNodeTexCoord", "coords")
    place = _new(t, "ShaderNodeMapping", "place")
    _in(place, "Scale").default_value = (2.0, 2.0, 1.0)
    _in(place, "Rotation").default_value = (0.0, 0.0, 0.3)
    _in(place, "Location").default_value = (0.1, 0.0, 0.0)
    tex = _new(t, "ShaderNodeTexImage", "checker", interpolation="Closest")
    import bpy

    tex.image = bpy.data.images.load(str(CHECKER))
    glow = _new(t, "ShaderNodeEmission", "glow")
    _link(t, coords.outputs["UV"], _in(place, "Vector"))
    _link(t, place.outputs[0], _in(tex, "Vector"))
    _link(t, _out(tex, "Color"), _in(glow, "Color"))
    _link(t, glow.outputs[0], out.inputs["Surface"])

    lamp, t, out = _material("Glow")
    rgb = _new(t, "ShaderNodeRGB", "shade")
    rgb.outputs[0].default_value = (0.2, 0.7, 0.4, 1.0)
    glow = _new(t, "ShaderNodeEmission", "emit")
    _in(glow, "Strength").default_value = 2.5
    _link(t, rgb.outputs[0], _in(glow, "Color"))
    _link(t, glow.outputs[0], out.inputs["Surface"])
    return {"Painted": painted, "Textured": textured, "Glow": lamp}


def nesting(tree) -> list[str]:
    """Paths of the group nodes standing for nested graphs (not recipe or definition groups), by node name."""
    out, stack = [], [(tree, "")]
    while stack:
        t, prefix = stack.pop()
        for node in t.nodes:
            if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None and \
                    not node.node_tree.name.startswith("mx/"):
                out.append(f"{prefix}/{node.name}")
                stack.append((node.node_tree, out[-1]))
    return sorted(out)


def _pixels_plane(mat, size=8):
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    return render(setup_recipe_scene(mat, size=size)).pixels


def _pixels_sphere(mat):
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    return render(setup_recipe_scene(mat, size=24, samples=8, shape="SPHERE")).pixels


def _graph_pixels(group) -> dict[str, list[float]]:
    from mtlx_bridge.addon.tools.preview import render_group_output

    outs = [i.name for i in group.interface.items_tree if i.item_type == "SOCKET" and i.in_out == "OUTPUT"]
    return {name: render_group_output(group, name, size=4).pixels for name in outs}


def _worst(a, b) -> float:
    return max(abs(x - y) for x, y in zip(a, b, strict=True))


def _worst_relative(a, b) -> float:
    """Like _worst, relative to the value where it is above 1 (a lit sphere's highlights)."""
    return max(abs(x - y) / max(1.0, abs(y)) for x, y in zip(a, b, strict=True))


def _validate(path: Path) -> None:
    from mtlx_bridge.mtlx_core.flatten import flatten_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.validate import validate_document
    from mtlx_bridge.mtlx_core.write import write_file

    library = load_library()
    doc = read_file(path)
    errors = [str(i) for i in validate_document(doc, library) if i.severity.value == "error"]
    assert errors == []
    mx = pytest.importorskip("MaterialX")
    flat = path.with_name(path.stem + "_flat.mtlx")
    write_file(flatten_document(doc, library), flat)
    mdoc = mx.createDocument()
    mx.readFromXmlFile(mdoc, str(flat))
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    mdoc.setDataLibrary(lib)
    valid, message = mdoc.validate()
    assert valid, message


# -- the round trip ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("surface", ["open_pbr", "standard"])
def test_native_materials_round_trip(tmp_path, surface):
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    groups = build_groups()
    mats = build_materials(groups)
    before_nesting = {n: nesting(m.node_tree) for n, m in mats.items()}
    before_graphs = {n: _graph_pixels(g) for n, g in (("top", groups["top"]), ("mid2", groups["mid"]))}
    before_plane = {n: _pixels_plane(mats[n]) for n in ("Textured", "Glow")}
    before_sphere = _pixels_sphere(mats["Painted"])
    natives = {re.sub(r"[^A-Za-z0-9_]", "_", n.name) for t in [*(m.node_tree for m in mats.values()),
                                                                *groups.values()]
               for n in t.nodes if n.bl_idname != "ShaderNodeGroup"}
    out = tmp_path / "export" / f"native_{surface}.mtlx"
    out.parent.mkdir()
    report = export(out, list(mats.values()), surface=surface)
    assert report.unsupported == [] and report.errors == [], report.as_dict()
    assert not [w for w in report.warnings if "Principled" in w], report.warnings

    doc = read_file(out)
    category = {"open_pbr": "open_pbr_surface", "standard": "standard_surface"}[surface]
    shader = doc.child("Principled")
    assert shader.tag == category
    assert (shader.input("base_color").get("nodegraph"), shader.input("base_color").get("output")) == ("top", "color")
    assert shader.input("specular_roughness").get("nodename") == "rough"
    assert doc.child("Painted").input("surfaceshader").get("nodename") == "Principled"
    assert doc.child("glow").tag == doc.child("emit").tag == "surface_unlit"
    assert doc.child("top").child("mid").child("leafA").tag == "nodegraph"
    image = doc.child("checker")
    assert image.tag == "image" and image.input("filtertype").get("value") == "closest"
    assert image.input("file").get("colorspace") == "srgb_texture"
    prefix = doc.get("fileprefix")
    assert image.input("file").get("value") == "checker.png" and not os.path.isabs(prefix)
    assert (out.parent / prefix / "checker.png").resolve() == CHECKER.resolve()
    _validate(out)

    reset_blender()
    again, result = import_materialx(str(out))
    assert result is not None, again.errors
    expanded = []  # native nodes of several MaterialX nodes come back as groups named after them
    for name, mat_nesting in before_nesting.items():
        after = nesting(result.materials[f"material:{name}"].node_tree)
        expanded += [p for p in after if p.rsplit("/", 1)[-1] in natives]
        assert [p for p in after if p.rsplit("/", 1)[-1] not in natives] == mat_nesting, name
    assert "/top/inverse" in expanded, expanded
    for name, pixels in before_graphs.items():
        after = _graph_pixels(result.groups[name])
        for output, values in pixels.items():
            assert _worst(values, after[output]) <= 1e-4, (name, output)
    for name, pixels in before_plane.items():
        assert _worst(pixels, _pixels_plane(result.materials[f"material:{name}"])) <= 1e-4, name
    assert _worst_relative(before_sphere, _pixels_sphere(result.materials["material:Painted"])) <= PRINCIPLED_TOLERANCE




# -- Principled exactness, unsupported nodes, file names, the one-record fallback -------------------------------
DOMAIN = {"Base Color": (0.6, 0.3, 0.2, 1.0), "Metallic": 0.4, "Roughness": 0.35, "IOR": 1.6, "Alpha": 0.9,
          "Diffuse Roughness": 0.25, "Subsurface Weight": 0.3, "Subsurface Radius": (0.9, 0.4, 0.2),
          "Subsurface Scale": 0.1, "Subsurface Anisotropy": 0.2, "Specular IOR Level": 0.7,
          "Specular Tint": (0.9, 0.8, 1.0, 1.0), "Anisotropic": 0.3, "Transmission Weight": 0.2,
          "Coat Weight": 0.5, "Coat Roughness": 0.1, "Coat IOR": 1.4, "Coat Tint": (0.9, 1.0, 0.95, 1.0),
          "Sheen Weight": 0.2, "Sheen Roughness": 0.4, "Sheen Tint": (1.0, 0.9, 0.8, 1.0),
          "Emission Color": (1.0, 0.5, 0.2, 1.0), "Emission Strength": 1.5, "Thin Film Thickness": 300.0,
          "Thin Film IOR": 1.4}


def _principled_only(values):
    mat, t, out = _material("Solo")
    bsdf = _new(t, "ShaderNodeBsdfPrincipled", "solo")
    for ident, value in values.items():
        _in(bsdf, ident).default_value = value
    _link(t, bsdf.outputs[0], out.inputs["Surface"])
    return mat, bsdf


@pytest.mark.parametrize("surface", ["open_pbr", "standard"])
def test_principled_values_come_back(tmp_path, surface):
    """Every Principled value written as a model input, read back through the model's own forward table
    (what the importer builds), is the same value: the worst error is float formatting (6 digits)."""
    from mtlx_bridge.addon.table import surfaces as sf
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.values import parse_value

    reset_blender()
    values = dict(DOMAIN, **({"Anisotropic Rotation": 0.125} if surface == "standard" else {}))
    mat, bsdf = _principled_only(values)
    report = export(tmp_path / "solo.mtlx", [mat], surface=surface)
    assert not report.warnings, report.warnings
    category = {"open_pbr": "open_pbr_surface", "standard": "standard_surface"}[surface]
    library = load_library()
    nd = library.nodedefs[f"ND_{category}_surfaceshader"]
    from mtlx_bridge.addon.table.recipe import port_types

    inputs = {}
    for name in port_types(nd)[0]:
        port = library.nodedef_input(nd, name)
        if port is not None and port.get("value") not in (None, ""):
            inputs[name] = parse_value(port.type, port.get("value"))
    node = read_file(tmp_path / "solo.mtlx").child("solo")
    assert node.tag == category
    inputs.update({i.name: parse_value(i.type, i.value) for i in node.inputs()})
    back = sf.to_principled(category, inputs)
    worst = 0.0
    for ident in values:
        want = tuple(bsdf.inputs[ident].default_value)[:3] if ident in _VECTORS else (bsdf.inputs[ident].default_value,)
        got = back[ident] if isinstance(back[ident], tuple) else (back[ident],)
        worst = max(worst, *(abs(a - b) / max(1.0, abs(b)) for a, b in zip(got, want, strict=True)))
    assert worst <= 2e-6, worst


_VECTORS = {"Base Color", "Subsurface Radius", "Specular Tint", "Coat Tint", "Sheen Tint", "Emission Color"}


def test_principled_outside_the_domain_warns(tmp_path):
    reset_blender()
    mat, _ = _principled_only({"Anisotropic Rotation": 0.25, "Diffuse Roughness": 0.95,
                               "Specular IOR Level": 0.6})
    warnings = export(tmp_path / "a.mtlx", [mat]).warnings
    assert any("'Anisotropic Rotation' has no open_pbr_surface input" in w for w in warnings), warnings
    warnings = export(tmp_path / "b.mtlx", [mat], surface="standard").warnings
    assert any("'Diffuse Roughness' = 0.95" in w for w in warnings), warnings
    assert not any("Anisotropic Rotation" in w for w in warnings), warnings


def test_linked_conversions_and_unsupported_nodes(tmp_path):
    """A link into a socket whose conversion is a factor gets a multiply node; one that can't be carried is a
    value and a warning; nodes with no equivalent are reported by name."""
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mat, bsdf = _principled_only({})
    t = mat.node_tree
    level = _new(t, "ShaderNodeValue", "level")
    level.outputs[0].default_value = 0.25
    _link(t, level.outputs[0], _in(bsdf, "Specular IOR Level"))
    _link(t, level.outputs[0], _in(bsdf, "Coat Weight"))
    _link(t, level.outputs[0], _in(bsdf, "Roughness"))  # with a linked coat: no exact conversion
    adder = _new(t, "ShaderNodeAddShader", "adder")
    odd = _new(t, "ShaderNodeTexCoord", "odd")
    gen = _new(t, "ShaderNodeCombineXYZ", "gen")
    _link(t, odd.outputs["Generated"], gen.inputs["X"])
    _link(t, _out(gen, "Vector"), _in(bsdf, "Normal"))
    del adder
    report = export(tmp_path / "l.mtlx", [mat])
    doc = read_file(tmp_path / "l.mtlx")
    shader = doc.child("solo")
    assert shader.input("specular_weight").get("nodename") == "solo_to_specular_weight"
    mul = doc.child("solo_to_specular_weight")
    assert mul.tag == "multiply" and mul.input("in2").get("value") == "2"
    assert shader.input("coat_weight").get("nodename") == "level"
    assert shader.input("specular_roughness").get("value") is not None
    assert any("'Roughness' is linked" in w for w in report.warnings), report.warnings
    assert {u["name"] for u in report.unsupported} == {"Solo/adder", "Solo/odd"}
    assert any("no add for surface shaders" in w for w in report.warnings)
    assert doc.child("gen").input("in1") is None  # the link from the unsupported node is dropped
    _validate(tmp_path / "l.mtlx")


def test_texture_paths_absolute_and_shared_folders(tmp_path):
    import bpy
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mats = build_materials(build_groups())
    out = tmp_path / "abs.mtlx"
    export(out, [mats["Textured"]], texture_paths="absolute")
    doc = read_file(out)
    assert doc.get("fileprefix") == str(CHECKER.parent).replace("\\", "/") + "/"
    assert doc.child("checker").input("file").get("value") == "checker.png"
    # Two folders: no common prefix at the document; each file stays whole.
    other = tmp_path / "tex" / "checker2.png"
    other.parent.mkdir()
    other.write_bytes(CHECKER.read_bytes())
    second = _new(mats["Textured"].node_tree, "ShaderNodeTexImage", "other")
    second.image = bpy.data.images.load(str(other))
    second.image.colorspace_settings.name = "Non-Color"
    _link(mats["Textured"].node_tree, _out(second, "Color"), _in(mats["Textured"].node_tree.nodes["glow"],
                                                                  "Strength"))
    export(out, [mats["Textured"]])
    doc = read_file(out)
    assert doc.get("fileprefix") is None
    assert doc.child("other").input("file").get("value") == "tex/checker2.png"
    assert doc.child("other").input("file").get("colorspace") is None  # Non-Color: read as is
    assert doc.child("checker").input("file").get("value").endswith("samples/textures/checker.png")
    _validate(out)


def test_normal_map_bump_and_displacement(tmp_path):
    """Image (Non-Color) -> Normal Map -> Bump -> Principled Normal, image alpha -> Displacement: normalmap,
    bump, the image colour made a vector by a convert node, alpha from a color4 read, a midlevel subtracted, and
    the document valid."""
    import bpy
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mat, bsdf = _principled_only({})
    t = mat.node_tree
    tex = _new(t, "ShaderNodeTexImage", "normals")
    tex.image = bpy.data.images.load(str(CHECKER))
    tex.image.colorspace_settings.name = "Non-Color"
    nmap = _new(t, "ShaderNodeNormalMap", "nmap")
    bump = _new(t, "ShaderNodeBump", "bump")
    _in(bump, "Distance").default_value = 0.05
    _link(t, _out(tex, "Color"), _in(nmap, "Color"))
    _link(t, _out(nmap, "Normal"), _in(bump, "Normal"))
    _link(t, _out(tex, "Alpha"), _in(bump, "Height"))
    _link(t, _out(bump, "Normal"), _in(bsdf, "Normal"))
    disp = _new(t, "ShaderNodeDisplacement", "disp")  # Midlevel 0.5: a subtract before MaterialX's
    _in(disp, "Scale").default_value = 0.2
    _link(t, _out(tex, "Alpha"), _in(disp, "Height"))
    _link(t, _out(disp, "Displacement"), next(n for n in t.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
          .inputs["Displacement"])
    out = tmp_path / "n.mtlx"
    report = export(out, [mat])
    assert report.unsupported == []
    doc = read_file(out)
    assert doc.child("solo").input("geometry_normal").get("nodename") == "bump"
    node = doc.child("bump")
    assert node.tag == "bump" and node.input("scale").get("value") == "0.8"
    # The Image Texture with both outputs linked is three MaterialX nodes: a child graph named after it.
    assert (node.input("height").get("nodegraph"), node.input("height").get("output")) == ("normals", "Alpha")
    graph = doc.child("normals")
    assert graph.tag == "nodegraph" and [o.name for o in graph.outputs()] == ["Color", "Alpha"]
    assert graph.child("alpha").tag == "extract" and graph.child("rgba").type == "color4"
    nm = doc.child("nmap")
    assert nm.tag == "normalmap"
    convert = doc.child(nm.input("in").get("nodename"))
    assert convert.tag == "convert"
    assert (convert.input("in").get("nodegraph"), convert.input("in").get("output")) == ("normals", "Color")
    assert graph.child("image").input("file").get("colorspace") is None
    assert doc.child("Solo").input("displacementshader").get("nodename") == "disp"
    height = doc.child(doc.child("disp").input("displacement").get("nodename"))
    assert height.tag == "subtract" and height.input("in2").get("value") == "0.5"
    _validate(out)


def test_geometry_rotation_transform_and_diffuse_round_trip(tmp_path):
    """Vector Rotate (around a centre, inverted, linked angle), Vector Transform, Geometry and Texture Coordinate
    outputs render the same after the round trip (exact-colour plane); a Diffuse BSDF material on the sphere."""
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    reset_blender()
    v = "NodeSocketVector"
    geo_group, _gin, gout = _group("geo", [], [(n, v) for n in ("turned", "spun", "moved", "where", "facing",
                                                                 "towards", "local")])
    coords = _new(geo_group, "ShaderNodeTexCoord", "coords")
    turn = _new(geo_group, "ShaderNodeVectorRotate", "turn")
    _in(turn, "Center").default_value = (0.5, 0.5, 0.0)
    _in(turn, "Axis").default_value = (0.3, 0.5, 0.8)
    _in(turn, "Angle").default_value = 0.7
    _link(geo_group, coords.outputs["UV"], _in(turn, "Vector"))
    angle = _new(geo_group, "ShaderNodeValue", "angle")
    angle.outputs[0].default_value = 1.1
    spin = _new(geo_group, "ShaderNodeVectorRotate", "spin", rotation_type="Z_AXIS", invert=True)
    _link(geo_group, coords.outputs["UV"], _in(spin, "Vector"))
    _link(geo_group, angle.outputs[0], _in(spin, "Angle"))
    geometry = _new(geo_group, "ShaderNodeNewGeometry", "geometry")
    move = _new(geo_group, "ShaderNodeVectorTransform", "move", vector_type="POINT", convert_from="WORLD",
                convert_to="OBJECT")
    _link(geo_group, geometry.outputs["Position"], _in(move, "Vector"))
    for out, src in (("turned", turn.outputs[0]), ("spun", spin.outputs[0]), ("moved", move.outputs[0]),
                     ("where", geometry.outputs["Position"]), ("facing", geometry.outputs["Normal"]),
                     ("towards", geometry.outputs["Incoming"]), ("local", coords.outputs["Object"])):
        _link(geo_group, src, gout.inputs[out])
    mat, t, out = _material("Matte")
    holder = _new(t, "ShaderNodeGroup", "geo")
    holder.node_tree = geo_group
    diffuse = _new(t, "ShaderNodeBsdfDiffuse", "matte")
    _in(diffuse, "Roughness").default_value = 0.4
    _link(t, holder.outputs["turned"], _in(diffuse, "Color"))
    _link(t, diffuse.outputs[0], out.inputs["Surface"])
    before_graph = _graph_pixels(geo_group)
    before_sphere = _pixels_sphere(mat)
    path = tmp_path / "geo.mtlx"
    report = export(path, [mat])
    assert report.unsupported == [], report.as_dict()
    _validate(path)
    reset_blender()
    again, result = import_materialx(str(path))
    assert result is not None, again.errors
    after_graph = _graph_pixels(result.groups["geo"])
    for name, pixels in before_graph.items():
        assert _worst(pixels, after_graph[name]) <= 1e-4, name
    assert _worst_relative(before_sphere, _pixels_sphere(result.materials["material:Matte"])) <= PRINCIPLED_TOLERANCE
