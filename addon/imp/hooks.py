"""Build hooks (bpy): the few things a declarative recipe can't say, such as loading an image datablock.

A recipe names its hook (``Recipe.hook``, a string); ``HOOKS`` at the bottom of this module is the one list
of hook bodies, so the table never imports bpy or this module. A hook runs once per built node, after the
recipe made it and set its socket values, before any link is made: ``fn(node, plan_node, ctx)`` with the
import's ``ImportContext`` (folders, options, warnings).

The plan records string and filename inputs (which can't be sockets) in
``plan_node.props["mtlx_strings"]`` (see strings.py ``_property_value``).

A multi-node recipe is one group shared by every node of a nodedef, so a hook that must change something
inside it for one instance gives that instance a *variant*: a copy of the group, itself shared by every
instance needing the same change (``_variant``). Swapping a group node's tree for a copy with the same
interface keeps its sockets (identifiers are copied), so the links made afterwards still land.

Hooks never fail an import: what Blender can't represent is a warning (``ctx.warn``).
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import re
from collections.abc import Callable, Iterable

import bpy

from ...mtlx_core.values import MtlxValueError, parse_value
from ..context import ImportContext, is_shared_group
from ..table.colorspaces import image_colorspace
from ..table.families.color import FRAME_HOOK, TIME_HOOK
from ..table.families.geometry import BLENDER_SPACE, SPACE_HOOK
from ..table.families.math_more import TRANSFORM_HOOK
from ..table.families.shading import HOOK as SHADING_HOOK
from ..table.families.texture import IMAGE_HOOK
from ..table.image_exact import EXACT_HOOK
from ..table.images import EXTENSIONS, INTERPOLATIONS
from ..table.tint import PUSHED, PUSHED_PROP, TINT_HOOK
from . import image_exact
from .plan import NodePlan
from .sockets import set_socket_value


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
    if tree is not None and is_shared_group(tree.name):
        return f"{tree.name}/{plan_node.name}"
    return plan_node.props.get("mtlx_name_path") or plan_node.name


def _variant(node: bpy.types.ShaderNodeGroup, key: str, edit: Callable[[bpy.types.ShaderNodeTree], None]):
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


def _check_index(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext, what: str) -> None:
    """MaterialX numbers UV sets and colour sets; Blender names them, and its nameless default is the active
    render one, which is MaterialX's index 0 on meshes whose first set is the render one."""
    entry = plan_node.values.get("index")
    index = int(entry[1]) if entry is not None else 0
    if index != 0:
        ctx.warn(f"{_where(plan_node, node)}: {what} index {index} can't be chosen by number in Blender; the "
                        "active render one is used (set its name on the node)")


# -- geometric nodes --------------------------------------------------------------------------------------------
def _uvmap(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    _check_index(node, plan_node, ctx, "colour set" if plan_node.category == "geomcolor" else "UV set")


def _space(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    """position/normal/tangent/bitangent/viewdirection: the recipe group transforms world space into the
    nodedef's default space; an instance asking for another space gets the variant converting to that one."""
    if plan_node.category in ("tangent", "bitangent"):
        _check_index(node, plan_node, ctx, "UV set")
    space = _string(plan_node, "space")
    if not space or node.node_tree is None or "xf" not in node.node_tree.nodes:
        return
    target = BLENDER_SPACE.get(space)
    if target is None:
        ctx.warn(f"{_where(plan_node, node)}: space '{space}' is not object, model or world; kept "
                        f"{node.node_tree.nodes['xf'].convert_to.lower()} space")
        return
    if node.node_tree.nodes["xf"].convert_to != target:
        _variant(node, target.lower(), lambda tree: setattr(tree.nodes["xf"], "convert_to", target))


def _geomprop(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    name = _string(plan_node, "geomprop")
    if not name:
        # measured: an Attribute node without a name reads 0 in Cycles but the active UV map in Eevee
        ctx.warn(f"{_where(plan_node, node)}: geompropvalue without a geomprop name reads nothing: 0 in Cycles, "
                 "the active UV map in Eevee (MaterialX gives its `default`)")
    node.attribute_name = name


# -- images -----------------------------------------------------------------------------------------------------
_TILE_TOKENS = ("<UDIM>", "<UVTILE>")
_TILE_PATTERNS = {"<UDIM>": r"\d{4}", "<UVTILE>": r"u\d+_v\d+"}


def _image(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext, exact: bool = False) -> None:
    """Load the file, then colour space, extension and interpolation. A file that isn't there (or no file)
    renders the node's ``default`` value, as MaterialX does (``default_image``); the document's file name stays
    in the node's record, so export writes the ``<image>`` as it was read. ``exact``: the node is the exact
    recipe's group (table/image_exact.py), whose per-image copy image_exact.configure sets; an sRGB file is
    loaded as Non-Color and decoded in its nodes, after the blend."""
    where = _where(plan_node, node)
    record = _strings(plan_node).get("file") or {}
    value = record.get("value") or ""
    out_type = (plan_node.interface[1].get("out") if plan_node.interface else None) or "color3"
    image, looked, decode = _load_image(value, record, out_type, where, ctx, exact) if value else (None, "", False)
    u, v = _string(plan_node, "uaddressmode", "periodic"), _string(plan_node, "vaddressmode", "periodic")
    if image is None:
        image = default_image(node, plan_node, out_type, value, looked, where, ctx)
        extension = "EXTEND"  # one pixel: every lookup is the default, whatever the address mode says
        u = v = "clamp"
    else:
        extension = _extension(plan_node, where, ctx, exact)
    filtertype = _string(plan_node, "filtertype", "linear")
    interpolation = INTERPOLATIONS.get(filtertype)
    if interpolation is None:
        ctx.warn(f"{where}: filtertype '{filtertype}' unknown; linear used")
        filtertype, interpolation = "linear", "Linear"
    for unsupported in ("layer", "framerange"):
        if _string(plan_node, unsupported):
            ctx.warn(f"{where}: image {unsupported} '{_string(plan_node, unsupported)}' is not applied")
    if exact:
        # Like the extension, the constant border comes from u's mode where the axes differ (warned above).
        constant = (u == "constant", v == "constant") if extension == "CLIP" else (False, False)
        key = f"exact|{image.name}|{extension}|{filtertype}|{int(constant[0])}{int(constant[1])}|{int(decode)}"
        _variant(node, key, lambda tree: image_exact.configure(tree, image, extension, filtertype, constant, decode))
        return

    def configure(textures) -> None:
        for tex in textures:
            tex.image, tex.extension, tex.interpolation = image, extension, interpolation

    if node.bl_idname == "ShaderNodeTexImage":
        configure([node])
        return
    # One texture node ("tex") for an image; hextiledimage reads the image thrice.
    _variant(node, f"{image.name}|{extension}|{interpolation}",
             lambda tree: configure([n for n in tree.nodes if n.bl_idname == "ShaderNodeTexImage"]))


def _image_exact(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    _image(node, plan_node, ctx, exact=True)


def _extension(plan_node, where: str, ctx: ImportContext, exact: bool = False) -> str:
    u = _string(plan_node, "uaddressmode", "periodic")
    v = _string(plan_node, "vaddressmode", "periodic")
    if u != v:
        ctx.warn(f"{where}: address modes differ per axis (u {u}, v {v}); Blender has one extension "
                        f"mode, u's is used")
    extension = EXTENSIONS.get(u)
    if extension is None:
        ctx.warn(f"{where}: address mode '{u}' unknown; periodic used")
        return "REPEAT"
    if (u == "constant" or v == "constant") and not (exact and _string(plan_node, "filtertype") != "cubic"):
        entry = plan_node.values.get("default")
        if entry is not None and any(float(c) != 0.0 for c in _components(entry[1])):
            ctx.warn(f"{where}: outside the image Blender's CLIP gives 0, not the `default` value")
    return extension


def _components(value) -> tuple:
    return tuple(value) if isinstance(value, (tuple, list)) else (value,)


def _load_image(value: str, record: dict, out_type: str, where: str, ctx: ImportContext, exact: bool = False):
    """(image or None, the path looked for, whether the nodes decode sRGB). ``exact``: an sRGB file loads as
    Non-Color, its decode done in the exact recipe's nodes after the blend; a linear colour space loads as it
    is (a matrix commutes with the blend); another curve (Display P3) is decoded per texel, before the blend."""
    path, found = _resolve(value, record, ctx)
    if "[" in value and "]" in value:
        ctx.warn(f"{where}: file name '{value}' may hold unresolved MaterialX tokens ([name])")
    colorspace, reason = image_colorspace(out_type, record.get("colorspace"), _available_colorspaces(ctx))
    if colorspace is None:
        ctx.warn(f"{where}: {reason}")
    decode = exact and colorspace == "sRGB"
    if decode:
        colorspace = _data_colorspace(ctx)
    elif exact and colorspace == "Display P3":
        ctx.warn(f"{where}: exact image filtering decodes Display P3 texels before the blend (only sRGB is "
                 "decoded in nodes)")
    if not found:
        return None, path, False  # the caller renders the node's default
    tiled = any(t in path for t in _TILE_TOKENS)
    requested = record.get("colorspace") or ""
    image = _existing(path, colorspace, requested, tiled)
    if image is not None:
        return image, path, decode
    image = bpy.data.images.load(found, check_existing=False)
    if tiled:
        image.source = "TILED"  # Blender finds the other tiles and puts the token back in filepath
    if colorspace is not None:
        image.colorspace_settings.name = colorspace
    image["mtlx_file"] = value
    image["mtlx_colorspace"] = requested
    return image, path, decode


def default_image(node: bpy.types.Node, plan_node: NodePlan, out_type: str, file: str, looked: str, where: str,
                  ctx: ImportContext) -> bpy.types.Image:
    """What a missing image renders: MaterialX gives the node's ``default`` input, so the texture node gets a
    one-pixel image of that value (generated, float, non-colour data: Cycles reads it back exactly, and a
    generated image needs no file to survive a save). One image per missing path and value."""
    value = _default_value(node, plan_node, where, ctx)
    rgba = _as_rgba(out_type, value)
    if min(rgba) < 0:
        ctx.warn(f"{where}: the image's default {value} has a negative channel; Blender's generated image "
                 "clamps it to 0")
    key = ",".join(f"{c:.9g}" for c in rgba)
    missing = os.path.normpath(looked) if looked else ""
    shown = f"{value}" if not isinstance(value, tuple) else ", ".join(f"{c:g}" for c in value)
    what = f"image file '{file}' not found (looked for {looked})" if file else "image has no file"
    ctx.warn(f"{where}: {what}; it renders the image's `default` ({shown}), as MaterialX does; export keeps "
             "the file name")
    for image in bpy.data.images:
        if (image.source == "GENERATED" and image.get("mtlx_default") == key
                and image.get("mtlx_missing", "") == missing):
            return image
    name = f"{os.path.basename(missing) or 'no file'} (missing: default {shown})"
    image = bpy.data.images.new(name, 1, 1, alpha=True, float_buffer=True)
    image.generated_type = "BLANK"
    image.generated_color = rgba
    image.colorspace_settings.name = _data_colorspace(ctx)
    image.alpha_mode = "CHANNEL_PACKED"  # colour and alpha independent, as MaterialX's default is
    image["mtlx_default"] = key
    if file:
        image["mtlx_file"] = file
        image["mtlx_missing"] = missing  # where it was looked for: put the file there and reimport to see it
    return image


def _default_value(node: bpy.types.Node, plan_node: NodePlan, where: str, ctx: ImportContext):
    """The image node's ``default``: its own value, else (inside a definition's per-instance group, where it is
    the definition's interface input) the instance's value, else the nodedef's default."""
    entry = plan_node.values.get("default")
    if entry is not None:
        return entry[1]
    tree = getattr(node, "id_data", None)
    bound = _bound_default(plan_node)
    if bound and tree is not None and is_shared_group(tree.name):
        held = _instance_value(tree, bound, where, ctx)
        if held is not None:
            return held
    if "default" in plan_node.interface_defaults:
        return plan_node.interface_defaults["default"]
    return 0.0


def _bound_default(plan_node) -> str:
    """The interface input the node's ``default`` reads (``interfacename``), from the element's recorded ports."""
    for kind, payload in json.loads(plan_node.props.get("mtlx_children") or "[]"):
        if kind == "input" and dict(payload).get("name") == "default":
            return dict(payload).get("interfacename") or ""
    return ""


def _instance_value(tree, name: str, where: str, ctx: ImportContext):
    """The value the instance a per-instance definition group stands for gives its input ``name``
    (``mx/<nodedef>/<instance path>``), else the group interface's default (the nodedef's)."""
    parts = tree.name.split("/", 2)
    instance = ctx.document.descendant(parts[2]) if ctx.document is not None and len(parts) == 3 else None
    port = instance.input(name) if instance is not None and hasattr(instance, "input") else None
    if port is not None and port.get("value") is not None and "interfacename" not in port.attrs:
        with contextlib.suppress(MtlxValueError):
            return parse_value(port.type, port.get("value"))
    if port is not None and any(a in port.attrs for a in ("nodename", "nodegraph", "interfacename")):
        ctx.warn(f"{where}: the image's `default` is connected ({instance.name_path}/{name}); a missing file "
                 "renders the nodedef's default instead")
    item = next((i for i in tree.interface.items_tree if i.item_type == "SOCKET" and i.in_out == "INPUT"
                 and i.name == name), None)
    held = getattr(item, "default_value", None)
    if held is None:
        return None
    return tuple(held) if hasattr(held, "__len__") else float(held)


def _as_rgba(out_type: str, value) -> tuple[float, float, float, float]:
    """The pixel whose channels the image recipe reads back as ``value``: colour and vector channels in order,
    a float in red (the float recipe reads red), alpha 1 unless the type has a fourth channel."""
    comps = [float(c) for c in _components(value)]
    if out_type == "float" or len(comps) == 1:
        comps = comps[:1] * 3
    comps = [*comps, 0.0, 0.0, 0.0][:3] + (comps[3:4] or [1.0])
    return tuple(comps)


def _data_colorspace(ctx: ImportContext) -> str:
    names = _available_colorspaces(ctx)
    return next((n for n in ("Non-Color", "Raw", "Linear Rec.709") if n in names), names[0])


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


def _resolve(value: str, record: dict, ctx: ImportContext) -> tuple[str, str | None]:
    """(absolute path to keep, existing file to load or None). A relative name is looked up in the folder of the
    document that set it (the plan's ``record["folder"]``: an included document's own folder), then in the
    import's document folder, then in the texture folders of the options (the "Texture Folders" preference);
    a UDIM/UVTILE name is found by its first tile. The first candidate is kept if none exists, so the path a
    user sees is the document-relative one."""
    folders = list(dict.fromkeys(f for f in (record.get("folder"), ctx.document_folder, *ctx.texture_folders) if f))
    candidates = [value] if os.path.isabs(value) else [os.path.join(f, value) for f in folders]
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


def _available_colorspaces(ctx: ImportContext) -> list[str]:
    """Blender's input colour space names (its OCIO config), read once per import."""
    names = ctx.cache.get("colorspaces")
    if names is None:
        prop = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"]
        names = ctx.cache["colorspaces"] = [item.identifier for item in prop.enum_items]
    return names


# -- application: live scene frame and time through drivers ------------------------------------------------------
# Shaders have no frame input in Blender 5.0 (no Scene Time shader node), so the recipe's Value node is driven by
# the scene: drivers re-evaluate on every frame change and in renders, and these simple expressions need no
# Python (they work with auto-run scripts disabled).
def _drive(node: bpy.types.Node, expression: str, scene_props: Iterable[str] = ()) -> None:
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


def _frame_driver(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    _drive(node, "frame")


def _time_driver(node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    _drive(node, "frame * fps_base / fps", ("render.fps", "render.fps_base"))


# -- shading: scatter_mode variants ------------------------------------------------------------------------------
def _shading(node: bpy.types.ShaderNodeGroup, plan_node: NodePlan, ctx: ImportContext) -> None:
    """Per instance: wire a scatter_mode variant of the shared group; swapping the group rebuilds the node's
    sockets, so its values and the nodedef defaults are written again."""
    mode = _string(plan_node, "scatter_mode", "R")
    if mode not in ("R", "T", "RT"):
        ctx.warn(f"{plan_node.name}: scatter_mode '{mode}' is not R, T or RT; using R")
    if mode not in ("T", "RT") or getattr(node, "node_tree", None) is None:
        return  # the shared group's interface already holds the nodedef defaults (plan.interface_defaults)

    def rewire(variant: bpy.types.ShaderNodeTree) -> None:
        weight, branch = variant.nodes.get("weight"), variant.nodes.get(mode)
        if weight is not None and branch is not None:
            target = next(s for s in weight.inputs if s.identifier == "Shader_001")
            variant.links.new(branch.outputs[0], target)

    _swap_variant(node, plan_node, f"scatter_{mode}", rewire)


def _swap_variant(node: bpy.types.ShaderNodeGroup, plan_node: NodePlan, key: str,
                  edit: Callable[[bpy.types.ShaderNodeTree], None]) -> None:
    """``_variant`` for a node whose values are already written: swapping node_tree rebuilds the sockets, so the
    nodedef defaults and the node's own values (which win) are written again."""
    _variant(node, key, edit)
    sockets = {s.name: s for s in node.inputs if s.identifier != "__extend__"}
    in_types = plan_node.interface[0] if plan_node.interface else {}
    defaults = {n: (in_types[n], v) for n, v in plan_node.interface_defaults.items() if n in in_types}
    for name, (mtype, value) in {**defaults, **plan_node.values}.items():
        if name in sockets:
            set_socket_value(sockets[name], mtype, value)


# -- closure tints: a multiply whose tint went into its closures passes them through ------------------------------
def _tint(node: bpy.types.ShaderNodeGroup, plan_node: NodePlan, ctx: ImportContext) -> None:
    """A closure-by-colour multiply whose tint imp/tint.py pushed into its closures: the variant of its group
    whose Mix Shader has factor 1 (the closure passes unchanged); in2 stays a socket, linked from the tint."""
    if plan_node.props.get(PUSHED_PROP) != PUSHED or getattr(node, "node_tree", None) is None:
        return

    def pass_through(variant: bpy.types.ShaderNodeTree) -> None:
        for mix in (n for n in variant.nodes if n.bl_idname == "ShaderNodeMixShader"):
            fac = next(s for s in mix.inputs if s.identifier == "Fac")
            for link in list(fac.links):
                variant.links.remove(link)
            fac.default_value = 1.0

    _swap_variant(node, plan_node, "tint_pushed", pass_through)


# -- transformpoint/vector/normal: spaces known per instance ------------------------------------------------------
_TRANSFORM_SPACES = {"model": "OBJECT", "object": "OBJECT", "world": "WORLD"}


def _transform_spaces(node: bpy.types.ShaderNodeGroup, plan_node: NodePlan, ctx: ImportContext) -> None:
    """fromspace/tospace are strings, known per instance only. Like MaterialX's code generators, a pair that
    isn't object<->world (the same space, an empty or unknown name) leaves the vector as it is."""
    spaces = []
    for port in ("fromspace", "tospace"):
        text = str(_string(plan_node, port)).strip()
        space = _TRANSFORM_SPACES.get(text.lower())
        if space is None and text:
            ctx.warn(f"{plan_node.name}: unknown {port} '{text}'; the vector is passed through")
        spaces.append(space)
    if None not in spaces and spaces[0] != spaces[1]:
        node.convert_from, node.convert_to = spaces
    else:
        # From a space to itself Eevee still normalizes a normal (measured: (0.3, 0.2, 0.1) reads (0.80, 0.53,
        # 0.27)), Cycles keeps it; as a vector both pass it through. (Muting passes a linked input through in
        # both, but gives 0 for an unlinked one in Cycles.)
        node.vector_type = "VECTOR"


Hook = Callable[[bpy.types.Node, NodePlan, ImportContext], None]
# The one list of build hooks, by the names recipes give them (Recipe.hook).
HOOKS: dict[str, Hook] = {
    "uvmap": _uvmap,
    SPACE_HOOK: _space,
    "geomprop": _geomprop,
    IMAGE_HOOK: _image,
    EXACT_HOOK: _image_exact,
    FRAME_HOOK: _frame_driver,
    TIME_HOOK: _time_driver,
    SHADING_HOOK: _shading,
    TRANSFORM_HOOK: _transform_spaces,
    TINT_HOOK: _tint,
}


def run(name: str, node: bpy.types.Node, plan_node: NodePlan, ctx: ImportContext) -> None:
    fn = HOOKS.get(name)
    if fn is None:
        raise KeyError(f"unknown build hook '{name}'")
    fn(node, plan_node, ctx)
