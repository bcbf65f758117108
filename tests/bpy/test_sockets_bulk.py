"""The builder's one-call value writes (imp/sockets.write_inputs) give every socket what one write per socket
gives, on the layouts that take the bulk path and on those that must not (an integer first input, a Shader
input), and the imported node keeps the values through a save and reload."""

from __future__ import annotations

import pytest

from tests.bpy.harness import bridge, reset_blender


def _values(node) -> list[float]:
    """Every input value, channels flattened (pytest.approx compares flat lists)."""
    flat: list[float] = []
    for s in node.inputs:
        if hasattr(s, "default_value"):
            v = s.default_value
            flat += [float(c) for c in v] if hasattr(v, "__len__") else [float(v)]
    return flat


def _group_node(socket_types: list[str]):
    import bpy

    inner = bpy.data.node_groups.new("inner", "ShaderNodeTree")
    for i, t in enumerate(socket_types):
        inner.interface.new_socket(f"s{i}", in_out="INPUT", socket_type=t)
    outer = bpy.data.node_groups.new("outer", "ShaderNodeTree")
    node = outer.nodes.new("ShaderNodeGroup")
    node.node_tree = inner
    return outer, node


# (socket types, MaterialX values by input index, what each socket reads afterwards)
CASES = {
    "float first, mixed widths": (
        ["NodeSocketFloat", "NodeSocketInt", "NodeSocketBool", "NodeSocketColor", "NodeSocketVector"],
        {0: ("float", 2.5), 1: ("integer", 7), 2: ("boolean", True), 3: ("color3", (0.25, 0.5, 0.75)),
         4: ("vector2", (4.0, 5.0))},
        [2.5, 7, 1, 0.25, 0.5, 0.75, 1.0, 4.0, 5.0, 0.0]),
    "integer first (one write per socket)": (
        ["NodeSocketInt", "NodeSocketFloat", "NodeSocketColor"],
        {0: ("integer", 3), 1: ("float", 0.125), 2: ("float", 0.5)},
        [3, 0.125, 0.5, 0.5, 0.5, 1.0]),
    "a Shader input (one write per socket)": (
        ["NodeSocketFloat", "NodeSocketShader", "NodeSocketVector"],
        {0: ("float", 1.5), 2: ("float", 2.0)},
        [1.5, 2.0, 2.0, 2.0]),
}


@pytest.mark.parametrize("case", CASES)
def test_one_call_writes_what_single_writes_write(case):
    bridge()
    from mtlx_bridge.addon.imp.sockets import set_socket_value, socket_layout, write_inputs

    types, values, expected = CASES[case]
    reset_blender()
    _tree, node = _group_node(types)
    layout = socket_layout(node)
    assert layout.bulk == (case == "float first, mixed widths")
    write_inputs(node, layout, values)
    assert _values(node) == pytest.approx(expected)
    _tree, single = _group_node(types)  # a second pair of groups beside the first
    for index, (mtype, value) in values.items():
        set_socket_value(single.inputs[index], mtype, value)
    assert _values(single) == pytest.approx(_values(node))


def test_bulk_write_clamps_a_colour_as_a_single_write_does():
    """Colour sockets hold no negative channel either way (the plan feeds negative colours through a node)."""
    bridge()
    import bpy
    from mtlx_bridge.addon.imp.sockets import socket_layout, write_inputs

    reset_blender()
    tree = bpy.data.node_groups.new("t", "ShaderNodeTree")
    mix = tree.nodes.new("ShaderNodeMix")
    layout = socket_layout(mix)
    assert layout.bulk
    a_color = layout.inputs["A_Color"]
    write_inputs(mix, layout, {a_color: ("color3", (-1.0, 0.5, 2.0))})
    single = tree.nodes.new("ShaderNodeMix")
    single.inputs[a_color].default_value = (-1.0, 0.5, 2.0, 1.0)
    assert tuple(mix.inputs[a_color].default_value) == pytest.approx(tuple(single.inputs[a_color].default_value))


def test_imported_values_survive_a_save(tmp_path):
    """A Math node's values, written in one call, are in the reopened .blend."""
    bridge()
    import bpy
    from mtlx_bridge.addon.imp.pipeline import import_materialx, keep_imported

    doc = tmp_path / "values.mtlx"
    doc.write_text('<?xml version="1.0"?>\n<materialx version="1.39">\n<nodegraph name="g">\n'
                   '<input name="x" type="float" value="0.5" />\n'
                   '<multiply name="m" type="float">\n<input name="in1" type="float" interfacename="x" />\n'
                   '<input name="in2" type="float" value="3.25" />\n</multiply>\n'
                   '<output name="out" type="float" nodename="m" />\n</nodegraph>\n</materialx>\n')
    reset_blender()
    report, result = import_materialx(str(doc))
    assert result is not None, report.errors
    keep_imported(result)
    out = tmp_path / "values.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(out))
    bpy.ops.wm.open_mainfile(filepath=str(out))
    node = bpy.data.node_groups["g"].nodes["m"]
    assert node.operation == "MULTIPLY"
    assert node.inputs[1].default_value == pytest.approx(3.25)
