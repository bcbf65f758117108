"""hextiledimage (table/families/hextile.py) against MaterialX's own OSL, rendered in Cycles.

MaterialX's hex tiles read far outside [0, 1], and Cycles' OSL texture() can't be trusted there as generated:
in 5.3 it ignores the lookup's options (measured: ``"swrap", "periodic"`` reads black at u = 1.2, and
``"interp", "closest"`` still blends neighbouring texels: it filters linearly and clips); in 5.0 and 4.5 it
honours them but filters with OpenImageIO's default (smart bicubic), 0.04 off Blender's Linear at texel scale.
So the test gives the reference the periodic wrap itself: its lookups read a 3 x 3 tiling of the image at
(1 + fract(uv)) / 3, so the texel neighbours at the seam are the periodic ones; on 5.3 its linear filter then
sees what Blender's Repeat extension sees, and on 5.0 and 4.5 both sides look up Closest. What is left to
compare is everything the recipe computes: the skew, the hexagon vertices and their hashes, rotation, scale and
offset per tile, the luminance weights, the falloff gain, the blend, and for color4 the alpha's own weights.
This file is also the measuring process's script: ``python tests/bpy/test_map_hextile.py OUT.json TEXTURE``.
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
_LOOKUP = "texture(file.filename, tile_data.coords[i].x, tile_data.coords[i].y,"
_WRAPPED = ("texture(file.filename, (1.0 + tile_data.coords[i].x - floor(tile_data.coords[i].x)) / 3.0, "
            "{t}(1.0 + tile_data.coords[i].y - floor(tile_data.coords[i].y)) / 3.0,")


def document(out_type: str, texture: str) -> str:
    """A hextiledimage of ``out_type`` (color3, color4), or with "vector3" a hextilednormalmap."""
    category = "hextilednormalmap" if out_type == "vector3" else "hextiledimage"
    only = ('<input name="strength" type="float" value="0.8" />\n      <input name="flip_g" type="boolean" '
            'value="true" />' if out_type == "vector3" else
            '<input name="falloffcontrast" type="float" value="0.7" />\n      <input name="lumacoeffs" '
            'type="color3" value="0.2126, 0.7152, 0.0722" />')
    return f"""<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <{category} name="n" type="{out_type}" nodedef="ND_{category}_{out_type}">
      <input name="file" type="filename" value="{texture}" />
      <input name="tiling" type="vector2" value="2.3, 1.7" />
      <input name="rotation" type="float" value="0.8" />
      <input name="rotationrange" type="vector2" value="10, 300" />
      <input name="scale" type="float" value="0.7" />
      <input name="scalerange" type="vector2" value="0.6, 1.8" />
      <input name="offset" type="float" value="0.6" />
      <input name="offsetrange" type="vector2" value="0.1, 0.9" />
      <input name="falloff" type="float" value="{0.5 if out_type == 'color4' else 0.3}" />
      {only}
    </{category}>
    <output name="out" type="{out_type}" nodename="n" />
  </nodegraph>
</materialx>
"""


def write_textures(folder: Path) -> tuple[Path, Path]:
    """Two 8 x 8 images of distinct texels, so any wrong lookup shows: opaque colours, and black with varying
    alpha; beside each, ``tiled_<name>``, its 3 x 3 tiling for the reference. Cycles' OSL texture()
    premultiplies a straight-alpha PNG's colour by its alpha (measured: 0.3098 = round(111 * 183 / 255) / 255
    where Blender's Image Texture reads 111 / 255), so the colours are opaque and the alpha is measured where
    the colour is 0 on both sides."""
    sys.path.insert(0, str(ROOT / "bench"))
    from png_writer import encode_png

    colours = [bytes(v for x in range(8) for v in ((37 * x + 11 * y) % 256, (19 * y + 90) % 256,
                                                   (53 * x * y + 7) % 256, 255)) for y in range(8)]
    alphas = [bytes(v for x in range(8) for v in (0, 0, 0, 255 - 29 * ((3 * x + y) % 8))) for y in range(8)]
    paths = folder / "texels.png", folder / "alphas.png"
    for path, rows in zip(paths, (colours, alphas), strict=True):
        path.write_bytes(encode_png(rows, channels=4))
        path.with_name(f"tiled_{path.name}").write_bytes(encode_png([row * 3 for row in rows] * 3, channels=4))
    return paths


def _measure(colours: Path, alphas: Path) -> dict:
    sys.path.insert(0, str(ROOT / "bench"))
    import numpy as np

    # The reference takes PyMaterialX's own library: the one Blender bundles may lack hextiledimage's genosl.
    from mtlx_bridge.addon.blender import compat
    from mtlx_bridge.addon.table.types import companion
    from mtlx_bridge.mtlx_core.flatten import flatten_document
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.write import to_string

    import fidelity as bench

    runner = bench.Runner(16, reference_library="pypi")
    # Where Cycles' OSL puts t = 0 at the image's top (4.5, 5.0), the bench asks MaterialX's generator to flip
    # the texcoord, which for hex tiling flips the whole tile pattern (the hash reads the flipped coordinate),
    # not just the lookup. The recipe follows MaterialX on a host with t = 0 at the bottom; so the reference is
    # generated without the flip and only its lookups are flipped (0.73 off with the generator's flip). The
    # hosts that flip are the ones whose OSL lookups honour "interp" (see above): there both sides are Closest.
    flip = compat.osl_texture_origin_at_top()
    context = runner.ref._context

    def unflipped():
        ctx = context()
        ctx.getOptions().fileTextureVerticalFlip = False
        return ctx

    runner.ref._context = unflipped
    wrapped = _WRAPPED.format(t="1.0 - " if flip else "") + (' "interp", "closest",' if flip else "")
    if "ND_hextiledimage_color4" not in runner.lib.nodedefs:
        return {"skip": f"the core's library ({bench.core_library_root()}) has no hextiledimage"}
    out: dict = {}
    for case, out_type, texture in (("color3", "color3", colours), ("color4", "color4", colours),
                                    ("alpha", "color4", alphas), ("normal", "vector3", colours)):
        path = runner.tmp / f"hextile_{case}.mtlx"
        path.write_text(document(out_type, str(texture)))
        report, result = runner._import(path)
        group = result.groups["G"]
        recipe = group.nodes["n"].node_tree
        textures = [n for n in recipe.nodes if n.bl_idname == "ShaderNodeTexImage"]
        entry: dict = {"unsupported": report.unsupported, "textures": [
            (n.image.name if n.image else None, n.extension) for n in textures]}
        for n in textures if flip else ():
            n.interpolation = "Closest"
        got = runner.inst.render(runner.inst.native_material(group, "out"))[..., :3]
        ref_doc = runner.ref.load(to_string(flatten_document(read_file(path), runner.lib,
                                                             expand_definitions=False)), path.parent)
        source = runner.ref.source(ref_doc, "G/out")
        entry["lookups_patched"] = source.count(_LOOKUP)
        tiled = texture.with_name(f"tiled_{texture.name}")
        entry["file_patched"] = source.count(f'"{texture}"')
        oso = runner.ref.oso(source.replace(_LOOKUP, wrapped).replace(f'"{texture}"', f'"{tiled}"'))
        want = runner.inst.render(runner.inst.osl_material(oso), osl=True)[..., :3]
        entry["rgb"] = float(np.abs(got - want).max())
        entry["spread"] = float(want.std())  # a reference that renders one flat colour proves nothing
        if out_type == "color4":
            got_a = runner.inst.render(runner.inst.native_material(group, companion("out")))[..., 0]
            want_a = runner.inst.render(runner.inst.osl_material(oso, alpha=True), osl=True)[..., 0]
            entry["alpha"] = float(np.abs(got_a - want_a).max())
            entry["alpha_spread"] = float(want_a.std())
        out[case] = entry
        if case == "color3":
            result_default = group
    # No file: MaterialX renders `default`; so does the recipe (the image hook's one-pixel default image).
    path = runner.tmp / "hextile_empty.mtlx"
    path.write_text(document("color3", "").replace(
        '<input name="tiling"', '<input name="default" type="color3" value="0.25, 0.5, 0.75" />\n'
        '      <input name="tiling"'))
    _report, result = runner._import(path)
    empty = runner.inst.render(runner.inst.native_material(result.groups["G"], "out"))[..., :3]
    out["empty"] = float(np.abs(empty - np.array([0.25, 0.5, 0.75])).max())
    # image_filtering="exact" swaps the recipe of `image` nodes only: hex tiling blends its own lookups.
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    _report, result = import_materialx(str(runner.tmp / "hextile_color3.mtlx"), ImportOptions(image_filtering="exact"))
    exact = result.groups["G"]
    for n in exact.nodes["n"].node_tree.nodes if flip else ():
        if n.bl_idname == "ShaderNodeTexImage":
            n.interpolation = "Closest"  # as the default import's lookups were set above
    out["exact_filtering"] = {
        "textures": [(n.image.name if n.image else None, n.extension) for n in exact.nodes["n"].node_tree.nodes
                     if n.bl_idname == "ShaderNodeTexImage"],
        "rgb": float(np.abs(runner.inst.render(runner.inst.native_material(exact, "out"))[..., :3]
                            - runner.inst.render(runner.inst.native_material(result_default, "out"))[..., :3]).max()),
    }
    return out


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    pytest.importorskip("MaterialX.PyMaterialXGenOsl")
    folder = tmp_path_factory.mktemp("hextile")
    report = folder / "report.json"
    proc = subprocess.run([sys.executable, __file__, str(report), *map(str, write_textures(folder))],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    found = json.loads(report.read_text())
    if "skip" in found:
        pytest.skip(found["skip"])
    return found


def test_hextiledimage_imports_natively_with_the_file_in_every_lookup(measured):
    for case, image in (("color3", "texels.png"), ("color4", "texels.png"), ("alpha", "alphas.png"),
                        ("normal", "texels.png")):
        entry = measured[case]
        assert entry["unsupported"] == [], entry
        assert entry["lookups_patched"] == 1, "the reference's texture() call changed: update _LOOKUP"
        assert entry["file_patched"] == 1, entry
        assert entry["textures"] == [[image, "REPEAT"]] * 3, entry


def test_hextiledimage_agrees_with_materialx_osl(measured):
    for case in ("color3", "color4", "normal"):
        entry = measured[case]
        assert entry["spread"] > 0.05, entry
        assert entry["rgb"] <= TOL, entry
    entry = measured["alpha"]
    assert entry["alpha_spread"] > 0.05 and entry["alpha"] <= TOL and entry["rgb"] <= TOL, entry


def test_hextiledimage_without_a_file_renders_its_default(measured):
    assert measured["empty"] <= 1e-6, measured["empty"]


def test_hextiledimage_keeps_its_recipe_under_exact_image_filtering(measured):
    entry = measured["exact_filtering"]
    assert entry["textures"] == [["texels.png", "REPEAT"]] * 3 and entry["rgb"] <= 1e-6, entry


def main(argv: list[str]) -> int:
    import runpy

    runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()
    Path(argv[0]).write_text(json.dumps(_measure(Path(argv[1]), Path(argv[2])), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
