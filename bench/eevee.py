"""Eevee against Cycles and the core's evaluation, on mosaics of imported graphs.

    .venv/bin/python bench/eevee.py --out DIR [--subset] [--tiles 6] [--tile-px 4] [--only ND_a,ND_b]
                                    [--isolate SECONDS]

Eevee compiles one GLSL shader per material, and on a machine without a GPU (Mesa's software OpenGL) a compile
costs about a minute. So the nodedefs are rendered as mosaics: one material holds up to tiles x tiles imported
graphs, each shown in its own tile of the measuring plane's UV window (the tile index, from the UV, selects the
graph through a chain of Mix nodes whose factor is exactly 0 or 1, so the selected value passes through
unchanged). Every pixel of a tile shows its graph's value at that pixel's UV, which is what the core evaluates.

The scene is the fidelity bench's instrument (fidelity_lib.Instrument: the UV plane, Emission, Standard view,
32-bit EXR). For Eevee the same scene is rendered with one TAA sample, no film filter, no shadows or
raytracing: an emission-only material has nothing else to compute. Eevee's film stores half floats, so the
comparison tolerance is 1e-3 (relative to the value above 1).

Which graphs: every value-typed library nodedef whose import has no placeholder (one-node documents from
fidelity.nodedef_document), then every value output of the nested samples' top-level nodegraphs. ``--subset``
takes the samples plus one or two nodedefs of a dozen families, for the CI test. The core evaluates image
lookups too (mtlx_core/image_eval.py), so the image sample and the image nodedefs get an ``eevee_vs_eval``; why
Eevee's Linear image filtering differs here is in fidelity/known_differences.md §5. The samples are imported a
second time with ``image_filtering="exact"`` (the recipe that filters in nodes, table/image_exact.py) and shown
in the same mosaics, so both imports are measured from the one shader compile: ``samples_exact``; so are the
nodedefs whose import holds an image node: ``nodedefs_exact``.

``--isolate SECONDS`` renders every mosaic in its own process and splits one that overruns (bench/eevee_isolate.py),
for the full library, where Mesa's compiler stalls on a few shaders.

DIR/report.json::

    {"nodedefs": {ND: {"eevee_vs_cycles", "eevee_vs_eval", "cycles_vs_eval", "agrees"}},
     "samples": {"file:graph/output": {... same keys ...}},
     "samples_exact": {"file:graph/output": {... same keys, imported with image_filtering="exact" ...}},
     "nodedefs_exact": {ND: {... the nodedefs with an image node, imported with image_filtering="exact" ...}},
     "summary": {"compared", "agree", "materials", "seconds", "eevee_seconds", "cycles_seconds", ...}}

DIR/contact_sheet.png shows, per mosaic, Eevee | Cycles | |difference| x 100.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eevee_report import TOLERANCE, contact_sheet, write_report
from fidelity_lib import CHANNELS, ROOT, Instrument, captured_fd, display, load_bridge

from fidelity import document_targets, nodedef_document, value_nodedefs

SIGN = "mx_eevee_sign"
# Families for --subset: the first nodedefs of these categories whose import maps natively.
SUBSET = ("ND_add_float", "ND_multiply_color3", "ND_mix_color3", "ND_clamp_vector3", "ND_smoothstep_float",
          "ND_remap_color3", "ND_hsvtorgb_color3", "ND_luminance_color3", "ND_ramplr_color3", "ND_texcoord_vector2",
          "ND_position_vector3", "ND_normal_vector3", "ND_sin_float", "ND_power_color3", "ND_dotproduct_vector3",
          "ND_ifgreater_float", "ND_contrast_color3", "ND_noise3d_float", "ND_place2d_vector2",
          "ND_checkerboard_color3")
SAMPLES = ROOT / "samples"
# What one mosaic's shader may hold. Mesa's software GLSL compile grows much faster than the shader: three mosaics
# of 64 simple graphs compiled in about 10 s each, but one holding the 22 fractal2d/3d nodedefs (about 60 Noise
# Texture nodes) didn't finish in 105 minutes, while a mosaic of 4 of them took 8 s. So a mosaic closes at 64
# graphs or at this cost: one per node, PROCEDURAL_COST per procedural texture node, groups counted inside.
MOSAIC_BUDGET = 1500
PROCEDURAL_COST = 100
_PROCEDURAL = frozenset({"ShaderNodeTexNoise", "ShaderNodeTexVoronoi", "ShaderNodeTexWhiteNoise",
                         "ShaderNodeTexWave", "ShaderNodeTexMagic", "ShaderNodeTexGabor"})


@dataclass
class Case:
    key: str
    group: object
    output: str
    type: str
    evaluate: object  # (u, v) -> tuple of floats, or raises MtlxError
    kind: str = "nodedefs"  # or "samples", "samples_exact", "nodedefs_exact": the report section
    images: bool = False  # the import holds an image node
    eval_error: str = ""
    result: dict = field(default_factory=dict)


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """Max over pixels/channels of |a - b| / max(1, |b|): absolute below 1, relative above."""
    if a.size == 0:
        return 0.0
    diff = np.abs(a - b) / np.maximum(1.0, np.abs(b))
    diff = np.where(np.isnan(a) & np.isnan(b), 0.0, diff)
    return float(np.nan_to_num(diff, nan=np.inf).max())


class Mosaic:
    """One material showing many group outputs, each in a tile of the UV window [0.25, 0.75]^2."""

    def __init__(self, inst: Instrument, tiles: int):
        self.inst, self.tiles = inst, tiles

    def tile_of_pixel(self, x: int, y: int) -> int:
        per = self.inst.size // self.tiles
        return (y // per) * self.tiles + (x // per)

    def material(self, cases: list[Case]):
        import bpy
        from mtlx_bridge.addon.imp.sockets import by_identifier
        from mtlx_bridge.addon.tools.render import emission_material

        mat, emission = emission_material(f"mx_eevee_mosaic_{len(bpy.data.materials)}")
        tree = mat.node_tree
        nodes, links = tree.nodes, tree.links
        uv = nodes.new("ShaderNodeUVMap")
        split = nodes.new("ShaderNodeSeparateXYZ")
        links.new(uv.outputs["UV"], split.inputs["Vector"])

        def cell(axis: str):
            # floor((axis - 0.25) * 2 * tiles): the tile column or row; pixel centres never sit on an edge
            scaled = nodes.new("ShaderNodeMath")
            scaled.operation = "MULTIPLY_ADD"
            scaled.inputs[1].default_value = 2.0 * self.tiles
            scaled.inputs[2].default_value = -0.5 * self.tiles
            links.new(split.outputs[axis], scaled.inputs[0])
            floor = nodes.new("ShaderNodeMath")
            floor.operation = "FLOOR"
            links.new(scaled.outputs[0], floor.inputs[0])
            return floor.outputs[0]

        index = nodes.new("ShaderNodeMath")
        index.operation = "MULTIPLY_ADD"
        index.inputs[1].default_value = float(self.tiles)
        links.new(cell("Y"), index.inputs[0])
        links.new(cell("X"), index.inputs[2])
        current = None
        for i, case in enumerate(cases):
            node = nodes.new("ShaderNodeGroup")
            node.node_tree = case.group
            socket = next(s for s in node.outputs if s.name == case.output)
            select = nodes.new("ShaderNodeMath")
            select.operation = "COMPARE"
            select.inputs[1].default_value = float(i)
            select.inputs[2].default_value = 0.5
            links.new(index.outputs[0], select.inputs[0])
            mix = nodes.new("ShaderNodeMix")
            mix.data_type = "VECTOR"
            mix.clamp_factor = False
            ins, outs = by_identifier(mix.inputs), by_identifier(mix.outputs)
            links.new(select.outputs[0], ins["Factor_Float"])
            if current is not None:
                links.new(current, ins["A_Vector"])
            else:
                ins["A_Vector"].default_value = (0.0, 0.0, 0.0)
            links.new(socket, ins["B_Vector"])
            current = outs["Result_Vector"]
        # Eevee shows no negative emission (measured: -0.3 reads 0). A sign factor, a uniform that Eevee can change
        # without compiling the shader again, lets a second render show the negative values as positive ones.
        sign = nodes.new("ShaderNodeVectorMath")
        sign.operation = "SCALE"
        sign.name = SIGN
        links.new(current, sign.inputs[0])
        sign.inputs["Scale"].default_value = 1.0
        links.new(sign.outputs["Vector"], emission.inputs["Color"])
        return mat


def set_sign(material, sign: float) -> None:
    material.node_tree.nodes[SIGN].inputs["Scale"].default_value = sign


def eevee_signed(inst: Instrument, material, path: Path) -> np.ndarray:
    """Eevee's render of a mosaic, negative values included: rendered with the sign factor at +1 and at -1."""
    positive = eevee_render(inst, material, path)
    set_sign(material, -1.0)
    try:
        negative = eevee_render(inst, material, path)
    finally:
        set_sign(material, 1.0)
    return np.where(positive > 0.0, positive, -negative)


def eevee_render(inst: Instrument, material, path: Path) -> np.ndarray:
    """Render the instrument's plane with Eevee (same scene, camera and film as Cycles)."""
    from mtlx_bridge.addon.blender import compat

    inst._ensure("PLANE", material)
    scene = inst.scene
    previous = scene.render.engine
    scene.render.engine = compat.eevee_engine()
    eevee = scene.eevee
    for name, value in (("taa_render_samples", 1), ("use_shadows", False), ("use_raytracing", False),
                        ("use_gtao", False), ("use_bloom", False)):
        if hasattr(eevee, name):
            setattr(eevee, name, value)
    scene.render.filter_size = 0.0  # no film filter: each pixel is its centre's value
    scene.view_settings.view_transform = "Standard"
    scene.render.filepath = str(path)
    try:
        with captured_fd(1), captured_fd(2):  # Mesa's EGL lines and Blender's "Saved:" line
            import bpy

            bpy.ops.render.render(write_still=True, scene=scene.name)
        image = bpy.data.images.load(str(path), check_existing=False)
        pixels = np.array(image.pixels[:], dtype=np.float64).reshape(image.size[1], image.size[0], 4)
        bpy.data.images.remove(image)
    finally:
        scene.render.engine = previous
    return pixels


def nodedef_cases(lib, only: list[str], subset: bool, work: Path,
                  image_filtering: str = "blender") -> tuple[list[Case], dict]:
    """Import each candidate nodedef's one-node document; the cases that imported natively, and why others not.
    ``images``: the import has an image node (which image_filtering="exact" may filter in nodes)."""
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_file

    skipped: dict[str, str] = {}
    names = only or (list(SUBSET) if subset else [nd.name for nd in value_nodedefs(lib)])
    cases: list[Case] = []
    for name in names:
        nd = lib.nodedefs.get(name)
        if nd is None:
            skipped[name] = "not in this library"
            continue
        text, outputs, _ = nodedef_document(nd, seed=0)
        path = work / f"{name}.mtlx"
        path.write_text(text)
        with captured_fd(1), captured_fd(2):
            report, result = import_materialx(str(path), ImportOptions(image_filtering=image_filtering))
        if result is None or report.unsupported:
            skipped[name] = ("placeholder: " + ", ".join(sorted({u["category"] for u in report.unsupported}))
                             if result is not None else "import failed: " + "; ".join(report.errors))
            continue
        evaluator = Evaluator(read_file(path), lib)
        for opath, otype in outputs:
            group = result.groups.get(opath.rsplit("/", 1)[0])
            key = name if len(outputs) == 1 else f"{name}:{opath.rsplit('/', 1)[1]}"
            cases.append(Case(key, group, opath.rsplit("/", 1)[1], otype,
                              lambda uv, e=evaluator, p=opath: e.evaluate_path(p, at=uv).value,
                              images=any(line.startswith("image filtering:") for line in report.info)))
    return cases, skipped


def sample_cases(lib, image_filtering: str = "blender") -> list[Case]:
    from mtlx_bridge.addon.context import ImportOptions
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_file

    cases: list[Case] = []
    for path in sorted(SAMPLES.glob("*.mtlx")):
        outputs, _materials, _why = document_targets(path)
        if not outputs:
            continue
        with captured_fd(1), captured_fd(2):
            _report, result = import_materialx(str(path), ImportOptions(image_filtering=image_filtering))
        evaluator = Evaluator(read_file(path), lib)
        for opath, otype in outputs:
            group = result.groups.get(opath.rsplit("/", 1)[0]) if result is not None else None
            if group is not None:
                cases.append(Case(f"{path.name}:{opath}", group, opath.rsplit("/", 1)[1], otype,
                                  lambda uv, e=evaluator, p=opath: e.evaluate_path(p, at=uv).value))
    return cases


def expected(case: Case, inst: Instrument, pixels: list[tuple[int, int]]) -> np.ndarray | None:
    """The core's value at each pixel, spread over three channels as the Emission link carries it."""
    from mtlx_bridge.mtlx_core.errors import MtlxError

    out = np.zeros((len(pixels), 3))
    try:
        for row, (x, y) in enumerate(pixels):
            value = case.evaluate(inst.uv_of_pixel(x, y))
            values = [value] if CHANNELS[case.type] == 1 else list(value)
            out[row] = values * 3 if len(values) == 1 else [*values, 0.0][:3]
    except MtlxError as exc:
        case.eval_error = str(exc)
        return None
    return out


def measure(cases: list[Case], inst: Instrument, tiles: int, work: Path, timing: dict) -> list[np.ndarray]:
    """Render the cases mosaic by mosaic in both engines and fill each case's result; the sheet rows."""
    return [measure_mosaic(chunk, start, inst, tiles, work, timing) for start, chunk in mosaics(cases, tiles * tiles)]


def measure_mosaic(chunk: list[Case], start: int, inst: Instrument, tiles: int, work: Path,
                   timing: dict) -> np.ndarray:
    """One mosaic of ``chunk`` rendered in both engines; fills each case's result and returns its sheet row."""
    mosaic = Mosaic(inst, tiles)
    mat = mosaic.material(chunk)
    t0 = time.perf_counter()
    cycles = inst.render(mat)[..., :3]
    t1 = time.perf_counter()
    eevee = eevee_signed(inst, mat, work / f"eevee_{start}.exr")[..., :3]
    t2 = time.perf_counter()
    timing["cycles_seconds"] += t1 - t0
    timing["eevee_seconds"] += t2 - t1
    timing["materials"] += 1
    for i, case in enumerate(chunk):
        pixels = [(x, y) for y in range(inst.size) for x in range(inst.size) if mosaic.tile_of_pixel(x, y) == i]
        ev = np.array([eevee[y, x] for x, y in pixels])
        cy = np.array([cycles[y, x] for x, y in pixels])
        want = expected(case, inst, pixels)
        case.result = {
            "type": case.type,
            "eevee_vs_cycles": relative_error(ev, cy),
            "eevee_vs_eval": relative_error(ev, want) if want is not None else None,
            "cycles_vs_eval": relative_error(cy, want) if want is not None else None,
        }
        if case.eval_error:
            case.result["note"] = "core can't evaluate: " + case.eval_error[:200]
        case.result["agrees"] = case.result["eevee_vs_cycles"] <= TOLERANCE
    diff = np.clip(np.abs(eevee - cycles) * 100.0, 0.0, 1.0)
    bpy_remove(mat)
    return np.concatenate([display(eevee), display(cycles), diff], axis=1)[::-1]


def shader_cost(tree, memo: dict[str, int] | None = None) -> int:
    """What a node tree adds to a mosaic's shader (see MOSAIC_BUDGET); each group's tree counted per use."""
    memo = {} if memo is None else memo
    if tree.name not in memo:
        memo[tree.name] = sum(shader_cost(n.node_tree, memo) if n.bl_idname == "ShaderNodeGroup" and n.node_tree
                              else PROCEDURAL_COST if n.bl_idname in _PROCEDURAL else 1 for n in tree.nodes)
    return memo[tree.name]


def mosaics(cases: list[Case], most: int) -> list[tuple[int, list[Case]]]:
    """The cases in mosaics of at most ``most`` graphs and MOSAIC_BUDGET cost each (a costlier graph alone);
    (index of the first case, cases) per mosaic."""
    out: list[tuple[int, list[Case]]] = []
    memo: dict[str, int] = {}
    chunk: list[Case] = []
    first = spent = 0
    for i, case in enumerate(cases):
        cost = shader_cost(case.group, memo)
        if chunk and (len(chunk) == most or spent + cost > MOSAIC_BUDGET):
            out.append((first, chunk))
            chunk, spent = [], 0
        if not chunk:
            first = i
        chunk.append(case)
        spent += cost
    if chunk:
        out.append((first, chunk))
    return out


def bpy_remove(material) -> None:
    import bpy

    bpy.data.materials.remove(material)


KINDS = ("samples", "samples_exact", "nodedefs", "nodedefs_exact")


def collect(lib, wanted: list[tuple[str, str]] | None, only: list[str], subset: bool,
            work: Path) -> tuple[dict[str, list[Case]], dict]:
    """The cases of each report section, imported into this Blender session, and the nodedefs not compared.
    With ``wanted`` ((kind, key) pairs, a worker's share), only the sections and nodedefs it names."""
    kinds = {kind for kind, _ in wanted} if wanted is not None else set(KINDS)

    def named(kind: str) -> list[str]:
        return sorted({key.split(":")[0] for k, key in wanted if k == kind})

    if wanted is not None:
        only = named("nodedefs")
    found: dict[str, list[Case]] = {kind: [] for kind in KINDS}
    if "samples" in kinds:
        found["samples"] = sample_cases(lib)
    if "samples_exact" in kinds:
        found["samples_exact"] = sample_cases(lib, "exact")
    skipped: dict = {}
    if "nodedefs" in kinds and (only or wanted is None):
        found["nodedefs"], skipped = nodedef_cases(lib, only, subset, work)
    # The nodedefs with an image node once more with image_filtering="exact", as the samples are.
    imaged = named("nodedefs_exact") if wanted is not None else sorted(
        {c.key.split(":")[0] for c in found["nodedefs"] if c.images})
    if imaged:
        found["nodedefs_exact"], _ = nodedef_cases(lib, imaged, False, work, "exact")
    for kind, cases in found.items():
        for case in cases:
            case.kind = kind
    return found, skipped


def run(out: Path, subset: bool, tiles: int, tile_px: int, only: list[str], isolate: float = 0.0) -> dict:
    """Measure and write DIR/report.json; with ``isolate`` seconds, each mosaic renders in its own process
    under that limit (bench/eevee_isolate.py) and the report is rewritten after every mosaic."""
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="mtlx_eevee_"))
    load_bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    found, skipped = collect(load_library(), None, only, subset, work)
    everything = [case for kind in KINDS for case in found[kind]]
    timing = {"cycles_seconds": 0.0, "eevee_seconds": 0.0, "materials": 0}

    def report(partial: bool) -> dict:
        return write_report(out, found, skipped, timing, time.perf_counter() - start, tiles, tile_px, partial)

    if isolate:
        from eevee_isolate import measure_isolated

        sheet = measure_isolated(everything, mosaics(everything, tiles * tiles), tiles, tile_px, work, timing,
                                 isolate, lambda: report(True))
    else:
        sheet = measure(everything, Instrument(size=tiles * tile_px, scratch=work / "exr"), tiles, work, timing)
    contact_sheet(sheet, out / "contact_sheet.png")
    return report(False)


def worker(spec: Path) -> int:
    """One mosaic in this process, for eevee_isolate.run_worker."""
    from eevee_isolate import worker as run_share

    load_bridge()
    from mtlx_bridge.mtlx_core.library import load_library

    lib = load_library()

    def share(wanted, work):
        found, _ = collect(lib, wanted, [], False, work)
        return [case for kind in KINDS for case in found[kind]]

    return run_share(spec, share, measure_mosaic, lambda size, scratch: Instrument(size=size, scratch=scratch))


def _fmt(value: float | None) -> str:
    return "not evaluated" if value is None else f"{value:.3g}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--subset", action="store_true", help="the samples and a dozen families (the CI test)")
    parser.add_argument("--tiles", type=int, default=6, help="tiles per side of a mosaic (default 6: 36 graphs)")
    parser.add_argument("--tile-px", type=int, default=4, help="pixels per tile side (default 4)")
    parser.add_argument("--only", default="", help="comma-separated nodedef names")
    parser.add_argument("--isolate", type=float, default=0.0, metavar="SECONDS",
                        help="render each mosaic in its own process, killed and split after SECONDS")
    if argv is None and sys.argv[1:2] == ["--worker"]:
        return worker(Path(sys.argv[2]))
    args = parser.parse_args(argv)
    report = run(args.out, args.subset, args.tiles, args.tile_px, [n for n in args.only.split(",") if n],
                 args.isolate)
    s = report["summary"]
    print(f"eevee: {s['agree']}/{s['compared']} nodedefs within {TOLERANCE} of Cycles ({s['not_rendered']} not "
          f"rendered, {s['timeouts']} mosaics over the limit); samples within eval: "
          f"{s['samples_within_eval']}/{s['samples']} (Cycles {s['samples_cycles_within_eval']}/{s['samples']}), "
          f"with exact image filtering {s['samples_exact_within_eval']}/{s['samples']} "
          f"(Cycles {s['samples_exact_cycles_within_eval']}/{s['samples']}); nodedefs with an image node imported "
          f"with exact image filtering: {s['nodedefs_exact_agree']}/{s['nodedefs_exact']} within {TOLERANCE} of "
          f"Cycles; "
          f"{s['materials']} mosaics, Eevee {s['eevee_seconds']} s, "
          f"Cycles {s['cycles_seconds']} s, total {s['seconds']} s")
    for key, value in report["samples_exact"].items():
        print(f"  {key}: Eevee vs eval {_fmt(report['samples'].get(key, {}).get('eevee_vs_eval'))} (blender "
              f"filtering), {_fmt(value['eevee_vs_eval'])} (exact)")
    worst = sorted(((k, v) for k, v in {**report["samples"], **report["nodedefs"]}.items() if not v["agrees"]),
                   key=lambda kv: -(kv[1]["eevee_vs_cycles"] if kv[1]["eevee_vs_cycles"] is not None else np.inf))
    for key, value in worst[:20]:
        if value["eevee_vs_cycles"] is None:
            print(f"  {key}: not rendered: {value['note']}")
            continue
        print(f"  {key}: eevee_vs_cycles {value['eevee_vs_cycles']:.3g}, eevee_vs_eval {value['eevee_vs_eval']}, "
              f"cycles_vs_eval {value['cycles_vs_eval']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
