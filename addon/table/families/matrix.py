"""matrix33/matrix44 nodedefs: recipes over the rows of a matrix, one Vector socket (and a Float) per row.

Blender has no matrix sockets, so the importer carries a matrix port as its rows (types.matrix_sockets,
imp/matrices.py): row 0 on a Vector socket named like the port, row i on ``<port>.r<i>``; a matrix44 row is a
vector4, so each row has a Float companion for its 4th entry (``<port>.w``, ``<port>.r1.w``, ...). A constant
matrix is folded into row values at plan time; the recipes here compute the rest with Math nodes, exactly as the
core evaluator (mtlx_core/evaluate_ops.py) defines them: values are row-major with MaterialX's row-vector
convention, so ``transformmatrix`` is ``v * M`` (vector2 by matrix33 and vector3 by matrix44 homogeneous, w = 1),
``multiply`` is ``in1 * in2``, ``divide`` is ``in1 * inverse(in2)``, ``extract`` gives row ``index``.

Two forms:

* **row by row** (``ROWWISE``): the vector3 sibling nodedef's recipe on each row (``ND_add_vector3`` for
  ``ND_add_matrix33``) and, for a matrix44, the float sibling's on each row's 4th entry; scalar inputs (``which``,
  ``value1``, the float of ``add_matrix33FA``) feed every copy.
* **written out**: creatematrix, transpose, determinant, invertmatrix (cofactors), multiply and divide of
  matrices, transformmatrix and extract, on the matrix entries as Math nodes. A singular matrix gives 0 where
  MaterialX's shading languages divide by a zero determinant (Cycles' Math divide is safe), as math.py says.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, SocketRef, port_types, recipe_for, register
from ..recipe_builder import Operand, RecipeBuilder
from ..surface_exprs import I
from ..types import MATRIX_SIZES, companion, is_matrix, matrix_row, matrix_sockets
from .channel4 import _Parts, sibling

FAMILY = "matrix"
ROWWISE = frozenset({"constant", "dot", "add", "subtract", "ifequal", "ifgreater", "ifgreatereq"})
Rows = list[list[Operand]]  # a matrix as its entries, row by row: node outputs, inputs or constants


def has_matrix(nd: NodeDef) -> bool:
    ins, outs = port_types(nd)
    return any(is_matrix(t) for t in (*ins.values(), *outs.values()))


def matrix_recipe(nd: NodeDef) -> Recipe | None:
    """The row-socket recipe of a nodedef with a matrix port (None for any other nodedef)."""
    if not has_matrix(nd):
        return None
    if nd.node in _WRITTEN:
        return _WRITTEN[nd.node](nd)
    if nd.node in ROWWISE:
        return _rowwise(nd)
    return None


# -- row by row -------------------------------------------------------------------------------------------------
def _rowwise(nd: NodeDef) -> Recipe | None:
    ins, outs = port_types(nd)
    mtype = next(t for t in (*outs.values(), *ins.values()) if is_matrix(t))
    # (recipe, the socket carrying port name's row i): the vector3 sibling on every row, for a matrix44 the float
    # sibling on every row's 4th entry.
    parts: list[tuple[Recipe, Callable[[str, int], str]]] = []
    for narrow, socket in (("vector3", matrix_row), ("float", lambda name, i: companion(matrix_row(name, i)))):
        if narrow == "float" and mtype != "matrix44":
            break
        other = sibling(nd, {mtype: narrow})
        r = recipe_for(other) if other is not None else None
        if r is None or r.hook:
            return None
        parts.append((r, socket))
    p = _Parts()
    for k, (r, socket) in enumerate(parts):
        for i in range(MATRIX_SIZES[mtype]):
            r_in, r_out = p.embed(r, f"{'rw'[k]}{i}_")
            for name, t in ins.items():
                p.feed(socket(name, i) if is_matrix(t) else name, r_in.get(name, ()))
            for name, t in outs.items():
                if name not in r_out:
                    return None
                p.outputs[socket(name, i) if is_matrix(t) else name] = r_out[name]
    return p.done()


# -- written out: entries as Math nodes ------------------------------------------------------------------------------
class _Entries:
    """A RecipeBuilder over matrix entries: reads a matrix input as rows of scalars, writes rows back out."""

    def __init__(self, nd: NodeDef):
        self.b = RecipeBuilder(nd, input_defaults=False)  # the group interface carries the defaults (plan.py)
        self.ins, self.outs = port_types(nd)
        self.outputs: dict[str, SocketRef] = {}

    def read(self, name: str) -> Rows:
        """A matrix input's entries: Separate XYZ of each row socket, and each row's 4th-entry input."""
        n = MATRIX_SIZES[self.ins[name]]
        rows: Rows = []
        for i in range(n):
            row: list[Operand] = list(self.b.separate(I(matrix_row(name, i)), 3))
            if n == 4:
                row.append(I(companion(matrix_row(name, i))))
            rows.append(row)
        return rows

    def vector(self, name: str, size: int) -> list[Operand]:
        """A vector input's components (a vector4's 4th from its companion socket)."""
        comps: list[Operand] = list(self.b.separate(I(name), min(size, 3)))
        if size == 4:
            comps.append(I(companion(name)))
        return comps

    def write(self, name: str, rows: Rows) -> None:
        for i, row in enumerate(rows):
            self.outputs[matrix_row(name, i)] = self.b.combine(row[:3])
            if len(row) == 4:
                self.outputs[companion(matrix_row(name, i))] = self.node_output(row[3])

    def node_output(self, x: Operand) -> SocketRef:
        """A recipe output is a node's output: an input or a constant passes through ``x + 0``."""
        if isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str):
            return x
        return self.b.math("ADD", x, 0.0)

    def dot(self, a: list[Operand], b: list[Operand]) -> Operand:
        """sum a_i * b_i: a Multiply then one Multiply Add per further term."""
        total = self.b.math("MULTIPLY", a[0], b[0])
        for x, y in zip(a[1:], b[1:], strict=True):
            total = self.b.math("MULTIPLY_ADD", x, y, total)
        return total

    def det2(self, p: Operand, q: Operand, r: Operand, s: Operand) -> Operand:
        """p * s - q * r."""
        return self.b.math("SUBTRACT", self.b.math("MULTIPLY", p, s), self.b.math("MULTIPLY", q, r))

    def signed(self, terms: list[tuple[float, Operand, Operand]]) -> Operand:
        """sum sign * x * y over (sign, x, y), signs +1 or -1: positive terms first, negative ones subtracted (a
        sum of negative terms only is negated once at the end)."""
        terms = sorted(terms, key=lambda t: t[0] < 0)
        total = self.b.math("MULTIPLY", terms[0][1], terms[0][2])
        for sign, x, y in terms[1:]:
            product = self.b.math("MULTIPLY", x, y)
            total = self.b.math("ADD" if sign * terms[0][0] > 0 else "SUBTRACT", total, product)
        return total if terms[0][0] > 0 else self.b.math("MULTIPLY", total, -1.0)

    def recipe(self) -> Recipe:
        return self.b.recipe(self.outputs)


def _det33(e: _Entries, m: Rows, adjugate: bool = True) -> tuple[Operand, Rows | None]:
    """The determinant of a 3x3 and (``adjugate``) its adjugate, the inverse times the determinant; the
    determinant alone needs only the adjugate's first column."""
    (a, b, c), (d, f, g), (h, i, j) = (row[:3] for row in m)
    first = [e.det2(f, g, i, j), e.det2(g, d, j, h), e.det2(d, f, h, i)]
    det = e.dot([a, b, c], first)
    if not adjugate:
        return det, None
    return det, [[first[0], e.det2(c, b, j, i), e.det2(b, c, f, g)],
                 [first[1], e.det2(a, c, h, j), e.det2(c, a, g, d)],
                 [first[2], e.det2(b, a, i, h), e.det2(a, b, d, f)]]


def _det44(e: _Entries, m: Rows, adjugate: bool = True) -> tuple[Operand, Rows | None]:
    """The determinant of a 4x4 and (``adjugate``) its adjugate, from the 2x2 minors of rows 0-1 (``s``) and
    rows 2-3 (``c``) over the column pairs ``_PAIRS`` (Laplace expansion by complementary minors)."""
    minors = {"s": [e.det2(m[0][p], m[0][q], m[1][p], m[1][q]) for p, q in _PAIRS],
              "c": [e.det2(m[2][p], m[2][q], m[3][p], m[3][q]) for p, q in _PAIRS]}
    det = e.signed([(_SIGN[k], minors["s"][k], minors["c"][5 - k]) for k in range(6)])
    if not adjugate:
        return det, None
    return det, [[e.signed([(1.0 if sign == "+" else -1.0, m[int(r)][int(c)], minors[kind][int(k)])
                            for sign, r, c, kind, k in _TERM.findall(entry)]) for entry in row] for row in _ADJ44]


_PAIRS = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
_SIGN = [1, -1, 1, 1, -1, 1]
# adj[i][j] of a 4x4 a, each term (sign) a_rc * minor: s_k = a0p*a1q - a0q*a1p, c_k the same on rows 2-3, for
# (p, q) = _PAIRS[k]; tests/table/test_matrix_plan.py checks the table against Gauss-Jordan inverses.
_ADJ44 = (
    ("+a11c5 -a12c4 +a13c3", "-a01c5 +a02c4 -a03c3", "+a31s5 -a32s4 +a33s3", "-a21s5 +a22s4 -a23s3"),
    ("-a10c5 +a12c2 -a13c1", "+a00c5 -a02c2 +a03c1", "-a30s5 +a32s2 -a33s1", "+a20s5 -a22s2 +a23s1"),
    ("+a10c4 -a11c2 +a13c0", "-a00c4 +a01c2 -a03c0", "+a30s4 -a31s2 +a33s0", "-a20s4 +a21s2 -a23s0"),
    ("-a10c3 +a11c1 -a12c0", "+a00c3 -a01c1 +a02c0", "-a30s3 +a31s1 -a32s0", "+a20s3 -a21s1 +a22s0"),
)
_TERM = re.compile(r"([+-])a(\d)(\d)([sc])(\d)")


def _inverse(e: _Entries, m: Rows) -> Rows:
    det, adj = (_det33 if len(m) == 3 else _det44)(e, m)
    assert adj is not None
    scale = e.b.math("DIVIDE", 1.0, det)
    return [[e.b.math("MULTIPLY", x, scale) for x in row] for row in adj]


def _product(e: _Entries, a: Rows, b: Rows) -> Rows:
    cols = list(zip(*b, strict=True))
    return [[e.dot(row, list(col)) for col in cols] for row in a]


def _unary(body: Callable[[_Entries, Rows], Rows | Operand]) -> Callable[[NodeDef], Recipe | None]:
    def make(nd: NodeDef) -> Recipe | None:
        e = _Entries(nd)
        if not is_matrix(e.ins.get("in", "")):
            return None
        result = body(e, e.read("in"))
        if isinstance(result, list):
            e.write("out", result)
        else:
            e.outputs["out"] = e.node_output(result)
        return e.recipe()
    return make


def _binary(nd: NodeDef) -> Recipe | None:
    """multiply and divide of two matrices."""
    e = _Entries(nd)
    if not (is_matrix(e.ins.get("in1", "")) and is_matrix(e.ins.get("in2", ""))):
        return None
    a, b = e.read("in1"), e.read("in2")
    e.write("out", _product(e, a, b if nd.node == "multiply" else _inverse(e, b)))
    return e.recipe()


def _creatematrix(nd: NodeDef) -> Recipe | None:
    """Rows from vectors; vector3 rows of a matrix44 get 4th entries 0, 0, 0, 1."""
    e = _Entries(nd)
    mtype = e.outs.get("out", "")
    if not is_matrix(mtype):
        return None
    rows: Rows = []
    for i in range(MATRIX_SIZES[mtype]):
        name = f"in{i + 1}"
        size = 4 if e.ins.get(name) == "vector4" else 3
        row = e.vector(name, size)
        if len(row) < MATRIX_SIZES[mtype]:
            row.append(1.0 if i == 3 else 0.0)
        rows.append(row)
    e.write("out", rows)
    return e.recipe()


def _transformmatrix(nd: NodeDef) -> Recipe | None:
    """``v * M``: row i of M scaled by v_i, summed (Vector Math, the float linked into a vector socket is
    broadcast); vector2 by matrix33 and vector3 by matrix44 add row n-1 (w = 1); a vector4's 4th component is
    the same sum over the rows' 4th entries."""
    e = _Entries(nd)
    mtype, vtype = e.ins.get("mat", ""), e.ins.get("in", "")
    if not is_matrix(mtype):
        return None
    n, size = MATRIX_SIZES[mtype], {"vector2": 2, "vector3": 3, "vector4": 4}.get(vtype, 0)
    if not size:
        return None
    b = e.b
    comps = e.vector("in", size)
    total: SocketRef = b.vmath("MULTIPLY", I(matrix_row("mat", 0)), comps[0])
    for i in range(1, n):
        weight = comps[i] if i < size else None  # the homogeneous w = 1
        if weight is None:
            total = b.vmath("ADD", I(matrix_row("mat", i)), total)
        else:
            total = b.vmath("MULTIPLY_ADD", I(matrix_row("mat", i)), weight, total)
    e.outputs["out"] = b.zero_z(total) if size == 2 else total
    if size == 4:
        fourth = [I(companion(matrix_row("mat", i))) for i in range(4)]
        e.outputs[companion("out")] = e.node_output(e.dot(comps, fourth))
    return e.recipe()


def _extract(nd: NodeDef) -> Recipe | None:
    """Row ``index``: each further row replaces the one before where ``index > k - 0.5`` (a Mix at 0 or 1)."""
    e = _Entries(nd)
    mtype = e.ins.get("in", "")
    if not is_matrix(mtype):
        return None
    b = e.b
    row: Operand = I(matrix_row("in", 0))
    fourth: Operand = I(companion(matrix_row("in", 0)))
    for k in range(1, MATRIX_SIZES[mtype]):
        pick = b.math("GREATER_THAN", I("index"), k - 0.5)
        row = b.mix("vector3", pick, row, I(matrix_row("in", k)))
        if mtype == "matrix44":
            fourth = b.mix("float", pick, fourth, I(companion(matrix_row("in", k))))
    e.outputs["out"] = row
    if mtype == "matrix44":
        e.outputs[companion("out")] = fourth
    return e.recipe()


def _switch(nd: NodeDef) -> Recipe | None:
    """``in<floor(which) + 1>`` (which clamped to 0..9): each further input replaces the one before where
    ``which >= k - 1`` (a Mix at 0 or 1 per row socket); the vector3 switch is a nodegraph, so no sibling."""
    e = _Entries(nd)
    mtype = e.outs.get("out", "")
    if not is_matrix(mtype):
        return None
    b = e.b
    kinds = [t for _, t in matrix_sockets("out", mtype)]
    held: list[Operand] = [I(s) for s, _ in matrix_sockets("in1", mtype)]
    for k in range(2, 11):
        if f"in{k}" not in e.ins:
            break
        before = b.math("LESS_THAN", I("which"), k - 1.0)
        held = [b.mix(t, before, I(s), h) for t, (s, _), h in zip(kinds, matrix_sockets(f"in{k}", mtype), held,
                                                                      strict=True)]
    e.outputs.update({s: e.node_output(h) for (s, _), h in zip(matrix_sockets("out", mtype), held, strict=True)})
    return e.recipe()


_WRITTEN: dict[str, Callable[[NodeDef], Recipe | None]] = {
    "creatematrix": _creatematrix,
    "transpose": _unary(lambda e, m: [list(col) for col in zip(*m, strict=True)]),
    "determinant": _unary(lambda e, m: (_det33 if len(m) == 3 else _det44)(e, m, adjugate=False)[0]),
    "invertmatrix": _unary(_inverse),
    "multiply": _binary,
    "divide": _binary,
    "transformmatrix": _transformmatrix,
    "extract": _extract,
    "switch": _switch,
}
# Categories only matrices have; the shared ones (add, multiply, extract, ...) reach matrix_recipe as a lift.
_OWN = {
    "creatematrix": "rows from vectors (Combine XYZ per row)",
    "transpose": "entries rearranged between rows",
    "determinant": "cofactor expansion in Math nodes",
    "invertmatrix": "adjugate over the determinant in Math nodes",
    "transformmatrix": "v * M as a sum of scaled rows",
}


def register_family() -> None:
    from .. import recipe as table

    # math_more.py may still list these as unsupported: the lift below runs first either way.
    register(*(Entry(c, matrix_recipe, doc=d, family=FAMILY) for c, d in _OWN.items() if c not in table.table()))
    table._LIFTS.append(matrix_recipe)  # before a shared category's own entry, which knows no matrix
