"""The OSL fallback (import option approximate="osl") against MaterialX's own OSL, node by node.

    .venv/bin/python bench/osl_fallback.py --out DIR [--size 8] [--only ND_a,ND_b]

For every library nodedef the option turns into a Script node (an approximate recipe or a placeholder whose
library has a genosl source: imp/osl_plan.py), the one-node document of bench/fidelity.py is imported twice,
natively and with approximate="osl", and both imports, MaterialX's generated OSL (fidelity_lib.Reference) and
the core evaluator are compared per pixel on fidelity's measuring plane, with Cycles' OSL on for every render.

DIR/report.json: {ND: {"native_vs_osl", "fallback_vs_osl", "fallback_vs_eval", "note"}} (maximum absolute
differences over pixels and channels; null where an answer is missing, ``note`` says why), and a summary line.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fidelity_lib import CHANNELS

from fidelity import Runner, _max_err, nodedef_document  # this folder is first on sys.path


class FallbackRunner(Runner):
    """fidelity's Runner importing with one ``approximate`` choice, every render with Cycles' OSL on."""

    approximate = "native"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.inst.render = functools.partial(self.inst.render, osl=True)

    def _import(self, path: Path):
        from mtlx_bridge.addon.context import ImportOptions
        from mtlx_bridge.addon.imp.pipeline import import_materialx

        report, result = import_materialx(str(path), ImportOptions(search_paths=self.search,
                                                                   approximate=self.approximate))
        self.last_report = report
        return report, result


# The point a spatial node reads (its defaultgeomprop input): texcoord * SCALE + OFFSET, so the plane's UV window
# (0.5 wide) spans six lattice cells of a noise instead of part of one, and split edges fall between pixels.
SCALE, OFFSET, Z = 12.0, (-2.3, 1.6), 0.37


def spread_document(nd, text: str) -> str:
    """fidelity's one-node document with every geometric input driven by a scaled texcoord."""
    spatial = [i for i in nd.inputs() if i.get("defaultgeomprop") and i.type in ("vector2", "vector3")]
    if not spatial:
        return text
    nodes = ['    <texcoord name="fid_tc" type="vector2" />',
             '    <multiply name="fid_s" type="vector2"><input name="in1" type="vector2" nodename="fid_tc" />'
             f'<input name="in2" type="float" value="{SCALE}" /></multiply>',
             '    <add name="fid_p2" type="vector2"><input name="in1" type="vector2" nodename="fid_s" />'
             f'<input name="in2" type="vector2" value="{OFFSET[0]}, {OFFSET[1]}" /></add>',
             '    <separate2 name="fid_xy" type="multioutput"><input name="in" type="vector2" nodename="fid_p2" />'
             '</separate2>',
             '    <combine3 name="fid_p3" type="vector3"><input name="in1" type="float" nodename="fid_xy" '
             'output="outx" /><input name="in2" type="float" nodename="fid_xy" output="outy" />'
             f'<input name="in3" type="float" value="{Z}" /></combine3>']
    head = f'    <{nd.qualified_node} name="n" '
    at = text.index(head)
    end = text.index("\n", at) + 1
    inputs = "".join(f'      <input name="{i.name}" type="{i.type}" nodename="fid_p{2 if i.type == "vector2" else 3}"'
                     " />\n" for i in spatial)
    return text[:at] + "\n".join(nodes) + "\n" + text[at:end] + inputs + text[end:]


def _errors(answers, key: str, other: str) -> float | None:
    worst = None
    for ans in answers:
        a, b = getattr(ans, key), getattr(ans, other)
        channels = min(CHANNELS[ans.type], *(x.shape[-1] for x in (a, b) if x is not None))
        err = _max_err(a, b, channels)[0]
        if err is not None:
            worst = err if worst is None else max(worst, err)
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--size", type=int, default=8)
    parser.add_argument("--only", default="")
    parser.add_argument("--reference-library", choices=("core", "pypi"), default="core",
                        help="definitions MaterialX's OSL is generated from (pypi: for nodedefs the core's lacks)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.time()
    native, fallback = (FallbackRunner(args.size, args.reference_library) for _ in range(2))
    fallback.approximate = "osl"
    only = {n for n in args.only.split(",") if n}
    from mtlx_bridge.addon.imp.osl_plan import fallback_nodedefs

    # --only may also name nodedefs whose definitions reach converted nodes (randomcolor reads cellnoise).
    nodedefs = [fallback.lib.nodedefs[n] for n in sorted(only)] if only else fallback_nodedefs(fallback.lib)
    report: dict = {}
    for nd in nodedefs:
        text, outputs, _ = nodedef_document(nd, seed=1)
        text = spread_document(nd, text)
        outputs = [(path, mtype) for path, mtype in outputs if mtype in CHANNELS]  # an integer can't be shown
        entry: dict = {}
        for runner, key in ((native, "native"), (fallback, "fallback")):
            path = runner.tmp / f"{nd.name}.mtlx"
            path.write_text(text)
            answers = runner.measure(nd.name, path, outputs)
            entry[f"{key}_vs_osl"] = _errors(answers, "native", "osl")
            entry[f"{key}_vs_eval"] = _errors(answers, "native", "eval")
            notes = sorted({f"{k}: {v}" for a in answers for k, v in a.why.items()})
            if key == "fallback":
                converted = sorted({r["nodedef"] for r in runner.last_report.osl_nodes})
                if converted != [nd.name]:
                    notes.append(f"imported as OSL: {', '.join(converted) or 'nothing'}")
            if notes:
                entry[f"{key}_note"] = "; ".join(notes)
        report[nd.name] = entry
        print(f"{nd.name:32s} native {_fmt(entry['native_vs_osl'])}  osl {_fmt(entry['fallback_vs_osl'])}  "
              f"osl-vs-eval {_fmt(entry['fallback_vs_eval'])}", flush=True)
    (args.out / "report.json").write_text(json.dumps(report, indent=1))
    worst = max((e["fallback_vs_osl"] for e in report.values() if e["fallback_vs_osl"] is not None), default=None)
    print(f"{len(report)} nodedefs; worst fallback vs MaterialX's OSL {_fmt(worst)}; {time.time() - started:.0f} s")
    return 0


def _fmt(x: float | None) -> str:
    return "   n/a  " if x is None else f"{x:.2e}"


if __name__ == "__main__":
    sys.exit(main())
