"""Arithmetic: add, subtract, multiply, divide (float, color3, vector2/3 and their float-broadcast variants)."""

from __future__ import annotations

from ....mtlx_core.model import NodeDef
from ..recipe import Entry, Recipe, port_types, register, single

_FLOAT_LIKE = frozenset({"float"})
_VECTOR_LIKE = frozenset({"color3", "vector2", "vector3"})


def _binary(float_op: str, vector_op: str):
    """Math for float, Vector Math for 3-component types. A float second operand (the ``FA`` nodedefs) is
    linked into a vector socket, which Blender broadcasts to (x, x, x): exactly MaterialX's meaning."""

    def recipe(nd: NodeDef) -> Recipe | None:
        ins, outs = port_types(nd)
        t1, t2 = ins.get("in1"), ins.get("in2")
        out = outs.get("out")
        if out in _FLOAT_LIKE and t1 == t2 == "float":
            return single("ShaderNodeMath", {"in1": "Value", "in2": "Value_001"}, {"out": "Value"},
                          props={"operation": float_op, "use_clamp": False})
        if out in _VECTOR_LIKE and t1 == out and t2 in (out, "float"):
            return single("ShaderNodeVectorMath", {"in1": "Vector", "in2": "Vector_001"}, {"out": "Vector"},
                          props={"operation": vector_op})
        return None

    return recipe


def register_family() -> None:
    register(
        Entry("add", _binary("ADD", "ADD"), family="math"),
        Entry("subtract", _binary("SUBTRACT", "SUBTRACT"), family="math"),
        Entry("multiply", _binary("MULTIPLY", "MULTIPLY"), family="math"),
        Entry("divide", _binary("DIVIDE", "DIVIDE"), family="math"),
    )
