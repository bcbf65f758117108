"""The 4th channel against the core evaluator and MaterialX's own OSL, per nodedef, for every form of
table/families/channel4.py: lifted component-wise recipes, per-channel lifts, noise at MaterialX's offsets, alpha
kept, and the channel and compositing nodes written out.

bench/fidelity.py compares three channels of the native render (it shows a group output through Emission); here
the same one-node documents (``nodedef_document``) are imported and the companion output ``out.w`` is rendered
too, so red, green, blue and alpha are each compared. Run in a fresh process like tests/bpy/test_fidelity.py (the
bench puts Blender's add-on folders on sys.path for ``cycles.osl``); this file is also that process's script:
``python tests/bpy/test_channel4_fidelity.py OUT.json ND_a,ND_b``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.bpy, pytest.mark.oracle]
ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-4
CASES = (
    "ND_add_color4FA", "ND_mix_vector4_vector4", "ND_clamp_vector4", "ND_ifgreater_color4", "ND_remap_color4FA",
    "ND_smoothstep_vector4", "ND_burn_color4", "ND_screen_color4", "ND_constant_vector4", "ND_over_color4",
    "ND_matte_color4", "ND_disjointover_color4", "ND_premult_color4", "ND_unpremult_color4", "ND_in_color4",
    "ND_combine4_color4", "ND_combine2_vector4VV", "ND_convert_color4_vector4", "ND_luminance_color4",
    "ND_normalize_vector4", "ND_image_color4", "ND_noise3d_color4", "ND_noise2d_vector4",
)
# The 4th channel only: their first three channels are Blender's own noise channels (noise.py, approximate).
FOURTH_ONLY = frozenset({"ND_noise3d_color4", "ND_noise2d_vector4"})


def _measure(names: list[str]) -> dict:
    sys.path.insert(0, str(ROOT / "bench"))
    import numpy as np
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.addon.table.types import companion
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.flatten import flatten_document
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.write import to_string

    import fidelity as bench  # the bench is a script folder, loaded in this process only

    runner = bench.Runner(8)
    out: dict = {}
    for name in names:
        nd = runner.lib.nodedefs[name]
        text, outputs, _driven = bench.nodedef_document(nd, seed=1)
        path = runner.tmp / f"{name}.mtlx"
        path.write_text(text)
        before = runner.inst.snapshot()
        doc = read_file(path)
        _report, result = runner._import(path)
        flat = bench.Flat(to_string(flatten_document(doc, runner.lib, expand_definitions=False)), path.parent)
        entry: dict = {"exact": recipe_for(nd).exact}
        for opath, otype in outputs:
            ans = bench.Answers(otype)
            want = runner._evaluate(Evaluator(doc, runner.lib), opath, ans)
            graph, output = opath.rsplit("/", 1)
            group = result.groups[graph]
            got = runner.inst.render(runner.inst.native_material(group, output))[..., :3]
            if bench.CHANNELS[otype] == 4:
                fourth = runner.inst.render(runner.inst.native_material(group, companion(output)))[..., :1]
                got = np.concatenate([got, fourth], axis=-1)
            else:
                got = got[..., :bench.CHANNELS[otype]]
            osl = runner._reference(flat, opath, otype, ans)
            for key, ref in (("eval", want), ("osl", osl)):
                if ref is None:
                    entry[f"{key}_{output}"] = None
                    continue
                diff = np.abs(ref[..., :got.shape[-1]] - got)
                entry[f"{key}_{output}"] = [float(diff[..., :3].max()), float(diff[..., 3:].max(initial=0.0))]
        runner.inst.release(before)
        out[name] = entry
    return out


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    report = tmp_path_factory.mktemp("channel4") / "report.json"
    proc = subprocess.run([sys.executable, __file__, str(report), ",".join(CASES)], capture_output=True, text=True,
                          timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return json.loads(report.read_text())


def test_every_case_was_measured_four_ways(measured):
    assert set(measured) == set(CASES)
    for name, entry in measured.items():
        assert all(v is not None for k, v in entry.items() if k != "exact"), (name, entry)


def _reference_alpha_differs() -> frozenset[tuple[str, str]]:
    """Reference answers whose 4th channel the reference itself gets wrong on this Blender: Cycles 5.0's (and
    4.5's) OSL texture() reads alpha 0 from a file without an alpha channel, where MaterialX means 1 and Cycles
    5.3 gives 1 (measured on 5.0.1: the reference's alpha off by exactly 1, our render within 6e-8 of the core's
    evaluation, which the eval_ entries still check)."""
    import bpy

    return frozenset({("ND_image_color4", "osl_out")}) if bpy.app.version < (5, 3, 0) else frozenset()


def test_exact_recipes_agree_on_all_four_channels(measured):
    failures = []
    for name, entry in measured.items():
        if name in FOURTH_ONLY:
            assert not entry["exact"], name
            continue
        assert entry["exact"], name
        failures += [f"{name} {k}: rgb {v[0]:.3g}, 4th {v[1]:.3g}" for k, v in entry.items()
                     if k != "exact" and max(v if (name, k) not in _reference_alpha_differs() else v[:1]) > TOL]
    assert not failures, "\n".join(failures)


def test_noise_fourth_channel_is_materialx_noise_at_its_offset(measured):
    """The approximate noises are exact where channel4.py says: their 4th channel."""
    for name in FOURTH_ONLY:
        for key, (_rgb, fourth) in ((k, v) for k, v in measured[name].items() if k != "exact"):
            assert fourth <= TOL, (name, key, fourth)


def main(argv: list[str]) -> int:
    import runpy

    runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()
    Path(argv[0]).write_text(json.dumps(_measure(argv[1].split(",")), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
