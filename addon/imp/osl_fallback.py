"""The OSL fallback's node (bpy): a Cycles Script node running MaterialX's own OSL for one MaterialX node.

The plan pass (osl_plan.py) decides which nodes get one and composes each nodedef's shader once
(table/osl_source.py); this module makes the node: an internal text datablock named after the nodedef (so the
.blend is self-contained: the text and the compiled bytecode are both saved in it), the bytecode compiled by
Cycles' own OSL compiler (``_cycles.osl_compile``, in bpy 4.5, 5.0 and 5.3 alike), and the sockets.

Sockets are made here, from the parameters the shader was written with, instead of by Cycles' "Script Node
Update" (``cycles.osl.update_script_node``): that helper lives in the Cycles add-on's folder, which the bpy module
doesn't put on ``sys.path``, and it reads the compiled parameters with ``oslquery``, which isn't importable there
either (shared FACTS). Cycles binds a socket to the shader parameter of the same identifier (measured: a socket
whose name differs from its identifier still receives its value), so a socket is named like the MaterialX port
(``<port>.w`` for a 4th channel) and identified like the OSL parameter. The shader's parameter metadata makes a
later "Script Node Update" in Blender rebuild the same sockets, so the node's links survive it.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import bpy

from ...mtlx_core.errors import MtlxError
from ..context import ImportContext
from ..table.osl_source import OslShader
from .osl_plan import SHADERS_KEY
from .plan import NodePlan
from .sockets import SocketLayout, socket_layout, write_inputs

_COMPILED_KEY = "osl_compiled"  # ctx.cache: nodedef name -> (text datablock, bytecode or "")


class OslCompileError(MtlxError):
    """Cycles' OSL compiler refused a composed shader, or this Blender has no OSL compiler."""


def compile_source(source: str, name: str) -> str:
    """The OSL bytecode (.oso text) of a shader source, compiled by the OSL compiler Cycles ships with."""
    try:
        import _cycles
    except ImportError:
        raise OslCompileError(f"{name}: this Blender has no Cycles, so no OSL compiler") from None
    if not getattr(_cycles, "with_osl", False) or not hasattr(_cycles, "osl_compile"):
        raise OslCompileError(f"{name}: this Blender's Cycles is built without OSL")
    with tempfile.TemporaryDirectory(prefix="mtlx_osl_") as folder:
        osl, oso = Path(folder) / f"{name}.osl", Path(folder) / f"{name}.oso"
        osl.write_text(source, encoding="utf-8")
        with _stderr_captured() as messages:
            ok = _cycles.osl_compile(str(osl), str(oso))
        if not ok or not oso.is_file():
            errors = [ln.strip() for ln in messages[0].splitlines() if "error" in ln.lower()]
            raise OslCompileError(f"{name}: the OSL compiler refuses the shader: "
                                  + (" | ".join(errors[:3]) or "no message"))
        return oso.read_text(encoding="utf-8")


@contextlib.contextmanager
def _stderr_captured():
    """What C code writes to file descriptor 2 (the OSL compiler's messages), in ``box[0]``."""
    box = [""]
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield box
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            box[0] = tmp.read().decode("utf-8", "replace")


def _text(shader: OslShader) -> bpy.types.Text:
    """The internal text holding a shader: reused when the file already holds the same source under its name."""
    existing = bpy.data.texts.get(shader.text_name)
    if existing is not None and existing.as_string().rstrip("\n") == shader.source.rstrip("\n"):
        return existing
    text = bpy.data.texts.new(shader.text_name)
    text.from_string(shader.source)
    text["mtlx_nodedef"] = shader.nodedef
    return text


def _compiled(shader: OslShader, ctx: ImportContext) -> tuple[bpy.types.Text, str]:
    """The text and bytecode of a nodedef's shader, made once per import (a failed compile warns once)."""
    done = ctx.cache.setdefault(_COMPILED_KEY, {})
    if shader.nodedef not in done:
        text = _text(shader)
        try:
            bytecode = compile_source(shader.source, shader.name)
        except OslCompileError as exc:
            bytecode = ""
            ctx.warn(f"{exc.message}; its Script nodes keep the source in the text '{text.name}' and render "
                     "nothing until it compiles (Script node › Update)")
        done[shader.nodedef] = (text, bytecode)
    return done[shader.nodedef]


def script_node(tree: bpy.types.NodeTree, plan_node: NodePlan, ctx: ImportContext
                ) -> tuple[bpy.types.Node, dict[str, list[int]], dict[str, int], SocketLayout]:
    """A Script node for a plan node of kind ``osl``: the node, its inputs and outputs by MaterialX port name
    (socket indices, as the builder keeps them), and its socket layout (for the builder's value writes)."""
    shader: OslShader = ctx.cache[SHADERS_KEY][plan_node.props["mtlx_nodedef"]]
    text, bytecode = _compiled(shader, ctx)
    node = tree.nodes.new("ShaderNodeScript")
    node.mode = "INTERNAL"
    node.script = text
    if bytecode:
        node.bytecode = bytecode
        node.bytecode_hash = hashlib.md5(bytecode.encode(), usedforsecurity=False).hexdigest()
    node.label = f"{plan_node.category} (OSL)"
    for param in shader.inputs:
        node.inputs.new(param.socket_type, param.port, identifier=param.ident)
    for param in shader.outputs:
        node.outputs.new(param.socket_type, param.port, identifier=param.ident)
    layout = socket_layout(node)
    write_inputs(node, layout, {layout.inputs[p.ident]: (None, p.default) for p in shader.inputs
                                if p.default is not None})
    # Export reads the ports back through these (the node has no one-node recipe naming its sockets).
    node["mtlx_socket_inputs"] = {p.port: p.ident for p in shader.inputs}
    node["mtlx_socket_outputs"] = {p.port: p.ident for p in shader.outputs}
    node["mtlx_osl"] = text.name
    inputs = {p.port: [layout.inputs[p.ident]] for p in shader.inputs}
    outputs = {p.port: layout.outputs[p.ident] for p in shader.outputs}
    return node, inputs, outputs, layout
