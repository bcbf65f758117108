"""A small builder for the reverse mappings that are whole graphs of stdlib nodes (reverse_color.py,
reverse_textures.py, reverse_shaders.py), and the piecewise-linear and stepwise lookups Cycles' baked tables
(Color Ramp, the curves) come down to.

``Graph.add`` appends one Part and returns the Feed reading it; ``Graph.expansion`` names the part standing for
the Blender node (key "") and says which parts give its outputs.
"""

from __future__ import annotations

import itertools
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
