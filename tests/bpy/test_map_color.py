"""The colour family (adjustment, channel, compositing, colour transforms, constant, randomfloat, frame, time).

Every nodedef of these categories whose outputs Blender can show is instantiated alone with seeded,
non-trivial input values, imported, rendered through Emission and compared with the core evaluator. Nodedefs
left to graph expansion are swept as well: their numbers depend on the families that map the graph's
members. Edge cases of the hand-built recipes (hue wrap, grey threshold, negative channels, degenerate
smoothstep edges, the burn/dodge guard, every extract index) get their own documents.

Blender colour sockets clamp a written value at 0 (hard minimum), so colour *values* in these documents are
non-negative; negative colours reach the nodes through a link from a Combine Color node (``Doc.color``),
which carries them unclamped.
"""

from __future__ import annotations

import random
import zlib

import pytest

from tests.bpy.harness import bridge, import_text, render_output, reset_blender

pytestmark = pytest.mark.bpy

COLORTRANSFORMS = (
    "acescg_to_lin_rec709", "adobergb_to_lin_rec709", "g18_rec709_to_lin_rec709", "g22_ap1_to_lin_rec709",
    "g22_rec709_to_lin_rec709", "lin_adobergb_to_lin_rec709", "lin_displayp3_to_lin_rec709",
    "rec709_display_to_lin_rec709", "srgb_displayp3_to_lin_rec709", "srgb_texture_to_lin_rec709",
)
CATEGORIES = (
    "colorcorrect", "contrast", "hsvadjust", "hsvtorgb", "luminance", "range", "remap", "rgbtohsv", "saturate",
    "smoothstep", "combine2", "combine3", "combine4", "convert", "extract", "separate2", "separate3", "separate4",
    "burn", "difference", "disjointover", "dodge", "in", "inside", "mask", "matte", "minus", "out", "outside",
    "over", "overlay", "plus", "premult", "screen", "unpremult", "constant", "randomfloat", *COLORTRANSFORMS,
)
SHOWN = {"float", "color3", "vector2", "vector3", "integer", "boolean"}
SIZES = {"float": 1, "color3": 3, "vector3": 3, "vector2": 2, "color4": 4, "vector4": 4}
# Float outputs that read a 4th channel, which a Cycles link doesn't carry: declined on purpose (placeholders).
TOL = 1e-4
SIZE = 4


def _library():
    bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


# Exact mappings that expand through an approximate one: their values are another random field, by design.
THROUGH_APPROXIMATE = {
    "ND_randomfloat_float": "its nodegraph uses cellnoise2d, mapped approximately (White Noise: another hash)",
    "ND_randomfloat_integer": "its nodegraph uses cellnoise2d, mapped approximately (White Noise: another hash)",
}


def _swept() -> list:
    lib = _library()
    names = []
    for category in CATEGORIES:
        for nd in lib.nodedefs_for(category):
            types = [o.type for o in nd.outputs()]
            # Matrix inputs have no Blender socket (those nodedefs are placeholders, not this family's sweep).
            if types and all(t in SHOWN for t in types) and not any(i.type.startswith("matrix") for i in nd.inputs()):
                why = THROUGH_APPROXIMATE.get(nd.name)
                names.append(nd.name if why is None else
                             pytest.param(nd.name, marks=pytest.mark.xfail(strict=True, reason=why)))
    return names


@pytest.fixture(scope="module", autouse=True)
def fresh_blender():
    reset_blender()
    yield


# -- documents -------------------------------------------------------------------------------------------------
def _fmt(mtype: str, value) -> str:
    if mtype == "boolean":
        return "true" if value else "false"
    if mtype == "integer":
        return str(int(value))
    if isinstance(value, tuple):
        return ", ".join(f"{v:.6g}" for v in value)
    return f"{value:.6g}"


class Link(str):
    """An input value that is a connection to another node of the document."""


class Doc:
    """A graph G holding several one-node cases, each with its own graph outputs."""

    def __init__(self):
        self.lines: list[str] = []
        self.outputs: list[tuple[str, str]] = []  # (graph output name, type)
        self.count = 0

    def node(self, category: str, out_types: dict[str, str], inputs: dict[str, tuple[str, object]],
             nodedef: str | None = None, expose: bool = True) -> list[str]:
        name = f"n{self.count}"
        self.count += 1
        multi = len(out_types) > 1
        node_type = "multioutput" if multi else next(iter(out_types.values()))
        nd_attr = f' nodedef="{nodedef}"' if nodedef else ""
        body = [f'    <{category} name="{name}" type="{node_type}"{nd_attr}>']
        for iname, (mtype, value) in inputs.items():
            source = f'nodename="{value}"' if isinstance(value, Link) else f'value="{_fmt(mtype, value)}"'
            body.append(f'      <input name="{iname}" type="{mtype}" {source} />')
        body.append(f"    </{category}>")
        self.lines.append("\n".join(body))
        if not expose:
            return [name]
        made = []
        for oname, otype in out_types.items():
            gname = f"{name}_{oname}"
            out_attr = f' output="{oname}"' if multi else ""
            self.lines.append(f'    <output name="{gname}" type="{otype}" nodename="{name}"{out_attr} />')
            self.outputs.append((gname, otype))
            made.append(gname)
        return made

    def color(self, rgb: tuple[float, float, float]) -> tuple[str, Link]:
        """A color3 input fed by a link from combine3 (Combine Color), which carries negative channels."""
        ins = {f"in{i + 1}": ("float", c) for i, c in enumerate(rgb)}
        return ("color3", Link(self.node("combine3", {"out": "color3"}, ins, expose=False)[0]))

    def text(self) -> str:
        return ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
                + "\n".join(self.lines) + "\n  </nodegraph>\n</materialx>\n")


def _evaluate(text: str, path: str):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_string

    return Evaluator(read_string(text), _library()).evaluate_path(path)


def _expected3(mtype: str, value) -> tuple:
    """What the Emission pixel must show: scalars broadcast, vector2 has no meaningful third channel."""
    if not isinstance(value, tuple):
        v = float(value)
        return (v, v, v)
    if mtype == "vector2":
        return (value[0], value[1], None)
    return tuple(value[:3])


def _close(got, want) -> bool:
    return all(w is None or abs(g - w) <= TOL * max(1.0, abs(w)) for g, w in zip(got, want, strict=True))


def _import(doc: Doc):
    report, result = import_text(doc.text())
    assert result is not None, report.errors
    return report, result


def check(doc: Doc) -> list[str]:
    """Import, render every graph output and compare with the evaluator; returns the mismatches."""
    _, result = _import(doc)
    text = doc.text()
    bad = []
    for gname, otype in doc.outputs:
        want = _expected3(otype, _evaluate(text, f"G/{gname}").value)
        got = render_output(result, "G", gname, SIZE).pixel(1, 2)[:3]
        if not _close(got, want):
            bad.append(f"{gname}: blender {tuple(round(g, 6) for g in got)} != mtlx {want}")
    return bad


# -- seeded input values ---------------------------------------------------------------------------------------
def _u(rng: random.Random, lo: float, hi: float, n: int):
    vals = tuple(rng.uniform(lo, hi) for _ in range(n))
    return vals[0] if n == 1 else vals


RANGES = {  # (category, input) -> uniform range; default (-0.5, 1.5)
    ("remap", "inlow"): (-0.3, 0.3), ("remap", "inhigh"): (0.7, 1.3),
    ("range", "inlow"): (-0.3, 0.3), ("range", "inhigh"): (0.7, 1.3), ("range", "gamma"): (0.5, 2.5),
    ("smoothstep", "low"): (-0.2, 0.3), ("smoothstep", "high"): (0.6, 1.2),
    ("luminance", "lumacoeffs"): (0.1, 0.8), ("saturate", "lumacoeffs"): (0.1, 0.8),
    ("burn", "fg"): (0.2, 1.5), ("dodge", "fg"): (-1.0, 0.8), ("burn", "mix"): (-0.2, 1.2),
    ("colorcorrect", "in"): (0.05, 1.0), ("colorcorrect", "hue"): (-0.3, 0.3),
    ("colorcorrect", "saturation"): (0.5, 1.5), ("colorcorrect", "gamma"): (0.5, 2.0),
    ("colorcorrect", "lift"): (0.0, 0.2), ("colorcorrect", "gain"): (0.5, 1.5),
    ("colorcorrect", "contrast"): (0.5, 1.5), ("colorcorrect", "contrastpivot"): (0.3, 0.7),
    ("colorcorrect", "exposure"): (-1.0, 1.0), ("hsvadjust", "in"): (0.05, 1.0),
    ("randomfloat", "in"): (0.0, 10.0), ("randomfloat", "min"): (-1.0, 0.0), ("randomfloat", "max"): (1.0, 2.0),
}


def _value(rng: random.Random, category: str, name: str, mtype: str, nd):
    if mtype == "boolean":
        return rng.random() < 0.5
    if mtype == "integer":
        if category == "extract":
            return rng.randrange(SIZES[nd.input("in").type])
        return rng.randint(0, 60) if category == "randomfloat" else rng.randint(-3, 5)
    n = SIZES[mtype]
    if category == "hsvtorgb" and name == "in":
        return (rng.uniform(0.0, 2.5), rng.uniform(0.05, 1.2), rng.uniform(0.1, 1.5), *(1.0,) * (n - 3))
    if category == "hsvadjust" and name == "amount":
        return (rng.uniform(-0.4, 0.4), rng.uniform(0.3, 1.5), rng.uniform(0.5, 1.5))
    if category in COLORTRANSFORMS and name == "in":  # colour transforms: colours, not signed data
        return _u(rng, 0.01, 1.2, n)
    lo, hi = RANGES.get((category, name), (-0.5, 1.5))
    if mtype.startswith("color"):
        lo = max(lo, 0.0)  # a colour socket can't hold a negative value (see the module docstring)
    value = _u(rng, lo, hi, n)
    if category == "burn" and name == "fg" and mtype == "float" and rng.random() < 0.5:  # both signs
        value = -value
    return value


def _inputs(nd) -> dict[str, tuple[str, object]]:
    rng = random.Random(zlib.crc32(nd.name.encode()))
    category = nd.node
    out = {}
    for inp in nd.inputs():
        if inp.type in SIZES or inp.type in ("integer", "boolean"):
            out[inp.name] = (inp.type, _value(rng, category, inp.name, inp.type, nd))
    return out


# -- the sweep -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("nodedef", _swept())
def test_nodedef_renders_like_the_evaluator(nodedef):
    from mtlx_bridge.mtlx_core.errors import MtlxEvalError

    nd = _library().nodedefs[nodedef]
    doc = Doc()
    doc.node(nd.node, {o.name: o.type for o in nd.outputs()}, _inputs(nd), nodedef=nd.name)
    report, result = _import(doc)
    elsewhere = sorted({u["category"] for u in report.unsupported} - set(CATEGORIES))
    if report.unsupported and len(elsewhere) == len({u["category"] for u in report.unsupported}):
        pytest.xfail(f"its nodegraph uses {', '.join(elsewhere)}, which another family doesn't map (yet)")
    assert not report.unsupported, f"placeholders: {report.unsupported}"
    text = doc.text()
    for gname, otype in doc.outputs:
        try:
            want = _expected3(otype, _evaluate(text, f"G/{gname}").value)
        except MtlxEvalError as exc:
            pytest.skip(f"the evaluator can't evaluate it: {exc}")
        got = render_output(result, "G", gname, SIZE).pixel(1, 2)[:3]
        assert _close(got, want), f"{gname}: blender {got} != mtlx {want}\n{text}"


# -- structure -------------------------------------------------------------------------------------------------------
def _node_of(result, name: str = "n0"):
    return result.groups["G"].nodes[name]


C3 = ("color3", (0.3, 0.2, 0.1))


@pytest.mark.parametrize(("category", "otype", "inputs", "bl_idname", "group"), [
    ("remap", "float", {"in": ("float", 0.3)}, "ShaderNodeMapRange", None),
    ("remap", "color3", {"in": C3}, "ShaderNodeMapRange", None),
    ("luminance", "color3", {"in": C3}, "ShaderNodeVectorMath", None),
    ("combine3", "color3", {"in1": ("float", 0.3)}, "ShaderNodeCombineColor", None),
    ("combine2", "vector2", {"in1": ("float", 0.3)}, "ShaderNodeCombineXYZ", None),
    ("inside", "color3", {"in": C3}, "ShaderNodeVectorMath", None),
    ("plus", "color3", {"fg": C3}, "ShaderNodeVectorMath", None),
    ("screen", "color3", {"fg": C3}, "ShaderNodeMix", None),
    ("constant", "color3", {"value": C3}, "ShaderNodeMix", None),
    # multi-node recipes: one shared group per nodedef, marked as a recipe
    ("smoothstep", "float", {"in": ("float", 0.3)}, "ShaderNodeGroup", ("mx/ND_smoothstep_float", True)),
    ("rgbtohsv", "color3", {"in": C3}, "ShaderNodeGroup", ("mx/ND_rgbtohsv_color3", True)),
    # left to graph expansion: a group built from the library's nodegraph
    ("range", "float", {"in": ("float", 0.3)}, "ShaderNodeGroup", ("mx/ND_range_float", False)),
    ("smoothstep", "color3", {"in": C3}, "ShaderNodeGroup", ("mx/ND_smoothstep_color3", False)),
    ("acescg_to_lin_rec709", "color3", {"in": C3}, "ShaderNodeGroup", ("mx/ND_acescg_to_lin_rec709_color3", True)),
])
def test_structure(category, otype, inputs, bl_idname, group):
    doc = Doc()
    doc.node(category, {"out": otype}, inputs)
    _, result = _import(doc)
    node = _node_of(result)
    assert node.bl_idname == bl_idname
    assert node["mtlx_category"] == category
    if group is not None:
        name, is_recipe = group
        assert node.node_tree.name.split(".")[0] == name
        assert bool(node.node_tree.get("mtlx_recipe")) == is_recipe
        assert bool(node.node_tree.get("mtlx_definition")) != is_recipe


def test_multi_output_separate_is_one_native_node():
    doc = Doc()
    outs = doc.node("separate3", {"outr": "float", "outg": "float", "outb": "float"},
                    {"in": ("color3", (0.25, 0.5, 0.75))})
    _, result = _import(doc)
    assert _node_of(result).bl_idname == "ShaderNodeSeparateXYZ"
    for gname, want in zip(outs, (0.25, 0.5, 0.75), strict=True):
        assert render_output(result, "G", gname, SIZE).pixel(0, 0)[0] == pytest.approx(want, abs=TOL)


def test_four_channel_merges_map_with_their_alpha():
    """over needs alpha: it travels on the companion socket ``out.w`` (families/channel4.py)."""
    doc = Doc()
    doc.node("over", {"out": "color4"}, {"fg": ("color4", (0.1, 0.2, 0.3, 0.5))})
    report, result = _import(doc)
    assert not report.unsupported
    gname = doc.outputs[0][0]
    want = _evaluate(doc.text(), f"G/{gname}").value
    assert render_output(result, "G", f"{gname}.w", SIZE).pixel(0, 0)[0] == pytest.approx(want[3], abs=TOL)


def test_vector2_results_keep_z_zero():
    doc = Doc()
    doc.node("combine2", {"out": "vector2"}, {"in1": ("float", 0.3), "in2": ("float", -0.7)})
    doc.node("constant", {"out": "vector2"}, {"value": ("vector2", (0.4, 0.6))})
    doc.node("convert", {"out": "vector2"}, {"in": ("color4", (0.4, 0.6, 0.8, 0.5))})
    _, result = _import(doc)
    for gname, _ in doc.outputs:
        assert render_output(result, "G", gname, SIZE).pixel(0, 0)[2] == 0.0, gname


# -- edge cases of the hand-built recipes ----------------------------------------------------------------------------
def test_hsvtorgb_wraps_hue_and_treats_tiny_saturation_as_grey():
    doc = Doc()
    for hsv in [(1.5, 0.5, 0.8), (-0.2, 0.5, 0.8), (-1.75, 0.9, 0.6), (3.0, 0.5, 0.7), (0.999, 0.5, 0.7),
                (0.3, 0.00005, 0.8), (0.3, 0.0001, 0.8), (0.3, -0.5, 0.8), (0.3, 1.5, 0.8), (0.3, 0.0, 0.8),
                (0.5, 0.7, -0.4), (1 / 6, 1.0, 1.0), (5 / 6, 0.4, 2.0), (0.0, 0.5, 0.5), (1.0, 0.5, 0.5)]:
        doc.node("hsvtorgb", {"out": "color3"}, {"in": doc.color(hsv)})
    assert check(doc) == []


def test_rgbtohsv_matches_on_negative_and_grey_channels():
    doc = Doc()
    for rgb in [(0.2, 0.5, 0.9), (-0.2, -0.5, -0.1), (1.5, -0.3, 0.2), (0.0, 0.0, 0.0), (-0.5, 0.3, 0.1),
                (0.4, 0.4, 0.4), (-0.4, -0.4, -0.4), (0.9, 0.1, 0.5), (0.1, 0.9, 0.5), (0.5, 0.1, 0.9),
                (0.3, 0.3, -0.2), (2.0, 1.0, 1.0), (0.0, 0.5, 0.0)]:
        doc.node("rgbtohsv", {"out": "color3"}, {"in": doc.color(rgb)})
    assert check(doc) == []


def test_smoothstep_edge_rule_for_degenerate_and_inverted_edges():
    doc = Doc()
    for x, lo, hi in [(0.5, 0.5, 0.5), (0.49, 0.5, 0.5), (0.7, 0.5, 0.5), (0.3, 0.8, 0.2), (0.1, 0.8, 0.2),
                      (0.2, 0.8, 0.2), (0.9, 0.8, 0.2), (0.2, 0.2, 0.8), (0.8, 0.2, 0.8), (0.35, 0.2, 0.8),
                      (-5.0, 0.2, 0.8), (5.0, 0.2, 0.8)]:
        doc.node("smoothstep", {"out": "float"}, {"in": ("float", x), "low": ("float", lo), "high": ("float", hi)})
    assert check(doc) == []


@pytest.mark.parametrize("otype", ["float", "color3"])
def test_burn_and_dodge_guards(otype):
    doc = Doc()
    n = SIZES[otype]

    def port(*xs):
        return doc.color(xs) if n == 3 else ("float", xs[0])

    for fg, bg, m in [(0.0, 0.4, 1.0), (1e-9, 0.4, 0.7), (-1e-9, 0.4, 0.7), (1.0, 0.4, 0.7), (1.0 + 1e-7, 0.4, 0.5),
                      (0.5, 0.4, 0.0), (0.5, 0.4, 1.3), (-0.6, 0.4, 0.7), (1.6, -0.4, 0.7), (2e-8, 0.4, 0.7)]:
        for category in ("burn", "dodge"):
            doc.node(category, {"out": otype},
                     {"fg": port(fg, 0.5, 1.0), "bg": port(bg, 0.3, -0.2), "mix": ("float", m)})
    assert check(doc) == []


@pytest.mark.parametrize(("src", "channels"), [("vector2", 2), ("vector3", 3), ("color3", 3)])
def test_extract_every_index(src, channels):
    doc = Doc()
    value = (0.25, -0.5, 0.75)[:channels]
    for index in range(channels):
        source = doc.color(value) if src == "color3" else (src, value)
        doc.node("extract", {"out": "float"}, {"in": source, "index": ("integer", index)})
    assert check(doc) == []


def test_compositing_blends_with_factor_outside_0_1_and_overlay_branches():
    doc = Doc()
    for category in ("plus", "minus", "difference", "screen", "overlay", "inside", "outside"):
        for m in (-0.3, 0.0, 0.6, 1.0, 1.4):
            ins = {"fg": doc.color((0.2, 0.7, -0.3)), "bg": doc.color((0.3, 0.6, 0.9)), "mix": ("float", m)}
            if category in ("inside", "outside"):
                ins = {"in": doc.color((0.2, 0.7, -0.3)), "mask": ("float", m)}
            doc.node(category, {"out": "color3"}, ins)
    assert check(doc) == []


def _spread(x: float, n: int):
    return x if n == 1 else (x, x * 0.5, x + 0.1)[:n]


def test_remap_float_bounds_and_inverted_ranges():
    doc = Doc()
    for otype, bound in [("float", "float"), ("color3", "float"), ("color3", "color3"), ("vector2", "float"),
                         ("vector3", "vector3")]:
        n = SIZES[otype]
        val = 0.35 if n == 1 else (0.35, -0.2, 1.4)[:n]
        for lo, hi, olo, ohi in [(0.9, 0.1, 0.0, 1.0), (0.2, 0.6, 1.0, -1.0), (-1.0, 3.0, 0.5, 0.25)]:
            bounds = {name: (bound, _spread(x, SIZES[bound]))
                      for name, x in (("inlow", lo), ("inhigh", hi), ("outlow", olo), ("outhigh", ohi))}
            doc.node("remap", {"out": otype}, {"in": (otype, val), **bounds})
    assert check(doc) == []


def test_constant_of_every_socket_type():
    doc = Doc()
    for mtype, value in [("float", -2.75), ("color3", (1.5, -0.25, 0.125)), ("vector2", (3.5, -4.0)),
                         ("vector3", (-1.0, 2.0, 1e-3)), ("integer", 7), ("boolean", True)]:
        doc.node("constant", {"out": mtype}, {"value": (mtype, value)})
    assert check(doc) == []


def test_constant_value_can_be_driven_by_a_link():
    """A constant whose value comes from the graph interface (as NG_blur_* do): the value must be a socket."""
    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            '    <input name="c" type="color3" value="0.2, 0.4, 0.6" />\n'
            '    <constant name="k" type="color3"><input name="value" type="color3" interfacename="c" /></constant>\n'
            '    <output name="out" type="color3" nodename="k" />\n  </nodegraph>\n</materialx>\n')
    report, result = import_text(text)
    assert result is not None, report.errors
    assert render_output(result, "G", "out", SIZE).pixel(0, 0)[:3] == pytest.approx((0.2, 0.4, 0.6), abs=TOL)


# -- frame and time: live through drivers --------------------------------------------------------------------------
def _render_at(result, frame: int, fps: int = 24, fps_base: float = 1.0) -> float:
    import bpy

    for scene in bpy.data.scenes:  # the render scene and the active one agree, as in a real render
        scene.frame_set(frame)
        scene.render.fps, scene.render.fps_base = fps, fps_base
    return render_output(result, "G", "n0_out", SIZE).pixel(0, 0)[0]


def test_frame_follows_the_scene_frame():
    doc = Doc()
    doc.node("frame", {"out": "float"}, {})
    _, result = _import(doc)
    node = _node_of(result)
    assert node.bl_idname == "ShaderNodeValue"
    assert result.groups["G"].animation_data.drivers[0].driver.expression == "frame"
    assert _render_at(result, 7) == pytest.approx(7.0)
    assert _render_at(result, 12) == pytest.approx(12.0)


def test_time_is_frame_over_scene_fps():
    doc = Doc()
    doc.node("time", {"out": "float"}, {"fps": ("float", 24.0)})
    _, result = _import(doc)
    assert _render_at(result, 12) == pytest.approx(0.5)
    assert _render_at(result, 45, fps=30) == pytest.approx(1.5)
    assert _render_at(result, 30, fps=30, fps_base=1.001) == pytest.approx(30 * 1.001 / 30)
