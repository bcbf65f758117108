"""A PNG encoder small enough to need no image library: the benches' contact sheets and the tests' texture
files (8-bit grey, RGB or RGBA, every scanline unfiltered)."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence

_COLOUR_TYPES = {1: 0, 3: 2, 4: 6}  # channels -> PNG colour type (grey, RGB, RGBA)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_chunk(tag: bytes, body: bytes) -> bytes:
    """One PNG chunk: length, tag, body, CRC."""
    return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)


def encode_png(rows: Sequence[bytes], channels: int = 3) -> bytes:
    """The PNG file of `rows` (top row first), each row `width * channels` bytes of 8-bit samples."""
    if channels not in _COLOUR_TYPES:
        raise ValueError(f"a PNG row holds 1, 3 or 4 channels, not {channels}")
    width = len(rows[0]) // channels if rows else 0
    if not rows or any(len(r) != width * channels for r in rows) or width == 0:
        raise ValueError("PNG rows must be non-empty and all of one length")

    header = struct.pack(">IIBBBBB", width, len(rows), 8, _COLOUR_TYPES[channels], 0, 0, 0)
    raw = b"".join(b"\x00" + bytes(r) for r in rows)
    return PNG_SIGNATURE + png_chunk(b"IHDR", header) + png_chunk(b"IDAT", zlib.compress(raw, 9)) + png_chunk(
        b"IEND", b"")


def flat_png(rgb: tuple[int, int, int], size: int) -> bytes:
    """A size x size PNG of one 8-bit RGB colour."""
    return encode_png([bytes(rgb) * size] * size)
