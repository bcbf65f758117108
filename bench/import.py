"""Import speed: our MaterialX import against a raw-bpy build of the same nodes and links, in one run.

The document is bench/common.py's nested one: N nodes spread over nested graphs of `--per-graph` nodes each
(default: 5,000 nodes in 50 graphs, 10 chains nested 5 deep). The baseline builds exactly the same node groups,
nodes and links with plain bpy calls, innermost groups first (the fastest order, see shared FACTS), with no
MaterialX work at all: it is the floor any importer stands on. The ratio ours / raw is the figure of merit
(goal <= 1.2x). Then it shows how our import scales from 1k to 20k nodes.

Usage: python bench/import.py [--nodes 5000] [--per-graph 100] [--depth 5] [--repeat 3] [--no-scaling]
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from common import arguments, generate, load_bridge, timed  # this script's folder is first on sys.path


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


def main() -> int:
    parser = arguments(__doc__)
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
        our_times.append(timed(ours(path), fresh_scene=True))
        raw_times.append(timed(lambda: raw_build(spec), fresh_scene=True))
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
            sec = timed(ours(p), fresh_scene=True)
            print(f"  {n:6d} nodes  {sec:7.3f} s  {sec / n * 1e6:7.1f} us/node")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
