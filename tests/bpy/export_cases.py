"""The groups of Blender's own nodes the export tests build and bench/export_fidelity.py measures against
MaterialX's own OSL: every node and mode the reverse mappings cover (Mix blends, Bright/Contrast,
Hue/Saturation/Value, Separate/Combine HSL, Map Range stepped/smootherstep, Gradient, Checker, Noise, Wave, Magic,
Color Ramp in every interpolation, RGB / Vector / Float Curves, the Math and Vector Math operations of
reverse_math.py, Brick and Voronoi), each a colour output from the plane's UV. ``build(group, uv)`` returns the
output name -> socket; APPROXIMATE holds the rows that are not exact, with their stated bounds.
"""

from __future__ import annotations

EXACT = 1e-4
# The rows that are not exact, with their stated bounds (reverse_textures.DISTORTION_BOUND, the Brick tint's
# |Color 2 - Color 1| and reverse_textures2.VORONOI_BOUND)
APPROXIMATE = {"noise_3D_2_0.8": 2e-3, "noise_2D_1_1.5": 2e-3, "brick_tinted": 0.6, "voronoi_3D_F1": 1.0,
               "voronoi_2D_F2": 1.0, "voronoi_3D_color": 1.0}
SIZE = 8


def new(tree, idname, **props):
    node = tree.nodes.new(idname)
    for key, value in props.items():
        setattr(node, key, value)
    return node


def build(group, uv):
    """Name -> the socket a group output of that name shows."""
    t = group
    out = {}
    for blend in ("EXCLUSION", "SOFT_LIGHT", "LINEAR_LIGHT", "DODGE", "BURN", "HUE", "SATURATION", "VALUE", "COLOR"):
        mix = new(t, "ShaderNodeMix", data_type="RGBA", blend_type=blend)
        mix.inputs["Factor"].default_value = 0.65
        t.links.new(uv, mix.inputs[6])  # A (colour)
        mix.inputs[7].default_value = (0.9, 0.35, 0.6, 1.0)  # B (colour)
        out[f"mix_{blend.lower()}"] = mix.outputs[2]
    bc = new(t, "ShaderNodeBrightContrast")
    bc.inputs["Bright"].default_value, bc.inputs["Contrast"].default_value = 0.1, 0.7
    t.links.new(uv, bc.inputs["Color"])
    out["bright_contrast"] = bc.outputs[0]
    hsv = new(t, "ShaderNodeHueSaturation")
    for k, v in (("Hue", 0.62), ("Saturation", 1.3), ("Value", 0.8), ("Fac", 0.9)):
        hsv.inputs[k].default_value = v
    shifted = new(t, "ShaderNodeVectorMath", operation="ADD")
    shifted.inputs[1].default_value = (0.05, 0.1, 0.3)
    t.links.new(uv, shifted.inputs[0])
    t.links.new(shifted.outputs[0], hsv.inputs["Color"])
    out["hue_saturation"] = hsv.outputs[0]
    hsl = new(t, "ShaderNodeSeparateColor", mode="HSL")
    t.links.new(shifted.outputs[0], hsl.inputs["Color"])
    back = new(t, "ShaderNodeCombineColor", mode="HSL")
    for i, name in enumerate(("hue", "saturation", "lightness")):
        out[f"separate_hsl_{name}"] = hsl.outputs[i]
    spin = new(t, "ShaderNodeMath", operation="FRACT")
    turn = new(t, "ShaderNodeMath", operation="ADD")
    turn.inputs[1].default_value = 0.3
    t.links.new(hsl.outputs[0], turn.inputs[0])
    t.links.new(turn.outputs[0], spin.inputs[0])
    t.links.new(spin.outputs[0], back.inputs[0])
    t.links.new(hsl.outputs[1], back.inputs[1])
    t.links.new(hsl.outputs[2], back.inputs[2])
    out["combine_hsl"] = back.outputs[0]
    sep = new(t, "ShaderNodeSeparateXYZ")
    t.links.new(uv, sep.inputs[0])
    for kind in ("STEPPED", "SMOOTHERSTEP"):
        mr = new(t, "ShaderNodeMapRange", interpolation_type=kind)
        t.links.new(sep.outputs[0], mr.inputs["Value"])
        mr.inputs["From Min"].default_value, mr.inputs["From Max"].default_value = 0.3, 0.7
        mr.inputs["To Min"].default_value, mr.inputs["To Max"].default_value = 0.9, 0.1
        next(i for i in mr.inputs if i.identifier == "Steps").default_value = 3.0
        out[f"map_range_{kind.lower()}"] = mr.outputs[0]
    centred = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    centred.inputs[1].default_value, centred.inputs[2].default_value = (4.0, 4.0, 0.0), (-2.0, -2.0, 0.2)
    t.links.new(uv, centred.inputs[0])
    for kind in ("LINEAR", "EASING", "RADIAL", "QUADRATIC_SPHERE"):
        grad = new(t, "ShaderNodeTexGradient", gradient_type=kind)
        t.links.new(centred.outputs[0], grad.inputs["Vector"])
        out[f"gradient_{kind.lower()}"] = grad.outputs["Fac"]
    check = new(t, "ShaderNodeTexChecker")
    check.inputs["Scale"].default_value = 7.0
    t.links.new(uv, check.inputs["Vector"])
    out["checker"] = check.outputs["Color"]
    for dims, detail, distortion in (("3D", 2.0, 0.0), ("3D", 1.5, 0.0), ("2D", 3.0, 0.0), ("3D", 2.0, 0.8),
                                     ("2D", 1.0, 1.5)):
        tex = new(t, "ShaderNodeTexNoise", noise_dimensions=dims)
        tex.inputs["Scale"].default_value, tex.inputs["Detail"].default_value = 3.0, detail
        tex.inputs["Distortion"].default_value = distortion
        tex.inputs["Roughness"].default_value = 0.6
        t.links.new(uv, tex.inputs["Vector"])
        out[f"noise_{dims}_{detail:g}_{distortion:g}"] = tex.outputs["Fac"]
    for wave_type, direction, profile, distortion in (("BANDS", "X", "SIN", 0.0), ("RINGS", "SPHERICAL", "SAW", 0.0),
                                                      ("BANDS", "DIAGONAL", "TRI", 2.5), ("RINGS", "Z", "SIN", 1.2)):
        w = new(t, "ShaderNodeTexWave", wave_type=wave_type, wave_profile=profile)
        setattr(w, "bands_direction" if wave_type == "BANDS" else "rings_direction", direction)
        w.inputs["Scale"].default_value, w.inputs["Distortion"].default_value = 1.7, distortion
        w.inputs["Detail"].default_value, w.inputs["Phase Offset"].default_value = 1.5, 0.4
        t.links.new(centred.outputs[0], w.inputs["Vector"])
        out[f"wave_{wave_type.lower()}_{direction.lower()}_{profile.lower()}"] = w.outputs["Fac"]
    # Distortion > 1 amplifies float rounding at every turn: 9e-4 at depth 8-10 with 1.7 (measured), so the deep
    # case is checked at 0.5 (1.6e-6)
    for depth, distortion in ((0, 1.7), (2, 1.7), (10, 0.5)):
        mg = new(t, "ShaderNodeTexMagic", turbulence_depth=depth)
        mg.inputs["Scale"].default_value, mg.inputs["Distortion"].default_value = 1.3, distortion
        t.links.new(centred.outputs[0], mg.inputs["Vector"])
        out[f"magic_{depth}"] = mg.outputs["Color"]
    for kind in ("LINEAR", "CONSTANT", "EASE", "B_SPLINE", "CARDINAL"):
        ramp = new(t, "ShaderNodeValToRGB")
        ramp.color_ramp.interpolation = kind
        els = ramp.color_ramp.elements
        els[0].position, els[0].color = 0.3, (1.0, 0.1, 0.2, 1.0)
        els[1].position, els[1].color = 0.72, (0.0, 0.3, 1.0, 1.0)
        mid = els.new(0.47)
        mid.color = (0.2, 0.9, 0.1, 1.0)
        t.links.new(sep.outputs[0], ramp.inputs["Fac"])
        out[f"ramp_{kind.lower()}"] = ramp.outputs["Color"]
    curve = new(t, "ShaderNodeRGBCurve")
    curve.mapping.curves[3].points.new(0.5, 0.7)
    curve.mapping.curves[0].points.new(0.4, 0.2)
    curve.mapping.update()
    curve.inputs["Fac"].default_value = 0.85
    t.links.new(uv, curve.inputs["Color"])
    out["rgb_curves"] = curve.outputs["Color"]
    vcurve = new(t, "ShaderNodeVectorCurve")
    vcurve.mapping.curves[0].points.new(0.3, 0.6)
    vcurve.mapping.curves[1].points.new(-0.2, 0.4)
    vcurve.mapping.update()
    t.links.new(centred.outputs[0], vcurve.inputs["Vector"])
    shown = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(vcurve.outputs[0], shown.inputs[0])
    shown.inputs[1].default_value, shown.inputs[2].default_value = (0.2, 0.2, 0.2), (0.5, 0.5, 0.5)
    out["vector_curves"] = shown.outputs[0]
    fcurve = new(t, "ShaderNodeFloatCurve")
    fcurve.mapping.curves[0].points.new(0.35, 0.8)
    fcurve.mapping.extend = "EXTRAPOLATED"
    fcurve.mapping.update()
    fcurve.inputs["Factor"].default_value = 0.9
    wide = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(sep.outputs[0], wide.inputs[0])
    wide.inputs[1].default_value, wide.inputs[2].default_value = 2.0, -0.5  # beyond [0, 1]: extrapolated
    t.links.new(wide.outputs[0], fcurve.inputs["Value"])
    out["float_curve"] = fcurve.outputs[0]
    build_math(t, uv, sep, out)
    build_cells(t, uv, out)
    return out


def build_cells(t, uv, out):
    """Brick (the mortar mask; squash and offset rows with a saturated tint: exact; the default tint: within
    |Color 2 - Color 1|) and Voronoi (F1 3D, F2 2D, the cell colour: within VORONOI_BOUND)."""
    for name, props, values, output in (
            ("brick_fac", {}, {"Mortar Smooth": 0.4, "Mortar Size": 0.06}, "Fac"),
            ("brick_rows", {"squash": 0.6, "squash_frequency": 3, "offset": 0.3, "offset_frequency": 2},
             {"Mortar Smooth": 0.4, "Mortar Size": 0.05, "Bias": 1.0}, "Color"),
            ("brick_tinted", {}, {}, "Color")):
        b = new(t, "ShaderNodeTexBrick", **props)
        b.inputs["Scale"].default_value = 4.3
        for k, v in values.items():
            b.inputs[k].default_value = v
        t.links.new(uv, b.inputs["Vector"])
        out[name] = b.outputs[output]
    for name, props, output in (("voronoi_3D_F1", {}, "Distance"),
                                ("voronoi_2D_F2", {"voronoi_dimensions": "2D", "feature": "F2"}, "Distance"),
                                ("voronoi_3D_color", {}, "Color")):
        v = new(t, "ShaderNodeTexVoronoi", **props)
        v.inputs["Scale"].default_value = 4.3
        t.links.new(uv, v.inputs["Vector"])
        out[name] = v.outputs[output]


def build_math(t, uv, sep, out):
    """The Math and Vector Math operations reverse_math.py maps, on a = 4u - 2 (vectors: a point spanning
    negative and positive components), shown as result * k + 0.5 so the emission stays positive."""
    a = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(sep.outputs[0], a.inputs[0])
    a.inputs[1].default_value, a.inputs[2].default_value = 4.0, -2.0
    for op in ("INVERSE_SQRT", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "TRUNC", "MODULO", "WRAP", "SNAP", "PINGPONG",
               "ARCTANGENT", "SINH", "COSH", "TANH", "RADIANS", "DEGREES"):
        m = new(t, "ShaderNodeMath", operation=op)
        t.links.new(a.outputs[0], m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = 0.7, (-0.4 if op == "WRAP" else 0.9)
        shown = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
        t.links.new(m.outputs[0], shown.inputs[0])
        shown.inputs[1].default_value, shown.inputs[2].default_value = (0.002 if op == "DEGREES" else 0.1), 0.5
        out[f"math_{op.lower()}"] = shown.outputs[0]
    p = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(uv, p.inputs[0])
    p.inputs[1].default_value, p.inputs[2].default_value = (4.0, 3.0, 0.0), (-2.0, -1.2, 0.35)
    for op in ("PROJECT", "REFLECT", "REFRACT", "FACEFORWARD", "MODULO", "WRAP", "SNAP"):
        m = new(t, "ShaderNodeVectorMath", operation=op)
        t.links.new(p.outputs[0], m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = (0.3, -0.8, 0.5), (0.9, 0.2, -0.3)
        m.inputs[3].default_value = 1.4
        shown = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
        t.links.new(m.outputs[0], shown.inputs[0])
        shown.inputs[1].default_value, shown.inputs[2].default_value = (0.1, 0.1, 0.1), (0.5, 0.5, 0.5)
        out[f"vector_math_{op.lower()}"] = shown.outputs[0]


# -- building, exposing and round-tripping the cases (the export tests and bench/export_fidelity.py) -------------
def expose(group, outputs) -> list[str]:
    """Give the group a colour output per (name -> socket) of ``outputs``, linked to it; returns the names."""
    gout = next((n for n in group.nodes if n.bl_idname == "NodeGroupOutput"), None) or group.nodes.new(
        "NodeGroupOutput")
    for name, socket in outputs.items():
        group.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketColor")
        group.links.new(socket, gout.inputs[name])
    return list(outputs)


def case_group(name: str = "blender_nodes", make=build):
    """A node group whose colour outputs are the cases ``make(group, uv)`` returns; (group, output names)."""
    import bpy

    group = bpy.data.node_groups.new(name, "ShaderNodeTree")
    coords = group.nodes.new("ShaderNodeTexCoord")
    return group, expose(group, make(group, coords.outputs["UV"]))


def _tiles(count: int) -> int:
    k = 1
    while k * k < count:
        k += 1
    return k


def mosaic_material(group, names: list[str]):
    """An Emission material showing output ``names[i]`` of the group in tile i of a k x k grid over the plane
    the recipe camera sees (UV 0.25-0.75): the tile index from the UV picks the output through Mix nodes whose
    factor is exactly 0 or 1, so every pixel carries its output's value unchanged."""
    from mtlx_bridge.addon.tools.render import emission_material

    mat, emission = emission_material(f"mosaic {group.name}")
    t = mat.node_tree
    k = _tiles(len(names))
    node = t.nodes.new("ShaderNodeGroup")
    node.node_tree = group
    sep = t.nodes.new("ShaderNodeSeparateXYZ")
    t.links.new(t.nodes.new("ShaderNodeTexCoord").outputs["UV"], sep.inputs[0])
    cell = []
    for axis in (0, 1):
        scaled = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
        t.links.new(sep.outputs[axis], scaled.inputs[0])
        scaled.inputs[1].default_value, scaled.inputs[2].default_value = 2.0 * k, -0.5 * k
        floor = new(t, "ShaderNodeMath", operation="FLOOR")
        t.links.new(scaled.outputs[0], floor.inputs[0])
        cell.append(floor.outputs[0])
    index = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(cell[1], index.inputs[0])
    index.inputs[1].default_value = float(k)
    t.links.new(cell[0], index.inputs[2])
    shown = None
    for i, name in enumerate(names):
        if shown is None:
            shown = node.outputs[name]
            continue
        pick = new(t, "ShaderNodeMath", operation="COMPARE")
        t.links.new(index.outputs[0], pick.inputs[0])
        pick.inputs[1].default_value, pick.inputs[2].default_value = float(i), 0.5
        mix = new(t, "ShaderNodeMix", data_type="RGBA", blend_type="MIX")
        t.links.new(pick.outputs[0], mix.inputs["Factor"])
        t.links.new(shown, mix.inputs[6])
        t.links.new(node.outputs[name], mix.inputs[7])
        shown = mix.outputs[2]
    t.links.new(shown, emission.inputs["Color"])
    return mat


# Outputs per mosaic render. The re-imported 70-case group in one mosaic is more than Cycles' SVM stack holds on
# Blender 5.0 and 4.5 ("out of SVM stack space, shader too big": every output renders 0); 5.3 renders it.
MOSAIC_OUTPUTS = 16


def render_mosaic(group, names: list[str], tile: int = SIZE) -> dict[str, list[tuple[float, ...]]]:
    """Cycles renders of the mosaic, MOSAIC_OUTPUTS outputs at a time (tile x tile pixels per output): output
    name -> its tile's RGB pixels."""
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene

    out: dict[str, list[tuple[float, ...]]] = {}
    for start in range(0, len(names), MOSAIC_OUTPUTS):
        batch = names[start:start + MOSAIC_OUTPUTS]
        k = _tiles(len(batch))
        result = render(setup_recipe_scene(mosaic_material(group, batch), size=k * tile))
        out.update({name: [result.pixel((i % k) * tile + x, (i // k) * tile + y)[:3] for y in range(tile)
                           for x in range(tile)] for i, name in enumerate(batch)})
    return out


def mosaic_uvs(names: list[str], tile: int = SIZE) -> dict[str, list[tuple[float, float]]]:
    """The plane's UV at each pixel of render_mosaic's tiles, in the same order."""
    from mtlx_bridge.addon.tools.render import RenderResult

    out: dict[str, list[tuple[float, float]]] = {}
    for start in range(0, len(names), MOSAIC_OUTPUTS):
        batch = names[start:start + MOSAIC_OUTPUTS]
        k = _tiles(len(batch))
        plane = RenderResult("", k * tile, k * tile, [])
        out.update({name: [plane.uv_of_pixel((i % k) * tile + x, (i // k) * tile + y) for y in range(tile)
                           for x in range(tile)] for i, name in enumerate(batch)})
    return out


def worst(a: dict, b: dict) -> dict[str, float]:
    """Per output, the largest channel difference between two mosaics."""
    return {name: max(abs(p - q) for pa, pb in zip(a[name], b[name], strict=True)
                      for p, q in zip(pa, pb, strict=True)) for name in a}


def round_trip(group, names: list[str], path, tile: int = SIZE):
    """Blender -> MaterialX -> Blender: the group's mosaic rendered, the group exported to ``path``, Blender
    reset, the document imported again and its group's mosaic rendered. Returns (output -> worst difference,
    the export's report)."""
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    from tests.bpy.harness import reset_blender

    before = render_mosaic(group, names, tile)
    name = group.name
    report = export_materialx(path, (), [group], ExportOptions())
    reset_blender()
    again, result = import_materialx(str(path))
    assert result is not None, again.errors
    return worst(before, render_mosaic(result.groups[name], names, tile)), report
