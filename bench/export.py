"""Export speed, measured side by side in one run: our MaterialX export of the 5,000-node nested benchmark
material, and of a small Principled material against Blender's own C++ MaterialX export.

1. The nested document of bench/common.py (default 5,000 nodes in 50 graphs, 10 chains nested 5 deep) is
   imported; a material sums the outputs of its ten top-level graphs (Math Add) into an Emission, and that
   material is exported. Printed: the whole ``export_materialx``, and its floor, ``gather`` alone (reading the
   trees through bpy, which any exporter pays): the ratio export / gather says how far above that floor we are.
   Blender's exporter can't be compared on it: it folds the constant graph into a single value.
2. A small material (Principled BSDF; Base Color from an Image Texture through Texture Coordinate, Mapping and a
   Mix, Roughness from a Math node reading the image, Alpha from the image's alpha) on a one-triangle mesh.
   Ours: ``export_materialx`` of the material. Blender's: ``bpy.ops.wm.usd_export(selected_objects_only=True,
   generate_materialx_network=True, generate_preview_surface=False, export_textures_mode="KEEP", ...)`` of that
   object, to .usda and to .usdc (the faster one is the baseline). Best of N, interleaved. Ratio ours / Blender
   (goal <= 1.0x).

Usage: python bench/export.py [--nodes 5000] [--per-graph 100] [--depth 5] [--repeat 3] [--repeat-small 25]
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from common import ROOT, arguments, generate, load_bridge, timed  # this script's folder is first on sys.path


def _material(name: str):
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    mat.node_tree.nodes.clear()
    return mat, mat.node_tree


def wrap_graphs(groups) -> object:
    """A material whose Emission strength is the sum of every top-level graph's first output."""
    mat, tree = _material("bench_nested")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs[0], out.inputs["Surface"])
    total = None
    for group in groups:
        node = tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        if total is None:
            total = node.outputs[0]
            continue
        add = tree.nodes.new("ShaderNodeMath")
        add.operation = "ADD"
        tree.links.new(total, add.inputs[0])
        tree.links.new(node.outputs[0], add.inputs[1])
        total = add.outputs[0]
    tree.links.new(total, emission.inputs["Strength"])
    return mat


def small_material(texture: Path):
    """Principled BSDF fed by an image (through Texture Coordinate and Mapping), a Math node and a Mix."""
    import bpy

    mat, tree = _material("bench_small")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    coords = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (2.0, 2.0, 1.0)
    image = tree.nodes.new("ShaderNodeTexImage")
    image.image = bpy.data.images.load(str(texture))
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    rough = tree.nodes.new("ShaderNodeMath")
    rough.operation = "MULTIPLY"
    rough.inputs[1].default_value = 0.5
    links = tree.links
    links.new(coords.outputs["UV"], mapping.inputs["Vector"])
    links.new(mapping.outputs[0], image.inputs["Vector"])
    links.new(image.outputs["Color"], next(s for s in mix.inputs if s.identifier == "A_Color"))
    links.new(next(s for s in mix.outputs if s.identifier == "Result_Color"), bsdf.inputs["Base Color"])
    links.new(image.outputs["Color"], rough.inputs[0])  # a colour into a float socket: its luminance
    links.new(image.outputs["Alpha"], bsdf.inputs["Alpha"])
    links.new(rough.outputs[0], bsdf.inputs["Roughness"])
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def one_triangle(mat):
    import bpy

    mesh = bpy.data.meshes.new("bench_tri")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    mesh.materials.append(mat)
    obj = bpy.data.objects.new("bench_tri", mesh)
    bpy.context.scene.collection.objects.link(obj)
    for other in bpy.context.scene.objects:
        other.select_set(other is obj)
    bpy.context.view_layer.objects.active = obj
    return obj


def main() -> int:
    parser = arguments(__doc__, repeat_help="runs of the nested export")
    parser.add_argument("--repeat-small", type=int, default=25, help="runs of each small-material export")
    args = parser.parse_args()

    load_bridge()
    import bpy
    from mtlx_bridge.addon.exp.gather import gather
    from mtlx_bridge.addon.exp.pipeline import export_materialx
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.library import load_library

    load_library()  # cached on disk and in memory, as for every export after the first
    tmp = Path(tempfile.mkdtemp(prefix="mtlx_bench_export_"))

    # 1. the nested benchmark material
    text, spec = generate(args.nodes, args.per_graph, args.depth)
    source = tmp / "nested.mtlx"
    source.write_text(text)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    import_time = timed(lambda: import_materialx(str(source)))
    tops = [g for g in bpy.data.node_groups if g.name.endswith("_0") and "/" not in g.name]
    nested = wrap_graphs(tops)
    gathers, exports = [], []
    for i in range(args.repeat):
        gathers.append(timed(lambda: gather([nested])))
        exports.append(timed(lambda i=i: export_materialx(tmp / f"nested_out{i}.mtlx", [nested])))
    report = export_materialx(tmp / "nested_check.mtlx", [nested])
    best_gather, best_export = min(gathers), min(exports)
    print(f"{args.nodes} nodes in {len(spec)} graphs nested {args.depth} deep, one material (best of {args.repeat})")
    print(f"  import (for scale):        {import_time:8.3f} s")
    print(f"  gather alone (bpy floor):  {best_gather:8.3f} s   median {statistics.median(gathers):.3f}")
    print(f"  our export:                {best_export:8.3f} s   median {statistics.median(exports):.3f}   "
          f"{best_export / args.nodes * 1e6:.0f} us/node, {len(report.unsupported)} unsupported")
    print(f"  ratio export / gather: {best_export / best_gather:.2f}x   export / import: "
          f"{best_export / import_time:.2f}x")

    # 2. a small material: ours against Blender's USD + MaterialX export
    bpy.ops.wm.read_factory_settings(use_empty=True)
    small = small_material(ROOT / "samples" / "textures" / "checker.png")
    one_triangle(small)
    usd = {"selected_objects_only": True, "generate_materialx_network": True, "generate_preview_surface": False,
           "export_textures_mode": "KEEP", "export_lights": False, "export_cameras": False,
           "export_animation": False}
    ours, blender = [], {"usda": [], "usdc": []}
    for i in range(args.repeat_small):  # interleaved, so every exporter sees the same machine load
        ours.append(timed(lambda i=i: export_materialx(tmp / f"small{i}.mtlx", [small])))
        for ext, times in blender.items():
            times.append(timed(lambda ext=ext, i=i: bpy.ops.wm.usd_export(filepath=str(tmp / f"small{i}.{ext}"),
                                                                            **usd)))
    best_ours = min(ours)
    base_ext = min(blender, key=lambda e: min(blender[e]))
    best_blender = min(blender[base_ext])
    print(f"small material (Principled + image + Mapping + Math + Mix), best of {args.repeat_small}")
    print(f"  ours (export_materialx): {best_ours * 1e3:8.2f} ms   "
          f"median {statistics.median(ours) * 1e3:.2f}")
    for ext, times in blender.items():
        print(f"  Blender usd_export .{ext} + MaterialX: {min(times) * 1e3:8.2f} ms   "
              f"median {statistics.median(times) * 1e3:.2f}")
    print(f"  ratio ours / Blender (.{base_ext}): {best_ours / best_blender:.2f}x   (goal <= 1.0x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
