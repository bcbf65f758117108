"""Compile surfaces.Expr trees into recipes, and the pbrlib utility nodes built that way.

The utility nodes (roughness_anisotropy, roughness_dual, blackbody, artistic_ior, the hair helpers) are
implemented only in shading-language source (pbrlib/genglsl), so without a recipe they would be placeholders.
Each is transcribed here from its GLSL as an Expr and compiled to Math / Vector Math / Mix / Separate /
Combine XYZ nodes: exact up to float32. The Expr compiler is shared with the BSDF and surface recipes in
shading.py.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from ....mtlx_core.model import NodeDef
from ..recipe import BNode, Entry, Recipe, SocketRef, port_types
from ..surfaces import MX_FLOAT_EPS, E, Expr, I, clamp, expr_kind, lerp, lt, maximum, minimum, op, select

_MATH = {"add": "ADD", "sub": "SUBTRACT", "mul": "MULTIPLY", "div": "DIVIDE", "pow": "POWER", "min": "MINIMUM",
         "max": "MAXIMUM", "lt": "LESS_THAN", "gt": "GREATER_THAN"}
_MATH_UNARY = {"sqrt": "SQRT", "ln": "LOGARITHM", "exp": "EXPONENT", "abs": "ABSOLUTE", "acos": "ARCCOSINE",
               "degrees": "DEGREES"}
_VECTOR = {"add": "ADD", "sub": "SUBTRACT", "mul": "MULTIPLY", "div": "DIVIDE", "pow": "POWER", "min": "MINIMUM",
           "max": "MAXIMUM"}
_GEOMETRY = {"geo_normal": "Normal", "geo_incoming": "Incoming", "geo_tangent": "Tangent"}


class ExprCompiler:
    """Compiles surface expressions (surface_exprs.Expr) into the nodes, internal links and input hook-ups of a
    multi-node recipe. (families/math.RecipeBuilder is the other way in: wiring named sockets by hand.)

    ``feed(expr, key, socket, kind)`` makes an expression's value arrive at a node input; kinds are "f" (float
    socket), "v" (vector socket, 3 floats) and "c" (colour socket, RGBA). A vector is never fed to a float
    socket: Blender would average it, which is not MaterialX's meaning.
    """

    def __init__(self, input_types: Mapping[str, str]):
        self.types = dict(input_types)
        self._nodes: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {}
        self.links: list[tuple[SocketRef, SocketRef]] = []
        self.inputs: dict[str, list[SocketRef]] = {}
        self._memo: dict[int, tuple[Expr, SocketRef]] = {}  # by identity (see Expr); the Expr kept alive
        self._kinds: dict[int, tuple[Expr, str]] = {}
        self._count = 0

    def node(self, bl_idname: str, props: Mapping[str, Any] | None = None, defaults: Mapping[str, Any] | None = None,
             key: str | None = None) -> str:
        if key is None:
            self._count += 1
            key = f"e{self._count}"
        self._nodes[key] = (bl_idname, dict(props or {}), dict(defaults or {}))
        return key

    def default(self, key: str, socket: str, value: Any) -> None:
        self._nodes[key][2][socket] = value

    def link(self, src: SocketRef, dst: SocketRef) -> None:
        self.links.append((src, dst))

    def kind(self, e: Expr) -> str:
        return expr_kind(E(e), self.types, self._kinds)

    def feed(self, e: Any, key: str, socket: str, kind: str) -> None:
        e = E(e)
        if kind == "f" and self.kind(e) == "v":
            raise ValueError(f"a 3-component value can't feed float socket {key}.{socket}: {e}")
        if e.op == "in":
            self.inputs.setdefault(e.args[0], []).append((key, socket))
        elif e.op == "const":
            self.default(key, socket, _socket_value(e.args[0], kind))
        else:
            self.link(self.emit(e), (key, socket))

    def emit(self, e: Expr) -> SocketRef:
        """The output socket carrying an expression's value (nodes made once per distinct expression)."""
        if id(e) not in self._memo:
            self._memo[id(e)] = (e, self._emit(e))
        return self._memo[id(e)][1]

    def _emit(self, e: Expr) -> SocketRef:
        k, args = self.kind(e), e.args
        if e.op in ("in", "const"):  # a pass-through: only when a recipe output is an input or a constant
            return self._binary("add", (e, E(0.0)), k)
        if e.op in _GEOMETRY:
            if "geometry" not in self._nodes:
                self.node("ShaderNodeNewGeometry", key="geometry")
            return ("geometry", _GEOMETRY[e.op])
        if e.op in ("x", "y", "z"):
            src = self.emit(args[0]) if args[0].op != "in" else None
            sep = f"sep_{args[0].args[0]}" if src is None else f"sep_{src[0]}_{src[1]}"
            if sep not in self._nodes:
                self.node("ShaderNodeSeparateXYZ", key=sep)
                self.feed(args[0], sep, "Vector", "v")
            return (sep, e.op.upper())
        if e.op == "vec":
            key = self.node("ShaderNodeCombineXYZ")
            for a, s in zip(args, ("X", "Y", "Z"), strict=True):
                self.feed(a, key, s, "f")
            return (key, "Vector")
        if e.op == "dot":
            key = self.node("ShaderNodeVectorMath", {"operation": "DOT_PRODUCT"})
            self.feed(args[0], key, "Vector", "v")
            self.feed(args[1], key, "Vector_001", "v")
            return (key, "Value")
        if e.op == "length":
            key = self.node("ShaderNodeVectorMath", {"operation": "LENGTH"})
            self.feed(args[0], key, "Vector", "v")
            return (key, "Value")
        if e.op == "normalmap":
            key = self.node("ShaderNodeNormalMap", {"space": "TANGENT"}, {"Strength": 1.0})
            self.feed(args[0], key, "Color", "c")
            return (key, "Normal")
        if e.op == "lerp":
            per_channel = self.kind(args[2]) == "v"  # a colour factor mixes each channel by its own amount
            key = self.node("ShaderNodeMix", {"data_type": "VECTOR" if k == "v" else "FLOAT",
                                              "factor_mode": "NON_UNIFORM" if per_channel else "UNIFORM",
                                              "clamp_factor": False})
            suffix = "Vector" if k == "v" else "Float"
            self.feed(args[0], key, f"A_{suffix}", k)
            self.feed(args[1], key, f"B_{suffix}", k)
            self.feed(args[2], key, "Factor_Vector" if per_channel else "Factor_Float", "v" if per_channel else "f")
            return (key, f"Result_{suffix}")
        if e.op in _MATH_UNARY:
            key = self.node("ShaderNodeMath", {"operation": _MATH_UNARY[e.op], "use_clamp": False})
            self.feed(args[0], key, "Value", "f")
            if e.op == "ln":
                self.default(key, "Value_001", 2.718281828459045)
            return (key, "Value")
        return self._binary(e.op, args, k)

    def _binary(self, name: str, args: tuple, k: str) -> SocketRef:
        if k == "f":
            key = self.node("ShaderNodeMath", {"operation": _MATH[name], "use_clamp": False})
            self.feed(args[0], key, "Value", "f")
            self.feed(args[1], key, "Value_001", "f")
            return (key, "Value")
        key = self.node("ShaderNodeVectorMath", {"operation": _VECTOR[name]})
        self.feed(args[0], key, "Vector", "v")
        self.feed(args[1], key, "Vector_001", "v")
        return (key, "Vector")

    def recipe(self, outputs: Mapping[str, Any], exact: bool = True, note: str = "", hook: str = "") -> Recipe:
        """Freeze into a Recipe. ``outputs`` maps MaterialX outputs to a SocketRef or an Expr."""
        outs = {name: (ref if isinstance(ref, tuple) else self.emit(E(ref))) for name, ref in outputs.items()}
        nodes = tuple(BNode(key, idn, MappingProxyType(props), MappingProxyType(defaults))
                      for key, (idn, props, defaults) in self._nodes.items())
        return Recipe(nodes=nodes, inputs=MappingProxyType({k: tuple(v) for k, v in self.inputs.items()}),
                      outputs=MappingProxyType(outs), links=tuple(self.links), exact=exact, note=note, hook=hook)


def _socket_value(value: Any, kind: str) -> Any:
    if kind == "f":
        return float(value)
    vec = tuple(value) if isinstance(value, tuple) else (float(value),) * 3
    return (*vec[:3], 1.0) if kind == "c" else vec[:3]


def compiled(nd: NodeDef, outputs: Mapping[str, Expr], exact: bool = True, note: str = "") -> Recipe:
    builder = ExprCompiler(port_types(nd)[0])
    return builder.recipe(outputs, exact=exact, note=note)


# -- the utility nodes, transcribed from pbrlib/genglsl ---------------------------------------------------------
def vln(v: Any) -> Expr:
    """Natural log per component (Vector Math has no log)."""
    return op("vec", op("ln", op("x", v)), op("ln", op("y", v)), op("ln", op("z", v)))


def roughness_anisotropy(roughness: Any, anisotropy: Any) -> Expr:
    """mx_roughness_anisotropy.glsl. For anisotropy <= 0 the clamp makes aspect 1: the GLSL's else branch."""
    rs = clamp(E(roughness) * roughness, MX_FLOAT_EPS, 1.0)
    aspect = op("sqrt", 1.0 - clamp(anisotropy, 0.0, 0.98))
    return op("vec", minimum(rs / aspect, 1.0), rs * aspect, 0.0)


def _roughness_dual() -> Expr:
    """mx_roughness_dual.glsl: a negative y means 'same as x'."""
    rx, ry = op("x", I("roughness")), op("y", I("roughness"))
    ry = select(lt(ry, 0.0), rx, ry)
    return op("vec", clamp(rx * rx, MX_FLOAT_EPS, 1.0), clamp(ry * ry, MX_FLOAT_EPS, 1.0), 0.0)


def _poly(x: Expr, coeffs: tuple[float, ...]) -> Expr:
    """c0·x³ + c1·x² + c2·x + c3, Horner form."""
    acc: Expr = E(coeffs[0])
    for c in coeffs[1:]:
        acc = acc * x + c
    return acc


def _blackbody() -> Expr:
    """mx_blackbody.glsl: Planckian locus cubic spline (Kim et al.) in xy, Y = 1, XYZ -> Rec.709, clamped >= 0.
    Temperatures are clamped to [1667, 25000] K first, where yc > 0, so the GLSL's yc <= 0 branch never runs."""
    temp = clamp(I("temperature"), 1667.0, 25000.0)
    t = 1000.0 / temp
    xc = select(lt(temp, 4000.0), _poly(t, (-0.2661239, -0.2343580, 0.8776956, 0.179910)),
                _poly(t, (-3.0258469, 2.1070379, 0.2226347, 0.240390)))
    yc = select(lt(temp, 2222.0), _poly(xc, (-1.1063814, -1.34811020, 2.18555832, -0.20219683)),
                select(lt(temp, 4000.0), _poly(xc, (-0.9549476, -1.37418593, 2.09137015, -0.16748867)),
                       _poly(xc, (3.0817580, -5.87338670, 3.75112997, -0.37001483))))
    xyz = op("vec", xc / yc, 1.0, (1.0 - xc - yc) / yc)
    rows = ((3.2406, -1.5372, -0.4986), (-0.9689, 1.8758, 0.0415), (0.0557, -0.2040, 1.0570))
    return maximum(op("vec", *(op("dot", xyz, row) for row in rows)), 0.0)


def _artistic_ior() -> tuple[Expr, Expr]:
    """mx_artistic_ior.glsl (Gulbrandsen 2014, 'Artist Friendly Metallic Fresnel')."""
    r = clamp(I("reflectivity"), 0.0, 0.99)
    r_sqrt = r**0.5
    n_min = (1.0 - r) / (1.0 + r)
    n_max = (1.0 + r_sqrt) / (1.0 - r_sqrt)
    ior = lerp(n_max, n_min, I("edge_color"))
    np1, nm1 = ior + 1.0, ior - 1.0
    k2 = maximum((np1 * np1 * r - nm1 * nm1) / (1.0 - r), 0.0)
    return ior, k2**0.5


def _deon_melanin() -> Expr:
    """mx_deon_hair_absorption_from_melanin (mx_chiang_hair_bsdf.glsl; d'Eon et al. 2011)."""
    melanin = -1.0 * op("ln", maximum(1.0 - I("melanin_concentration"), 0.0001))
    eu, pheo = melanin * (1.0 - I("melanin_redness")), melanin * I("melanin_redness")
    return maximum(eu * (-1.0 * vln(I("eumelanin_color"))) + pheo * (-1.0 * vln(I("pheomelanin_color"))), 0.0)


def _chiang_from_color() -> Expr:
    """mx_chiang_hair_absorption_from_color (Chiang et al. 2016, eq. 9)."""
    b = I("azimuthal_roughness")
    b2 = b * b
    b4 = b2 * b2
    b_fac = 5.969 - 0.215 * b + 2.532 * b2 - 10.73 * b2 * b + 5.574 * b4 + 0.245 * b4 * b
    sigma = vln(clamp(I("color"), 0.001, 1.0)) / b_fac
    return sigma * sigma


def chiang_variance(lr: Any) -> Expr:
    lr = clamp(lr, 0.001, 1.0)
    v = 0.726 * lr + 0.812 * lr * lr + 3.7 * lr**20.0
    return v * v


def chiang_scale(ar: Any) -> Expr:
    ar = clamp(ar, 0.001, 1.0)
    return 0.265 * ar + 1.194 * ar * ar + 5.372 * ar**22.0


def _chiang_roughness() -> dict[str, Expr]:
    """mx_chiang_hair_roughness: longitudinal variance v and azimuthal scale s, TT and TRT scaled."""
    v, s = chiang_variance(I("longitudinal")), chiang_scale(I("azimuthal"))
    return {"roughness_R": op("vec", v, s, 0.0),
            "roughness_TT": op("vec", v * I("scale_TT") * I("scale_TT"), s, 0.0),
            "roughness_TRT": op("vec", v * I("scale_TRT") * I("scale_TRT"), s, 0.0)}


def _utility(outputs_of) -> Any:
    def recipe(nd: NodeDef) -> Recipe | None:
        outs = outputs_of()
        if not isinstance(outs, dict):
            outs = {nd.outputs()[0].name: outs}
        if set(outs) != {o.name for o in nd.outputs()}:
            return None
        return compiled(nd, outs)

    return recipe


def utility_entries() -> list[Entry]:
    """Registered by shading.register_family (this module is not a family of its own)."""
    def ior_pair() -> dict[str, Expr]:
        ior, ext = _artistic_ior()
        return {"ior": ior, "extinction": ext}

    return [
        Entry("roughness_anisotropy", _utility(lambda: roughness_anisotropy(I("roughness"), I("anisotropy"))),
              doc="exact: Math nodes transcribing mx_roughness_anisotropy.glsl", family="shading"),
        Entry("roughness_dual", _utility(_roughness_dual), doc="exact: mx_roughness_dual.glsl", family="shading"),
        Entry("blackbody", _utility(_blackbody),
              doc="exact: MaterialX's Planckian-locus fit (Blender's Blackbody node differs by up to 0.3)",
              family="shading"),
        Entry("artistic_ior", _utility(ior_pair), doc="exact: Gulbrandsen 2014 as mx_artistic_ior.glsl",
              family="shading"),
        Entry("deon_hair_absorption_from_melanin", _utility(_deon_melanin), doc="exact", family="shading"),
        Entry("chiang_hair_absorption_from_color", _utility(_chiang_from_color), doc="exact", family="shading"),
        Entry("chiang_hair_roughness", _utility(_chiang_roughness), doc="exact", family="shading"),
    ]

