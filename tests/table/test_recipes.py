"""Recipes in the mapping table that need no Blender to check: what is unsupported, and what says why it is lossy.

Pure Python (moved from tests/bpy/test_map_math.py, which still renders the recipes it builds).
"""

from __future__ import annotations


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def test_matrix_nodedefs_are_unsupported():
    from mtlx_bridge.addon.table.recipe import recipe_for, table

    lib = _library()
    matrix = [nd for c, e in table().items() if e.family == "math" for nd in lib.nodedefs_for(c)
              if any(p.type.startswith("matrix") for p in (*nd.inputs(), *nd.outputs()))]
    assert len(matrix) > 40
    for nd in matrix:
        if lib.implementation_graph(nd) is None:
            assert recipe_for(nd) is None, nd.name


def test_lossy_and_approximate_recipes_say_why():
    from mtlx_bridge.addon.table.recipe import recipe_for

    lib = _library()
    for name in ("ND_add_color4", "ND_magnitude_vector4", "ND_mix_surfaceshader", "ND_multiply_bsdfF",
                 "ND_mix_displacementshader"):
        recipe = recipe_for(lib.nodedefs[name])
        assert recipe is not None and not recipe.exact and recipe.note, name
    assert recipe_for(lib.nodedefs["ND_multiply_bsdfC"]) is None  # a colour weight has no Blender equivalent
