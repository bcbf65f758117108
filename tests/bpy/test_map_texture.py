"""The texture family, measured: image (every output type, address modes, filters, colour spaces, UDIM tiles,
missing files), the image wrappers expanded from their library graphs, ramplr/ramptb/splitlr/splittb, the
procedural patterns expanded from their graphs, and the noises left unsupported.

Images are the 4x4 checker of samples/textures (white and (32, 64, 128)/255) read with the closest filter, so
each pixel shows one texel. The core evaluator can't read files, so image wrappers are checked with a *probe*:
the same document evaluated with document-local nodedefs that redefine ``image`` as the checker computed in
MaterialX nodes (parity of floor(4 uv)); the evaluator then runs the wrapper's own library graph around it.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, import_text
from tests.bpy.test_map_geometry import (
    PIXELS,
    TEXCOORD,
    TOL,
    Conn,
    _clean_data,
    _fresh_blender,
    assert_close,
    evaluate,
    graph_doc,
    imported,
    library,
    measured_uvs,
    node_xml,
    random_value,
    render,
    rng_for,
    shown,
    unsupported_inside,
)

pytestmark = pytest.mark.bpy
__all__ = ["_clean_data", "_fresh_blender"]  # the shared fixtures, used here too
CHECKER = ROOT / "samples" / "textures" / "checker.png"
CORPUS = ROOT.parent / "shared" / "corpus" / "materialx"
UDIM_DIR = CORPUS / "resources" / "Images" / "grid_udim"
WHITE = (1.0, 1.0, 1.0, 1.0)
BLUE = (32 / 255, 64 / 255, 128 / 255, 1.0)
IMAGE_TYPES = ("float", "color3", "color4", "vector2", "vector3", "vector4")


def srgb_decode(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def texel(u: float, v: float, decode: bool, mode: str = "periodic") -> tuple[float, ...]:
    """The checker texel the closest filter reads at (u, v) under an address mode (None outside for CLIP)."""
    coords = []
    for t in (u, v):
        if mode == "periodic":
            t = t - math.floor(t)
        elif mode == "clamp":
            t = min(max(t, 0.0), 1.0 - 1e-7)
        elif mode == "mirror":
            t = t - 2 * math.floor(t / 2)
            t = 2 - t if t > 1 else t
        elif not 0.0 <= t < 1.0:
            return (0.0, 0.0, 0.0, 0.0)
        coords.append(min(math.floor(t * 4), 3))
    rgba = WHITE if (coords[0] + coords[1]) % 2 == 0 else BLUE
    return (*tuple(srgb_decode(c) for c in rgba[:3]), 1.0) if decode else rgba


def as_type(rgba: tuple, mtype: str):
    return {"float": rgba[0], "vector2": rgba[:2]}.get(mtype, rgba[:3] if mtype in ("color3", "vector3") else rgba)


def _image_doc(out_type: str, file: str, texcoord: str = "tc", extra: dict | None = None, nodes=()) -> str:
    inputs = {"file": ("filename", file), "filtertype": ("string", "closest"),
              "texcoord": ("vector2", Conn(texcoord)), **(extra or {})}
    return graph_doc([TEXCOORD, *nodes, node_xml("image", "n", out_type, inputs)], out_type)


# -- image ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("out_type", IMAGE_TYPES)
def test_image_reads_texels(out_type, tmp_path):
    """Every image nodedef, file relative to the document under a fileprefix, sRGB decoded for colour types."""
    (tmp_path / "tex").mkdir()
    shutil.copy(CHECKER, tmp_path / "tex" / "checker.png")
    doc = _image_doc(out_type, "checker.png", extra={"default": (out_type, random_value(out_type, rng_for(out_type),
                                                                                          0.1, 0.9))})
    doc = doc.replace('<nodegraph name="G">', '<nodegraph name="G" fileprefix="tex/" colorspace="srgb_texture">')
    report, result = import_text(doc, folder=str(tmp_path))
    assert result is not None and not report.warnings, report.warnings
    node = result.groups["G"].nodes["n"]
    if out_type in ("float", "vector2"):
        assert node.bl_idname == "ShaderNodeGroup"
        tex = node.node_tree.nodes["tex"]
    else:
        assert node.bl_idname == "ShaderNodeTexImage"
        tex = node
    assert tex.image.filepath == str(tmp_path / "tex" / "checker.png")
    assert tex.interpolation == "Closest" and tex.extension == "REPEAT"
    colour = out_type in ("color3", "color4")
    assert tex.image.colorspace_settings.name == ("sRGB" if colour else "Non-Color")
    r = render(result)
    for px in PIXELS:
        expected = shown(out_type, as_type(texel(*measured_uvs()[px], decode=colour), out_type))
        assert_close(r.pixel(*px)[:3], expected, what=px)


@pytest.mark.parametrize("out_type", ["float", "vector2"])
def test_image_group_recipes_default_to_uv(out_type):
    doc = graph_doc([node_xml("image", "n", out_type, {"file": ("filename", str(CHECKER)),
                                                       "filtertype": ("string", "closest")})], out_type)
    _, result = imported(doc)
    r = render(result)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], shown(out_type, as_type(texel(*measured_uvs()[px], False), out_type)))


def test_image_native_recipe_defaults_to_uv():
    """The one-node recipe needs no help: an unlinked Image Texture vector reads the default UV map."""
    _, result = imported(graph_doc([node_xml("image", "n", "color3", {"file": ("filename", str(CHECKER)),
                                                                      "filtertype": ("string", "closest")})],
                                   "color3"))
    r = render(result)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], texel(*measured_uvs()[px], False)[:3], what=px)


def test_image_float_instances_share_variants_by_settings():
    """The float recipe is one group per nodedef: instances get a variant per (image, extension, filter)."""
    clamp = {"uaddressmode": ("string", "clamp"), "vaddressmode": ("string", "clamp")}
    nodes = [TEXCOORD] + [node_xml("image", name, "float", {"file": ("filename", str(CHECKER)), **extra})
                          for name, extra in (("a", {}), ("b", {}), ("n", clamp))]
    _, result = imported(graph_doc(nodes, "float"))
    g = result.groups["G"]
    trees = {name: g.nodes[name].node_tree for name in "abn"}
    assert trees["a"] == trees["b"] != trees["n"]
    assert trees["a"].name == "mx/ND_image_float@checker.png|REPEAT|Linear"
    assert trees["n"].name == "mx/ND_image_float@checker.png|EXTEND|Linear"
    assert trees["n"].nodes["tex"].image == trees["a"].nodes["tex"].image


SCALED = [node_xml("multiply", "uv3", "vector2", {"in1": ("vector2", Conn("tc")), "in2": ("float", 3.0)}),
          node_xml("subtract", "uvs", "vector2", {"in1": ("vector2", Conn("uv3")), "in2": ("float", 1.0)})]


@pytest.mark.parametrize(("mode", "extension"), [("periodic", "REPEAT"), ("clamp", "EXTEND"), ("mirror", "MIRROR"),
                                                 ("constant", "CLIP")])
def test_image_address_modes(mode, extension):
    # uv * 3 - 1 runs from about -0.06 to 1.06 across the render: both edges are crossed.
    doc = _image_doc("color3", str(CHECKER), "uvs", {"uaddressmode": ("string", mode),
                                                    "vaddressmode": ("string", mode)}, SCALED)
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"uv math not mapped yet: {unsupported_inside(report)}")
    assert result.groups["G"].nodes["n"].extension == extension
    r = render(result)
    for x in range(4):
        for y in range(4):
            u, v = measured_uvs()[(x, y)]
            # Blender's CLIP gives 0 outside (documented: MaterialX gives `default`, 0 here).
            expected = texel(3 * u - 1, 3 * v - 1, decode=False, mode=mode)[:3]
            assert_close(r.pixel(x, y)[:3], expected, what=(x, y))


def test_image_per_axis_modes_and_constant_default_warn():
    doc = _image_doc("color3", str(CHECKER), extra={"uaddressmode": ("string", "constant"),
                                                    "vaddressmode": ("string", "clamp"),
                                                    "default": ("color3", (0.5, 0.5, 0.5))})
    report, result = imported(doc)
    assert any("differ per axis" in w for w in report.warnings)
    assert any("CLIP gives 0" in w for w in report.warnings)
    assert result.groups["G"].nodes["n"].extension == "CLIP"


def _bilinear(u: float, v: float) -> tuple[float, ...]:
    """Bilinear between texel centres ((i + 0.5) / 4), periodic, raw values."""
    x, y = u * 4 - 0.5, v * 4 - 0.5
    x0, y0 = math.floor(x), math.floor(y)
    fx, fy = x - x0, y - y0
    out = [0.0, 0.0, 0.0]
    for dx, wx in ((0, 1 - fx), (1, fx)):
        for dy, wy in ((0, 1 - fy), (1, fy)):
            t = texel(((x0 + dx) % 4 + 0.5) / 4, ((y0 + dy) % 4 + 0.5) / 4, decode=False)
            out = [o + wx * wy * c for o, c in zip(out, t, strict=False)]
    return tuple(out)


def test_image_linear_filter_is_bilinear():
    doc = _image_doc("vector3", str(CHECKER), extra={"filtertype": ("string", "linear")})
    _, result = imported(doc)
    assert result.groups["G"].nodes["n"].interpolation == "Linear"
    r = render(result)
    for px in PIXELS:
        assert_close(r.pixel(*px)[:3], _bilinear(*measured_uvs()[px]), what=px)


@pytest.mark.parametrize(("filtertype", "interpolation"), [("cubic", "Cubic"), ("closest", "Closest")])
def test_image_filtertype(filtertype, interpolation):
    _, result = imported(_image_doc("color3", str(CHECKER), extra={"filtertype": ("string", filtertype)}))
    assert result.groups["G"].nodes["n"].interpolation == interpolation


# -- colour spaces -------------------------------------------------------------------------------------------------
def _cmlib_convert(node: str, rgb: tuple[float, float, float]) -> tuple[float, ...]:
    """MaterialX's own conversion of a colour to lin_rec709 (cmlib nodegraphs, through the core evaluator)."""
    doc = graph_doc([node_xml(node, "n", "color3", {"in": ("color3", rgb)})], "color3")
    value = evaluate(doc)
    assert value is not None, node
    return tuple(value)


@pytest.mark.parametrize(("colorspace", "blender", "convert"), [
    ("srgb_texture", "sRGB", "srgb_texture_to_lin_rec709"),
    ("lin_rec709", "Linear Rec.709", None),
    ("raw", "Non-Color", None),
    ("none", "Non-Color", None),
    ("acescg", "ACEScg", "acescg_to_lin_rec709"),
    ("lin_displayp3", "Linear DCI-P3 D65", "lin_displayp3_to_lin_rec709"),
    ("srgb_displayp3", "Display P3", "srgb_displayp3_to_lin_rec709"),
])
def test_image_colorspaces_match_materialx_conversions(colorspace, blender, convert):
    """Blender's OCIO conversion of each mapped colour space agrees with MaterialX's cmlib graph for it: within
    1e-4 for sRGB, within 1e-3 for the matrix conversions (measured 4.9e-4 for ACEScg: Cycles keeps an 8-bit
    file it must convert by matrix as half floats, 2^-11 steps near 1)."""
    doc = _image_doc("color3", str(CHECKER)).replace(
        'type="filename" value=', f'type="filename" colorspace="{colorspace}" value=')
    _report, result = imported(doc)
    tex = result.groups["G"].nodes["n"]
    assert tex.image.colorspace_settings.name == blender
    r = render(result)
    for px in PIXELS:
        raw = texel(*measured_uvs()[px], decode=False)[:3]
        expected = _cmlib_convert(convert, raw) if convert else raw
        tol = TOL if convert in (None, "srgb_texture_to_lin_rec709") else 1e-3
        assert_close(r.pixel(*px)[:3], expected, tol=tol, what=px)


def test_colorspace_table_names_exist_in_blender():
    from mtlx_bridge.addon.blender import compat
    from mtlx_bridge.addon.table import colorspaces as cs

    available = list(compat.colorspace_names())
    assert set(cs.MATERIALX_TO_BLENDER.values()) <= set(available)
    # 5.0+ offers a choice of working space (bpy.data.colorspace), every one the table maps to; 4.5 has no
    # choice and works in Linear Rec.709.
    if len(compat.working_spaces()) > 1:
        assert set(cs.WORKING_SPACES.values()) <= set(compat.working_spaces())
    else:
        assert compat.working_spaces() == ("Linear Rec.709",)
    assert cs.blender_colorspace("SRGB_Texture") == "sRGB"
    assert cs.blender_colorspace("Linear Rec.2020", available) == "Linear Rec.2020"  # Blender's own spelling
    assert all(cs.blender_colorspace(n, available) is None for n in cs.UNAVAILABLE)
    assert cs.image_colorspace("vector3", "srgb_texture") == ("Non-Color", "vector3 image: raw data, no colour "
                                                                           "conversion")
    assert not cs.working_space_differs(None, compat.working_space())
    assert cs.working_space_differs("acescg", "Linear Rec.709")


def test_image_without_colorspace_reads_raw_values():
    _, result = imported(_image_doc("color3", str(CHECKER)))
    assert result.groups["G"].nodes["n"].image.colorspace_settings.name == "Non-Color"


def test_unavailable_colorspace_warns_and_keeps_blender_default():
    doc = _image_doc("color3", str(CHECKER)).replace('type="filename" value=',
                                                     'type="filename" colorspace="g22_rec709" value=')
    report, result = imported(doc)
    assert any("g22_rec709" in w and "no Blender equivalent" in w for w in report.warnings)
    assert result.groups["G"].nodes["n"].image.colorspace_settings.name == "sRGB"


def test_one_file_two_colorspaces_two_datablocks():
    """samples/nested_inherited_image.mtlx: fileprefix and colorspace inherited through nesting, the same file
    read as srgb_texture and as raw (linear filter, so bilinear texels)."""
    import bpy

    report, result = imported((ROOT / "samples" / "nested_inherited_image.mtlx").read_text())
    # import_text writes the document elsewhere: the relative file is then missing, which must only warn.
    assert any("not found" in w for w in report.warnings)
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    bpy.data.batch_remove(list(bpy.data.images))
    report, result = import_materialx(str(ROOT / "samples" / "nested_inherited_image.mtlx"))
    assert result is not None and not report.warnings, report.warnings
    plain = next(n for n in result.groups["textureNG/plainNG"].nodes if n.bl_idname == "ShaderNodeTexImage")
    raw = next(n for n in result.groups["textureNG/rawNG"].nodes if n.bl_idname == "ShaderNodeTexImage")
    assert plain.image != raw.image
    assert (plain.image.colorspace_settings.name, raw.image.colorspace_settings.name) == ("sRGB", "Non-Color")
    assert plain.image.filepath == raw.image.filepath == str(CHECKER)
    from mtlx_bridge.addon.tools.preview import render_group_output

    for key, decode in (("textureNG/plainNG", True), ("textureNG/rawNG", False)):
        r = render_group_output(result.groups[key], "color", size=4)
        for px in PIXELS:
            expected = _bilinear(*measured_uvs()[px])
            if decode:  # Cycles filters the encoded texels, then decodes: as MaterialX's generators do
                expected = tuple(srgb_decode(c) for c in expected)
            assert_close(r.pixel(*px)[:3], expected, what=(key, px))


def test_same_file_same_colorspace_is_one_datablock():
    import bpy

    nodes = [TEXCOORD, node_xml("image", "a", "color3", {"file": ("filename", str(CHECKER))}),
             node_xml("image", "b", "color3", {"file": ("filename", str(CHECKER))}),
             node_xml("image", "n", "float", {"file": ("filename", str(CHECKER))})]
    _, result = imported(graph_doc(nodes, "float"))
    g = result.groups["G"]
    assert g.nodes["a"].image == g.nodes["b"].image
    assert len([i for i in bpy.data.images if i.filepath == str(CHECKER)]) == 1  # float reads it raw too


# -- missing files and UDIM tiles ----------------------------------------------------------------------------------
def test_missing_file_is_a_warning_and_renders_the_default(tmp_path):
    """MaterialX gives a missing image's `default` (here the nodedef's, black): a one-pixel generated image of it,
    which records where the file was looked for (tests/bpy/test_import_images_defaults.py renders it)."""
    doc = _image_doc("color3", "nowhere/missing.png")
    report, result = import_text(doc, folder=str(tmp_path))
    assert result is not None and not report.errors
    assert any("'nowhere/missing.png' not found" in w and "`default`" in w for w in report.warnings)
    image = result.groups["G"].nodes["n"].image
    assert image.source == "GENERATED" and tuple(image.generated_color) == (0.0, 0.0, 0.0, 1.0)
    assert image["mtlx_missing"] == str(tmp_path / "nowhere" / "missing.png")


def test_udim_tiles_load_and_sample_by_tile():
    import bpy
    import numpy as np

    path = str(UDIM_DIR / "grid.<UDIM>.png")
    if not (UDIM_DIR / "grid.1002.png").is_file():
        pytest.skip("corpus UDIM tiles not present")
    shifted = [node_xml("add", "uv2", "vector2", {"in1": ("vector2", Conn("tc")), "in2": ("vector2", (1.0, 1.0))})]
    report, result = imported(_image_doc("color3", path, "uv2", nodes=shifted))
    if report.unsupported:
        pytest.skip(f"uv math not mapped yet: {unsupported_inside(report)}")
    image = result.groups["G"].nodes["n"].image
    assert image.source == "TILED" and [t.number for t in image.tiles] == [1001, 1002, 1003, 1011, 1012, 1013]
    tile = bpy.data.images.load(str(UDIM_DIR / "grid.1012.png"))
    tile.colorspace_settings.name = "Non-Color"
    w, h = tile.size
    buf = np.empty(w * h * 4, dtype=np.float32)
    tile.pixels.foreach_get(buf)
    buf = buf.reshape(h, w, 4)
    r = render(result)
    for px in PIXELS:
        u, v = measured_uvs()[px]  # + (1, 1): tile 1012, same position inside it
        assert_close(r.pixel(*px)[:3], buf[int(v * h), int(u * w), :3], what=px)


# -- ramps and splits ------------------------------------------------------------------------------------------------
def _ramp_cases() -> list[str]:
    return [nd.name for c in ("ramplr", "ramptb", "splitlr", "splittb") for nd in library().nodedefs_for(c)]


@pytest.mark.parametrize("nodedef", _ramp_cases())
def test_ramps_and_splits_match_evaluator(nodedef):
    nd = library().nodedefs[nodedef]
    out_type = nd.outputs()[0].type
    rng = rng_for(nodedef)
    inputs = {}
    for port in nd.inputs():
        if port.name == "texcoord":
            inputs[port.name] = ("vector2", Conn("tc"))
        elif port.name == "center":
            # Away from every pixel centre's u and v (0.3125 + 0.125 k), so the hard step is unambiguous.
            inputs[port.name] = ("float", 0.375 + 0.125 * rng.randint(0, 2))
        else:
            value = random_value(port.type, rng, 0.0 if port.type.startswith("color") else -2.0, 2.0)
            inputs[port.name] = (port.type, (*value[:3], 0.0) if port.type == "vector4" else value)
    doc = graph_doc([TEXCOORD, node_xml(nd.node, "n", out_type, inputs, nodedef)], out_type)
    _, result = imported(doc)
    assert result.groups["G"].nodes["n"].node_tree.name == f"mx/{nodedef}"
    r = render(result)
    for px in PIXELS:
        expected = evaluate(doc, at=measured_uvs()[px])
        assert expected is not None
        assert_close(r.pixel(*px)[:3], shown(out_type, expected), what=px)


def test_ramp_clamps_outside_unit_range():
    nodes = [*SCALED, node_xml("ramplr", "n", "float", {"valuel": ("float", 0.25), "valuer": ("float", 2.0),
                                                        "texcoord": ("vector2", Conn("uvs"))})]
    doc = graph_doc([TEXCOORD, *nodes], "float")
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"uv math not mapped yet: {unsupported_inside(report)}")
    r = render(result)
    for x, y in ((0, 0), (3, 3), (2, 1)):
        expected = evaluate(doc, at=measured_uvs()[(x, y)])
        assert_close(r.pixel(x, y)[:3], shown("float", expected), what=(x, y))


# -- image wrappers through their library graphs, against the probe ------------------------------------------------
# The probe checker's blue weight: closest reads the texel under the point; linear blends the four texel centres
# around it ((i + 0.5) / 4, as _bilinear), where the corners of the lower-left one's parity weigh
# (1 - fx)(1 - fy) + fx fy. Wrappers whose inner image keeps filtertype's default (UsdUVTexture) are linear.
_CLOSEST_WEIGHT = '''    <multiply name="s" type="vector2"><input name="in1" type="vector2" interfacename="texcoord" /><input name="in2" type="float" value="4" /></multiply>
    <floor name="f" type="vector2"><input name="in" type="vector2" nodename="s" /></floor>
    <dotproduct name="d" type="float"><input name="in1" type="vector2" nodename="f" /><input name="in2" type="vector2" value="1, 1" /></dotproduct>
    <modulo name="m" type="float"><input name="in1" type="float" nodename="d" /><input name="in2" type="float" value="2" /></modulo>'''  # noqa: E501
_LINEAR_WEIGHT = '''    <multiply name="s4" type="vector2"><input name="in1" type="vector2" interfacename="texcoord" /><input name="in2" type="float" value="4" /></multiply>
    <subtract name="s" type="vector2"><input name="in1" type="vector2" nodename="s4" /><input name="in2" type="float" value="0.5" /></subtract>
    <floor name="f" type="vector2"><input name="in" type="vector2" nodename="s" /></floor>
    <subtract name="fr" type="vector2"><input name="in1" type="vector2" nodename="s" /><input name="in2" type="vector2" nodename="f" /></subtract>
    <separate2 name="sp" type="multioutput"><input name="in" type="vector2" nodename="fr" /></separate2>
    <multiply name="xy" type="float"><input name="in1" type="float" nodename="sp" output="outx" /><input name="in2" type="float" nodename="sp" output="outy" /></multiply>
    <subtract name="ox" type="float"><input name="in1" type="float" value="1" /><input name="in2" type="float" nodename="sp" output="outx" /></subtract>
    <subtract name="oy" type="float"><input name="in1" type="float" value="1" /><input name="in2" type="float" nodename="sp" output="outy" /></subtract>
    <multiply name="oo" type="float"><input name="in1" type="float" nodename="ox" /><input name="in2" type="float" nodename="oy" /></multiply>
    <add name="same" type="float"><input name="in1" type="float" nodename="oo" /><input name="in2" type="float" nodename="xy" /></add>
    <subtract name="other" type="float"><input name="in1" type="float" value="1" /><input name="in2" type="float" nodename="same" /></subtract>
    <dotproduct name="d" type="float"><input name="in1" type="vector2" nodename="f" /><input name="in2" type="vector2" value="1, 1" /></dotproduct>
    <modulo name="p" type="float"><input name="in1" type="float" nodename="d" /><input name="in2" type="float" value="2" /></modulo>
    <mix name="m" type="float"><input name="fg" type="float" nodename="same" /><input name="bg" type="float" nodename="other" /><input name="mix" type="float" nodename="p" /></mix>'''  # noqa: E501


def _probe_definitions(decode: bool = False, linear: bool = False) -> str:
    """Document-local nodedefs replacing every ``image`` nodedef by the checker in MaterialX nodes, read with the
    closest or the linear filter."""
    blue = (*tuple(srgb_decode(c) for c in BLUE[:3]), 1.0) if decode else BLUE
    parts = []
    for t in IMAGE_TYPES:
        size = {"float": 1, "vector2": 2, "color3": 3, "vector3": 3}.get(t, 4)
        fg, bg = (", ".join(f"{c:.9g}" for c in col[:size]) for col in (blue, WHITE))
        if t in ("color3", "color4") and not decode:
            fg = ", ".join(f"{c:.9g}" for c in BLUE[:size])
        parts.append(f'''  <nodedef name="ND_image_{t}" node="image">
    <input name="file" type="filename" value="" uniform="true" />
    <input name="layer" type="string" value="" uniform="true" />
    <input name="default" type="{t}" />
    <input name="texcoord" type="vector2" defaultgeomprop="UV0" />
    <input name="uaddressmode" type="string" value="periodic" uniform="true" />
    <input name="vaddressmode" type="string" value="periodic" uniform="true" />
    <input name="filtertype" type="string" value="linear" uniform="true" />
    <input name="framerange" type="string" value="" uniform="true" />
    <input name="frameoffset" type="integer" value="0" uniform="true" />
    <input name="frameendaction" type="string" value="constant" uniform="true" />
    <output name="out" type="{t}" />
  </nodedef>
  <nodegraph name="NG_probe_{t}" nodedef="ND_image_{t}">
{_LINEAR_WEIGHT if linear else _CLOSEST_WEIGHT}
    <mix name="o" type="{t}"><input name="fg" type="{t}" value="{fg}" /><input name="bg" type="{t}" value="{bg}" /><input name="mix" type="float" nodename="m" /></mix>
    <output name="out" type="{t}" nodename="o" />
  </nodegraph>''')  # noqa: E501
    # normalmap on the unrotated plane (N, T, B the world axes) at scale 1: normalize(2 in - 1).
    parts.append('''  <nodedef name="ND_normalmap_float" node="normalmap">
    <input name="in" type="vector3" value="0.5, 0.5, 1.0" />
    <input name="scale" type="float" value="1.0" />
    <input name="normal" type="vector3" defaultgeomprop="Nworld" />
    <input name="tangent" type="vector3" defaultgeomprop="Tworld" />
    <input name="bitangent" type="vector3" defaultgeomprop="Bworld" />
    <output name="out" type="vector3" />
  </nodedef>
  <nodegraph name="NG_probe_normalmap" nodedef="ND_normalmap_float">
    <multiply name="a" type="vector3"><input name="in1" type="vector3" interfacename="in" /><input name="in2" type="float" value="2" /></multiply>
    <subtract name="b" type="vector3"><input name="in1" type="vector3" nodename="a" /><input name="in2" type="float" value="1" /></subtract>
    <normalize name="c" type="vector3"><input name="in" type="vector3" nodename="b" /></normalize>
    <output name="out" type="vector3" nodename="c" />
  </nodegraph>''')  # noqa: E501
    return "\n".join(parts)


def _with_probe(doc: str, decode: bool = False, linear: bool = False) -> str:
    head = '<materialx version="1.39">'
    return doc.replace(head, head + "\n" + _probe_definitions(decode, linear), 1)


def _stable_expected(doc: str, uv: tuple[float, float]):
    """The evaluator's value at a pixel's measured UV, or None when the value jumps within the samples' jitter
    (< 3e-4 in UV): a pattern edge through the pixel, which the render averages."""
    centre = evaluate(doc, at=uv)
    corners = [evaluate(doc, at=(uv[0] + du, uv[1] + dv)) for du in (-3e-4, 3e-4) for dv in (-3e-4, 3e-4)]
    if centre is None or any(v is None for v in corners):
        return None
    flat = [tuple(v) if isinstance(v, (tuple, list)) else (v,) for v in [centre, *corners]]
    spread = max(abs(a - b) for f in flat[1:] for a, b in zip(f, flat[0], strict=True))
    return centre if spread < 0.02 else None


def _wrapper_inputs(nd, rng) -> dict:
    inputs = {}
    ranges = {"uvtiling": (0.5, 3.0), "uvoffset": (-1.0, 1.0), "realworldimagesize": (1.0, 2.0),
              "realworldtilesize": (1.0, 2.0), "pivot": (0.0, 1.0), "scale": (0.5, 2.0), "rotate": (0.0, 360.0),
              "offset": (-1.0, 1.0), "factor": (0.2, 1.0), "color": (0.2, 1.0), "blend": (0.2, 1.0),
              "thicknessMin": (50.0, 200.0), "thicknessMax": (300.0, 900.0), "bias": (0.0, 0.5)}
    for port in nd.inputs():
        name, mtype = port.name, port.type
        if mtype == "filename":
            inputs[name] = ("filename", str(CHECKER))
        elif name == "filtertype":
            inputs[name] = ("string", "closest")
        elif name in ("texcoord", "st"):
            inputs[name] = ("vector2", Conn("tc"))
        elif name == "position":
            inputs[name] = ("vector3", Conn("tc3"))
        elif name == "normal":
            n = (0.3, -0.2, 0.9)
            inputs[name] = ("vector3", tuple(c / math.hypot(*n) for c in n))
        elif name == "operationorder":
            inputs[name] = ("integer", rng.randint(0, 1))
        elif name in ranges and mtype in ("float", "vector2", "color3", "color4", "vector3"):
            inputs[name] = (mtype, random_value(mtype, rng, *ranges[name]))
    return inputs


def _wrapper_cases() -> list[tuple[str, str]]:
    cases = []
    for category in ("tiledimage", "gltf_image", "gltf_colorimage", "gltf_normalmap", "gltf_iridescence_thickness",
                     "UsdUVTexture", "triplanarprojection"):
        for nd in library().nodedefs_for(category):
            if nd.inputs():  # ND_UsdUVTexture (the old version) declares no inputs
                cases.extend((nd.name, o.name) for o in nd.outputs() if o.type in IMAGE_TYPES)
    return cases


@pytest.mark.parametrize(("nodedef", "output"), _wrapper_cases())
def test_image_wrappers_expand_exactly(nodedef, output):
    nd = library().nodedefs[nodedef]
    multi = len(nd.outputs()) > 1
    out_type = next(o.type for o in nd.outputs() if o.name == output)
    node = node_xml(nd.node, "n", "multioutput" if multi else out_type, _wrapper_inputs(nd, rng_for(nodedef)),
                    nodedef)
    tc3 = '    <texcoord name="tc3" type="vector3" />'
    doc = graph_doc([TEXCOORD, tc3, node], out_type)
    if multi:
        doc = doc.replace('nodename="n" />', f'nodename="n" output="{output}" />')
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"inner nodes not mapped yet: {unsupported_inside(report)}")
    tree = result.groups["G"].nodes["n"].node_tree
    assert tree.name == f"mx/{nodedef}/G/n"  # one definition group per instance: its file is baked in
    r = render(result)
    # No filtertype input: the inner image keeps the default, linear (UsdUVTexture); the others are set closest.
    probe = _with_probe(doc, linear="filtertype" not in {p.name for p in nd.inputs()})
    compared = 0
    for x in range(4):
        for y in range(4):
            expected = _stable_expected(probe, measured_uvs()[(x, y)])
            if expected is not None:
                assert_close(r.pixel(x, y)[:3], shown(out_type, expected), what=(x, y))
                compared += 1
    assert compared >= 8


def test_tiledimage_inherits_colorspace_into_its_graph():
    nd = library().nodedefs["ND_tiledimage_color3"]
    doc = graph_doc([TEXCOORD, node_xml("tiledimage", "n", "color3", _wrapper_inputs(nd, rng_for("cs")))],
                    "color3", attrs=' colorspace="srgb_texture"')
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"inner nodes not mapped yet: {unsupported_inside(report)}")
    inner = next(n for n in result.groups["G"].nodes["n"].node_tree.nodes if n.bl_idname == "ShaderNodeTexImage")
    assert inner.image.colorspace_settings.name == "sRGB"
    r = render(result)
    probe = _with_probe(doc, decode=True)
    for px in PIXELS:
        expected = _stable_expected(probe, measured_uvs()[px])
        if expected is not None:
            assert_close(r.pixel(*px)[:3], expected, what=px)


# -- procedural patterns through their library graphs ------------------------------------------------------------
PATTERNS = ("ramp", "ramp_gradient", "ramp4", "checkerboard", "line", "circle", "cloverleaf", "hexagon", "grid",
            "crosshatch", "tiledcircles", "tiledcloverleafs", "tiledhexagons")


def _pattern_inputs(nd, rng) -> dict:
    inputs = {}
    ranges = {"center": (0.3, 0.7), "radius": (0.1, 0.4), "point1": (0.0, 1.0), "point2": (0.0, 1.0),
              "uvtiling": (1.0, 4.0), "uvoffset": (-1.0, 1.0), "thickness": (0.05, 0.3), "size": (0.3, 0.9),
              "x": (0.0, 1.0)}
    intervals = sorted(rng.uniform(0, 1) for _ in range(10))
    for port in nd.inputs():
        name, mtype = port.name, port.type
        if name == "texcoord":
            inputs[name] = ("vector2", Conn("tc"))
        elif name in ("type", "interpolation"):
            inputs[name] = ("integer", rng.randint(0, 3 if name == "type" else 2))
        elif name == "num_intervals":
            inputs[name] = ("integer", rng.randint(2, 5))
        elif name.startswith("interval") and mtype == "float":
            inputs[name] = ("float", intervals[int(name[8:]) - 1])
        elif name == "interval_num":
            inputs[name] = ("integer", 1)
        elif mtype == "boolean":
            inputs[name] = ("boolean", rng.random() < 0.5)
        elif name in ranges:
            inputs[name] = (mtype, random_value(mtype, rng, *ranges[name]))
        elif mtype in ("color3", "color4", "float", "vector2", "vector3", "vector4"):
            value = random_value(mtype, rng, 0.0 if mtype.startswith("color") else -2.0, 2.0)
            inputs[name] = (mtype, (*value[:3], 1.0) if mtype == "color4" else
                            (*value[:3], 0.0) if mtype == "vector4" else value)
    return inputs


@pytest.mark.parametrize("nodedef", [nd.name for c in PATTERNS for nd in library().nodedefs_for(c)])
def test_patterns_expand_and_match_evaluator(nodedef):
    nd = library().nodedefs[nodedef]
    out_type = nd.outputs()[0].type
    doc = graph_doc([TEXCOORD, node_xml(nd.node, "n", out_type, _pattern_inputs(nd, rng_for(nodedef)), nodedef)],
                    out_type)
    report, result = imported(doc)
    if report.unsupported:
        pytest.skip(f"inner nodes not mapped yet: {unsupported_inside(report)}")
    assert result.groups["G"].nodes["n"].node_tree.name == f"mx/{nodedef}"
    r = render(result)
    compared = 0
    for x in range(4):
        for y in range(4):
            expected = _stable_expected(doc, measured_uvs()[(x, y)])
            if expected is not None:
                assert_close(r.pixel(x, y)[:3], shown(out_type, expected), what=(x, y))
                compared += 1
    assert compared >= 8


# -- the corpus: files with images, partly missing on purpose ----------------------------------------------------------
def _corpus_with_images() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.rglob("*.mtlx") if 'type="filename"' in p.read_text(errors="replace"))


@pytest.mark.parametrize("path", _corpus_with_images(), ids=lambda p: p.name)
def test_corpus_images_load_or_warn(path):
    """Every image a corpus document reads is a datablock with an absolute path: loaded when the file is there,
    a path with a 'not found' warning when it isn't. Nothing fails because of a missing file."""
    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    try:
        report, result = import_materialx(str(path))
    except Exception as exc:  # reported without a traceback full of freed bpy objects
        pytest.fail(f"import raised {type(exc).__name__}: {exc}", pytrace=False)
    if result is None:
        pytest.skip(f"document not importable for other reasons: {report.errors[:2]}")
    images = [i for i in bpy.data.images if i.source in ("FILE", "TILED")]
    missing = " ".join(w for w in report.warnings if "not found" in w)
    for image in images:
        assert Path(image.filepath).is_absolute(), image.filepath
        if image.source == "FILE" and Path(image.filepath).is_file():
            assert image.size[0] > 0, image.filepath  # really loaded
        elif image.source == "FILE":
            assert image.filepath in missing and image.size[0] == 0, image.filepath
