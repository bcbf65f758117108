"""Import speed: our MaterialX import against a raw-bpy build of the same nodes and links, in one run.

The document has N nodes spread over nested graphs of `--per-graph` nodes each (default: 5,000 nodes in 50
graphs, 10 chains nested 5 deep). The baseline builds exactly the same node groups, nodes and links with plain
bpy calls, innermost groups first (the fastest order, see shared FACTS), with no MaterialX work at all: it is
the floor any importer stands on. The ratio ours / raw is the figure of merit (goal <= 1.2x).
Then it shows how our import scales from 1k to 20k nodes.

Usage: python bench/import.py [--nodes 5000] [--per-graph 100] [--depth 5] [--repeat 3] [--no-scaling]
"""

from __future__ import annotations

import argparse
import runpy
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_bridge():
    return runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()  # the loader addon/cli.py uses itself


def generate(nodes: int, per_graph: int, depth: int) -> tuple[str, list]:
    """The document text, plus a structural description the raw-bpy baseline rebuilds.

    Graphs form chains `c{k}_0/c{k}_1/…` nested `depth` deep. Each graph has an interface input `x`, a chain of
    alternating multiply/add float nodes, and an output `y`; a child graph's `x` reads its parent's `x`
    (interfacename), and the parent's first node reads the child's `y` (nodegraph=).
    """
    graphs = max(1, nodes // per_graph)
    chains = max(1, graphs // depth)
    spec: list = []  # (name_path, parent_path or None, node categories, has_child)
    lines = ['<?xml version="1.0"?>', '<materialx version="1.39">']
    for c in range(chains):
        levels = min(depth, graphs - c * depth) if c == chains - 1 else depth
        _emit_chain(lines, spec, f"c{c}", levels, per_graph)
    lines.append("</materialx>")
    return "\n".join(lines) + "\n", spec


def _emit_chain(lines: list[str], spec: list, prefix: str, levels: int, per_graph: int) -> None:
    opened: list[str] = []
    for level in range(levels):
        name = f"{prefix}_{level}"
        pad = "  " * (level + 1)
        path = "/".join([*opened, name])
        lines.append(f'{pad}<nodegraph name="{name}">')
        src = 'value="0.5"' if level == 0 else 'interfacename="x"'
        lines.append(f'{pad}  <input name="x" type="float" {src} />')
        has_child = level + 1 < levels
        cats = []
        for i in range(per_graph):
            cat = "multiply" if i % 2 == 0 else "add"
            cats.append(cat)
            if i == 0:
                first = (f'nodegraph="{prefix}_{level + 1}" output="y"' if has_child
                         else 'interfacename="x"')
                lines.append(f'{pad}  <{cat} name="n{i}" type="float">')
                lines.append(f'{pad}    <input name="in1" type="float" {first} />')
            else:
                lines.append(f'{pad}  <{cat} name="n{i}" type="float">')
                lines.append(f'{pad}    <input name="in1" type="float" nodename="n{i - 1}" />')
            lines.append(f'{pad}    <input name="in2" type="float" value="{1.0001 if cat == "multiply" else 0.001}" />')
            lines.append(f"{pad}  </{cat}>")
        spec.append((path, "/".join(opened) or None, cats, has_child))
        opened.append(name)
    for level in reversed(range(levels)):
        pad = "  " * (level + 1)
        lines.append(f'{pad}  <output name="y" type="float" nodename="n{per_graph - 1}" />')
        lines.append(f"{pad}</nodegraph>")


def raw_build(spec: list) -> None:
    """The same groups, nodes and links with plain bpy, innermost first."""
    import bpy

    groups: dict[str, object] = {}
    for path, _parent, cats, has_child in reversed(spec):
        g = bpy.data.node_groups.new(path, "ShaderNodeTree")
        g.interface.new_socket("y", in_out="OUTPUT", socket_type="NodeSocketFloat")
        g.interface.new_socket("x", in_out="INPUT", socket_type="NodeSocketFloat")
        gin = g.nodes.new("NodeGroupInput")
        gout = g.nodes.new("NodeGroupOutput")
        prev = None
        child_node = None
        if has_child:
            child_node = g.nodes.new("ShaderNodeGroup")
            child_node.node_tree = groups[next(p for p, par, _, _ in spec if par == path)]
            g.links.new(gin.outputs[0], child_node.inputs[0])
        for i, cat in enumerate(cats):
            n = g.nodes.new("ShaderNodeMath")
            n.operation = "MULTIPLY" if cat == "multiply" else "ADD"
            n.inputs[1].default_value = 1.0001 if cat == "multiply" else 0.001
            if i == 0:
                g.links.new(child_node.outputs[0] if child_node else gin.outputs[0], n.inputs[0])
            else:
                g.links.new(prev.outputs[0], n.inputs[0])
            prev = n
        g.links.new(prev.outputs[0], gout.inputs[0])
        groups[path] = g


def timed(fn) -> float:
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=5000)
    parser.add_argument("--per-graph", type=int, default=100)
    parser.add_argument("--depth", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-scaling", action="store_true")
    args = parser.parse_args()

    load_bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.library import load_library

    load_library()  # cached on disk and in memory; loading the standard library is not what we measure
    tmp = Path(tempfile.mkdtemp(prefix="mtlx_bench_"))

    def ours(path: Path):
        def run():
            report, result = import_materialx(str(path))
            if result is None:
                raise SystemExit("benchmark document failed to import: " + "; ".join(report.errors[:3]))
        return run

    text, spec = generate(args.nodes, args.per_graph, args.depth)
    path = tmp / "bench.mtlx"
    path.write_text(text)
    our_times, raw_times = [], []
    for _ in range(args.repeat):  # interleaved, so both see the same machine load
        our_times.append(timed(ours(path)))
        raw_times.append(timed(lambda: raw_build(spec)))
    ours_best, raw_best = min(our_times), min(raw_times)
    print(f"{args.nodes} nodes in {len(spec)} graphs nested {args.depth} deep (best of {args.repeat})")
    print(f"  ours (read + validate + plan + build): {ours_best:8.3f} s   median {statistics.median(our_times):.3f}")
    print(f"  raw bpy (same nodes and links):        {raw_best:8.3f} s   median {statistics.median(raw_times):.3f}")
    print(f"  ratio ours / raw bpy: {ours_best / raw_best:.2f}x   (goal <= 1.2x)")
    if not args.no_scaling:
        print("scaling (ours, one run each):")
        for n in (1000, 2000, 5000, 10000, 20000):
            t, _s = generate(n, args.per_graph, args.depth)
            p = tmp / f"scale_{n}.mtlx"
            p.write_text(t)
            sec = timed(ours(p))
            print(f"  {n:6d} nodes  {sec:7.3f} s  {sec / n * 1e6:7.1f} us/node")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
