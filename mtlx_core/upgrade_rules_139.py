"""Upgrade rules from MaterialX 1.38 to 1.39, in the order MaterialX applies them (see ``upgrade.py``'s table).

``channels`` attributes first become ``swizzle`` nodes, then every swizzle (those and the document's own) becomes
the 1.39 node that does the same: ``constant``, ``extract``, ``convert``, ``combineN``, or ``separateN`` feeding a
``combineN``. Then the nodes whose definitions changed: ``layer`` over a thin film, ``subsurface_bsdf`` radius,
``switch`` which, ``atan2`` inputs, ``normalmap`` space.
"""

from __future__ import annotations

import re

from .model import Input, Node, NodeGraph, Port
from .upgrade_edit import Editor

CHANNEL_INDEX = {"r": 0, "g": 1, "b": 2, "a": 3, "x": 0, "y": 1, "z": 2, "w": 3}
CHANNEL_CONSTANT = {"0": 0.0, "1": 1.0}
CHANNEL_COUNT = {"float": 1, "color3": 3, "color4": 4, "vector2": 2, "vector3": 3, "vector4": 4}
# (channels, source channel count) that a plain type conversion reproduces.
CONVERT_PATTERNS = frozenset({("rgb", 3), ("rgb", 4), ("rgba", 4), ("xyz", 3), ("xyz", 4), ("xyzw", 4),
                              ("rr", 1), ("rrr", 1), ("xx", 1), ("xxx", 1)})
# The upstream type a channels string implies when the connection doesn't say.
CHANNEL_TYPE_PATTERNS = ((frozenset({"xx", "xxx", "xxxx"}), "float"),
                         (frozenset({"xyz", "x", "y", "z"}), "vector3"),
                         (frozenset({"rgba", "a"}), "color4"))
THIN_FILM_BSDFS = frozenset({"dielectric_bsdf", "conductor_bsdf", "generalized_schlick_bsdf"})
_SEPARATORS = re.compile(r"[, ]+")
_CONNECTIONS = ("nodename", "nodegraph", "interfacename", "output")


def upgrade_138(ed: Editor) -> None:
    for port in ed.ports():
        if port.get("channels"):
            _channels_to_swizzle(ed, port)
    _single_binding(ed)
    unused: list[Node] = []
    for node in ed.nodes():
        category = node.tag
        if category == "layer":
            unused.extend(_thin_film_layer(ed, node))
        elif category == "subsurface_bsdf":
            _subsurface_radius(ed, node)
        elif category == "switch":
            _switch_which(ed, node)
        elif category == "swizzle":
            _swizzle(ed, node)
        elif category == "atan2":
            _atan2(ed, node)
        elif category == "normalmap":
            _normalmap(ed, node)
    for node in unused:
        if node.parent is not None:
            ed.note(node, f"<{node.tag}> '{node.name}' removed (thin film is now a BSDF input)")
            ed.detach(node)


# -- channels and swizzle ----------------------------------------------------------------------------------------
def _channels_to_swizzle(ed: Editor, port: Port) -> None:
    """A port's ``channels`` attribute becomes a swizzle node between the port and what it read."""
    channels = port.get("channels") or ""
    parent = port.parent
    graph = ed.graph_of(port)
    if isinstance(port, Input) and isinstance(parent, NodeGraph) and parent.parent is not None:
        # A nodegraph's own input reads the scope around the graph; MaterialX puts the swizzle inside the
        # graph, where the node it reads can't be named.
        graph = ed.graph_of(parent.parent)
    upstream = ed.connected_node(port)
    upstream_type = upstream.type if upstream is not None else ""
    if upstream is None and port.get("interfacename"):
        # An interface input holding a value has its own type; MaterialX guesses one from the channels instead
        # (color3 for "zx" read from a vector3), which leaves separate3 outputs that don't exist.
        interface = ed.lookup(ed.graph_of(port), port.get("interfacename") or "")
        if isinstance(interface, Input) and interface.type in CHANNEL_COUNT:
            upstream_type = interface.type
    if upstream_type in ("", "multioutput"):
        upstream_type = next((t for names, t in CHANNEL_TYPE_PATTERNS if channels in names), "")
        if not upstream_type:
            upstream_type = "color4" if port.type == "color3" else "color3"
    if upstream_type == "float" and port.type == "float":
        port.remove_attr("channels")
        ed.note(port, f"channels=\"{channels}\" removed (float to float)")
        return
    before = parent if parent is not None and parent.parent is graph else port
    swizzle = ed.add_node(graph, "swizzle", ed.valid_child_name(graph, "swizzle"), port.type, port.line,
                          before=before)
    attrs = {"name": "in", **{k: v for k, v in port.attrs.items() if k not in ("name", "channels")}}
    attrs["type"] = upstream_type
    ed.new_element("input", attrs, swizzle, port.line)
    ed.add_input(swizzle, "channels", "string", value=channels)
    ed.set_connected_node(port, swizzle)
    port.remove_attr("output")
    port.remove_attr("channels")
    ed.note(port, f"channels=\"{channels}\" became a swizzle node '{swizzle.name}'")


def _single_binding(ed: Editor) -> None:
    """A 1.39 node input has one binding: a value beside a connection goes (the connection is what was read).

    This is MaterialX's rule after 1.39.5 (pull request 2968); 1.39.5 itself keeps both.
    """
    for port in ed.ports():
        if isinstance(port, Input) and isinstance(port.parent, Node) and "value" in port.attrs \
                and any(a in port.attrs for a in _CONNECTIONS):
            ed.note(port, f"value \"{port.attrs['value']}\" removed beside its connection (one binding per input)")
            port.remove_attr("value")


def _swizzle(ed: Editor, node: Node) -> None:
    source = node.input("in")
    source_type = source.type if source is not None else "float"
    dest_type = node.type
    if source_type not in CHANNEL_COUNT or dest_type not in CHANNEL_COUNT:
        return
    channels_port = node.input("channels")
    channels = (channels_port.get("value") or "") if channels_port is not None else ""
    source_count, dest_count = CHANNEL_COUNT[source_type], CHANNEL_COUNT[dest_type]
    if source is not None and "value" in source.attrs and any(a in source.attrs for a in _CONNECTIONS[:3]):
        source.remove_attr("value")
    constant = source is None or "value" in source.attrs or all(
        i < len(channels) and channels[i] in CHANNEL_CONSTANT for i in range(dest_count))
    has_nodedef = "nodedef" in node.attrs
    if constant:
        node.tag = "constant"
        text = (source.get("value") or "") if source is not None else "0"
        tokens = [t for t in _SEPARATORS.split(text) if t] or ["0"]
        values = []
        for i in range(dest_count):
            c = channels[i] if i < len(channels) else ""
            if c in CHANNEL_INDEX and CHANNEL_INDEX[c] < len(tokens):
                values.append(tokens[CHANNEL_INDEX[c]])
            elif c in CHANNEL_CONSTANT:
                values.append(f"{CHANNEL_CONSTANT[c]:.6f}")  # MaterialX writes std::to_string(float)
            else:
                values.append(tokens[0])
        if has_nodedef:
            node.set("nodedef", f"ND_constant_{dest_type}")
        ed.add_input(node, "value", dest_type, value=", ".join(values))
        if source is not None:
            ed.detach(source)
        done = f"<constant> of value \"{', '.join(values)}\""
    elif dest_count == 1:
        node.tag = "extract"
        if has_nodedef:
            node.set("nodedef", f"ND_extract_{source_type}")
        if channels and channels[0] in CHANNEL_INDEX:
            ed.add_input(node, "index", "integer", value=str(CHANNEL_INDEX[channels[0]]))
        done = "<extract>"
    elif source_type != dest_type and (channels, source_count) in CONVERT_PATTERNS:
        node.tag = "convert"
        if has_nodedef:
            node.set("nodedef", f"ND_convert_{source_type}_{dest_type}")
        done = "<convert>"
    elif source_count == 1:
        node.tag = f"combine{dest_count}"
        if has_nodedef:
            node.set("nodedef", f"ND_combine{dest_count}_{dest_type}")
        for i in range(dest_count):
            port = ed.add_input(node, f"in{i + 1}", "float")
            if i < len(channels) and channels[i] in CHANNEL_CONSTANT:
                port.set("value", _float(CHANNEL_CONSTANT[channels[i]]))
            else:
                ed.copy_input(node, "in", node, port.name)
        ed.detach(source)  # type: ignore[arg-type]
        done = f"<{node.tag}>"
    else:
        done = _separate_and_combine(ed, node, source, channels, source_count, dest_count, has_nodedef)
    if channels_port is not None:
        ed.detach(channels_port)
    ed.note(node, f"<swizzle> '{node.name}' (channels \"{channels}\", {source_type} to {dest_type}) became {done}")


def _separate_and_combine(ed: Editor, node: Node, source: Input | None, channels: str, source_count: int,
                          dest_count: int, has_nodedef: bool) -> str:
    assert source is not None and node.parent is not None
    graph = ed.graph_of(node.parent)
    separate = ed.add_node(graph, f"separate{source_count}", ed.valid_child_name(graph, "separate"),
                           "multioutput", node.line, before=node)
    node.tag = f"combine{dest_count}"
    if has_nodedef:
        node.set("nodedef", f"ND_combine{dest_count}_{node.type}")
    fallback = "outr" if source.type.startswith("color") else "outx"
    for i in range(dest_count):
        c = channels[i] if i < len(channels) else ""
        if c in CHANNEL_CONSTANT:
            ed.add_input(node, f"in{i + 1}", "float", value=_float(CHANNEL_CONSTANT[c]))
        else:
            ed.add_input(node, f"in{i + 1}", "float", nodename=separate.name,
                         output=f"out{c}" if c in CHANNEL_INDEX else fallback)
    ed.copy_input(node, "in", separate, "in")
    ed.detach(source)
    return f"<{separate.tag}> '{separate.name}' feeding <{node.tag}>"


def _float(x: float) -> str:
    """A float as MaterialX writes a Value: 0 and 1 without a decimal point."""
    return f"{x:g}"


# -- nodes whose definitions changed --------------------------------------------------------------------------
def _upstream_nodes(ed: Editor, start: Node) -> list[Node]:
    """Every node upstream of ``start`` through its inputs' connections, each once, depth first."""
    seen: set[int] = {id(start)}
    order: list[Node] = []
    stack = [start]
    while stack:
        node = stack.pop()
        for port in reversed(node.inputs()):
            up = ed.connected_node(port)
            if up is not None and id(up) not in seen:
                seen.add(id(up))
                order.append(up)
                stack.append(up)
    return order


def _thin_film_layer(ed: Editor, node: Node) -> list[Node]:
    """A layer of thin_film_bsdf over a base becomes thin-film inputs on the base's dielectric/conductor/
    generalized_schlick BSDFs (those not transmission-only); the layer and thin film nodes go."""
    top = ed.connected_node(node.input("top"))
    base = ed.connected_node(node.input("base"))
    if top is None or base is None or top.tag != "thin_film_bsdf":
        return []
    for up in _upstream_nodes(ed, node):
        if up.tag in THIN_FILM_BSDFS:
            mode = up.input("scatter_mode")
            if mode is None or mode.get("value") != "T":
                ed.copy_input(top, "thickness", up, "thinfilm_thickness")
                ed.copy_input(top, "ior", up, "thinfilm_ior")
                ed.note(up, f"<{up.tag}> '{up.name}' took the thin film of '{top.name}' "
                            "(thinfilm_thickness, thinfilm_ior)")
    for port in ed.downstream_ports(node):
        port.set("nodename", base.name)
        ed.note(port, f"reads '{base.name}' instead of the thin-film <layer> '{node.name}'")
    return [node, top]


def _subsurface_radius(ed: Editor, node: Node) -> None:
    radius = node.input("radius")
    if radius is None or radius.type != "vector3":
        return
    graph = ed.graph_of(node.parent or node)
    convert = ed.add_node(graph, "convert", ed.valid_child_name(graph, "convert"), "color3", node.line, before=node)
    ed.copy_input(node, "radius", convert, "in")
    ed.set_connected_node(radius, convert)
    # MaterialX leaves an output= here, which would name an output the convert node doesn't have.
    radius.remove_attr("output")
    radius.set("type", "color3")
    ed.note(node, f"<subsurface_bsdf> '{node.name}' radius became color3 through <convert> '{convert.name}'")


def _switch_which(ed: Editor, node: Node) -> None:
    """Switch grew from 5 to 10 inputs; a constant which of 5 or more used to fall back to in1 (which 0)."""
    which = node.input("which")
    if which is None or "value" not in which.attrs:
        return
    try:
        number = int(which.attrs["value"]) if which.type == "integer" else float(which.attrs["value"])
    except ValueError:
        return
    if which.type in ("integer", "float") and number >= 5:
        ed.note(which, f"<switch> '{node.name}' which {which.attrs['value']} (past 1.38's five inputs) became 0")
        which.set("value", "0")


def _atan2(ed: Editor, node: Node) -> None:
    renamed = []
    for old, new in (("in1", "iny"), ("in2", "inx")):
        port = node.input(old)
        if port is not None:
            ed.rename(port, new)
            renamed.append(f"{old} -> {new}")
    if renamed:
        ed.note(node, f"<atan2> '{node.name}' inputs renamed ({', '.join(renamed)})")


def _normalmap(ed: Editor, node: Node) -> None:
    space = node.input("space")
    graph = ed.graph_of(node.parent or node)
    if space is not None and space.get("value") == "object":
        # An object-space normal map is just a remap to [-1, 1]: normalize(in * 2 - 1).
        multiply = ed.add_node(graph, "multiply", ed.valid_child_name(graph, "multiply"), "vector3", node.line,
                               before=node)
        ed.copy_input(node, "in", multiply, "in1")
        ed.add_input(multiply, "in2", "float", value="2")
        subtract = ed.add_node(graph, "subtract", ed.valid_child_name(graph, "subtract"), "vector3", node.line,
                               before=node)
        ed.add_input(subtract, "in1", "vector3", nodename=multiply.name)
        ed.add_input(subtract, "in2", "float", value="1")
        node.tag = "normalize"
        for port in node.inputs():
            ed.detach(port)
        ed.add_input(node, "in", "vector3", nodename=subtract.name)
        if "nodedef" in node.attrs:
            node.set("nodedef", "ND_normalize_vector3")
        ed.note(node, f"object-space <normalmap> '{node.name}' became normalize(in * 2 - 1): <multiply> "
                      f"'{multiply.name}', <subtract> '{subtract.name}', <normalize>")
        return
    changes = []
    if space is not None:
        ed.detach(space)
        changes.append("space input removed (always tangent space)")
    normal, tangent = node.input("normal"), node.input("tangent")
    if (normal is not None or tangent is not None) and node.input("bitangent") is None:
        # 1.39 reads the bitangent instead of deriving it; derive it from the given frame as 1.38 did.
        cross = ed.add_node(graph, "crossproduct", ed.valid_child_name(graph, "normalmap_cross"), "vector3",
                            node.line, before=node)
        ed.copy_input(node, "normal", cross, "in1")
        ed.copy_input(node, "tangent", cross, "in2")
        norm = ed.add_node(graph, "normalize", ed.valid_child_name(graph, "normalmap_cross_norm"), "vector3",
                           node.line, before=node)
        ed.add_input(norm, "in", "vector3", nodename=cross.name)
        ed.add_input(node, "bitangent", "vector3", nodename=norm.name)
        changes.append(f"bitangent = normalize(cross(normal, tangent)) from '{cross.name}', '{norm.name}'")
    if node.get("nodedef") == "ND_normalmap":
        node.set("nodedef", "ND_normalmap_float")
        changes.append("nodedef ND_normalmap became ND_normalmap_float")
    if changes:
        ed.note(node, f"<normalmap> '{node.name}': {'; '.join(changes)}")

