"""Startup: `addon/cli.py import` of a small document as a fresh process, against `python -c "import bpy"` alone.

Each round starts both as subprocesses, alternating, and prints the medians of: `import bpy` alone; the CLI's
time to its first node (the moment the builder makes it, reported by the child) and its total (the .blend
written, the process ended). What the CLI costs beyond `import bpy` is theirs minus it.

Python caches compiled modules in __pycache__; an environment with PYTHONDONTWRITEBYTECODE set (CI here sets it)
compiles every module of ours again in every process. Both are measured: "bytecode cached" runs with a private
PYTHONPYCACHEPREFIX warmed by one run first (the work tree is not written), "no bytecode" with
PYTHONDONTWRITEBYTECODE=1 and no cache.

Usage: python bench/startup.py [--repeat 5] [--document samples/nested_material.mtlx] [--load]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, busy_core, load_average  # this script's folder is first on sys.path

CLI = ROOT / "addon" / "cli.py"
MARK = "@first-node "
# The CLI exactly as `python addon/cli.py import ...` runs it, plus a note of when the builder makes its first
# node (a wrapper around TreeBuilder._make_node; importing the builder first moves no work, it only moves `import
# bpy` a little earlier, which the import command does anyway).
CHILD = """
import importlib, runpy, sys, time
cli = runpy.run_path(sys.argv[1])
cli["load_package"]()
builder = importlib.import_module("mtlx_bridge.addon.imp.builder")
make = builder.TreeBuilder._make_node
def first(self, *args, **kwargs):
    if not getattr(first, "seen", False):
        first.seen = True
        print("MARK" + repr(time.time()), file=sys.stderr, flush=True)
    return make(self, *args, **kwargs)
builder.TreeBuilder._make_node = first
sys.argv = sys.argv[1:]
sys.exit(cli["main"]())
""".replace("MARK", MARK)


def _run(argv: list[str], env: dict[str, str]) -> tuple[float, float | None]:
    """Total wall seconds of one process, and when it made its first node (seconds after it started)."""
    start = time.time()
    done = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=ROOT)
    total = time.time() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv[:3])}... failed ({done.returncode}):\n{done.stderr[-2000:]}")
    first = next((float(line[len(MARK):]) - start for line in done.stderr.splitlines() if line.startswith(MARK)),
                 None)
    return total, first


def measure(document: Path, repeat: int, env: dict[str, str], label: str) -> None:
    out = Path(tempfile.mkdtemp(prefix="mtlx_startup_")) / "out.blend"
    bare = [sys.executable, "-c", "import bpy"]
    ours = [sys.executable, "-c", CHILD, str(CLI), "import", str(document), "-o", str(out)]
    _run(ours, env)  # warms the disk cache (and the bytecode cache where there is one); not counted
    bpy_times, totals, firsts = [], [], []
    for r in range(repeat):
        pair = [("bpy", bare), ("ours", ours)]
        for name, argv in pair if r % 2 == 0 else reversed(pair):
            total, first = _run(argv, env)
            if name == "bpy":
                bpy_times.append(total)
            else:
                totals.append(total)
                firsts.append(first)
    b, t = statistics.median(bpy_times), statistics.median(totals)
    f = statistics.median(x for x in firsts if x is not None)
    print(f"{label} ({repeat} alternating runs; {load_average()})")
    print(f"  python -c 'import bpy'          median {b:6.2f} s")
    print(f"  cli import: first node          median {f:6.2f} s   ({f - b:+.2f} s beyond import bpy)")
    print(f"  cli import: total (.blend out)  median {t:6.2f} s   ({t - b:+.2f} s beyond import bpy, "
          f"{t / b:.2f}x)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--document", type=Path, default=ROOT / "samples" / "nested_material.mtlx")
    parser.add_argument("--load", action="store_true", help="also measure with one core kept busy")
    args = parser.parse_args()
    document = args.document.resolve()
    cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cached["PYTHONPYCACHEPREFIX"] = tempfile.mkdtemp(prefix="mtlx_pycache_")
    uncached = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    uncached.pop("PYTHONPYCACHEPREFIX", None)
    print(f"document: {document.relative_to(ROOT) if document.is_relative_to(ROOT) else document}")
    for label, env in (("bytecode cached", cached), ("no bytecode", uncached)):
        measure(document, args.repeat, env, label)
        if args.load:
            with busy_core():
                measure(document, args.repeat, env, label + ", one core kept busy")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
