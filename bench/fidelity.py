"""Reference-render fidelity: MaterialX's own OSL in Cycles against our native translation, node by node.

    .venv/bin/python bench/fidelity.py --out DIR [--subset] [--size 8] [--only ND_a,ND_b] [--part P]
                                     [--documents GLOB[,GLOB]] [--reference-library core|pypi]

Three answers for every document, at every pixel of one measuring scene (fidelity_lib.Instrument: the UV plane,
Emission, EXR, no denoising; pixel -> UV by RenderResult.uv_of_pixel):

1. the core evaluator (``Evaluator.evaluate_path(path, at=uv)``);
2. our native Blender translation (``import_materialx``), its group output rendered through Emission;
3. MaterialX's reference: the document flattened by our flattener, loaded by PyMaterialX, its OSL generated from
   the definitions our core loads (Blender's bundled 1.39.3 library), bridged to Cycles (texcoord, tangent and
   bitangent from the UV map, view direction, image orientation, address modes and filtering, unclamped colour
   parameters: see fidelity_lib) and rendered by a Cycles script node (OSL on CPU).

Coverage: every library nodedef whose outputs are all float, color3/4 or vector2/3/4, alone in a one-node
document with seeded non-trivial inputs; when it has no spatial input of its own, its main input is driven by
texcoord (an affine ramp over the inputs' domain), so each of the size x size pixels sees another input value.
Then the nested samples (samples/*.mtlx) and the shared corpus (skipped when absent): every output of a top-level
nodegraph with a value type. Closure nodedefs and materials are rendered on a lit sphere, reference OSL against
our mapping, and get PSNR and mean absolute error only (no pass/fail).

DIR/report.json::

    {"coverage": fraction of value nodedefs whose native render was compared with the reference,
     "nodedefs": {ND: {"exact", "eval_vs_native", "native_vs_osl", "eval_vs_osl", "mean_err", "note", ...}},
     "documents": {"file:graph/output": {... same keys ...}}, "closures": {...}, "instrument": {...},
     "summary": {...}}

Errors are maximum absolute differences over pixels and channels (4th channels only where both answers have
one: Cycles links carry three floats); ``mean_err`` is the mean absolute native-vs-reference difference.
``null`` means not computable, and ``note`` says why. DIR/contact_sheet.png shows reference | ours | difference
(x10) for the 24 worst cases (placeholders, which translate nothing, left out), listed in DIR/contact_sheet.json.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fidelity_inputs import TEXTURE, nodedef_document  # other benches import nodedef_document from here
from fidelity_lib import (  # the folder of this script is put on sys.path first
    CHANNELS,
    ROOT,
    Instrument,
    Reference,
    ReferenceError_,
    display,
    draw_text,
    load_bridge,
    write_png,
)

VALUE_TYPES = frozenset(CHANNELS)
CLOSURE_OUTPUTS = frozenset({"BSDF", "EDF", "surfaceshader"})
TOLERANCE = 1e-3
CORPUS = ROOT.parent / "shared" / "corpus" / "materialx"
SUBSET = (
    "ND_add_color3", "ND_multiply_vector3FA", "ND_mix_color3", "ND_sin_float", "ND_clamp_vector2",
    "ND_ifgreater_float", "ND_place2d_vector2", "ND_ramplr_color3", "ND_ramp4_vector3", "ND_texcoord_vector2",
    "ND_position_vector3", "ND_checkerboard_color3", "ND_hsvtorgb_color3", "ND_luminance_color3",
    "ND_separate3_color3", "ND_smoothstep_float", "ND_image_color3", "ND_noise2d_float", "ND_noise2d_vector3",
    "ND_dotproduct_vector3", "ND_srgb_texture_to_lin_rec709_color3",
)
SUBSET_SAMPLES = ("nested_seed.mtlx", "nested_three_level.mtlx", "nested_material.mtlx")
SUBSET_CLOSURES = ("ND_oren_nayar_diffuse_bsdf",)


# Nodes the reference can't answer in Cycles, measured: the answer would be the instrument's, not MaterialX's.
NO_REFERENCE_IN_CYCLES = {
    "ND_frame_float": "Cycles' OSL has no 'frame' attribute: MaterialX's getattribute(\"frame\") reads 0",
    "ND_time_float": "Cycles' OSL has no 'frame' attribute: MaterialX's frame / fps reads 0",
    "ND_geomcolor_color4": "on a mesh without a colour attribute Cycles' OSL leaves MaterialX's float[4] "
                           "getattribute(\"color\") uninitialised (measured -2.0, then 1.4e5)",
}


def osl_stubs(root: Path) -> dict[str, str]:
    """Nodedefs whose genosl implementation is a placeholder (a constant, or a file marked TODO): no reference."""
    stubs: dict[str, str] = {}
    constant = re.compile(r"^\s*(vector2?|vector4|color4?|float)?\(\s*[-0-9.,\s]*\)\s*$")
    for impl_file in sorted(root.glob("*/genosl/*_genosl_impl.mtlx")):
        # Read with a pattern, not an XML parser: these files hold unescaped '&&' that only MaterialX accepts.
        for tag in re.findall(r"<implementation\b[^>]*>", impl_file.read_text(errors="replace")):
            el = dict(re.findall(r'(\w+)="([^"]*)"', tag))
            if not el.get("nodedef"):
                continue
            code, file = el.get("sourcecode"), el.get("file")
            if code is not None and constant.match(code):
                stubs[el.get("nodedef")] = f"MaterialX's genosl implementation is the constant {code}"
            elif file and "TODO" in (impl_file.parent / file).read_text(errors="replace"):
                stubs[el.get("nodedef")] = f"MaterialX's genosl {file} is a TODO placeholder"
    return stubs


# -- exactness ---------------------------------------------------------------------------------------------------
def exactness(nd, lib, memo: dict) -> tuple[bool, str]:
    """Is our mapping expected to be exact: an exact recipe, or a graph expansion made only of exact nodes."""
    if nd.name in memo:
        return memo[nd.name]
    memo[nd.name] = (False, "definition reaches itself")
    from mtlx_bridge.addon.table.recipe import recipe_for

    recipe = recipe_for(nd)
    if recipe is not None:
        answer = (recipe.exact, recipe.note if not recipe.exact else "exact recipe")
    elif (graph := lib.implementation_graph(nd)) is None:
        answer = (False, "no mapping: becomes a placeholder")
    else:
        answer = (True, "graph expansion of exact nodes")
        for node in graph.nodes():
            inner = lib.match(node)
            ok, why = exactness(inner, lib, memo) if inner is not None else (False, f"'{node.category}' unmatched")
            if not ok:
                answer = (False, f"expands through {inner.name if inner is not None else node.category}: {why}")
                break
    memo[nd.name] = answer
    return answer


# -- measuring ---------------------------------------------------------------------------------------------------
@dataclass
class Answers:
    """One output's three answers as (H, W, C) arrays, or the reason each is missing."""

    type: str
    eval: np.ndarray | None = None
    native: np.ndarray | None = None
    osl: np.ndarray | None = None
    why: dict[str, str] = field(default_factory=dict)


def _max_err(a: np.ndarray | None, b: np.ndarray | None, channels: int) -> tuple[float | None, float | None, str]:
    if a is None or b is None:
        return None, None, ""
    a, b = a[..., :channels], b[..., :channels]
    both_nan = np.isnan(a) & np.isnan(b)
    diff = np.where(both_nan, 0.0, np.abs(a - b))
    bad = ~np.isfinite(diff)
    if bad.any():
        return None, None, f"non-finite in one answer only at {int(bad.sum())} samples"
    return float(diff.max()), float(diff.mean()), ""


def summarise(answers: list[Answers]) -> dict:
    """Errors over all outputs of a case: max of maxima, and why anything is missing."""
    entry: dict = {"eval_vs_native": None, "native_vs_osl": None, "eval_vs_osl": None, "mean_err": None}
    notes: list[str] = []
    for ans in answers:
        size = CHANNELS[ans.type]
        shown = ans.native.shape[-1] if ans.native is not None else 3  # 4 with a companion output
        for key, a, b, ch in (("eval_vs_native", ans.eval, ans.native, min(size, shown)),
                              ("native_vs_osl", ans.native, ans.osl, min(size, shown)),
                              ("eval_vs_osl", ans.eval, ans.osl, size)):
            err, mean, why = _max_err(a, b, ch)
            if why:
                notes.append(f"{key}: {why}")
            if err is not None:
                entry[key] = err if entry[key] is None else max(entry[key], err)
                if key == "native_vs_osl":
                    entry["mean_err"] = mean if entry["mean_err"] is None else max(entry["mean_err"], mean)
        notes += [f"{k}: {v}" for k, v in ans.why.items() if f"{k}: {v}" not in notes]
    if entry["mean_err"] is None:
        means = [_max_err(a.eval, a.native, min(CHANNELS[a.type], 3))[1] for a in answers]
        entry["mean_err"] = max((m for m in means if m is not None), default=None)
    if notes:
        entry["note"] = "; ".join(notes)
    return entry


def core_library_root() -> Path:
    """The standard ``libraries`` folder our core loads (Blender's bundled one when bpy is installed)."""
    from mtlx_bridge.mtlx_core.library import library_files

    stdlib = next(p for p in library_files() if p.name == "stdlib_defs.mtlx")
    return stdlib.parent.parent


class Flat:
    """A flattened document's text, loaded into each reference's PyMaterialX at most once."""

    def __init__(self, text: str, folder: Path):
        self.text, self.folder = text, folder
        self._docs: dict[int, object] = {}

    def load(self, ref: Reference):
        if id(ref) not in self._docs:
            self._docs[id(ref)] = ref.load(self.text, self.folder)
        return self._docs[id(ref)]


class Runner:
    """The three answers for documents, and the lit-sphere comparison, in one Blender session."""

    def __init__(self, size: int, reference_library: str = "core", work: Path | None = None):
        load_bridge()
        from mtlx_bridge.mtlx_core.library import load_library

        self.lib = load_library()
        self.reference_library = reference_library
        # Everything a run writes (documents, shaders, renders) lives in one folder, removed when the run ends.
        self.work = work or Path(tempfile.mkdtemp(prefix="mtlx_fid_"))
        self.work.mkdir(parents=True, exist_ok=True)
        self.inst = Instrument(size=size, scratch=self.work / "exr")
        self.library_root = core_library_root() if reference_library == "core" else None
        self.ref = Reference(self.work / "osl", self.library_root)
        self.alt: Reference | None = None
        self.search: tuple[str, ...] = ()  # folders of the current document's includes (see prepare_document)
        self.tmp = self.work / "doc"
        self.tmp.mkdir()
        self.images: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # case key -> (reference, ours)

    def _import(self, path: Path):
        from mtlx_bridge.addon.context import ImportOptions
        from mtlx_bridge.addon.imp.pipeline import import_materialx

        return import_materialx(str(path), ImportOptions(search_paths=self.search))

    def measure(self, key: str, path: Path, outputs: list[tuple[str, str]]) -> list[Answers]:
        """All three answers for outputs [(graph/output path, type)] of the document at `path`."""
        from mtlx_bridge.mtlx_core.errors import MtlxError
        from mtlx_bridge.mtlx_core.evaluate import Evaluator
        from mtlx_bridge.mtlx_core.flatten import flatten_document
        from mtlx_bridge.mtlx_core.read import read_file
        from mtlx_bridge.mtlx_core.write import to_string

        answers = [Answers(t) for _, t in outputs]
        before = self.inst.snapshot()
        try:
            doc = read_file(path, search_paths=self.search)
        except MtlxError as exc:
            for a in answers:
                a.why["all"] = f"our reader refuses the document: {exc}"
            return answers
        evaluator = Evaluator(doc, self.lib)
        for (opath, _), ans in zip(outputs, answers, strict=True):
            ans.eval = self._evaluate(evaluator, opath, ans)
        report, result = self._import(path)
        for (opath, _), ans in zip(outputs, answers, strict=True):
            group = result.groups.get(opath.rsplit("/", 1)[0]) if result is not None else None
            if group is None:
                ans.why["native"] = "import failed: " + "; ".join(report.errors)[:300] if result is None else \
                    "no node group for the graph"
                continue
            try:
                mat = self.inst.native_material(group, opath.rsplit("/", 1)[1])
            except ValueError as exc:
                ans.why["native"] = str(exc)
                continue
            ans.native = self.inst.render(mat)[..., :3]
            fourth = f"{opath.rsplit('/', 1)[1]}.w"  # the 4th channel's companion output (addon/imp/channels.py)
            if CHANNELS[ans.type] == 4 and any(s.name == fourth for s in group.interface.items_tree
                                               if s.item_type == "SOCKET" and s.in_out == "OUTPUT"):
                alpha = self.inst.render(self.inst.native_material(group, fourth))[..., :1]
                ans.native = np.concatenate([ans.native, alpha], axis=-1)
        try:
            flat = Flat(to_string(flatten_document(doc, self.lib, expand_definitions=False)), path.parent)
        except MtlxError as exc:
            flat = None
            for a in answers:
                a.why["osl"] = f"our flattener fails: {exc}"
        for (opath, otype), ans in zip(outputs, answers, strict=True):
            if flat is not None:
                ans.osl = self._reference(flat, opath, otype, ans)
        self.inst.release(before)
        if answers and answers[0].osl is not None and answers[0].native is not None:
            self.images[key] = (answers[0].osl[..., :3], answers[0].native[..., :3])
        return answers

    def _evaluate(self, evaluator, opath: str, ans: Answers) -> np.ndarray | None:
        from mtlx_bridge.mtlx_core.errors import MtlxError

        size = CHANNELS[ans.type]
        grid = np.zeros((self.inst.size, self.inst.size, size))
        try:
            for x, y, u, v in self.inst.pixels_uv():
                value = evaluator.evaluate_path(opath, at=(u, v)).value
                grid[y, x] = value if size > 1 else [value]
        except MtlxError as exc:
            ans.why["eval"] = exc.message if hasattr(exc, "message") else str(exc)
            return None
        return grid

    def second_opinion(self, path: Path, answers: list[Answers], outputs: list[tuple[str, str]]) -> dict:
        """The same comparison against MaterialX 1.39.5's own definitions (PyPI), for a case that disagrees
        with the core's library: tells a bug of Blender's bundled library from one of ours."""
        from mtlx_bridge.mtlx_core.errors import MtlxError
        from mtlx_bridge.mtlx_core.flatten import flatten_document
        from mtlx_bridge.mtlx_core.read import read_file
        from mtlx_bridge.mtlx_core.write import to_string

        before = self.inst.snapshot()
        alt = [Answers(a.type, a.eval, a.native) for a in answers]
        try:
            flat = Flat(to_string(flatten_document(read_file(path, search_paths=self.search), self.lib,
                                                   expand_definitions=False)), path.parent)
            for (opath, otype), ans in zip(outputs, alt, strict=True):
                ans.osl = self._reference(flat, opath, otype, ans, pypi=True)
        except MtlxError as exc:
            return {"note": str(exc)}
        finally:
            self.inst.release(before)
        entry = summarise(alt)
        return {k: entry[k] for k in ("native_vs_osl", "eval_vs_osl", "note") if k in entry}

    def _pypi(self) -> Reference:
        if self.alt is None:
            self.alt = Reference(self.work / "osl_pypi", None)
        return self.alt

    def _oso(self, flat: Flat, element: str, why: dict, pypi: bool = False) -> Path:
        """Compile the reference for one element. With the core's (1.39.3) library some implementations are
        C++ classes of 1.39.3's generator that the 1.39.5 generator lacks ("Failed to get source code"): those
        fall back to 1.39.5's definitions, and ``why`` says so."""
        refs = [self._pypi()] if pypi or self.library_root is None else [self.ref, self._pypi()]
        for i, ref in enumerate(refs):
            try:
                oso = ref.oso(ref.source(flat.load(ref), element))
            except ReferenceError_ as exc:
                if i + 1 < len(refs) and "Failed to get source code" in str(exc):
                    continue
                raise
            if i > 0:
                why["osl_library"] = ("reference from MaterialX 1.39.5's definitions: the core's 1.39.3 library "
                                      "implements this node in C++ that the 1.39.5 generator lacks")
            return oso
        raise AssertionError("unreachable")

    def _reference(self, flat: Flat, opath: str, otype: str, ans: Answers, pypi: bool = False
                   ) -> np.ndarray | None:
        try:
            oso = self._oso(flat, opath, ans.why, pypi)
            rgb = self.inst.render(self.inst.osl_material(oso), osl=True)[..., :3]
            if CHANNELS[otype] == 4:
                alpha = self.inst.render(self.inst.osl_material(oso, alpha=True), osl=True)[..., :1]
                rgb = np.concatenate([rgb, alpha], axis=-1)
        except ReferenceError_ as exc:
            ans.why["osl"] = str(exc)
            return None
        return rgb

    # -- closures: a lit sphere, reference OSL against our mapping --------------------------------------------
    def sphere(self, key: str, path: Path, material: str) -> dict:
        from mtlx_bridge.mtlx_core.errors import MtlxError
        from mtlx_bridge.mtlx_core.flatten import flatten_document
        from mtlx_bridge.mtlx_core.read import read_file
        from mtlx_bridge.mtlx_core.write import to_string

        before = self.inst.snapshot()
        entry: dict = {"psnr": None, "mae": None}
        try:
            report, result = self._import(path)
            mat = result.materials.get(f"material:{material}") if result is not None else None
            if mat is None:
                raise ReferenceError_("our import made no material: " + "; ".join(report.errors)[:300])
            ours = self.inst.render(mat, shape="SPHERE")[..., :3]
            flat = Flat(to_string(flatten_document(read_file(path, search_paths=self.search), self.lib,
                                                   expand_definitions=False)), path.parent)
            why: dict = {}
            oso = self._oso(flat, material, why)
            entry.update(why)
            theirs = self.inst.render(self.inst.osl_material(oso, closure=True), shape="SPHERE", osl=True)[..., :3]
            unsupported = sorted(set(re.findall(r"Closure '(\w+)' is not supported", self.inst.last_log)))
            if unsupported:
                entry["note"] = f"Cycles' OSL can't render {', '.join(unsupported)}: the reference lacks it"
        except (ReferenceError_, MtlxError) as exc:
            entry["note"] = str(exc)
            self.inst.release(before)
            return entry
        self.inst.release(before)
        # Peak: the reference's brightest value, at least 1 (an emitter reaches thousands; clipping hid it).
        peak = max(1.0, float(theirs.max()))
        mse = float(np.mean((theirs - ours) ** 2))
        entry["psnr"] = round(10 * math.log10(peak * peak / mse), 2) if mse > 0 else 99.0  # 99: identical
        if mse == 0:
            entry["identical"] = True
        if theirs.max() == 0 and ours.max() == 0:
            entry["note"] = "; ".join(filter(None, (entry.get("note"), "both renders are black: nothing shows")))
        entry["mae"] = float(np.mean(np.abs(theirs - ours)))
        entry["reference_mean"] = float(theirs.mean())
        entry["ours_mean"] = float(ours.mean())
        self.images[key] = (theirs, ours)
        return entry


# -- the cases ---------------------------------------------------------------------------------------------------
def value_nodedefs(lib) -> list:
    return sorted((nd for nd in lib.nodedefs.values() if nd.outputs()
                   and all(o.type in VALUE_TYPES for o in nd.outputs())), key=lambda nd: nd.name)


def outputs_of(nd, lib) -> list:
    """A nodedef's outputs, its base's when it declares none (``inherit=``, e.g. standard_surface 1.0.1)."""
    seen = set()
    while not nd.outputs() and nd.get("inherit") in lib.nodedefs and nd.name not in seen:
        seen.add(nd.name)
        nd = lib.nodedefs[nd.get("inherit")]
    return nd.outputs()


def closure_nodedefs(lib) -> list:
    return sorted((nd for nd in lib.nodedefs.values() if len(outputs_of(nd, lib)) == 1
                   and outputs_of(nd, lib)[0].type in CLOSURE_OUTPUTS), key=lambda nd: nd.name)


TINTS = {"color": "0.8, 0.45, 0.25", "base_color": "0.8, 0.45, 0.25", "diffuseColor": "0.8, 0.45, 0.25",
         "tint": "0.9, 0.6, 0.4"}


def closure_document(nd, lib) -> str:
    """A material whose surface is the closure nodedef alone (a BSDF or EDF wrapped in a `surface`)."""
    kind = outputs_of(nd, lib)[0].type
    lines = ['<?xml version="1.0"?>', '<materialx version="1.39">',
             f'  <{nd.qualified_node} name="n" type="{kind}" nodedef="{nd.name}">']
    for port in nd.inputs():
        if port.name in TINTS and port.type == "color3":
            lines.append(f'    <input name="{port.name}" type="color3" value="{TINTS[port.name]}" />')
    lines.append(f"  </{nd.qualified_node}>")
    shader = "n"
    if kind != "surfaceshader":
        port = "bsdf" if kind == "BSDF" else "edf"
        lines.append(f'  <surface name="s" type="surfaceshader"><input name="{port}" type="{kind}" nodename="n" />'
                     "</surface>")
        shader = "s"
    lines += ['  <surfacematerial name="M" type="material">',
              f'    <input name="surfaceshader" type="surfaceshader" nodename="{shader}" />',
              "  </surfacematerial>", "</materialx>", ""]
    return "\n".join(lines)


def document_targets(path: Path) -> tuple[list[tuple[str, str]], list[str], str]:
    """A document's comparable value outputs (top-level nodegraphs), its materials, and why nothing is, if so."""
    from mtlx_bridge.mtlx_core.errors import MtlxError
    from mtlx_bridge.mtlx_core.read import read_file

    try:
        doc = read_file(path)
    except MtlxError as exc:
        return [], [], f"our reader refuses it: {exc}"
    outputs = [(o.name_path, o.type) for g in doc.nodegraphs() if not g.is_functional
               for o in g.outputs() if o.type in VALUE_TYPES]
    materials = [n.name for n in doc.nodes() if n.category == "surfacematerial"]
    why = "" if outputs or materials else "no top-level nodegraph output of a value type and no surfacematerial"
    return outputs, materials, why


def library_drift(core_root: Path) -> dict:
    """Definitions and implementation graphs that differ between the library our core loads and PyMaterialX's
    (Blender 5.0 bundles MaterialX 1.39.3's; the PyPI package is 1.39.5): the reference follows the core's."""
    import MaterialX as mx  # noqa: N813
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.write import to_string

    pypi_root = Path(mx.__file__).parent / "libraries"

    def elements(root: Path) -> dict[str, str]:
        found: dict[str, str] = {}
        for folder in ("stdlib", "pbrlib", "bxdf", "cmlib", "nprlib", "lights"):
            for path in sorted((root / folder).glob("**/*.mtlx")):
                if any(part.startswith("gen") for part in path.relative_to(root).parts[:-1]):
                    continue
                for el in read_file(path).children:
                    if getattr(el, "tag", "") in ("nodedef", "nodegraph"):
                        found[el.name] = to_string(el)
        return found

    if pypi_root.resolve() == core_root.resolve():
        return {"core": str(core_root), "pypi": str(pypi_root), "changed": [], "only_core": [], "only_pypi": []}
    core, pypi = elements(core_root), elements(pypi_root)
    return {"core": str(core_root), "pypi": str(pypi_root),
            "changed": sorted(k for k in core.keys() & pypi.keys() if core[k] != pypi[k]),
            "only_core": sorted(core.keys() - pypi.keys()), "only_pypi": sorted(pypi.keys() - core.keys())}


def prepare_document(path: Path, folder: Path) -> tuple[Path, list[str], tuple[str, ...]]:
    """A copy of a document that runs from `folder`: file names and includes made absolute, and textures the
    corpus lacks (it keeps only a few of MaterialX's images) replaced by samples/textures/checker.png, so both
    renderers read the same real image instead of comparing two "missing file" colours. Also returns the
    missing names and the folders of the includes, which our reader accepts only from its search path."""
    from mtlx_bridge.mtlx_core.model import Include
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.resolve import resolved_filename
    from mtlx_bridge.mtlx_core.write import to_string

    doc = read_file(path)
    missing: list[str] = []
    search: set[str] = set()
    for el in doc.walk():
        if isinstance(el, Include) and el.href and not os.path.isabs(el.href):
            target = (path.parent / el.href).resolve()
            el.set("href", str(target))
            search.add(str(target.parent))
        if el.tag != "input" or el.type != "filename" or not el.get("value"):
            continue
        value = resolved_filename(el) or ""
        if "<" in value:  # UDIM and UVTILE tokens: left to each side's tile handling
            continue
        # Relative names resolve against the document's folder, else (MaterialX's test-suite convention) the
        # resource root the corpus mirrors.
        roots = [path.parent, CORPUS] if not os.path.isabs(value) else [Path("/")]
        target = next((r / value for r in roots if (r / value).is_file()), None)
        if target is None:
            missing.append(value)
            target = TEXTURE
        el.set("value", str(target.resolve()))
        el.set("fileprefix", "")
    copy = folder / f"{len(list(folder.iterdir()))}_{path.name}"
    copy.write_text(to_string(doc))
    return copy, sorted(set(missing)), tuple(sorted(search))


def run(out: Path, subset: bool, size: int, only: list[str], reference_library: str = "core",
        parts: str = "all", documents: str = "") -> dict:
    runner = Runner(size, reference_library)
    try:
        return _run(runner, out, subset, only, parts, documents)
    finally:
        shutil.rmtree(runner.work, ignore_errors=True)


def _run(runner: Runner, out: Path, subset: bool, only: list[str], parts: str, pattern: str = "") -> dict:
    lib = runner.lib
    memo: dict = {}
    nodedefs = value_nodedefs(lib)
    if subset:
        nodedefs = [nd for nd in nodedefs if nd.name in SUBSET]
    if only:
        nodedefs = [nd for nd in nodedefs if nd.name in only]
    from mtlx_bridge.mtlx_core.errors import MtlxError

    report: dict = {"coverage": None, "nodedefs": {}, "documents": {}, "closures": {}, "not_compared": {},
                    "instrument": {}, "summary": {}}
    stubs = osl_stubs(runner.library_root or Path(__import__("MaterialX").__file__).parent / "libraries")
    stubs.update(NO_REFERENCE_IN_CYCLES)
    started = time.time()
    for i, nd in enumerate(nodedefs if parts in ("all", "nodedefs") else []):
        text, outputs, driven = nodedef_document(nd, seed=1)
        path = runner.tmp / f"{nd.name}.mtlx"
        path.write_text(text)
        exact, why = exactness(nd, lib, memo)
        answers = runner.measure(nd.name, path, outputs)
        entry = {"exact": exact, "category": nd.node, **summarise(answers)}
        if runner.library_root is not None and nd.name not in stubs and any(
                (entry.get(k) or 0.0) > TOLERANCE for k in ("native_vs_osl", "eval_vs_osl")):
            entry["pypi_reference"] = runner.second_opinion(path, answers, outputs)
        entry["exact_reason"] = why
        if nd.name in stubs:
            entry.update(native_vs_osl=None, eval_vs_osl=None, mean_err=None)
            entry["note"] = "; ".join(filter(None, (entry.get("note"), f"no reference: {stubs[nd.name]}")))
        if driven:
            entry["driven_input"] = driven
        report["nodedefs"][nd.name] = entry
        if i % 50 == 49:
            print(f"  {i + 1}/{len(nodedefs)} nodedefs, {time.time() - started:.0f} s", file=sys.stderr)
    report["instrument"] = instrument_check(runner, report["nodedefs"])
    report["library_drift"] = library_drift(core_library_root())
    documents = sorted((ROOT / "samples").glob("*.mtlx"))
    if subset:
        documents = [p for p in documents if p.name in SUBSET_SAMPLES]
    elif CORPUS.is_dir():
        documents += sorted(CORPUS.rglob("*.mtlx"))
    elif not only:
        report["not_compared"][str(CORPUS)] = "corpus folder absent: skipped"
    if pattern:  # --documents: names (relative to the repository or the corpus) or file names matching a glob
        documents = [p for p in documents if any(fnmatch.fnmatch(n, g) for g in pattern.split(",")
                                                 for n in (p.name, p.stem, _doc_name(p)))]
    sphere_cases: list[tuple] = []  # (key, document, material, include folders)
    for path in [] if only or parts not in ("all", "documents") else documents:
        name = _doc_name(path)
        outputs, materials, why = document_targets(path)
        print(f"  document {name}", file=sys.stderr, flush=True)
        if why:
            report["not_compared"][name] = why
            continue
        try:
            runnable, missing, runner.search = prepare_document(path, runner.tmp)
        except MtlxError as exc:
            report["not_compared"][name] = f"our reader refuses it: {exc}"
            continue
        for (opath, otype), ans in zip(outputs, runner.measure(name, runnable, outputs) if outputs else [],
                                       strict=True):
            entry = report["documents"][f"{name}:{opath}"] = {"type": otype, **summarise([ans])}
            if missing:
                entry["textures_replaced"] = missing
        sphere_cases += [(f"{name}:{mat}", str(runnable), mat, list(runner.search)) for mat in materials]
        runner.search = ()
    closures = closure_nodedefs(lib)
    if subset:
        closures = [nd for nd in closures if nd.name in SUBSET_CLOSURES]
    for nd in [] if only or parts not in ("all", "closures") else closures:
        path = runner.tmp / f"{nd.name}.mtlx"
        path.write_text(closure_document(nd, lib))
        sphere_cases.append((nd.name, str(path), "M", []))
    report["closures"] = spheres(runner, sphere_cases)
    report["summary"] = summary(report, len(report["nodedefs"]), time.time() - started, runner)
    report["coverage"] = report["summary"]["coverage"]
    contact_sheet(report, runner, out)
    return report


def _doc_name(path: Path) -> str:
    return str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.relative_to(CORPUS))


def spheres(runner: Runner, cases: list[tuple]) -> dict[str, dict]:
    """Lit-sphere comparisons, rendered by a child process: Cycles crashes on some reference shaders (measured:
    LamaLayer with no layers segfaults in the OSL render), so a crash costs one case, not the run."""
    results: dict[str, dict] = {}
    pending = list(cases)
    while pending:
        job = runner.work / f"spheres{len(results)}.json"
        journal = job.with_suffix(".jsonl")
        job.write_text(json.dumps({"reference_library": runner.reference_library, "cases": pending}))
        proc = subprocess.run([sys.executable, __file__, "--out", str(runner.work), "--sphere-worker", str(job)],
                              capture_output=True, text=True)
        records = [json.loads(line) for line in journal.read_text().splitlines()] if journal.exists() else []
        for rec in records:
            if rec["event"] == "done":
                results[rec["key"]] = rec["entry"]
                if rec.get("images"):
                    with np.load(rec["images"]) as data:
                        runner.images[rec["key"]] = (data["reference"], data["ours"])
        if proc.returncode == 0:
            break
        crashed = next((r["key"] for r in records if r["event"] == "start" and r["key"] not in results), None)
        if crashed is None:
            for key, *_ in pending:
                results.setdefault(key, {"psnr": None, "mae": None, "note": "sphere worker failed: "
                                         + proc.stderr.strip().splitlines()[-1][:300] if proc.stderr else "?"})
            break
        results[crashed] = {"psnr": None, "mae": None,
                            "note": f"Cycles crashed rendering this case (exit status {proc.returncode})"}
        pending = [c for c in pending if c[0] not in results]
    return {key: results[key] for key, *_ in cases if key in results}


def sphere_worker(job: Path) -> int:
    """Child side of ``spheres``: render each case, journalling its start and result as it goes."""
    spec = json.loads(job.read_text())
    runner = Runner(8, spec["reference_library"], work=job.parent / f"{job.stem}_work")
    journal = job.with_suffix(".jsonl")
    with journal.open("a") as log:
        for i, (key, path, material, search) in enumerate(spec["cases"]):
            runner.search = tuple(search)
            log.write(json.dumps({"event": "start", "key": key}) + "\n")
            log.flush()
            entry = runner.sphere(key, Path(path), material)
            record = {"event": "done", "key": key, "entry": entry}
            if key in runner.images:
                record["images"] = str(job.parent / f"{job.stem}_{i}.npz")
                np.savez(record["images"], reference=runner.images[key][0], ours=runner.images[key][1])
            log.write(json.dumps(record) + "\n")
            log.flush()
    return 0  # the parent removes the work folder (a crashed child couldn't)


def instrument_check(runner: Runner, nodedefs: dict) -> dict:
    """Prove the texcoord bridge: the generated texcoord without it (OSL's parametric u, v) against the UVs."""
    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            '    <texcoord name="t" type="vector2" />\n    <output name="out" type="vector2" nodename="t" />\n'
            "  </nodegraph>\n</materialx>\n")
    uv = np.array([[runner.inst.uv_of_pixel(x, y) for x in range(runner.inst.size)] for y in range(runner.inst.size)])
    out: dict = {"pixel_filter_width": runner.inst.scene.cycles.filter_width if runner.inst.scene else None}
    try:
        for bridged, got in _without_and_with(runner, text, "bridge", 2).items():
            key = "osl_texcoord_bridged_vs_uv" if bridged else "osl_texcoord_parametric_vs_uv"
            out[key] = float(np.abs(got - uv).max())
    except ReferenceError_ as exc:
        out["note"] = str(exc)
    out.update(_texture_wrap_check(runner))
    for name in ("ND_texcoord_vector2", "ND_position_vector3", "ND_normal_vector3", "ND_tangent_vector3",
                 "ND_bitangent_vector3"):
        if name in nodedefs:
            out[name] = {k: nodedefs[name].get(k) for k in ("eval_vs_native", "native_vs_osl", "eval_vs_osl")}
    return out


def _without_and_with(runner: Runner, text: str, bridge: str, channels: int) -> dict[bool, np.ndarray]:
    """The reference of a one-graph document's ``G/out`` rendered without and with one bridge (``bridge``: the
    keyword of Reference.source that switches it)."""
    mxdoc = runner.ref.load(text)
    out = {}
    for bridged in (False, True):
        src = runner.ref.source(mxdoc, "G/out", **{bridge: bridged})
        out[bridged] = runner.inst.render(runner.inst.osl_material(runner.ref.oso(src)), osl=True)[..., :channels]
    return out


def _texture_wrap_check(runner: Runner) -> dict:
    """Prove the image-lookup bridge: a 3x3 tiledimage (periodic lookups out to uv 2.25) through MaterialX's OSL
    with and without fidelity_textures.bridge_textures, against the evaluator. Cycles' OSL ignores the wrap modes, so
    without the bridge every lookup outside [0, 1] reads black (measured max error 0.89 on bpy 5.3.1, 3e-6 bridged)."""
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_file

    text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
            f'    <tiledimage name="t" type="color3"><input name="file" type="filename" value="{TEXTURE}" />'
            '<input name="uvtiling" type="vector2" value="3, 3" /></tiledimage>\n'
            '    <output name="out" type="color3" nodename="t" />\n  </nodegraph>\n</materialx>\n')
    path = runner.tmp / "instrument_tiledimage.mtlx"
    path.write_text(text)
    expected = runner._evaluate(Evaluator(read_file(path), runner.lib), "G/out", Answers("color3"))
    out: dict = {}
    before = runner.inst.snapshot()
    try:
        for bridged, got in _without_and_with(runner, text, "textures", 3).items():
            key = "osl_tiledimage_bridged_vs_eval" if bridged else "osl_tiledimage_unbridged_vs_eval"
            out[key] = float(np.abs(got - expected).max()) if expected is not None else None
    except ReferenceError_ as exc:
        out["tiledimage_note"] = str(exc)
    runner.inst.release(before)
    return out


# -- the report --------------------------------------------------------------------------------------------------
PAIRS = ("eval_vs_native", "native_vs_osl", "eval_vs_osl")


def agrees(entry: dict, tol: float = TOLERANCE) -> bool | None:
    """All computable answers pairwise within tol (None when fewer than two answers exist)."""
    errs = [entry.get(k) for k in PAIRS if entry.get(k) is not None]
    return None if not errs else max(errs) <= tol


def summary(report: dict, total: int, seconds: float, runner: Runner) -> dict:
    nds = report["nodedefs"]
    exact = {k: v for k, v in nds.items() if v["exact"]}
    three = {k: v for k, v in nds.items() if all(v.get(p) is not None for p in PAIRS)}
    worst = sorted(((max(v.get(p) or 0.0 for p in PAIRS), k) for k, v in nds.items() if v["exact"]), reverse=True)
    docs = report["documents"]
    return {
        "value_nodedefs": total,
        "coverage": round(sum(1 for v in nds.values() if v.get("native_vs_osl") is not None) / total, 4)
        if total else None,
        "three_way_computed": len(three),
        "exact_nodedefs": len(exact),
        "exact_agree_all_three": sum(1 for k, v in exact.items() if k in three and agrees(v)),
        "exact_agree_where_computable": sum(1 for v in exact.values() if agrees(v)),
        "exact_disagree": sorted(k for k, v in exact.items() if agrees(v) is False),
        "inexact_within_tolerance": sorted(k for k, v in nds.items() if not v["exact"] and agrees(v)),
        "no_reference": sorted(k for k, v in nds.items() if v.get("native_vs_osl") is None),
        "worst_exact": [{"nodedef": k, "max_err": e} for e, k in worst[:15] if e > TOLERANCE],
        "documents_compared": len(docs),
        "documents_agree": sum(1 for v in docs.values() if agrees(v)),
        "closures_compared": sum(1 for v in report["closures"].values() if v.get("psnr") is not None),
        "osl_compiled": runner.ref.compiled,
        "osl_reused": runner.ref.reused,
        "seconds": round(seconds, 1),
        "tolerance": TOLERANCE,
    }


def _tile(img: np.ndarray, size: int = 64) -> np.ndarray:
    """Nearest-neighbour resample of a bottom-row-first (H, W, 3) render to a top-row-first size x size tile."""
    h, w = img.shape[:2]
    ys = (np.arange(size) * h // size)[::-1]
    xs = np.arange(size) * w // size
    return img[ys][:, xs]


def contact_sheet(report: dict, runner: Runner, out: Path, count: int = 24) -> None:
    """reference | ours | |difference| x 10 for the worst cases, four cases a row, labelled."""
    ranked = []
    for section in ("nodedefs", "documents"):
        for key, v in report[section].items():
            # Placeholders are coverage gaps, not translations: the sheet shows how translations compare.
            if key in runner.images and v.get("native_vs_osl") is not None and \
                    "placeholder" not in v.get("exact_reason", ""):
                ranked.append((v["native_vs_osl"], key))
    # Closures rank by their mean error relative to the reference's brightness (an emitter's MAE is large).
    ranked += [(v["mae"] / max(v.get("reference_mean", 0.0), 0.05), k) for k, v in report["closures"].items()
               if k in runner.images and v.get("mae")]
    ranked = sorted(ranked, reverse=True)[:count]
    tile, gap, label, per_row = 64, 4, 9, 4
    cell_w, cell_h = 3 * tile + 2 * gap + 12, tile + label + 6
    rows = max(1, math.ceil(len(ranked) / per_row))
    sheet = np.full((rows * cell_h, per_row * cell_w, 3), 0.12)
    legend = []
    for i, (err, key) in enumerate(ranked):
        ref, ours = runner.images[key]
        x0, y0 = (i % per_row) * cell_w + 4, (i // per_row) * cell_h + 2
        draw_text(sheet, f"{i + 1} {key.rsplit('/', 1)[-1][:40]}", x0, y0)
        for j, img in enumerate((display(ref), display(ours), np.clip(np.abs(ref - ours) * 10, 0, 1))):
            sheet[y0 + label:y0 + label + tile, x0 + j * (tile + gap):x0 + j * (tile + gap) + tile] = _tile(img)
        legend.append({"index": i + 1, "case": key, "error": err})
    write_png(out / "contact_sheet.png", sheet)
    (out / "contact_sheet.json").write_text(json.dumps(legend, indent=1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="folder for report.json and contact_sheet.png")
    parser.add_argument("--subset", action="store_true", help="the small fixed list the CI test runs")
    parser.add_argument("--size", type=int, default=8, help="render size in pixels (default 8)")
    parser.add_argument("--only", default="", help="comma-separated nodedef names; skips documents and closures")
    parser.add_argument("--part", choices=("all", "nodedefs", "documents", "closures"), default="all",
                        help="run one part only (debugging)")
    parser.add_argument("--documents", default="", metavar="GLOB[,GLOB]",
                        help="only the samples/corpus documents whose file name, stem or relative path matches")
    parser.add_argument("--reference-library", choices=("core", "pypi"), default="core",
                        help="definitions the reference generates from: the core's library (default) or PyPI's")
    parser.add_argument("--sphere-worker", type=Path, help=argparse.SUPPRESS)  # child process of spheres()
    args = parser.parse_args(argv)
    if args.sphere_worker:
        return sphere_worker(args.sphere_worker)
    args.out.mkdir(parents=True, exist_ok=True)
    report = run(args.out, args.subset, args.size, [n for n in args.only.split(",") if n], args.reference_library,
                 args.part, args.documents)
    (args.out / "report.json").write_text(json.dumps(report, indent=1, sort_keys=False))
    s = report["summary"]
    print(f"coverage {s['coverage']} of {s['value_nodedefs']} value nodedefs; exact {s['exact_nodedefs']}, "
          f"agreeing on all three {s['exact_agree_all_three']}, where computable {s['exact_agree_where_computable']};"
          f" {len(s['exact_disagree'])} exact disagree; {s['seconds']} s -> {args.out / 'report.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
