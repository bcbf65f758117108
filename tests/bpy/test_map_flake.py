"""flake2d/flake3d (table/families/flake.py, approximate) against MaterialX's own OSL, rendered in Cycles.

The recipe's flakes are other shapes and other random values than MaterialX's, so pixels can't be compared one by
one; what is compared is what the outputs mean, as statistics over 48 x 48 pixels of flakes of size 0.01 on the
UV plane (about 2,300 flakes): the fraction of pixels with a flake against coverage, the mean and variance of rand
on flakes, the mean of presence, and the mean angle between flakenormal and the normal against roughness. Both
sides are also checked for the exact parts: no flake gives rand = presence = id = 0 and the base normal, and
id = floor(rand * (2^24 - 1)). This file is also the measuring process's script:
``python tests/bpy/test_map_flake.py OUT.json``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

pytestmark = [pytest.mark.bpy, pytest.mark.oracle]
ROOT = Path(__file__).resolve().parents[2]
SIZE, FLAKE_SIZE = 48, 0.01
OUTPUTS = {"id": "integer", "rand": "float", "presence": "float", "flakenormal": "vector3"}
# (coverage, roughness): the coverage curve at one roughness, the normal spread at one coverage.
CASES = ((0.2, 0.4), (0.5, 0.4), (0.8, 0.4), (0.5, 0.1), (0.5, 0.8))
# Bounds: measured differences (in the docstring of families/flake.py) with room for the sampling noise of
# ~2,300 flakes. Measured max: fraction 0.047, rand mean 0.050 (each side within 0.03 of 1/2), rand variance
# within 0.003 of 1/12, angle 8% of MaterialX's mean; MaterialX's presence mean is up to 0.114 higher (it keeps
# the highest priority of the 1.1 to 1.9 flakes overlapping a point; the recipe has one flake per point).
FRACTION, RAND_MEAN, RAND_VAR, ANGLE, PRESENCE = 0.06, 0.05, 0.012, 0.12, 0.15


def document(category: str, coverage: float, roughness: float) -> str:
    outs = "".join(f'<output name="o_{o}" type="{t}" nodename="n" output="{o}" />' for o, t in OUTPUTS.items())
    return (f'<?xml version="1.0"?>\n<materialx version="1.39"><nodegraph name="G">'
            f'<{category} name="n" type="multioutput"><input name="size" type="float" value="{FLAKE_SIZE}" />'
            f'<input name="roughness" type="float" value="{roughness}" />'
            f'<input name="coverage" type="float" value="{coverage}" /></{category}>{outs}</nodegraph></materialx>')


def statistics(px: dict) -> dict:
    """What the outputs mean, over the pixels (flakenormal against the plane's normal, +Z)."""
    import numpy as np

    rand, presence, ident = px["rand"][..., 0], px["presence"][..., 0], px["id"][..., 0]
    normal = px["flakenormal"][..., :3]
    on, off = presence > 0, presence <= 0
    angle = np.degrees(np.arccos(np.clip(normal[..., 2], -1.0, 1.0)))
    return {"fraction": float(on.mean()), "rand_mean": float(rand[on].mean()), "rand_var": float(rand[on].var()),
            "presence_mean": float(presence[on].mean()), "angle_mean": float(angle[on].mean()),
            "id_error": float(np.abs(ident[on] - np.floor(rand[on] * 16777215.0)).max()),
            "off_values": float(max(np.abs(rand[off]).max(), np.abs(ident[off]).max(), presence[off].max())),
            "off_normal": float(np.abs(normal[off] - (0.0, 0.0, 1.0)).max())}


def _measure() -> dict:
    sys.path.insert(0, str(ROOT / "bench"))
    from fidelity_lib import Instrument, Reference
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    inst = Instrument(size=SIZE)
    folder = Path(tempfile.mkdtemp(prefix="mtlx_flake_"))
    ref = Reference(folder / "osl")
    out: dict = {}
    for category in ("flake2d", "flake3d"):
        for coverage, roughness in CASES if category == "flake2d" else CASES[1:2]:
            text = document(category, coverage, roughness)
            path = folder / f"{category}_{coverage}_{roughness}.mtlx"
            path.write_text(text)
            report, result = import_materialx(str(path), ImportOptions())
            native = {o: inst.render(inst.native_material(result.groups["G"], f"o_{o}")) for o in OUTPUTS}
            doc = ref.load(text)
            osl = {o: inst.render(inst.osl_material(ref.oso(ref.source(doc, f"G/o_{o}"))), osl=True)
                   for o in OUTPUTS}
            out[f"{category} {coverage} {roughness}"] = {"unsupported": report.unsupported,
                                                          "native": statistics(native), "osl": statistics(osl)}
    return out


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    report = tmp_path_factory.mktemp("flake") / "report.json"
    proc = subprocess.run([sys.executable, __file__, str(report)], capture_output=True, text=True, timeout=900,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return json.loads(report.read_text())


def _cases(measured: dict, category: str = "flake2d"):
    return [(key, entry["native"], entry["osl"]) for key, entry in measured.items() if key.startswith(category)]


def test_flakes_import_natively(measured):
    assert all(entry["unsupported"] == [] for entry in measured.values()), measured


def test_no_flake_is_zero_and_the_base_normal(measured):
    for key, native, osl in _cases(measured) + _cases(measured, "flake3d"):
        for side in (native, osl):
            assert side["off_values"] == 0.0 and side["off_normal"] <= 1e-6 and side["id_error"] == 0.0, (key, side)


def test_flake_fraction_follows_coverage_as_materialx(measured):
    for key, native, osl in _cases(measured) + _cases(measured, "flake3d"):
        coverage = float(key.split()[1])
        assert abs(native["fraction"] - osl["fraction"]) <= FRACTION, (key, native, osl)
        assert abs(native["fraction"] - coverage) <= FRACTION, (key, native)


def test_flake_random_values_are_uniform_as_materialx(measured):
    for key, native, osl in _cases(measured):
        assert abs(native["rand_mean"] - 0.5) <= RAND_MEAN and abs(osl["rand_mean"] - 0.5) <= RAND_MEAN, key
        assert abs(native["rand_var"] - 1 / 12) <= RAND_VAR and abs(osl["rand_var"] - 1 / 12) <= RAND_VAR, key
        assert -RAND_MEAN <= osl["presence_mean"] - native["presence_mean"] <= PRESENCE, (key, native, osl)


def test_flake_normals_spread_with_roughness_as_materialx(measured):
    angles = []
    for key, native, osl in _cases(measured):
        assert abs(native["angle_mean"] - osl["angle_mean"]) <= ANGLE * osl["angle_mean"] + 0.1, (key, native, osl)
        if key.split()[1] == "0.5":
            angles.append((float(key.split()[2]), native["angle_mean"]))
    spread = [a for _r, a in sorted(angles)]
    assert spread == sorted(spread) and spread[0] < 2.0 < 20.0 < spread[-1], angles


ROUND_TRIP = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="paint">
    <input name="grain" type="float" value="0.02" />
    <flake2d name="flakes" type="multioutput">
      <input name="size" type="float" interfacename="grain" />
      <input name="coverage" type="float" value="0.35" />
    </flake2d>
    <flake3d name="deep" type="multioutput">
      <input name="roughness" type="float" value="0.3" />
    </flake3d>
    <worleynoise3d name="cells" type="vector3">
      <input name="jitter" type="float" value="0.8" />
    </worleynoise3d>
    <output name="sparkle" type="float" nodename="flakes" output="rand" />
    <output name="tilt" type="vector3" nodename="deep" output="flakenormal" />
    <output name="dist" type="vector3" nodename="cells" />
  </nodegraph>
</materialx>
"""


def test_flakes_and_worley_vector3_round_trip_through_a_saved_blend(tmp_path):
    """What a pipeline does: the CLI imports into a .blend (native recipes, no placeholder), the CLI exports the
    saved file, and the document comes back."""
    from tests.conftest import run_addon_cli

    sys.path.insert(0, str(ROOT))
    from mtlx_core.model import first_difference
    from mtlx_core.read import read_file

    doc, blend, report, out = (tmp_path / n for n in ("paint.mtlx", "paint.blend", "report.json", "back.mtlx"))
    doc.write_text(ROUND_TRIP)
    run = run_addon_cli("import", str(doc), "-o", str(blend), "--report", str(report))
    assert run.returncode == 0, run.stderr[-2000:]
    assert json.loads(report.read_text())["unsupported"] == []
    run = run_addon_cli("export", str(blend), "-o", str(out))
    assert run.returncode == 0, run.stderr[-2000:]
    assert first_difference(read_file(str(doc)), read_file(str(out))) is None, out.read_text()


def main(argv: list[str]) -> int:
    import runpy

    runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()
    Path(argv[0]).write_text(json.dumps(_measure(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
