"""Import speed: our MaterialX import against raw-bpy builds of the same nodes and links, in one run.

The document is bench/common.py's nested one: N nodes spread over nested graphs of `--per-graph` nodes each
(default: 5,000 nodes in 50 graphs, 10 chains nested 5 deep). Two floors build exactly the same node groups,
interface sockets, nodes (named as the import names them: after their MaterialX elements), links and values with
bpy and no MaterialX work at all, innermost groups first:

- plain: one bpy call per thing, in the order a script would write them (a node, its name, its values, its link);
- bulk: bpy's cheaper paths, as our builder takes them: every interface before any group node, values in one
  ``inputs.foreach_set`` per node, enum writes that change nothing skipped, links after the tree's nodes.

A node's name is part of what the import makes (scripts find nodes by their MaterialX names; export writes them),
and bpy makes each name write update the whole tree like any other property write (about 40 us a node in these
100-node trees), so the floors pay for it too. The plain floor is also timed without the names, to show what
they cost.

Ours is read + upgrade + validate + plan + build. Its ratio to the plain floor is the figure of merit (goal
<= 1.1x, the median of alternating runs), printed as the ratio of the medians and as the median of each round's
own ratio (the sides of a round run back to back, so that one is steady where the machine's speed drifts); the
ratio to the bulk floor says what is left above bpy's own cost.
Each run is timed in wall and CPU seconds: CPU time leaves out the waits for a core on a shared machine.

`--load` repeats the comparison while a second process keeps one core busy. `--deep N` (default 1,000) imports
a chain of N nodegraphs each nested in the previous, against the same floors building the chain of groups.
Then (unless `--no-scaling`) it shows how our import scales from 1k to 20k nodes.

Usage: python bench/import.py [--nodes 5000] [--per-graph 100] [--depth 5] [--repeat 5] [--load] [--deep 1000]
                              [--no-scaling]
"""

from __future__ import annotations

import statistics
import tempfile
from collections.abc import Callable
from pathlib import Path

# this script's folder is first on sys.path
from common import arguments, busy_core, generate, load_average, load_bridge, measured


def _children(spec: list) -> dict[str, str]:
    return {parent: path for path, parent, _, _ in spec if parent is not None}


def raw_build(spec: list, names: bool = True) -> None:
    """The plain floor: the same groups, nodes and links with one bpy call each, innermost first (``names``:
    named as the import names them)."""
    import bpy

    groups: dict[str, object] = {}
    child_of = _children(spec)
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
            if names:
                child_node.name = _leaf(child_of[path])
            child_node.node_tree = groups[child_of[path]]
            g.links.new(gin.outputs[0], child_node.inputs[0])
        for i, cat in enumerate(cats):
            n = g.nodes.new("ShaderNodeMath")
            if names:
                n.name = f"n{i}"
            n.operation = "MULTIPLY" if cat == "multiply" else "ADD"
            n.inputs[1].default_value = 1.0001 if cat == "multiply" else 0.001
            if i == 0:
                g.links.new(child_node.outputs[0] if child_node else gin.outputs[0], n.inputs[0])
            else:
                g.links.new(prev.outputs[0], n.inputs[0])
            prev = n
        g.links.new(prev.outputs[0], gout.inputs[0])
        groups[path] = g


def _leaf(path: str) -> str:
    return path.rsplit("/", 1)[-1]


def raw_build_bulk(spec: list) -> None:
    """The bulk floor: the same result through bpy's cheaper paths (see the module's doc)."""
    import bpy

    order = list(reversed(spec))
    groups: dict[str, object] = {}
    for path, _parent, _cats, _has_child in order:
        g = bpy.data.node_groups.new(path, "ShaderNodeTree")
        g.interface.new_socket("y", in_out="OUTPUT", socket_type="NodeSocketFloat")
        g.interface.new_socket("x", in_out="INPUT", socket_type="NodeSocketFloat")
        groups[path] = g
    child_of = _children(spec)
    for path, _parent, cats, has_child in order:
        g = groups[path]
        nodes = g.nodes
        gin = nodes.new("NodeGroupInput")
        gout = nodes.new("NodeGroupOutput")
        source = gin.outputs[0]
        links = []
        if has_child:
            child_node = nodes.new("ShaderNodeGroup")
            child_node.name = _leaf(child_of[path])
            child_node.node_tree = groups[child_of[path]]
            links.append((source, child_node.inputs[0]))
            source = child_node.outputs[0]
        for i, cat in enumerate(cats):
            n = nodes.new("ShaderNodeMath")
            n.name = f"n{i}"
            if cat == "multiply":  # ADD is the default
                n.operation = "MULTIPLY"
            n.inputs.foreach_set("default_value", (0.5, 1.0001 if cat == "multiply" else 0.001, 0.5))
            links.append((source, n.inputs[0]))
            source = n.outputs[0]
        links.append((source, gout.inputs[0]))
        for a, b in links:
            g.links.new(a, b)


def _ours(path: Path, warnings: list[str] | None = None) -> Callable[[], None]:
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    def run() -> None:
        report, result = import_materialx(str(path))
        if result is None:
            raise SystemExit("benchmark document failed to import: " + "; ".join(report.errors[:3]))
        if warnings is not None:
            warnings[:] = report.warnings
    return run


def compare(label: str, path: Path, spec: list, repeat: int) -> dict[str, list[tuple[float, float]]]:
    """Alternating runs of ours and both floors (the order rotates each round, so no side always goes first)."""
    sides: dict[str, Callable[[], None]] = {"ours": _ours(path), "plain": lambda: raw_build(spec),
                                            "bulk": lambda: raw_build_bulk(spec),
                                            "unnamed": lambda: raw_build(spec, names=False)}
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in sides}
    names = list(sides)
    for r in range(repeat):
        for name in names[r % len(names):] + names[:r % len(names)]:
            runs[name].append(measured(sides[name], fresh_scene=True))
    _print(label, runs)
    return runs


def _print(label: str, runs: dict[str, list[tuple[float, float]]]) -> None:
    def med(name: str, i: int) -> float:
        return statistics.median(t[i] for t in runs[name])

    n = len(runs["ours"])
    print(f"{label} ({n} alternating runs; {load_average()})")
    for name, what in (("ours", "ours (read + validate + plan + build)"), ("plain", "raw bpy, plain calls"),
                       ("bulk", "raw bpy, bulk paths"), ("unnamed", "raw bpy, plain calls, nodes unnamed")):
        print(f"  {what:38s} median wall {med(name, 0):7.3f} s  cpu {med(name, 1):7.3f} s   "
              f"best wall {min(t[0] for t in runs[name]):7.3f} s")
    def paired(floor: str, i: int) -> float:
        # Each round runs every side back to back: the median of the rounds' own ratios cancels the machine's
        # slower and faster minutes (a shared host here swings the same build by 2x within minutes).
        return statistics.median(a[i] / b[i] for a, b in zip(runs["ours"], runs[floor], strict=True))

    for floor in ("plain", "bulk", "unnamed"):
        print(f"  ratio ours / {floor:7s}: medians wall {med('ours', 0) / med(floor, 0):.2f}x  "
              f"cpu {med('ours', 1) / med(floor, 1):.2f}x; per round wall {paired(floor, 0):.2f}x  "
              f"cpu {paired(floor, 1):.2f}x" + ("   (goal <= 1.1x)" if floor == "plain" else ""))


def main() -> int:
    parser = arguments(__doc__, repeat_help="alternating runs of each side (default 5)")
    parser.set_defaults(repeat=5)
    parser.add_argument("--load", action="store_true", help="also measure with one core kept busy")
    parser.add_argument("--deep", type=int, default=1000, help="levels of the nesting case (0: skip it)")
    parser.add_argument("--no-scaling", action="store_true")
    args = parser.parse_args()

    load_bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    load_library()  # cached on disk and in memory; loading the standard library is not what we measure
    tmp = Path(tempfile.mkdtemp(prefix="mtlx_bench_"))
    text, spec = generate(args.nodes, args.per_graph, args.depth)
    path = tmp / "bench.mtlx"
    path.write_text(text)
    label = f"{args.nodes} nodes in {len(spec)} graphs nested {args.depth} deep"
    compare(label, path, spec, args.repeat)
    if args.load:
        with busy_core():
            compare(label + ", one core kept busy", path, spec, args.repeat)
    if args.deep:
        deep(args.deep, tmp, max(1, min(args.repeat, 3)))
    if not args.no_scaling:
        print(f"scaling (ours, one run each; {load_average()}):")
        for n in (1000, 2000, 5000, 10000, 20000):
            t, _s = generate(n, args.per_graph, args.depth)
            p = tmp / f"scale_{n}.mtlx"
            p.write_text(t)
            wall, cpu = measured(_ours(p), fresh_scene=True)
            print(f"  {n:6d} nodes  wall {wall:7.3f} s  cpu {cpu:7.3f} s  {cpu / n * 1e6:7.1f} us/node (cpu)")
    return 0


def deep(levels: int, tmp: Path, repeat: int) -> None:
    """A chain of `levels` nodegraphs, each nested in the previous, with one node each."""
    text, spec = generate(levels, 1, levels)
    path = tmp / f"deep_{levels}.mtlx"
    path.write_text(text)
    warnings: list[str] = []
    measured(_ours(path, warnings), fresh_scene=True)  # once first, for what the importer says at this depth
    compare(f"{levels} nodegraphs each nested in the previous", path, spec, repeat)
    said = [w for w in warnings if "levels of groups" in w]
    print("  the import is whole; it says: " + (said[0] if said else "nothing about the depth"))


if __name__ == "__main__":
    raise SystemExit(main())
