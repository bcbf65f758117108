"""Unmap gathered Blender trees into MaterialX elements: the reverse of plan.py, with the same table.

A group node becomes a nested ``<nodegraph>`` inside its parent's graph (never flattened), one per use, so two
uses of one group keep their own wiring and values. Group Input links become ``interfacename``; links from a
child group node become ``nodegraph`` + ``output``; links from a node become ``nodename`` (+ ``output`` when the
node has several outputs).

What came from MaterialX carries its element's attributes and the layout of its children (``mtlx_attrs``,
``mtlx_children``, see plan.element_props): it is written back in that order with Blender's current links and
values on top, so an unedited import exports the document it came from and an edited one exports the edit. A
value that still equals what was read keeps the spelling it was read with (unmap_attrs.py: a port's connection
and value attributes; unmap_matrix.py: matrix ports); one the import converted into the
working colour space or target unit keeps its ``colorspace``/``unit`` and goes back into that space or unit
(imp/convert.py), so it is never converted twice. Nodes the importer generated (a constant feeding a negative
colour, a geometric node feeding a default) fold back into the value or the unset input they stand for. Blender
nodes that never were MaterialX come as the records the reverse table made for them (natives.expand_natives), or
through ``reverse`` (table/reverse.py: reverse_node), as passes.py sets up.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TypeVar

from ...mtlx_core.errors import Issue, Severity
from ...mtlx_core.library import Library
from ...mtlx_core.model import Comment, Element, make_element
from ...mtlx_core.read import read_string
from ...mtlx_core.values import CLOSURE_TYPES
from ..context import VIA_OUTPUTS
from ..imp.convert import managed_records, restore_value
from ..imp.plan import GROUP_OUTPUT as GROUP_OUTPUT_KEY
from ..imp.plan import LOCATION_SCALE
from ..table.recipe import ports_of, recipe_for
from ..table.tint import GENERATED_MARK as TINT_MARK
from ..table.tint import UNSET_PROP as TINT_UNSET
from ..table.types import (
    FOUR_CHANNEL_TYPES,
    companion,
    from_socket_value,
    interface_type,
    is_companion,
    is_matrix,
    is_property_only,
)
from . import unmap_matrix
from .records import GInterfaceSocket, GNode, GSocket, GTree, Record, SocketValue, Trees
from .unmap_attrs import drop_links, is_zero, keep_number, replace_connection, set_value

GROUP_IN, GROUP_OUT, REROUTE = "NodeGroupInput", "NodeGroupOutput", "NodeReroute"
_INVALID_NAME_RE = re.compile(r"[^A-Za-z0-9_]")
_IGNORED = frozenset({GROUP_IN, GROUP_OUT, REROUTE, "NodeFrame"})
_T = TypeVar("_T")
# One child of a graph or node in document order: ("input" | "output", attributes), ("node", a gathered node),
# or ("comment" | "xml" | "ref", text) as the importer's mtlx_children layout holds them.
LayoutItem = tuple[str, "dict[str, str] | GNode | str"]


@dataclass
class UnmapReport:
    issues: list[Issue] = field(default_factory=list)
    unsupported: list[dict[str, str]] = field(default_factory=list)

    def warn(self, message: str, where: str) -> None:
        self.issues.append(Issue(Severity.WARNING, message, name_path=where))


@dataclass
class _Ports:
    """How one Blender node's sockets carry a MaterialX element's ports."""

    inputs: dict[str, str]  # mtlx input -> socket identifier
    outputs: dict[str, str]  # mtlx output -> socket identifier
    types: dict[str, str]  # port name -> mtlx type


_PARSED: dict[str, list] = {}  # JSON text -> its list: a record's text is read once per port and link
_PARSED_MAX = 20000


def _json(raw: str | None, default: _T) -> list | _T:
    """A JSON list the importer stored (mtlx_attrs, mtlx_children, mtlx_unlinked), or ``default``. The list is
    shared between callers, who only read it."""
    if not raw:
        return default
    parsed = _PARSED.get(raw)
    if parsed is None:
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.clear()
        parsed = _PARSED[raw] = json.loads(raw)
    return parsed


_NAMES: dict[tuple[str, str], str] = {}  # (mtlx_attrs text, Blender name) -> MaterialX name


def mtlx_name(node: GNode) -> str:
    """The MaterialX name of a node: what it was read as (Blender may have cut or suffixed it), else its Blender
    name made valid (MaterialX names hold letters, digits and underscores: "Vector Math.001" -> Vector_Math_001).
    Kept by record text and name: each link asks for the name of the node it comes from."""
    raw = node.custom.get("mtlx_attrs") if node.custom else None
    key = (raw or "", node.name)
    name = _NAMES.get(key)
    if name is None:
        if len(_NAMES) >= _PARSED_MAX:
            _NAMES.clear()
        stored = dict(_json(raw, [])).get("name")
        name = _NAMES[key] = stored if stored and node.name.startswith(stored[:63]) else valid_name(node.name)
    return name


@lru_cache(maxsize=_PARSED_MAX)  # every name the natives pass makes unique goes through it
def valid_name(text: str) -> str:
    """Text made a MaterialX name: letters, digits and underscores, not starting with a digit."""
    name = _INVALID_NAME_RE.sub("_", text)
    return name if name and not name[0].isdigit() else f"_{name}"


class Unmapper:
    """Turns gathered trees into elements. ``reverse`` maps a native node with no MaterialX record (or None)."""

    def __init__(self, trees: Trees, library: Library, reverse: Callable[[GNode], Record | None] | None = None):
        self.trees = trees
        self.library = library
        self.reverse = reverse
        self.report = UnmapReport()
        self._ports_memo: dict[int, tuple[GNode, Record, _Ports]] = {}

    # -- kinds of node ----------------------------------------------------------------------------------------
    def is_nested_graph(self, node: GNode) -> bool:
        """A group node standing for a nested nodegraph, not a definition, recipe or placeholder group."""
        if node.bl_idname != "ShaderNodeGroup" or node.group not in self.trees:
            return False
        if node.custom.get("mtlx_category") not in (None, "nodegraph"):
            return False
        tree = self.trees[node.group].custom
        return not any(k in tree for k in ("mtlx_nodedef", "mtlx_placeholder", "mtlx_recipe", "mtlx_definition"))

    @staticmethod
    def kept(tree: GTree, node_name: str, port: str) -> bool:
        """A connection the importer couldn't draw in Blender, kept as read (see builder ``mtlx_unlinked``)."""
        return f"{node_name}.{port}" in _json(tree.custom.get("mtlx_unlinked"), [])

    @staticmethod
    def generated(node: GNode) -> bool:
        return bool(node.custom.get("mtlx_generated") or node.custom.get("mtlx_defaultgeomprop"))

    # -- graphs -----------------------------------------------------------------------------------------------
    def graph_element(self, tree: GTree, name: str, parent: Element, instance: GNode | None = None,
                      outer: GTree | None = None) -> Element:
        """A <nodegraph> for a group tree, nested graphs included, built with a work list. ``instance`` is the
        group node using it in ``outer`` (a material's tree), whose values and links the interface takes."""
        root = self._new_graph(tree, name, parent, instance)
        work: list[tuple[Element, GTree, GNode | None, GTree | None]] = [(root, tree, instance, outer)]
        while work:
            graph, tree, instance, outer = work.pop()
            record = instance if instance is not None and instance.custom.get("mtlx_attrs") else None
            layout = _json((record or tree).custom.get("mtlx_children"), None)
            for kind, payload in self._layout(layout, tree, self._graph_children(tree)):
                if kind == "input":
                    self._interface_input(graph, tree, payload, instance, outer)
                elif kind == "output":
                    self._graph_output(graph, tree, payload)
                elif kind == "node" and self.is_nested_graph(payload):
                    child_tree = self.trees[payload.group]
                    # Created here, in its place among the parent's children; filled when its turn comes.
                    child = self._new_graph(child_tree, mtlx_name(payload), graph, payload)
                    work.append((child, child_tree, payload, tree))
                elif kind == "node":
                    self.node_element(tree, payload, graph)
                else:
                    _restore(kind, payload, graph)
        return root

    @staticmethod
    def _new_graph(tree: GTree, name: str, parent: Element, instance: GNode | None) -> Element:
        record = instance if instance is not None and instance.custom.get("mtlx_attrs") else None
        attrs = dict(_json((record or tree).custom.get("mtlx_attrs"), [])) or {}
        attrs["name"] = name
        return make_element("nodegraph", attrs, parent)

    def _graph_children(self, tree: GTree) -> list[GNode]:
        return [n for n in tree.nodes if n.bl_idname not in _IGNORED and not self.generated(n)]

    @staticmethod
    def _layout(layout: list | None, tree: GTree, nodes: list[GNode]) -> list[LayoutItem]:
        """Children in the order they were read; what Blender added since comes after, inputs and outputs from
        the interface, nodes in tree order."""
        by_name = {mtlx_name(n): n for n in nodes}
        # A companion socket (the 4th channel, imp/channels.py) or a matrix row (imp/matrices.py) is part of its
        # port, never a port of its own.
        iface_in = [s.name for s in tree.inputs() if not unmap_matrix.is_part(s.name)]
        iface_out = [s.name for s in tree.outputs() if not unmap_matrix.is_part(s.name)]
        out: list[LayoutItem] = []
        seen_nodes: set[str] = set()
        seen_ports: set[tuple[str, str]] = set()
        for kind, payload in layout or []:
            if kind == "ref":
                if payload in by_name:
                    out.append(("node", by_name[payload]))
                    seen_nodes.add(payload)
            elif kind in ("input", "output"):
                name = dict(payload).get("name", "")
                if kind == "output" and name not in iface_out:
                    continue  # removed in Blender
                out.append((kind, dict(payload)))
                seen_ports.add((kind, name))
            else:
                out.append((kind, payload))
        out[:0] = [("input", {"name": n}) for n in iface_in if ("input", n) not in seen_ports]
        out += [("node", n) for name, n in by_name.items() if name not in seen_nodes]
        out += [("output", {"name": n}) for n in iface_out if ("output", n) not in seen_ports]
        return out

    def _interface_input(self, graph: Element, tree: GTree, attrs: dict[str, str], instance: GNode | None,
                         outer: GTree | None) -> None:
        """A nodegraph input: its value from the instance's socket (per use) or the interface default, its
        connection from the instance's link in the parent tree. Strings and filenames keep what was read."""
        attrs = dict(attrs)
        sock = tree.input_named(attrs.get("name", ""))
        if sock is not None:
            attrs.setdefault("type", _interface_type(sock, tree.input_named(companion(sock.name))))
            value, link = sock.default, None
            if instance is not None:
                gs = instance.input(sock.identifier)
                if gs is not None:
                    value, link = gs.value, (gs.links[0] if gs.links else None)
            if attrs["type"] in FOUR_CHANNEL_TYPES and (fourth := tree.input_named(companion(sock.name))):
                held = instance.input(fourth.identifier) if instance is not None else None
                value = _with_fourth(value, held.value if held is not None else fourth.default)
            if link is not None and outer is not None:
                replace_connection(attrs, self.connection(outer, link, attrs["type"]))
            elif is_matrix(attrs["type"]):  # its value from its rows (unmap_matrix.py)
                drop_links(attrs)
                unmap_matrix.interface_value(attrs, tree, instance)
            else:
                drop_links(attrs)
                # An input read without a value has its type's zero in Blender: leave it unset again.
                if "value" in attrs or not is_zero(value):
                    self._write_value(attrs, attrs["type"], value, managed_records(tree.custom).get(attrs["name"]),
                                      f"{tree.name}/{attrs['name']}")
        make_element("input", {}, graph).attrs = attrs

    def graph_output_element(self, parent: Element, tree: GTree, attrs: dict[str, str]) -> Element:
        """An <output> of a tree's interface (a nodegraph's, or the document group's) under `parent`."""
        self._graph_output(parent, tree, attrs)
        return parent.children[-1]

    def _graph_output(self, graph: Element, tree: GTree, attrs: dict[str, str]) -> None:
        attrs = dict(attrs)
        sock = tree.output_named(attrs.get("name", ""))
        out_node = next((n for n in tree.nodes if n.bl_idname == GROUP_OUT), None)
        if sock is not None:
            attrs.setdefault("type", _interface_type(sock, tree.output_named(companion(sock.name))))
            gs = out_node.input(sock.identifier) if out_node is not None else None
            if gs is not None and gs.links:
                replace_connection(attrs, self.connection(tree, gs.links[0], attrs["type"]))
            elif not self.kept(tree, GROUP_OUTPUT_KEY, attrs.get("name", "")):
                replace_connection(attrs, {})
        make_element("output", {}, graph).attrs = attrs

    # -- nodes ------------------------------------------------------------------------------------------------
    def node_element(self, tree: GTree, node: GNode, parent: Element) -> Element | None:
        record = node.custom if node.custom.get("mtlx_category") else (self.reverse(node) if self.reverse else None)
        if record is None:
            self.report.unsupported.append({"bl_idname": node.bl_idname, "name": f"{tree.name}/{node.name}"})
            self.report.warn(f"Blender node '{node.bl_idname}' has no MaterialX equivalent; not exported",
                             f"{tree.name}/{node.name}")
            return None
        original = dict(_json(record.get("mtlx_attrs"), []))
        attrs = dict(original) or {"name": node.name}
        attrs["name"] = mtlx_name(node)
        if "xpos" in attrs and "ypos" in attrs:
            attrs["xpos"] = keep_number(attrs["xpos"], node.location[0] / LOCATION_SCALE)
            attrs["ypos"] = keep_number(attrs["ypos"], -node.location[1] / LOCATION_SCALE)
        el = make_element(record["mtlx_category"], {}, parent)
        el.attrs = attrs
        ports = self._ports(node, record)
        layout = _json(record.get("mtlx_children"), [])
        written: set[str] = set()
        for kind, payload in layout:
            if kind == "input":
                d = dict(payload)
                written.add(d.get("name", ""))
                make_element("input", {}, el).attrs = self._input_attrs(tree, node, ports, d)
            elif kind == "output":
                make_element("output", {}, el).attrs = dict(payload)
            else:
                _restore(kind, payload, el)
        # Inputs Blender linked or changed that the document didn't set.
        for name, ident in ports.inputs.items():
            if name in written:
                continue
            gs = node.input(ident)
            mtype = ports.types.get(name)
            if gs is None or not mtype or not self._changed(tree, node, record, name, mtype, gs):
                continue
            make_element("input", {}, el).attrs = self._input_attrs(tree, node, ports, {"name": name, "type": mtype})
        return el

    def _changed(self, tree: GTree, node: GNode, record: Record, name: str, mtype: str, gs: GSocket) -> bool:
        if gs.links:
            # A link from a generated default (a geometric node standing for defaultgeomprop) changes nothing.
            return bool(self.connection(tree, gs.links[0], mtype))
        nd = self.library.nodedefs.get(record.get("mtlx_nodedef", ""))
        default = self.library.nodedef_input(nd, name) if nd is not None else None
        if is_matrix(mtype):  # its rows against the nodedef's default (unmap_matrix.py)
            return unmap_matrix.edited(node, self._ports(node, record).inputs, name, mtype,
                                       default.get("value") if default is not None else None)
        if default is None or default.get("value") is None or gs.value is None or mtype in CLOSURE_TYPES:
            return False
        probe: dict[str, str] = {"value": default.get("value")}
        set_value(probe, mtype, self._held(node, self._ports(node, record), name, mtype, gs))
        return probe["value"] != default.get("value")

    def _ports(self, node: GNode, record: Record) -> _Ports:
        """How the node's sockets carry its element's ports (asked again for every link from the node: kept per
        node and record)."""
        hit = self._ports_memo.get(id(node))
        if hit is not None and hit[0] is node and hit[1] is record:
            return hit[2]
        ports = self._find_ports(node, record)
        self._ports_memo[id(node)] = (node, record, ports)  # holding both keeps their ids from being reused
        return ports

    def _find_ports(self, node: GNode, record: Record) -> _Ports:
        nd = self.library.nodedefs.get(record.get("mtlx_nodedef", ""))
        types: dict[str, str] = {}
        if nd is not None:
            ins, outs = ports_of(nd)  # inherit= chains included; an input wins over a same-named output
            types = {**outs, **ins}
        for kind, payload in _json(record.get("mtlx_children"), []):
            if kind in ("input", "output"):
                d = dict(payload)
                if d.get("type"):
                    types[d.get("name", "")] = d["type"]
        if node.bl_idname == "ShaderNodeGroup" and node.group in self.trees:
            tree = self.trees[node.group]
            return _Ports({s.name: s.identifier for s in tree.inputs()},
                          {s.name: s.identifier for s in tree.outputs()}, types)
        recipe = recipe_for(nd) if nd is not None else None
        if recipe is not None and recipe.is_single:
            return _Ports({k: v[0][1] for k, v in recipe.inputs.items()},
                          {k: v[1] for k, v in recipe.outputs.items()}, types)
        return _Ports(dict(record.get("mtlx_socket_inputs", {})), dict(record.get("mtlx_socket_outputs", {})), types)

    def _input_attrs(self, tree: GTree, node: GNode, ports: _Ports, d: dict[str, str]) -> dict[str, str]:
        name, mtype = d.get("name", ""), d.get("type", "")
        if is_matrix(mtype):  # carried as rows (unmap_matrix.py)
            return unmap_matrix.input_attrs(node, ports.inputs, d, lambda link: self.connection(tree, link, mtype),
                                            replace_connection, self.kept(tree, mtlx_name(node), name))
        if is_property_only(mtype) or name not in ports.inputs:
            return d  # strings, filenames and unmapped inputs: what was read is what Blender holds
        gs = node.input(ports.inputs[name])
        if gs is None or (not gs.links and self.kept(tree, mtlx_name(node), name)):
            return d
        managed = managed_records(node.custom).get(name)
        if gs.links:
            connection = self.connection(tree, gs.links[0], mtype, d.get("value"), managed)
            via = dict(_json(node.custom.get(VIA_OUTPUTS), {})).get(name)
            if via and connection in ({"nodename": via[1], "output": via[2]}, {"nodename": via[1]}):
                connection = {"output": via[0]}  # still the node the document-level output reads: its spelling
            replace_connection(d, connection)
            return d
        drop_links(d)  # if the link was removed in Blender, the socket's value is what remains
        self._write_value(d, mtype, self._held(node, ports, name, mtype, gs), managed,
                          f"{tree.name}/{node.name}.{name}")
        return d

    @staticmethod
    def _held(node: GNode, ports: _Ports, name: str, mtype: str, gs: GSocket) -> SocketValue:
        """A socket's value as the port's: a color4/vector4 takes its 4th component from its companion socket
        where the node has one (imp/channels.py)."""
        ident = ports.inputs.get(companion(name)) if mtype in FOUR_CHANNEL_TYPES else None
        fourth = node.input(ident) if ident else None
        return _with_fourth(gs.value, fourth.value) if fourth is not None else gs.value

    def _write_value(self, attrs: dict[str, str], mtype: str, value: SocketValue, managed: Record | None,
                     where: str = "") -> None:
        """``_set_value``; for a value the import converted (colour space, unit: imp/convert.py), which keeps
        its attribute, the value back in that space or unit: as read while Blender holds what the import gave it,
        else converted back."""
        if managed is None:
            set_value(attrs, mtype, value)
            return
        try:
            held = from_socket_value(mtype, value)
        except (TypeError, ValueError):
            return  # a value Blender holds in another shape: what was read stays
        text, changed, why = restore_value(mtype, held, managed, self.library)
        attrs["value"] = text
        attrs.update(changed)
        if why is not None:
            self.report.warn(why, where)

    def connection(self, tree: GTree, link: tuple[str, str], mtype: str, written: str | None = None,
                   managed: Record | None = None) -> dict[str, str]:
        """Connection attributes for a link, through reroutes, folding generated nodes back into values
        (``written``: the input's value as read, whose spelling and alpha a folded value keeps; ``managed``: its
        conversion record, see ``_write_value``)."""
        src_name, src_socket = link
        src = tree.node(src_name)
        hops = 0
        while src is not None and src.bl_idname == REROUTE and hops <= len(tree.nodes):
            upstream = src.inputs[0].links if src.inputs else []
            if not upstream:
                return {}
            src_name, src_socket = upstream[0]
            src = tree.node(src_name)
            hops += 1
        if src is None:
            return {}
        if src.bl_idname == GROUP_IN:
            iface = next((s for s in tree.inputs() if s.identifier == src_socket), None)
            return {"interfacename": iface.name} if iface is not None else {}
        if self.generated(src):
            if src.custom.get("mtlx_document_input"):  # a constant standing for a document-level <input>
                return {"interfacename": src.custom["mtlx_document_input"]}
            if src.custom.get("mtlx_generated") == TINT_MARK:  # a closure tint pushed into this input
                return self._untinted(tree, src, mtype, written, managed)
            if src.custom.get("mtlx_generated"):
                ident = self._ports(src, src.custom).inputs.get("value")  # a generated constant's value input
                held = src.input(ident) if ident else None
                out: dict[str, str] = {"value": written} if written else {}
                if held is not None:
                    self._write_value(out, mtype, held.value, managed, f"{tree.name}/{src.name}")
                return out
            return {}  # a default geometric property: the input stays unset
        if self.is_nested_graph(src):
            out_sock = next((s for s in self.trees[src.group].outputs() if s.identifier == src_socket), None)
            return {"nodegraph": mtlx_name(src), "output": out_sock.name if out_sock else src_socket}
        record = src.custom if src.custom.get("mtlx_category") else (self.reverse(src) if self.reverse else None)
        ports = self._ports(src, record or {})
        output = None
        for name, ident in ports.outputs.items():  # a plain loop: this runs for every link
            if ident == src_socket:
                output = name
                break
        if output is not None and is_companion(output):
            # Only the 4th channel of a port (alpha, w): MaterialX connects whole ports, so this needs an extract
            # node the export doesn't invent; the input is left unset.
            self.report.warn(f"a link from '{output}' (the 4th channel alone) has no MaterialX connection; the "
                             "input is left unset (an extract node with index 3 says it)", f"{tree.name}/{src.name}")
            return {}
        attrs = {"nodename": mtlx_name(src)}
        if output is not None and len(ports.outputs) > 1 and sum(not is_companion(n) for n in ports.outputs) > 1:
            attrs["output"] = output
        return attrs

    def _untinted(self, tree: GTree, src: GNode, mtype: str, written: str | None, managed: Record | None
                  ) -> dict[str, str]:
        """What a closure input read before the import pushed a tint into it (imp/tint.py): the source of the
        generated multiply's in1, its value, or (``mtlx_tint_unset``) nothing: the input stays unset."""
        ident = self._ports(src, src.custom).inputs.get("in1")
        held = src.input(ident) if ident else None
        if held is not None and held.links:
            return self.connection(tree, held.links[0], mtype, written, managed)
        if held is None or src.custom.get(TINT_UNSET):
            return {}
        out: dict[str, str] = {"value": written} if written else {}
        self._write_value(out, mtype, held.value, managed, f"{tree.name}/{src.name}")
        return out


def _restore(kind: str, payload: str, parent: Element) -> None:
    """A comment or an element Blender doesn't hold (token, backdrop, unknown kind), back in its place."""
    if kind == "comment":
        parent.add(Comment(payload))
    elif kind == "xml":
        holder = read_string(f"<materialx>{payload}</materialx>")
        for child in list(holder.children):
            holder.remove(child)
            parent.add(child)


def _interface_type(sock: GInterfaceSocket, fourth: GInterfaceSocket | None) -> str:
    """The MaterialX type of an interface socket the document didn't type: with a companion, the 4-channel one."""
    mtype = interface_type(sock.socket_type) or "float"
    if fourth is not None and mtype in ("color3", "vector3"):
        return mtype[:-1] + "4"
    return mtype


def _with_fourth(value: SocketValue, fourth: SocketValue) -> SocketValue:
    """A Colour/Vector socket's value with its companion's as the 4th component."""
    if not isinstance(value, tuple) or isinstance(fourth, (tuple, str)) or fourth is None:
        return value
    return (*value[:3], float(fourth))
