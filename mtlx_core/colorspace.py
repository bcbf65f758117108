"""Colour management of color3/color4 values, as MaterialX's default colour management system does it.

Public functions (flatten and the Blender import use them too):

* ``working_colorspace(doc)``: the space values are computed in: the document's ``colorspace``; a document that
  declares none gets ``lin_rec709``, the target every MaterialX application sets (MaterialXView, the render tests,
  the texture baker: ``GenOptions.targetColorSpaceOverride``). ``"none"`` means no colour management.
* ``active_colorspace(element, document)``: the space a value is written in: the element's own ``colorspace``,
  else the nearest ancestor's (MaterialX's ``Element::getActiveColorSpace``). A document included by ``document``
  that declares no space inherits the including document's (spec, "Color Spaces"). ``""`` when nothing says.
* ``convert_color(value, from_space, to_space, library)``: one conversion; raises MtlxColorSpaceError when the
  library has no transform.
* ``transform_nodedef(library, from_space, to_space, type_name)`` and ``supported_transforms(library)``.
* ``ColorManager``: what the evaluator uses: the rule below, with caches, reporting instead of raising.

The rule (MaterialX 1.39.5 ``ShaderGraph::populateColorTransformMap`` and ``DefaultColorManagementSystem``):
only color3 and color4 values are converted; nothing happens when either space is empty or ``none`` or when both
are the same after renaming the aliases (``ALIASES``: ``gamma22`` → ``g22_rec709``, ``lin_ap1`` → ``acescg``, the
ColorInterop ``*_scene`` names …; ``lin_srgb`` is ours: the same primaries and encoding as ``lin_rec709``, which
MaterialX can't convert and leaves as written, the same value). Otherwise the transform is the nodedef whose node
is ``<from>_to_<to>`` with an output of the value's type, looked up in the library and the document; the cmlib
library defines them as nodegraphs of stdlib nodes, and the conversion evaluates that graph with our own
evaluator, so the numbers are MaterialX's by construction (computed in float64; MaterialX's shaders compute in
float32).

cmlib only converts *into* ``lin_rec709``. In a document whose working space is another one (``acescg``, say),
MaterialX finds no ``srgb_texture_to_acescg`` and leaves the value as written (1.39.5 prints "Unsupported color
space transform"); it does not chain through ``lin_rec709``. Neither do we: the value is left and the reason is
reported. A document can define its own ``<from>_to_<to>`` nodedef (with a nodegraph) and it is used. MaterialX
applications don't meet this case: they target ``lin_rec709`` whatever the document says (``Evaluator(...,
target_colorspace="lin_rec709")`` does the same: an acescg document's untagged values are then converted too).

Which values: values written on inputs (a node's, a nodegraph's interface input, a constant's ``value``). A
nodedef's default values are used as written, whatever their ``colorspace`` (MaterialX converts only inputs the
node instance declares). ``filename`` inputs carry the colour space of the image file, not a value, and are never
converted here. The space of a value is the active colour space of the input that holds it; in a compound
nodegraph that is the graph's interface input. (MaterialX 1.39.5's shader generator ignores a ``colorspace`` on
the interface input itself and uses the inner input's, which the spec doesn't support.)
"""

from __future__ import annotations

import weakref

from .errors import MtlxError
from .library import Library
from .model import Document, Element, Input, NodeDef, make_element
from .values import Value

COLOR_TYPES = frozenset({"color3", "color4"})
NONE = "none"
# What a document without a colorspace is converted into: MaterialX applications set this target themselves.
DEFAULT_WORKING_SPACE = "lin_rec709"

# Names MaterialX's default CMS renames before looking a transform up: legacy names and the ASWF ColorInterop
# (NanoColor, USD) names of 1.39. lin_srgb (a name the spec lists) has the primaries and encoding of lin_rec709.
ALIASES: dict[str, str] = {
    "gamma18": "g18_rec709",
    "gamma22": "g22_rec709",
    "gamma24": "rec709_display",
    "lin_ap1": "acescg",
    "lin_srgb": "lin_rec709",
    "lin_ap1_scene": "acescg",
    "lin_rec709_scene": "lin_rec709",
    "lin_p3d65_scene": "lin_displayp3",
    "lin_adobergb_scene": "lin_adobergb",
    "srgb_rec709_scene": "srgb_texture",
    "g22_rec709_scene": "g22_rec709",
    "g18_rec709_scene": "g18_rec709",
    "g22_ap1_scene": "g22_ap1",
    "srgb_p3d65_scene": "srgb_displayp3",
    "g22_adobergb_scene": "adobergb",
}


class MtlxColorSpaceError(MtlxError):
    """No transform between two colour spaces, or one that can't be computed."""


def canonical_colorspace(name: str) -> str:
    """A colour space name as the transforms are named (aliases renamed); ``""`` stays empty."""
    name = name.strip()
    return ALIASES.get(name, name)


def working_colorspace(doc: Document, default: str = DEFAULT_WORKING_SPACE) -> str:
    """The working colour space of a document: its ``colorspace`` attribute, else ``default``."""
    return doc.attrs.get("colorspace") or default


def active_colorspace(element: Element, document: Document | None = None) -> str:
    """The colour space of an element's values: its own ``colorspace``, else the nearest ancestor's; past the root
    of a document that ``document`` includes (transitively), the including documents'. ``""`` if none says."""
    includers = _includers(document) if document is not None else {}
    el: Element | None = element
    while el is not None:
        space = el.attrs.get("colorspace")
        if space is not None:
            return space
        el = el.parent if el.parent is not None else includers.get(id(el))
    return ""


def needs_conversion(from_space: str, to_space: str) -> bool:
    """Whether MaterialX would convert a colour from one space to the other."""
    src, dst = canonical_colorspace(from_space), canonical_colorspace(to_space)
    return bool(src) and bool(dst) and NONE not in (src, dst) and src != dst


def transform_nodedef(library: Library, from_space: str, to_space: str, type_name: str) -> NodeDef | None:
    """The nodedef that converts a color3/color4 from one space to another, or None."""
    category = f"{canonical_colorspace(from_space)}_to_{canonical_colorspace(to_space)}"
    for nd in library.nodedefs_for(category):
        if any(out.type == type_name for out in library.nodedef_outputs(nd)):
            return nd
    return None


def supported_transforms(library: Library) -> list[tuple[str, str]]:
    """Every (from, to) pair the library has a colour transform for (nodedefs ``<from>_to_<to>`` whose inputs and
    outputs are all color3/color4), sorted."""
    pairs = set()
    for category in library.categories():
        src, sep, dst = category.partition("_to_")
        if not sep:
            continue
        nodedefs = library.nodedefs_for(category)
        types = {out.type for nd in nodedefs for out in library.nodedef_outputs(nd)}
        if types and types <= COLOR_TYPES and all(i.type in COLOR_TYPES for nd in nodedefs for i in nd.inputs()):
            pairs.add((src, dst))
    return sorted(pairs)


def convert_color(value: Value, from_space: str, to_space: str, library: Library | None = None) -> Value:
    """A color3 (3 floats) or color4 (4 floats; alpha is kept) converted between two colour spaces with the
    library's transform. A value that needs no conversion is returned as it is."""
    if not isinstance(value, tuple) or len(value) not in (3, 4):
        raise MtlxColorSpaceError(f"a colour value is 3 or 4 numbers, not {value!r}")
    if library is None:
        from .library import load_library

        library = load_library()
    type_name = "color3" if len(value) == 3 else "color4"
    if not needs_conversion(from_space, to_space):
        return value
    return _converter(library).convert(value, type_name, from_space, to_space)


class _Converter:
    """Runs transform graphs with the evaluator on a one-node document; results are cached."""

    def __init__(self, library: Library):
        self.library = library
        self._runs: dict[tuple[str, str], tuple] = {}
        self._cache: dict[tuple, Value] = {}

    def convert(self, value: Value, type_name: str, from_space: str, to_space: str) -> Value:
        key = (value, type_name, canonical_colorspace(from_space), canonical_colorspace(to_space))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        nd = transform_nodedef(self.library, from_space, to_space, type_name)
        if nd is None:
            raise MtlxColorSpaceError(_unsupported(self.library, from_space, to_space, type_name))
        evaluator, holder = self._runner(nd, type_name)
        holder.attrs["value"] = ", ".join(repr(float(c)) for c in value)
        try:
            result = evaluator.evaluate_path("cm").value
        except MtlxError as exc:
            raise MtlxColorSpaceError(f"transform {nd.name} failed: {exc.message}") from None
        if len(self._cache) < 100_000:  # a bound, so a huge document can't grow it without end
            self._cache[key] = result
        return result

    def _runner(self, nd: NodeDef, type_name: str):
        found = self._runs.get((nd.name, type_name))
        if found is None:
            from .evaluate import Evaluator

            doc = Document(attrs={"version": "1.39"})
            node = make_element(nd.node, {"name": "cm", "type": type_name, "nodedef": nd.name}, doc)
            holder = make_element("input", {"name": _input_name(nd), "type": type_name, "value": ""}, node)
            # The transform's own values are in no colour space: nothing inside may be converted again.
            found = self._runs[(nd.name, type_name)] = (Evaluator(doc, self.library, target_colorspace=NONE),
                                                        holder)
        return found


_converters: weakref.WeakKeyDictionary[Library, _Converter] = weakref.WeakKeyDictionary()


def _converter(library: Library) -> _Converter:
    found = _converters.get(library)
    if found is None:
        found = _converters[library] = _Converter(library)
    return found


def _input_name(nd: NodeDef) -> str:
    inputs = [i for i in nd.inputs() if i.type in COLOR_TYPES]
    return inputs[0].name if inputs else "in"


def _unsupported(library: Library, from_space: str, to_space: str, type_name: str) -> str:
    src, dst = canonical_colorspace(from_space), canonical_colorspace(to_space)
    renamed = f" ('{from_space}' is '{src}')" if src != from_space.strip() else ""
    sources = sorted({s for s, d in supported_transforms(library) if d == dst})
    known = f"it converts into '{dst}' from {', '.join(sources)}" if sources else f"it converts nothing into '{dst}'"
    return (f"no colour transform from '{from_space}' to '{to_space}'{renamed} for {type_name} in the library "
            f"(no {src}_to_{dst} nodedef; {known})")


def _includers(document: Document | None) -> dict[int, Document]:
    """id(included document) -> the document that includes it (the first one, in document order)."""
    found: dict[int, Document] = {}
    if document is None:
        return found
    stack = [document]
    while stack:
        doc = stack.pop()
        for _, child in doc.included:
            if id(child) not in found and child is not document:
                found[id(child)] = doc
                stack.append(child)
    return found


class ColorManager:
    """Converts the colour values of one document into a target space (by default its working space).

    ``manage`` answers the converted value and, when MaterialX would convert but can't, the reason, leaving the
    value as written.
    """

    def __init__(self, library: Library, document: Document, target: str | None = None):
        self.library = library
        self.document = document
        self.target = working_colorspace(document) if target is None else target
        self._includers = _includers(document)
        # id(scope element) -> (element, its active colour space); the element keeps the id valid.
        self._spaces: dict[int, tuple[Element, str]] = {}

    @property
    def enabled(self) -> bool:
        return bool(self.target) and canonical_colorspace(self.target) != NONE

    def source_space(self, holder: Element) -> str:
        """``active_colorspace(holder, document)``, with the answers for enclosing scopes cached: deep graphs
        holding many colours walk each scope once."""
        walked: list[Element] = []
        el: Element | None = holder
        space = ""
        while el is not None:
            cached = self._spaces.get(id(el))
            if cached is not None:
                space = cached[1]
                break
            own = el.attrs.get("colorspace")
            if own is not None:
                space = own
                walked.append(el)
                break
            walked.append(el)
            el = el.parent if el.parent is not None else self._includers.get(id(el))
        for scope in walked:
            if not isinstance(scope, Input):  # inputs are leaves: caching them would only grow the table
                self._spaces[id(scope)] = (scope, space)
        return space

    def transform(self, holder: Element, type_name: str) -> NodeDef | None:
        """The transform nodedef a value written on ``holder`` goes through, or None: no conversion is needed, or
        the library has no transform (then ``manage`` says why)."""
        source = self.source_space(holder) if type_name in COLOR_TYPES and self.enabled else ""
        if not needs_conversion(source, self.target):
            return None
        return transform_nodedef(self.library, source, self.target, type_name)

    def manage(self, value: Value, type_name: str, holder: Element) -> tuple[Value, str | None]:
        """A value written on ``holder``, in the target space; or as written, with why it couldn't be."""
        if type_name not in COLOR_TYPES or not self.enabled:
            return value, None
        source = self.source_space(holder)
        if not needs_conversion(source, self.target):
            return value, None
        try:
            return _converter(self.library).convert(value, type_name, source, self.target), None
        except MtlxColorSpaceError as exc:
            return value, f"{exc.message}; the value is used as written"

