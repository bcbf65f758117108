"""Gather Blender node trees into plain records (records.py): the first step of export (gather -> natives ->
unmap -> write, run by passes.py).

The records hold no bpy handles, so everything after this is pure Python and testable without Blender. Trees
are walked with an explicit work list, so groups nested to any depth are gathered once each; a group used twice
is gathered once and instanced twice. A node's RNA properties are recorded by the names the table reads
(``table.reverse.selecting_props``): there is no list of them here to keep in step with the recipes.
"""

from __future__ import annotations

import os
from collections.abc import Collection, Iterable

from .records import GInterfaceSocket, GNode, GSocket, GTree, Record, SocketValue, Trees

_SKIP_SOCKETS = frozenset({"__extend__"})
_VALUE_ON_OUTPUT = frozenset({"ShaderNodeValue", "ShaderNodeRGB"})  # their value is an output's default_value


def default_props() -> frozenset[str]:
    """The selecting properties for the default library (what gather records when not told)."""
    from ...mtlx_core.library import load_library
    from ..table.reverse import selecting_props

    return selecting_props(load_library())


def _plain(value: object) -> SocketValue:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    try:
        return tuple(float(v) for v in value)
    except TypeError:
        return None


def _custom(id_or_node) -> Record:
    out: Record = {}
    for key in id_or_node.keys():  # noqa: SIM118 (bpy ID properties iterate only through keys())
        if key.startswith("mtlx_"):
            value = id_or_node[key]
            out[key] = value.to_dict() if hasattr(value, "to_dict") else value
    return out


_LUT_STEPS = 256  # Cycles samples ramps and curves at i / 256, i = 0..256 (table/reverse_graph.TABLE_SIZE entries)
_CURVES = {"ShaderNodeRGBCurve": 4, "ShaderNodeVectorCurve": 3, "ShaderNodeFloatCurve": 1}


def _lut(node) -> dict | None:
    """The table Cycles renders a Color Ramp or a curves node with (it never evaluates them directly): 257
    samples, so the export can be the same table lookup in every interpolation mode."""
    if node.bl_idname == "ShaderNodeValToRGB":
        ramp = node.color_ramp
        # The stops bound the ramp's polynomial pieces (table/reverse_graph.polynomial_pieces).
        return {"interpolate": ramp.interpolation != "CONSTANT",
                "samples": [tuple(ramp.evaluate(i / _LUT_STEPS)) for i in range(_LUT_STEPS + 1)],
                "interpolation": ramp.interpolation, "stops": sorted(float(e.position) for e in ramp.elements)}
    count = _CURVES.get(node.bl_idname)
    if count is None:
        return None
    mapping = node.mapping
    mapping.initialize()
    curves = list(mapping.curves)[:count]
    lo = min(c.points[0].location[0] for c in curves)
    hi = max(c.points[-1].location[0] for c in curves)
    samples = []
    for i in range(_LUT_STEPS + 1):
        t = lo + i / _LUT_STEPS * (hi - lo)
        if count == 4:  # RGB Curves: the combined curve first, then each channel's
            samples.append(tuple(mapping.evaluate(curves[c], mapping.evaluate(curves[3], t)) for c in range(3)))
        else:
            samples.append(tuple(mapping.evaluate(c, t) for c in curves))
    return {"samples": samples, "min_x": lo, "max_x": hi, "extrapolate": mapping.extend == "EXTRAPOLATED"}


# Which selecting props each node class has, per set of props, kept for the process: an RNA hasattr for each
# of the ~50 props of every node type was a tenth of a small export even once per gather. A class's RNA
# properties are fixed while it is registered; a class registered again is a new key.
_HAS: dict[tuple[str, ...], dict[type, list[str]]] = {}


def _gather_node(node, into: dict[int, list], out_of: dict[int, list], props: Iterable[str],
                 has: dict[type, list[str]] | None = None) -> GNode:
    """One node's record. ``has``: the props each node class has, filled as nodes are met."""
    g = GNode(node.name, node.bl_idname, node.label, (float(node.location[0]), float(node.location[1])))
    own = has.get(type(node)) if has is not None else None
    if own is None:
        own = [prop for prop in props if hasattr(node, prop)]
        if has is not None:
            has[type(node)] = own
    for prop in own:
        value = getattr(node, prop)
        g.props[prop] = value if isinstance(value, (str, bool, int, float)) else getattr(value, "name", value)
    g.custom = _custom(node)
    for sock in node.inputs:
        if sock.identifier in _SKIP_SOCKETS:
            continue
        gs = GSocket(sock.identifier, sock.name, sock.type, _plain(getattr(sock, "default_value", None)),
                     sock.enabled)
        live = into.get(sock.as_pointer(), [])
        gs.links = [(lk.from_node.name, lk.from_socket.identifier) for lk in live]
        gs.from_kind = live[0].from_socket.type if live else ""
        g.inputs.append(gs)
    for sock in node.outputs:
        if sock.identifier not in _SKIP_SOCKETS:
            held = _plain(sock.default_value) if node.bl_idname in _VALUE_ON_OUTPUT else None
            out = GSocket(sock.identifier, sock.name, sock.type, held, sock.enabled)
            # What the output feeds: the reverse table picks a nodedef whose output type fits it.
            feeds = out_of.get(sock.as_pointer())
            out.from_kind = feeds[0].to_socket.type if feeds else ""
            g.outputs.append(out)
    if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None:
        g.group = node.node_tree.name
    g.lut = _lut(node)
    if node.bl_idname == "ShaderNodeTexImage" and node.image is not None:
        img = node.image
        import bpy

        # A '//' path is relative to the .blend file: export needs the file itself.
        g.image = {"filepath": img.filepath, "colorspace": img.colorspace_settings.name, "source": img.source,
                   "abspath": os.path.normpath(bpy.path.abspath(img.filepath, library=img.library))}
    return g


def gather_tree(tree, name: str, kind: str, custom: Record, props: Collection[str] | None = None,
                has: dict[type, list[str]] | None = None) -> tuple[GTree, list]:
    """One tree; returns it and the node groups it instances (to gather next). ``props``: the RNA properties to
    record (by default ``default_props()``); ``has``: which of them each node class has (``_HAS``: an RNA
    type's properties are the same for every node of it)."""
    props = sorted(default_props() if props is None else props)
    gt = GTree(name, kind, custom)
    if kind == "group":
        for item in tree.interface.items_tree:
            if item.item_type != "SOCKET":
                continue
            gt.interface.append(GInterfaceSocket(item.identifier, item.name, item.in_out, item.socket_type,
                                                 _plain(getattr(item, "default_value", None))))
    # NodeSocket.links walks every link of the tree (bpy's Python property, O(links) per socket): index the
    # live links once per tree, in the order sock.links gives them.
    into: dict[int, list] = {}
    out_of: dict[int, list] = {}
    for lk in tree.links:
        if not lk.is_muted:
            into.setdefault(lk.to_socket.as_pointer(), []).append(lk)
            out_of.setdefault(lk.from_socket.as_pointer(), []).append(lk)
    for links in into.values():
        links.sort(key=lambda lk: lk.multi_input_sort_id, reverse=True)
    children = []
    has = _HAS.setdefault(tuple(props), {}) if has is None else has
    for node in tree.nodes:
        gt.nodes.append(_gather_node(node, into, out_of, props, has))
        if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None:
            children.append(node.node_tree)
    return gt, children


def gather(materials=(), groups=(), props: Collection[str] | None = None) -> Trees:
    """Gather materials and node groups, and every group they use, each once. Keys: material names prefixed
    with ``material:``, group datablock names as they are. ``props``: the RNA properties to record (the
    passes give ``selecting_props`` of their library; by default the default library's)."""
    props = sorted(default_props() if props is None else props)
    _colour_conversion()
    out: Trees = {}
    work: list = []
    has = _HAS.setdefault(tuple(props), {})
    for mat in materials:
        if mat.node_tree is None:
            continue
        gt, children = gather_tree(mat.node_tree, mat.name, "material", _custom(mat), props, has)
        out[f"material:{mat.name}"] = gt
        work.extend(children)
    work.extend(groups)
    while work:
        group = work.pop()
        if group.name in out:
            continue
        gt, children = gather_tree(group, group.name, "group", _custom(group), props, has)
        out[group.name] = gt
        work.extend(children)
    return out


def _colour_conversion() -> None:
    """Give the table this Blender's XYZ -> scene linear conversion (the Wavelength node's colours go through it,
    and Blender 4.5's differs from 5.x's by up to 5e-4 per entry): the scene linear colour of each XYZ axis."""
    import mathutils

    from ..table import reverse_textures3

    reverse_textures3.set_xyz_to_scene_linear([tuple(mathutils.Color(v).from_xyz_d65_to_scene_linear())
                                               for v in ((1, 0, 0), (0, 1, 0), (0, 0, 1))])
