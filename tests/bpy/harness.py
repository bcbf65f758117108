"""Helpers for the bpy tests: load the extension package, import documents, render, and compare with eval.

The package is loaded the way addon/cli.py loads it (as `mtlx_bridge`, from the repository root, no sys.path
edits), so these tests exercise the same relative imports Blender uses.
"""

from __future__ import annotations

import re
import runpy
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def bridge():
    return runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()  # the loader addon/cli.py uses itself


def reset_blender() -> None:
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)


def clear_data() -> None:
    """Remove what a test built (groups, materials, meshes, cameras, lights, images) without a factory reset,
    which costs far more and must not run while a test holds preferences."""
    import bpy

    bpy.data.batch_remove([*bpy.data.node_groups, *bpy.data.materials, *bpy.data.meshes, *bpy.data.cameras,
                           *bpy.data.lights, *bpy.data.images])


def import_text(text: str, name: str = "doc.mtlx", folder: str | None = None):
    """Write a document to a temporary file, import it, return (report, build result)."""
    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    folder = folder or tempfile.mkdtemp(prefix="mtlx_test_")
    path = Path(folder) / name
    path.write_text(text)
    return import_materialx(str(path))


def one_node_document(category: str, node_type: str, inputs: dict[str, tuple[str, str]],
                      nodedef: str | None = None, output: str = "out") -> str:
    """A document with graph G holding one node `n` and an output G/out reading it."""
    nd_attr = f' nodedef="{nodedef}"' if nodedef else ""
    lines = [f'    <{category} name="n" type="{node_type}"{nd_attr}>']
    for name, (mtype, value) in inputs.items():
        lines.append(f'      <input name="{name}" type="{mtype}" value="{value}" />')
    lines.append(f"    </{category}>")
    out_attr = f' output="{output}"' if node_type == "multioutput" else ""
    out_type = node_type
    return (
        '<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
        + "\n".join(lines)
        + f'\n    <output name="out" type="{out_type}" nodename="n"{out_attr} />\n  </nodegraph>\n</materialx>\n'
    )


def render_output(result, graph_key: str, output: str, size: int = 8):
    """Render a group output through Emission with the exact-colour recipe; return the RenderResult."""
    from mtlx_bridge.addon.tools.preview import render_group_output

    return render_group_output(result.groups[graph_key], output, size=size)


_MISSING_INPUT = re.compile(r"^this Blender's (\w+) has no '([^']+)' input")


def unexpected_warnings(report) -> list[str]:
    """The report's warnings except those for an input this Blender's node lacks (the builder leaves it out and
    says so; 4.5's Glass and Metallic BSDFs have no thin-film inputs), each checked against compat.has_input: a
    warning about an input the node does have is unexpected too."""
    bridge()
    from mtlx_bridge.addon.blender import compat

    return [w for w in report.warnings
            if not ((m := _MISSING_INPUT.match(w)) and not compat.has_input(m[1], m[2]))]


def scene_pixels(scene):
    """The scene rendered (addon/tools/render.render), as an (height, width, 3) array."""
    import numpy as np
    from mtlx_bridge.addon.tools.render import render

    result = render(scene)
    return np.array(result.pixels).reshape(result.height, result.width, 4)[..., :3]


def reimported_pixels(path, obj, scene):
    """Import the document at ``path``, give ``obj`` its first material and render ``scene`` (the round trip of an
    exported material, seen through the camera that saw the original)."""
    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    report, result = import_materialx(str(path))
    assert result is not None and report.unsupported == [], report.as_dict()
    obj.data.materials[0] = bpy.data.materials[report.materials[0]]
    return scene_pixels(scene)


def reopen(blend):
    """Open a saved .blend as a user would (what the file kept, not what this process still holds); bpy."""
    import bpy

    bridge()
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    return bpy


class ReopenedGroups:
    """What render_output needs of a build result, from a reopened file: its node groups by name."""

    def __init__(self, bpy):
        self.groups = {g.name: g for g in bpy.data.node_groups}
