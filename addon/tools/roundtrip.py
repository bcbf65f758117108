"""The round trip as a command: import a document, export it, import the export, render both, compare.

Renders: every output of every top-level nodegraph through Emission on the exact-colour plane (render.py), and
every material on the preview ball (render.setup_preview_scene, transparent film). Both sides use the same
scene, size, samples and seed (render.RENDER_SEED), so identical Blender trees give identical pixels.

Texture paths. The export is written in ``--out``, not beside the document; export rewrites the document's
relative file names (and fileprefixes) for that folder (exp/rebase.py), so the re-import finds the same files
as the original with no help, and the report lists every image each side loaded (they must match). Includes
stay relative to the source, so the re-import looks for them in the source document's folder (``search_paths``).
The structural comparison anchors every file name to its document's folder (fileprefix applied) before
comparing, so a rebased path still counts as the same file and a lost or changed one does not.

The pixel check. Both sides render with the same seed and samples; PIXEL_TOLERANCE = 1e-4 (linear radiance)
is the exact-colour recipe's own agreement with the core evaluation (README, Tests). It sits far below a visible
change (one 8-bit display step is about 4e-3; a wrong node or a lost texture is orders above it), any smaller
value change is the structural comparison's to find, and it is far above what determinism leaves, which is
nothing: measured (bpy 5.0.1, 2 busy cores), the same import rendered twice, and the original against the
re-import of its export (forced, text-identical or not), differed by exactly 0.0 at most, on the plane (16 x 16,
1 sample) and the ball (48 x 48, 8 samples) alike, for the four samples/, a textured document with its PNG
beside it (also reformatted, so not text-identical) and the corpus's standard_surface brass_tiled, wood_tiled,
brick_procedural, marble_solid and glass. Cycles with a fixed seed and no adaptive sampling or denoising is
bit-deterministic on one machine; the tolerance leaves room for float noise from trees that are equivalent but
not identical. A text-identical export (or one identical but for the file names rebased for its folder, which
name the same files) can't fail the run: its re-import reads the same text and the same image files (checked:
the lists of loaded images must match), so it builds the same trees; the second render is skipped and the
pixels are equal by construction.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import bpy

from ...mtlx_core.model import Document, Input, first_difference
from ...mtlx_core.read import read_file
from ...mtlx_core.resolve import resolved_filename
from ...mtlx_core.write import to_string
from ..context import ImportOptions
from ..exp.pipeline import export_materialx, imported_from
from ..exp.rebase import rebase_filenames
from ..imp.pipeline import import_materialx
from .preview import render_group_output
from .render import render, setup_preview_scene

PIXEL_TOLERANCE = 1e-4
PLANE_SIZE = 16
BALL_SIZE, BALL_SAMPLES = 48, 8


def _render_all(result, folder: Path, tag: str, written: list[str]) -> dict[str, list[float]]:
    """Render every renderable output; returns flat pixel lists keyed by what was rendered."""
    out: dict[str, list[float]] = {}
    for key, group in result.groups.items():
        if "/" in key or key.startswith("__"):
            continue
        for item in group.interface.items_tree:
            if item.item_type == "SOCKET" and item.in_out == "OUTPUT" and item.socket_type != "NodeSocketShader":
                name = f"{key}.{item.name}"
                path = folder / f"{tag}_{_safe(name)}.exr"
                out[name] = render_group_output(group, item.name, size=PLANE_SIZE, path=str(path)).pixels
                written.append(str(path))
    for key, mat in result.materials.items():
        scene = setup_preview_scene(mat, size=BALL_SIZE, samples=BALL_SAMPLES, backdrop=False)
        path = folder / f"{tag}_{_safe(key)}.exr"
        out[key] = render(scene, str(path)).pixels
        written.append(str(path))
    return out


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def _images() -> list[str]:
    """The image files the current import loaded (absolute, sorted); one it didn't find (the importer renders
    the node's default instead, hooks.default_image) by the path it was looked for at, marked missing."""
    out = []
    for image in bpy.data.images:
        if image.source in ("FILE", "TILED") and image.filepath:
            out.append(os.path.normpath(bpy.path.abspath(image.filepath)))
        elif image.source == "GENERATED" and image.get("mtlx_missing"):
            out.append(f"{image['mtlx_missing']} (missing)")
    return sorted(out)


def anchored(doc: Document) -> Document:
    """The document with every relative file name made absolute against its own document's folder (the nearest
    fileprefix applied first) and fileprefix attributes dropped: two documents naming the same files from
    different folders compare equal. Edits ``doc`` in place and returns it."""
    for el in list(doc.walk()):
        if isinstance(el, Input) and el.type == "filename" and el.value:
            value = resolved_filename(el) or el.value
            origin = el.source_file or doc.filename
            if not os.path.isabs(value) and origin and "://" not in value:
                value = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(origin)), value))
            el.set("value", value.replace("\\", "/"))
    for el in list(doc.walk()):
        el.remove_attr("fileprefix")
    return doc


def _structural_diff(source: Path, exported: Path) -> tuple[str | None, bool]:
    """(first difference or None, whether file names only matched once anchored to their folders)."""
    search = [str(source.parent)]
    diff = first_difference(read_file(source), read_file(exported, search_paths=search))
    if diff is None:
        return None, False
    again = first_difference(anchored(read_file(source)), anchored(read_file(exported, search_paths=search)))
    return (None, True) if again is None else (diff, False)


def _same_but_file_names(source: Path, exported: Path) -> bool:
    """Whether the export is the source's text with only its file names rebased for the export's folder (the
    source written as our writer writes it, rebased as export rebases): the same files, the same trees."""
    text = source.read_bytes()
    doc = read_file(source)
    if to_string(doc).encode("utf-8") != text:
        return False  # the source is spelled otherwise (spacing, quotes): its export is a reformatting
    rebase_filenames(doc, str(exported))
    return to_string(doc).encode("utf-8") == exported.read_bytes()


def roundtrip(path: str, out_dir: str) -> dict:
    source = Path(path).resolve()
    folder = Path(out_dir).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    report: dict = {"file": str(path), "structural_diff": None, "max_pixel_difference": None, "renders": [],
                    "pixel_check": None, "text_identical": None, "images": {}, "unsupported": [], "errors": [],
                    "passed": False}
    written: list[str] = []
    bpy.ops.wm.read_factory_settings(use_empty=True)
    first, built = import_materialx(str(source))
    if built is None:
        report["errors"] = first.errors
        _write(folder, report)
        return report
    report["unsupported"] = first.unsupported
    report["images"]["original"] = _images()
    before = _render_all(built, folder, "original", written)
    exported = folder / f"{source.stem}.export.mtlx"
    materials, groups = imported_from(first.source)
    export = export_materialx(exported, materials, groups, source=first.source)
    report["export"] = str(exported)
    report["export_warnings"] = list(export.warnings)  # only what the export loses
    report["export_info"] = list(export.info)
    report["unsupported"] += export.unsupported
    report["errors"] += list(getattr(export, "errors", []))
    diff, rebased = _structural_diff(source, exported)
    report["structural_diff"] = diff
    report["file_names_rebased"] = rebased
    identical = source.read_bytes() == exported.read_bytes() or (rebased and _same_but_file_names(source, exported))
    report["text_identical"] = identical
    # The export sits in another folder: its file names are rebased for it, its includes are the source's.
    options = ImportOptions(search_paths=(str(source.parent),))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    second, rebuilt = import_materialx(str(exported), options)
    if rebuilt is None:
        report["errors"] = second.errors
        _write(folder, report)
        return report
    report["images"]["reimport"] = _images()
    if report["images"]["reimport"] != report["images"]["original"]:
        report["errors"].append("the re-import loaded other image files than the original: "
                                f"{report['images']['reimport']} vs {report['images']['original']}")
    if identical and not report["errors"]:
        # Same text, same image files: the same trees, so the same pixels (see the module docstring).
        report["pixel_check"] = "skipped: the export is text-identical, equal by construction"
        worst = 0.0
    else:
        report["pixel_check"] = "measured"
        worst = _compare(before, _render_all(rebuilt, folder, "reimport", written), report)
    report["renders"] = written
    report["max_pixel_difference"] = worst
    report["pixel_tolerance"] = PIXEL_TOLERANCE
    report["passed"] = diff is None and worst <= PIXEL_TOLERANCE and not report["errors"]
    _write(folder, report)
    return report


def _compare(before: dict[str, list[float]], after: dict[str, list[float]], report: dict) -> float:
    worst = 0.0
    for name, pixels in before.items():
        other = after.get(name)
        if other is None or len(other) != len(pixels):
            report["errors"].append(f"render '{name}' has no counterpart after re-import")
            worst = float("inf")
            continue
        worst = max(worst, max((abs(a - b) for a, b in zip(pixels, other, strict=True)), default=0.0))
    for name in sorted(set(after) - set(before)):
        report["errors"].append(f"render '{name}' appears only after re-import")
    return worst


def _write(folder: Path, report: dict) -> None:
    (folder / "report.json").write_text(json.dumps(report, indent=2, default=str))
