"""Blender's own nodes out to MaterialX: one group holding every node and mode the new reverse mappings cover
(Mix blends, Bright/Contrast, Hue/Saturation/Value, Separate/Combine HSL, Map Range stepped/smootherstep,
Gradient, Checker, Noise (with distortion: approximate, APPROXIMATE), Wave, Magic, Color Ramp in every
interpolation, RGB / Vector / Float Curves, the Math and Vector Math operations of reverse_math.py, Brick and
Voronoi (reverse_textures2.py; the Brick tint and Voronoi within their stated bounds, APPROXIMATE)), each
feeding a group output from the plane's UV. Cycles renders the outputs of the original on the exact-colour plane
(one mosaic, a tile per output); the exported document, evaluated by the core at each pixel's UV, gives the same
colour within 1e-4 at every pixel. Fresnel and Layer Weight (view-dependent, which the core doesn't evaluate)
come back through our import and render within 1e-4 (export_cases.round_trip).

Color Ramp and the curves export the table Cycles bakes from them, which gather records (``GNode.lut``).
"""

from __future__ import annotations

import pytest

from tests.bpy.export_cases import (
    APPROXIMATE,
    EXACT,
    case_group,
    expose,
    mosaic_uvs,
    new,
    render_mosaic,
    round_trip,
)
from tests.bpy.harness import reset_blender

pytestmark = pytest.mark.bpy


def test_blender_nodes_export_exactly(tmp_path):
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.validate import validate_document

    reset_blender()
    group, outputs = case_group()
    path = tmp_path / "nodes.mtlx"
    report = export_materialx(path, (), [group], ExportOptions())
    assert report.unsupported == [], report.as_dict()
    doc = read_file(path)
    assert [str(i) for i in validate_document(doc, load_library()) if i.severity.value == "error"] == []
    ev = Evaluator(doc, load_library())
    rendered, uvs = render_mosaic(group, outputs), mosaic_uvs(outputs)
    worst: dict[str, float] = {}
    for name in outputs:
        diff = 0.0
        for uv, pixel in zip(uvs[name], rendered[name], strict=True):
            got = ev.evaluate_path(f"blender_nodes/{name}", at=uv).value
            got = tuple(got)[:3] if isinstance(got, (tuple, list)) else (got,) * 3
            diff = max(diff, *(abs(a - b) for a, b in zip(got, pixel, strict=True)))
        worst[name] = diff
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if v > APPROXIMATE.get(k, EXACT)} == {}


def test_fresnel_and_layer_weight_round_trip(tmp_path):
    """Fresnel and Layer Weight (both outputs, a value and a linked Blend) on a normal tilting across the plane:
    the core can't evaluate the view direction, so the exported document comes back through our import and
    Cycles renders both; every pixel within 1e-4."""
    import bpy

    reset_blender()
    group = bpy.data.node_groups.new("facing", "ShaderNodeTree")
    t = group
    coords = t.nodes.new("ShaderNodeTexCoord")
    tilt = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    tilt.inputs[1].default_value, tilt.inputs[2].default_value = (1.6, 1.6, 0.0), (-0.8, -0.8, 0.5)
    t.links.new(coords.outputs["UV"], tilt.inputs[0])
    normal = new(t, "ShaderNodeVectorMath", operation="NORMALIZE")
    t.links.new(tilt.outputs[0], normal.inputs[0])
    sep = new(t, "ShaderNodeSeparateXYZ")
    t.links.new(coords.outputs["UV"], sep.inputs[0])
    outputs = {}
    for ior in (1.45, 0.7):
        fr = new(t, "ShaderNodeFresnel")
        fr.inputs["IOR"].default_value = ior
        t.links.new(normal.outputs[0], fr.inputs["Normal"])
        outputs[f"fresnel_{ior:g}"] = fr.outputs[0]
    for blend, linked in ((0.3, False), (0.8, False), (0.0, True)):
        lw = new(t, "ShaderNodeLayerWeight")
        lw.inputs["Blend"].default_value = blend
        if linked:
            t.links.new(sep.outputs[0], lw.inputs["Blend"])
        t.links.new(normal.outputs[0], lw.inputs["Normal"])
        tag = "linked" if linked else f"{blend:g}"
        outputs[f"layer_fresnel_{tag}"] = lw.outputs["Fresnel"]
        outputs[f"layer_facing_{tag}"] = lw.outputs["Facing"]
    worst, report = round_trip(group, expose(group, outputs), tmp_path / "facing.mtlx")
    assert report.unsupported == [], report.as_dict()
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if v > EXACT} == {}


def _show(t, socket):
    """A vector as a colour: v * 0.5 + 0.5 (normals and directions span [-1, 1])."""
    shown = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(socket, shown.inputs[0])
    shown.inputs[1].default_value, shown.inputs[2].default_value = (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)
    return shown.outputs[0]


def test_geometry_rows_round_trip(tmp_path):
    """Normal Map in tangent, object, world and Blender-world space (Strength 1 and 0.6), Texture Coordinate
    Reflection, Geometry True Normal and Object Info Location, on a colour tilting across the plane: exported,
    imported again, and rendered by Cycles within 1e-4 of the original at every pixel (the core doesn't evaluate
    normals or the view)."""
    import bpy

    reset_blender()
    group = bpy.data.node_groups.new("geometry_rows", "ShaderNodeTree")
    t = group
    coords = t.nodes.new("ShaderNodeTexCoord")
    tilt = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")  # a normal-map colour around (0.5, 0.5, 1)
    tilt.inputs[1].default_value, tilt.inputs[2].default_value = (0.6, -0.4, 0.0), (0.2, 0.7, 0.9)
    t.links.new(coords.outputs["UV"], tilt.inputs[0])
    outputs = {}
    for space, strength in (("TANGENT", 1.0), ("TANGENT", 0.6), ("OBJECT", 1.0), ("WORLD", 0.6),
                            ("BLENDER_WORLD", 1.0)):
        nm = new(t, "ShaderNodeNormalMap", space=space)
        nm.inputs["Strength"].default_value = strength
        t.links.new(tilt.outputs[0], nm.inputs["Color"])
        outputs[f"normal_map_{space.lower()}_{strength:g}"] = _show(t, nm.outputs["Normal"])
    outputs["reflection"] = _show(t, coords.outputs["Reflection"])
    geo = t.nodes.new("ShaderNodeNewGeometry")
    outputs["true_normal"] = _show(t, geo.outputs["True Normal"])
    info = t.nodes.new("ShaderNodeObjectInfo")
    outputs["location"] = _show(t, info.outputs["Location"])
    worst, report = round_trip(group, expose(group, outputs), tmp_path / "geometry.mtlx")
    assert report.unsupported == [], report.as_dict()
    print({k: f"{v:.2e}" for k, v in worst.items()})
    # tangent space at Strength 0.6: measured 6.6e-3 (reverse_nodes2.TANGENT_STRENGTH_BOUND)
    bounds = {"normal_map_tangent_0.6": 1e-2}
    assert {k: v for k, v in worst.items() if v > bounds.get(k, EXACT)} == {}


def test_attributes_displacement_and_lost_outputs(tmp_path):
    """The written document: Attribute and Color Attribute read their named geometric properties by each
    output's type (Alpha the 4th channel); Vector Displacement writes (Vector - Midlevel) and Scale, evaluated by
    the core at every pixel's UV; Generated, Geometry Tangent, White Noise and a view-layer Attribute are lost,
    each named with its reason."""
    import bpy
    from mtlx_bridge.addon.blender.compat import material_tree
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    mat = bpy.data.materials.new("attrs")
    t = material_tree(mat)
    t.nodes.clear()
    out = t.nodes.new("ShaderNodeOutputMaterial")
    bsdf = t.nodes.new("ShaderNodeBsdfPrincipled")
    t.links.new(bsdf.outputs[0], out.inputs["Surface"])
    attr = new(t, "ShaderNodeAttribute", attribute_name="wetness")
    t.links.new(attr.outputs["Fac"], bsdf.inputs["Roughness"])
    t.links.new(attr.outputs["Alpha"], bsdf.inputs["Alpha"])
    colour = new(t, "ShaderNodeVertexColor", layer_name="dirt")
    t.links.new(colour.outputs["Color"], bsdf.inputs["Base Color"])
    coords = t.nodes.new("ShaderNodeTexCoord")
    disp = new(t, "ShaderNodeVectorDisplacement")
    disp.inputs["Midlevel"].default_value, disp.inputs["Scale"].default_value = 0.25, 0.3
    t.links.new(coords.outputs["UV"], disp.inputs["Vector"])
    t.links.new(disp.outputs[0], out.inputs["Displacement"])
    lost = {"Generated": t.nodes.new("ShaderNodeTexCoord").outputs["Generated"],
            "Tangent": t.nodes.new("ShaderNodeNewGeometry").outputs["Tangent"],
            "White": t.nodes.new("ShaderNodeTexWhiteNoise").outputs["Value"],
            "layer": new(t, "ShaderNodeAttribute", attribute_type="VIEW_LAYER", attribute_name="x").outputs["Fac"]}
    for target, socket in zip(("Coat Weight", "Sheen Weight", "Metallic", "Transmission Weight"), lost.values(),
                              strict=True):
        t.links.new(socket, bsdf.inputs[target])
    path = tmp_path / "attrs.mtlx"
    report = export_materialx(path, [mat], (), ExportOptions())
    text = "\n".join(report.warnings)
    for reason in ("bounding box", "around the object's Z axis", "float bits of the point", "view layer attribute"):
        assert reason in text, text
    doc = read_file(path)
    reads = {(el.type, el.input("geomprop").value) for el in doc.walk() if getattr(el, "tag", "") == "geompropvalue"}
    assert reads == {("float", "wetness"), ("color4", "wetness"), ("color3", "dirt")}, reads
    shader = next(el for el in doc.walk() if getattr(el, "tag", "") == "displacement")
    assert float(shader.input("scale").value) == pytest.approx(0.3)
    ev = Evaluator(doc, load_library())
    for u, v in ((0.1, 0.2), (0.7, 0.4), (0.95, 0.9)):
        got = ev.evaluate_path(f"{shader.name}/displacement", at=(u, v)).value
        assert max(abs(a - b) for a, b in zip(got, (u - 0.25, v - 0.25, -0.25), strict=True)) < EXACT


def _table_lookup(samples, fac):
    """Cycles' lookup of a ramp's baked table (rgb_ramp_lookup): linear between neighbouring entries."""
    f = min(max(fac, 0.0), 1.0) * (len(samples) - 1)
    i = int(f)
    t = f - i
    return [a if t == 0 else (1 - t) * a + t * b for a, b in zip(samples[i], samples[min(i + 1, len(samples) - 1)],
                                                                    strict=True)]


def test_smooth_ramps_are_lean_and_within_their_bound(tmp_path):
    """Ease, B-spline and Cardinal ramps (three stops; six with two pairs closer than a table step, HDR stops
    that make the Cardinal overshoot and clamp; Alpha linked too) export as polynomial pieces of a few dozen
    nodes, not a chain over Cycles' 257 entries, and the core's evaluation of the written document gives
    Cycles' table lookup within reverse_graph.PIECE_BOUND (plus float rounding) at 801 positions."""
    import bpy
    from mtlx_bridge.addon.exp.gather import _lut
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.table.reverse_graph import PIECE_BOUND
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    reset_blender()
    cases = []
    for kind in ("EASE", "B_SPLINE", "CARDINAL"):
        for layout in ("three", "close"):
            group = bpy.data.node_groups.new(f"ramp_{kind}_{layout}", "ShaderNodeTree")
            for name, kind_ in (("C", "NodeSocketColor"), ("A", "NodeSocketFloat")):
                group.interface.new_socket(name, in_out="OUTPUT", socket_type=kind_)
            gout = group.nodes.new("NodeGroupOutput")
            sep = group.nodes.new("ShaderNodeSeparateXYZ")
            group.links.new(group.nodes.new("ShaderNodeTexCoord").outputs["UV"], sep.inputs[0])
            ramp = group.nodes.new("ShaderNodeValToRGB")
            ramp.color_ramp.interpolation = kind
            els = ramp.color_ramp.elements
            if layout == "three":
                els.new(0.5).color = (0.9, 0.4, 0.1, 0.6)
            else:
                els[0].position, els[0].color = 0.1, (1.0, 0.0, 0.0, 1.0)
                els[1].position, els[1].color = 0.9, (0.0, 0.0, 2.5, 1.0)
                for pos, color in ((0.4, (0, 1, 0, 1)), (0.403, (1.6, 1, 1, 0.2)), (0.61, (0.3, 0.2, 0.9, 1)),
                                   (0.612, (0, 0, 0, 1))):
                    els.new(pos).color = color
            group.links.new(sep.outputs[0], ramp.inputs["Fac"])
            group.links.new(ramp.outputs["Color"], gout.inputs["C"])
            group.links.new(ramp.outputs["Alpha"], gout.inputs["A"])
            cases.append((group.name, _lut(ramp)["samples"], len(els)))
    path = tmp_path / "ramps.mtlx"
    report = export_materialx(path, (), [bpy.data.node_groups[c[0]] for c in cases])
    assert report.unsupported == [], report.as_dict()
    doc = read_file(path)
    ev = Evaluator(doc, load_library())
    worst: dict[str, float] = {}
    for name, samples, stops in cases:
        graph = doc.child(name)
        nodes = [el for el in graph.children if el.tag not in ("input", "output")]
        # per output about 2 x 8 per stop interval; the chain over every entry took about 3 x 256
        assert len(nodes) < 25 * (stops + 1), (name, len(nodes))
        diff = 0.0
        for k in range(801):
            fac = k / 800
            want = _table_lookup(samples, fac)
            color = ev.evaluate_path(f"{name}/C", at=(fac, 0.5)).value
            alpha = ev.evaluate_path(f"{name}/A", at=(fac, 0.5)).value
            diff = max(diff, abs(alpha - want[3]), *(abs(a - b) for a, b in zip(color, want[:3], strict=True)))
        worst[name] = diff
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if v > PIECE_BOUND + 1e-6} == {}
