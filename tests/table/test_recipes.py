"""Recipes in the mapping table that need no Blender to check: what says why it is lossy. (Matrices, unsupported
until matrix.py, are checked by tests/table/test_matrix_plan.py.)

Pure Python (moved from tests/bpy/test_map_math.py, which still renders the recipes it builds).
"""

from __future__ import annotations


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def test_lossy_and_approximate_recipes_say_why():
    from mtlx_bridge.addon.table.recipe import recipe_for

    lib = _library()
    for name in ("ND_noise3d_color4", "ND_blur_color4", "ND_mix_surfaceshader", "ND_multiply_bsdfF",
                 "ND_mix_displacementshader", "ND_multiply_bsdfC", "ND_multiply_edfC"):
        recipe = recipe_for(lib.nodedefs[name])
        assert recipe is not None and not recipe.exact and recipe.note, name
    # a colour weight has no Blender equivalent: its luminance weights the closure, and the note says so
    assert "luminance" in recipe_for(lib.nodedefs["ND_multiply_bsdfC"]).note


def test_recipe_builder_wires_by_hand_and_by_expression_into_one_recipe():
    """The one builder takes both styles in one graph: a Math node wired by hand whose second operand is an
    expression, compiled into its own node and linked. The result is what recipe() freezes."""
    from mtlx_bridge.addon.table.recipe import Recipe, math, recipe
    from mtlx_bridge.addon.table.recipe_builder import RecipeBuilder
    from mtlx_bridge.addon.table.surface_exprs import I, op

    nd = _library().nodedefs["ND_add_float"]
    b = RecipeBuilder(nd)
    out = b.math("ADD", I("in1"), op("sqrt", I("in2")))
    got = b.recipe({"out": out})
    assert isinstance(got, Recipe) and not got.is_single
    want = recipe([math("n0", "ADD", {"Value": 0.0}), math("e1", "SQRT", {"Value": 0.0})],
                  {"in1": ["n0.Value"], "in2": ["e1.Value"]}, {"out": "n0.Value"}, [("e1.Value", "n0.Value_001")])
    assert got == want
    # An expression recipe (a group) leaves socket defaults to the group interface.
    grouped = RecipeBuilder(nd, input_defaults=False)
    assert grouped.recipe({"out": grouped.math("ADD", I("in1"), I("in2"))}).nodes[0].defaults == {}


def test_recipe_builder_refuses_what_blender_would_do_differently():
    import pytest
    from mtlx_bridge.addon.table.recipe_builder import RecipeBuilder
    from mtlx_bridge.addon.table.surface_exprs import I

    b = RecipeBuilder(_library().nodedefs["ND_add_vector3"])
    with pytest.raises(ValueError, match="float socket"):  # Blender would average the vector
        b.math("ADD", I("in1"), 1.0)
    b.node("ShaderNodeEmission", key="edf")
    with pytest.raises(ValueError, match="two recipe nodes"):
        b.node("ShaderNodeEmission", key="edf")
    with pytest.raises(ValueError, match="needs a note"):
        b.recipe({"out": ("edf", "Emission")}, exact=False)
