"""Blender's shader nodes, exported as closures, against MaterialX's own OSL for the exported document.

    .venv-5.3/bin/python bench/export_shaders_fidelity.py [--only name,name] [--json FILE]

The materials of tests/bpy/test_export_shaders.py (one per shader node and mode) are exported into one document;
each is then rendered on the fidelity bench's lit sphere twice (bench/fidelity.py, Runner.sphere): our import of
the exported document (which that test shows renders as the Blender original does) and MaterialX's OSL for the
flattened document in a Cycles script node. The table gives the PSNR and mean absolute difference per row:
where they differ, the difference is between Cycles' closures and MaterialX's (fidelity/known_differences.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fidelity_lib import ROOT

from fidelity import Runner, spheres


def run(only: set[str]) -> dict:
    sys.path.insert(0, str(ROOT))
    from tests.bpy import test_export_shaders as cases

    runner = Runner(8)
    from mtlx_bridge.addon.context import ExportOptions
    from mtlx_bridge.addon.exp.pipeline import export_materialx

    t0 = time.perf_counter()
    mats = []
    for name, (build, _categories) in cases.CASES.items():
        if only and name not in only:
            continue
        mat, tree, out = cases._material(name)
        tree.links.new(build(tree), out.inputs["Surface"])
        mats.append(mat)
    path = runner.work / "shaders.mtlx"
    report = export_materialx(path, mats, (), ExportOptions())
    lost = sorted(u["name"] for u in report.unsupported)
    rows = spheres(runner, [(m.name, str(path), m.name, []) for m in mats])
    return {"rows": rows, "lost": lost, "seconds": time.perf_counter() - t0}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="comma-separated row names")
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args()
    result = run({n for n in args.only.split(",") if n})
    width = max((len(n) for n in result["rows"]), default=4)
    print(f"{'row':<{width}}  PSNR (dB)  mean |diff|  note")
    for name, r in result["rows"].items():
        psnr = "-" if r.get("psnr") is None else f"{r['psnr']:.1f}"
        mae = "-" if r.get("mae") is None else f"{r['mae']:.3g}"
        print(f"{name:<{width}}  {psnr:>9}  {mae:>11}  {(r.get('note') or '')[:100]}")
    print(f"\nlost in the export: {', '.join(result['lost']) or 'none'}; {result['seconds']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
