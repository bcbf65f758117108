"""The export pass over whole trees that turns Blender's native nodes into MaterialX nodes, before unmap
(gather -> expand_natives -> unmap -> finish_filenames -> write); passes.py runs the first three for export and
publish alike.

``expand_natives`` replaces every native node of the gathered trees by the nodes of its expansion
(reverse.expansion), each carrying the record unmap writes as it writes imported nodes. A one-node expansion
takes the Blender node's place, and so does a shader's (its helpers beside it, as renderers look a material's
shader up as a node); a larger one becomes a child nodegraph named after the Blender node (a gathered
tree of its own, instanced by a group node, so unmap writes it as it writes any nested graph and the importer
gives it back as a small group instead of growing its parent's tree), whose interface is the node's linked and
set inputs and whose outputs are the node's used outputs. The pass also makes Blender's implicit link
conversions explicit, so the document only connects ports of one type: a colour into a float socket is its
luminance (Blender's luma weights), a vector its average, a float into a colour or vector a broadcast (convert),
colour <-> vector a convert. Names are made unique in each graph, and across materials, which share the document
scope. Image file names are finished in filenames.py.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

from ...mtlx_core.library import Library
from ...mtlx_core.values import CLOSURE_TYPES, format_value, values_equal
from ..context import is_shared_group
from ..table.reverse import expansion, record
from ..table.reverse_nodes import BLENDER_LUMA, NO_EQUIVALENT, Expansion, Feed, Part, sock, val
from ..table.reverse_nodes2 import LOST_OUTPUTS, lost_reason
from ..table.reverse_textures2 import LOST
from ..table.types import from_socket_value, interface_type, is_property_only, socket_type
from .filenames import finish_filenames  # noqa: F401  (the export's post-pass, long imported from here)
from .records import GInterfaceSocket, GNode, GSocket, GTree, Trees
from .unmap import GROUP_IN, GROUP_OUT, Unmapper, mtlx_name, ports_of, valid_name

_IGNORED = frozenset({"NodeGroupInput", "NodeGroupOutput", "NodeReroute", "NodeFrame", "ShaderNodeGroup"})
_KIND_OF_TYPE = {"float": "VALUE", "integer": "INT", "boolean": "BOOLEAN", "color3": "RGBA", "color4": "RGBA",
                 "vector2": "VECTOR", "vector3": "VECTOR", "vector4": "VECTOR"}
_VECTORISH = frozenset({"color3", "vector3", "vector2"})
# The key of a child graph's gathered tree: a prefix no datablock name of a gathered tree starts with.
NESTED_PREFIX = "\x00expansion:"


# -- the export pre-pass ----------------------------------------------------------------------------------------
@dataclass
class NativeExport:
    warnings: list[str] = field(default_factory=list)
    files: set[str] = field(default_factory=set)  # image files written (absolute): see finish_filenames
    expanded: int = 0


def expand_natives(trees: Trees, library: Library, surface: str = "open_pbr") -> NativeExport:
    """Replace every native node of the gathered trees by the nodes of its expansion, each carrying its record
    (unmap then writes them as it writes imported nodes), an expansion of several nodes as a child graph (a new
    tree in ``trees``, keyed with NESTED_PREFIX), and give links whose ends have different MaterialX types the
    conversion Blender makes implicitly. Nodes with no equivalent stay, for unmap to report."""
    done = NativeExport()
    # Material trees share the document scope: their new nodes must not take each other's names either.
    scope = {t.name for t in trees.values() if t.kind == "material"}
    for tree in list(trees.values()):
        if is_shared_group(tree.name):
            # The importer's recipe and definition groups: the node instancing one is written back as its own
            # MaterialX element, never from the group's contents, so expanding them would only warn falsely.
            continue
        taken = scope if tree.kind == "material" else {s.name for s in tree.interface}
        taken |= {mtlx_name(n) for n in tree.nodes if not is_native(n)}
        types: Types = {}
        children = _expand_tree(tree, trees, library, surface, done, taken, types)
        for child, child_taken, child_types in children:
            _convert_links(child, trees, library, child_types, done, child_taken)
        _convert_links(tree, trees, library, types, done, taken)
    return done


def is_native(node: GNode) -> bool:
    """A Blender node that never was MaterialX (its export comes from the reverse table)."""
    custom = node.custom
    # Material Output stays for reverse_node: the exporter names its surfacematerial after the material.
    return not (custom.get("mtlx_category") or custom.get("mtlx_generated") or custom.get("mtlx_defaultgeomprop")
                or node.bl_idname in _IGNORED or node.bl_idname == "ShaderNodeOutputMaterial")


def _unique(name: str, taken: set[str]) -> str:
    base = valid_name(name)
    out, i = base, 1
    while out in taken:
        out, i = f"{base}_{i}", i + 1
    taken.add(out)
    return out


Types = dict[str, tuple[dict[str, str], dict[str, str]]]  # synthetic node -> (input types, output types)
Child = tuple[GTree, set[str], Types]  # a child graph's tree, the names taken in it, its nodes' port types


def _expand_tree(tree: GTree, trees: Trees, library: Library, surface: str, done: NativeExport,
                 taken: set[str], types: Types) -> list[Child]:
    nodes: list[GNode] = []
    children: list[Child] = []
    pending: list[tuple[GNode, Part]] = []  # records are made once the links are final
    rewire: dict[tuple[str, str], tuple[str, str] | None] = {}
    for node in tree.nodes:
        if not is_native(node):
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
        _note_files(exp, done)
        done.expanded += 1
        if len(exp.parts) > 1 and not _shader(exp, library):
            group, child, outs = _nest(node, exp, tree, trees, library, taken, types)
            nodes.append(group)
            children.append(child)
            rewire.update({(node.name, s.identifier): (group.name, outs[s.identifier]) if s.identifier in outs
                           else None for s in node.outputs})
            continue
        names = {p.key: _unique(node.name if not p.key else f"{node.name}_{p.key}", taken) for p in exp.parts}
        kinds = {tgt: node.output(b).kind for b, tgt in exp.outputs.items() if node.output(b) is not None}
        nodes += [_synthesize(p, names, node, library, types, kinds, pending) for p in exp.parts]
        for s in node.outputs:
            target = exp.outputs.get(s.identifier)
            rewire[(node.name, s.identifier)] = (names[target[0]], target[1]) if target else None
    for n in nodes:
        for s in n.inputs:
            if any(link in rewire for link in s.links):
                moved = [rewire.get(link, link) for link in s.links]
                s.links = [link for link in moved if link is not None]
    for g, p in pending:
        _set_record(g, p, library)
    tree.nodes[:] = nodes
    return children


def _shader(exp: Expansion, library: Library) -> bool:
    """Whether the expansion gives a closure (a shader, BSDF, EDF): it stays a node with its helpers beside it, as
    renderers look a material's shader up as a node, not as a graph's output."""
    by_key = {p.key: p for p in exp.parts}
    return any(ports_of(library.nodedefs[by_key[k].nodedef])[1].get(o) in CLOSURE_TYPES
               for k, o in exp.outputs.values() if k in by_key)


def _note_files(exp: Expansion, done: NativeExport) -> None:
    for p in exp.parts:
        if p.nodedef.startswith("ND_image_") and isinstance(p.inputs["file"].value, str):
            done.files.add(p.inputs["file"].value)


def _nest(node: GNode, exp: Expansion, tree: GTree, trees: Trees, library: Library, taken: set[str],
          types: Types) -> tuple[GNode, Child, dict[str, str]]:
    """A native node's expansion as a child graph: a new gathered tree (Group Input -> the parts -> Group
    Output) and the group node instancing it in the Blender node's place, named after it. The interface holds
    the node's sockets the parts read that are linked, or set to a value some part's default doesn't have (typed
    as the first part reading it); the outputs are the node's outputs that are linked. Also gives the group
    node's output identifier for each of them."""
    name = _unique(node.name, taken)
    inner: set[str] = set()
    readers: dict[str, list[tuple[Part, str]]] = {}
    for p in exp.parts:
        for iname, feed in p.inputs.items():
            if feed.kind == "socket" and node.input(feed.ref) is not None:
                readers.setdefault(feed.ref, []).append((p, iname))
    iface: list[GInterfaceSocket] = []
    layout: list[list] = []
    proxy = replace(node, inputs=list(node.inputs))  # the node as the parts see it: exposed sockets linked in
    group_inputs: list[GSocket] = []
    in_types: dict[str, str] = {}  # the child's interface identifier -> MaterialX type
    out_types: dict[str, str] = {}
    feeds: list[GSocket] = []  # the child's Group Input outputs (the kind Blender converts a link into)
    for ref, reads in readers.items():
        s = node.input(ref)
        mtype = ports_of(library.nodedefs[reads[0][0].nodedef])[0].get(reads[0][1], "")
        if not mtype or is_property_only(mtype) or not _exposed(s, mtype, reads, library):
            continue
        ident = f"Socket_{len(iface)}"
        iname = _unique(s.name or s.identifier, inner)
        iface.append(GInterfaceSocket(ident, iname, "INPUT", socket_type(mtype) or "NodeSocketFloat",
                                      None if mtype in CLOSURE_TYPES else s.value))
        layout.append(["input", [["name", iname], ["type", mtype]]])
        in_types[ident] = mtype
        group_inputs.append(replace(s, identifier=ident, name=iname, links=list(s.links)))
        feeds.append(GSocket(ident, iname, s.kind))
        proxy.inputs[proxy.inputs.index(s)] = replace(s, links=[("Group Input", ident)], from_kind=s.kind)
    names = {p.key: _unique(p.key or library.nodedefs[p.nodedef].node, inner) for p in exp.parts}
    kinds = {tgt: node.output(b).kind for b, tgt in exp.outputs.items() if node.output(b) is not None}
    child_types: Types = {}
    parts = [_synthesize(p, names, proxy, library, child_types, kinds) for p in exp.parts]
    out_links: list[GSocket] = []
    outs: dict[str, str] = {}
    for s in node.outputs:
        target = exp.outputs.get(s.identifier)
        if target is None or not s.from_kind:
            continue
        oname = s.name or s.identifier
        oname = _unique(oname if valid_name(oname) not in inner else f"{oname}_out", inner)
        mtype = child_types[names[target[0]]][1].get(target[1], "float")
        ident = f"Socket_{len(iface)}"
        iface.append(GInterfaceSocket(ident, oname, "OUTPUT", socket_type(mtype) or "NodeSocketFloat"))
        layout.append(["output", [["name", oname], ["type", mtype]]])
        out_types[ident] = mtype
        out_links.append(GSocket(ident, oname, s.kind, None, True, [(names[target[0]], target[1])], s.kind))
        outs[s.identifier] = ident
    layout[len(group_inputs):len(group_inputs)] = [["ref", g.name] for g in parts]
    key = _unique_key(f"{NESTED_PREFIX}{tree.name}/{name}", trees)
    # Keyed apart from every datablock's name, named for messages as the graph's path.
    child = GTree(f"{tree.name}/{name}", "group", {"mtlx_children": json.dumps(layout)}, iface,
                  [GNode("Group Input", GROUP_IN, outputs=feeds), *parts,
                   GNode("Group Output", GROUP_OUT, inputs=out_links)])
    trees[key] = child
    group = GNode(name, "ShaderNodeGroup", label=node.label, location=node.location, inputs=group_inputs,
                  outputs=[GSocket(s.identifier, s.name, s.kind) for s in out_links], group=key)
    types[name] = (in_types, out_types)
    return group, (child, inner, child_types), outs


def _exposed(s: GSocket, mtype: str, reads: list[tuple[Part, str]], library: Library) -> bool:
    """Whether a socket the parts read goes on the child graph's interface: linked, or holding a value some
    reading part's nodedef default doesn't (left off, the parts' defaults say the same)."""
    if s.links:
        return True
    if s.value is None or mtype in CLOSURE_TYPES:
        return False
    try:
        text = format_value(mtype, from_socket_value(mtype, s.value))
    except (TypeError, ValueError):
        return True
    for p, iname in reads:
        port = library.nodedef_input(library.nodedefs[p.nodedef], iname)
        default = port.get("value") if port is not None else None
        if default is None or not values_equal(mtype, default, text):
            return True
    return False


def _unique_key(key: str, trees: Trees) -> str:
    out, i = key, 1
    while out in trees:
        out, i = f"{key}_{i}", i + 1
    return out


def _synthesize(p: Part, names: dict[str, str], node: GNode, library: Library, types: Types,
                kinds: dict[tuple[str, str], str], pending: list[tuple[GNode, Part]] | None = None) -> GNode:
    """One part as a gathered node whose sockets are named by its MaterialX inputs and outputs."""
    nd = library.nodedefs[p.nodedef]
    ins, outs = ports_of(nd)
    sockets: dict[str, GSocket] = {}
    for iname, feed in p.inputs.items():
        if feed.kind == "socket":
            held = node.input(feed.ref)
            if held is not None:
                sockets[iname] = replace(held, identifier=iname, name=iname, links=list(held.links))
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
