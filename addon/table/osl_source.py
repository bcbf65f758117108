"""One MaterialX nodedef as a complete, self-contained OSL shader, from its data library's genosl source (no bpy).

The import option ``approximate="osl"`` (imp/osl_plan.py) gives a node whose native recipe is approximate or
missing a Cycles Script node instead; this module writes that node's shader. The source is the library's own
``<implementation nodedef=... target="genosl">``: a ``file=`` with a ``function=`` (called with the nodedef's
inputs, then its outputs), or an inline ``sourcecode=`` expression (each ``{{input}}`` replaced by that input).
Every ``#include`` is inlined, recursively and once per file: a Script node's internal text has no folder to
resolve includes against, and the .blend must not depend on the library's files.

Cycles makes a socket of a plain shader parameter only (no structs), so ports travel as the import's sockets do
(table/types.py): a vector2 is a ``vector`` with z = 0, a color4/vector4 is a ``color``/``vector`` plus a float
parameter for the 4th channel, the companion socket ``<port>.w`` (named ``<port>__w`` inside the shader: OSL
names can't hold a dot). Inputs with a ``defaultgeomprop`` (texcoord, position, normal) are parameters like any
other: the plan feeds them from the same geometric nodes it feeds native recipes with.

MaterialX's generator is not available inside Blender (bpy's bundled MaterialX has no PyMaterialXGenOsl), so the
few lines it would wrap around the function (the type declarations of ``mx_funcs.h``, ``true``/``false``) are
written here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from lxml import etree

from ...mtlx_core.errors import MtlxError
from ...mtlx_core.model import NodeDef
from ...mtlx_core.values import MtlxValueError, parse_value
from .recipe import port_types
from .types import FOUR_CHANNEL_TYPES, SOCKET_TYPES, companion, to_socket_value

TARGET = "genosl"
# Port types a Script node can carry: its sockets are Float, Int, Bool, Colour and Vector (shared FACTS).
PORT_TYPES = frozenset(SOCKET_TYPES)
# MaterialX type -> the OSL type the library's functions take, and the plain type of the shader parameter.
_FUNCTION_TYPE = {"float": "float", "integer": "int", "boolean": "int", "color3": "color", "color4": "color4",
                  "vector2": "vector2", "vector3": "vector", "vector4": "vector4"}
_PARAM_TYPE = {"float": "float", "integer": "int", "boolean": "int", "color3": "color", "color4": "color",
               "vector2": "vector", "vector3": "vector", "vector4": "vector"}
# Nodedef groups whose implementations read renderer state (P, N, u, v, time, attributes) instead of inputs:
# their native recipes read Blender's, which is what a Script node would have to be bridged to anyway.
_GEOMETRIC_GROUPS = frozenset({"geometric", "application"})
# OSL's keywords, types and shader globals: a port named like one (flake's ``normal``) can't be a parameter name.
_RESERVED = frozenset({
    "and", "break", "closure", "color", "continue", "do", "else", "emit", "float", "for", "if", "illuminance",
    "illuminate", "int", "matrix", "normal", "not", "or", "output", "point", "public", "return", "string", "struct",
    "vector", "void", "while", "shader", "surface", "displacement", "volume", "light", "true", "false", "P", "I",
    "N", "Ng", "u", "v", "dPdu", "dPdv", "dPdz", "time", "dtime", "dPdtime", "Ps", "Ci",
})
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$', re.M)
_PRAGMA_ONCE = re.compile(r"^\s*#\s*pragma\s+once\s*$", re.M)
_TOKEN = re.compile(r"\{\{(\w+)\}\}")
_PRELUDE = """\
// MaterialX booleans are OSL ints; the library's sources spell them true and false.
#define true 1
#define false 0
#define M_FLOAT_EPS 1e-8
"""


class OslSourceError(MtlxError):
    """A nodedef's OSL shader can't be composed: no genosl implementation, a port a Script node can't carry, or
    an include that can't be found. The message says which."""


@dataclass(frozen=True)
class OslParam:
    """One shader parameter and the Script node socket Cycles makes of it."""

    port: str  # the MaterialX port, or its companion ``<port>.w`` (the plan's link and value names)
    ident: str  # the OSL parameter name, which is the socket's identifier
    mtlx_type: str  # the port's type ("float" for a companion)
    socket_type: str  # NodeSocketFloat, NodeSocketInt, NodeSocketBool, NodeSocketColor, NodeSocketVector
    default: object = None  # the socket default_value (the nodedef's default), or None


@dataclass(frozen=True)
class OslShader:
    nodedef: str
    name: str  # the shader's name in the source
    source: str
    inputs: tuple[OslParam, ...]
    outputs: tuple[OslParam, ...]
    implementation: str  # the library file (or inline sourcecode) the body comes from, for the report

    @property
    def text_name(self) -> str:
        """The Blender text datablock holding the source: named after the nodedef."""
        return f"{self.nodedef}.osl"


def library_root(nodedef: NodeDef) -> Path | None:
    """The ``libraries`` folder a library nodedef was read from (``<root>/<stdlib|pbrlib|...>/<file>.mtlx``)."""
    source = nodedef.source_file
    if not source:
        return None
    root = Path(source).resolve().parent.parent
    return root if (root / "stdlib").is_dir() else None


@lru_cache(maxsize=8)
def _implementations(root: Path) -> dict[str, tuple[Path, dict[str, str]]]:
    """Every genosl implementation under a library root: nodedef name -> (the file declaring it, attributes)."""
    # recover: MaterialX's own genosl files hold an unescaped '&&' in a sourcecode attribute (1.39.4's
    # IM_logical_and_genosl), which MaterialX's reader accepts; recovery keeps every other element.
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, recover=True)
    found: dict[str, tuple[Path, dict[str, str]]] = {}
    for path in sorted(root.glob(f"*/{TARGET}/*.mtlx")):
        try:
            tree = etree.parse(str(path), parser)
        except (OSError, etree.XMLSyntaxError):
            continue  # an unreadable library file: its nodes have no OSL fallback, as if it were absent
        if tree.getroot() is None:
            continue
        for el in tree.getroot().iter("implementation"):
            attrs = dict(el.attrib)
            if attrs.get("target") == TARGET and attrs.get("nodedef"):
                found.setdefault(attrs["nodedef"], (path, attrs))
    return found


def implementation(nodedef: NodeDef) -> tuple[Path, dict[str, str]] | None:
    """The genosl implementation of a nodedef in its own library: (the declaring file, its attributes)."""
    root = library_root(nodedef)
    return _implementations(root).get(nodedef.name) if root is not None else None


def unsupported_reason(nodedef: NodeDef) -> str | None:
    """Why a nodedef gets no OSL shader (None: it can have one)."""
    if nodedef.get("nodegroup") in _GEOMETRIC_GROUPS:
        return f"a {nodedef.get('nodegroup')} node reads the renderer's state, not its inputs"
    ins, outs = port_types(nodedef)
    odd = [f"{n} ({t})" for n, t in (*ins.items(), *outs.items()) if t not in PORT_TYPES]
    if odd:
        return "a Script node can't carry " + ", ".join(odd)
    found = implementation(nodedef)
    if found is None:
        return "its library has no genosl implementation"
    attrs = found[1]
    if not (attrs.get("sourcecode") or (attrs.get("file") and attrs.get("function"))):
        return "its genosl implementation is generator code, not a source"
    if "$" in attrs.get("file", "") + attrs.get("sourcecode", ""):
        return "its genosl source depends on generator options"
    if attrs.get("sourcecode") and len(outs) != 1:
        return "its inline genosl source has more than one output"
    return None


def compose(nodedef: NodeDef) -> OslShader:
    """The complete shader for one nodedef (raises OslSourceError, naming the nodedef, when it can't be)."""
    reason = unsupported_reason(nodedef)
    if reason is not None:
        raise OslSourceError(f"no OSL shader for '{nodedef.name}': {reason}", nodedef.source_file, nodedef.line,
                             nodedef.name)
    declared, attrs = implementation(nodedef)
    root = library_root(nodedef)
    include_dirs = (root / "stdlib" / TARGET / "include", root / "stdlib" / TARGET)
    seen: set[Path] = set()
    where = (nodedef.source_file, nodedef.line, nodedef.name)
    parts = [_PRELUDE, _inline(include_dirs[0] / "mx_funcs.h", include_dirs, seen, where, root)]
    if attrs.get("file"):
        body_file = declared.parent / attrs["file"]
        parts.append(_inline(body_file, (body_file.parent, *include_dirs), seen, where, root))
        origin = str(body_file.relative_to(root))
    else:
        origin = f"{declared.relative_to(root)}: {attrs.get('name', nodedef.name)} sourcecode"
    ins, outs = port_types(nodedef)
    inputs = _params(nodedef, ins, True)
    outputs = _params(nodedef, outs, False)
    name = "mx_" + re.sub(r"\W", "_", nodedef.name)
    parts.append(_shader(name, nodedef, ins, outs, inputs, outputs, attrs))
    return OslShader(nodedef.name, name, "\n".join(parts), inputs, outputs, origin)


def _inline(path: Path, dirs: tuple[Path, ...], seen: set[Path], where: tuple, root: Path) -> str:
    """A source file with every ``#include`` replaced by the included file (each file once). Only files inside
    the library root are read: their text ends up in the user's .blend."""
    path = path.resolve()
    if not path.is_relative_to(root.resolve()):
        raise OslSourceError(f"genosl source '{path}' is outside the library '{root}'", *where)
    if path in seen:
        return ""
    seen.add(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OslSourceError(f"genosl source '{path}' can't be read: {exc}", *where) from None
    text = _PRAGMA_ONCE.sub("", text)

    def include(m: re.Match) -> str:
        name = m.group(1)
        for folder in (path.parent, *dirs):
            candidate = folder / name
            if candidate.is_file():
                return _inline(candidate, dirs, seen, where, root)
        raise OslSourceError(f"genosl source '{path.name}' includes '{name}', which is in none of "
                             + ", ".join(str(d) for d in (path.parent, *dirs)), *where)

    return f"// ---- {path.name}\n" + _INCLUDE.sub(include, text)


def _params(nodedef: NodeDef, ports: dict[str, str], inputs: bool) -> tuple[OslParam, ...]:
    """The shader parameters of a nodedef's inputs or outputs, each 4-channel port followed by its companion."""
    out: list[OslParam] = []
    for name, mtype in ports.items():
        value = _default(nodedef, name, mtype) if inputs else None
        default = to_socket_value(mtype, value) if value is not None else None
        ident = _ident(name)
        out.append(OslParam(name, ident, mtype, SOCKET_TYPES[mtype], default))
        if mtype in FOUR_CHANNEL_TYPES:
            fourth = float(value[3]) if value is not None else None
            out.append(OslParam(companion(name), f"{ident}__w", "float", SOCKET_TYPES["float"], fourth))
    idents = [p.ident for p in out]
    if len(set(idents)) != len(idents):
        raise OslSourceError(f"no OSL shader for '{nodedef.name}': a port is named like another's 4th channel",
                             nodedef.source_file, nodedef.line, nodedef.name)
    return tuple(out)


def _ident(port: str) -> str:
    """The shader parameter (and socket identifier) of a port: its name, unless OSL reserves that word."""
    return f"{port}_" if port in _RESERVED else port


def _default(nodedef: NodeDef, name: str, mtype: str):
    """An input's nodedef default (inherited nodedefs included), or the type's zero, as a MaterialX value."""
    port = nodedef.input(name)
    base = nodedef.get("inherit")
    if port is None and base and nodedef.document is not None:
        parent = nodedef.document.find(base)
        port = parent.input(name) if isinstance(parent, NodeDef) else None
    text = port.get("value") if port is not None else None
    value = None
    if text is not None:
        try:
            value = parse_value(mtype, text)
        except MtlxValueError:
            value = None
    if value is None:
        value = {"float": 0.0, "integer": 0, "boolean": False}.get(mtype, (0.0,) * _WIDTH[mtype])
    return value


_WIDTH = {"color3": 3, "color4": 4, "vector2": 2, "vector3": 3, "vector4": 4}


def _literal(param: OslParam) -> str:
    """An OSL literal of a parameter's default (socket values: RGBA colours, 3D vectors)."""
    value = param.default
    if param.mtlx_type in ("integer", "boolean"):
        return str(int(value or 0))
    if isinstance(value, tuple):
        numbers = ", ".join(repr(float(v)) for v in value[:3])
        return f"{_PARAM_TYPE[param.mtlx_type]}({numbers})"
    return repr(float(value or 0.0))


def _metadata(param: OslParam) -> str:
    """OSL metadata that makes Cycles' own "Script Node Update" rebuild the sockets the import made: the label
    is the socket name (a companion's ``<port>.w``), and a boolean is a checkbox (a Bool socket)."""
    items = []
    if param.port != param.ident:
        items.append(f'string label = "{param.port}"')
    if param.mtlx_type == "boolean":
        items.append('string widget = "boolean"')
    return f" [[ {', '.join(items)} ]]" if items else ""


def _zero(mtype: str) -> str:
    return {"float": "0.0", "integer": "0", "boolean": "0"}.get(mtype, f"{_PARAM_TYPE[mtype]}(0)")


def _local_from_params(port: str, mtype: str) -> str:
    """The expression building an input's function-typed value from its shader parameter(s)."""
    name = _ident(port)
    if mtype == "vector2":
        return f"vector2({name}[0], {name}[1])"
    if mtype == "vector4":
        return f"vector4({name}[0], {name}[1], {name}[2], {name}__w)"
    if mtype == "color4":
        return f"color4({name}, {name}__w)"
    return name


def _assign_outputs(local: str, port: str, mtype: str) -> list[str]:
    name = _ident(port)
    if mtype == "vector2":
        return [f"{name} = vector({local}.x, {local}.y, 0);"]
    if mtype == "vector4":
        return [f"{name} = vector({local}.x, {local}.y, {local}.z);", f"{name}__w = {local}.w;"]
    if mtype == "color4":
        return [f"{name} = {local}.rgb;", f"{name}__w = {local}.a;"]
    return [f"{name} = {local};"]


def _shader(name: str, nodedef: NodeDef, ins: dict[str, str], outs: dict[str, str], inputs: tuple[OslParam, ...],
            outputs: tuple[OslParam, ...], attrs: dict[str, str]) -> str:
    params = [f"    {_PARAM_TYPE[p.mtlx_type]} {p.ident} = {_literal(p)}{_metadata(p)}" for p in inputs]
    params += [f"    output {_PARAM_TYPE[p.mtlx_type]} {p.ident} = {_zero(p.mtlx_type)}{_metadata(p)}"
               for p in outputs]
    body = [f"    {_FUNCTION_TYPE[t]} mxin_{n} = {_local_from_params(n, t)};" for n, t in ins.items()]
    body += [f"    {_FUNCTION_TYPE[t]} mxout_{n};" for n, t in outs.items()]
    if attrs.get("sourcecode"):
        (out_name,) = outs

        def token(m: re.Match) -> str:
            if m.group(1) not in ins:
                raise OslSourceError(f"genosl sourcecode of '{nodedef.name}' names '{m.group(1)}', which is not "
                                     "one of its inputs", nodedef.source_file, nodedef.line, nodedef.name)
            return f"mxin_{m.group(1)}"

        body.append(f"    mxout_{out_name} = {_TOKEN.sub(token, attrs['sourcecode'])};")
    else:
        args = [f"mxin_{n}" for n in ins] + [f"mxout_{n}" for n in outs]
        body.append(f"    {attrs['function']}({', '.join(args)});")
    for n, t in outs.items():
        body += [f"    {line}" for line in _assign_outputs(f"mxout_{n}", n, t)]
    return (f"// ---- {nodedef.name}: the node's inputs and outputs as the Script node's sockets\n"
            f"shader {name}(\n" + ",\n".join(params) + "\n)\n{\n" + "\n".join(body) + "\n}\n")
