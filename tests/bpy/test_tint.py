"""Closure tints pushed into the closures' colour inputs (addon/imp/tint.py, addon/table/tint.py).

A ``multiply`` of a BSDF/EDF by a color3 used to be a Mix Shader weighted by the tint's luminance (14.1 dB on the
tinted Oren-Nayar below). Now the tint multiplies the closures' colour inputs through generated multiply nodes,
and export folds them back. Renders run on bench/fidelity.py's lit sphere in a fresh process (it puts Blender's
bundled add-on folders on sys.path for ``cycles.osl``), against MaterialX's OSL where that reference holds the
tint, and against the tint times our untinted render (the analytic expectation) where it doesn't: Cycles' OSL
drops a tint on a ``layer`` (measured: the reference renders the tinted and the untinted layer alike, mean 0.2503).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import run_addon_cli

pytestmark = pytest.mark.bpy

ROOT = Path(__file__).resolve().parents[2]
TINT = (0.2, 0.9, 0.5)
_TINT = ", ".join(map(str, TINT))

_MATERIAL = """<?xml version="1.0"?>
<materialx version="1.39">
{body}
  <surface name="s" type="surfaceshader"><input name="bsdf" type="BSDF" nodename="{top}" /></surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s" />
  </surfacematerial>
</materialx>
"""
_OREN_NAYAR = """  <oren_nayar_diffuse_bsdf name="d" type="BSDF">
    <input name="color" type="color3" value="0.8, 0.45, 0.25" />
  </oren_nayar_diffuse_bsdf>"""
_LAYER = _OREN_NAYAR + """
  <sheen_bsdf name="h" type="BSDF"><input name="color" type="color3" value="0.3, 0.3, 0.9" /></sheen_bsdf>
  <layer name="l" type="BSDF">
    <input name="top" type="BSDF" nodename="h" />
    <input name="base" type="BSDF" nodename="d" />
  </layer>"""


def _tinted(body: str, closure: str) -> str:
    return _MATERIAL.format(body=body + f"""
  <multiply name="t" type="BSDF">
    <input name="in1" type="BSDF" nodename="{closure}" />
    <input name="in2" type="color3" value="{_TINT}" />
  </multiply>""", top="t")


DOCUMENTS = {
    "oren_nayar_tinted": _tinted(_OREN_NAYAR, "d"),
    "oren_nayar": _MATERIAL.format(body=_OREN_NAYAR, top="d"),
    "layer_tinted": _tinted(_LAYER, "l"),
    "layer": _MATERIAL.format(body=_LAYER, top="l"),
}

_DRIVER = """
import json, sys
from pathlib import Path
import numpy as np
sys.path.insert(0, sys.argv[1])
import fidelity
runner = fidelity.Runner(8, "core", work=Path(sys.argv[2]) / "work")
out = {}
for path in sys.argv[3:]:
    entry = runner.sphere(Path(path).stem, Path(path), "M")
    theirs, ours = runner.images.get(Path(path).stem, (None, None))
    out[Path(path).stem] = {"psnr": entry.get("psnr"), "note": entry.get("note"),
                            "ours": None if ours is None else np.asarray(ours).tolist()}
print("RESULT " + json.dumps(out))
"""


@pytest.fixture(scope="module")
def spheres(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    folder = tmp_path_factory.mktemp("tint")
    paths = []
    for name, text in DOCUMENTS.items():
        path = folder / f"{name}.mtlx"
        path.write_text(text)
        paths.append(str(path))
    proc = subprocess.run([sys.executable, "-c", _DRIVER, str(ROOT / "bench"), str(folder), *paths],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


def _psnr(expected, got) -> float:
    import numpy as np

    expected, got = np.asarray(expected), np.asarray(got)
    mse = float(np.mean((expected - got) ** 2))
    return 99.0 if mse == 0 else 10 * float(np.log10(max(1.0, float(expected.max())) ** 2 / mse))


@pytest.mark.oracle
def test_tinted_oren_nayar_matches_materialx_osl(spheres):
    entry = spheres["oren_nayar_tinted"]
    assert entry["psnr"] is not None, entry
    # measured 162.7 dB (bpy 5.3.1); the luminance weight scored 14.1 dB
    assert entry["psnr"] >= 100.0, entry["psnr"]


# case -> per-pixel PSNR bound against the tint times the untinted render. One closure renders the same paths
# (measured 162 dB: float rounding). Two closures (the layer's Add Shader) are picked per sample by their colour
# weights, which the tint changes, so the noise differs (measured 67.6 dB per pixel over the world-lit sphere)
# while the means agree to 1.1e-4 relative: exact in expectation.
EXPECTATION = {"oren_nayar": 100.0, "layer": 60.0}


@pytest.mark.oracle
@pytest.mark.parametrize("case", list(EXPECTATION))
def test_tinted_render_is_the_tint_times_the_untinted_one(spheres, case):
    import numpy as np

    tinted, plain = spheres[f"{case}_tinted"]["ours"], spheres[case]["ours"]
    assert tinted is not None and plain is not None, spheres[case]
    tinted, expected = np.asarray(tinted), np.asarray(plain) * np.asarray(TINT)
    assert float(expected.mean()) > 0.01  # something is lit
    assert _psnr(expected, tinted) >= EXPECTATION[case]
    means, want = tinted.reshape(-1, 3).mean(0), expected.reshape(-1, 3).mean(0)
    assert np.abs(means / want - 1).max() < 1e-3, (means, want)


# -- the CLI: import, save, reopen, export -------------------------------------------------------------------------
ROUND_TRIP = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <input name="tint" type="color3" value="0.2, 0.9, 0.5" />
    <oren_nayar_diffuse_bsdf name="d" type="BSDF">
      <input name="color" type="color3" value="0.8, 0.45, 0.25" />
    </oren_nayar_diffuse_bsdf>
    <constant name="c" type="color3">
      <input name="value" type="color3" value="0.3, 0.3, 0.9" />
    </constant>
    <sheen_bsdf name="h" type="BSDF">
      <input name="color" type="color3" nodename="c" />
    </sheen_bsdf>
    <translucent_bsdf name="tr" type="BSDF" />
    <add name="a" type="BSDF">
      <input name="in1" type="BSDF" nodename="tr" />
      <input name="in2" type="BSDF" nodename="d" />
    </add>
    <layer name="l" type="BSDF">
      <input name="top" type="BSDF" nodename="h" />
      <input name="base" type="BSDF" nodename="a" />
    </layer>
    <multiply name="t" type="BSDF">
      <input name="in1" type="BSDF" nodename="l" />
      <input name="in2" type="color3" interfacename="tint" />
    </multiply>
    <output name="out" type="BSDF" nodename="t" />
  </nodegraph>
  <oren_nayar_diffuse_bsdf name="shared" type="BSDF">
    <input name="color" type="color3" value="0.8, 0.45, 0.25" />
  </oren_nayar_diffuse_bsdf>
  <multiply name="m1" type="BSDF">
    <input name="in1" type="BSDF" nodename="shared" />
    <input name="in2" type="color3" value="0.2, 0.9, 0.5" />
  </multiply>
  <surface name="s1" type="surfaceshader">
    <input name="bsdf" type="BSDF" nodename="m1" />
  </surface>
  <surface name="s2" type="surfaceshader">
    <input name="bsdf" type="BSDF" nodename="shared" />
  </surface>
  <surfacematerial name="M1" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s1" />
  </surfacematerial>
  <surfacematerial name="M2" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s2" />
  </surfacematerial>
  <uniform_edf name="e" type="EDF" />
  <multiply name="m2" type="EDF">
    <input name="in1" type="EDF" nodename="e" />
    <input name="in2" type="color3" value="0.2, 0.9, 0.5" />
  </multiply>
  <surface name="s3" type="surfaceshader">
    <input name="edf" type="EDF" nodename="m2" />
  </surface>
  <surfacematerial name="M3" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s3" />
  </surfacematerial>
</materialx>
"""


def test_cli_round_trip_gives_the_document_back(tmp_path):
    """Through layer/add/a linked colour/an unset colour, a linked and a constant tint, and a document-level closure
    that one material tints and another reads as it is (each material holds its own copy: both are pushed or
    kept per copy, and export still writes the one node)."""
    src = tmp_path / "doc.mtlx"
    src.write_text(ROUND_TRIP)
    blend, out, report = tmp_path / "doc.blend", tmp_path / "out.mtlx", tmp_path / "report.json"
    proc = run_addon_cli("import", src, "-o", blend, "--report", report)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    info = json.loads(report.read_text())["info"]
    assert any("closure tints: 3 of 3" in line for line in info), info
    assert not any("can't tint a closure" in line for line in info), info
    proc = run_addon_cli("export", blend, "-o", out)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert out.read_text() == ROUND_TRIP


def test_reopened_blend_holds_the_pushed_tint(tmp_path, addon):
    """What the saved file holds: the multiply is the pass-through variant (Mix Shader factor 1), its tint a
    generated constant that also feeds the generated multiply of the closure's colour by the tint (one colour to
    edit for the render and the export alike)."""
    from tests.bpy.harness import reopen

    src = tmp_path / "doc.mtlx"
    src.write_text(_tinted(_OREN_NAYAR, "d"))
    blend = tmp_path / "doc.blend"
    proc = run_addon_cli("import", src, "-o", blend)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    bpy = reopen(blend)
    tree = bpy.data.materials["M"].node_tree
    t = tree.nodes["t"]
    assert t.node_tree.name.endswith("@tint_pushed"), t.node_tree.name
    mix = next(n for n in t.node_tree.nodes if n.bl_idname == "ShaderNodeMixShader")
    assert not mix.inputs["Fac"].is_linked and mix.inputs["Fac"].default_value == 1.0
    const = t.inputs["in2"].links[0].from_node
    assert const.get("mtlx_generated") == "tint-value"
    held = next(s for s in const.inputs if s.identifier == "A_Vector")  # the colour constant's value (unclamped)
    assert tuple(held.default_value) == pytest.approx(TINT)
    d = tree.nodes["d"]
    gen = d.inputs["color"].links[0].from_node
    assert gen.get("mtlx_generated") == "tint" and gen.operation == "MULTIPLY"
    assert tuple(gen.inputs[0].default_value) == pytest.approx((0.8, 0.45, 0.25))
    assert gen.inputs[1].links[0].from_node == const


def test_an_edited_tint_renders_and_exports_the_new_colour(tmp_path, addon):
    """The user changes the tint (the generated constant) in the saved file: the generated multiply the closure's
    colour reads takes it from there (test above), and the CLI export writes it as the multiply's in2; the
    closure's own colour comes back untinted."""
    from tests.bpy.harness import reopen, reset_blender

    src = tmp_path / "doc.mtlx"
    src.write_text(_tinted(_OREN_NAYAR, "d"))
    blend, edited, out = tmp_path / "doc.blend", tmp_path / "edited.blend", tmp_path / "edited.mtlx"
    proc = run_addon_cli("import", src, "-o", blend)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    bpy = reopen(blend)
    tree = bpy.data.materials["M"].node_tree
    const = tree.nodes["t"].inputs["in2"].links[0].from_node
    next(s for s in const.inputs if s.identifier == "A_Vector").default_value = (0.5, 0.25, 1.0)
    bpy.ops.wm.save_as_mainfile(filepath=str(edited))
    reset_blender()
    proc = run_addon_cli("export", edited, "-o", out)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    from mtlx_bridge.mtlx_core.read import read_file

    doc = read_file(str(out))
    assert doc.descendant("t").input("in2").attrs.get("value") == "0.5, 0.25, 1", doc.descendant("t").input("in2")
    assert doc.descendant("d").input("color").attrs["value"] == "0.8, 0.45, 0.25"


SHARED = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <oren_nayar_diffuse_bsdf name="d" type="BSDF">
      <input name="color" type="color3" value="0.8, 0.45, 0.25" />
    </oren_nayar_diffuse_bsdf>
    <multiply name="t" type="BSDF">
      <input name="in1" type="BSDF" nodename="d" />
      <input name="in2" type="color3" value="0.2, 0.9, 0.5" />
    </multiply>
    <output name="tinted" type="BSDF" nodename="t" />
    <output name="plain" type="BSDF" nodename="d" />
  </nodegraph>
  <conductor_bsdf name="metal" type="BSDF" />
  <multiply name="m" type="BSDF">
    <input name="in1" type="BSDF" nodename="metal" />
    <input name="in2" type="color3" value="0.2, 0.9, 0.5" />
  </multiply>
  <surface name="s" type="surfaceshader"><input name="bsdf" type="BSDF" nodename="m" /></surface>
  <surfacematerial name="M" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="s" />
  </surfacematerial>
</materialx>
"""


def test_shared_upstream_and_conductor_keep_the_luminance_weight(addon):
    """A closure another node reads too must not change for it; a conductor is not linear in its colours: both
    multiplies keep the luminance-weighted Mix Shader, and the info line says why."""
    from tests.bpy.harness import clear_data, import_text

    clear_data()
    report, result = import_text(SHARED)
    assert result is not None, report.errors
    kept = [line for line in report.info if "its tint was not pushed" in line]
    assert len(kept) == 2, report.info
    assert any("'d' is read by other nodes too" in line for line in kept), kept
    assert any("'metal' (conductor_bsdf) is not linear" in line for line in kept), kept
    assert any("closure tints: 0 of 2" in line for line in report.info), report.info
    group = result.groups["G"]
    t = group.nodes["t"]
    assert t.node_tree.name == "mx/ND_multiply_bsdfC"
    assert not group.nodes["d"].inputs["color"].is_linked
