"""A small builder for the reverse mappings that are whole graphs of stdlib nodes (reverse_color.py,
reverse_textures.py, reverse_shaders.py), and the piecewise-linear and stepwise lookups Cycles' baked tables
(Color Ramp, the curves) come down to.

``Graph.add`` appends one Part and returns the Feed reading it; ``Graph.expansion`` names the part standing for
the Blender node (key "") and says which parts give its outputs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import replace

from ...mtlx_core.values import Value
from ..exp.records import GNode
from .reverse_nodes import Expansion, Feed, Part, linked, part, sock, val, value_of

# Cycles bakes Color Ramps and curves into tables of this many entries (its RAMP_TABLE_SIZE of 256 steps: samples
# at i / 256, i = 0..256), looked up with linear interpolation between neighbours (none for a constant ramp). The
# mappings read the table's own length, so a table of another size is looked up the same way.
TABLE_SIZE = 257


class Graph:
    def __init__(self, node: GNode) -> None:
        self.node = node
        self.parts: list[Part] = []
        self.warnings: list[str] = []

    def add(self, nodedef: str, key: str = "", **inputs: Feed) -> Feed:
        key = key or f"n{len(self.parts)}"
        self.parts.append(Part(key, nodedef, dict(inputs)))
        return part(key)

    def input(self, ident: str, default: Value = 0.0) -> Feed:
        """A socket of the Blender node as a feed: its link, or its value (``default`` when it has none)."""
        if linked(self.node, ident):
            return sock(ident)
        value = value_of(self.node, ident, default)
        return val(tuple(float(c) for c in value[:3]) if isinstance(value, tuple) else value)

    def _identity(self, feed: Feed) -> str:
        """A pass-through (dot) nodedef for a value or socket feed of the feed's type."""
        if feed.kind == "socket":
            s = self.node.input(feed.ref)
            kind = s.kind if s is not None else "VALUE"
            return {"RGBA": "ND_dot_color3", "VECTOR": "ND_dot_vector3"}.get(kind, "ND_dot_float")
        return "ND_dot_color3" if isinstance(feed.value, tuple) else "ND_dot_float"

    def expansion(self, outputs: dict[str, Feed]) -> Expansion:
        """The expansion whose Blender outputs read these feeds; the part feeding the first becomes the main
        one (named like the node). A feed that is a value or a socket gets a pass-through node."""
        resolved: dict[str, Feed] = {}
        for ident, feed in outputs.items():
            if feed.kind != "part":
                feed = self.add(self._identity(feed), **{"in": feed})
            resolved[ident] = feed
        main = next(iter(resolved.values())).ref
        renamed = {main: ""}
        for p in self.parts:
            p.inputs = {n: (replace(f, ref=renamed[f.ref]) if f.kind == "part" and f.ref in renamed else f)
                        for n, f in p.inputs.items()}
            if p.key == main:
                p.key = ""
        return Expansion(self.parts, {ident: (renamed.get(f.ref, f.ref), f.output) for ident, f in resolved.items()},
                         self.warnings)


# -- tables: what Cycles looks up -----------------------------------------------------------------------------
def _close(a: Sequence[float], b: Sequence[float], eps: float) -> bool:
    return all(abs(x - y) <= eps for x, y in zip(a, b, strict=True))


def knots(samples: Sequence[Sequence[float]], eps: float = 1e-6) -> list[int]:
    """Indices of the samples a piecewise-linear function through all of them needs: a sample is dropped where
    the straight line between the kept neighbours passes within ``eps`` of it (and of every sample between)."""
    keep = [0]
    start = 0
    end = 2
    while end < len(samples):
        a, b = samples[start], samples[end]
        span = end - start
        if not all(_close(samples[i], [x + (y - x) * (i - start) / span for x, y in zip(a, b, strict=True)], eps)
                   for i in range(start + 1, end)):
            keep.append(end - 1)
            start = end - 1
        end += 1
    if len(samples) > 1:
        keep.append(len(samples) - 1)
    return keep


def _const(mtype: str, value: Sequence[float]) -> Feed:
    return val(tuple(float(c) for c in value[:3]) if mtype == "color3" else float(value[0]))


def piecewise_linear(g: Graph, x: Feed, samples: Sequence[Sequence[float]], mtype: str,
                     extrapolate: bool = False, eps: float = 1e-6) -> Feed:
    """Linear interpolation of ``samples`` (sample i at x = i) as a chain of mix nodes, one per segment between
    the knots: mix(previous, next knot, clamp((x - a) / (b - a), 0, 1)). Outside [0, n - 1] the ends hold, or
    with ``extrapolate`` the first and last segments continue (Cycles' curve extrapolation)."""
    idx = knots(samples, eps)
    suffix = "color3" if mtype == "color3" else "float"
    cur = _const(mtype, samples[0])
    if len(idx) == 1:
        return cur
    last = len(idx) - 2
    for n, (a, b) in enumerate(itertools.pairwise(idx)):
        s = g.add("ND_remap_float", **{"in": x, "inlow": val(float(a)), "inhigh": val(float(b))})
        low = None if extrapolate and n == 0 else 0.0
        high = None if extrapolate and n == last else 1.0
        if low is not None and high is not None:
            s = g.add("ND_clamp_float", **{"in": s})
        elif low is not None:
            s = g.add("ND_max_float", in1=s, in2=val(low))
        elif high is not None:
            s = g.add("ND_min_float", in1=s, in2=val(high))
        cur = g.add(f"ND_mix_{suffix}", fg=_const(mtype, samples[b]), bg=cur, mix=s)
    return cur


def stepwise(g: Graph, x: Feed, samples: Sequence[Sequence[float]], mtype: str) -> Feed:
    """samples[floor(x)] for x in [0, n - 1] (Cycles' lookup without interpolation): one ifgreatereq per step."""
    suffix = "color3" if mtype == "color3" else "float"
    cur = _const(mtype, samples[0])
    for i in range(1, len(samples)):
        if not _close(samples[i][:3], samples[i - 1][:3], 0.0):
            cur = g.add(f"ND_ifgreatereq_{suffix}", value1=x, value2=val(float(i)), in1=_const(mtype, samples[i]),
                        in2=cur)
    return cur


# -- smooth tables: polynomial pieces looked up at the table's own grid ----------------------------------------
# A Color Ramp in Ease, Cardinal or B-spline mode is a cubic between each pair of stops; Cycles samples it at
# the grid and interpolates linearly. Fitting each stop interval's samples with one polynomial and evaluating it
# at the two grid entries around x, mixed by the fraction, reproduces Cycles' lookup with a few dozen nodes
# where a chain over every knot takes three per table entry. A piece is kept only if its control values, as the
# document spells them (six significant digits), give every sample it covers within PIECE_BOUND.
PIECE_BOUND = 2e-6
_DEGREE = 3


def _bernstein(t: float, degree: int) -> list[float]:
    s = 1.0 - t
    if degree == 3:
        return [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t]
    return [math.comb(degree, i) * t ** i * s ** (degree - i) for i in range(degree + 1)]


def _solve(a: list[list[float]], b: list[list[float]]) -> list[list[float]] | None:
    """a x = b for a square a (Gaussian elimination with partial pivoting), b with one column per channel."""
    n = len(a)
    m = [row[:] + rhs[:] for row, rhs in zip(a, b, strict=True)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(m[r][col]))
        if abs(m[pivot][col]) < 1e-12:
            return None
        m[col], m[pivot] = m[pivot], m[col]
        for r in range(n):
            if r != col:
                f = m[r][col] / m[col][col]
                m[r] = [x - f * y for x, y in zip(m[r], m[col], strict=True)]
    return [[x / m[i][i] for x in m[i][n:]] for i in range(n)]


def _fit(samples: Sequence[Sequence[float]], lo: int, hi: int, eps: float, clamped: bool
         ) -> list[tuple[float, ...]] | None:
    """Bernstein control values (one tuple of channels each) of the polynomial of degree <= 3 through four
    samples spread over lo..hi, in t = (i - lo) / (hi - lo), rounded as written; None if any sample of the
    piece is farther than ``eps`` from it. ``clamped``: the samples are the polynomial clamped to [0, 1] (a
    Cardinal or B-spline ramp overshoots), so each channel is fitted where it is inside (0, 1), when that
    leaves enough samples."""
    count = hi - lo + 1
    degree = min(_DEGREE, count - 1)
    weights = [_bernstein((i - lo) / (hi - lo) if hi > lo else 0.0, degree) for i in range(lo, hi + 1)]
    columns: list[list[float]] = []
    for ch in range(len(samples[lo])):
        ks: Sequence[int] = range(count)
        if clamped:
            inside = [k for k in ks if 0.0 < samples[lo + k][ch] < 1.0]
            ks = inside if len(inside) > degree else ks
        picks = [ks[round(m * (len(ks) - 1) / degree)] for m in range(degree + 1)] if degree else [0]
        solved = _solve([weights[k] for k in picks], [[samples[lo + k][ch]] for k in picks])
        if solved is None:
            return None
        column = [_as_written(row[0]) for row in solved]
        if not _within(column, weights, [s[ch] for s in samples[lo:hi + 1]], eps, clamped):
            return None
        columns.append(column)
    return list(zip(*columns, strict=True))


def _within(column: list[float], weights: list[list[float]], want: list[float], eps: float, clamped: bool) -> bool:
    """Every sample of one channel within eps of the polynomial (clamped to [0, 1] with ``clamped``)."""
    if len(column) == 4:  # the common case, unrolled: this check runs over every entry of every piece tried
        c0, c1, c2, c3 = column
        got = [w0 * c0 + w1 * c1 + w2 * c2 + w3 * c3 for w0, w1, w2, w3 in weights]
    else:
        got = [sum(a * b for a, b in zip(w, column, strict=True)) for w in weights]
    if clamped:
        got = [min(max(v, 0.0), 1.0) for v in got]
    return all(abs(a - b) <= eps for a, b in zip(got, want, strict=True))


def _as_written(x: float) -> float:
    return float(f"{x:.6g}")  # mtlx_core.values.format_float's precision


Piece = tuple[int, int, list[tuple[float, ...]]]  # first and last table entry, Bernstein control values


def polynomial_pieces(samples: Sequence[Sequence[float]], breaks: Sequence[float], clamped: bool = False,
                      eps: float = PIECE_BOUND) -> list[Piece] | None:
    """The table as polynomial pieces of degree <= 3 starting at the entries ``breaks`` name (positions in
    [0, 1], e.g. a ramp's stops), neighbours merged where one polynomial covers both; None where a piece's
    samples aren't one polynomial within ``eps`` (clamped to [0, 1] with ``clamped``, see _fit)."""
    last = len(samples) - 1
    starts = sorted({0} | {min(last, max(0, math.ceil(b * last - 1e-9))) for b in breaks})
    spans = list(itertools.pairwise([*starts, last + 1]))
    pieces: list[Piece] = []
    for lo, end in spans:
        hi = end - 1
        if pieces:
            merged = _fit(samples, pieces[-1][0], hi, eps, clamped)
            if merged is not None:
                pieces[-1] = (pieces[-1][0], hi, merged)
                continue
        controls = _fit(samples, lo, hi, eps, clamped)
        if controls is None:
            return None
        pieces.append((lo, hi, controls))
    return pieces


def pieces_cost(pieces: Sequence[Piece], clamped: bool = False) -> int:
    """Nodes grid_lookup writes for these pieces."""
    # per evaluation: a remap and the mixes of each non-constant piece, a selection for every piece but the first
    per_eval = sum((len(c) > 1) + len(c) * (len(c) - 1) // 2 for _lo, _hi, c in pieces) + len(pieces) - 1
    return 2 * (per_eval + clamped) + 4  # floor, ceil, fraction, mix


def _pieces_at(g: Graph, j: Feed, pieces: Sequence[Piece], mtype: str) -> Feed:
    """The piece holding entry j (a whole number) evaluated there: de Casteljau's mixes over its controls."""
    suffix = "color3" if mtype == "color3" else "float"
    cur: Feed | None = None
    for lo, hi, controls in pieces:
        level = [_const(mtype, c) for c in controls]
        if len(level) > 1:
            t = g.add("ND_remap_float", **{"in": j, "inlow": val(float(lo)), "inhigh": val(float(hi))})
            while len(level) > 1:
                level = [g.add(f"ND_mix_{suffix}", fg=b, bg=a, mix=t) for a, b in itertools.pairwise(level)]
        here = level[0]
        cur = here if cur is None else g.add(f"ND_ifgreatereq_{suffix}", value1=j, value2=val(lo - 0.5),
                                             in1=here, in2=cur)
    assert cur is not None
    return cur


def grid_lookup(g: Graph, x: Feed, pieces: Sequence[Piece], mtype: str, clamped: bool = False) -> Feed:
    """Cycles' table lookup at x in [0, n - 1]: entries floor(x) and ceil(x) of the pieces (each clamped to
    [0, 1] with ``clamped``), mixed by x's fraction (linear interpolation between neighbouring entries, as in
    Cycles)."""
    suffix = "color3" if mtype == "color3" else "float"
    if len(pieces) == 1 and len(pieces[0][2]) == 1:  # a constant table
        return _const(mtype, pieces[0][2][0])

    def entry(j: Feed) -> Feed:
        out = _pieces_at(g, j, pieces, mtype)
        return g.add(f"ND_clamp_{suffix}FA" if mtype == "color3" else "ND_clamp_float", **{"in": out}) \
            if clamped else out

    j0 = g.add("ND_floor_float", **{"in": x})
    j1 = g.add("ND_ceil_float", **{"in": x})
    u = g.add("ND_subtract_float", in1=x, in2=j0)
    return g.add(f"ND_mix_{suffix}", fg=entry(j1), bg=entry(j0), mix=u)
