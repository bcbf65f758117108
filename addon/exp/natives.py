"""The export passes over whole trees and documents, around unmap (gather -> expand_natives -> unmap ->
finish_filenames -> write); passes.py runs the first three for export and publish alike.

``expand_natives`` replaces every native node of the gathered trees by the nodes of its expansion
(reverse.expansion), each carrying the record unmap writes as it writes imported nodes, and makes Blender's
implicit link conversions explicit, so the document only connects ports of one type: a colour into a float
socket is its luminance (Blender's luma weights), a vector its average, a float into a colour or vector a
broadcast (convert), colour <-> vector a convert. Names are made unique in each graph, and across materials,
which share the document scope. ``finish_filenames`` makes the image files this export wrote relative to the
document and factors their common folder into ``fileprefix``.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

from ...mtlx_core.library import Library
from ...mtlx_core.model import Document, Element, Input, NodeGraph
from ...mtlx_core.values import CLOSURE_TYPES
from ..context import is_shared_group
from ..table.recipe import port_types
from ..table.reverse import expansion, record
from ..table.reverse_nodes import BLENDER_LUMA, NO_EQUIVALENT, Feed, Part, sock, val
from ..table.reverse_nodes2 import LOST_OUTPUTS, lost_reason
from ..table.reverse_textures2 import LOST
from ..table.types import interface_type
from .records import GInterfaceSocket, GNode, GSocket, GTree, Trees
from .unmap import Unmapper, mtlx_name

_IGNORED = frozenset({"NodeGroupInput", "NodeGroupOutput", "NodeReroute", "NodeFrame", "ShaderNodeGroup"})
_KIND_OF_TYPE = {"float": "VALUE", "integer": "INT", "boolean": "BOOLEAN", "color3": "RGBA", "color4": "RGBA",
                 "vector2": "VECTOR", "vector3": "VECTOR", "vector4": "VECTOR"}
_VECTORISH = frozenset({"color3", "vector3", "vector2"})


# -- the export pre-pass ----------------------------------------------------------------------------------------
@dataclass
class NativeExport:
    warnings: list[str] = field(default_factory=list)
    files: set[str] = field(default_factory=set)  # image files written (absolute): see finish_filenames
    expanded: int = 0


def expand_natives(trees: Trees, library: Library, surface: str = "open_pbr") -> NativeExport:
    """Replace every native node of the gathered trees by the nodes of its expansion, each carrying its record
    (unmap then writes them as it writes imported nodes), and give links whose ends have different MaterialX
    types the conversion Blender makes implicitly. Nodes with no equivalent stay, for unmap to report."""
    done = NativeExport()
    # Material trees share the document scope: their new nodes must not take each other's names either.
    scope = {t.name for t in trees.values() if t.kind == "material"}
    for tree in trees.values():
        if is_shared_group(tree.name):
            # The importer's recipe and definition groups: the node instancing one is written back as its own
            # MaterialX element, never from the group's contents, so expanding them would only warn falsely.
            continue
        taken = scope if tree.kind == "material" else {s.name for s in tree.interface}
        taken |= {mtlx_name(n) for n in tree.nodes if not _is_native(n)}
        types = _expand_tree(tree, library, surface, done, taken)
        _convert_links(tree, trees, library, types, done, taken)
    return done


def _is_native(node: GNode) -> bool:
    custom = node.custom
    # Material Output stays for reverse_node: the exporter names its surfacematerial after the material.
    return not (custom.get("mtlx_category") or custom.get("mtlx_generated") or custom.get("mtlx_defaultgeomprop")
                or node.bl_idname in _IGNORED or node.bl_idname == "ShaderNodeOutputMaterial")


def _unique(name: str, taken: set[str]) -> str:
    base = mtlx_name(GNode(name, ""))
    out, i = base, 1
    while out in taken:
        out, i = f"{base}_{i}", i + 1
    taken.add(out)
    return out


Types = dict[str, tuple[dict[str, str], dict[str, str]]]  # synthetic node -> (input types, output types)


def _expand_tree(tree: GTree, library: Library, surface: str, done: NativeExport, taken: set[str]) -> Types:
    types: Types = {}
    nodes: list[GNode] = []
    pending: list[tuple[GNode, Part]] = []  # records are made once the links are final
    rewire: dict[tuple[str, str], tuple[str, str] | None] = {}
    for node in tree.nodes:
        if not _is_native(node):
            nodes.append(node)
            continue
        where = f"{tree.name}/{node.name}"
        exp = expansion(node, library, surface, tree)
        if exp is None:
            reason = (NO_EQUIVALENT.get(node.bl_idname) or LOST.get(node.bl_idname) or lost_reason(node)
                      or "no exact MaterialX equivalent")
            done.warnings.append(f"{where}: {reason}; links from it are dropped (their sockets' values stay)")
            rewire.update({(node.name, s.identifier): None for s in node.outputs})
            nodes.append(node)  # unmap reports it as unsupported
            continue
        done.warnings += [f"{where}: {w}" for w in exp.warnings]
        lost = LOST_OUTPUTS.get(node.bl_idname, {})
        done.warnings += [f"{where}: output '{s.identifier}' is lost ({lost.get(s.identifier, 'no MaterialX form')});"
                          " its links are dropped" for s in node.outputs if s.from_kind and s.identifier not in
                          exp.outputs]
        names = {p.key: _unique(node.name if not p.key else f"{node.name}_{p.key}", taken) for p in exp.parts}
        kinds = {tgt: node.output(b).kind for b, tgt in exp.outputs.items() if node.output(b) is not None}
        for p in exp.parts:
            nodes.append(_synthesize(p, names, node, library, types, kinds, pending))
            if p.nodedef.startswith("ND_image_") and isinstance(p.inputs["file"].value, str):
                done.files.add(p.inputs["file"].value)
        for s in node.outputs:
            target = exp.outputs.get(s.identifier)
            rewire[(node.name, s.identifier)] = (names[target[0]], target[1]) if target else None
        done.expanded += 1
    for n in nodes:
        for s in n.inputs:
            if any(link in rewire for link in s.links):
                moved = [rewire.get(link, link) for link in s.links]
                s.links = [link for link in moved if link is not None]
    for g, p in pending:
        _set_record(g, p, library)
    tree.nodes[:] = nodes
    return types


def _synthesize(p: Part, names: dict[str, str], node: GNode, library: Library, types: Types,
                kinds: dict[tuple[str, str], str], pending: list[tuple[GNode, Part]] | None = None) -> GNode:
    """One part as a gathered node whose sockets are named by its MaterialX inputs and outputs."""
    nd = library.nodedefs[p.nodedef]
    ins, outs = port_types(nd)
    sockets: dict[str, GSocket] = {}
    for iname, feed in p.inputs.items():
        if feed.kind == "socket" and node.input(feed.ref) is not None:
            sockets[iname] = replace(node.input(feed.ref), identifier=iname, name=iname,
                                     links=list(node.input(feed.ref).links))
        elif feed.kind == "part":
            kind = _KIND_OF_TYPE.get(ins.get(iname, ""), "SHADER")
            sockets[iname] = GSocket(iname, iname, kind, None, True, [(names[feed.ref], feed.output)], kind)
    name = names[p.key]
    outputs = [GSocket(o, o, kinds.get((p.key, o), _KIND_OF_TYPE.get(t, "SHADER"))) for o, t in outs.items()]
    types[name] = ({n: ins[n] for n in sockets if n in ins}, dict(outs))
    g = GNode(name, f"MaterialX:{nd.node}", label=node.label if not p.key else "", location=node.location,
              inputs=list(sockets.values()), outputs=outputs)
    if pending is None:
        _set_record(g, p, library)
    else:
        pending.append((g, p))
    return g


def _set_record(g: GNode, p: Part, library: Library) -> None:
    sockets = {s.identifier: s for s in g.inputs}
    g.custom = record(p, g.name, library, lambda n, _f: (n, sockets[n]) if n in sockets else None,
                      {s.identifier: s.identifier for s in g.outputs})


def _convert_links(tree: GTree, trees: Trees, library: Library, types: Types, done: NativeExport,
                   taken: set[str]) -> None:
    native_tree = not any(k in tree.custom for k in ("mtlx_attrs", "mtlx_nodedef", "mtlx_recipe", "mtlx_placeholder",
                                                     "mtlx_document"))
    by_name = {n.name: n for n in tree.nodes}
    unmapper: list[Unmapper] = []  # made when first needed
    added: list[GNode] = []
    made: dict[tuple[tuple[str, str], str], tuple[str, str]] = {}
    for node in list(tree.nodes):
        for s in node.inputs:
            src, ident = _upstream(by_name, s.links[0]) if s.links else (None, "")
            if src is None or not (native_tree or node.name in types or src.name in types):
                continue
            want = _port_type(tree, trees, node, s.identifier, 0, types, library, unmapper)
            have = _port_type(tree, trees, src, ident, 1, types, library, unmapper)
            if not want or not have or want == have:
                continue
            if (want in CLOSURE_TYPES) != (have in CLOSURE_TYPES):  # a shader into a value, or back
                done.warnings.append(f"{tree.name}/{node.name}: a {have} link into '{s.name}' ({want}) can't be "
                                     "written in MaterialX; dropped")
                s.links = []
                continue
            if want in CLOSURE_TYPES:
                continue
            out = src.output(ident)
            chain = _conversion(have, want, out.kind if out is not None else "", library)
            if chain is None:
                done.warnings.append(f"{tree.name}/{node.name}: a {have} link into '{s.name}' ({want}) has no "
                                     "MaterialX conversion; left as it is")
                continue
            link = s.links[0]
            if (link, want) in made:  # one conversion per source and type, shared by its readers
                s.links = [made[(link, want)]]
                continue
            first = link
            for nodedef, port, extra in chain:
                name = _unique(f"{node.name}_{s.name}_{library.nodedefs[nodedef].node}", taken)
                carrier = GNode("", "", inputs=[GSocket("link", "link", out.kind if out else "", None, True, [link])])
                added.append(_synthesize(Part("", nodedef, {port: sock("link"), **extra}), {"": name}, carrier,
                                         library, types, {}))
                link = (name, "out")
            s.links = [link]
            made[(first, want)] = link
    tree.nodes.extend(added)


def _upstream(by_name: dict[str, GNode], link: tuple[str, str]) -> tuple[GNode | None, str]:
    src, hops = by_name.get(link[0]), 0
    while src is not None and src.bl_idname == "NodeReroute" and hops <= len(by_name):
        upstream = src.inputs[0].links if src.inputs else []
        if not upstream:
            return None, ""
        link, hops = upstream[0], hops + 1
        src = by_name.get(link[0])
    return src, link[1]


def _port_type(tree: GTree, trees: Trees, node: GNode, ident: str, side: int, types: Types,
               library: Library, unmapper: list[Unmapper]) -> str | None:
    """The MaterialX type of a node's socket (side 0: input, 1: output)."""
    if node.name in types:
        return types[node.name][side].get(ident)
    if node.custom.get("mtlx_category"):
        if not unmapper:
            unmapper.append(Unmapper(trees, library))
        ports = unmapper[0]._ports(node, node.custom)
        names = ports.outputs if side else ports.inputs
        return ports.types.get(next((n for n, i in names.items() if i == ident), ""))
    if node.bl_idname == "NodeGroupOutput" and side == 0:
        return _iface_type(tree, tree.outputs(), ident, "output")
    if node.bl_idname == "NodeGroupInput" and side == 1:
        return _iface_type(tree, tree.inputs(), ident, "input")
    if node.bl_idname == "ShaderNodeGroup" and node.group in trees:
        inner = trees[node.group]
        return _iface_type(inner, inner.outputs() if side else inner.inputs(), ident, "output" if side else "input")
    return None


def _iface_type(tree: GTree, iface: list[GInterfaceSocket], ident: str, kind: str) -> str | None:
    found = next((s for s in iface if s.identifier == ident), None)
    if found is None:
        return None
    layout = json.loads(tree.custom.get("mtlx_children") or "[]")  # an imported graph knows vector2 from vector3
    declared = next((dict(p).get("type") for k, p in layout if k == kind and dict(p).get("name") == found.name), None)
    return declared or interface_type(found.socket_type)


def _conversion(have: str, want: str, from_kind: str, library: Library
                ) -> list[tuple[str, str, dict[str, Feed]]] | None:
    """Nodes making Blender's implicit conversion of a link explicit: (nodedef, input fed, other inputs)."""
    if want == "float" and have in _VECTORISH:
        # A colour into a float socket is its luminance, a vector its average (Cycles' implicit conversions).
        coeffs = BLENDER_LUMA if from_kind == "RGBA" else (1.0 / 3.0,) * 3
        first = [] if have == "vector3" else [(f"ND_convert_{have}_vector3", "in", {})]
        return [*first, ("ND_dotproduct_vector3", "in1", {"in2": val(coeffs)})]
    nodedef = f"ND_convert_{have}_{want}"
    if nodedef in library.nodedefs and (have in ("float", "integer", "boolean") or {have, want} <= _VECTORISH):
        return [(nodedef, "in", {})]
    return None


# -- image file names: relative paths and fileprefix ----------------------------------------------------------
def finish_filenames(doc: Document, export_path: str, mode: str, ours: Iterable[str]) -> None:
    """Post-pass on the exported document, for the image files this export wrote (``ours``: absolute paths):
    with ``mode`` "relative" they become relative to the exported file's folder (when on the same drive); then a
    scope (the document, else each nodegraph, outermost first) whose relative filename inputs are all ours and
    share a folder gets that folder as its ``fileprefix``, stripped from the inputs. A scope that already has a
    fileprefix, or holds file names it didn't write, is left alone."""
    ours = {p.replace("\\", "/") for p in ours}
    if not ours:
        return  # no file of this export's to make relative or to factor (a walk of every element saved)
    folder = os.path.dirname(os.path.abspath(export_path))
    mine: list[Input] = []
    for el in doc.walk():
        if isinstance(el, Input) and el.type == "filename" and (el.value or "").replace("\\", "/") in ours:
            mine.append(el)
            if mode == "relative" and os.path.isabs(el.value) and el.inherited("fileprefix") is None:
                with contextlib.suppress(ValueError):  # another drive: stays absolute
                    el.set("value", os.path.relpath(el.value, folder).replace("\\", "/"))
    _factor(doc, {id(i) for i in mine})


def _factor(scope: Element, mine: set[int]) -> None:
    if scope.get("fileprefix") is None:
        inputs = list(_scoped_filenames(scope))
        values = [i.value or "" for i in inputs]
        prefix = _common_folder(values)
        if inputs and all(id(i) in mine for i in inputs) and prefix:
            scope.set("fileprefix", prefix)
            for i in inputs:
                i.set("value", i.value[len(prefix):])
            return
    for child in scope.children:
        if isinstance(child, NodeGraph) and child.get("fileprefix") is None:
            _factor(child, mine)


def _scoped_filenames(scope: Element):
    """Filename inputs a fileprefix on ``scope`` would apply to (stopping at scopes with their own); nodedef
    defaults too, so a document holding definitions with file names gets no prefix."""
    for child in scope.children:
        if not isinstance(child, Element) or child.get("fileprefix") is not None:
            continue
        if isinstance(child, Input) and child.type == "filename" and child.value:
            yield child
        elif isinstance(child, Element):
            yield from _scoped_filenames(child)


def _common_folder(values: list[str]) -> str:
    """The folder (ending in '/') every value starts with; '' when none, or only the root of absolute paths."""
    if not values:
        return ""
    split = [v.split("/")[:-1] for v in values]
    common: list[str] = []
    for parts in zip(*split, strict=False):
        if any(p != parts[0] for p in parts):
            break
        common.append(parts[0])
    if not any(common):
        return ""  # nothing shared, or only the root of absolute paths
    return "/".join(common) + "/"
