"""Library conversion speed: N generated documents, ``--jobs 1`` against ``--jobs 2``, in one run.

Each generated document is a small textured material (an image, a noise, a mix and a multiply feeding a
standard_surface, and a second material with a constant colour): about what one package of a public library
holds. Reported: documents per second for each job count, the speed-up, and the per-document overhead of the
library conversion over a plain import of the same document (import_materialx alone, measured in this process,
after a warm-up): asset marking, the facts read for the tags, the part .blend, the merge.

Usage: python bench/library.py [--docs 200] [--jobs 2] [--keep DIR]
"""

from __future__ import annotations

import argparse
import runpy
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from png_writer import flat_png

ROOT = Path(__file__).resolve().parent.parent

DOC = """<?xml version="1.0"?>
<materialx version="1.39" doc="generated material {i}">
  <nodegraph name="NG_{i}">
    <image name="img" type="color3"><input name="file" type="filename" value="tex.png" /></image>
    <noise2d name="noise" type="float"><input name="amplitude" type="float" value="{a}" /></noise2d>
    <mix name="mix" type="color3">
      <input name="fg" type="color3" nodename="img" />
      <input name="bg" type="color3" value="0.2, 0.3, {a}" />
      <input name="mix" type="float" nodename="noise" />
    </mix>
    <multiply name="mul" type="color3">
      <input name="in1" type="color3" nodename="mix" />
      <input name="in2" type="float" value="0.9" />
    </multiply>
    <output name="out" type="color3" nodename="mul" />
  </nodegraph>
  <standard_surface name="SR_{i}" type="surfaceshader">
    <input name="base_color" type="color3" nodegraph="NG_{i}" output="out" />
    <input name="specular_roughness" type="float" value="{a}" />
  </standard_surface>
  <surfacematerial name="M_{i}" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_{i}" />
  </surfacematerial>
  <standard_surface name="SR_{i}_flat" type="surfaceshader">
    <input name="base_color" type="color3" value="{a}, 0.5, 0.5" />
  </standard_surface>
  <surfacematerial name="M_{i}_flat" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_{i}_flat" />
  </surfacematerial>
</materialx>
"""


def generate(folder: Path, count: int) -> Path:
    """`count` documents in one folder per ten (each folder a catalog), each with its texture."""
    src = folder / "generated"
    for i in range(count):
        sub = src / f"set{i // 10:03d}" / f"doc{i:04d}"
        sub.mkdir(parents=True, exist_ok=True)
        (sub / f"doc{i:04d}.mtlx").write_text(DOC.format(i=i, a=round(0.1 + 0.8 * (i % 10) / 10, 3)))
        (sub / "tex.png").write_bytes(flat_png((180, 90, 40), 8))
    return src


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--docs", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=2, help="the parallel job count compared with 1 (default 2)")
    parser.add_argument("--keep", metavar="DIR", help="work in DIR (kept) instead of a temporary folder")
    args = parser.parse_args()
    runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()
    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.library import LibraryOptions, convert

    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="mtlx_bench_library_"))
    src = generate(work, args.docs)
    docs = sorted(src.rglob("*.mtlx"))
    import_materialx(str(docs[0]))  # warm-up: the definitions and the table load once per process
    singles = []
    for doc in docs[:: max(1, len(docs) // 20)]:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        start = time.perf_counter()
        report, result = import_materialx(str(doc))
        singles.append(time.perf_counter() - start)
        assert result is not None, report.errors
    single = statistics.median(singles)
    rates = {}
    for jobs in (1, args.jobs):
        out = work / f"jobs{jobs}" / "LIB.blend"
        start = time.perf_counter()
        report = convert([src], out, LibraryOptions(jobs=jobs))
        seconds = time.perf_counter() - start
        if not report.ok or report.converted != args.docs:
            print(f"jobs {jobs}: {len(report.failed)} failed: {report.failed[:1]}", file=sys.stderr)
            return 1
        rates[jobs] = (args.docs / seconds, seconds)
        converting = sum(d["seconds"] for d in report.documents)
        by = Counter(d.get("worker") for d in report.documents)
        print(f"--jobs {jobs}: {args.docs} documents in {seconds:.2f} s = {rates[jobs][0]:.2f} documents/s "
              f"(conversion times add up to {converting:.1f} s, merge {report.merge_seconds:.1f} s; documents per "
              f"process: {', '.join(f'{k}: {v}' for k, v in sorted(by.items()))})")
    per_doc = rates[1][1] / args.docs
    print(f"speed-up --jobs {args.jobs} over --jobs 1: {rates[args.jobs][0] / rates[1][0]:.2f}x")
    print(f"one import (median of {len(singles)}): {single * 1000:.1f} ms; library per document (--jobs 1): "
          f"{per_doc * 1000:.1f} ms; overhead {(per_doc - single) * 1000:.1f} ms per document "
          f"({per_doc / single:.2f}x an import)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
