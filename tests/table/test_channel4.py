"""The 4th channel of color4/vector4 as a companion Float socket, without Blender: the recipes that carry it
(table/families/channel4.py) and the plan that gives every 4-channel port its companion (imp/channels.py).
tests/bpy/test_channel4_roundtrip.py builds, renders and exports them."""

from __future__ import annotations

import pytest

FOUR = ("color4", "vector4")
DOCUMENT = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodedef name="ND_sin_only4" node="sin">
    <input name="in" type="vector4" value="0, 0, 0, 0" />
    <output name="out" type="vector4" />
  </nodedef>
  <nodegraph name="G">
    <input name="fg" type="color4" value="0.2, 0.4, 0.6, 0.5" />
    <input name="v" type="vector4" value="1, 2, 3, 4" />
    <over name="merge" type="color4">
      <input name="fg" type="color4" interfacename="fg" />
      <input name="bg" type="color4" value="0.9, 0.1, 0.3, 0.75" />
    </over>
    <separate4 name="parts" type="multioutput">
      <input name="in" type="color4" nodename="merge" />
    </separate4>
    <sin name="wave" type="vector4" nodedef="ND_sin_only4">
      <input name="in" type="vector4" interfacename="v" />
    </sin>
    <output name="out" type="color4" nodename="merge" />
    <output name="alpha" type="float" nodename="parts" output="outa" />
    <output name="wave" type="vector4" nodename="wave" />
  </nodegraph>
</materialx>
"""


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _four_channel_nodedefs():
    from mtlx_bridge.addon.table.recipe import port_types

    for nd in _library().nodedefs.values():
        ins, outs = port_types(nd)
        if any(t in FOUR for t in (*ins.values(), *outs.values())):
            yield nd, ins, outs


def test_componentwise_recipes_carry_every_fourth_channel_and_are_exact():
    """A lifted recipe feeds every 4-channel input's companion and reads every 4-channel output's; it is exact
    wherever its 3-channel and float siblings are."""
    from mtlx_bridge.addon.table.families import channel4
    from mtlx_bridge.addon.table.recipe import recipe_for
    from mtlx_bridge.addon.table.types import companion

    lib = _library()
    lifted = 0
    for nd, ins, outs in _four_channel_nodedefs():
        if nd.node not in channel4.COMPONENTWISE:
            continue
        r = recipe_for(nd)
        assert r is not None or lib.implementation_graph(nd) is not None, nd.name
        if r is None or not any(companion(n) in r.outputs for n in outs):
            continue  # its nodegraph (overlay, safepower, switch), or the category's own lossy recipe
        lifted += 1
        assert {companion(n) for n, t in outs.items() if t in FOUR} <= set(r.outputs), nd.name
        assert {companion(n) for n, t in ins.items() if t in FOUR and n != "texcoord"} <= set(r.inputs), nd.name
        siblings = [channel4.sibling(nd, {"color4": "color3", "vector4": "vector3"}),
                    channel4.sibling(nd, {"color4": "float", "vector4": "float"})]
        known = [recipe_for(s) for s in siblings if s is not None and recipe_for(s) is not None]
        assert r.exact == all(k.exact for k in known), nd.name
    assert lifted >= 100


@pytest.mark.parametrize("name", ["ND_over_color4", "ND_in_color4", "ND_out_color4", "ND_mask_color4",
                                  "ND_matte_color4", "ND_disjointover_color4", "ND_premult_color4",
                                  "ND_unpremult_color4", "ND_combine4_vector4", "ND_separate4_color4",
                                  "ND_extract_vector4", "ND_combine2_vector4VV", "ND_luminance_color4",
                                  "ND_convert_color4_vector4", "ND_noise3d_vector4", "ND_image_color4"])
def test_channel_and_compositing_nodes_are_written_out(name):
    from mtlx_bridge.addon.table.recipe import port_types, recipe_for
    from mtlx_bridge.addon.table.types import companion

    nd = _library().nodedefs[name]
    r = recipe_for(nd)
    assert r is not None, name
    ins, outs = port_types(nd)
    for port, mtype in outs.items():
        assert (companion(port) in r.outputs) == (mtype in FOUR), (name, port)
    assert all(n in ins or n.removesuffix(".w") in ins for n in r.inputs), name
    assert r.exact or "noise" in name, r.note


def test_plan_gives_every_four_channel_port_a_companion():
    from mtlx_bridge.addon.imp.plan import GROUP_INPUT, GROUP_OUTPUT, plan_document
    from mtlx_bridge.mtlx_core.read import read_string

    plan = plan_document(read_string(DOCUMENT, "four.mtlx"), _library())
    assert not plan.unsupported
    g = plan.tree("G")
    assert [(s.name, s.socket_type, s.default) for s in g.inputs] == [
        ("fg", "NodeSocketColor", (0.2, 0.4, 0.6, 0.5)), ("fg.w", "NodeSocketFloat", 0.5),
        ("v", "NodeSocketVector", (1.0, 2.0, 3.0, 4.0)), ("v.w", "NodeSocketFloat", 4.0)]
    assert [s.name for s in g.outputs] == ["out", "out.w", "alpha", "wave", "wave.w"]
    links = {(lk.from_node, lk.from_port, lk.to_node, lk.to_port) for lk in g.links}
    assert {(GROUP_INPUT, "fg", "merge", "fg"), (GROUP_INPUT, "fg.w", "merge", "fg.w"),
            ("merge", "out", "parts", "in"), ("merge", "out.w", "parts", "in.w"),
            ("merge", "out", GROUP_OUTPUT, "out"), ("merge", "out.w", GROUP_OUTPUT, "out.w"),
            ("parts", "outa", GROUP_OUTPUT, "alpha")} <= links
    # A sin defined only for vector4 has no 3-channel and float siblings to lift: math.py's 3-channel recipe,
    # which names no companion, so no companion link reaches or leaves it.
    assert (GROUP_INPUT, "v", "wave", "in") in links and ("wave", "out", GROUP_OUTPUT, "wave") in links
    assert not [lk for lk in links if "wave" in (lk[0], lk[2]) and (lk[1].endswith(".w") or lk[3].endswith(".w"))]
    merge = next(n for n in g.nodes if n.name == "merge")
    assert merge.values["bg"] == ("color4", (0.9, 0.1, 0.3, 0.75)) and merge.values["bg.w"] == ("float", 0.75)
    assert merge.interface[0]["bg.w"] == "float" and merge.interface_defaults["bg.w"] == 0.0


def test_unmap_reads_the_fourth_component_from_the_companion():
    """Export joins the pair back into one port: the companion's value is the 4th component."""
    from mtlx_bridge.addon.exp.records import GInterfaceSocket, GTree
    from mtlx_bridge.addon.exp.unmap import _interface_type, _with_fourth

    tree = GTree("G", "group", interface=[GInterfaceSocket("S1", "c", "INPUT", "NodeSocketColor"),
                                          GInterfaceSocket("S2", "c.w", "INPUT", "NodeSocketFloat", 0.25),
                                          GInterfaceSocket("S3", "p", "INPUT", "NodeSocketVector")])
    assert _interface_type(tree.input_named("c"), tree.input_named("c.w")) == "color4"
    assert _interface_type(tree.input_named("p"), tree.input_named("p.w")) == "vector3"
    assert _with_fourth((0.1, 0.2, 0.3, 1.0), 0.25) == (0.1, 0.2, 0.3, 0.25)
    assert _with_fourth((0.1, 0.2, 0.3), None) == (0.1, 0.2, 0.3)
