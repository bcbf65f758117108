"""Surface models on the lit sphere against MaterialX's own OSL: what a coat does to OpenPBR's base, and how a
transmission tint adds up through a solid (surfaces.py, openpbr_coat.py; fidelity/known_differences.md §4.8).

Each case is imported and rendered by our translation and by MaterialX's generated OSL in the same Cycles scene
(bench/fidelity.py's Runner.sphere, in a fresh process: the bench puts Blender's bundled add-on folders on
sys.path for ``cycles.osl``). The bounds are the measured PSNRs less a margin; the mapping before these fixes
scored far below them (noted per case).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.bpy, pytest.mark.oracle]

ROOT = Path(__file__).resolve().parents[2]

_SURFACE = """<?xml version="1.0"?>
<materialx version="1.39">
  {shader}
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s" />
  </surfacematerial>
</materialx>
"""
# case -> (shader element, PSNR bound in dB, what the mapping before these fixes scored, in dB)
CASES = {
    # Coat and base of one IOR: the base's own reflection vanishes under the coat, and the coat darkens it.
    "openpbr_full_coat": ("""<open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.2, 0.5, 0.7" />
    <input name="specular_ior" type="float" value="1.5" />
    <input name="specular_roughness" type="float" value="0.25" />
    <input name="coat_weight" type="float" value="1" />
    <input name="coat_roughness" type="float" value="0.05" />
    <input name="coat_ior" type="float" value="1.5" />
  </open_pbr_surface>""", 80.0, 31.1),  # measured 121.0 (bpy 5.3.1), 95.1 (5.0.1, 4.5.18)
    # A partial coat over a partly metallic base of higher IOR: the base IOR relative to the coat, mixed.
    "openpbr_partial_coat": ("""<open_pbr_surface name="s" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.3, 0.15" />
    <input name="base_metalness" type="float" value="0.3" />
    <input name="specular_ior" type="float" value="2.2" />
    <input name="specular_roughness" type="float" value="0.35" />
    <input name="coat_weight" type="float" value="0.6" />
    <input name="coat_roughness" type="float" value="0.1" />
    <input name="coat_ior" type="float" value="1.4" />
  </open_pbr_surface>""", 50.0, 39.3),  # measured 53.7 (both)
    # Smooth tinted glass: MaterialX tints at each interface, Principled by sqrt(Base Color) at each.
    "standard_surface_tinted_glass": ("""<standard_surface name="s" type="surfaceshader">
    <input name="base" type="float" value="0" />
    <input name="specular_roughness" type="float" value="0" />
    <input name="transmission" type="float" value="1" />
    <input name="transmission_color" type="color3" value="1, 0.7, 0.4" />
  </standard_surface>""", 38.0, 32.9),  # measured 49.0 (5.3.1), 42.8 (5.0.1, 4.5.18)
}

_DRIVER = """
import json, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import fidelity
runner = fidelity.Runner(8, "core", work=Path(sys.argv[2]) / "work")
out = {}
for path in sys.argv[3:]:
    entry = runner.sphere(Path(path).stem, Path(path), "M")
    out[Path(path).stem] = {k: entry.get(k) for k in ("psnr", "mae", "note")}
print("RESULT " + json.dumps(out))
"""


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    folder = tmp_path_factory.mktemp("closures")
    paths = []
    for name, (shader, _, _) in CASES.items():
        path = folder / f"{name}.mtlx"
        path.write_text(_SURFACE.format(shader=shader))
        paths.append(str(path))
    proc = subprocess.run([sys.executable, "-c", _DRIVER, str(ROOT / "bench"), str(folder), *paths],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


@pytest.mark.parametrize("case", list(CASES))
def test_closure_matches_materialx_osl(measured, case):
    entry = measured[case]
    assert entry["psnr"] is not None, entry
    bound = CASES[case][1]
    assert entry["psnr"] >= bound, f"{case}: {entry['psnr']} dB against MaterialX's OSL, bound {bound} dB"
