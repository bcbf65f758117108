"""Evaluate an output or node of a document to a constant value, through any depth of nested nodegraphs.

What a port reads is decided by ``resolve.Resolver`` (one hop at a time, ``step``); this module only computes.

Nodes are matched to nodedefs with the library view of the document (document-local nodedefs win). A node whose
nodedef has a functional nodegraph implementation (``stdlib_ng.mtlx`` and the like) is evaluated by evaluating
that graph in a *frame* of the node instance: inside it, ``interfacename`` reaches the nodedef's input, which
reads the instance's input of that name in the caller's frame, or else the nodedef default. Graph nodes that use
further functional nodes open nested frames. Only nodes implemented in shading-language source have a Python
operator (``evaluate_ops.OPS``). Conditionals (``ifgreater``, ``ifgreatereq``, ``ifequal``, ``switch``) evaluate
their selector first and then only the branch they pass through.

Evaluation is iterative: each pending computation is a generator on an explicit stack, results are memoised by
``(id(node), output, frame)``, and a node met again while it is still being computed is a cycle. Nothing recurses,
so graphs nested thousands of levels deep and chains thousands of nodes long are fine.

Surface point (``at=(u, v)``, ``--at U,V`` on the command line): the evaluator models a flat unit square in the
z = 0 plane whose object and world spaces coincide. ``texcoord`` (any index) is ``(u, v)`` (``(u, v, 0)`` as
vector3), ``position`` is ``(u, v, 0)``, ``normal`` is ``(0, 0, 1)``, ``tangent`` ``(1, 0, 0)``, ``bitangent``
``(0, 1, 0)``; ``geomcolor`` is 0 in every channel (the square has no colour attribute: Cycles and MaterialX's OSL
read 0 there), and ``geompropvalue`` returns its ``default`` (the square has no custom properties). The
``defaultgeomprop`` of a nodedef input (UV0, Pobject, Pworld, Nobject, Nworld, Tobject, Tworld, Bobject, Bworld, or
a document's ``geompropdef`` naming one of those properties) takes the same values. Without a point, anything that
varies over the surface raises MtlxEvalError saying so.

Colour spaces and units: a color3/color4 value written on an input is converted from its active colour space
into the document's working space (``colorspace.py``: the cmlib transform graphs, evaluated by this evaluator), and
a float/vectorN value with a ``unit`` into the unit its reader's nodedef declares, else the scene unit, meter for
distances (``units.py``). Nodedef defaults are used as written. A conversion MaterialX can't do either (no
transform, an unknown unit) leaves the value as written and adds a warning to ``Evaluator.issues`` (also logged
on the ``mtlx_core.evaluate`` logger). ``target_colorspace`` and ``target_units`` choose other targets
(``target_colorspace="none"``: no colour management).

Numbers: values are computed in Python floats (float64), while MaterialX targets compute in float32, so results
may differ from a renderer's in the 7th significant digit (the noises compute in float32, as MaterialX does:
mtlx_core/noise.py). ``image`` nodes read their file at the surface point (image_eval.py: PNG, MaterialX's texel
convention, address modes and filters, the file's colour space; a missing or undecodable file raises
MtlxImageError naming the file and the node); ``tiledimage`` and the other wrappers go through their library
graphs around it. Flake noise, frame/time and derivative-based nodes are not constant-evaluable and raise
MtlxEvalError naming the blocking node.
"""

from __future__ import annotations

import logging
from collections.abc import Generator, Mapping
from dataclasses import dataclass

from .colorspace import ColorManager, MtlxColorSpaceError, convert_color
from .errors import Issue, MtlxError, MtlxEvalError, MtlxUsageError, Severity
from .evaluate_ops import OPS, SELECTORS, Args, OpError
from .image_eval import ImageFileError, MtlxImageError, file_name, image_lookup
from .library import Library
from .model import Document, Element, Node, NodeDef, NodeGraph, Output, Port
from .resolve import Resolver, resolved_filename
from .units import UnitManager
from .values import CLOSURE_TYPES, VECTOR_SIZES, Value, parse_value

_log = logging.getLogger(__name__)

# Values of the standard geometric properties on the modelled surface, as functions of (u, v).
_GEOMPROP_VALUES = {
    "texcoord": lambda u, v, t: (u, v) if t == "vector2" else (u, v, 0.0),
    "position": lambda u, v, t: (u, v, 0.0),
    "normal": lambda u, v, t: (0.0, 0.0, 1.0),
    "tangent": lambda u, v, t: (1.0, 0.0, 0.0),
    "bitangent": lambda u, v, t: (0.0, 1.0, 0.0),
    "geomcolor": lambda u, v, t: 0.0 if t == "float" else (0.0,) * VECTOR_SIZES.get(t, 3),
}
_NOT_VALUES = CLOSURE_TYPES - {"multioutput"}
# geompropvalue reads a named property the modelled surface doesn't have: its default applies.
_GEOMETRIC = frozenset(_GEOMPROP_VALUES) | {"geompropvalue", "geompropvalueuniform"}

# Categories that can't be computed as a constant, with the reason the error gives.
NOT_CONSTANT: dict[str, str] = {
    **dict.fromkeys(("tiledimage", "latlongimage", "triplanarprojection", "hextiledimage",
                     "hextilednormalmap"), "reads a texture file"),
    **dict.fromkeys(("flake2d", "flake3d"), "is a flake noise, which the core doesn't model"),
    **dict.fromkeys(("frame", "time"), "depends on the host application's frame and time"),
    **dict.fromkeys(("heighttonormal", "bump"), "needs screen-space derivatives of its input"),
    "normalmap": "maps a tangent-space normal into world space, which the evaluator doesn't model",
    "blur": "needs a neighbourhood of the surface point",
    **dict.fromkeys(("transformpoint", "transformvector", "transformnormal"),
                    "needs the renderer's space transforms"),
}


@dataclass(frozen=True)
class Result:
    """A computed value and its MaterialX type."""

    type: str
    value: Value


class _Frame:
    """One instance of a functional nodegraph: the node that uses it, its nodedef, the graph, the caller's frame."""

    __slots__ = ("graph", "key", "node", "nodedef", "parent")

    def __init__(self, node: Node, nodedef: NodeDef, graph: NodeGraph, parent: _Frame | None, key: int):
        self.node, self.nodedef, self.graph, self.parent, self.key = node, nodedef, graph, parent, key


_MISSING = object()
Request = tuple  # ("port", port, frame) or ("node", node, output, frame)
Task = Generator[Request, Result, Result]


class Evaluator:
    """Computes constant values of a document's outputs, nodes and inputs.

    ``library`` supplies nodedefs and implementation graphs; without one, the standard libraries are loaded.
    ``target_colorspace`` (default: the document's working space) and ``target_units`` (unittype -> unit, default
    ``{"distance": "meter"}``) are what values are converted into; ``issues`` collects the conversions that
    couldn't be done.
    """

    def __init__(self, doc: Document, library: Library | None = None, *, target_colorspace: str | None = None,
                 target_units: Mapping[str, str] | None = None):
        if library is None:
            from .library import load_library

            library = load_library()
        self.doc = doc
        self.library = library.with_document(doc)
        self.resolver = Resolver(self.library)
        self._frames: dict[tuple[int, int], _Frame] = {}
        self._geompropdefs: dict[str, Element] = {}
        for d in [*doc.all_documents(), *self.library.documents]:
            for el in d.elements("geompropdef"):
                self._geompropdefs.setdefault(el.name, el)
        self._at: tuple[float, float] | None = None
        self.colors = ColorManager(self.library, doc, target_colorspace)
        self.units = UnitManager(self.library, target_units)
        self.issues: list[Issue] = []

    # -- public API -------------------------------------------------------------------------------------------
    def evaluate_path(self, path: str, at: tuple[float, float] | None = None) -> Result:
        """Evaluate the element at a name path: an output, a node (its only output), a node's named output
        (``graph/node/outname``), a nodegraph with one output, or an input."""
        parts = [p for p in path.strip("/").split("/") if p]
        if not parts:
            raise MtlxUsageError("empty path", self.doc.filename)
        el = self.doc.find(parts[0])
        for part in parts[1:-1]:
            el = el.child(part) if el is not None else None
        target = el if len(parts) == 1 else (el.child(parts[-1]) if el is not None else None)
        if target is None and isinstance(el, Node) and len(parts) > 1:
            return self._run(("node", el, self._check_output(el, parts[-1], path), None), at)
        if isinstance(target, Port):
            return self.evaluate_port(target, at)
        if isinstance(target, Node):
            outputs = self._output_names(target)
            if len(outputs) > 1:
                raise MtlxUsageError(f"node '{path}' has {len(outputs)} outputs ({', '.join(outputs)}); "
                                     f"name one, e.g. '{path}/{outputs[0]}'", self.doc.filename, target.line,
                                     target.name_path)
            return self._run(("node", target, None, None), at)
        if isinstance(target, NodeGraph):
            outs = target.outputs()
            if len(outs) != 1:
                names = ", ".join(o.name for o in outs) or "none"
                raise MtlxUsageError(f"nodegraph '{path}' has {len(outs)} outputs ({names}); name one",
                                     self.doc.filename, target.line, target.name_path)
            return self.evaluate_port(outs[0], at)
        what = "no element" if target is None else f"a <{target.tag}>, which has no value,"
        raise MtlxUsageError(f"{what} at path '{path}'", self.doc.filename)

    def evaluate_port(self, port: Port, at: tuple[float, float] | None = None) -> Result:
        """Evaluate what an input or output reads (an output declared on a node instance: that node output)."""
        if isinstance(port, Output) and isinstance(port.parent, Node):
            return self._run(("node", port.parent, port.name, None), at)
        return self._run(("port", port, None), at)

    def _check_output(self, node: Node, name: str, path: str) -> str:
        names = self._output_names(node)
        if name not in names:
            raise MtlxUsageError(f"no element at path '{path}': node '{node.name}' has no output '{name}'",
                                 self.doc.filename, node.line, node.name_path)
        return name

    def _output_names(self, node: Node) -> list[str]:
        nd = self.library.match(node)
        declared = [o.name for o in (nd.outputs() if nd is not None else node.outputs())]
        return declared or ["out"]

    # -- the iterative driver ---------------------------------------------------------------------------------
    def _run(self, root: Request, at: tuple[float, float] | None) -> Result:
        self._at = (float(at[0]), float(at[1])) if at is not None else None
        memo: dict[tuple, Result] = {}
        active: set[tuple] = set()
        stack: list[tuple[tuple, Task]] = []
        value: Result | None = None
        pending: Request | None = root
        while True:
            if pending is not None:
                key = _key(pending)
                hit = memo.get(key, _MISSING)
                if hit is not _MISSING:
                    value = hit  # type: ignore[assignment]
                else:
                    if key in active:
                        raise self._cycle(pending)
                    active.add(key)
                    task = self._port(*pending[1:]) if pending[0] == "port" else self._node(*pending[1:])
                    stack.append((key, task))
                    value = None
                pending = None
            if not stack:
                assert value is not None
                return value
            key, task = stack[-1]
            try:
                pending = task.send(value)  # type: ignore[arg-type]
            except StopIteration as stop:
                stack.pop()
                active.discard(key)
                memo[key] = value = stop.value

    def _cycle(self, request: Request) -> MtlxEvalError:
        el = request[1]
        return self._error(el, request[-1], f"'{el.name}' depends on itself: the graph has a cycle")

    # -- ports ------------------------------------------------------------------------------------------------
    def _port(self, port: Port, frame: _Frame | None) -> Task:
        kind, el, output = self._follow(port, frame)
        if kind == "node":
            return (yield ("node", el, output, frame))
        if kind == "interface":
            # A nodedef input reached from inside an implementation graph: the calling instance decides.
            if frame is not None:
                supplied = frame.node.input(el.name)
                if supplied is not None:
                    return (yield ("port", supplied, frame.parent))
                # The instance's own default, so an error names the instance in the caller's frame.
                return self._default(el, frame.node, frame.parent)
            return self._default(el, None, None)
        if kind == "graph_input":
            # An input the functional graph declares itself: the instance's input wins, then the graph's value.
            assert frame is not None
            supplied = frame.node.input(el.name)
            if supplied is not None:
                return (yield ("port", supplied, frame.parent))
            if "value" in el.attrs:
                return self._managed(self._parse(el, el.type, frame), el, port, frame)
            nd_input = frame.nodedef.input(el.name)
            return self._default(nd_input or el, frame.node, frame.parent)
        if kind == "value":
            return self._managed(self._parse(el, el.type or port.type, frame), el, port, frame)
        # Unconnected: a node input takes its nodedef's default; a graph input or output has only its type.
        if isinstance(el, Output):
            raise self._error(el, frame, f"output '{el.name}' is connected to nothing")
        owner = el.parent
        if isinstance(owner, Node):
            nd = self.library.match(owner)
            nd_input = nd.input(el.name) if nd is not None else None
            if nd_input is not None:
                return self._default(nd_input, owner, frame)
        return Result(el.type, _zero(el.type))

    def _follow(self, port: Port, frame: _Frame | None) -> tuple[str, Element, str | None]:
        """Resolver.source, also stopping at an input of the current frame's functional graph, which the
        calling instance may override."""
        found = self.resolver.source(port, stop_at=frame.graph if frame is not None else None)
        return found.kind, found.element, found.output

    def _parse(self, el: Element, type_name: str, frame: _Frame | None) -> Result:
        try:
            return Result(type_name, parse_value(type_name, el.attrs.get("value", "")))
        except MtlxError as exc:
            raise self._error(el, frame, f"bad {type_name} value: {exc.message}") from None

    def _managed(self, result: Result, holder: Element, reader: Element, frame: _Frame | None) -> Result:
        """A value written on an input, colour-managed and unit-converted (``holder`` has the value; ``reader`` is
        the input that reads it, the same one or an input whose ``interfacename`` led there). A filename keeps
        its holder's fileprefix, folder and colour space for the image lookup (image_eval.FileName)."""
        if result.type == "filename" and result.value:
            written = str(result.value)
            prefixed = resolved_filename(holder) if isinstance(holder, Port) else written
            return Result("filename", file_name(written, prefixed or written, holder.source_file,
                                                self.colors.source_space(holder)))
        value, why = self.colors.manage(result.value, result.type, holder)
        if why is not None:
            self._warn(holder, frame, why, "colorspace-unsupported")
        value, why = self.units.manage(value, result.type, holder, reader)
        if why is not None:
            self._warn(holder, frame, why, "unit-unsupported")
        return result if value is result.value else Result(result.type, value)

    def _warn(self, el: Element, frame: _Frame | None, message: str, code: str) -> None:
        located = self._error(el, frame, message)
        issue = Issue(Severity.WARNING, located.message, located.file, located.line, located.name_path, code)
        if issue not in self.issues:  # a value read in many frames is reported once
            self.issues.append(issue)
            _log.warning("%s", issue)

    def _default(self, nd_input: Element, node: Node | None, frame: _Frame | None) -> Result:
        """A nodedef input's default: its geometric property at the surface point, else its value, else zero."""
        type_name = nd_input.type
        geomprop = nd_input.get("defaultgeomprop")
        if geomprop:
            blocker = node if node is not None else nd_input
            if self._at is None:
                raise self._error(blocker, frame, f"input '{nd_input.name}' defaults to the geometric property "
                                  f"'{geomprop}', which varies over the surface; evaluate at a surface point "
                                  "(--at U,V)")
            return Result(type_name, self._geomprop(geomprop, type_name, blocker, frame))
        if "value" in nd_input.attrs:
            return self._parse(nd_input, type_name, frame)
        return Result(type_name, _zero(type_name))

    def _geomprop(self, name: str, type_name: str, blocker: Element, frame: _Frame | None) -> Value:
        definition = self._geompropdefs.get(name)
        prop = definition.get("geomprop") if definition is not None else None
        if prop not in _GEOMPROP_VALUES:
            raise self._error(blocker, frame, f"geometric property '{name}' is not modelled by the evaluator "
                              "(only position, normal, tangent, bitangent, texcoord and geomcolor are)")
        u, v = self._at  # type: ignore[misc]
        return _GEOMPROP_VALUES[prop](u, v, type_name)

    # -- nodes ------------------------------------------------------------------------------------------------
    def _node(self, node: Node, output: str | None, frame: _Frame | None) -> Task:
        nd = self.library.match(node)
        category = nd.node if nd is not None else self.library.category_of(node)
        declared = nd.outputs() if nd is not None else node.outputs()
        if output is None:
            if len(declared) > 1:
                raise self._error(node, frame, f"'{node.name}' has {len(declared)} outputs; the connection must "
                                  "name one with output=")
            out_port = declared[0] if declared else None
        else:
            out_port = next((o for o in declared if o.name == output), None)
            if out_port is None and declared:
                raise self._error(node, frame, f"'{node.name}' has no output '{output}'")
        out_name = out_port.name if out_port is not None else (output or "out")
        out_type = out_port.type if out_port is not None else node.type
        if out_type in _NOT_VALUES:
            raise self._error(node, frame, f"'{node.name}' outputs a {out_type}, a closure with no constant value")

        graph = self.library.implementation_graph(nd) if nd is not None else None
        if graph is not None:
            inner = self._enter(node, nd, graph, frame)
            outs = graph.outputs()
            graph_out = graph.output_port(out_name) or (outs[0] if len(outs) == 1 else None)
            if graph_out is None:
                raise self._error(node, frame, f"implementation graph '{graph.name}' has no output '{out_name}'")
            result = yield ("port", graph_out, inner)
            return Result(out_type, result.value)

        if category in _GEOMETRIC:
            return (yield from self._geometric(node, category, out_type, frame))
        if category in NOT_CONSTANT:
            raise self._error(node, frame, f"not constant-evaluable: {category} node '{node.name}' "
                              f"{NOT_CONSTANT[category]}")
        op = self._image_op(node, frame) if category == "image" else OPS.get(category)
        if op is None and category not in SELECTORS:
            why = "no matching nodedef and no operator" if nd is None else "no implementation graph and no operator"
            raise self._error(node, frame, f"not constant-evaluable: {category} node '{node.name}' has {why}")
        if nd is None:
            inputs = {i.name: i for i in node.inputs()}
        else:
            inputs = {i.name: i for i in nd.inputs()}
        values: dict[str, Value] = {}
        types: dict[str, str] = {}

        def need(name: str) -> Generator[Request, Result, None]:
            supplied = node.input(name)
            if supplied is not None:
                result = yield ("port", supplied, frame)
            else:
                result = self._default(inputs[name], node, frame)
            values[name], types[name] = result.value, result.type

        if category in SELECTORS:
            selector_names, pick = SELECTORS[category]
            for name in selector_names:
                if name in inputs:
                    yield from need(name)
            choice = self._call(node, frame, lambda: pick(values))
            if isinstance(choice, bool) and "in1" not in inputs:
                return Result(out_type, choice)  # the boolean-output variants
            chosen = ("in1" if choice else "in2") if isinstance(choice, bool) else choice
            if chosen not in inputs:
                return Result(out_type, _zero(out_type))
            yield from need(chosen)
            return Result(out_type, values[chosen])

        for name in inputs:
            yield from need(name)
        args = Args(values, types, out_type, tuple(o.name for o in declared) or ("out",))
        value = self._call(node, frame, lambda: op(args))
        if isinstance(value, dict):
            if out_name not in value:
                raise self._error(node, frame, f"'{node.name}' has no output '{out_name}'")
            value = value[out_name]
        return Result(out_type, value)

    def _geometric(self, node: Node, category: str, out_type: str, frame: _Frame | None) -> Task:
        if self._at is None:
            raise self._error(node, frame, f"{category} node '{node.name}' varies over the surface; evaluate at a "
                              "surface point (--at U,V)")
        if category in _GEOMPROP_VALUES:
            return Result(out_type, _GEOMPROP_VALUES[category](*self._at, out_type))
        supplied = node.input("default")
        if supplied is not None:
            return (yield ("port", supplied, frame))
        nd = self.library.match(node)
        nd_default = nd.input("default") if nd is not None else None
        return self._default(nd_default, node, frame) if nd_default is not None else Result(out_type,
                                                                                             _zero(out_type))

    def _image_op(self, node: Node, frame: _Frame | None):
        """The image lookup (image_eval.py), converting colours from the file's space into the target one."""

        def convert(value: Value, type_name: str, space: str) -> Value:
            if not self.colors.enabled:
                return value
            try:
                return convert_color(value, space, self.colors.target, self.library)
            except MtlxColorSpaceError as exc:
                self._warn(node, frame, f"{exc.message}; the image's values are used as read",
                           "colorspace-unsupported")
                return value

        return lambda args: image_lookup(args.values, args.out, convert)

    def _call(self, node: Node, frame: _Frame | None, fn):
        try:
            return fn()
        except ImageFileError as exc:
            located = self._error(node, frame, f"image node '{node.name}': {exc}")
            raise MtlxImageError(located.message, located.file, located.line, located.name_path) from None
        except OpError as exc:
            raise self._error(node, frame, f"{node.category} node '{node.name}': {exc}") from None
        except (ArithmeticError, ValueError, TypeError, LookupError) as exc:
            raise self._error(node, frame, f"{node.category} node '{node.name}' can't be computed from its "
                              f"inputs ({type(exc).__name__}: {exc})") from None

    def _enter(self, node: Node, nd: NodeDef, graph: NodeGraph, frame: _Frame | None) -> _Frame:
        f = frame
        while f is not None:
            if f.nodedef is nd:
                raise self._error(node, frame, f"nodedef '{nd.name}' is implemented by a graph that uses itself")
            f = f.parent
        key = (id(node), frame.key if frame is not None else 0)
        found = self._frames.get(key)
        if found is None:
            found = self._frames[key] = _Frame(node, nd, graph, frame, len(self._frames) + 1)
        return found

    # -- errors -----------------------------------------------------------------------------------------------
    def _error(self, el: Element, frame: _Frame | None, message: str) -> MtlxEvalError:
        """An error located at the document's own blocking element. Inside implementation graphs that is the
        outermost calling node; the chain of graphs is named in the message."""
        if frame is None:
            return MtlxEvalError(message, el.source_file, el.line, el.name_path)
        chain = []
        f = frame
        while f.parent is not None:
            chain.append(f.graph.name)
            f = f.parent
        chain.append(f.graph.name)
        outer = f.node
        inside = " -> ".join(reversed(chain))
        return MtlxEvalError(f"{message} (inside {inside}, at {el.name_path})", outer.source_file, outer.line,
                             outer.name_path)


def _key(request: Request) -> tuple:
    frame = request[-1]
    fkey = frame.key if frame is not None else 0
    if request[0] == "port":
        return ("p", id(request[1]), fkey)
    return ("n", id(request[1]), request[2], fkey)


def _zero(type_name: str) -> Value:
    """MaterialX's implicit default: zero in every channel, identity matrices, false, empty strings."""
    if type_name == "matrix33":
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    if type_name == "matrix44":
        return tuple(1.0 if i % 5 == 0 else 0.0 for i in range(16))
    size = VECTOR_SIZES.get(type_name)
    if size is not None:
        return 0.0 if size == 1 else (0.0,) * size
    if type_name == "integer":
        return 0
    if type_name == "boolean":
        return False
    return ""
