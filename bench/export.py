"""Export speed, measured side by side in one run: our MaterialX export of the 5,000-node nested benchmark
material, and of a small Principled material against Blender's own C++ MaterialX export.

1. The nested document of bench/common.py (default 5,000 nodes in 50 graphs, 10 chains nested 5 deep) is
   imported; a material sums the outputs of its ten top-level graphs (Math Add) into an Emission, and that
   material is exported. Printed: the whole ``export_materialx``, and its floor, ``gather`` alone (reading the
   trees through bpy, which any exporter pays): the ratio export / gather says how far above that floor we are.
   Blender's exporter can't be compared on it: it folds the constant graph into a single value.
2. A material an artist builds (``nested_material``): a Principled BSDF fed by a group holding a group, inside
   it a Noise Texture through a Color Ramp and a Mix in Multiply mode (Base Color) and a Bump of the noise
   (Normal), on a one-triangle mesh. Ours: ``export_materialx`` of the material. Blender's:
   ``bpy.ops.wm.usd_export(selected_objects_only=True, generate_materialx_network=True,
   generate_preview_surface=False, export_textures_mode="KEEP", ...)`` of that object, to .usda and to .usdc (the
   faster one is the baseline). Alternating runs, medians. Ratio ours / Blender (goal <= 1.0x), and the load
   average the runs shared.

   What each side does (not the same work: the ratio is of these, as a user gets them). Blender's: the
   operator, evaluating the selected object, a USD stage with its mesh, the material and its MaterialX network
   (groups flattened, constants folded, the Color Ramp dropped: a handful of shader prims), written to a
   temporary file renamed over the target. Ours: the library's freshness check (stats of its definition files),
   gather (bpy), the natives pass (every node expanded: the noise's octaves, the Ease ramp as polynomial pieces
   within 2e-6), unmap, the document text, and the atomic write (a temporary file, fsync, rename). Printed beside
   the times: the nodes each side writes, and our atomic write of the same bytes alone (its fsync is most of it
   on a slow disk; the USD writer doesn't fsync).

Usage: python bench/export.py [--nodes 5000] [--per-graph 100] [--depth 5] [--repeat 3] [--repeat-small 25]
"""

from __future__ import annotations

import os
import re
import statistics
import tempfile
from pathlib import Path

from common import arguments, generate, load_bridge, timed  # this script's folder is first on sys.path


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


def _group(name: str, inputs: dict[str, str], outputs: dict[str, str]):
    import bpy

    group = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for sock, kind in inputs.items():
        group.interface.new_socket(sock, in_out="INPUT", socket_type=kind)
    for sock, kind in outputs.items():
        group.interface.new_socket(sock, in_out="OUTPUT", socket_type=kind)
    return group, group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")


def nested_material():
    """Principled BSDF fed by a group holding a group: inside, a Noise Texture through a Color Ramp (three stops,
    Ease) and a Mix in Multiply mode gives Base Color, and a Bump of the noise gives Normal."""
    inner, gin, gout = _group("bench_inner", {"Vector": "NodeSocketVector", "Tint": "NodeSocketColor"},
                              {"Color": "NodeSocketColor", "Normal": "NodeSocketVector"})
    t = inner
    noise = t.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value, noise.inputs["Detail"].default_value = 4.0, 3.0
    ramp = t.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = "EASE"
    ramp.color_ramp.elements.new(0.5).color = (0.9, 0.4, 0.1, 1.0)
    mix = t.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
    mix.inputs["Factor"].default_value = 0.8
    bump = t.nodes.new("ShaderNodeBump")
    bump.inputs["Distance"].default_value = 0.02
    t.links.new(gin.outputs["Vector"], noise.inputs["Vector"])
    t.links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    t.links.new(ramp.outputs["Color"], next(s for s in mix.inputs if s.identifier == "A_Color"))
    t.links.new(gin.outputs["Tint"], next(s for s in mix.inputs if s.identifier == "B_Color"))
    t.links.new(next(s for s in mix.outputs if s.identifier == "Result_Color"), gout.inputs["Color"])
    t.links.new(noise.outputs["Fac"], bump.inputs["Height"])
    t.links.new(bump.outputs["Normal"], gout.inputs["Normal"])
    outer, oin, oout = _group("bench_outer", {"Vector": "NodeSocketVector"},
                              {"Color": "NodeSocketColor", "Normal": "NodeSocketVector"})
    node = outer.nodes.new("ShaderNodeGroup")
    node.node_tree = inner
    node.inputs["Tint"].default_value = (0.7, 0.8, 1.0, 1.0)
    outer.links.new(oin.outputs["Vector"], node.inputs["Vector"])
    outer.links.new(node.outputs["Color"], oout.inputs["Color"])
    outer.links.new(node.outputs["Normal"], oout.inputs["Normal"])

    mat, tree = _material("bench_nested_group")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    coords = tree.nodes.new("ShaderNodeTexCoord")
    group = tree.nodes.new("ShaderNodeGroup")
    group.node_tree = outer
    tree.links.new(coords.outputs["UV"], group.inputs["Vector"])
    tree.links.new(group.outputs["Color"], bsdf.inputs["Base Color"])
    tree.links.new(group.outputs["Normal"], bsdf.inputs["Normal"])
    tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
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


def count_nodes(mtlx: Path, usda: Path) -> tuple[int, int]:
    """Nodes written: ours (elements other than ports, graphs and the document), Blender's (Shader prims)."""
    ours = re.findall(r"<(\w+)[\s>]", mtlx.read_text())
    skip = {"materialx", "nodegraph", "input", "output"}
    return sum(tag not in skip for tag in ours), len(re.findall(r"^\s*def Shader ", usda.read_text(), re.M))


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
    from mtlx_bridge.mtlx_core.write import write_bytes_atomic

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

    # 2. the nested-group material: ours against Blender's USD + MaterialX export, alternating, median
    bpy.ops.wm.read_factory_settings(use_empty=True)
    small = nested_material()
    one_triangle(small)
    usd = {"selected_objects_only": True, "generate_materialx_network": True, "generate_preview_surface": False,
           "export_textures_mode": "KEEP", "export_lights": False, "export_cameras": False,
           "export_animation": False}
    report = export_materialx(tmp / "nested_group_check.mtlx", [small])
    bpy.ops.wm.usd_export(filepath=str(tmp / "nested_group_check.usda"), **usd)
    written = (tmp / "nested_group_check.mtlx").read_bytes()
    ours, blender, writes = [], {"usda": [], "usdc": []}, []
    for i in range(args.repeat_small):  # alternating, so every exporter sees the same machine load
        ours.append(timed(lambda i=i: export_materialx(tmp / f"small{i}.mtlx", [small])))
        for ext, times in blender.items():
            times.append(timed(lambda ext=ext, i=i: bpy.ops.wm.usd_export(filepath=str(tmp / f"small{i}.{ext}"),
                                                                            **usd)))
        writes.append(timed(lambda i=i: write_bytes_atomic(written, tmp / f"write{i}.mtlx")))
    base_ext = min(blender, key=lambda e: statistics.median(blender[e]))
    med_ours, med_blender = statistics.median(ours), statistics.median(blender[base_ext])
    print(f"nested-group material (Noise -> Color Ramp -> Mix Multiply, Bump, in a group in a group; Principled), "
          f"median of {args.repeat_small}; ours: {len(report.unsupported)} unsupported, {len(report.warnings)} "
          "warnings")
    nodes_ours, nodes_blender = count_nodes(tmp / "nested_group_check.mtlx", tmp / "nested_group_check.usda")
    print(f"  nodes written: ours {nodes_ours}, Blender's {nodes_blender} shader prims")
    print(f"  ours (export_materialx): {med_ours * 1e3:8.2f} ms   best {min(ours) * 1e3:.2f}   its atomic write "
          f"of the same bytes alone: {statistics.median(writes) * 1e3:.2f} ms")
    for ext, times in blender.items():
        print(f"  Blender usd_export .{ext} + MaterialX: {statistics.median(times) * 1e3:8.2f} ms   "
              f"best {min(times) * 1e3:.2f}")
    print(f"  ratio ours / Blender (.{base_ext}), medians: {med_ours / med_blender:.2f}x   (goal <= 1.0x)")
    # The machine's load, as `uptime` gives it: the medians move with it, the ratio much less.
    print("  load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
