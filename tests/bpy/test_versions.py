"""Render equality across the supported Blenders (4.5 LTS, 5.0, 5.3): every graph output of the nested samples,
imported and rendered with the exact-colour recipe, gives the pixel values committed in
tests/bpy/data/sample_pixels.json. The same file is read on every version (CI runs tests/bpy on all three,
.ci/run), so this test passing on each one proves they agree, and a user's round-trip check means the same thing
on every release.

The file was written once with ``python -m tests.bpy.test_versions --write`` and checked against the other two
versions with ``--compare``, which prints the largest difference (0 on 4.5.18, 5.0.1 and 5.3.1 when it was made).
"""

from __future__ import annotations

import argparse
import json
import sys

import pytest

from tests.bpy.harness import ROOT, bridge, reset_blender

pytestmark = pytest.mark.bpy
PIXELS = ROOT / "tests" / "bpy" / "data" / "sample_pixels.json"
SIZE = 8
# Every graph output of the samples with a colour or float value (the material's closure is left to the lit
# renders of test_map_shading): nested graphs reading siblings, parents' interfaces and children's outputs, and
# nested images with inherited colour spaces.
OUTPUTS = {
    "nested_seed.mtlx": (("parentNG", "parentNGOutput"),),
    "nested_three_level.mtlx": (("topNG", "topOut"), ("topNG", "topPass")),
    "nested_material.mtlx": (("shadingNG", "baseColorOut"), ("shadingNG", "roughnessOut")),
    "nested_inherited_image.mtlx": (("textureNG", "out"),),
}
# Cycles writes 32-bit floats; the file keeps them to 7 significant digits, so they are compared to 1 part in 10^6.
TOL = 1e-6


def render_samples() -> dict[str, list[list[list[float]]]]:
    """``"file:graph/output"`` -> rows (bottom first) of RGB pixel values, as this Blender renders them."""
    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.addon.tools.preview import render_group_output

    out = {}
    for name, outputs in OUTPUTS.items():
        reset_blender()
        report, result = import_materialx(str(ROOT / "samples" / name))
        assert result is not None, report.errors
        for graph, output in outputs:
            r = render_group_output(result.groups[graph], output, size=SIZE)
            out[f"{name}:{graph}/{output}"] = [[[float(f"{c:.7g}") for c in r.pixel(x, y)[:3]] for x in range(SIZE)]
                                               for y in range(SIZE)]
    reset_blender()
    return out


def largest_difference(a: dict, b: dict) -> float:
    assert a.keys() == b.keys()
    return max(abs(p - q) for key in a for ra, rb in zip(a[key], b[key], strict=True)
               for pa, pb in zip(ra, rb, strict=True) for p, q in zip(pa, pb, strict=True))


def test_nested_samples_render_the_committed_pixels_on_this_blender():
    import bpy

    want = json.loads(PIXELS.read_text())
    got = render_samples()
    assert set(got) == set(want["outputs"])
    bad = [f"{key} pixel ({x}, {y}): {g} != {w}" for key in got
           for y, (rg, rw) in enumerate(zip(got[key], want["outputs"][key], strict=True))
           for x, (g, w) in enumerate(zip(rg, rw, strict=True))
           if any(abs(a - b) > TOL for a, b in zip(g, w, strict=True))]
    assert not bad, f"Blender {bpy.app.version_string} renders differently:\n" + "\n".join(bad[:20])
    # The samples are not flat: the reference would not notice a graph rendering one colour everywhere.
    image = got["nested_inherited_image.mtlx:textureNG/out"]
    assert len({tuple(p) for row in image for p in row}) > 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write or compare tests/bpy/data/sample_pixels.json")
    parser.add_argument("--write", action="store_true", help="write this Blender's pixels as the reference")
    args = parser.parse_args(argv)
    import bpy

    got = render_samples()
    if args.write:
        PIXELS.parent.mkdir(parents=True, exist_ok=True)
        # One line per pixel row, so a diff of the file shows which rows changed.
        blocks = [f"  {json.dumps(key)}: [\n" + ",\n".join(f"   {json.dumps(row)}" for row in rows) + "\n  ]"
                  for key, rows in got.items()]
        PIXELS.write_text(f'{{"size": {SIZE}, "written_with": "bpy {bpy.app.version_string}", "outputs": {{\n'
                          + ",\n".join(blocks) + "\n}}\n")
        print(f"wrote {PIXELS.relative_to(ROOT)} with bpy {bpy.app.version_string}")
        return 0
    want = json.loads(PIXELS.read_text())["outputs"]
    print(f"bpy {bpy.app.version_string}: largest difference from {PIXELS.name}: {largest_difference(got, want):.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
