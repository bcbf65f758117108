"""Matrices without Blender: a matrix port as rows of sockets in the plan (imp/matrices.py), constant matrices
folded into values, the row recipes of every matrix nodedef (table/families/matrix.py) and the way back to one
matrix port (exp/unmap_matrix.py). tests/bpy/test_map_matrix.py builds, renders and exports them."""

from __future__ import annotations

import json
import random

import pytest

DOCUMENT = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <input name="M" type="matrix33" value="1, 2, 3, 4, 5, 6, 7, 8, 10" />
    <input name="Q" type="matrix44" value="1, 0, 0, 0.5, 0, 1, 0, 0.25, 0, 0, 1, 0.125, 0, 0, 0, 1" />
    <texcoord name="uv" type="vector2" />
    <convert name="uv3" type="vector3">
      <input name="in" type="vector2" nodename="uv" />
    </convert>
    <constant name="c" type="matrix33">
      <input name="value" type="matrix33" value="2, 0, 0.5, 0, 1, 0, 0.3, 0, 1" />
    </constant>
    <invertmatrix name="ci" type="matrix33">
      <input name="in" type="matrix33" nodename="c" />
    </invertmatrix>
    <transformmatrix name="folded" type="vector3">
      <input name="in" type="vector3" nodename="uv3" />
      <input name="mat" type="matrix33" nodename="ci" />
    </transformmatrix>
    <transpose name="through" type="matrix33">
      <input name="in" type="matrix33" interfacename="M" />
    </transpose>
    <transformmatrix name="linked" type="vector3">
      <input name="in" type="vector3" value="1, 2, 3" />
      <input name="mat" type="matrix33" nodename="through" />
    </transformmatrix>
    <creatematrix name="varying" type="matrix33" nodedef="ND_creatematrix_vector3_matrix33">
      <input name="in1" type="vector3" nodename="uv3" />
    </creatematrix>
    <determinant name="det" type="float">
      <input name="in" type="matrix33" nodename="varying" />
    </determinant>
    <transformmatrix name="valued" type="vector4">
      <input name="in" type="vector4" value="1, 2, 3, 4" />
      <input name="mat" type="matrix44" value="1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16" />
    </transformmatrix>
    <transformmatrix name="q" type="vector4">
      <input name="in" type="vector4" value="1, 2, 3, 4" />
      <input name="mat" type="matrix44" interfacename="Q" />
    </transformmatrix>
    <output name="o_folded" type="vector3" nodename="folded" />
    <output name="o_linked" type="vector3" nodename="linked" />
    <output name="o_det" type="float" nodename="det" />
    <output name="o_valued" type="vector4" nodename="valued" />
    <output name="o_q" type="vector4" nodename="q" />
    <output name="o_through" type="matrix33" nodename="through" />
  </nodegraph>
</materialx>
"""


def _library():
    from mtlx_bridge.mtlx_core.library import load_library

    return load_library()


def _plan(text: str = DOCUMENT):
    from mtlx_bridge.addon.imp.plan import plan_document
    from mtlx_bridge.mtlx_core.read import read_string

    return plan_document(read_string(text, "matrices.mtlx"), _library())


def test_row_sockets_are_never_ports_nor_fourth_channels():
    from mtlx_bridge.addon.table.types import is_companion, is_matrix_row, matrix_sockets

    assert matrix_sockets("m", "matrix33") == [("m", "vector3"), ("m.r1", "vector3"), ("m.r2", "vector3")]
    rows44 = matrix_sockets("m", "matrix44")
    assert [n for n, _ in rows44] == ["m", "m.w", "m.r1", "m.r1.w", "m.r2", "m.r2.w", "m.r3", "m.r3.w"]
    assert [t for _, t in rows44] == ["vector3", "float"] * 4
    assert [is_matrix_row(n) for n, _ in rows44] == [False, False, True, True, True, True, True, True]
    assert not any(is_companion(n) for n in ("m.r1", "m.r2", "m.r3"))  # a row is not a 4th channel
    assert not any(is_matrix_row(n) for n in ("m", "in1", "r1", "m.w", ".r1", "m.r4", "m.rr1"))


def test_graph_interfaces_carry_matrices_as_rows_with_their_defaults():
    plan = _plan()
    tree = plan.tree("G")
    sockets = {sp.name: (sp.socket_type, sp.default) for sp in tree.inputs}
    assert sockets["M"] == ("NodeSocketVector", (1.0, 2.0, 3.0))
    assert sockets["M.r2"] == ("NodeSocketVector", (7.0, 8.0, 10.0))
    assert sockets["Q.r1"] == ("NodeSocketVector", (0.0, 1.0, 0.0))
    assert sockets["Q.r1.w"] == ("NodeSocketFloat", 0.25)
    assert [sp.name for sp in tree.outputs if sp.name.startswith("o_through")] == [
        "o_through", "o_through.r1", "o_through.r2"]
    assert not plan.unsupported


def test_a_matrix_value_is_written_on_the_rows():
    node = next(n for n in _plan().tree("G").nodes if n.name == "valued")
    assert node.values["mat"] == ("vector3", (1.0, 2.0, 3.0))
    assert node.values["mat.w"] == ("float", 4.0)
    assert node.values["mat.r3"] == ("vector3", (13.0, 14.0, 15.0))
    assert node.values["mat.r3.w"] == ("float", 16.0)


def test_links_between_matrix_ports_are_one_per_row_socket():
    tree = _plan().tree("G")
    into = {(lk.from_node, lk.from_port, lk.to_port) for lk in tree.links if lk.to_node == "linked"}
    assert into == {("through", "out", "mat"), ("through", "out.r1", "mat.r1"), ("through", "out.r2", "mat.r2")}
    through = {(lk.from_node, lk.from_port, lk.to_port) for lk in tree.links if lk.to_node == "through"}
    assert len(through) == 3 and ("__group_input__", "M.r1", "in.r1") in through
    q = {(lk.from_port, lk.to_port) for lk in tree.links if lk.to_node == "q"}
    assert {("Q.r3.w", "mat.r3.w"), ("Q", "mat"), ("Q.w", "mat.w")} <= q and len(q) == 8


def test_a_constant_matrix_subgraph_is_folded_into_the_evaluators_value():
    from mtlx_bridge.addon.imp.matrices import FOLDED
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.read import read_string

    tree = _plan().tree("G")
    folded = next(n for n in tree.nodes if n.name == "folded")
    assert not [lk for lk in tree.links if lk.to_node == "folded" and lk.to_port.startswith("mat")]
    doc = read_string(DOCUMENT, "matrices.mtlx")
    want = Evaluator(doc, _library()).evaluate_path("G/ci").value
    rows = [folded.values[s][1] for s in ("mat", "mat.r1", "mat.r2")]
    assert [x for r in rows for x in r] == pytest.approx(want, abs=1e-12)
    assert json.loads(folded.props[FOLDED]).keys() == {"mat"}
    # Through a graph interface (the parent may set it) or from the surface: linked, not folded.
    for name in ("linked", "det"):
        node = next(n for n in tree.nodes if n.name == name)
        assert FOLDED not in node.props


def _matrix_nodedefs(lib):
    from mtlx_bridge.addon.table.families.matrix import has_matrix

    return [nd for nd in lib.nodedefs.values() if has_matrix(nd)]


def test_every_matrix_nodedef_has_a_row_recipe_matching_its_interface():
    """Each of the standard library's matrix nodedefs plans as a recipe whose sockets are exactly the row sockets
    (and companions) of its expanded interface: nothing fed that the group lacks, no output left unread."""
    from mtlx_bridge.addon.table.types import is_matrix

    lib = _library()
    nodedefs = _matrix_nodedefs(lib)
    assert len(nodedefs) >= 45
    for nd in nodedefs:
        outputs = nd.outputs()
        text = ('<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n'
                f'    <{nd.node} name="n" type="{outputs[0].type}" nodedef="{nd.name}" />\n'
                f'    <output name="out" type="{outputs[0].type}" nodename="n" />\n  </nodegraph>\n</materialx>\n')
        plan = _plan(text)
        assert not plan.unsupported, nd.name
        node = next(n for n in plan.tree("G").nodes if n.name == "n")
        ins, outs = node.interface
        assert not any(is_matrix(t) for t in (*ins.values(), *outs.values())), nd.name
        assert set(node.recipe.inputs) <= set(ins), (nd.name, set(node.recipe.inputs) - set(ins))
        assert set(node.recipe.outputs) == set(outs), (nd.name, set(outs) ^ set(node.recipe.outputs))
        assert node.recipe.exact, nd.name


_MATH = {"ADD": lambda a, b, c: a + b, "SUBTRACT": lambda a, b, c: a - b, "MULTIPLY": lambda a, b, c: a * b,
         "MULTIPLY_ADD": lambda a, b, c: a * b + c, "DIVIDE": lambda a, b, c: a / b}


class _Numbers:
    """The recipe builder's Math node, computed: runs families/matrix.py's entry formulas on numbers."""

    def math(self, op, a, b=None, c=None):
        return _MATH[op](a, b, c)


@pytest.mark.parametrize("n", [3, 4])
def test_determinant_and_cofactor_inverse_agree_with_gauss_jordan(n):
    from mtlx_bridge.addon.table.families import matrix
    from mtlx_bridge.mtlx_core import evaluate_ops

    entries = object.__new__(matrix._Entries)
    entries.b = _Numbers()
    rng = random.Random(13)
    for _ in range(50):
        flat = tuple(rng.uniform(-3, 3) for _ in range(n * n))
        rows = [list(flat[i * n:(i + 1) * n]) for i in range(n)]
        det, inverse = evaluate_ops._gauss_jordan(flat)
        got = (matrix._det33 if n == 3 else matrix._det44)(entries, rows)[0]
        assert got == pytest.approx(det, rel=1e-9, abs=1e-12)
        if abs(det) > 1e-3:
            assert [x for r in matrix._inverse(entries, rows) for x in r] == pytest.approx(inverse, rel=1e-7,
                                                                                       abs=1e-9)


def _gnode(values: dict[str, object], linked: str | None = None, custom: dict | None = None):
    from mtlx_bridge.addon.exp.records import GNode, GSocket

    sockets = [GSocket(name, name, "VECTOR" if not name.endswith(".w") else "VALUE", value,
                       links=[("src", "Vector")] if name == linked else []) for name, value in values.items()]
    return GNode("n", "ShaderNodeGroup", custom=custom or {}, inputs=sockets)


def test_export_reads_the_rows_back_as_one_matrix_port():
    from mtlx_bridge.addon.exp import unmap_matrix

    rows = {"mat": (1.0, 0.0, 0.0), "mat.r1": (0.0, 1.0, 0.0), "mat.r2": (0.0, 0.5, 1.0)}
    inputs = {name: name for name in rows}
    read = {"name": "mat", "type": "matrix33", "value": "1,0,0, 0,1,0, 0,0.5,1"}

    def connection(link):
        return {"nodename": link[0]}

    def replace(d, new):
        for key in ("nodename", "value", "output", "interfacename", "nodegraph"):
            d.pop(key, None)
        d.update(new)

    assert unmap_matrix.input_attrs(_gnode(rows), inputs, dict(read), connection, replace) == read  # as spelled
    edited = dict(rows, **{"mat.r2": (0.0, 0.25, 1.0)})
    out = unmap_matrix.input_attrs(_gnode(edited), inputs, dict(read), connection, replace)
    assert out["value"] == "1, 0, 0, 0, 1, 0, 0, 0.25, 1"
    assert unmap_matrix.input_attrs(_gnode(rows, linked="mat"), inputs, dict(read), connection, replace) == {
        "name": "mat", "type": "matrix33", "nodename": "src"}
    # Folded at import from a constant: the connection as read while the rows hold the folded value.
    folded = {"name": "mat", "type": "matrix33", "nodename": "ci"}
    custom = {"mtlx_matrix_folded": json.dumps({"mat": "1, 0, 0, 0, 1, 0, 0, 0.5, 1"})}
    assert unmap_matrix.input_attrs(_gnode(rows, custom=custom), inputs, dict(folded), connection,
                                    replace) == folded
    assert unmap_matrix.input_attrs(_gnode(edited, custom=custom), inputs, dict(folded), connection,
                                    replace)["value"] == "1, 0, 0, 0, 1, 0, 0, 0.25, 1"
    assert unmap_matrix.is_part("mat.r1") and unmap_matrix.is_part("mat.w") and not unmap_matrix.is_part("mat")


def test_export_reads_graph_inputs_and_unset_inputs_from_their_rows():
    from mtlx_bridge.addon.exp import unmap_matrix
    from mtlx_bridge.addon.exp.records import GInterfaceSocket, GTree

    names = ["Q", "Q.w", "Q.r1", "Q.r1.w", "Q.r2", "Q.r2.w", "Q.r3", "Q.r3.w"]
    rows = [(1.0, 0.0, 0.0), 0.0, (0.0, 1.0, 0.0), 0.0, (0.0, 0.0, 1.0), 0.0, (0.5, 0.25, 0.0), 1.0]
    kinds = ["NodeSocketFloat" if n.endswith(".w") else "NodeSocketVector" for n in names]
    tree = GTree("G", "group", interface=[GInterfaceSocket(n, n, "INPUT", k, v)
                                          for n, k, v in zip(names, kinds, rows, strict=True)])
    read = {"name": "Q", "type": "matrix44", "value": "1,0,0,0, 0,1,0,0, 0,0,1,0, 0.5,0.25,0,1"}
    attrs = dict(read)
    unmap_matrix.interface_value(attrs, tree, None)
    assert attrs == read  # the same numbers: the spelling as read
    tree.interface[7].default = 0.75
    unmap_matrix.interface_value(attrs, tree, None)
    assert attrs["value"] == "1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0.25, 0, 0.75"
    unset = {"name": "Z", "type": "matrix33"}
    zero = GTree("G", "group", interface=[GInterfaceSocket(n, n, "INPUT", "NodeSocketVector", (0.0, 0.0, 0.0))
                                          for n in ("Z", "Z.r1", "Z.r2")])
    unmap_matrix.interface_value(unset, zero, None)
    assert "value" not in unset  # unset and zero, as Blender holds an input read without a value
    identity = {"mat": (1.0, 0.0, 0.0), "mat.r1": (0.0, 1.0, 0.0), "mat.r2": (0.0, 0.0, 1.0)}
    inputs = {n: n for n in identity}
    default = "1,0,0, 0,1,0, 0,0,1"
    assert not unmap_matrix.edited(_gnode(identity), inputs, "mat", "matrix33", default)
    assert unmap_matrix.edited(_gnode(dict(identity, mat=(2.0, 0.0, 0.0))), inputs, "mat", "matrix33", default)
