"""What the import and export benchmarks share: the package loader, their command line and the nested document.

The benchmark document has N float nodes spread over nested graphs of ``--per-graph`` nodes each (default: 5,000
nodes in 50 graphs, 10 chains nested 5 deep). bench/import.py builds it against raw bpy; bench/export.py imports it
and exports it again. Both run as scripts (``python bench/import.py``), so this folder is first on sys.path.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_bridge():
    """The repository as the ``mtlx_bridge`` package, loaded the way addon/cli.py loads it."""
    import runpy

    return runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()


def arguments(doc: str, repeat_help: str = "runs of each measurement") -> argparse.ArgumentParser:
    """A parser with the options of the nested document (and ``--repeat``); a benchmark adds its own."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=5000)
    parser.add_argument("--per-graph", type=int, default=100)
    parser.add_argument("--depth", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3, help=repeat_help)
    return parser


def timed(fn: Callable[[], object], fresh_scene: bool = False) -> float:
    """Seconds one call takes; ``fresh_scene``: reset Blender to an empty factory scene first (not timed)."""
    return measured(fn, fresh_scene)[0]


def measured(fn: Callable[[], object], fresh_scene: bool = False) -> tuple[float, float]:
    """Wall and CPU seconds of one call (``fresh_scene`` as in ``timed``). CPU time is the steadier figure on a
    machine other work shares: it leaves out the time this process waited for a core."""
    if fresh_scene:
        import bpy

        bpy.ops.wm.read_factory_settings(use_empty=True)
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def load_average() -> str:
    """The 1/5/15-minute load averages, printed with every measurement (the machine's other work shows here)."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


@contextlib.contextmanager
def busy_core(enabled: bool = True) -> Iterator[None]:
    """A second process spinning on one core for the duration (a loaded machine, made on purpose)."""
    if not enabled:
        yield
        return
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield
    finally:
        spinner.kill()
        spinner.wait()


# -- the nested benchmark document ------------------------------------------------------------------------------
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
