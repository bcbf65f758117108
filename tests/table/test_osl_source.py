"""The OSL fallback without Blender: composing a nodedef's shader from its library's genosl source
(addon/table/osl_source.py), and the plan pass choosing the nodes (addon/imp/osl_plan.py). That the sources
compile is checked with Cycles' own compiler in tests/bpy/test_osl_fallback.py."""

from __future__ import annotations

import re

import pytest


@pytest.fixture(scope="module")
def lib():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _compose(lib, name: str):
    from mtlx_bridge.addon.table.osl_source import compose

    return compose(lib.nodedefs[name])


def _signature(source: str, shader: str) -> str:
    return source[source.index(f"shader {shader}("):source.index("\n)\n{")]


def test_file_implementation_is_inlined_and_called_with_the_nodedef_ports(lib):
    shader = _compose(lib, "ND_worleynoise2d_vector2")
    source = shader.source
    assert "#include" not in source and "#pragma once" not in source
    assert source.count("// ---- mx_funcs.h") == 1 and "// ---- vector2.h" in source  # each include, once
    assert "mx_worleynoise2d_vector2.osl" in shader.implementation
    # The function from the library file, called with the inputs in nodedef order, then the output.
    assert "void mx_worleynoise2d_vector2(vector2 texcoord, float jitter, int style, output vector2 result)" in source
    assert "mx_worleynoise2d_vector2(mxin_texcoord, mxin_jitter, mxin_style, mxout_out);" in source
    # A vector2 travels as a vector socket with z = 0, both ways.
    signature = _signature(source, shader.name)
    assert re.search(r"^\s*vector texcoord = vector\(0\.0, 0\.0, 0\.0\),$", signature, re.M)
    assert "float jitter = 1.0" in signature and "int style = 0" in signature
    assert "output vector out = vector(0)" in signature
    assert "out = vector(mxout_out.x, mxout_out.y, 0);" in source
    assert [(p.port, p.ident, p.socket_type) for p in shader.inputs] == [
        ("texcoord", "texcoord", "NodeSocketVector"), ("jitter", "jitter", "NodeSocketFloat"),
        ("style", "style", "NodeSocketInt")]
    assert shader.text_name == "ND_worleynoise2d_vector2.osl"


def test_four_channel_ports_get_a_companion_parameter(lib):
    shader = _compose(lib, "ND_noise3d_vector4")
    ins = {p.port: p for p in shader.inputs}
    outs = {p.port: p for p in shader.outputs}
    assert list(ins) == ["amplitude", "amplitude.w", "pivot", "position"]
    assert ins["amplitude.w"].ident == "amplitude__w" and ins["amplitude.w"].default == 1.0
    assert ins["amplitude"].default == (1.0, 1.0, 1.0)
    assert list(outs) == ["out", "out.w"] and outs["out.w"].socket_type == "NodeSocketFloat"
    signature = _signature(shader.source, shader.name)
    # The label keeps the companion's socket name when Blender's own Script Node Update rebuilds the sockets.
    assert 'float amplitude__w = 1.0 [[ string label = "amplitude.w" ]]' in signature
    assert "vector4 mxin_amplitude = vector4(amplitude[0], amplitude[1], amplitude[2], amplitude__w);" in shader.source
    assert "out__w = mxout_out.w;" in shader.source


def test_inline_sourcecode_is_expanded(lib):
    shader = _compose(lib, "ND_splitlr_color4")
    assert "mxout_out = mix(mxin_valuel, mxin_valuer, aastep(mxin_center, mxin_texcoord.x));" in shader.source
    assert "color4 mxin_valuel = color4(valuel, valuel__w);" in shader.source
    assert "{{" not in shader.source and "sourcecode" in shader.implementation


def test_nodedefs_a_script_node_cant_carry_are_refused_with_the_reason(lib):
    from mtlx_bridge.addon.table.osl_source import OslSourceError, unsupported_reason

    assert "matrix33" in unsupported_reason(lib.nodedefs["ND_transpose_matrix33"])
    assert "surfaceshader" in unsupported_reason(lib.nodedefs["ND_standard_surface_surfaceshader"])
    assert "reads the renderer's state" in unsupported_reason(lib.nodedefs["ND_position_vector3"])
    with pytest.raises(OslSourceError, match="ND_transpose_matrix33"):
        _compose(lib, "ND_transpose_matrix33")


def _plan(text: str, approximate: str):
    from mtlx_bridge.addon.context import ImportContext, ImportOptions
    from mtlx_bridge.addon.imp.osl_plan import apply_approximate, definition_preference
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_string

    library = load_library()
    options = ImportOptions(approximate=approximate)
    plan = plan_document(read_string(text, "osl.mtlx"), library, definition_preference(library, options))
    ctx = ImportContext("osl.mtlx", options)
    lines, converted = apply_approximate(plan, ctx, library)
    return plan, ctx, lines, converted


DOC = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <constant name="amp" type="vector4"><input name="value" type="vector4" value="1, 2, 3, 4" /></constant>
    <noise3d name="n" type="vector4">
      <input name="amplitude" type="vector4" nodename="amp" />
    </noise3d>
    <worleynoise3d name="w" type="vector3" />
    <sin name="exact" type="float"><input name="in" type="float" value="0.5" /></sin>
    <output name="o" type="vector4" nodename="n" />
    <output name="o3" type="vector3" nodename="w" />
  </nodegraph>
</materialx>
"""


def test_the_plan_pass_turns_approximate_and_placeholder_nodes_into_osl_nodes():
    plan, ctx, lines, converted = _plan(DOC, "osl")
    graph = plan.tree("G")
    nodes = {n.name: n for n in graph.nodes}
    assert nodes["n"].kind == "osl" and nodes["w"].kind == "osl" and nodes["exact"].kind == "recipe"
    assert nodes["n"].recipe is None and nodes["w"].group is None and nodes["w"].label == ""
    assert {c["nodedef"] for c in converted} == {"ND_noise3d_vector4", "ND_worleynoise3d_vector3"}
    assert set(ctx.cache["osl_shaders"]) == {"ND_noise3d_vector4", "ND_worleynoise3d_vector3"}
    links = {(lk.from_node, lk.from_port, lk.to_node, lk.to_port) for lk in graph.links}
    assert ("amp", "out.w", "n", "amplitude.w") in links and ("n", "out.w", "__group_output__", "o.w") in links
    # The position input is read from the geometry by the plan's helper, as for the native recipe.
    assert any(lk[2:] == ("n", "position") for lk in links) and any(lk[2:] == ("w", "position") for lk in links)
    # The placeholder's group, its warning and its unsupported entry are gone; the report names both nodes.
    assert not plan.unsupported and not any(t.props.get("mtlx_placeholder") for t in plan.trees)
    assert not [i for i in plan.issues if i.name_path in ("G/n", "G/w")]
    assert "renders only in Cycles on the CPU or with OptiX" in lines[0]
    assert "G/w: ND_worleynoise3d_vector3 imported as OSL (Script node, text 'ND_worleynoise3d_vector3.osl')" in lines


def test_native_leaves_the_plan_alone():
    plan, ctx, lines, converted = _plan(DOC, "native")
    nodes = {n.name: n for n in plan.tree("G").nodes}
    assert (nodes["n"].kind, nodes["w"].kind) == ("recipe", "recipe")  # worley vector3: approximate natively
    assert lines == [] and converted == [] and "osl_shaders" not in ctx.cache
    assert plan.unsupported == []


COLOUR_NOISE = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <noise2d name="c" type="color3"><input name="amplitude" type="vector3" value="1, 0.5, 2" /></noise2d>
    <output name="o" type="color3" nodename="c" />
  </nodegraph>
</materialx>
"""


def test_a_colour_noise_becomes_its_definition_around_an_osl_vector_noise():
    """MaterialX implements the colour noises as graphs around the vector ones: with "osl" the node is that
    graph, whose vector noise is a Script node, instead of the approximate native recipe."""
    plan, _, _, converted = _plan(COLOUR_NOISE, "osl")
    (node,) = plan.tree("G").nodes[-1:]
    assert node.name == "c" and node.kind == "group" and node.group == "mx/ND_noise2d_color3"
    inner = [n for n in plan.tree("mx/ND_noise2d_color3").nodes if n.kind == "osl"]
    assert [n.props["mtlx_nodedef"] for n in inner] == ["ND_noise2d_vector3"]
    assert [c["nodedef"] for c in converted] == ["ND_noise2d_vector3"]
    native = _plan(COLOUR_NOISE, "native")[0]
    assert next(n for n in native.tree("G").nodes if n.name == "c").kind == "recipe"
