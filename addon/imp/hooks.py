"""Build hooks (bpy): the few things a declarative recipe can't say, such as loading an image datablock.

They register into the plain registry of addon/map/hooks.py.

A hook runs once per built node, after the recipe made it and set its socket values, before any link is made:
``fn(node, plan_node, warnings)``. The plan records string and filename inputs (which can't be sockets) in
``plan_node.props["mtlx_strings"]`` (see plan.py ``_property_value``).

A multi-node recipe is one group shared by every node of a nodedef, so a hook that must change something
inside it for one instance gives that instance a *variant*: a copy of the group, itself shared by every
instance needing the same change (``_variant``). Swapping a group node's tree for a copy with the same
interface keeps its sockets (identifiers are copied), so the links made afterwards still land.

Hooks never fail an import: what Blender can't represent is a warning appended to ``warnings``.
"""

from __future__ import annotations

import glob
import os
import re
import sys
from collections.abc import Callable, Iterable
from typing import Any

import bpy

from ..table.colorspaces import image_colorspace
from ..table.families.geometry import BLENDER_SPACE
from ..table.hooks import hook


# -- shared helpers ---------------------------------------------------------------------------------------------
def _strings(plan_node) -> dict[str, dict]:
    return plan_node.props.get("mtlx_strings") or {}


def _string(plan_node, name: str, default: str = "") -> str:
    record = _strings(plan_node).get(name)
    value = record.get("value") if record else None
    return value if value is not None else default


def _where(plan_node, node=None) -> str:
    """Where a warning points: the element's name path, or inside a definition's per-instance group (named
    ``mx/<nodedef>/<instance path>``) that group and the node, which says which instance it is."""
    tree = getattr(node, "id_data", None)
    if tree is not None and tree.name.startswith("mx/"):
        return f"{tree.name}/{plan_node.name}"
    return plan_node.props.get("mtlx_name_path") or plan_node.name


def _variant(node, key: str, edit: Callable[[Any], None]):
    """The group node's tree for this instance: ``node.node_tree`` itself when ``key`` is empty, else the copy
    made for ``key`` (made once per shared group and key, by ``edit`` on a fresh copy)."""
    shared = node.node_tree
    if not key:
        return shared
    base = shared.get("mtlx_variant_of") or shared.name
    name = f"{base}@{key}"
    variant = bpy.data.node_groups.get(name)
    if variant is None or variant.get("mtlx_variant_of") != base:
        variant = shared.copy()
        variant.name = name
        variant["mtlx_variant_of"] = base
        variant["mtlx_variant"] = key
        edit(variant)
    node.node_tree = variant
    return variant


def _check_index(node, plan_node, warnings: list[str], what: str) -> None:
    """MaterialX numbers UV sets and colour sets; Blender names them, and its nameless default is the active
    render one, which is MaterialX's index 0 on meshes whose first set is the render one."""
    entry = plan_node.values.get("index")
    index = int(entry[1]) if entry is not None else 0
    if index != 0:
        warnings.append(f"{_where(plan_node, node)}: {what} index {index} can't be chosen by number in Blender; the "
                        "active render one is used (set its name on the node)")


# -- geometric nodes --------------------------------------------------------------------------------------------
@hook("uvmap")
def _uvmap(node, plan_node, warnings: list[str]) -> None:
    _check_index(node, plan_node, warnings, "colour set" if plan_node.category == "geomcolor" else "UV set")


@hook("space")
def _space(node, plan_node, warnings: list[str]) -> None:
    """position/normal/tangent/bitangent/viewdirection: the recipe group transforms world space into the
    nodedef's default space; an instance asking for another space gets the variant converting to that one."""
    if plan_node.category in ("tangent", "bitangent"):
        _check_index(node, plan_node, warnings, "UV set")
    space = _string(plan_node, "space")
    if not space or node.node_tree is None or "xf" not in node.node_tree.nodes:
        return
    target = BLENDER_SPACE.get(space)
    if target is None:
        warnings.append(f"{_where(plan_node, node)}: space '{space}' is not object, model or world; kept "
                        f"{node.node_tree.nodes['xf'].convert_to.lower()} space")
        return
    if node.node_tree.nodes["xf"].convert_to != target:
        _variant(node, target.lower(), lambda tree: setattr(tree.nodes["xf"], "convert_to", target))


@hook("geomprop")
def _geomprop(node, plan_node, warnings: list[str]) -> None:
    name = _string(plan_node, "geomprop")
    if not name:
        warnings.append(f"{_where(plan_node, node)}: geompropvalue without a geomprop name reads nothing (0)")
    node.attribute_name = name


# -- images -----------------------------------------------------------------------------------------------------
EXTENSIONS = {"periodic": "REPEAT", "clamp": "EXTEND", "constant": "CLIP", "mirror": "MIRROR"}
INTERPOLATIONS = {"closest": "Closest", "linear": "Linear", "cubic": "Cubic"}
_TILE_TOKENS = ("<UDIM>", "<UVTILE>")
_TILE_PATTERNS = {"<UDIM>": r"\d{4}", "<UVTILE>": r"u\d+_v\d+"}


@hook("image")
def _image(node, plan_node, warnings: list[str]) -> None:
    """Load the file (or keep a missing one as a path), then colour space, extension and interpolation."""
    where = _where(plan_node, node)
    record = _strings(plan_node).get("file") or {}
    value = record.get("value") or ""
    out_type = (plan_node.interface[1].get("out") if plan_node.interface else None) or "color3"
    image = None
    if value:
        image = _load_image(value, record, out_type, where, warnings)
    else:
        warnings.append(f"{where}: image has no file; Blender shows its missing-texture colour, MaterialX the "
                        "`default` input")
    extension = _extension(plan_node, where, warnings)
    filtertype = _string(plan_node, "filtertype", "linear")
    interpolation = INTERPOLATIONS.get(filtertype)
    if interpolation is None:
        warnings.append(f"{where}: filtertype '{filtertype}' unknown; linear used")
        interpolation = "Linear"
    for unsupported in ("layer", "framerange"):
        if _string(plan_node, unsupported):
            warnings.append(f"{where}: image {unsupported} '{_string(plan_node, unsupported)}' is not applied")

    def configure(tex) -> None:
        tex.image = image
        tex.extension = extension
        tex.interpolation = interpolation

    if node.bl_idname == "ShaderNodeTexImage":
        configure(node)
        return
    key = f"{image.name if image else ''}|{extension}|{interpolation}"
    _variant(node, key, lambda tree: configure(tree.nodes["tex"]))


def _extension(plan_node, where: str, warnings: list[str]) -> str:
    u = _string(plan_node, "uaddressmode", "periodic")
    v = _string(plan_node, "vaddressmode", "periodic")
    if u != v:
        warnings.append(f"{where}: address modes differ per axis (u {u}, v {v}); Blender has one extension "
                        f"mode, u's is used")
    extension = EXTENSIONS.get(u)
    if extension is None:
        warnings.append(f"{where}: address mode '{u}' unknown; periodic used")
        return "REPEAT"
    if u == "constant" or v == "constant":
        entry = plan_node.values.get("default")
        if entry is not None and any(float(c) != 0.0 for c in _components(entry[1])):
            warnings.append(f"{where}: outside the image Blender's CLIP gives 0, not the `default` value")
    return extension


def _components(value) -> tuple:
    return tuple(value) if isinstance(value, (tuple, list)) else (value,)


def _load_image(value: str, record: dict, out_type: str, where: str, warnings: list[str]):
    path, found = _resolve(value, record)
    if "[" in value and "]" in value:
        warnings.append(f"{where}: file name '{value}' may hold unresolved MaterialX tokens ([name])")
    colorspace, reason = image_colorspace(out_type, record.get("colorspace"), _available_colorspaces())
    if colorspace is None:
        warnings.append(f"{where}: {reason}")
    tiled = any(t in path for t in _TILE_TOKENS)
    requested = record.get("colorspace") or ""
    image = _existing(path, colorspace, requested, tiled)
    if image is not None:
        return image
    if found:
        image = bpy.data.images.load(found, check_existing=False)
        if tiled:
            image.source = "TILED"  # Blender finds the other tiles and puts the token back in filepath
    else:
        warnings.append(f"{where}: image file '{value}' not found (looked for {path}); kept as a path (Blender "
                        "shows its missing-texture colour where MaterialX shows `default`)")
        image = bpy.data.images.new(os.path.basename(path) or "missing", 1, 1)
        image.source = "TILED" if tiled else "FILE"
        image.filepath = path
    if colorspace is not None:
        image.colorspace_settings.name = colorspace
    image["mtlx_file"] = value
    image["mtlx_colorspace"] = requested
    return image


def _existing(path: str, colorspace: str | None, requested: str, tiled: bool):
    """An image already loaded from this path in this colour space: the same file read as colour and as raw
    data must stay two datablocks, so Blender's check_existing (path only) isn't enough. A colour space Blender
    lacks (``colorspace`` None) matches images loaded for that same MaterialX name."""
    wanted = os.path.normpath(path)
    for image in bpy.data.images:
        if image.source not in ("FILE", "TILED") or (image.source == "TILED") != tiled:
            continue
        if os.path.normpath(bpy.path.abspath(image.filepath)) != wanted:
            continue
        if colorspace is None and image.get("mtlx_colorspace") == requested:
            return image
        if colorspace is not None and image.colorspace_settings.name == colorspace:
            return image
    return None


def _resolve(value: str, record: dict) -> tuple[str, str | None]:
    """(absolute path to keep, existing file to load or None). A relative name is looked up in the folder the
    plan records (``folder``: the document's), then in ``folders`` (extra texture folders), else the imported
    document's folder; a UDIM/UVTILE name is found by its first tile. The first candidate is kept if none
    exists, so the path a user sees is the document-relative one."""
    folders = [f for f in (record.get("folder"), *record.get("folders", ())) if f] or [_document_folder()]
    folders = [f for f in folders if f]
    candidates = [value] if os.path.isabs(value) else [os.path.join(f, value) for f in folders] or [value]
    candidates = [os.path.normpath(os.path.abspath(c)) for c in candidates]
    for path in candidates:
        found = _first_tile(path) if any(t in path for t in _TILE_TOKENS) else (path if os.path.isfile(path)
                                                                                 else None)
        if found:
            return path, found
    return candidates[0], None


def _first_tile(path: str) -> str | None:
    token = next(t for t in _TILE_TOKENS if t in path)
    head, tail = path.split(token, 1)
    pattern = re.compile(re.escape(os.path.basename(head)) + _TILE_PATTERNS[token] + re.escape(tail) + "$")
    tiles = sorted(p for p in glob.glob(glob.escape(head) + "*" + glob.escape(tail))
                   if pattern.match(os.path.basename(p)) and os.path.isfile(p))
    return tiles[0] if tiles else None


def _document_folder() -> str | None:
    """The folder of the document being imported, until the plan records it with each filename (see the
    report: ``record["folder"]``). Read from the running ``import_materialx(path)`` call: a stopgap."""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "import_materialx" and isinstance(frame.f_locals.get("path"), str):
            return os.path.dirname(os.path.abspath(frame.f_locals["path"]))
        frame = frame.f_back
    return None


_COLORSPACES: list[str] = []


def _available_colorspaces() -> list[str]:
    if not _COLORSPACES:
        prop = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"]
        _COLORSPACES.extend(item.identifier for item in prop.enum_items)
    return _COLORSPACES


# -- application: live scene frame and time through drivers ------------------------------------------------------
# Shaders have no frame input in Blender 5.0 (no Scene Time shader node), so the recipe's Value node is driven by
# the scene: drivers re-evaluate on every frame change and in renders, and these simple expressions need no
# Python (they work with auto-run scripts disabled).
def _drive(node: Any, expression: str, scene_props: Iterable[str] = ()) -> None:
    path = f'nodes["{_rna_escape(node.name)}"].outputs[0].default_value'
    tree = node.id_data
    tree.driver_remove(path)
    driver = tree.driver_add(path).driver
    driver.type = "SCRIPTED"
    for prop in scene_props:
        var = driver.variables.new()
        var.name = prop.rsplit(".", 1)[-1]
        var.type = "CONTEXT_PROP"
        var.targets[0].context_property = "ACTIVE_SCENE"
        var.targets[0].data_path = prop
    driver.expression = expression


def _rna_escape(name: str) -> str:
    return name.replace("\\", "\\\\").replace('"', '\\"')


@hook("scene_frame")
def _frame_driver(node: Any, plan_node: Any, warnings: list[str]) -> None:
    _drive(node, "frame")


@hook("scene_time")
def _time_driver(node: Any, plan_node: Any, warnings: list[str]) -> None:
    _drive(node, "frame * fps_base / fps", ("render.fps", "render.fps_base"))
