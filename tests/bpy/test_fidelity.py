"""Reference-render fidelity on the CI subset: MaterialX's own OSL in Cycles, our native translation and the core
evaluator agree on exact nodes, nested samples and the measuring instrument's own bridges.

Runs ``bench/fidelity.py --subset`` exactly as a user would (a fresh process: the bench appends Blender's bundled
add-on folders to sys.path for ``cycles.osl`` and ``oslquery``, which must not leak into this test session), then
checks its report.json and contact sheet.
"""

from __future__ import annotations

import ast
import json
import struct
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.bpy, pytest.mark.oracle]

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench" / "fidelity.py"
TOL = 1e-3
PAIRS = ("eval_vs_native", "native_vs_osl", "eval_vs_osl")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    out = tmp_path_factory.mktemp("fidelity")
    proc = subprocess.run([sys.executable, str(BENCH), "--out", str(out), "--subset"], capture_output=True,
                          text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return json.loads((out / "report.json").read_text()), out


def _subset() -> tuple[str, ...]:
    text = BENCH.read_text()
    start = text.index("SUBSET = (")
    return tuple(ast.literal_eval(text[start + len("SUBSET = "):text.index(")\n", start) + 1]))


def test_report_keeps_the_contract(run):
    report, _ = run
    assert 0.0 <= report["coverage"] <= 1.0
    assert set(report["nodedefs"]) == set(_subset())
    for name, entry in report["nodedefs"].items():
        assert isinstance(entry["exact"], bool), name
        for key in (*PAIRS, "mean_err"):
            assert key in entry, (name, key)
            assert entry[key] is None or entry[key] >= 0.0, (name, key)
        if any(entry[k] is None for k in PAIRS):
            assert entry.get("note"), f"{name}: a missing answer must say why"


def test_exact_nodes_agree_on_every_computable_answer(run):
    report, _ = run
    failures = []
    for name, entry in report["nodedefs"].items():
        if not entry["exact"]:
            continue
        computed = {k: entry[k] for k in PAIRS if entry[k] is not None}
        if not computed:
            failures.append(f"{name}: no two answers could be compared ({entry.get('note')})")
        failures += [f"{name}: {k} = {v:.3g}" for k, v in computed.items() if v > TOL]
    assert not failures, "\n".join(failures)


def test_most_of_the_subset_is_compared_three_ways(run):
    report, _ = run
    three = [n for n, e in report["nodedefs"].items() if all(e[k] is not None for k in PAIRS)]
    # Only image and noise nodes lack an evaluator answer in the subset.
    assert len(three) >= len(report["nodedefs"]) - 2, three


def test_an_inexact_node_is_reported_not_hidden(run):
    """An approximate recipe's disagreement with MaterialX's OSL is measured and reported. The subset must keep
    at least one such node (bench/fidelity.py SUBSET: ND_noise2d_vector3, whose 2nd and 3rd channels are
    Blender's; cell noise is no use here, its one cell in the measured UV window happens to agree)."""
    report, _ = run
    inexact = {n: e for n, e in report["nodedefs"].items() if not e["exact"]}
    assert inexact, "bench/fidelity.py SUBSET has no inexact node left to show the report keeps one"
    assert any(e["native_vs_osl"] is not None and e["native_vs_osl"] > TOL for e in inexact.values()), inexact


def test_nested_samples_agree_three_ways(run):
    report, _ = run
    docs = report["documents"]
    expected = {"samples/nested_seed.mtlx:parentNG/parentNGOutput", "samples/nested_three_level.mtlx:topNG/topOut",
                "samples/nested_three_level.mtlx:topNG/topPass", "samples/nested_material.mtlx:shadingNG/baseColorOut",
                "samples/nested_material.mtlx:shadingNG/roughnessOut"}
    assert expected <= set(docs)
    for key in expected:
        for pair in PAIRS:
            assert docs[key][pair] is not None and docs[key][pair] <= TOL, (key, pair, docs[key])


def test_texcoord_bridge_is_needed_and_exact(run):
    instrument = run[0]["instrument"]
    assert instrument["osl_texcoord_parametric_vs_uv"] > 0.1  # OSL's own u, v are not the UV map
    assert instrument["osl_texcoord_bridged_vs_uv"] < 1e-5


def test_closures_get_a_psnr(run):
    closures = run[0]["closures"]
    entry = closures["ND_oren_nayar_diffuse_bsdf"]
    assert entry["psnr"] is not None and entry["mae"] is not None, entry
    assert entry["psnr"] > 30.0, entry
    assert closures["samples/nested_material.mtlx:M_nested"]["psnr"] is not None


def test_contact_sheet_is_a_png_with_a_legend(run):
    _, out = run
    data = (out / "contact_sheet.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    legend = json.loads((out / "contact_sheet.json").read_text())
    assert legend and width > 0 and height > 0
    assert all(item["case"] for item in legend)
