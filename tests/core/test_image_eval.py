"""The core's image lookup (mtlx_core/image_eval.py): PNG bytes built here, documents evaluated at points.

Expected values are worked out by hand from MaterialX's texel convention (uv (0, 0) is the bottom-left corner,
texel centres at (i + 0.5) / width), never by running the sampler under test.
"""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

from bench.png_writer import PNG_SIGNATURE, png_chunk
from mtlx_core.errors import MtlxEvalError
from mtlx_core.evaluate import Evaluator
from mtlx_core.image_eval import ImageFileError, MtlxImageError, decode_png
from mtlx_core.read import read_file
from tests.conftest import ROOT, SAMPLES


# -- a PNG writer with a choice of row filter, so every filter of the decoder is exercised -------------------
def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else b if pb <= pc else c


def _filter_row(kind: int, row: bytes, prev: bytes, bpp: int) -> bytes:
    out = bytearray()
    for i, x in enumerate(row):
        a = row[i - bpp] if i >= bpp else 0
        b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
        predictor = (0, a, b, (a + b) >> 1, _paeth(a, b, c))[kind]
        out.append((x - predictor) & 0xFF)
    return bytes([kind]) + bytes(out)


def _pack(samples: list[int], depth: int) -> bytes:
    if depth == 8:
        return bytes(samples)
    if depth == 16:
        return b"".join(struct.pack(">H", s) for s in samples)
    per = 8 // depth
    out = bytearray()
    for i in range(0, len(samples), per):
        byte = 0
        for k, s in enumerate(samples[i:i + per]):
            byte |= s << (8 - depth * (k + 1))
        out.append(byte)
    return bytes(out)


def png(pixels: list[list[tuple[int, ...]]], color_type: int = 2, depth: int = 8, filters: tuple[int, ...] = (0,),
        palette: list[tuple[int, int, int]] | None = None, trns: bytes | None = None, interlace: bool = False) -> bytes:
    """PNG bytes of ``pixels`` (top row first, each pixel a tuple of samples); row r uses filters[r % len]."""
    height, width = len(pixels), len(pixels[0])
    samples = len(pixels[0][0])
    bpp = max(1, samples * depth // 8)
    passes = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)) \
        if interlace else ((0, 0, 1, 1),)
    raw = bytearray()
    row_count = 0
    for x0, y0, dx, dy in passes:
        sub = [row[x0::dx] for row in pixels[y0::dy]]
        if not sub or not sub[0]:
            continue
        prev = bytes(len(_pack([s for p in sub[0] for s in p], depth)))
        for row in sub:
            packed = _pack([s for p in row for s in p], depth)
            raw += _filter_row(filters[row_count % len(filters)], packed, prev, bpp)
            prev = packed
            row_count += 1
    body = png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, color_type, 0, 0, int(interlace)))
    if palette is not None:
        body += png_chunk(b"PLTE", b"".join(bytes(c) for c in palette))
    if trns is not None:
        body += png_chunk(b"tRNS", trns)
    body += png_chunk(b"IDAT", zlib.compress(bytes(raw))) + png_chunk(b"IEND", b"")
    return PNG_SIGNATURE + body


def doc_with(tmp_path: Path, body: str, files: dict[str, bytes], attrs: str = "") -> Path:
    for name, data in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    path = tmp_path / "doc.mtlx"
    path.write_text(f'<?xml version="1.0"?>\n<materialx version="1.39"{attrs}>\n{body}\n</materialx>\n')
    return path


def image_node(file: str, type_name: str = "color3", name: str = "img", **inputs: str) -> str:
    text = f'<input name="file" type="filename" value="{file}" />'
    for key, value in inputs.items():
        kind = {"default": type_name}.get(key, "string")
        text += f'<input name="{key}" type="{kind}" value="{value}" />'
    return f'<image name="{name}" type="{type_name}">{text}</image>'


def close(a, b, tol: float = 1e-12) -> bool:
    a, b = (a,) if isinstance(a, float) else a, (b,) if isinstance(b, float) else b
    return len(a) == len(b) and all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


# A 2 x 2 RGB image, top row first: red, green / blue, white. Bottom-left (uv near 0, 0) is blue.
QUAD = [[(255, 0, 0), (0, 255, 0)], [(0, 0, 255), (255, 255, 255)]]


# -- decoding -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", [0, 1, 2, 3, 4])
def test_each_row_filter_decodes_to_the_same_texels(kind):
    pixels = [[((x * 37 + y * 11) % 256, (x * 5 + 200 * y) % 256, (x * y * 13) % 256) for x in range(5)]
              for y in range(4)]
    tex = decode_png(png(pixels, filters=(kind, 4 - kind if kind else 3)))
    assert (tex.width, tex.height, tex.channels) == (5, 4, 3)
    for y in range(4):
        for x in range(5):
            want = (*(c / 255.0 for c in pixels[y][x]), 1.0)
            assert tex.rows[3 - y][x] == want  # row 0 is the bottom of the image


@pytest.mark.parametrize(("color_type", "depth", "pixel", "want"), [
    (0, 1, (1,), (1.0, 1.0, 1.0, 1.0)),
    (0, 2, (2,), (2 / 3, 2 / 3, 2 / 3, 1.0)),
    (0, 4, (5,), (5 / 15, 5 / 15, 5 / 15, 1.0)),
    (0, 8, (51,), (0.2, 0.2, 0.2, 1.0)),
    (0, 16, (65535,), (1.0, 1.0, 1.0, 1.0)),
    (4, 8, (51, 102), (0.2, 0.2, 0.2, 0.4)),
    (2, 16, (0, 32768, 65535), (0.0, 32768 / 65535, 1.0, 1.0)),
    (6, 8, (255, 0, 51, 102), (1.0, 0.0, 0.2, 0.4)),
    (6, 16, (65535, 0, 0, 13107), (1.0, 0.0, 0.0, 0.2)),
])
def test_colour_types_and_bit_depths(color_type, depth, pixel, want):
    pixels = [[pixel, tuple(0 for _ in pixel), pixel]] * 3  # odd widths exercise the bit packing
    tex = decode_png(png(pixels, color_type=color_type, depth=depth, filters=(1, 2, 4)))
    assert close(tex.rows[0][0], want) and close(tex.rows[2][2], want)
    assert tex.rows[1][1][:3] == (0.0, 0.0, 0.0)


def test_palette_with_transparency():
    pixels = [[(0,), (1,)], [(2,), (1,)]]
    tex = decode_png(png(pixels, color_type=3, palette=[(255, 0, 0), (0, 51, 0), (0, 0, 255)], trns=b"\x33"))
    assert tex.rows[1][0] == (1.0, 0.0, 0.0, 0.2)  # top-left: index 0, alpha from tRNS
    assert tex.rows[1][1] == (0.0, 0.2, 0.0, 1.0)  # no tRNS entry: opaque
    assert tex.rows[0][0] == (0.0, 0.0, 1.0, 1.0)


def test_interlaced_equals_plain():
    pixels = [[((x * 29 + y * 7) % 256, x * 20, y * 25) for x in range(11)] for y in range(9)]
    assert decode_png(png(pixels, interlace=True, filters=(4, 1))) == decode_png(png(pixels))


@pytest.mark.parametrize(("data", "message"), [
    (b"GIF89a....", "is not a PNG"),
    (png(QUAD)[:40], "truncated"),
    (png(QUAD).replace(b"IEND\xae", b"IEND\xaf"), "bad CRC"),
])
def test_damaged_files_say_what_is_wrong(data, message):
    with pytest.raises(ImageFileError, match=message):
        decode_png(data, "x.png")


# -- sampling through the evaluator ---------------------------------------------------------------------------
def test_texel_convention_and_closest(tmp_path):
    path = doc_with(tmp_path, image_node("quad.png", filtertype="closest"), {"quad.png": png(QUAD)})
    ev = Evaluator(read_file(path))
    assert ev.evaluate_path("img", at=(0.1, 0.1)).value == (0.0, 0.0, 1.0)  # bottom-left: blue
    assert ev.evaluate_path("img", at=(0.9, 0.1)).value == (1.0, 1.0, 1.0)
    assert ev.evaluate_path("img", at=(0.1, 0.9)).value == (1.0, 0.0, 0.0)
    assert ev.evaluate_path("img", at=(0.9, 0.9)).value == (0.0, 1.0, 0.0)
    assert ev.evaluate_path("img", at=(1.1, 1.9)).value == (1.0, 0.0, 0.0)  # periodic by default


def test_linear_is_bilinear_between_texel_centres(tmp_path):
    path = doc_with(tmp_path, image_node("quad.png"), {"quad.png": png(QUAD)})
    ev = Evaluator(read_file(path))
    assert close(ev.evaluate_path("img", at=(0.25, 0.25)).value, (0.0, 0.0, 1.0))  # a texel centre
    assert close(ev.evaluate_path("img", at=(0.5, 0.5)).value, (0.5, 0.5, 0.5))  # the mean of all four
    # u = 0.375: x = 0.25 texel past the first centre; v = 0.75: the top row's centre
    assert close(ev.evaluate_path("img", at=(0.375, 0.75)).value, (0.75, 0.25, 0.0))
    # u = 0.125 wraps: halfway between the last texel (green) and the first (red) of the top row
    assert close(ev.evaluate_path("img", at=(0.0, 0.75)).value, (0.5, 0.5, 0.0))


@pytest.mark.parametrize(("mode", "want"), [
    ("periodic", (0.5, 0.5, 0.0)),  # between green (x = 1) and red (x = 0)
    ("clamp", (1.0, 0.0, 0.0)),  # the edge texel repeats
    ("mirror", (1.0, 0.0, 0.0)),  # texel -1 mirrors texel 0
    ("constant", (0.5, 0.1, 0.05)),  # inside [0, 1]: half red, half the default beyond the edge
])
def test_address_modes_at_the_left_edge(tmp_path, mode, want):
    body = image_node("quad.png", uaddressmode=mode, vaddressmode="clamp", default="0, 0.2, 0.1")
    ev = Evaluator(read_file(doc_with(tmp_path, body, {"quad.png": png(QUAD)})))
    assert close(ev.evaluate_path("img", at=(0.0, 0.75)).value, want)


def test_mirror_and_constant_beyond_the_image(tmp_path):
    strip = [[(0,), (85,), (170,), (255,)]]  # one gray row: 0, 1/3, 2/3, 1
    files = {"strip.png": png(strip, color_type=0)}
    body = (image_node("strip.png", "float", name="m", uaddressmode="mirror", filtertype="closest")
            + image_node("strip.png", "float", name="c", uaddressmode="constant", default="0.7"))
    ev = Evaluator(read_file(doc_with(tmp_path, body, files)))
    assert close(ev.evaluate_path("m", at=(1.1, 0.5)).value, 1.0)  # texel 4 mirrors texel 3
    assert close(ev.evaluate_path("m", at=(1.6, 0.5)).value, 1 / 3)  # texel 6 mirrors texel 1
    assert close(ev.evaluate_path("m", at=(-0.1, 0.5)).value, 0.0)  # texel -1 mirrors texel 0
    assert ev.evaluate_path("c", at=(1.01, 0.5)).value == 0.7
    assert ev.evaluate_path("c", at=(-0.5, 0.5)).value == 0.7


def test_cubic_is_the_uniform_bspline(tmp_path):
    strip = [[(0,), (0,), (255,), (0,), (0,), (0,)]]  # a single bright texel at x = 2
    files = {"strip.png": png(strip, color_type=0)}
    ev = Evaluator(read_file(doc_with(tmp_path, image_node("strip.png", "float", filtertype="cubic"), files)))
    centre = 2.5 / 6
    assert close(ev.evaluate_path("img", at=(centre, 0.5)).value, 4 / 6)  # B-spline weights 1/6, 4/6, 1/6
    assert close(ev.evaluate_path("img", at=(centre + 1 / 6, 0.5)).value, 1 / 6)
    assert close(ev.evaluate_path("img", at=(centre + 0.5 / 6, 0.5)).value, 23 / 48)  # f = 0.5: 23/48 from the middle
    assert close(ev.evaluate_path("img", at=(centre + 2 / 6, 0.5)).value, 0.0)


def test_output_types_read_channels(tmp_path):
    pixels = [[(51, 102, 153, 204)]]
    files = {"one.png": png(pixels, color_type=6)}
    body = "".join(image_node("one.png", t, name=f"i_{t}") for t in ("float", "vector2", "vector3", "color4"))
    ev = Evaluator(read_file(doc_with(tmp_path, body, files)))
    assert close(ev.evaluate_path("i_float", at=(0.5, 0.5)).value, 0.2)
    assert close(ev.evaluate_path("i_vector2", at=(0.5, 0.5)).value, (0.2, 0.4))
    assert close(ev.evaluate_path("i_vector3", at=(0.5, 0.5)).value, (0.2, 0.4, 0.6))
    assert close(ev.evaluate_path("i_color4", at=(0.5, 0.5)).value, (0.2, 0.4, 0.6, 0.8))


def _srgb(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def test_colour_space_converts_after_filtering(tmp_path):
    files = {"quad.png": png(QUAD)}
    body = (f'<nodegraph name="g" colorspace="srgb_texture">{image_node("quad.png")}'
            f'{image_node("quad.png", "vector3", name="v")}'
            '<output name="c" type="color3" nodename="img" /><output name="d" type="vector3" nodename="v" />'
            '</nodegraph>')
    ev = Evaluator(read_file(doc_with(tmp_path, body, files)))
    # u = 0.375 on the top row: stored (0.75, 0.25, 0), then the sRGB curve (filter first, as MaterialX does)
    got = ev.evaluate_path("g/c", at=(0.375, 0.75)).value
    assert close(got, (_srgb(0.75), _srgb(0.25), 0.0), 1e-9)
    assert close(ev.evaluate_path("g/d", at=(0.375, 0.75)).value, (0.75, 0.25, 0.0))  # vectors aren't colours
    assert not ev.issues


def test_fileprefix_and_tiledimage(tmp_path):
    files = {"tex/quad.png": png(QUAD)}
    body = ('<nodegraph name="g" fileprefix="tex/">'
            '<tiledimage name="t" type="color3"><input name="file" type="filename" value="quad.png" />'
            '<input name="uvtiling" type="vector2" value="2, 2" />'
            '<input name="uvoffset" type="vector2" value="0.25, 0" /></tiledimage>'
            f'{image_node("quad.png")}<output name="t_out" type="color3" nodename="t" />'
            '<output name="i_out" type="color3" nodename="img" /></nodegraph>')
    ev = Evaluator(read_file(doc_with(tmp_path, body, files)))
    # MaterialX's tiledimage: uv * uvtiling - uvoffset, so (0.3, 0.2) reads the image at (0.35, 0.4)
    assert close(ev.evaluate_path("g/t_out", at=(0.3, 0.2)).value,
                 ev.evaluate_path("g/i_out", at=(0.35, 0.4)).value)


def test_the_inherited_image_sample(library):
    ev = Evaluator(read_file(SAMPLES / "nested_inherited_image.mtlx"), library)
    # checker.png: (32, 64, 128) and white alternate; the texel at u, v in [0, 0.25] is white
    plain = ev.evaluate_path("textureNG/plainNG/color", at=(0.125, 0.125)).value
    assert close(plain, (1.0, 1.0, 1.0), 1e-9)
    dark = (32 / 255, 64 / 255, 128 / 255)
    raw = ev.evaluate_path("textureNG/rawNG/color", at=(0.375, 0.125)).value
    assert close(raw, dark)  # colorspace raw: as stored
    srgb = ev.evaluate_path("textureNG/plainNG/color", at=(0.375, 0.125)).value
    assert close(srgb, tuple(_srgb(c) for c in dark), 1e-9)
    mixed = ev.evaluate_path("textureNG/out", at=(0.375, 0.125)).value
    assert close(mixed, tuple(0.5 * (a + b) for a, b in zip(raw, srgb, strict=True)), 1e-12)
    assert not ev.issues


def test_udim_picks_the_tile_under_the_point(tmp_path):
    files = {"t.1001.png": png([[(51,)]], color_type=0), "t.1002.png": png([[(102,)]], color_type=0),
             "t.1011.png": png([[(153,)]], color_type=0)}
    ev = Evaluator(read_file(doc_with(tmp_path, image_node("t.&lt;UDIM&gt;.png", "float"), files)))
    assert close(ev.evaluate_path("img", at=(0.5, 0.5)).value, 0.2)
    assert close(ev.evaluate_path("img", at=(1.5, 0.5)).value, 0.4)  # 1001 + floor(u)
    assert close(ev.evaluate_path("img", at=(0.5, 1.5)).value, 0.6)  # + 10 floor(v)
    with pytest.raises(MtlxImageError, match=r"t\.1012\.png' not found"):
        ev.evaluate_path("img", at=(1.5, 1.5))


# -- errors ---------------------------------------------------------------------------------------------------
def test_missing_file_is_a_typed_error_naming_file_and_node(tmp_path):
    path = doc_with(tmp_path, f'<nodegraph name="g">{image_node("nothere.png")}'
                    '<output name="o" type="color3" nodename="img" /></nodegraph>', {})
    with pytest.raises(MtlxImageError) as info:
        Evaluator(read_file(path)).evaluate_path("g/o", at=(0.5, 0.5))
    assert isinstance(info.value, MtlxEvalError)
    assert "nothere.png" in info.value.message and "not found" in info.value.message
    assert (info.value.file, info.value.line, info.value.name_path) == (str(path), 3, "g/img")


def test_undecodable_file_inside_tiledimage_is_reported_at_the_instance(tmp_path):
    body = '<tiledimage name="t" type="color3"><input name="file" type="filename" value="bad.png" /></tiledimage>'
    path = doc_with(tmp_path, body, {"bad.png": b"not an image"})
    with pytest.raises(MtlxImageError, match=r"bad\.png' is not a PNG.*NG_tiledimage_color3") as info:
        Evaluator(read_file(path)).evaluate_path("t", at=(0.5, 0.5))
    assert info.value.name_path == "t"


def test_no_file_gives_the_default(tmp_path):
    body = '<image name="img" type="color3"><input name="default" type="color3" value="0.1, 0.2, 0.3" /></image>'
    ev = Evaluator(read_file(doc_with(tmp_path, body, {})))
    assert ev.evaluate_path("img", at=(0.5, 0.5)).value == (0.1, 0.2, 0.3)


def test_cli_missing_image_is_one_line_without_traceback(tmp_path):
    path = doc_with(tmp_path, image_node("gone.png"), {})
    proc = subprocess.run([sys.executable, "-m", "mtlx_core", "eval", str(path), "img", "--at", "0.5,0.5"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert f"{path}:3" in proc.stderr and "gone.png" in proc.stderr and "(img)" in proc.stderr
