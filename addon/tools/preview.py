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

# Socket type -> the interface socket type that carries it unchanged.
_INTERFACE_TYPES = {"VALUE": "NodeSocketFloat", "RGBA": "NodeSocketColor", "VECTOR": "NodeSocketVector",
                    "INT": "NodeSocketInt", "BOOLEAN": "NodeSocketBool"}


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
    last top-level graph on the exact-colour plane, as the document uses it (``_graph_in_document``). A .png is
    display-referred (8 bit, AgX), anything else a linear EXR. Deterministic: same import, same size and
    samples, same pixels. A graph's scratch material and group are removed afterwards: the file keeps what
    was imported only."""
    target = Path(path).resolve()
    scratch: list = []
    if result.materials:
        mat = next(iter(result.materials.values()))
        scene = setup_preview_scene(mat, size=size, samples=samples)
    else:
        graphs = [g for k, g in result.groups.items() if is_top_level(k) and k != DOCUMENT_KEY]
        if not graphs:
            raise ValueError("nothing to render: the document has no material and no nodegraph")
        group, output = _graph_in_document(result.groups.get(DOCUMENT_KEY), graphs[-1])
        mat = group_output_material(group, output)
        scratch = [mat] + ([group] if group is not graphs[-1] else [])
        scene = setup_recipe_scene(mat, size=min(size, 64))
    try:
        if target.suffix.lower() == ".png":
            scene.render.image_settings.file_format = "PNG"
            scene.render.image_settings.color_depth = "8"
            scene.render.image_settings.color_mode = "RGBA" if scene.render.film_transparent else "RGB"
            scene.render.filepath = str(target)
            bpy.ops.render.render(write_still=True, scene=scene.name)
        else:
            render(scene, str(target))
    finally:
        for block in scratch:
            (bpy.data.materials if isinstance(block, bpy.types.Material) else bpy.data.node_groups).remove(block)
    return str(target)


def _graph_in_document(document, graph) -> tuple:
    """(group, output) to show for a top-level graph: the graph itself, or, when the document wires its
    interface inputs from document-level nodes (its group node in the document group has links in), a scratch
    copy of the document group with that node's first output brought out, so the render reads those inputs as
    MaterialX does instead of the interface's own values."""
    node = None
    if document is not None:
        node = next((n for n in document.nodes if n.bl_idname == "ShaderNodeGroup" and n.node_tree == graph
                     and any(s.is_linked for s in n.inputs)), None)
    out = next((s for s in node.outputs if s.type != "SHADER" and s.identifier != "__extend__"), None) \
        if node is not None else None
    if out is None:
        return graph, None
    copy = document.copy()
    copy.name = f"preview {graph.name} in {document.name}"
    for key in list(copy.keys()):
        del copy[key]  # not an imported group: no source record, no export marker
    item = copy.interface.new_socket(name=f"{graph.name}.{out.name}", in_out="OUTPUT",
                                     socket_type=_INTERFACE_TYPES.get(out.type, "NodeSocketColor"))
    group_out = next((n for n in copy.nodes if n.bl_idname == "NodeGroupOutput"), None) \
        or copy.nodes.new("NodeGroupOutput")
    inner = copy.nodes[node.name]
    copy.links.new(inner.outputs[out.identifier], group_out.inputs[item.identifier])
    return copy, item.name
