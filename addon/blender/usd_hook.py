"""USD import hook: a USD material that references a MaterialX document is imported with our importer.

Blender 5.0's USD importer turns no MaterialX network into nodes (the material arrives with 0 nodes), and USD's
own MaterialX file-format plugin (usdMtlx) drops the content of nested nodegraphs anyway. So for a material whose
prim stack holds a ``.mtlx`` layer (``references = @x.mtlx@</MaterialX/Materials/Name>``) this hook goes back to
the source document, imports it with ``import_materialx`` and copies the imported material's node tree into the
material Blender created, the one Blender assigns to the meshes.

Blender 5.0.1's hook API, as its C++ calls it (``source/blender/io/usd/intern/usd_hook.cc``), on the registered
class itself, hence static methods:

- ``material_import_poll(import_context, usd_material) -> bool``: once per ``UsdShade.Material`` of the stage;
- ``on_material_import(import_context, bl_material, usd_material) -> bool``: for each material polled True,
  after Blender created ``bl_material`` (an empty node tree); False makes Blender fall back to its own
  USD Preview Surface conversion and log "USD hook 'on_material_import' for material ... failed";
- ``on_import(import_context)``: once, after the import; used here to remove scratch materials.

``import_context`` (``USDMaterialImportContext``) has ``get_stage()`` and ``import_texture(asset_path)``.

In the ``bpy`` module build ``pxr`` is not importable (it sits in ``bpy/5.0/python/lib/python3.11/site-packages``,
not on ``sys.path``), and then Blender aborts the whole process on any USD import or export while any USDHook is
registered (its converter registration raises an uncaught C++ exception). ``register()`` therefore registers the
hook only when ``pxr`` can be imported. This module itself never imports ``pxr``: it only calls methods of the
objects Blender passes in.
"""

from __future__ import annotations

import atexit
import json
import os
import sys
from dataclasses import dataclass
from typing import Any

import bpy

from . import compat

MTLX_EXTENSION = "mtlx"
MATERIALS_SCOPE = "/MaterialX/Materials"  # where usdMtlx puts a document's materials
SCRATCH_PROP = "mtlx_usd_scratch"  # marks the importer's own copy of a material, removed after copying


@dataclass(frozen=True)
class MaterialXSource:
    """Where a USD material's MaterialX comes from."""

    path: str  # absolute path of the .mtlx document
    material: str  # name of the MaterialX material element in it
    found_by: str  # "prim-stack" (USD composed the .mtlx layer) or "authored-reference" (read from the metadata)


# -- finding the source document ------------------------------------------------------------------------------
def _is_mtlx_layer(layer: Any) -> bool:
    try:
        return MTLX_EXTENSION in layer.GetFileFormat().GetFileExtensions()
    except Exception:  # an anonymous or odd layer: judge by the name only
        return str(getattr(layer, "identifier", "")).lower().endswith("." + MTLX_EXTENSION)


def _name_under_materials(spec_path: Any, fallback: str) -> str:
    path = str(spec_path)
    if path.startswith(MATERIALS_SCOPE + "/"):
        return path[len(MATERIALS_SCOPE) + 1:].split("/", 1)[0]
    return fallback


def find_materialx_source(prim: Any) -> MaterialXSource | None:
    """The .mtlx document and material a USD material prim comes from, or None.

    First the composed prim stack: a spec in a layer read by the usdMtlx plugin. If USD could not compose the
    reference (no plugin, a muted or unreadable layer), the authored reference and payload lists of the prim and
    its ancestors are read instead, and the asset path is anchored at the layer that authored it.
    """
    for spec in prim.GetPrimStack():
        layer = spec.layer
        if _is_mtlx_layer(layer):
            path = layer.realPath or layer.identifier
            return MaterialXSource(os.path.abspath(path), _name_under_materials(spec.path, prim.GetName()),
                                   "prim-stack")
    node = prim
    while node and node.IsValid() and str(node.GetPath()) != "/":
        for spec in node.GetPrimStack():
            for arcs in (spec.referenceList, spec.payloadList):
                for arc in [*arcs.explicitItems, *arcs.prependedItems, *arcs.appendedItems, *arcs.addedItems]:
                    asset = str(arc.assetPath)
                    if not asset.lower().split(":SDF_FORMAT_ARGS:")[0].endswith("." + MTLX_EXTENSION):
                        continue
                    # A reference on an ancestor (e.g. to </MaterialX/Materials>) reaches this prim by its name.
                    name = (_name_under_materials(arc.primPath, prim.GetName()) if node == prim
                            else prim.GetName())
                    return MaterialXSource(os.path.abspath(spec.layer.ComputeAbsolutePath(asset)), name,
                                           "authored-reference")
        node = node.GetParent()
    return None


def usd_overrides(prim: Any) -> list[str]:
    """Attributes of the material's shading prims authored outside the .mtlx layer: USD-side edits that the
    MaterialX import does not see (reported as a warning, never applied silently)."""
    found: list[str] = []
    stack = [prim]
    while stack:
        p = stack.pop()
        stack.extend(p.GetChildren())
        for attr in p.GetAuthoredAttributes():
            layers = [s.layer for s in attr.GetPropertyStack()]
            if layers and not _is_mtlx_layer(layers[0]) and attr.GetName().startswith(("inputs:", "outputs:")):
                found.append(str(attr.GetPath()))
    return found


# -- copying a node tree into the material Blender made -------------------------------------------------------
_NODE_BASE = frozenset(p.identifier for p in bpy.types.ShaderNode.bl_rna.properties)
_NODE_COMMON = ("label", "width", "hide", "mute", "use_custom_color", "color")


def _copy_struct(src: Any, dst: Any, skip: frozenset[str] = frozenset(), depth: int = 0) -> list[str]:
    """Copy the writable RNA properties of ``src`` onto ``dst``, and those of nested structs such as
    ``image_user`` or ``texture_mapping`` (two levels down); returns the properties that could not be set."""
    failed: list[str] = []
    for prop in src.bl_rna.properties:
        ident = prop.identifier
        if ident in skip or ident == "rna_type" or prop.type == "COLLECTION":
            continue
        if prop.is_readonly:
            if prop.type == "POINTER" and depth < 2:
                inner_src, inner_dst = getattr(src, ident), getattr(dst, ident, None)
                if inner_src is not None and inner_dst is not None and not isinstance(inner_src, bpy.types.ID):
                    failed += [f"{ident}.{f}" for f in _copy_struct(inner_src, inner_dst, depth=depth + 1)]
            continue
        value = getattr(src, ident)
        if getattr(prop, "is_array", False) or (prop.type in ("FLOAT", "INT", "BOOLEAN") and
                                                getattr(prop, "array_length", 0)):
            value = tuple(value)
        try:
            if getattr(dst, ident) != value:
                setattr(dst, ident, value)
        except (AttributeError, TypeError, ValueError, RuntimeError):
            failed.append(ident)
    return failed


def _copy_id_props(src: Any, dst: Any) -> None:
    for key in list(src.keys()):
        value = src[key]
        if hasattr(value, "to_dict"):
            value = value.to_dict()
        elif hasattr(value, "to_list"):
            value = value.to_list()
        dst[key] = value


def _copy_sockets(src_sockets: Any, dst_sockets: Any) -> None:
    dst_by_id = {s.identifier: s for s in dst_sockets}
    for s in src_sockets:
        d = dst_by_id.get(s.identifier)
        if d is None or not hasattr(s, "default_value") or not hasattr(d, "default_value"):
            continue
        value = s.default_value
        d.default_value = tuple(value) if hasattr(value, "__len__") and not isinstance(value, str) else value
        d.hide = s.hide


def copy_node_tree(src_tree: Any, dst_tree: Any) -> list[str]:
    """Replace ``dst_tree``'s content with a copy of ``src_tree``'s nodes and links (by socket identifier).

    Node properties are copied generically from RNA, so nodes of any type survive; returns warnings for
    properties that could not be copied."""
    warnings: list[str] = []
    dst_tree.nodes.clear()
    made: dict[str, Any] = {}
    for node in src_tree.nodes:
        new = dst_tree.nodes.new(node.bl_idname)
        new.name = node.name
        made[node.name] = new
        # node_tree, data_type, operation…: before the sockets, which some of them add or enable.
        failed = _copy_struct(node, new, skip=_NODE_BASE)
        for ident in _NODE_COMMON:
            setattr(new, ident, tuple(getattr(node, ident)) if ident == "color" else getattr(node, ident))
        _copy_id_props(node, new)
        _copy_sockets(node.inputs, new.inputs)
        _copy_sockets(node.outputs, new.outputs)
        warnings += [f"{src_tree.name}/{node.name}: property '{f}' not copied" for f in failed]
    for node in src_tree.nodes:
        if node.parent is not None:
            made[node.name].parent = made[node.parent.name]
    for link in src_tree.links:
        src_node, dst_node = made[link.from_node.name], made[link.to_node.name]
        out = next(s for s in src_node.outputs if s.identifier == link.from_socket.identifier)
        into = next(s for s in dst_node.inputs if s.identifier == link.to_socket.identifier)
        new_link = dst_tree.links.new(out, into)
        new_link.is_muted = link.is_muted
    flat = [0.0] * (2 * len(src_tree.nodes))
    src_tree.nodes.foreach_get("location", flat)
    # Nodes were created in the source's order, so one bulk write places them all (one tree update).
    dst_tree.nodes.foreach_set("location", flat)
    return warnings


# -- the import, once per document and stage ------------------------------------------------------------------
@dataclass
class _Imported:
    report: Any
    result: Any | None


_IMPORTS: dict[tuple[str, str], _Imported] = {}
messages: list[str] = []  # every message this hook printed, newest last (tests read it)


def _say(text: str) -> None:
    messages.append(text)
    print(f"MaterialX USD hook: {text}", file=sys.stderr)


def _stage_key(import_context: Any) -> str:
    # The session layer is anonymous and unique per opened stage: two imports of one file don't share a cache.
    stage = import_context.get_stage()
    return stage.GetSessionLayer().identifier if stage else ""


def _options() -> Any:
    """The add-on preferences' library and texture folders, as the import operator would use them; no light
    objects (the materials imported here are scratch copies for USD's own)."""
    import dataclasses

    from .preferences import import_options_from

    return dataclasses.replace(import_options_from(None, bpy.context), lights=False)


def _import_source(stage_key: str, source: MaterialXSource) -> _Imported:
    key = (stage_key, source.path)
    found = _IMPORTS.get(key)
    if found is not None:
        return found
    from ..imp.pipeline import import_materialx

    if not os.path.isfile(source.path):
        from ..context import ImportReport

        report = ImportReport(file=source.path, errors=[f"{source.path}: error: MaterialX document not found"])
        found = _Imported(report, None)
    else:
        report, result = import_materialx(source.path, _options())
        found = _Imported(report, result)
        if result is not None:
            for mat in result.materials.values():
                mat[SCRATCH_PROP] = 1
    for line in found.report.errors[:20]:
        _say(line)
    for line in found.report.warnings[:10]:
        _say(line)
    _IMPORTS[key] = found
    return found


def import_material(import_context: Any, bl_material: Any, usd_material: Any) -> bool:
    """Fill ``bl_material`` from the MaterialX document its USD material references. False (after printing
    why) when there is none or it can't be imported; Blender then falls back to its own conversion."""
    prim = usd_material.GetPrim()
    source = find_materialx_source(prim)
    if source is None:
        return False
    imported = _import_source(_stage_key(import_context), source)
    if imported.result is None:
        _say(f"{prim.GetPath()}: {source.path} could not be imported; Blender's own conversion is used")
        return False
    scratch = imported.result.materials.get(f"material:{source.material}")
    if scratch is None:
        names = ", ".join(sorted(k.split(":", 1)[1] for k in imported.result.materials)) or "none"
        _say(f"{source.path}: error: no material '{source.material}' (materials: {names}), needed by USD "
             f"material {prim.GetPath()}")
        return False
    for warning in copy_node_tree(scratch.node_tree, compat.material_tree(bl_material)):
        _say(warning)
    _copy_id_props(scratch, bl_material)
    del bl_material[SCRATCH_PROP]
    bl_material["mtlx_usd_source"] = json.dumps({"file": source.path, "material": source.material,
                                                 "found_by": source.found_by})
    overrides = usd_overrides(prim)
    if overrides:
        _say(f"{prim.GetPath()}: {len(overrides)} USD-authored override(s) of the MaterialX document are not "
             f"applied: {', '.join(overrides[:5])}")
    return True


def remove_scratch_materials(stage_key: str | None = None) -> int:
    """Remove the importer's own copies (already copied into Blender's materials) and forget the cache entries
    of a stage (all stages when None). Returns how many materials were removed."""
    removed = 0
    for key in [k for k in _IMPORTS if stage_key is None or k[0] == stage_key]:
        _IMPORTS.pop(key)
    for mat in [m for m in bpy.data.materials if m.get(SCRATCH_PROP) and m.users == 0]:
        bpy.data.materials.remove(mat)
        removed += 1
    return removed


class MaterialXUSDHook(bpy.types.USDHook):
    """Import USD materials that reference MaterialX documents, nested nodegraphs kept as nested node groups"""

    bl_idname = "materialx_nested_usd"
    bl_label = "MaterialX Nested Bridge"
    bl_description = "USD materials referencing .mtlx documents are imported with nested node groups"

    @staticmethod
    def material_import_poll(import_context, usd_material) -> bool:
        try:
            return find_materialx_source(usd_material.GetPrim()) is not None
        except Exception as exc:  # a hook error must never stop the USD import
            _say(f"{usd_material.GetPath()}: could not inspect the material ({type(exc).__name__}: {exc})")
            return False

    @staticmethod
    def on_material_import(import_context, bl_material, usd_material) -> bool:
        try:
            return import_material(import_context, bl_material, usd_material)
        except Exception as exc:
            _say(f"{usd_material.GetPath()}: MaterialX import failed ({type(exc).__name__}: {exc}); Blender's own "
                 "conversion is used")
            return False

    @staticmethod
    def on_import(import_context) -> bool:
        try:
            remove_scratch_materials(_stage_key(import_context))
        except Exception as exc:
            _say(f"cleanup after the USD import failed ({type(exc).__name__}: {exc})")
            return False
        return True


def pxr_available() -> bool:
    """Can ``pxr`` be imported? Without it Blender aborts on USD import/export while a hook is registered."""
    return compat.pxr_importable()


def register() -> bool:
    """Register the hook when it is safe to (see the module docstring); returns whether it was registered.

    Where a hook still registered at interpreter exit hangs the process (4.5's bpy module, after any USD import
    or export: compat.usd_hook_must_unregister_before_exit), it is also unregistered at exit, so a script that
    never calls unregister() still ends."""
    if not pxr_available():
        return False
    bpy.utils.register_class(MaterialXUSDHook)
    if compat.usd_hook_must_unregister_before_exit():
        atexit.unregister(_unregister_class)  # once, however often register() runs
        atexit.register(_unregister_class)
    return True


def _unregister_class() -> None:
    if MaterialXUSDHook.is_registered:
        bpy.utils.unregister_class(MaterialXUSDHook)


def unregister() -> None:
    _unregister_class()
    remove_scratch_materials()
