"""More groups of Blender's own nodes for the export tests and bench/export_fidelity.py, in the shape of
export_cases.py: Blackbody and Wavelength (exact), White Noise in every dimension and Voronoi features beyond F1/F2
(approximate: MaterialX's cellnoise and worleynoise hash other cells than Blender), and Texture Coordinate's
Camera and Window (exact for the scene camera as it stands). ``build(group, uv)`` returns
output name -> socket; APPROXIMATE the rows that are not exact, with their stated bounds.

The inputs sweep each node's whole domain over the plane: the camera sees u and v in [0.25, 0.75], where
s = 2 u + v / 4 - 0.5625 runs over [0, 1] row by row (u alone would give only as many values as the plane has
columns).
"""

from __future__ import annotations

from tests.bpy.export_cases import EXACT, new

# reverse_textures3.WHITE_NOISE_BOUND and reverse_textures2.VORONOI_BOUND: both values are uniform on [0, 1)
APPROXIMATE = {**{f"white_noise_{d}": 1.0 for d in ("1D", "2D", "3D", "4D", "3D_color")},
               "voronoi_3D_edge": 1.0, "voronoi_2D_smooth": 1.0}
__all__ = ["APPROXIMATE", "EXACT", "build"]


def _sweep(t, uv, low: float, high: float):
    """low + (high - low) * s: a value that differs at every pixel of the plane."""
    sep = new(t, "ShaderNodeSeparateXYZ")
    t.links.new(uv, sep.inputs[0])
    row = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(sep.outputs[1], row.inputs[0])
    row.inputs[1].default_value = 0.125
    t.links.new(sep.outputs[0], row.inputs[2])  # u + v / 8
    out = new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
    t.links.new(row.outputs[0], out.inputs[0])
    out.inputs[1].default_value, out.inputs[2].default_value = 2.0 * (high - low), low - 0.5625 * (high - low)
    return out.outputs[0]


def build(group, uv):
    """Name -> the socket a group output of that name shows."""
    t = group
    out = {}
    # 600..12600 K: below Cycles' 800 K floor, every piece of its fit, and above its 12000 K ceiling
    bb = new(t, "ShaderNodeBlackbody")
    t.links.new(_sweep(t, uv, 600.0, 12600.0), bb.inputs["Temperature"])
    out["blackbody"] = bb.outputs[0]
    bb_low = new(t, "ShaderNodeBlackbody")
    t.links.new(_sweep(t, uv, 500.0, 2500.0), bb_low.inputs["Temperature"])
    out["blackbody_low"] = bb_low.outputs[0]
    # 360..800 nm: below 375 nm (black), 375..380 (Cycles extrapolates its first segment), the table, above 780
    wl = new(t, "ShaderNodeWavelength")
    t.links.new(_sweep(t, uv, 360.0, 800.0), wl.inputs["Wavelength"])
    out["wavelength"] = wl.outputs[0]
    scaled = new(t, "ShaderNodeVectorMath", operation="SCALE")
    scaled.inputs["Scale"].default_value = 4.3
    t.links.new(uv, scaled.inputs[0])
    w = _sweep(t, uv, -2.0, 3.0)
    for dims, output in (("1D", "Value"), ("2D", "Value"), ("3D", "Value"), ("4D", "Value"), ("3D", "Color")):
        wn = new(t, "ShaderNodeTexWhiteNoise", noise_dimensions=dims)
        if dims != "1D":  # sockets a dimension doesn't use are unavailable (not found by name)
            t.links.new(scaled.outputs[0], wn.inputs["Vector"])
        if dims in ("1D", "4D"):
            t.links.new(w, wn.inputs["W"])
        out[f"white_noise_{dims}" + ("_color" if output == "Color" else "")] = wn.outputs[output]
    for name, props, output in (("voronoi_3D_edge", {"feature": "DISTANCE_TO_EDGE"}, "Distance"),
                                ("voronoi_2D_smooth", {"voronoi_dimensions": "2D", "feature": "SMOOTH_F1"},
                                 "Distance")):
        v = new(t, "ShaderNodeTexVoronoi", **props)
        v.inputs["Scale"].default_value = 4.3
        t.links.new(uv, v.inputs["Vector"])
        out[name] = v.outputs[output]
    # Camera and Window through the scene camera's matrices (exp/camera_coords.py): exact for that camera; the
    # recipe camera sees Camera's x, y in [-1, 1] at z = 5, so it is shown scaled to [0, 1]
    coords = new(t, "ShaderNodeTexCoord")
    shown = new(t, "ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    t.links.new(coords.outputs["Camera"], shown.inputs[0])
    shown.inputs[1].default_value, shown.inputs[2].default_value = (0.5, 0.5, 0.1), (0.5, 0.5, 0.0)
    out["texcoord_camera"] = shown.outputs[0]
    out["texcoord_window"] = coords.outputs["Window"]
    return out
