"""What differs between the Blenders the extension supports (4.5 LTS, 5.0, 5.3), in one place.

Every helper detects its feature from the running Blender (``hasattr``, RNA, a probe node in a scratch group),
and only where a difference is a behaviour with nothing to detect does it read ``bpy.app.version``, through
``_since`` below, with the versions it was measured on named in the docstring. Callers never compare versions
themselves. Measured on bpy 4.5.18 (CPython 3.11), 5.0.1 (3.11) and 5.3.1 (3.13), the PyPI bpy modules.

Probes that create nodes need a context where new datablocks may be made (an operator, a handler, the
importer), never ``register()`` or a draw callback; their answers are cached for the session.
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import bpy

SUPPORTED = ((4, 5), (5, 0), (5, 3))
_SCRATCH = ".mtlx_compat_probe"


def version() -> tuple[int, int, int]:
    """The running Blender's version, as ``bpy.app.version``."""
    return tuple(bpy.app.version[:3])


def _since(major: int, minor: int) -> bool:
    """The single place a version is compared: for behaviours with nothing to detect (see each caller)."""
    return version()[:2] >= (major, minor)


# -- materials and worlds --------------------------------------------------------------------------------------
def material_tree(material: bpy.types.Material) -> bpy.types.ShaderNodeTree:
    """The material's node tree, made if it has none.

    4.5: ``bpy.data.materials.new()`` (and the material the USD importer hands to ``on_material_import``) has
    ``node_tree is None`` until ``use_nodes = True``. 5.0 and 5.3: every material has a tree from the start and
    ``Material.use_nodes`` is deprecated (RNA ``is_deprecated``; to be removed). Used by imp/builder.py,
    blender/usd_hook.py (import_material) and tests/bpy/test_usd_hook.py (``tree.nodes`` on None in 4.5);
    tools/render.py, bench/export.py, test_ui.py and test_export_native.py test for None themselves. Sets
    ``use_nodes`` only when there is no tree, so 5.x never touches the deprecated property.
    """
    if material.node_tree is None:
        material.use_nodes = True
    return material.node_tree


def world_tree(world: bpy.types.World) -> bpy.types.ShaderNodeTree:
    """The world's node tree, made if it has none. 4.5: a new world has no tree (``use_nodes``); 5.0+: it has one.
    Bites: bench/fidelity_lib.py (``world.use_nodes = True``)."""
    if world.node_tree is None:
        world.use_nodes = True
    return world.node_tree


# -- node types and sockets ------------------------------------------------------------------------------------
def has_node_type(bl_idname: str) -> bool:
    """Whether this Blender has the shader node type.

    Only in 4.5: ShaderNodeCombineRGB/SeparateRGB/CombineHSV/SeparateHSV and ShaderNodeTexPointDensity (removed in
    5.0). Missing in 4.5: ShaderNodeRadialTiling (5.0+). New in 5.3: ShaderNodeRaycast, ShaderNodeShadowRaycast,
    ShaderNodeLightInfo/LightEvaluation/LightAccumulation. A recipe naming a missing type must fall back to its
    nodegraph expansion or a placeholder (table/ recipes, imp/builder.py ``group.nodes.new``).
    """
    cls = getattr(bpy.types, bl_idname, None)
    return isinstance(cls, type) and issubclass(cls, bpy.types.ShaderNode)


@functools.cache
def _node_sockets(bl_idname: str) -> tuple[frozenset[str], frozenset[str]]:
    """(input identifiers, output identifiers) of a fresh node of that type, from a probe in a scratch group."""
    if not has_node_type(bl_idname):
        return frozenset(), frozenset()
    group = bpy.data.node_groups.new(_SCRATCH, "ShaderNodeTree")
    try:
        node = group.nodes.new(bl_idname)
        return (frozenset(s.identifier for s in node.inputs), frozenset(s.identifier for s in node.outputs))
    except RuntimeError:  # a node type that can't live in a group (none of the supported ones today)
        return frozenset(), frozenset()
    finally:
        bpy.data.node_groups.remove(group)


def node_inputs(bl_idname: str) -> frozenset[str]:
    """The input socket identifiers a node type has in this Blender.

    Differences found (identifiers): ShaderNodeBsdfGlass and ShaderNodeBsdfMetallic have no "Thin Film Thickness"
    / "Thin Film IOR" in 4.5 (5.0+ do); ShaderNodeBsdfGlass gains "Anisotropy", "Rotation", "Tangent" in 5.3;
    ShaderNodeBsdfPrincipled gains "Thin Wall", "Transmission Dispersion Scale", "Transmission Dispersion Abbe
    Number" in 5.3; ShaderNodeAttribute and ShaderNodeVectorTransform gain "LightIndex" in 5.3. Bites on 4.5:
    imp/builder.py ``_recipe_group`` (``ins[ident]`` KeyError 'Thin Film Thickness' for dielectric_bsdf,
    conductor_bsdf, generalized_schlick_bsdf, so test_map_shading (10 tests), and the corpus/roundtrip tests of
    bsdf_graph, mix_bsdf, varying_ior, vertical_layering, multishaderoutput). A recipe should skip (and report)
    a feed into an input this returns no for.
    """
    return _node_sockets(bl_idname)[0]


def node_outputs(bl_idname: str) -> frozenset[str]:
    """The output socket identifiers a node type has. 4.5's Light Path has no "Portal Depth" output (5.0+)."""
    return _node_sockets(bl_idname)[1]


def has_input(bl_idname: str, identifier: str) -> bool:
    """``identifier in node_inputs(bl_idname)``; see node_inputs for the differences."""
    return identifier in node_inputs(bl_idname)


def socket(sockets: Iterable[bpy.types.NodeSocket], key: str) -> bpy.types.NodeSocket | None:
    """The socket whose identifier is `key`, else the first whose name is `key`, else None.

    4.5 names the factor sockets "Fac" (Mix Shader, MixRGB, Invert, Hue/Saturation, RGB Curves, Vector Curves,
    Color Ramp inputs; Fresnel, Attribute, Wireframe and the texture nodes' outputs) and Bright/Contrast's first
    input "Bright"; 5.0+ name them "Factor" and "Brightness". The identifiers ("Fac", "Bright") are the same in
    all three, so ``node.inputs["Factor"]`` (a name lookup) raises KeyError on 4.5 while ``socket(node.inputs,
    "Fac")`` works everywhere. Socket lookups in table/ and exp/ must use identifiers (most already do).
    """
    found = None
    for s in sockets:
        if s.identifier == key:
            return s
        if found is None and s.name == key:
            found = s
    return found


@functools.cache
def enum_items(bl_idname: str, prop: str) -> tuple[str, ...]:
    """The identifiers of a node type's enum property (a static RNA enum, read without making a node).

    Differences found: ShaderNodeVectorMath.operation gains ROUND in 5.3; ShaderNodeNormalMap gains ``convention``
    (OPENGL, DIRECTX) and ``base`` (ORIGINAL, DISPLACED; default DISPLACED) in 5.3 (absent before: empty tuple);
    ShaderNodeVectorTransform convert_from/convert_to and ShaderNodeAttribute.attribute_type gain LIGHT in 5.3;
    Principled/Subsurface subsurface_method gains RANDOM_WALK_LEGACY in 5.3; ShaderNodeTexSky.sky_type is
    PREETHAM, HOSEK_WILKIE, NISHITA in 4.5 and SINGLE_SCATTERING, MULTIPLE_SCATTERING, PREETHAM, HOSEK_WILKIE in
    5.0+. A recipe setting an enum value must check it (imp/builder.py ``_set_props``).
    """
    cls = getattr(bpy.types, bl_idname, None)
    prop_rna = cls.bl_rna.properties.get(prop) if cls is not None else None
    if prop_rna is None or prop_rna.type != "ENUM":
        return ()
    return tuple(item.identifier for item in prop_rna.enum_items)


@functools.cache
def interface_socket_types(tree_type: str = "ShaderNodeTree") -> frozenset[str]:
    """The socket types a group interface of `tree_type` accepts (``NodeTreeInterface.new_socket``).

    Shader trees: 4.5 NodeSocketFloat, Int, Bool, Vector, Color, Shader; 5.0 adds NodeSocketMenu, NodeSocketBundle,
    NodeSocketClosure; 5.3 adds NodeSocketString (strings could become sockets there, where the README keeps them
    in custom properties). Read from the error message of a deliberately wrong type, the only place RNA lists the
    dynamic enum; falls back to trying each known type.
    """
    group = bpy.data.node_groups.new(_SCRATCH, tree_type)
    try:
        try:
            group.interface.new_socket("probe", in_out="INPUT", socket_type="__none__")
        except TypeError as exc:
            text = str(exc)
            found = frozenset(t.strip(" '") for t in text[text.rfind("(") + 1:text.rfind(")")].split(","))
            if found and all(t.startswith("NodeSocket") for t in found):
                return found
        ok = set()
        for kind in ("Float", "Int", "Bool", "Vector", "Color", "String", "Menu", "Shader", "Bundle", "Closure"):
            try:
                group.interface.new_socket(kind, in_out="INPUT", socket_type=f"NodeSocket{kind}")
                ok.add(f"NodeSocket{kind}")
            except (TypeError, RuntimeError):
                pass
        return frozenset(ok)
    finally:
        bpy.data.node_groups.remove(group)


def max_group_nesting() -> int | None:
    """How many levels of nested node groups Cycles evaluates, or None for no limit seen.

    5.3.1: a chain of 101 nested groups renders right, at 102 and deeper the groups below level 101 silently
    evaluate as zero (no warning); 5.0.1 and 4.5.18 render 200 levels right. 5.1/5.2 were not measured (the
    limit is assumed from 5.1 on, where the bpy modules move to Python 3.13). Nothing to detect without a render,
    hence the version. The importer (imp/builder.py) warns when its groups nest deeper than this (the import
    itself is right; only Blender's evaluation stops); tests/bpy/test_hostile_import.py::
    test_deep_nesting_imports_and_renders checks the warning at 500 levels and the render at exactly 101.
    """
    return 101 if _since(5, 1) else None


def osl_texture_origin_at_top() -> bool:
    """Whether OSL's ``texture(file, s, t)`` in Cycles puts t = 0 at the top row of the image.

    4.5.18 and 5.0.1: yes (the OpenImageIO convention), so a MaterialX OSL host must set the generator's
    ``fileTextureVerticalFlip``; 5.3.1: no, t = 0 is the bottom row as in Blender's Image Texture node, and the
    flip turns the image upside down (measured with bench/fidelity.py's ND_image_color3 case on the 4x4
    samples/textures/checker.png: native_vs_osl 0.49 with the flip on 5.3, 0.0 without; 1.2e-7 with it on 4.5
    and 5.0, 0.49 without on 5.0). 5.1/5.2 were not measured (assumed from 5.1, as max_group_nesting). Nothing to
    detect without a render, hence the version. Bites: bench/fidelity_lib.py ``Reference._context``, hence
    tests/bpy/test_fidelity.py::test_exact_nodes_agree_on_every_computable_answer on 5.3.
    """
    return not _since(5, 1)


def cycles_reads_boolean_attributes() -> bool:
    """Whether Cycles' Attribute node reads a BOOLEAN mesh attribute right.

    4.5.18 does not: an all-True boolean point attribute on the exact-colour recipe's 4-vertex plane renders 1 in
    15 of the 16 pixels of a 4x4 render and 0 in the corner pixel (3, 0) (FLOAT and INT attributes on the same
    plane read right everywhere); 5.0.1 and 5.3.1 render 1 everywhere. Bites:
    tests/bpy/test_map_geometry.py::test_geompropvalue_reads_named_attribute[ND_geompropvalue_boolean] on 4.5.
    Nothing to detect without a render, hence the version; the importer warns for geompropvalue of type boolean
    (render_gap).
    """
    return _since(5, 0)


def render_gap(bl_idname: str, mtlx_type: str) -> str | None:
    """What Cycles in this Blender gets wrong for a recipe node of type `bl_idname` giving a MaterialX `mtlx_type`,
    or None. There is no better recipe on that version for these, so the importer builds the node (it exports
    back whole) and puts this in the report. Today: 4.5's Attribute node reads boolean attributes wrong in places
    (cycles_reads_boolean_attributes), for geompropvalue of type boolean."""
    if bl_idname == "ShaderNodeAttribute" and mtlx_type == "boolean" and not cycles_reads_boolean_attributes():
        return (f"Cycles in this Blender ({'.'.join(map(str, version()))}) reads boolean attributes wrong in places "
                "(True renders as 0 at some points); 5.0 and later read them right")
    return None


# -- colour management -----------------------------------------------------------------------------------------
def colorspace_names() -> tuple[str, ...]:
    """The colour spaces images can be read in (ColorManagedInputColorspaceSettings.name).

    4.5's config lacks ACEScc, ACEScct, "ACES 1.3 sRGB", "ACES 2.0 sRGB", Rec.2100-PQ/HLG and the scene_linear
    role name, and has "AgX Base Display P3/Rec.1886/Rec.2020". 5.3 adds many camera and encoded spaces (see
    EXTRA_COLORSPACES). Every name table/colorspaces.py maps to exists in all three.
    """
    prop = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"]
    return tuple(item.identifier for item in prop.enum_items)


def working_space() -> str:
    """Blender's scene-linear working space.

    5.0+: ``bpy.data.colorspace.working_space`` (Linear Rec.709, Linear Rec.2020 or ACEScg). 4.5 has no
    ``bpy.data.colorspace`` at all (AttributeError) and always works in Linear Rec.709 with its default config.
    tests/bpy/test_map_texture.py::test_colorspace_table_names_exist_in_blender reads it through here; any
    caller of table/colorspaces.working_space_differs should too.
    """
    settings = getattr(bpy.data, "colorspace", None)
    return getattr(settings, "working_space", None) or "Linear Rec.709"


def working_spaces() -> tuple[str, ...]:
    """The working spaces the user can choose (5.0+); 4.5: only Linear Rec.709."""
    settings = getattr(bpy.data, "colorspace", None)
    if settings is None:
        return ("Linear Rec.709",)
    return tuple(i.identifier for i in settings.bl_rna.properties["working_space"].enum_items)


# MaterialX colour spaces table/colorspaces.py lists as UNAVAILABLE, against the names 5.3's OCIO config adds.
# Candidates only: check each transfer function before mapping (Adobe RGB's is 563/256, not exactly 2.2).
EXTRA_COLORSPACES = {
    "g22_rec709": "Gamma 2.2 Encoded Rec.709",
    "g18_rec709": "Gamma 1.8 Encoded Rec.709",
    "g22_ap1": "Gamma 2.2 Encoded AP1",
    "adobergb": "Gamma 2.2 Encoded AdobeRGB",
    "lin_adobergb": "Linear Adobe RGB",
}


def extra_colorspace(materialx_name: str) -> str | None:
    """The Blender colour space for a MaterialX name that older configs lack, when this Blender has it (5.3:
    all of EXTRA_COLORSPACES; 4.5 and 5.0: none)."""
    name = EXTRA_COLORSPACES.get(materialx_name.strip().lower())
    return name if name is not None and name in colorspace_names() else None


# -- rendering -------------------------------------------------------------------------------------------------
def eevee_engine() -> str:
    """The EEVEE render engine identifier: "BLENDER_EEVEE_NEXT" in 4.5, "BLENDER_EEVEE" in 5.0+ (from the enum)."""
    items = [i.identifier for i in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items]
    return "BLENDER_EEVEE" if "BLENDER_EEVEE" in items else "BLENDER_EEVEE_NEXT"


# -- Blender's own Python packages: pxr, MaterialX, oslquery ---------------------------------------------------
def bundled_site_packages() -> Path:
    """Blender's own site-packages, where ``pxr``, ``MaterialX``, ``oslquery``, ``OpenImageIO`` and
    ``PyOpenColorIO`` live: ``bpy.utils.system_resource("PYTHON")/lib/pythonX.Y/site-packages``.

    X.Y is the running Python: python3.11 in 4.5 and 5.0, python3.13 in 5.3. In the bpy module that folder is
    not on ``sys.path`` (a Blender install has it there). tests/bpy/test_usd_hook.py finds ``pxr`` through
    this (it used to hard-code python3.11, so every pxr test skipped silently on 5.3).
    """
    python = "python{}.{}".format(*sys.version_info[:2])
    return Path(bpy.utils.system_resource("PYTHON")) / "lib" / python / "site-packages"


def pxr_importable() -> bool:
    """Whether ``pxr`` can be imported now (blender/usd_hook.py registers its hook only then: a registered
    USDHook without pxr aborts the process on USD import in 4.5.18, 5.0.1 and 5.3.1 alike). Bundled USD: 25.02
    in 4.5, 25.08 in 5.0, 26.08 in 5.3."""
    try:
        return importlib.util.find_spec("pxr") is not None
    except (ImportError, ValueError):
        return False


def usd_hook_must_unregister_before_exit() -> bool:
    """Whether a USDHook still registered when the interpreter exits hangs the process.

    4.5.18: after a USD import or export with a hook registered, the bpy module's process never exits (it hangs
    after "Not freed memory blocks", at 0% CPU) unless the hook class is unregistered first; 5.0.1 and 5.3.1 exit.
    Nothing to detect, hence the version. Callers that register the hook outside Blender (tests, addon/cli.py)
    should unregister it (e.g. ``atexit``) where this is True.
    """
    return not _since(5, 0)


USD_HOOK_CONTEXTS = {
    # what the contexts Blender passes to the hook offer, per version (dir() without dunders)
    "material_import_poll / on_material_import": ("get_stage", "import_texture"),  # 4.5, 5.0, 5.3
    "on_import": ("get_prim_map", "get_stage"),  # 4.5, 5.0, 5.3
    "on_material_export": ("export_texture", "get_stage"),  # 4.5, 5.0, 5.3
    "on_export": ("get_depsgraph", "get_stage"),  # 5.3 adds get_prim_map
}

# Operator property renames of wm.usd_import, 5.0 name -> 4.5 name.
_USD_IMPORT_RENAMES = {"import_subdivision": "import_subdiv", "property_import_mode": "attr_import_mode"}


def usd_import_kwargs(**kwargs: Any) -> dict[str, Any]:
    """``bpy.ops.wm.usd_import`` keyword arguments spelled for this Blender (pass 5.0 names).

    4.5 calls "import_subdivision" "import_subdiv" and "property_import_mode" "attr_import_mode" (and has a
    "filter_collada" the others lack). The hook method names (material_import_poll, on_material_import,
    on_import, on_export, on_material_export) are the same in all three; see USD_HOOK_CONTEXTS.
    """
    props = set(bpy.ops.wm.usd_import.get_rna_type().properties.keys())
    out = {}
    for key, value in kwargs.items():
        if key not in props and _USD_IMPORT_RENAMES.get(key) in props:
            key = _USD_IMPORT_RENAMES[key]
        out[key] = value
    return out


# -- MaterialX data libraries ----------------------------------------------------------------------------------
# The MaterialX each Blender bundles (its Python module in bundled_site_packages() reports it;
# bpy module: <bpy package>/lib/materialx/libraries). Their nodedefs differ: 1.39.2 lacks ND_fract_* (so
# `fract` imports as a placeholder on 4.5: test_map_math.py::test_spatial_graphs_match_per_pixel[fract-0]),
# 1.39.2/1.39.3 lack hextiledimage, fractal2d, latlongimage, gltf_anisotropy_image; all lack 1.39.5's flake2d/3d,
# extract_matrix33/44 and osl_set_ci. Counted nodedefs: 781, 787, 803, 808 (1.39.5). Because the core's library
# search takes Blender's copy before the MaterialX package, the coverage test measures a different denominator
# per version (test_coverage: 76.9% of 753 on 4.5, 77.1% of 759 on 5.0, 75.7% of 775 on 5.3, threshold 77%);
# with the 1.39.5 libraries every version gives 75.4% of 779.
BUNDLED_MATERIALX = {(4, 5): "1.39.2", (5, 0): "1.39.3", (5, 3): "1.39.4"}


def blender_materialx_libraries() -> Path | None:
    """The MaterialX data libraries this Blender ships, if found (bpy module: ``<bpy>/lib/materialx/libraries``;
    a Blender install: ``lib/materialx/libraries`` beside the binary, ``../Resources/lib/...`` on macOS)."""
    spec = importlib.util.find_spec("bpy")
    roots = []
    if spec is not None and spec.origin:
        roots.append(Path(spec.origin).parent / "lib" / "materialx" / "libraries")
    exe = Path(bpy.app.binary_path or sys.executable).resolve().parent
    roots += [exe / "lib" / "materialx" / "libraries", exe.parent / "Resources" / "lib" / "materialx" / "libraries"]
    return next((r for r in roots if (r / "stdlib" / "stdlib_defs.mtlx").is_file()), None)


def blender_materialx_version() -> str | None:
    """The version of the MaterialX this Blender bundles (BUNDLED_MATERIALX), None for an unmeasured one."""
    return BUNDLED_MATERIALX.get(version()[:2])


def extension_materialx_libraries() -> Path | None:
    """The MaterialX 1.39.5 libraries the built extension carries: ``<extension root>/mtlx_libraries`` (beside
    the package's ``__init__.py``; addon/build.py puts them there with VERSION and LICENSE). None in a work tree,
    where the core finds the MaterialX package's copy. Preferring these over Blender's own gives every Blender
    the same definitions."""
    root = Path(__file__).resolve().parents[2] / "mtlx_libraries"
    return root if (root / "stdlib" / "stdlib_defs.mtlx").is_file() else None


# -- extensions and assets -------------------------------------------------------------------------------------
def extension_asset_libraries() -> bool:
    """Whether extensions can carry asset libraries: 5.3 adds ``bpy.ops.extensions.package_asset_library_*``, the
    manifest's ``[asset_library]`` table and UserAssetLibrary.extension_id/remote_url; 4.5 and 5.0 have none (their
    validator doesn't know the table). Installing from a file (``extensions.package_install_files`` with
    ``enable_on_install``), ``bpy.utils.extension_path_user`` and the wheel selection by Python version are the
    same in all three. (``hasattr`` can't tell: ``bpy.ops`` answers any name, so this reads ``dir``.)"""
    return "package_asset_library_enable" in dir(bpy.ops.extensions)


@functools.cache
def has_string_sockets() -> bool:
    """Whether shader group interfaces take String sockets. 5.3: yes (links draw, save, reopen, Cycles renders);
    5.0 and 4.5: TypeError. Used by imp/pipeline.py (the plan's string_sockets, imp/strings.py)."""
    group = bpy.data.node_groups.new(_SCRATCH, "ShaderNodeTree")
    try:
        group.interface.new_socket("probe", in_out="INPUT", socket_type="NodeSocketString")
        return True
    except TypeError:
        return False
    finally:
        bpy.data.node_groups.remove(group)
