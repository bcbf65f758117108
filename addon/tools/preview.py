"""Preview and measurement renders of imported data.

A material renders on the preview ball (a UV-mapped sphere, pole up, lit: render.setup_preview_scene). A bare
nodegraph renders on the exact-colour plane: its output feeds an Emission shader, so the EXR pixel is the graph's
value (that is how tests compare Blender with `mtlx_core eval`).
"""

from __future__ import annotations

from pathlib import Path

import bpy

from ..context import DOCUMENT_KEY, is_top_level
from .render import (
    PREVIEW_SAMPLES,
    PREVIEW_SIZE,
    RenderResult,
    emission_material,
    render,
    setup_preview_scene,
    setup_recipe_scene,
)


def group_output_material(group, output_name: str | None = None):
    """A material showing one output of a node group as Emission (colour, vector or float alike)."""
    mat, emission = emission_material(f"preview {group.name}")
    tree = mat.node_tree
    node = tree.nodes.new("ShaderNodeGroup")
    node.node_tree = group
    outputs = [s for s in node.outputs if s.identifier != "__extend__"]
    socket = next((s for s in outputs if s.name == output_name), None) if output_name else None
    socket = socket or next((s for s in outputs if s.type != "SHADER"), None)
    if socket is None:
        raise ValueError(f"group '{group.name}' has no colour, vector or float output to show")
    tree.links.new(socket, emission.inputs["Color"])
    return mat


def render_group_output(group, output_name: str | None = None, size: int = 32, path: str | None = None
                        ) -> RenderResult:
    scene = setup_recipe_scene(group_output_material(group, output_name), size=size)
    return render(scene, path)


def render_preview(result, path: str, size: int = PREVIEW_SIZE, samples: int = PREVIEW_SAMPLES) -> str:
    """Render what an import built: its first material on the preview ball (render.setup_preview_scene: a
    UV-mapped sphere, pole up, lit by a grey gradient and a key light, in front of a dark backdrop), else its
    first graph on the exact-colour plane. A .png is display-referred (8 bit, AgX), anything else a linear
    EXR. Deterministic: same import, same size and samples, same pixels."""
    target = Path(path).resolve()
    if result.materials:
        mat = next(iter(result.materials.values()))
        scene = setup_preview_scene(mat, size=size, samples=samples)
    else:
        graphs = [g for k, g in result.groups.items() if is_top_level(k) and k != DOCUMENT_KEY]
        if not graphs:
            raise ValueError("nothing to render: the document has no material and no nodegraph")
        scene = setup_recipe_scene(group_output_material(graphs[-1]), size=min(size, 64))
    if target.suffix.lower() == ".png":
        scene.render.image_settings.file_format = "PNG"
        scene.render.image_settings.color_depth = "8"
        scene.render.image_settings.color_mode = "RGBA" if scene.render.film_transparent else "RGB"
        scene.render.filepath = str(target)
        bpy.ops.render.render(write_still=True, scene=scene.name)
    else:
        render(scene, str(target))
    return str(target)
