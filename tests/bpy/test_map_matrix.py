"""Matrices through Blender and back: a matrix port travels as its rows (imp/matrices.py: a Vector socket per row,
and a Float per row for a matrix44's 4th entries), a constant matrix is folded into row values at import, every
matrix nodedef renders as the core evaluates it, and export gives one matrix port back."""

from __future__ import annotations

import json

import pytest

from tests.bpy.harness import bridge, import_text, render_output, reset_blender

pytestmark = pytest.mark.bpy
SIZE = 4
TOLERANCE = 1e-5
# Inputs shared by the one-node-per-nodedef graph: matrices and vectors that vary over the surface (texcoord),
# well away from singular, so inverses and quotients stay small.
SOURCES = """
    <texcoord name="uv" type="vector2" />
    <separate2 name="uvs" type="multioutput">
      <input name="in" type="vector2" nodename="uv" />
    </separate2>
    <add name="u2" type="float">
      <input name="in1" type="float" nodename="uvs" output="outx" />
      <input name="in2" type="float" value="1.5" />
    </add>
    <multiply name="w3" type="float">
      <input name="in1" type="float" nodename="uvs" output="outx" />
      <input name="in2" type="float" value="3" />
    </multiply>
    <combine3 name="V3" type="vector3">
      <input name="in1" type="float" nodename="u2" />
      <input name="in2" type="float" value="0.3" />
      <input name="in3" type="float" nodename="uvs" output="outy" />
    </combine3>
    <combine4 name="V4" type="vector4">
      <input name="in1" type="float" nodename="u2" />
      <input name="in2" type="float" value="0.2" />
      <input name="in3" type="float" nodename="uvs" output="outy" />
      <input name="in4" type="float" value="0.1" />
    </combine4>
    <creatematrix name="M3" type="matrix33" nodedef="ND_creatematrix_vector3_matrix33">
      <input name="in1" type="vector3" nodename="V3" />
      <input name="in2" type="vector3" value="0.2, 1.1, -0.4" />
      <input name="in3" type="vector3" value="0.5, -0.3, 0.9" />
    </creatematrix>
    <creatematrix name="N3" type="matrix33" nodedef="ND_creatematrix_vector3_matrix33">
      <input name="in1" type="vector3" nodename="V3" />
      <input name="in2" type="vector3" value="0.1, 1.2, 0.2" />
      <input name="in3" type="vector3" value="-0.2, 0.3, 1.3" />
    </creatematrix>
    <creatematrix name="M4" type="matrix44" nodedef="ND_creatematrix_vector4_matrix44">
      <input name="in1" type="vector4" nodename="V4" />
      <input name="in2" type="vector4" value="0.1, 1.3, 0.2, -0.3" />
      <input name="in3" type="vector4" value="0.4, -0.2, 1.1, 0.2" />
      <input name="in4" type="vector4" value="0.3, 0.5, -0.4, 1.2" />
    </creatematrix>
    <creatematrix name="N4" type="matrix44" nodedef="ND_creatematrix_vector4_matrix44">
      <input name="in1" type="vector4" nodename="V4" />
      <input name="in2" type="vector4" value="-0.2, 0.9, 0.1, 0" />
      <input name="in3" type="vector4" value="0.1, 0, 1.2, 0.3" />
      <input name="in4" type="vector4" value="0.1, 0.2, 0.3, 1.1" />
    </creatematrix>"""
# Matrices in a chain: constants folded at import (c -> invertmatrix -> transpose into multiply's in2, k4 into
# divide's and add's in2), rows linked through a nested graph's interface, 33 and 44, vectors 2, 3 and 4 wide.
CHAIN = """<?xml version="1.0"?>
<materialx version="1.39">
  <nodegraph name="G">
    <input name="P" type="matrix33" value="1, 0.5, 0, 0, 1, 0, 0.25, 0, 1" />
    <transformmatrix name="tp" type="vector3">
      <input name="in" type="vector3" value="0.5, 1, 2" />
      <input name="mat" type="matrix33" interfacename="P" />
    </transformmatrix>
    <texcoord name="uv" type="vector2" />
    <separate2 name="uvs" type="multioutput">
      <input name="in" type="vector2" nodename="uv" />
    </separate2>
    <add name="u2" type="float">
      <input name="in1" type="float" nodename="uvs" output="outx" />
      <input name="in2" type="float" value="1.5" />
    </add>
    <combine3 name="r0" type="vector3">
      <input name="in1" type="float" nodename="u2" />
      <input name="in2" type="float" value="0.3" />
      <input name="in3" type="float" nodename="uvs" output="outy" />
    </combine3>
    <combine4 name="q0" type="vector4">
      <input name="in1" type="float" nodename="u2" />
      <input name="in2" type="float" value="0.2" />
      <input name="in3" type="float" nodename="uvs" output="outy" />
      <input name="in4" type="float" value="0.1" />
    </combine4>
    <creatematrix name="m" type="matrix33" nodedef="ND_creatematrix_vector3_matrix33">
      <input name="in1" type="vector3" nodename="r0" />
      <input name="in2" type="vector3" value="0.2, 1.1, -0.4" />
      <input name="in3" type="vector3" value="0.5, -0.3, 0.9" />
    </creatematrix>
    <creatematrix name="m4" type="matrix44" nodedef="ND_creatematrix_vector4_matrix44">
      <input name="in1" type="vector4" nodename="q0" />
      <input name="in2" type="vector4" value="0.1, 1.3, 0.2, -0.3" />
      <input name="in3" type="vector4" value="0.4, -0.2, 1.1, 0.2" />
      <input name="in4" type="vector4" value="0.3, 0.5, -0.4, 1.2" />
    </creatematrix>
    <creatematrix name="m34" type="matrix44" nodedef="ND_creatematrix_vector3_matrix44">
      <input name="in1" type="vector3" nodename="r0" />
      <input name="in4" type="vector3" value="0.1, 0.2, 0.3" />
    </creatematrix>
    <constant name="c" type="matrix33">
      <input name="value" type="matrix33" value="2, 0, 0.5, 0, 1, 0, 0.3, 0, 1" />
    </constant>
    <invertmatrix name="ci" type="matrix33">
      <input name="in" type="matrix33" nodename="c" />
    </invertmatrix>
    <transpose name="ct" type="matrix33">
      <input name="in" type="matrix33" nodename="ci" />
    </transpose>
    <multiply name="mm" type="matrix33">
      <input name="in1" type="matrix33" nodename="m" />
      <input name="in2" type="matrix33" nodename="ct" />
    </multiply>
    <determinant name="det3" type="float">
      <input name="in" type="matrix33" nodename="mm" />
    </determinant>
    <invertmatrix name="mi" type="matrix33">
      <input name="in" type="matrix33" nodename="m" />
    </invertmatrix>
    <transformmatrix name="tv" type="vector3">
      <input name="in" type="vector3" value="0.3, 0.7, -0.2" />
      <input name="mat" type="matrix33" nodename="mi" />
    </transformmatrix>
    <add name="mplus" type="matrix33">
      <input name="in1" type="matrix33" nodename="m" />
      <input name="in2" type="float" value="0.5" />
    </add>
    <transformmatrix name="t2" type="vector2">
      <input name="in" type="vector2" nodename="uv" />
      <input name="mat" type="matrix33" nodename="mplus" />
    </transformmatrix>
    <invertmatrix name="m4i" type="matrix44">
      <input name="in" type="matrix44" nodename="m4" />
    </invertmatrix>
    <transformmatrix name="t4" type="vector4">
      <input name="in" type="vector4" value="0.5, -0.2, 0.8, 1.0" />
      <input name="mat" type="matrix44" nodename="m4i" />
    </transformmatrix>
    <constant name="k4" type="matrix44">
      <input name="value" type="matrix44" value="1.5, 0.1, 0, 0.2, 0, 0.8, 0.1, 0, 0.2, 0, 1.2, 0, 0.4, 0.3, 0.2, 1" />
    </constant>
    <divide name="md" type="matrix44">
      <input name="in1" type="matrix44" nodename="m4" />
      <input name="in2" type="matrix44" nodename="k4" />
    </divide>
    <transformmatrix name="t34" type="vector3">
      <input name="in" type="vector3" nodename="r0" />
      <input name="mat" type="matrix44" nodename="md" />
    </transformmatrix>
    <determinant name="det4" type="float">
      <input name="in" type="matrix44" nodename="m4" />
    </determinant>
    <transpose name="m4t" type="matrix44">
      <input name="in" type="matrix44" nodename="m4" />
    </transpose>
    <extract name="ex" type="vector4">
      <input name="in" type="matrix44" nodename="m4t" />
      <input name="index" type="integer" value="2" />
    </extract>
    <transpose name="mt" type="matrix33">
      <input name="in" type="matrix33" nodename="m" />
    </transpose>
    <subtract name="mdiff" type="matrix33">
      <input name="in1" type="matrix33" nodename="m" />
      <input name="in2" type="matrix33" nodename="mt" />
    </subtract>
    <switch name="msw" type="matrix33">
      <input name="in1" type="matrix33" nodename="m" />
      <input name="in2" type="matrix33" nodename="mdiff" />
      <input name="which" type="float" value="1.0" />
    </switch>
    <transformmatrix name="sw" type="vector3">
      <input name="in" type="vector3" value="1, 2, 3" />
      <input name="mat" type="matrix33" nodename="msw" />
    </transformmatrix>
    <ifgreater name="mif" type="matrix44">
      <input name="value1" type="float" nodename="uvs" output="outx" />
      <input name="value2" type="float" value="0.5" />
      <input name="in1" type="matrix44" nodename="m4" />
      <input name="in2" type="matrix44" nodename="m4t" />
    </ifgreater>
    <transformmatrix name="ig" type="vector4">
      <input name="in" type="vector4" value="1, 0.5, 0.25, 2" />
      <input name="mat" type="matrix44" nodename="mif" />
    </transformmatrix>
    <add name="m4k" type="matrix44">
      <input name="in1" type="matrix44" nodename="m34" />
      <input name="in2" type="matrix44" nodename="k4" />
    </add>
    <multiply name="mm4" type="matrix44">
      <input name="in1" type="matrix44" nodename="m4" />
      <input name="in2" type="matrix44" nodename="m4k" />
    </multiply>
    <transformmatrix name="t6" type="vector4">
      <input name="in" type="vector4" value="0.3, -0.1, 0.2, 0.5" />
      <input name="mat" type="matrix44" nodename="mm4" />
    </transformmatrix>
    <nodegraph name="inner">
      <input name="M" type="matrix33" nodename="m" />
      <transpose name="tp" type="matrix33">
        <input name="in" type="matrix33" interfacename="M" />
      </transpose>
      <output name="o" type="matrix33" nodename="tp" />
    </nodegraph>
    <transformmatrix name="tn" type="vector3">
      <input name="in" type="vector3" value="0.2, 0.4, 0.6" />
      <input name="mat" type="matrix33" nodegraph="inner" output="o" />
    </transformmatrix>
    <output name="o_det3" type="float" nodename="det3" />
    <output name="o_tv" type="vector3" nodename="tv" />
    <output name="o_t2" type="vector2" nodename="t2" />
    <output name="o_t4" type="vector4" nodename="t4" />
    <output name="o_t34" type="vector3" nodename="t34" />
    <output name="o_det4" type="float" nodename="det4" />
    <output name="o_ex" type="vector4" nodename="ex" />
    <output name="o_sw" type="vector3" nodename="sw" />
    <output name="o_ig" type="vector4" nodename="ig" />
    <output name="o_t6" type="vector4" nodename="t6" />
    <output name="o_tn" type="vector3" nodename="tn" />
    <output name="o_tp" type="vector3" nodename="tp" />
  </nodegraph>
</materialx>
"""
CHAIN_OUTPUTS = {"o_det3": "float", "o_tv": "vector3", "o_t2": "vector2", "o_t4": "vector4", "o_t34": "vector3",
                 "o_det4": "float", "o_ex": "vector4", "o_sw": "vector3", "o_ig": "vector4", "o_t6": "vector4",
                 "o_tn": "vector3", "o_tp": "vector3"}
# Scalar inputs by (nodedef input, type): what each instance reads (a node name, or a value).
SCALARS = {
    ("which", "float"): ("node", "w3"), ("which", "integer"): ("value", "1"),
    ("value1", "float"): ("node", "uvs", "outy"), ("value2", "float"): ("value", "0.5"),
    ("value1", "integer"): ("value", "2"), ("value2", "integer"): ("value", "2"),
    ("value1", "boolean"): ("value", "true"), ("value2", "boolean"): ("value", "false"),
    ("in2", "float"): ("node", "uvs", "outx"), ("index", "integer"): ("value", "1"),
}


def _matrix_nodedefs():
    bridge()
    from mtlx_bridge.addon.table.recipe import port_types
    from mtlx_bridge.addon.table.types import is_matrix
    from mtlx_bridge.mtlx_core.library import load_library

    lib = load_library()
    return lib, [nd for nd in lib.nodedefs.values()
                 if any(is_matrix(t) for p in port_types(nd) for t in p.values())]


def _instance(nd) -> str | None:
    """One node of a nodedef reading the shared sources (None: an input this test has no source for)."""
    from mtlx_bridge.addon.table.recipe import port_types

    ins, outs = port_types(nd)
    ((_, out_type),) = outs.items()
    lines = [f'    <{nd.node} name="n_{nd.name}" type="{out_type}" nodedef="{nd.name}">']
    matrices = {"matrix33": iter(("M3", "N3")), "matrix44": iter(("M4", "N4"))}
    for name, mtype in ins.items():
        if mtype in matrices:
            source = next(matrices[mtype], None)
            if source is None:
                continue  # switch's in3..in10: their defaults
            lines.append(f'      <input name="{name}" type="{mtype}" nodename="{source}" />')
        elif mtype in ("vector2", "vector3", "vector4"):
            ref = {"vector2": "uv", "vector3": "V3", "vector4": "V4"}[mtype]
            lines.append(f'      <input name="{name}" type="{mtype}" nodename="{ref}" />')
        elif mtype == "string":
            continue
        else:
            how = SCALARS.get((name, mtype))
            if how is None:
                return None
            if how[0] == "value":
                lines.append(f'      <input name="{name}" type="{mtype}" value="{how[1]}" />')
            else:
                out = f' output="{how[2]}"' if len(how) > 2 else ""
                lines.append(f'      <input name="{name}" type="{mtype}" nodename="{how[1]}"{out} />')
    lines.append(f"    </{nd.node}>")
    lines.append(f'    <output name="o_{nd.name}" type="{out_type}" nodename="n_{nd.name}" />')
    return "\n".join(lines)


def _sockets(name: str, mtype: str) -> list[tuple[str, slice]]:
    """The group output sockets carrying an output, each with the part of the value it holds."""
    from mtlx_bridge.addon.table.types import MATRIX_SIZES, companion, matrix_sockets

    if mtype in MATRIX_SIZES:
        n, out, at = MATRIX_SIZES[mtype], [], 0
        for sock, stype in matrix_sockets(name, mtype):
            width = 3 if stype == "vector3" else 1
            out.append((sock, slice(at, at + width)))
            at += width
        assert at == n * n
        return out
    width = {"float": 1, "vector2": 2, "vector3": 3, "vector4": 3}[mtype]
    return [(name, slice(0, width))] + ([(companion(name), slice(3, 4))] if mtype == "vector4" else [])


def _evaluator(path):
    from mtlx_bridge.mtlx_core.evaluate import Evaluator
    from mtlx_bridge.mtlx_core.library import load_library
    from mtlx_bridge.mtlx_core.read import read_file

    return Evaluator(read_file(path), load_library())


def _worst(result, evaluator, graph: str, output: str, mtype: str) -> float:
    """The largest difference over every pixel and every socket of an output, against the evaluator."""
    images = [(render_output(result, graph, sock, SIZE), part) for sock, part in _sockets(output, mtype)]
    worst = 0.0
    for y in range(SIZE):
        for x in range(SIZE):
            want = evaluator.evaluate_path(f"{graph}/{output}", at=images[0][0].uv_of_pixel(x, y)).value
            for image, part in images:
                expected = want[part] if isinstance(want, tuple) else (want,)
                got = image.pixel(x, y)[: len(expected)]
                worst = max(worst, *(abs(a - b) for a, b in zip(got, expected, strict=True)))
    return worst


def test_every_matrix_nodedef_renders_as_evaluated(tmp_path):
    """One node of each of the standard library's matrix nodedefs (49 in 1.39.5), every row of every output
    rendered at every pixel against the core evaluator."""
    _lib, nodedefs = _matrix_nodedefs()
    nodes = {nd.name: text for nd in nodedefs if (text := _instance(nd)) is not None}
    assert len(nodes) == len(nodedefs) >= 45, sorted({nd.name for nd in nodedefs} - set(nodes))
    # One graph per nodedef: a render syncs the one group it reads, not all of them.
    graphs = "".join(f'  <nodegraph name="G_{name}">{SOURCES}\n{text}\n  </nodegraph>\n'
                     for name, text in nodes.items())
    doc = f'<?xml version="1.0"?>\n<materialx version="1.39">\n{graphs}</materialx>\n'
    reset_blender()
    report, result = import_text(doc, "every_matrix.mtlx", str(tmp_path))
    assert result is not None and not report.unsupported, (report.errors, report.unsupported)
    assert not [w for w in report.warnings if "has no Blender socket" in w], report.warnings
    from mtlx_bridge.addon.table.recipe import port_types

    evaluator = _evaluator(tmp_path / "every_matrix.mtlx")
    failures = {}
    for nd in nodedefs:
        (_, mtype), = port_types(nd)[1].items()
        worst = _worst(result, evaluator, f"G_{nd.name}", f"o_{nd.name}", mtype)
        if worst > TOLERANCE:
            failures[nd.name] = worst
    assert not failures, failures


def _import_chain(tmp_path):
    reset_blender()
    report, result = import_text(CHAIN, "chain.mtlx", str(tmp_path))
    assert result is not None and not report.unsupported, (report.errors, report.unsupported)
    assert not [w for w in report.warnings if "has no Blender socket" in w], report.warnings
    return report, result, tmp_path / "chain.mtlx"


def _check_chain(result, path) -> None:
    evaluator = _evaluator(path)
    worst = {o: _worst(result, evaluator, "G", o, t) for o, t in CHAIN_OUTPUTS.items()}
    assert max(worst.values()) < TOLERANCE, worst


def test_a_graph_of_matrices_renders_as_evaluated_with_constants_folded(tmp_path):
    _report, result, path = _import_chain(tmp_path)
    group = result.groups["G"]
    # Folded: multiply's in2 reads transpose(invertmatrix(constant)): its rows hold the value, unlinked.
    mm = group.nodes["mm"]
    assert json.loads(mm["mtlx_matrix_folded"]).keys() == {"in2"}
    assert {lk.to_socket.name for lk in group.links if lk.to_node == mm} == {"in1", "in1.r1", "in1.r2"}
    assert tuple(mm.inputs["in2.r2"].default_value) == pytest.approx((-0.27027027, 0.0, 1.08108108))
    # Not folded: creatematrix of texcoord varies; the nested graph's matrix input is three Vector sockets.
    assert "mtlx_matrix_folded" not in group.nodes["mi"]
    inner = result.groups["G/inner"]
    sockets = [(s.name, s.socket_type) for s in inner.interface.items_tree if s.item_type == "SOCKET"]
    assert sorted(sockets) == sorted((n, "NodeSocketVector") for n in ("o", "o.r1", "o.r2", "M", "M.r1", "M.r2"))
    _check_chain(result, path)


def test_import_then_export_gives_the_document_back(tmp_path):
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.mtlx_core.model import first_difference
    from mtlx_bridge.mtlx_core.read import read_file

    report, _result, path = _import_chain(tmp_path)
    out = tmp_path / "out.mtlx"
    export = export_materialx(out, *imported_from(report.source), source=report.source)
    assert export.unsupported == [] and export.warnings == []
    assert first_difference(read_file(path), read_file(out)) is None


def test_edited_rows_are_exported_as_one_matrix_and_render(tmp_path):
    """Rows edited in Blender (a matrix33 row, a matrix44 row's 4th entry, a graph input's default row, a row of
    an input the document leaves unset) are the matrix value written; an input folded from a constant keeps its
    connection; the export imports and renders as evaluated."""
    from mtlx_bridge.addon.exp.pipeline import export_materialx, imported_from
    from mtlx_bridge.addon.imp.pipeline import import_materialx
    from mtlx_bridge.mtlx_core.read import read_file
    from mtlx_bridge.mtlx_core.values import parse_value

    report, result, _path = _import_chain(tmp_path)
    group = result.groups["G"]
    group.nodes["c"].inputs["value.r1"].default_value = (0.1, 1.0, 0.0)
    group.nodes["k4"].inputs["value.r3.w"].default_value = 0.9
    next(s for s in group.interface.items_tree if s.name == "P.r1").default_value = (0.1, 1.0, 0.3)
    group.nodes["msw"].inputs["in3.r1"].default_value = (1.0, 2.0, 3.0)  # an input the document leaves unset
    out = tmp_path / "edited.mtlx"
    export_materialx(out, *imported_from(report.source), source=report.source)
    graph = read_file(out).child("G")
    c = parse_value("matrix33", graph.child("c").input("value").get("value"))
    assert c == pytest.approx((2, 0, 0.5, 0.1, 1, 0, 0.3, 0, 1))
    k4 = parse_value("matrix44", graph.child("k4").input("value").get("value"))
    assert k4 == pytest.approx((1.5, 0.1, 0, 0.2, 0, 0.8, 0.1, 0, 0.2, 0, 1.2, 0, 0.4, 0.3, 0.2, 0.9))
    assert graph.child("mm").input("in2").attrs == {"name": "in2", "type": "matrix33", "nodename": "ct"}
    p = parse_value("matrix33", graph.input("P").get("value"))
    assert p == pytest.approx((1, 0.5, 0, 0.1, 1, 0.3, 0.25, 0, 1))
    assert parse_value("matrix33", graph.child("msw").input("in3").get("value")) == (0, 0, 0, 1, 2, 3, 0, 0, 0)
    reset_blender()
    report, again = import_materialx(str(out))
    assert again is not None and not report.unsupported
    _check_chain(again, out)
