"""The image sample of the constant evaluator: ``image`` nodes read their file, pure Python (zlib only).

``tiledimage`` and the other image wrappers are evaluated through their library nodegraphs around ``image``, so
this module only answers one ``image`` lookup:

* Files: PNG (bit depths 1-16; gray, gray + alpha, RGB, RGBA, palette with ``tRNS``; the five filters; Adam7
  interlacing). Other formats, a missing file and a damaged PNG raise ``MtlxImageError`` naming the file and the
  node. ``<UDIM>`` in a name picks the tile ``1001 + floor(u) + 10 * floor(v)`` and looks up the fraction of the
  UV in it, as MaterialX's texture loaders do.
* Texel convention: MaterialX's, which the GLSL and OSL generators both implement: uv (0, 0) is the image's
  bottom-left corner, texel (i, j) covers ``[i/w, (i+1)/w] x [j/h, (j+1)/h]`` counted from the bottom row, and
  its centre is ``((i + 0.5)/w, (j + 0.5)/h)``.
* ``filtertype``: ``closest`` takes the texel under the point; ``linear`` blends the four texels around it
  (bilinear between centres, as GL and OpenImageIO do); ``cubic`` is the uniform cubic B-spline over 4 x 4 texels,
  what OpenImageIO's bicubic lookup (MaterialX's OSL) and Cycles' Cubic compute; MaterialX's GLSL has no cubic
  sampler and filters it linearly.
* ``uaddressmode`` / ``vaddressmode`` apply per texel index: ``periodic`` wraps, ``clamp`` repeats the edge
  texel, ``mirror`` reflects (period 2w); ``constant`` gives the ``default`` value outside [0, 1] (the spec, and
  MaterialX's OSL) and, inside, filters with texels beyond the edge taken as ``default`` (MaterialX's GLSL border
  colour; its OSL takes them as 0).
* Channels: texels are RGBA: gray replicates into RGB (as Blender loads it), a missing alpha is 1; float
  reads the first channel, vector2 the first two. Channel values are straight (not premultiplied), as PNG stores them.
* Colour: color3/color4 results are converted from the ``file`` input's active colour space (``colorspace`` on
  it or its ancestors) into the working space *after* filtering, as MaterialX's generated shaders do (a
  colour transform node on the image's output); float and vector results are not converted, nor are files
  in ``raw`` (OpenImageIO's name for the numbers as stored, Blender's Non-Color).
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass

from .errors import MtlxEvalError
from .values import Value

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # PNG colour type -> samples per pixel
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))
_UDIM = "<UDIM>"
# Spaces that mean the file's numbers as stored ("raw" is OpenImageIO's and Blender's Non-Color name)
_AS_STORED = frozenset({"raw", "none"})
_CACHE_LIMIT = 64  # decoded files kept per process (key: path, size, mtime)


class MtlxImageError(MtlxEvalError):
    """An image file that can't be found, read or decoded; the evaluator adds the node's location."""


class ImageFileError(Exception):
    """Raised while decoding: the message names the file; ``MtlxImageError`` adds the document location."""


class FileName(str):
    """A ``filename`` value as an input holds it, with what reading the file needs: the path resolved against
    ``fileprefix`` and the document's folder, and the active colour space of the input that wrote it."""

    path: str
    colorspace: str

    def __new__(cls, written: str, path: str, colorspace: str) -> FileName:
        self = super().__new__(cls, written)
        self.path, self.colorspace = path, colorspace
        return self


def file_name(written: str, prefixed: str, document_file: str | None, colorspace: str) -> FileName:
    """The ``FileName`` of a value: ``prefixed`` (``resolve.resolved_filename``) relative to the document's
    folder unless it is absolute."""
    path = prefixed
    if path and not os.path.isabs(path) and document_file:
        path = os.path.join(os.path.dirname(os.path.abspath(document_file)), path)
    return FileName(written, path, colorspace)


@dataclass(frozen=True)
class Texture:
    """Decoded texels: ``rows[j][i]`` is an RGBA tuple of floats in [0, 1], row 0 the bottom of the image;
    ``channels`` is how many the file stores (1 gray, 2 gray + alpha, 3, 4; a palette counts 1)."""

    width: int
    height: int
    channels: int
    rows: tuple[tuple[tuple[float, ...], ...], ...]


# -- PNG decoding ---------------------------------------------------------------------------------------------
def decode_png(data: bytes, name: str = "<png>") -> Texture:
    """Decode PNG bytes; ImageFileError names ``name`` and says what is wrong."""
    if not data.startswith(PNG_SIGNATURE):
        raise ImageFileError(f"'{name}' is not a PNG file (the core reads PNG only)")
    pos, header, palette, alpha, idat, ended = len(PNG_SIGNATURE), None, None, None, [], False
    while not ended:
        if pos + 8 > len(data):
            raise ImageFileError(f"'{name}' is truncated (no IEND chunk)")
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        crc = data[pos + 8 + length:pos + 12 + length]
        if len(body) != length or len(crc) != 4:
            raise ImageFileError(f"'{name}' is truncated (chunk {kind.decode('latin-1')!r})")
        if zlib.crc32(kind + body) != struct.unpack(">I", crc)[0]:
            raise ImageFileError(f"'{name}' is damaged (bad CRC in chunk {kind.decode('latin-1')!r})")
        pos += 12 + length
        if kind == b"IHDR":
            if length != 13:
                raise ImageFileError(f"'{name}' is damaged (IHDR of {length} bytes)")
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"PLTE":
            palette = [tuple(body[i:i + 3]) for i in range(0, len(body) - 2, 3)]
        elif kind == b"tRNS":
            alpha = body
        elif kind == b"IDAT":
            idat.append(body)
        ended = kind == b"IEND"
    if header is None or not idat:
        raise ImageFileError(f"'{name}' has no {'IHDR' if header is None else 'IDAT'} chunk")
    width, height, depth, color_type, _compression, _filter, interlace = header
    if width == 0 or height == 0:
        raise ImageFileError(f"'{name}' has no pixels ({width} x {height})")
    if color_type not in _CHANNELS or depth not in (1, 2, 4, 8, 16) or (color_type == 3 and palette is None):
        raise ImageFileError(f"'{name}': unsupported PNG colour type {color_type} at bit depth {depth}")
    try:
        raw = zlib.decompress(b"".join(idat))
    except zlib.error as exc:
        raise ImageFileError(f"'{name}' is damaged (zlib: {exc})") from None
    samples = _CHANNELS[color_type]
    # grid[y] holds row y's samples (top row first); an interlaced file fills it pass by pass
    grid = [[0] * (width * samples) for _ in range(height)]
    passes = _ADAM7 if interlace else ((0, 0, 1, 1),)
    offset = 0
    for x0, y0, dx, dy in passes:
        pw, ph = (width - x0 + dx - 1) // dx, (height - y0 + dy - 1) // dy
        if pw <= 0 or ph <= 0:
            continue
        stride = (pw * samples * depth + 7) // 8
        size = ph * (stride + 1)
        if offset + size > len(raw):
            raise ImageFileError(f"'{name}' is truncated (image data ends early)")
        rows = _unfilter(raw[offset:offset + size], stride, ph, max(1, samples * depth // 8), name)
        offset += size
        for r, row in enumerate(rows):
            values = _samples(row, depth, pw * samples)
            if dx == 1:
                grid[y0 + r * dy] = values
                continue
            target = grid[y0 + r * dy]
            for c in range(pw):
                at = (x0 + c * dx) * samples
                target[at:at + samples] = values[c * samples:(c + 1) * samples]
    texels = _texels(color_type, depth, palette, alpha, name)
    out_rows = tuple(texels(row) for row in reversed(grid))  # MaterialX's v = 0 is the bottom row
    return Texture(width, height, samples, out_rows)


def _unfilter(data: bytes, stride: int, rows: int, bpp: int, name: str) -> list[bytearray]:
    out: list[bytearray] = []
    prev = bytearray(stride)
    for r in range(rows):
        start = r * (stride + 1)
        kind, line = data[start], bytearray(data[start + 1:start + 1 + stride])
        if kind == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 0xFF
        elif kind == 2:
            line = bytearray((a + b) & 0xFF for a, b in zip(line, prev, strict=True))
        elif kind == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif kind == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        elif kind != 0:
            raise ImageFileError(f"'{name}' is damaged (row filter {kind})")
        out.append(line)
        prev = line
    return out


def _samples(row: bytes, depth: int, count: int) -> list[int]:
    if depth == 8:
        return list(row[:count])
    if depth == 16:
        return [row[2 * i] << 8 | row[2 * i + 1] for i in range(count)]
    per_byte, mask = 8 // depth, (1 << depth) - 1
    return [(row[i // per_byte] >> (8 - depth * (i % per_byte + 1))) & mask for i in range(count)]


def _texels(color_type: int, depth: int, palette, alpha: bytes | None, name: str):
    """A function from one row's samples to its RGBA texels: gray replicates into RGB (as Blender loads it), a
    missing alpha is 1. Samples go through a lookup table, which keeps large images quick to decode."""
    if color_type == 3:
        table = [(*(c / 255.0 for c in rgb), alpha[i] / 255.0 if alpha is not None and i < len(alpha) else 1.0)
                 for i, rgb in enumerate(palette)]

        def indexed(row: list[int]) -> tuple[tuple[float, ...], ...]:
            try:
                return tuple(table[i] for i in row)
            except IndexError:
                raise ImageFileError(f"'{name}' has a palette index beyond its {len(table)} colours") from None

        return indexed
    scale = float((1 << depth) - 1)
    lut = [i / scale for i in range(1 << depth)]

    def direct(row: list[int]) -> tuple[tuple[float, ...], ...]:
        f = [lut[x] for x in row]
        if color_type == 0:
            return tuple((g, g, g, 1.0) for g in f)
        if color_type == 4:
            return tuple((g, g, g, a) for g, a in zip(f[0::2], f[1::2], strict=True))
        if color_type == 2:
            return tuple((r, g, b, 1.0) for r, g, b in zip(f[0::3], f[1::3], f[2::3], strict=True))
        return tuple(zip(f[0::4], f[1::4], f[2::4], f[3::4], strict=True))

    return direct


_cache: dict[tuple, Texture] = {}


def load_texture(path: str) -> Texture:
    """The decoded file at ``path`` (cached while its size and modification time stay the same)."""
    try:
        stat = os.stat(path)
    except OSError:
        raise ImageFileError(f"image file '{path}' not found") from None
    key = (path, stat.st_size, stat.st_mtime_ns)
    found = _cache.get(key)
    if found is None:
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as exc:
            raise ImageFileError(f"image file '{path}' can't be read ({exc.strerror})") from None
        found = decode_png(data, path)
        if len(_cache) >= _CACHE_LIMIT:
            _cache.pop(next(iter(_cache)))
        _cache[key] = found
    return found


# -- sampling -------------------------------------------------------------------------------------------------
def _address(i: int, n: int, mode: str) -> int | None:
    """The texel index a lookup at index ``i`` reads, or None for the constant mode's border."""
    if mode == "clamp":
        return min(max(i, 0), n - 1)
    if mode == "mirror":
        j = i % (2 * n)
        return j if j < n else 2 * n - 1 - j
    if mode == "constant":
        return i if 0 <= i < n else None
    return i % n  # periodic (and, like MaterialX's samplers, anything unknown)


def _bspline(f: float) -> tuple[float, float, float, float]:
    g = 1.0 - f
    return g * g * g / 6.0, (3.0 * f ** 3 - 6.0 * f * f + 4.0) / 6.0, \
        (-3.0 * f ** 3 + 3.0 * f * f + 3.0 * f + 1.0) / 6.0, f ** 3 / 6.0


def sample(tex: Texture, u: float, v: float, filtertype: str = "linear", umode: str = "periodic",
           vmode: str = "periodic", border: tuple[float, ...] | None = None) -> tuple[float, ...]:
    """The texture's channels at (u, v); ``border`` is the constant mode's texel beyond the edge."""
    border = border if border is not None else (0.0, 0.0, 0.0, 0.0)
    if filtertype == "closest":
        taps_u = [(math.floor(u * tex.width), 1.0)]
        taps_v = [(math.floor(v * tex.height), 1.0)]
    else:
        x, y = u * tex.width - 0.5, v * tex.height - 0.5
        i0, j0 = math.floor(x), math.floor(y)
        fx, fy = x - i0, y - j0
        if filtertype == "cubic":
            taps_u = list(zip(range(i0 - 1, i0 + 3), _bspline(fx), strict=True))
            taps_v = list(zip(range(j0 - 1, j0 + 3), _bspline(fy), strict=True))
        else:
            taps_u, taps_v = [(i0, 1.0 - fx), (i0 + 1, fx)], [(j0, 1.0 - fy), (j0 + 1, fy)]
    out = [0.0, 0.0, 0.0, 0.0]
    for j, wy in taps_v:
        row_index = _address(j, tex.height, vmode)
        for i, wx in taps_u:
            w = wx * wy
            if w == 0.0:
                continue
            col_index = _address(i, tex.width, umode)
            texel = border if row_index is None or col_index is None else tex.rows[row_index][col_index]
            for c in range(4):
                out[c] += w * texel[c]
    return tuple(out)


def _as_type(rgba: tuple[float, ...], out_type: str) -> Value:
    """RGBA channels as a MaterialX value: float the first, vector2 the first two, 3- and 4-channel types in
    order."""
    if out_type == "float":
        return rgba[0]
    if out_type == "vector2":
        return rgba[0], rgba[1]
    if out_type in ("color4", "vector4"):
        return rgba
    return rgba[:3]


def _rgba(value: Value) -> tuple[float, ...]:
    """A ``default`` value as an RGBA texel (the constant mode's border), so ``_as_type`` gives it back."""
    if isinstance(value, (int, float)):
        return float(value), float(value), float(value), 1.0
    values = tuple(float(c) for c in value)  # type: ignore[union-attr]
    r, g, b = (*values, 0.0, 0.0, 0.0)[:3]
    return r, g, b, values[3] if len(values) == 4 else 1.0


def _udim(path: str, u: float, v: float) -> tuple[str, float, float]:
    if _UDIM not in path:
        return path, u, v
    tu, tv = math.floor(u), math.floor(v)
    return path.replace(_UDIM, str(1001 + tu + 10 * tv)), u - tu, v - tv


Converter = Callable[[Value, str, str], Value]  # (value, type, from colour space) -> value in the working space


def image_lookup(values: dict[str, Value], out_type: str, convert: Converter) -> Value:
    """One ``image`` node's value from its input values (``file`` a FileName or a plain string)."""
    file = values.get("file", "")
    default = values.get("default", 0.0)
    u, v = values.get("texcoord", (0.0, 0.0))[:2]  # type: ignore[index]
    scale, offset = values.get("uv_scale", (1.0, 1.0)), values.get("uv_offset", (0.0, 0.0))
    umode, vmode = str(values.get("uaddressmode", "periodic")), str(values.get("vaddressmode", "periodic"))
    # No file, or the constant mode off the image: the default, before any transform (MaterialX's OSL)
    if not file or (umode == "constant" and not 0.0 <= u <= 1.0) or (vmode == "constant" and not 0.0 <= v <= 1.0):
        return default
    u, v = u * scale[0] + offset[0], v * scale[1] + offset[1]  # type: ignore[index]
    path = file.path if isinstance(file, FileName) else str(file)
    path, u, v = _udim(path, u, v)
    tex = load_texture(path)
    value = _as_type(sample(tex, u, v, str(values.get("filtertype", "linear")), umode, vmode, _rgba(default)), out_type)
    colorspace = file.colorspace if isinstance(file, FileName) else ""
    if out_type in ("color3", "color4") and colorspace and colorspace.strip() not in _AS_STORED:
        value = convert(value, out_type, colorspace)
    return value
