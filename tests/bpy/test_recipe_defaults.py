"""A one-node recipe is a bare Blender node, and an input the document leaves unset keeps that node's socket
default. So every such socket must start at the nodedef's default, either because Blender's default is the
same or because the recipe fixes it: `plus` with no `mix` once rendered only its `bg`, since the Vector Math
socket it maps to starts at 0 where MaterialX's `mix` defaults to 1. Checked for every library nodedef whose
recipe is one node, against the sockets of a real Blender node.
"""

from __future__ import annotations

import pytest

from tests.bpy.harness import bridge, reset_blender

pytestmark = pytest.mark.bpy
TOLERANCE = 1e-6


# The channels of a MaterialX type a socket holds (a vector2's z and a colour's alpha carry nothing).
CHANNELS = {"vector2": 2, "color3": 3, "vector3": 3}


def _close(a, b, channels: int | None) -> bool:
    a = tuple(a) if hasattr(a, "__len__") else (a,)
    b = tuple(b) if hasattr(b, "__len__") else (b,)
    n = min(len(a), len(b), channels or len(a))
    return len(a) == len(b) and all(abs(float(x) - float(y)) <= TOLERANCE for x, y in zip(a[:n], b[:n], strict=True))


def test_single_node_recipes_start_at_the_nodedef_defaults():
    bridge()
    import bpy
    from mtlx_bridge.addon.imp.sockets import fit_value
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.values import parse_value

    reset_blender()
    lib = load_library()
    tree = bpy.data.node_groups.new("defaults", "ShaderNodeTree")
    nodes: dict[tuple, object] = {}
    wrong: list[str] = []
    checked = 0
    for nd in lib.nodedefs.values():
        rec = recipe_for(nd)
        if rec is None or not rec.is_single or rec.hook:
            continue  # multi-node recipes start their group interface at the nodedef defaults (plan.py)
        bnode = rec.nodes[0]
        key = (bnode.bl_idname, tuple(sorted(bnode.props.items())))
        if key not in nodes:
            node = tree.nodes.new(bnode.bl_idname)
            for prop, value in bnode.props.items():
                setattr(node, prop, value)
            nodes[key] = node
        node = nodes[key]
        sockets = {s.identifier: s for s in node.inputs}
        for name, refs in rec.inputs.items():
            port = lib.nodedef_input(nd, name)
            if port is None or "value" not in port.attrs or port.get("defaultgeomprop") or len(refs) != 1:
                continue
            ident = refs[0][1]
            sock = sockets.get(ident)
            if sock is None or not hasattr(sock, "default_value"):
                continue
            current = sock.default_value
            width = len(current) if hasattr(current, "__len__") else 0
            try:
                expected = fit_value(port.type, parse_value(port.type, port.attrs["value"]), width)
            except Exception:  # a value the socket can't hold (a string): not a socket default
                continue
            effective = fit_value(None, bnode.defaults[ident], width) if ident in bnode.defaults else current
            checked += 1
            if not _close(effective, expected, CHANNELS.get(port.type)):
                wrong.append(f"{nd.name}.{name} -> {bnode.bl_idname}.{ident}: starts at "
                             f"{tuple(effective) if width else effective}, nodedef default {expected}")
    print(f"\n{checked} unset-input defaults of one-node recipes checked")
    assert checked > 300
    assert wrong == [], "\n".join(wrong)
