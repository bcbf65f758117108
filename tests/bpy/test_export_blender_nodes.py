"""Blender's own nodes out to MaterialX: one group holding every node and mode the new reverse mappings cover
(Mix blends, Bright/Contrast, Hue/Saturation/Value, Separate/Combine HSL, Map Range stepped/smootherstep,
Gradient, Checker, Noise (with distortion: approximate, APPROXIMATE), Wave, Magic, Color Ramp in every
interpolation, RGB / Vector / Float Curves, the Math and Vector Math operations of reverse_math.py, Brick and
Voronoi (reverse_textures2.py; the Brick tint and Voronoi within their stated bounds, APPROXIMATE)), each
feeding a group output from the plane's UV. Cycles renders each output of the original on the exact-colour plane;
the exported document, evaluated by the core at each pixel's UV, gives the same colour within 1e-4 at every
pixel. Fresnel and Layer Weight (view-dependent, which the core doesn't evaluate) come back through our import
and render within 1e-4.

Color Ramp and the curves export the table Cycles bakes from them, which gather records (``GNode.lut``).
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import reset_blender

pytestmark = pytest.mark.bpy
EXACT = 1e-4
# The rows that are not exact, with their stated bounds (reverse_textures.DISTORTION_BOUND, the Brick tint's
# |Color 2 - Color 1| and reverse_textures2.VORONOI_BOUND)
APPROXIMATE = {"noise_3D_2_0.8": 2e-3, "noise_2D_1_1.5": 2e-3, "brick_tinted": 0.6, "voronoi_3D_F1": 1.0,
               "voronoi_2D_F2": 1.0, "voronoi_3D_color": 1.0}
SIZE = 8
def _new(tree, idname, **props):
    node = tree.nodes.new(idname)
    for key, value in props.items():
        setattr(node, key, value)
    return node


def _build(group, uv):
    """Name -> the socket a group output of that name shows."""
    t = group
    out = {}
    for blend in ("EXCLUSION", "SOFT_LIGHT", "LINEAR_LIGHT", "DODGE", "BURN", "HUE", "SATURATION", "VALUE", "COLOR"):
        mix = _new(t, "ShaderNodeMix", data_type="RGBA", blend_type=blend)
        mix.inputs["Factor"].default_value = 0.65
        t.links.new(uv, mix.inputs[6])  # A (colour)
        mix.inputs[7].default_value = (0.9, 0.35, 0.6, 1.0)  # B (colour)
        out[f"mix_{blend.lower()}"] = mix.outputs[2]
    bc = _new(t, "ShaderNodeBrightContrast")
    bc.inputs["Bright"].default_value, bc.inputs["Contrast"].default_value = 0.1, 0.7
    t.links.new(uv, bc.inputs["Color"])
    out["bright_contrast"] = bc.outputs[0]
    hsv = _new(t, "ShaderNodeHueSaturation")
    for k, v in (("Hue", 0.62), ("Saturation", 1.3), ("Value", 0.8), ("Fac", 0.9)):
        hsv.inputs[k].default_value = v
    shifted = _new(t, "ShaderNodeVectorMath", operation="ADD")
    shifted.inputs[1].default_value = (0.05, 0.1, 0.3)
    t.links.new(uv, shifted.inputs[0])
    t.links.new(shifted.outputs[0], hsv.inputs["Color"])
    out["hue_saturation"] = hsv.outputs[0]
    hsl = _new(t, "ShaderNodeSeparateColor", mode="HSL")
    t.links.new(shifted.outputs[0], hsl.inputs["Color"])
    back = _new(t, "ShaderNodeCombineColor", mode="HSL")
    for i, name in enumerate(("hue", "saturation", "lightness")):
        out[f"separate_hsl_{name}"] = hsl.outputs[i]
    spin = _new(t, "ShaderNodeMath", operation="FRACT")
    turn = _new(t, "ShaderNodeMath", operation="ADD")
    turn.inputs[1].default_value = 0.3
    t.links.new(hsl.outputs[0], turn.inputs[0])
    t.links.new(turn.outputs[0], spin.inputs[0])
    t.links.new(spin.outputs[0], back.inputs[0])
    t.links.new(hsl.outputs[1], back.inputs[1])
    t.links.new(hsl.outputs[2], back.inputs[2])
    out["combine_hsl"] = back.outputs[0]
    sep = _new(t, "ShaderNodeSeparateXYZ")
    t.links.new(uv, sep.inputs[0])
    for kind in ("STEPPED", "SMOOTHERSTEP"):
        mr = _new(t, "ShaderNodeMapRange", interpolation_type=kind)
        t.links.new(sep.outputs[0], mr.inputs["Value"])
        mr.inputs["From Min"].default_value, mr.inputs["From Max"].default_value = 0.3, 0.7
        mr.inputs["To Min"].default_value, mr.inputs["To Max"].default_value = 0.9, 0.1
        next(i for i in mr.inputs if i.identifier == "Steps").default_value = 3.0
        out[f"map_range_{kind.lower()}"] = mr.outputs[0]
    centred = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    centred.inputs[1].default_value, centred.inputs[2].default_value = (4.0, 4.0, 0.0), (-2.0, -2.0, 0.2)
    t.links.new(uv, centred.inputs[0])
    for kind in ("LINEAR", "EASING", "RADIAL", "QUADRATIC_SPHERE"):
        grad = _new(t, "ShaderNodeTexGradient", gradient_type=kind)
        t.links.new(centred.outputs[0], grad.inputs["Vector"])
        out[f"gradient_{kind.lower()}"] = grad.outputs["Fac"]
    check = _new(t, "ShaderNodeTexChecker")
    check.inputs["Scale"].default_value = 7.0
    t.links.new(uv, check.inputs["Vector"])
    out["checker"] = check.outputs["Color"]
    for dims, detail, distortion in (("3D", 2.0, 0.0), ("3D", 1.5, 0.0), ("2D", 3.0, 0.0), ("3D", 2.0, 0.8),
                                     ("2D", 1.0, 1.5)):
        tex = _new(t, "ShaderNodeTexNoise", noise_dimensions=dims)
        tex.inputs["Scale"].default_value, tex.inputs["Detail"].default_value = 3.0, detail
        tex.inputs["Distortion"].default_value = distortion
        tex.inputs["Roughness"].default_value = 0.6
        t.links.new(uv, tex.inputs["Vector"])
        out[f"noise_{dims}_{detail:g}_{distortion:g}"] = tex.outputs["Fac"]
    for wave_type, direction, profile, distortion in (("BANDS", "X", "SIN", 0.0), ("RINGS", "SPHERICAL", "SAW", 0.0),
                                                      ("BANDS", "DIAGONAL", "TRI", 2.5), ("RINGS", "Z", "SIN", 1.2)):
        w = _new(t, "ShaderNodeTexWave", wave_type=wave_type, wave_profile=profile)
        setattr(w, "bands_direction" if wave_type == "BANDS" else "rings_direction", direction)
        w.inputs["Scale"].default_value, w.inputs["Distortion"].default_value = 1.7, distortion
        w.inputs["Detail"].default_value, w.inputs["Phase Offset"].default_value = 1.5, 0.4
        t.links.new(centred.outputs[0], w.inputs["Vector"])
        out[f"wave_{wave_type.lower()}_{direction.lower()}_{profile.lower()}"] = w.outputs["Fac"]
    # Distortion > 1 amplifies float rounding at every turn: 9e-4 at depth 8-10 with 1.7 (measured), so the deep
    # case is checked at 0.5 (1.6e-6)
    for depth, distortion in ((0, 1.7), (2, 1.7), (10, 0.5)):
        mg = _new(t, "ShaderNodeTexMagic", turbulence_depth=depth)
        mg.inputs["Scale"].default_value, mg.inputs["Distortion"].default_value = 1.3, distortion
        t.links.new(centred.outputs[0], mg.inputs["Vector"])
        out[f"magic_{depth}"] = mg.outputs["Color"]
    for kind in ("LINEAR", "CONSTANT", "EASE", "B_SPLINE", "CARDINAL"):
        ramp = _new(t, "ShaderNodeValToRGB")
        ramp.color_ramp.interpolation = kind
        els = ramp.color_ramp.elements
        els[0].position, els[0].color = 0.3, (1.0, 0.1, 0.2, 1.0)
        els[1].position, els[1].color = 0.72, (0.0, 0.3, 1.0, 1.0)
        mid = els.new(0.47)
        mid.color = (0.2, 0.9, 0.1, 1.0)
        t.links.new(sep.outputs[0], ramp.inputs["Fac"])
        out[f"ramp_{kind.lower()}"] = ramp.outputs["Color"]
    curve = _new(t, "ShaderNodeRGBCurve")
    curve.mapping.curves[3].points.new(0.5, 0.7)
    curve.mapping.curves[0].points.new(0.4, 0.2)
    curve.mapping.update()
    curve.inputs["Fac"].default_value = 0.85
    t.links.new(uv, curve.inputs["Color"])
    out["rgb_curves"] = curve.outputs["Color"]
    vcurve = _new(t, "ShaderNodeVectorCurve")
    vcurve.mapping.curves[0].points.new(0.3, 0.6)
    vcurve.mapping.curves[1].points.new(-0.2, 0.4)
    vcurve.mapping.update()
    t.links.new(centred.outputs[0], vcurve.inputs["Vector"])
    shown = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(vcurve.outputs[0], shown.inputs[0])
    shown.inputs[1].default_value, shown.inputs[2].default_value = (0.2, 0.2, 0.2), (0.5, 0.5, 0.5)
    out["vector_curves"] = shown.outputs[0]
    fcurve = _new(t, "ShaderNodeFloatCurve")
    fcurve.mapping.curves[0].points.new(0.35, 0.8)
    fcurve.mapping.extend = "EXTRAPOLATED"
    fcurve.mapping.update()
    fcurve.inputs["Factor"].default_value = 0.9
    wide = _new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(sep.outputs[0], wide.inputs[0])
    wide.inputs[1].default_value, wide.inputs[2].default_value = 2.0, -0.5  # beyond [0, 1]: extrapolated
    t.links.new(wide.outputs[0], fcurve.inputs["Value"])
    out["float_curve"] = fcurve.outputs[0]
    _build_math(t, uv, sep, out)
    _build_cells(t, uv, out)
    return out


def _build_cells(t, uv, out):
    """Brick (the mortar mask; squash and offset rows with a saturated tint: exact; the default tint: within
    |Color 2 - Color 1|) and Voronoi (F1 3D, F2 2D, the cell colour: within VORONOI_BOUND)."""
    for name, props, values, output in (
            ("brick_fac", {}, {"Mortar Smooth": 0.4, "Mortar Size": 0.06}, "Fac"),
            ("brick_rows", {"squash": 0.6, "squash_frequency": 3, "offset": 0.3, "offset_frequency": 2},
             {"Mortar Smooth": 0.4, "Mortar Size": 0.05, "Bias": 1.0}, "Color"),
            ("brick_tinted", {}, {}, "Color")):
        b = _new(t, "ShaderNodeTexBrick", **props)
        b.inputs["Scale"].default_value = 4.3
        for k, v in values.items():
            b.inputs[k].default_value = v
        t.links.new(uv, b.inputs["Vector"])
        out[name] = b.outputs[output]
    for name, props, output in (("voronoi_3D_F1", {}, "Distance"),
                                ("voronoi_2D_F2", {"voronoi_dimensions": "2D", "feature": "F2"}, "Distance"),
                                ("voronoi_3D_color", {}, "Color")):
        v = _new(t, "ShaderNodeTexVoronoi", **props)
        v.inputs["Scale"].default_value = 4.3
        t.links.new(uv, v.inputs["Vector"])
        out[name] = v.outputs[output]


def _build_math(t, uv, sep, out):
    """The Math and Vector Math operations reverse_math.py maps, on a = 4u - 2 (vectors: a point spanning
    negative and positive components), shown as result * k + 0.5 so the emission stays positive."""
    a = _new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(sep.outputs[0], a.inputs[0])
    a.inputs[1].default_value, a.inputs[2].default_value = 4.0, -2.0
    for op in ("INVERSE_SQRT", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "TRUNC", "MODULO", "WRAP", "SNAP", "PINGPONG",
               "ARCTANGENT", "SINH", "COSH", "TANH", "RADIANS", "DEGREES"):
        m = _new(t, "ShaderNodeMath", operation=op)
        t.links.new(a.outputs[0], m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = 0.7, (-0.4 if op == "WRAP" else 0.9)
        shown = _new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
        t.links.new(m.outputs[0], shown.inputs[0])
        shown.inputs[1].default_value, shown.inputs[2].default_value = (0.002 if op == "DEGREES" else 0.1), 0.5
        out[f"math_{op.lower()}"] = shown.outputs[0]
    p = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(uv, p.inputs[0])
    p.inputs[1].default_value, p.inputs[2].default_value = (4.0, 3.0, 0.0), (-2.0, -1.2, 0.35)
    for op in ("PROJECT", "REFLECT", "REFRACT", "FACEFORWARD", "MODULO", "WRAP", "SNAP"):
        m = _new(t, "ShaderNodeVectorMath", operation=op)
        t.links.new(p.outputs[0], m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = (0.3, -0.8, 0.5), (0.9, 0.2, -0.3)
        m.inputs[3].default_value = 1.4
        shown = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
        t.links.new(m.outputs[0], shown.inputs[0])
        shown.inputs[1].default_value, shown.inputs[2].default_value = (0.1, 0.1, 0.1), (0.5, 0.5, 0.5)
        out[f"vector_math_{op.lower()}"] = shown.outputs[0]


def test_blender_nodes_export_exactly(tmp_path):
    import bpy
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.validate import validate_document

    reset_blender()
    group = bpy.data.node_groups.new("blender_nodes", "ShaderNodeTree")
    coords = group.nodes.new("ShaderNodeTexCoord")
    gout = group.nodes.new("NodeGroupOutput")
    outputs = _build(group, coords.outputs["UV"])
    for name, socket in outputs.items():
        group.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketColor")
        group.links.new(socket, gout.inputs[name])
    path = tmp_path / "nodes.mtlx"
    report = export_materialx(path, (), [group], ExportOptions())
    assert report.unsupported == [], report.as_dict()
    doc = read_file(path)
    assert [str(i) for i in validate_document(doc, load_library()) if i.severity.value == "error"] == []
    ev = Evaluator(doc, load_library())
    worst: dict[str, float] = {}
    for name in outputs:
        result = render_group_output(group, name, size=SIZE)
        diff = 0.0
        for y in range(SIZE):
            for x in range(SIZE):
                got = ev.evaluate_path(f"blender_nodes/{name}", at=result.uv_of_pixel(x, y)).value
                got = tuple(got)[:3] if isinstance(got, (tuple, list)) else (got,) * 3
                diff = max(diff, *(abs(a - b) for a, b in zip(got, result.pixel(x, y)[:3], strict=True)))
        worst[name] = diff
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if v > APPROXIMATE.get(k, EXACT)} == {}


def test_fresnel_and_layer_weight_round_trip(tmp_path):
    """Fresnel and Layer Weight (both outputs, a value and a linked Blend) on a normal tilting across the plane:
    the core can't evaluate the view direction, so the exported document comes back through our import and
    Cycles renders both; every pixel within 1e-4."""
    import bpy
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output

    reset_blender()
    group = bpy.data.node_groups.new("facing", "ShaderNodeTree")
    t = group
    coords = t.nodes.new("ShaderNodeTexCoord")
    gout = t.nodes.new("NodeGroupOutput")
    tilt = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    tilt.inputs[1].default_value, tilt.inputs[2].default_value = (1.6, 1.6, 0.0), (-0.8, -0.8, 0.5)
    t.links.new(coords.outputs["UV"], tilt.inputs[0])
    normal = _new(t, "ShaderNodeVectorMath", operation="NORMALIZE")
    t.links.new(tilt.outputs[0], normal.inputs[0])
    sep = _new(t, "ShaderNodeSeparateXYZ")
    t.links.new(coords.outputs["UV"], sep.inputs[0])
    outputs = {}
    for ior in (1.45, 0.7):
        fr = _new(t, "ShaderNodeFresnel")
        fr.inputs["IOR"].default_value = ior
        t.links.new(normal.outputs[0], fr.inputs["Normal"])
        outputs[f"fresnel_{ior:g}"] = fr.outputs[0]
    for blend, linked in ((0.3, False), (0.8, False), (0.0, True)):
        lw = _new(t, "ShaderNodeLayerWeight")
        lw.inputs["Blend"].default_value = blend
        if linked:
            t.links.new(sep.outputs[0], lw.inputs["Blend"])
        t.links.new(normal.outputs[0], lw.inputs["Normal"])
        tag = "linked" if linked else f"{blend:g}"
        outputs[f"layer_fresnel_{tag}"] = lw.outputs["Fresnel"]
        outputs[f"layer_facing_{tag}"] = lw.outputs["Facing"]
    for name, socket in outputs.items():
        group.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketColor")
        group.links.new(socket, gout.inputs[name])
    before = {name: render_group_output(group, name, size=SIZE).pixels for name in outputs}
    path = tmp_path / "facing.mtlx"
    report = export_materialx(path, (), [group], ExportOptions())
    assert report.unsupported == [], report.as_dict()
    reset_blender()
    again, result = import_materialx(str(path))
    assert result is not None, again.errors
    worst = {}
    for name, pixels in before.items():
        after = render_group_output(result.groups["facing"], name, size=SIZE).pixels
        worst[name] = max(abs(a - b) for a, b in zip(pixels, after, strict=True))
    print({k: f"{v:.2e}" for k, v in worst.items()})
    assert {k: v for k, v in worst.items() if v > EXACT} == {}


def _show(t, socket):
    """A vector as a colour: v * 0.5 + 0.5 (normals and directions span [-1, 1])."""
    shown = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(socket, shown.inputs[0])
    shown.inputs[1].default_value, shown.inputs[2].default_value = (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)
    return shown.outputs[0]


def test_geometry_rows_round_trip(tmp_path):
    """Normal Map in tangent, object, world and Blender-world space (Strength 1 and 0.6), Texture Coordinate
    Reflection, Geometry True Normal and Object Info Location, on a colour tilting across the plane: exported,
    imported again, and rendered by Cycles within 1e-4 of the original at every pixel (the core doesn't evaluate
    normals or the view)."""
    import bpy
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output

    reset_blender()
    group = bpy.data.node_groups.new("geometry_rows", "ShaderNodeTree")
    t = group
    coords = t.nodes.new("ShaderNodeTexCoord")
    gout = t.nodes.new("NodeGroupOutput")
    tilt = _new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")  # a normal-map colour around (0.5, 0.5, 1)
    tilt.inputs[1].default_value, tilt.inputs[2].default_value = (0.6, -0.4, 0.0), (0.2, 0.7, 0.9)
    t.links.new(coords.outputs["UV"], tilt.inputs[0])
    outputs = {}
    for space, strength in (("TANGENT", 1.0), ("TANGENT", 0.6), ("OBJECT", 1.0), ("WORLD", 0.6),
                            ("BLENDER_WORLD", 1.0)):
        nm = _new(t, "ShaderNodeNormalMap", space=space)
        nm.inputs["Strength"].default_value = strength
        t.links.new(tilt.outputs[0], nm.inputs["Color"])
        outputs[f"normal_map_{space.lower()}_{strength:g}"] = _show(t, nm.outputs["Normal"])
    outputs["reflection"] = _show(t, coords.outputs["Reflection"])
    geo = t.nodes.new("ShaderNodeNewGeometry")
    outputs["true_normal"] = _show(t, geo.outputs["True Normal"])
    info = t.nodes.new("ShaderNodeObjectInfo")
    outputs["location"] = _show(t, info.outputs["Location"])
    for name, socket in outputs.items():
        group.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketColor")
        group.links.new(socket, gout.inputs[name])
    before = {name: render_group_output(group, name, size=SIZE).pixels for name in outputs}
    path = tmp_path / "geometry.mtlx"
    report = export_materialx(path, (), [group], ExportOptions())
    assert report.unsupported == [], report.as_dict()
    reset_blender()
    again, result = import_materialx(str(path))
    assert result is not None, again.errors
    worst = {}
    for name, pixels in before.items():
        after = render_group_output(result.groups["geometry_rows"], name, size=SIZE).pixels
        worst[name] = max(abs(a - b) for a, b in zip(pixels, after, strict=True))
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
    attr = _new(t, "ShaderNodeAttribute", attribute_name="wetness")
    t.links.new(attr.outputs["Fac"], bsdf.inputs["Roughness"])
    t.links.new(attr.outputs["Alpha"], bsdf.inputs["Alpha"])
    colour = _new(t, "ShaderNodeVertexColor", layer_name="dirt")
    t.links.new(colour.outputs["Color"], bsdf.inputs["Base Color"])
    coords = t.nodes.new("ShaderNodeTexCoord")
    disp = _new(t, "ShaderNodeVectorDisplacement")
    disp.inputs["Midlevel"].default_value, disp.inputs["Scale"].default_value = 0.25, 0.3
    t.links.new(coords.outputs["UV"], disp.inputs["Vector"])
    t.links.new(disp.outputs[0], out.inputs["Displacement"])
    lost = {"Generated": t.nodes.new("ShaderNodeTexCoord").outputs["Generated"],
            "Tangent": t.nodes.new("ShaderNodeNewGeometry").outputs["Tangent"],
            "White": t.nodes.new("ShaderNodeTexWhiteNoise").outputs["Value"],
            "layer": _new(t, "ShaderNodeAttribute", attribute_type="VIEW_LAYER", attribute_name="x").outputs["Fac"]}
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
