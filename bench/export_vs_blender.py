"""Blender's own nodes out to MaterialX, ours against Blender's exporter, side by side in one run.

For each node type and mode: a material UV -> the node -> Emission (strength 1) -> Material Output on a plane.
Blender renders it (Cycles, the exact-colour plane of addon/tools/render.py, SIZE x SIZE pixels). Then:

- ours: ``export_materialx`` of the material; the written document's surface_unlit emission colour, evaluated by
  the core (mtlx_core/evaluate.py) at every pixel's UV, against Blender's pixel: exact (<= 1e-4), approximate
  (the max error), or lost (reported unsupported, or nothing reaches the emission).
- Blender's: ``bpy.ops.wm.usd_export(generate_materialx_network=True, ...)`` of the plane; the MaterialX network
  in the USD (UsdShade prims whose ids are stdlib nodedefs) is read back into a MaterialX graph (``from_usd``)
  and evaluated the same way from the uniform_edf colour: exported (<= 1e-4), stub (connected, but computes
  something else: the max error), or lost (a constant, nothing of the node left).

Color Ramp and the curves export the table Cycles bakes from them (gather records it, ``GNode.lut``).

Usage: python bench/export_vs_blender.py [--size 6]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from common import load_bridge  # this script's folder is first on sys.path

EXACT = 1e-4


def _new(tree, idname, **props):
    node = tree.nodes.new(idname)
    for key, value in props.items():
        setattr(node, key, value)
    return node


def _sock(node, ident):
    return next(s for s in node.inputs if s.identifier == ident)


def _mix(blend):
    def build(t, uv):
        m = _new(t, "ShaderNodeMix", data_type="RGBA", blend_type=blend)
        _sock(m, "Factor_Float").default_value = 0.65
        t.links.new(uv, _sock(m, "A_Color"))
        _sock(m, "B_Color").default_value = (0.9, 0.35, 0.6, 1.0)
        return m.outputs[2]
    return build


def _ramp(kind):
    def build(t, uv):
        sep = _new(t, "ShaderNodeSeparateXYZ")
        t.links.new(uv, sep.inputs[0])
        r = _new(t, "ShaderNodeValToRGB")
        r.color_ramp.interpolation = kind
        els = r.color_ramp.elements
        els[0].position, els[0].color = 0.3, (1.0, 0.1, 0.2, 1.0)
        els[1].position, els[1].color = 0.72, (0.0, 0.3, 1.0, 1.0)
        els.new(0.47).color = (0.2, 0.9, 0.1, 1.0)
        t.links.new(sep.outputs[0], r.inputs["Fac"])
        return r.outputs["Color"]
    return build


def _curves(t, uv):
    c = _new(t, "ShaderNodeRGBCurve")
    c.mapping.curves[3].points.new(0.5, 0.7)
    c.mapping.curves[0].points.new(0.4, 0.2)
    c.mapping.update()
    t.links.new(uv, c.inputs["Color"])
    return c.outputs["Color"]


def _simple(idname, output, **props):
    def build(t, uv):
        n = _new(t, idname, **{k: v for k, v in props.items() if not k[0].isupper()})
        for k, v in props.items():
            if k[0].isupper():
                _sock(n, k).default_value = v
        t.links.new(uv, n.inputs[next(i for i, s in enumerate(n.inputs) if s.identifier in ("Vector", "Color"))])
        return n.outputs[output]
    return build


def _combine_hsl(t, uv):
    sep = _new(t, "ShaderNodeSeparateXYZ")
    t.links.new(uv, sep.inputs[0])
    c = _new(t, "ShaderNodeCombineColor", mode="HSL")
    t.links.new(sep.outputs[0], c.inputs[0])
    t.links.new(sep.outputs[1], c.inputs[1])
    c.inputs[2].default_value = 0.4
    return c.outputs[0]


def _map_range(kind):
    def build(t, uv):
        sep = _new(t, "ShaderNodeSeparateXYZ")
        t.links.new(uv, sep.inputs[0])
        m = _new(t, "ShaderNodeMapRange", interpolation_type=kind)
        t.links.new(sep.outputs[0], m.inputs[0])
        for ident, v in (("From Min", 0.3), ("From Max", 0.7), ("To Min", 0.9), ("To Max", 0.1), ("Steps", 3.0)):
            _sock(m, ident).default_value = v
        return m.outputs[0]
    return build


def _math(op, b=0.7, c=0.9):
    def build(t, uv):
        sep = _new(t, "ShaderNodeSeparateXYZ")
        t.links.new(uv, sep.inputs[0])
        m = _new(t, "ShaderNodeMath", operation=op)
        t.links.new(sep.outputs[0], m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = b, c
        return m.outputs[0]
    return build


def _ramp_input(idname, low, high):
    """u mapped to [low, high] into the node's first input (Blackbody's temperature, Wavelength's nm)."""
    def build(t, uv):
        sep = _new(t, "ShaderNodeSeparateXYZ")
        t.links.new(uv, sep.inputs[0])
        scale = _new(t, "ShaderNodeMath", operation="MULTIPLY_ADD")
        t.links.new(sep.outputs[0], scale.inputs[0])
        scale.inputs[1].default_value, scale.inputs[2].default_value = high - low, low
        n = _new(t, idname)
        t.links.new(scale.outputs[0], n.inputs[0])
        return n.outputs[0]
    return build


_blackbody = _ramp_input("ShaderNodeBlackbody", 1000.0, 12000.0)
_wavelength = _ramp_input("ShaderNodeWavelength", 400.0, 700.0)


CASES = {
    "Mix Multiply": _mix("MULTIPLY"), "Mix Burn": _mix("BURN"), "Mix Dodge": _mix("DODGE"),
    "Mix Soft Light": _mix("SOFT_LIGHT"), "Mix Linear Light": _mix("LINEAR_LIGHT"), "Mix Exclusion": _mix("EXCLUSION"),
    "Mix Hue": _mix("HUE"), "Mix Saturation": _mix("SATURATION"), "Mix Value": _mix("VALUE"),
    "Mix Color": _mix("COLOR"),
    "Color Ramp Linear": _ramp("LINEAR"), "Color Ramp Constant": _ramp("CONSTANT"),
    "Color Ramp Ease": _ramp("EASE"), "Color Ramp B-Spline": _ramp("B_SPLINE"),
    "Color Ramp Cardinal": _ramp("CARDINAL"), "RGB Curves": _curves,
    "Bright/Contrast": _simple("ShaderNodeBrightContrast", 0, Bright=0.1, Contrast=0.7),
    "Hue/Saturation/Value": _simple("ShaderNodeHueSaturation", 0, Hue=0.62, Saturation=1.3, Value=0.8),
    "Map Range Stepped": _map_range("STEPPED"), "Map Range Smootherstep": _map_range("SMOOTHERSTEP"),
    "Noise 3D (fBm, detail 2)": _simple("ShaderNodeTexNoise", "Fac", Scale=3.0, Detail=2.0),
    "Noise 2D (fBm, detail 1.5)": _simple("ShaderNodeTexNoise", "Fac", noise_dimensions="2D", Scale=3.0,
                                          Detail=1.5),
    "Checker": _simple("ShaderNodeTexChecker", "Color", Scale=7.0),
    "Gradient Radial": _simple("ShaderNodeTexGradient", "Fac", gradient_type="RADIAL"),
    "Gradient Quadratic Sphere": _simple("ShaderNodeTexGradient", "Fac", gradient_type="QUADRATIC_SPHERE"),
    "Noise 3D distorted (0.8)": _simple("ShaderNodeTexNoise", "Fac", Scale=3.0, Detail=2.0, Distortion=0.8),
    "Wave Bands (sine)": _simple("ShaderNodeTexWave", "Fac", Scale=1.7),
    "Wave Rings (saw, distortion 1.2)": _simple("ShaderNodeTexWave", "Fac", wave_type="RINGS", wave_profile="SAW",
                                                Scale=1.7, Distortion=1.2),
    "Magic (depth 2)": _simple("ShaderNodeTexMagic", "Color", Scale=1.3),
    "Separate HSL (hue)": _simple("ShaderNodeSeparateColor", "Red", mode="HSL"),
    "Combine HSL": _combine_hsl,
    "Math Ping-Pong": _math("PINGPONG"), "Math Wrap": _math("WRAP", 0.7, 0.2), "Math Smooth Min": _math("SMOOTH_MIN"),
    "Math Compare": _math("COMPARE", 0.5, 0.2),
    "Brick (mortar, saturated tint)": _simple("ShaderNodeTexBrick", "Color", Scale=4.3, Bias=1.0),
    "Brick (tinted)": _simple("ShaderNodeTexBrick", "Color", Scale=4.3),
    "Voronoi F1 3D": _simple("ShaderNodeTexVoronoi", "Distance", Scale=4.3),
    "Voronoi F2 2D": _simple("ShaderNodeTexVoronoi", "Distance", voronoi_dimensions="2D", feature="F2", Scale=4.3),
    "White Noise 3D": _simple("ShaderNodeTexWhiteNoise", "Value"),
    "Blackbody": _blackbody,
    "Wavelength": _wavelength,
}


def _material(name, build):
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    t = mat.node_tree
    t.nodes.clear()
    out = t.nodes.new("ShaderNodeOutputMaterial")
    em = t.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 1.0
    t.links.new(em.outputs[0], out.inputs["Surface"])
    uv = t.nodes.new("ShaderNodeTexCoord").outputs["UV"]
    t.links.new(build(t, uv), em.inputs["Color"])
    return mat


# -- Blender's USD network read back as a MaterialX graph -------------------------------------------------------
def from_usd(path: Path, material: str, library):
    """The MaterialX network Blender wrote for ``material``, as a document with one nodegraph "B" whose output
    "out" is the emission colour (the uniform_edf's colour), or None when that colour is a constant."""
    from mtlx_bridge.addon.table.recipe import port_types
    from mtlx_bridge.mtlx_core.model import Document, Input, Node, NodeGraph, Output
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.GetTypeName() == "Material" and (
        p.GetAttribute("userProperties:blender:data_name").Get() or p.GetName()) == material)
    shaders = {p.GetPath(): UsdShade.Shader(p) for p in Usd.PrimRange(prim) if p.GetTypeName() == "Shader"}

    def source(attr_owner, name):
        """(shader path, output name) an input or nodegraph output reads, through nodegraph outputs."""
        conn = attr_owner.GetConnectedSources() if hasattr(attr_owner, "GetConnectedSources") else None
        sources = conn[0] if conn else []
        if not sources:
            return None
        src = sources[0]
        api = src.source
        if api.GetPrim().GetTypeName() == "NodeGraph":
            return source(UsdShade.NodeGraph(api.GetPrim()).GetOutput(src.sourceName), src.sourceName)
        return api.GetPrim().GetPath(), src.sourceName

    doc = Document()
    graph = NodeGraph("nodegraph", {"name": "B"})
    doc.add(graph)
    names = {path: f"n{i}_{path.name}" for i, path in enumerate(shaders)}
    edf_color = None
    for path, shader in shaders.items():
        nd = library.nodedefs.get(str(shader.GetIdAttr().Get()))
        if nd is None:
            continue
        ins, outs = port_types(nd)
        node = Node(nd.node, {"name": names[path], "type": next(iter(outs.values())) if len(outs) == 1 else
                              "multioutput", "nodedef": nd.name})
        for inp in shader.GetInputs():
            iname = inp.GetBaseName()
            if iname not in ins:
                continue
            attrs = {"name": iname, "type": ins[iname]}
            src = source(inp, iname)
            if src is not None and src[0] in names:
                attrs["nodename"] = names[src[0]]
                if src[1] != "out":
                    attrs["output"] = src[1]
            elif inp.Get() is not None:
                value = inp.Get()
                attrs["value"] = (", ".join(f"{float(c):g}" for c in value) if hasattr(value, "__len__")
                                  and not isinstance(value, str) else str(value).lower() if isinstance(value, bool)
                                  else str(value))
            else:
                continue
            node.add(Input("input", attrs))
        graph.add(node)
        if nd.node == "uniform_edf":
            edf_color = source(shader.GetInput("color"), "color")
    if edf_color is None or edf_color[0] not in names:
        return None
    graph.add(Output("output", {"name": "out", "type": "color3", "nodename": names[edf_color[0]]}))
    return doc


def _worst(doc, path: str, result, size: int, library) -> float:
    from mtlx_bridge.mtlx_core.evaluate import Evaluator

    ev = Evaluator(doc, library)
    worst = 0.0
    for y in range(size):
        for x in range(size):
            got = ev.evaluate_path(path, at=result.uv_of_pixel(x, y)).value
            got = tuple(got)[:3] if isinstance(got, (tuple, list)) else (got,) * 3
            worst = max(worst, *(abs(a - b) for a, b in zip(got, result.pixel(x, y)[:3], strict=True)))
    return worst


def _ours(mat, folder: Path, result, size: int, library) -> str:
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.mtlx_core.read import read_file

    path = folder / f"ours_{mat.name.replace('/', '_').replace(' ', '_')}.mtlx"
    report = export_materialx(path, [mat])
    if report.unsupported:
        return "lost"
    doc = read_file(path)
    unlit = next((el for el in doc.children if getattr(el, "tag", "") == "surface_unlit"), None)
    if unlit is None or unlit.input("emission_color") is None:
        return "lost"
    try:
        worst = _worst(doc, f"{unlit.name}/emission_color", result, size, library)
    except Exception as exc:
        return f"not evaluated ({type(exc).__name__})"
    return "exact" if worst <= EXACT else f"approximate ({worst:.2g})"


def _blender(mat, obj, folder: Path, result, size: int, library) -> str:
    import bpy

    for o in bpy.context.scene.objects:
        o.select_set(o is obj)
    path = folder / f"blender_{len(list(folder.iterdir()))}.usda"
    bpy.ops.wm.usd_export(filepath=str(path), selected_objects_only=True, generate_materialx_network=True,
                          generate_preview_surface=False, export_lights=False, export_cameras=False,
                          export_animation=False)
    doc = from_usd(path, mat.name, library)
    if doc is None:
        return "lost"
    try:
        worst = _worst(doc, "B/out", result, size, library)
    except Exception as exc:
        return f"stub (not evaluated: {type(exc).__name__})"
    return "exported" if worst <= EXACT else f"stub ({worst:.2g})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=6)
    args = parser.parse_args()
    load_bridge()
    import bpy
    from mtlx_bridge.addon.blender import compat
    from mtlx_bridge.addon.tools.render import render, setup_recipe_scene
    from mtlx_bridge.mtlx_core.library import load_library

    site = str(compat.bundled_site_packages())
    if site not in sys.path:
        sys.path.append(site)  # pxr, for reading Blender's USD
    library = load_library()
    folder = Path(tempfile.mkdtemp(prefix="export_vs_blender_"))
    rows = []
    for name, build in CASES.items():
        bpy.ops.wm.read_factory_settings(use_empty=True)
        mat = _material(name, build)
        result = render(setup_recipe_scene(mat, size=args.size))
        obj = next(o for o in bpy.data.scenes["mtlx_measure"].objects if o.type == "MESH")
        bpy.context.window_manager  # noqa: B018 - the USD exporter needs a context; the factory scene has one
        if obj.name not in bpy.context.scene.objects:
            bpy.context.scene.collection.objects.link(obj)
        rows.append((name, _ours(mat, folder, result, args.size, library),
                     _blender(mat, obj, folder, result, args.size, library)))
    print("| Node (mode) | ours | Blender 5.0 USD + MaterialX |")
    print("|---|---|---|")
    for name, ours, blender in rows:
        print(f"| {name} | {ours} | {blender} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
