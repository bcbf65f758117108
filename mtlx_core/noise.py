"""MaterialX's procedural noises as its shaders compute them: Perlin, fractal (fBm), cell and Worley noise.

The functions follow the standard library's noise (stdlib genglsl ``lib/mx_noise.glsl`` and genosl
``mx_funcs.h``, which both reproduce OSL's noise): Bob Jenkins' lookup3 hash on uint32, gradients picked by hash
bits, quintic fade, and MaterialX's normalising factors (0.6616 in 2D, 0.9820 in 3D). The shaders compute in
float32, so every step that rounds there rounds here too (``_f32``); results agree with a renderer's to about
1e-6, the order in which a compiler fuses multiply-adds.

Channel layout of the multi-channel node variants (what each nodedef's ``out`` holds):

* Perlin vector noise takes three 8-bit fields of one hash per lattice point; its first channel is therefore the
  float noise (same low bits), the other two are not any float noise.
* 4-channel noise appends the float noise at ``p + (19, 73)`` (2D) or ``p + (19, 73, 29)`` (3D).
* 2-channel fractal noise is the float fBm at ``p`` and at ``p + (19, 193)`` / ``p + (19, 193, 17)``; 4-channel
  fractal noise is the vector fBm and the float fBm at that offset.
* Worley noise uses Euclidean distance (the nodedefs have no metric input) over the 3x3 (3x3x3) neighbouring
  cells; style 1 returns the cell noise of the nearest feature point instead of distances.

``NOISE_OPS`` has one evaluator operator per category, with the same argument protocol as ``evaluate_ops.OPS``
(``a[name]`` is an input value, ``a.out`` the output type).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from typing import Any

_U32 = 0xFFFFFFFF
Vec = tuple[float, ...]
# The 4th channel of noise and the 2nd of fractal vector2 read the float noise at these offsets.
NOISE_W_OFFSET = {2: (19.0, 73.0), 3: (19.0, 73.0, 29.0)}
FRACTAL_OFFSET = {2: (19.0, 193.0), 3: (19.0, 193.0, 17.0)}


def _f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", x))[0]


# -- hashing (lookup3) ------------------------------------------------------------------------------------------
def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (32 - k))) & _U32


def _bjmix(a: int, b: int, c: int) -> tuple[int, int, int]:
    for k1, k2, k3 in ((4, 6, 8), (16, 19, 4)):
        a = ((a - c) & _U32) ^ _rotl(c, k1)
        c = (c + b) & _U32
        b = ((b - a) & _U32) ^ _rotl(a, k2)
        a = (a + c) & _U32
        c = ((c - b) & _U32) ^ _rotl(b, k3)
        b = (b + a) & _U32
    return a, b, c


def _bjfinal(a: int, b: int, c: int) -> int:
    v = [a, b, c]
    # each step is "v[x] ^= v[y]; v[x] -= rotl(v[y], k)", in lookup3's order
    for x, y, k in ((2, 1, 14), (0, 2, 11), (1, 0, 25), (2, 1, 16), (0, 2, 4), (1, 0, 14), (2, 1, 24)):
        v[x] = ((v[x] ^ v[y]) - _rotl(v[y], k)) & _U32
    return v[2]


def _seed(n: int) -> int:
    return (0xDEADBEEF + (n << 2) + 13) & _U32


def hash_int(*ints: int) -> int:
    """mx_hash_int of 1 to 5 integers (negative ones wrap to uint32, as the shaders' uint() casts do)."""
    s = _seed(len(ints))
    u = [i & _U32 for i in ints]
    abc = [(s + x) & _U32 for x in u[:3]] + [s] * (3 - min(len(u), 3))
    if len(u) > 3:  # lookup3 mixes the first three words before adding the rest
        abc = list(_bjmix(*abc))
        for k, x in enumerate(u[3:]):
            abc[k] = (abc[k] + x) & _U32
    return _bjfinal(*abc)


def _bits_to_01(bits: int) -> float:
    return _f32(_f32(float(bits)) / _f32(float(_U32)))


def _floorfrac(x: float) -> tuple[int, float]:
    i = math.floor(x)
    return i, _f32(x - i)


# -- Perlin noise ---------------------------------------------------------------------------------------------
def _gradient(h: int, p: Sequence[float]) -> float:
    if len(p) == 2:
        h &= 7
        x, y = p
        u, v = (x, y) if h < 4 else (y, x)
        v = 2.0 * v
    else:
        h &= 15
        x, y, z = p
        u = x if h < 8 else y
        v = y if h < 4 else (x if h in (12, 14) else z)
    return _f32((-u if h & 1 else u) + (-v if h & 2 else v))


def _fade(t: float) -> float:
    return _f32(t * t * t * _f32(t * _f32(t * 6.0 - 15.0) + 10.0))


def _lerp_corners(values: list[float], weights: Sequence[float]) -> float:
    """mx_bilerp / mx_trilerp: corners ordered x fastest, then y, then z."""
    for w in weights:
        w1 = _f32(1.0 - w)
        values = [_f32(values[i] * w1 + values[i + 1] * w) for i in range(0, len(values), 2)]
    return values[0]


def _perlin_channels(p: Sequence[float], hashes: Callable[[int], tuple[int, ...]]) -> Vec:
    cells, fracs = zip(*(_floorfrac(_f32(c)) for c in p), strict=True)
    n = len(p)
    corners = [tuple((k >> d) & 1 for d in range(n)) for k in range(1 << n)]
    channel_values: list[list[float]] = []
    for corner in corners:
        hs = hashes(hash_int(*(c + o for c, o in zip(cells, corner, strict=True))))
        local = [_f32(f - o) for f, o in zip(fracs, corner, strict=True)]
        channel_values.append([_gradient(h, local) for h in hs])
    weights = [_fade(f) for f in fracs]
    scale = 0.6616 if n == 2 else 0.9820
    return tuple(_f32(scale * _lerp_corners([cv[ch] for cv in channel_values], weights))
                 for ch in range(len(channel_values[0])))


def perlin_float(p: Sequence[float]) -> float:
    """mx_perlin_noise_float on a 2D or 3D point: signed, roughly in [-1, 1]."""
    return _perlin_channels(p, lambda h: (h,))[0]


def perlin_vec3(p: Sequence[float]) -> Vec:
    """mx_perlin_noise_vec3: three channels from the low three bytes of each lattice hash."""
    return _perlin_channels(p, lambda h: (h & 0xFF, (h >> 8) & 0xFF, (h >> 16) & 0xFF))


def _fbm(noise: Callable[[Vec], Any], p: Sequence[float], octaves: int, lacunarity: float,
         diminish: float) -> Any:
    total: Any = None
    amp = 1.0
    q = tuple(_f32(c) for c in p)
    for _ in range(octaves):
        n = noise(q)
        term = tuple(_f32(amp * c) for c in n) if isinstance(n, tuple) else _f32(amp * n)
        if total is None:
            total = term
        elif isinstance(term, tuple):
            total = tuple(_f32(t + c) for t, c in zip(total, term, strict=True))
        else:
            total = _f32(total + term)
        amp = _f32(amp * diminish)
        q = tuple(_f32(c * lacunarity) for c in q)
    if total is None:
        return (0.0, 0.0, 0.0) if noise is perlin_vec3 else 0.0
    return total


def fractal_float(p: Sequence[float], octaves: int, lacunarity: float, diminish: float) -> float:
    """mx_fractal*_noise_float: the sum over octaves of amplitude * Perlin noise, p scaled by lacunarity."""
    return _fbm(perlin_float, p, octaves, lacunarity, diminish)


def fractal_vec3(p: Sequence[float], octaves: int, lacunarity: float, diminish: float) -> Vec:
    return _fbm(perlin_vec3, p, octaves, lacunarity, diminish)


# -- cell and Worley noise ------------------------------------------------------------------------------------
def cell_noise_float(p: Sequence[float]) -> float:
    """mx_cell_noise_float for 1 to 4 coordinates: the hash of the integer cell, in [0, 1]."""
    return _bits_to_01(hash_int(*(math.floor(c) for c in p)))


def cell_noise_vec3(p: Sequence[float]) -> Vec:
    cells = [math.floor(c) for c in p]
    if len(cells) == 2:
        return tuple(_bits_to_01(hash_int(*cells, k)) for k in range(3))
    a, b, c = _bjmix(*((_seed(4) + (x & _U32)) & _U32 for x in cells))
    return tuple(_bits_to_01(_bjfinal((a + k) & _U32, b, c)) for k in range(3))


def worley(p: Sequence[float], jitter: float, style: int, channels: int) -> Vec:
    """mx_worley_noise_{float,vec2,vec3}: the 1-3 smallest distances to the jittered feature points of the
    neighbouring cells, or (style 1) the cell noise at the nearest feature point."""
    n = len(p)
    cells, local = zip(*(_floorfrac(_f32(c)) for c in p), strict=True)
    best = [1e6] * channels
    nearest: Vec = (0.0,) * n
    offsets = [(x, y) for x in (-1, 0, 1) for y in (-1, 0, 1)] if n == 2 else \
        [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)]
    for off in offsets:
        noise = cell_noise_vec3(tuple(float(o + c) for o, c in zip(off, cells, strict=True)))
        pos = tuple(_f32(o + _f32(_f32(_f32(h - 0.5) * jitter) + 0.5)) for o, h in zip(off, noise, strict=False))
        diff = tuple(_f32(q - lp) for q, lp in zip(pos, local, strict=True))
        dist = _f32(sum(d * d for d in diff))
        for i in range(channels):
            if dist < best[i]:
                best[i:] = [dist, *best[i:-1]]
                if i == 0:
                    nearest = diff
                break
    if style == 1:
        at = tuple(_f32(d + c) for d, c in zip(nearest, p, strict=True))
        return (cell_noise_float(at),) if channels == 1 else cell_noise_vec3(at)[:channels]
    return tuple(_f32(math.sqrt(d)) for d in best)


# -- node operators -------------------------------------------------------------------------------------------
_SIZES = {"float": 1, "vector2": 2, "vector3": 3, "color3": 3, "vector4": 4, "color4": 4}


def _scaled(value: Vec, amplitude: Any, pivot: float = 0.0) -> Any:
    amp = amplitude if isinstance(amplitude, tuple) else (amplitude,) * len(value)
    out = tuple(_f32(_f32(v * a) + pivot) for v, a in zip(value, amp, strict=True))
    return out[0] if len(out) == 1 else out


def _shift(p: Sequence[float], offset: Sequence[float]) -> Vec:
    return tuple(_f32(c + o) for c, o in zip(p, offset, strict=True))


def _point(a: Any, dims: int) -> Vec:
    return tuple(float(c) for c in a["texcoord" if dims == 2 else "position"])[:dims]


def noise_value(p: Sequence[float], out: str) -> Vec:
    """The unscaled channels of noise2d/noise3d for an output type."""
    size = _SIZES[out]
    if size == 1:
        return (perlin_float(p),)
    v = perlin_vec3(p)
    if size == 4:
        return (*v, perlin_float(_shift(p, NOISE_W_OFFSET[len(p)])))
    return v[:size]


def fractal_value(p: Sequence[float], out: str, octaves: int, lacunarity: float, diminish: float) -> Vec:
    """The unscaled channels of fractal2d/fractal3d for an output type."""
    size = _SIZES[out]
    args = (octaves, lacunarity, diminish)
    if size == 1:
        return (fractal_float(p, *args),)
    if size == 2:
        return fractal_float(p, *args), fractal_float(_shift(p, FRACTAL_OFFSET[len(p)]), *args)
    v = fractal_vec3(p, *args)
    return (*v, fractal_float(_shift(p, FRACTAL_OFFSET[len(p)]), *args)) if size == 4 else v


def _noise_op(dims: int) -> Callable[[Any], Any]:
    return lambda a: _scaled(noise_value(_point(a, dims), a.out), a["amplitude"], float(a["pivot"]))


def _fractal_op(dims: int) -> Callable[[Any], Any]:
    return lambda a: _scaled(fractal_value(_point(a, dims), a.out, int(a["octaves"]), float(a["lacunarity"]),
                                           float(a["diminish"])), a["amplitude"])


def _worley_op(dims: int) -> Callable[[Any], Any]:
    def op(a: Any) -> Any:
        out = worley(_point(a, dims), float(a["jitter"]), int(a["style"]), _SIZES[a.out])
        return out[0] if len(out) == 1 else out

    return op


NOISE_OPS: dict[str, Callable[[Any], Any]] = {
    "noise2d": _noise_op(2),
    "noise3d": _noise_op(3),
    "fractal2d": _fractal_op(2),
    "fractal3d": _fractal_op(3),
    "cellnoise2d": lambda a: cell_noise_float(_point(a, 2)),
    "cellnoise3d": lambda a: cell_noise_float(_point(a, 3)),
    "worleynoise2d": _worley_op(2),
    "worleynoise3d": _worley_op(3),
}
