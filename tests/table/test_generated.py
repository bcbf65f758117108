"""exp/generated.py on gathered records (no Blender): which trees are rewritten with which texture space."""

from __future__ import annotations

from mtlx_bridge.addon.exp.generated import rewrite_generated
from mtlx_bridge.addon.exp.records import GNode, GSocket, GTree

A = ((0.0, 0.0, 0.0), (1.0, 2.0, 0.5))
B = ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))


def _noise_group() -> GTree:
    noise = GNode("Noise", "ShaderNodeTexNoise", inputs=[GSocket("Vector", "Vector", "VECTOR"),
                                                         GSocket("Scale", "Scale", "VALUE", 5.0)],
                  outputs=[GSocket("Fac", "Fac", "VALUE", from_kind="VALUE")])
    out = GNode("Group Output", "NodeGroupOutput", inputs=[GSocket("Fac", "Fac", "VALUE", links=[("Noise", "Fac")])])
    return GTree("noise", "group", nodes=[noise, out])


def _material(name: str) -> GTree:
    group = GNode("Group", "ShaderNodeGroup", group="noise", outputs=[GSocket("Fac", "Fac", "VALUE",
                                                                              from_kind="VALUE")])
    return GTree(name, "material", nodes=[group])


def _trees():
    return {"material:a": _material("a"), "material:b": _material("b"), "noise": _noise_group()}


def _multiply_add(tree: GTree) -> GNode:
    return next(n for n in tree.nodes if n.bl_idname == "ShaderNodeVectorMath")


def test_a_group_reached_from_one_space_is_written_with_it():
    trees = _trees()
    asked = []
    warnings = rewrite_generated(trees, lambda: asked.append(1) or ({"a": [A], "b": [A]}, []))
    assert warnings == [] and asked == [1]
    noise = trees["noise"]
    vector = noise.node("Noise").input("Vector")
    made = _multiply_add(noise)
    assert vector.links == [(made.name, "Vector")]
    assert made.input("Vector_001").value == (0.5, 0.25, 1.0)  # 1 / (2 size)
    assert made.input("Vector_002").value == (0.5, 0.5, 0.5)  # 1/2 - location / (2 size)
    coord = noise.node(made.input("Vector").links[0][0])
    assert coord.bl_idname == "ShaderNodeTexCoord" and coord.output("Object").from_kind == "VECTOR"


def test_differing_spaces_are_warned_and_the_first_is_written():
    trees = _trees()
    warnings = rewrite_generated(trees, lambda: ({"a": [A], "b": [B]}, ["object 'x': deformed"]))
    assert any("node group 'noise'" in w and "differ" in w for w in warnings), warnings
    assert "object 'x': deformed" in warnings
    assert _multiply_add(trees["noise"]).input("Vector_001").value == (0.5, 0.25, 1.0)


def test_no_users_leaves_the_trees_and_nothing_is_asked_without_generated():
    trees = _trees()
    assert rewrite_generated(trees, lambda: ({"a": [], "b": []}, ["deformed"])) == []
    assert not trees["noise"].node("Noise").input("Vector").links
    linked = _trees()
    linked["noise"].node("Noise").input("Vector").links = [("Group Input", "Vector")]
    assert rewrite_generated(linked, lambda: (_ for _ in ()).throw(AssertionError("asked"))) == []
