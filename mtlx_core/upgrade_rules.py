"""Upgrade rules from MaterialX 1.36 to 1.38: one function per version step, in the order MaterialX applies them.

``upgrade.py`` has the table of every rule and the public entry point, ``upgrade_rules_legacy.py`` the steps
before 1.36 and ``upgrade_rules_139.py`` the 1.38 -> 1.39 step. Each function edits the document in place
through an ``Editor`` and notes every change it makes.
"""

from __future__ import annotations

from .model import Comment, Document, Element, Implementation, Input, Node, NodeDef, NodeGraph, Output, Token
from .upgrade_edit import Editor

MATRIX_TYPES = ("matrix33", "matrix44")
_COLOR2_CHANNELS = str.maketrans({"r": "x", "a": "y"})


# -- 1.36 -> 1.37 ------------------------------------------------------------------------------------------------
def upgrade_136(ed: Editor) -> None:
    doc = ed.doc
    _nodedef_types_to_outputs(ed)
    for nd in list(doc.nodedefs()):
        if "shadertype" not in nd.attrs:
            continue
        # A legacy shader nodedef: shaderrefs that named it fall back to their node= category.
        for mat in doc.elements("material"):
            for sr in mat.elements("shaderref"):
                if sr.get("nodedef") == nd.name:
                    sr.remove_attr("nodedef")
        ed.note(nd, f"legacy shader <nodedef> '{nd.name}' (shadertype=) was removed", nd.line)
        ed.detach(nd)
    for info in doc.elements("geominfo"):
        for attr in list(info.elements("geomattr")):
            ed.change_tag(attr, "geomprop")
            ed.note(attr, f"<geomattr> '{attr.name}' became <geomprop>")
    for node in ed.nodes():
        if node.tag == "geomattrvalue":
            node.tag = "geompropvalue"
            if "attrname" in node.attrs:
                node.set("geomprop", node.attrs["attrname"])
                node.remove_attr("attrname")
            ed.note(node, f"<geomattrvalue> '{node.name}' became <geompropvalue> (attrname= -> geomprop=)")
    for node in ed.nodes():
        _upgrade_136_node(ed, node)
    for backdrop in [el for el in doc.walk() if el.tag == "backdrop"]:
        _backdrop_parameters(ed, backdrop)


def _nodedef_types_to_outputs(ed: Editor) -> None:
    for nd in ed.doc.nodedefs():
        if "type" not in nd.attrs:
            continue
        type_name = nd.attrs["type"]
        out: Element | None = None
        if type_name and type_name != "multioutput":
            out = nd.child("out")
            if out is None:
                out = ed.new_element("output", {"name": "out", "type": type_name}, nd, nd.line)
            elif not isinstance(out, Output):
                out = None
        nd.remove_attr("type")
        default_input = nd.get("defaultinput")
        if out is not None and default_input:
            out.set("defaultinput", default_input)
        nd.remove_attr("defaultinput")
        moved = f"an <output name=\"out\" type=\"{type_name}\">" if out is not None else "nothing (multioutput)"
        ed.note(nd, f"<nodedef> '{nd.name}' type= attribute became {moved}")


def _upgrade_136_node(ed: Editor, node: Node) -> None:
    category = node.tag
    if category == "invert" and node.type in MATRIX_TYPES:
        node.tag = "invertmatrix"
        ed.note(node, f"<invert> '{node.name}' of type {node.type} became <invertmatrix>")
    elif category == "rotate":
        node.tag = "rotate2d" if node.type == "vector2" else "rotate3d"
        ed.note(node, f"<rotate> '{node.name}' became <{node.tag}>")
    elif category == "compare":
        node.tag = "ifgreatereq"
        intest = node.input("intest")
        if intest is not None:
            ed.rename(intest, "value1")
        cutoff = node.child("cutoff")
        if cutoff is not None:
            ed.rename(ed.change_tag(cutoff, "input"), "value2")
        in1, in2 = node.input("in1"), node.input("in2")
        if in1 is not None and in2 is not None:
            # The branch ifgreatereq takes when value1 >= value2 is its in1, the one compare called in2.
            ed.rename(in1, "in2")
            ed.rename(in2, "in1")
        ed.note(node, f"<compare> '{node.name}' became <ifgreatereq> (intest -> value1, cutoff -> value2, "
                      "in1 <-> in2)")
    elif category in ("transformpoint", "transformvector", "transformnormal"):
        if node.child("fromspace") is None and node.child("tospace") is None:
            node.tag = "transformmatrix"
            ed.note(node, f"<{category}> '{node.name}' without fromspace/tospace became <transformmatrix>")
    elif category == "combine":
        node.tag = "combine4" if node.child("in4") is not None else "combine3" if node.child("in3") is not None \
            else "combine2"
        ed.note(node, f"<combine> '{node.name}' became <{node.tag}>")
    elif category == "separate":
        source = node.input("in")
        if source is not None:
            size = {"vector4": 4, "color4": 4, "vector3": 3, "color3": 3}.get(source.type, 2)
            node.tag = f"separate{size}"
            ed.note(node, f"<separate> '{node.name}' became <{node.tag}>")


def _backdrop_parameters(ed: Editor, backdrop: Element) -> None:
    """1.36 backdrops kept their settings in <parameter> children; 1.37 made them attributes.

    MaterialX means to do this too, but its rule looks for backdrop *nodes*, and its reader builds a Backdrop
    element, so the parameters survive there; here they become the attributes the spec defines.
    """
    params = list(backdrop.elements("parameter"))
    if not params:
        return
    for param in params:
        if "value" in param.attrs:
            backdrop.set(param.name, param.attrs["value"])
        ed.detach(param)
    ed.note(backdrop, f"<backdrop> '{backdrop.name}' parameters {', '.join(p.name for p in params)} became "
                      "attributes")


# -- 1.37 -> 1.38 ------------------------------------------------------------------------------------------------
def upgrade_137(ed: Editor) -> None:
    _color2_to_vector2(ed)
    for mat in list(ed.doc.elements("material")):
        _material_to_nodes(ed, mat)
    ior_inputs: list[Input] = []
    for node in ed.nodes():
        _upgrade_137_node(ed, node)
        for port in node.inputs():
            if port.get("output") in ("ior", "extinction") and port.type == "vector3":
                upstream = ed.connected_node(port)
                if upstream is not None and upstream.tag == "artistic_ior":
                    ior_inputs.append(port)
    for port in ior_inputs:
        _convert_artistic_ior_connection(ed, port)
    for graph in ed.doc.nodegraphs():
        _dedupe_interface_names(ed, graph)
    for el in ed.doc.walk():
        if isinstance(el, (Node, NodeDef, NodeGraph, Implementation, Document)):
            for param in list(el.elements("parameter")):
                port = ed.change_tag(param, "input")
                if isinstance(el, NodeDef):
                    port.set("uniform", "true")
                ed.note(port, f"<parameter> '{port.name}' became <input>"
                              + (' uniform="true"' if isinstance(el, NodeDef) else ""))


def _color2_to_vector2(ed: Editor) -> None:
    index = ed.ports_by_nodename()  # this pass renames channels and outputs, never a connection
    for el in list(ed.doc.walk()):
        if el.get("type") != "color2":
            continue
        el.set("type", "vector2")
        ed.note(el, f"<{el.tag}> '{el.name}' type color2 became vector2")
        node = el.parent
        if not isinstance(node, Node):
            continue
        # Channel names of what the node reads or produces move from r/a to x/y.
        for port in ed.downstream_ports(node, index):
            for attr in ("channels", "output"):
                if port.get(attr):
                    renamed = (port.get(attr) or "").translate(_COLOR2_CHANNELS)
                    if renamed != port.get(attr):
                        ed.note(port, f"{attr}=\"{port.get(attr)}\" became \"{renamed}\" (color2 is vector2)")
                        port.set(attr, renamed)
        channels = node.child("channels")
        if channels is not None and "value" in channels.attrs:
            renamed = channels.attrs["value"].translate(_COLOR2_CHANNELS)
            if renamed != channels.attrs["value"]:
                ed.note(channels, f"channels \"{channels.attrs['value']}\" became \"{renamed}\" (color2 is vector2)")
                channels.set("value", renamed)


def shader_nodedef(ed: Editor, shaderref: Element) -> NodeDef | None:
    """The nodedef a legacy shaderref stands for (by nodedef=, else by node= with matching target, version and
    type), from the document and what it includes, else from the library."""
    docs = list(ed.doc.all_documents())
    if "nodedef" in shaderref.attrs:
        name = shaderref.attrs["nodedef"]
        for d in docs:
            found = d.child(name)
            if isinstance(found, NodeDef):
                return found
        return ed.library_nodedef(name)
    if "node" not in shaderref.attrs:
        return None
    category = shaderref.attrs["node"]
    candidates = [nd for d in docs for nd in d.nodedefs() if nd.node == category]
    found = _pick_nodedef(ed, shaderref, candidates)
    if found is None:
        found = _pick_nodedef(ed, shaderref, ed.library_nodedefs_for(category))
    return found


def _pick_nodedef(ed: Editor, shaderref: Element, candidates: list[NodeDef]) -> NodeDef | None:
    type_name = shaderref.get("type") or ""
    target = shaderref.get("target") or ""
    version = shaderref.get("version") or ""
    for nd in candidates:
        if not _targets_match(nd.get("target") or "", target):
            continue
        if nd.get("version", "") != version and not (not version and nd.get("isdefaultversion") == "true"):
            continue
        if not type_name or nodedef_type(ed, nd) == type_name:
            return nd
    return None


def _targets_match(a: str, b: str) -> bool:
    if not a or not b:
        return True
    return bool({t.strip() for t in a.split(",")} & {t.strip() for t in b.split(",")})


def nodedef_type(ed: Editor, nd: NodeDef) -> str:
    """A nodedef's output type: its one output's, ``multioutput`` for several (inherited outputs count)."""
    seen: set[str] = set()
    current: NodeDef | None = nd
    while current is not None and current.name not in seen:
        seen.add(current.name)
        outputs = current.outputs()
        if len(outputs) > 1:
            return "multioutput"
        if outputs:
            return outputs[0].type
        parent = ed.doc.find(current.get("inherit") or "") or ed.library_nodedef(current.get("inherit") or "")
        current = parent if isinstance(parent, NodeDef) else None
    return "surfaceshader"


def _material_to_nodes(ed: Editor, mat: Element) -> None:
    """A 1.37 <material> holding <shaderref>s becomes one shader node per shaderref and a surfacematerial node.

    The new nodes take the material's place in the document (MaterialX appends them at the end); a material
    without shaderrefs is removed, as MaterialX removes it.
    """
    doc = ed.doc
    shaders: list[Node] = []
    made: list[str] = []
    for sr in list(mat.elements("shaderref")):
        nd = shader_nodedef(ed, sr)
        type_name = nodedef_type(ed, nd) if nd is not None else "surfaceshader"
        category = nd.node if nd is not None else sr.get("node") or ""
        if not category:
            ed.warn(sr, f"<shaderref> '{sr.name}' names no node category and its nodedef "
                        f"'{sr.get('nodedef') or ''}' is not known; it became a standard_surface node")
            category = "standard_surface"
        shader = ed.add_node(doc, category, ed.valid_child_name(doc, sr.name), type_name, sr.line, before=mat)
        for attr in ("nodedef", "target", "version"):
            if sr.get(attr):
                shader.set(attr, sr.get(attr) or "")
        for child in sr.children:
            if isinstance(child, Comment):
                shader.add(Comment(child.text, child.line))
            elif child.tag in ("bindinput", "bindparam", "bindtoken") and shader.child(child.name) is None:
                ed.new_element("token" if child.tag == "bindtoken" else "input", dict(child.attrs), shader,
                               child.line)
        shaders.append(shader)
        dropped = [a for a in sr.attrs if a not in ("name", "node", "nodedef", "target", "version", "type")]
        made.append(f"shader node <{category}> '{shader.name}'"
                    + (f" (shaderref attributes {', '.join(dropped)} dropped)" if dropped else ""))
    if not shaders:
        ed.warn(mat, f"<material> '{mat.name}' has no <shaderref> and was removed")
        ed.detach(mat)
        return
    # The material's attributes follow name and type, as MaterialX copies those it doesn't set itself.
    attrs = {"name": mat.name, "type": "material"}
    attrs.update({k: v for k, v in mat.attrs.items() if k not in attrs})
    material = ed.new_element("surfacematerial", attrs, doc, mat.line, before=mat)
    for c in mat.children:
        if isinstance(c, Comment):
            material.add(Comment(c.text, c.line))
    for shader in shaders:
        if material.child(shader.type) is None:
            ed.add_input(material, shader.type, shader.type, nodename=shader.name)
    ed.detach(mat)
    shaderrefs = ", ".join(f"'{s.name}'" for s in mat.elements("shaderref"))
    ed.note(material, f"<material> '{mat.name}' with <shaderref> {shaderrefs} became {', '.join(made)} "
                      f"and <surfacematerial> '{material.name}'")


_BSDF_RENAMES = {
    "dielectric_brdf": ("dielectric_bsdf", True),
    "generalized_schlick_brdf": ("generalized_schlick_bsdf", True),
    "sheen_brdf": ("sheen_bsdf", True),
    "thin_film_brdf": ("thin_film_bsdf", True),
    "diffuse_brdf": ("oren_nayar_diffuse_bsdf", False),
    "burley_diffuse_brdf": ("burley_diffuse_bsdf", False),
    "diffuse_btdf": ("translucent_bsdf", False),
    "subsurface_brdf": ("subsurface_bsdf", False),
}


def _upgrade_137_node(ed: Editor, node: Node) -> None:
    category = node.tag
    if category == "atan2":
        in1, in2 = node.input("in1"), node.input("in2")
        if in1 is not None:
            ed.rename(in1, "in2")
        if in2 is not None:
            ed.rename(in2, "in1")
        if in1 is not None or in2 is not None:
            ed.note(node, f"<atan2> '{node.name}' inputs in1 <-> in2 swapped (1.38 order)")
    elif category == "rotate3d":
        axis = node.child("axis")
        if axis is not None and not isinstance(axis, Input):
            ed.change_tag(axis, "input")
            ed.note(node, f"<rotate3d> '{node.name}' axis became an <input>")
    elif category in _BSDF_RENAMES:
        new, layered = _BSDF_RENAMES[category]
        node.tag = new
        ed.note(node, f"<{category}> '{node.name}' became <{new}>")
        if layered:
            _bsdf_layering(ed, node)
    elif category == "dielectric_btdf":
        node.tag = "dielectric_bsdf"
        ed.remove_child(node, "interior")
        ed.add_input(node, "scatter_mode", "string", value="T")
        ed.note(node, f"<dielectric_btdf> '{node.name}' became <dielectric_bsdf> with scatter_mode \"T\"")
    elif category == "conductor_brdf":
        _conductor(ed, node)
    elif category == "artistic_ior":
        for name in ("ior", "extinction"):
            out = node.child(name)
            if isinstance(out, Output) and out.type != "color3":
                out.set("type", "color3")
                ed.note(out, f"<artistic_ior> output '{name}' type became color3")


def _bsdf_layering(ed: Editor, node: Node) -> None:
    """1.37 layered BSDFs through their ``base`` input; 1.38 has a ``layer`` node. The layer node takes the BSDF's
    name, so every connection to it reads the layered result unchanged."""
    base = node.input("base")
    if base is None:
        return
    base_node = ed.connected_node(base)
    if base_node is not None:
        old = node.name
        scope = node.parent
        assert scope is not None
        ed.rename(node, old + "__layer_top")
        layer = ed.add_node(scope, "layer", old, "BSDF", node.line, after=node)
        top_port = ed.add_input(layer, "top", "BSDF")
        ed.set_connected_node(top_port, node)
        base_port = ed.add_input(layer, "base", "BSDF")
        ed.set_connected_node(base_port, base_node)
        ed.note(layer, f"<{node.tag}> '{old}' base input became a <layer> '{old}' over '{node.name}'")
    ed.detach(base)


def _conductor(ed: Editor, node: Node) -> None:
    """conductor_brdf's artistic reflectivity/edge_color become ior/extinction from an artistic_ior node."""
    node.tag = "conductor_bsdf"
    scope = node.parent
    assert scope is not None
    converter = ed.add_node(scope, "artistic_ior", node.name + "__artistic_ior", "multioutput", node.line,
                            before=node)
    for name in ("ior", "extinction"):
        ed.new_element("output", {"name": name, "type": "color3"}, converter, node.line)
    ed.copy_input(node, "reflectivity", converter, "reflectivity")
    ed.copy_input(node, "edge_color", converter, "edge_color")
    ed.remove_child(node, "reflectivity")
    ed.remove_child(node, "edge_color")
    ed.add_input(node, "ior", "color3", nodename=converter.name, output="ior")
    ed.add_input(node, "extinction", "color3", nodename=converter.name, output="extinction")
    ed.note(node, f"<conductor_brdf> '{node.name}' became <conductor_bsdf> fed by <artistic_ior> "
                  f"'{converter.name}'")


def _convert_artistic_ior_connection(ed: Editor, port: Input) -> None:
    """artistic_ior's outputs became color3; a vector3 input reading one gets a convert node between."""
    upstream = ed.connected_node(port)
    node = port.parent
    scope = node.parent if node is not None else None
    if upstream is None or node is None or scope is None:
        return
    out_name = port.get("output") or ""
    convert = ed.add_node(scope, "convert", ed.valid_child_name(scope, f"{node.name}__convert_{out_name}"),
                          "vector3", node.line, before=node)
    ed.add_input(convert, "in", "color3", nodename=upstream.name, output=out_name)
    port.set("nodename", convert.name)
    port.remove_attr("output")
    ed.note(convert, f"vector3 input '{port.name}' of '{node.name}' reads artistic_ior '{out_name}' (now color3) "
                     f"through <convert> '{convert.name}'")


def _dedupe_interface_names(ed: Editor, graph: NodeGraph) -> None:
    if "version" in graph.attrs:
        graph.remove_attr("version")
        ed.note(graph, f"<nodegraph> '{graph.name}' version attribute removed")
    # Inputs, outputs and tokens only: MaterialX reads a 1.37 <parameter> as a generic element, so a parameter's
    # interfacename doesn't count here (parameters become inputs later in this step).
    names: set[str] = set()
    for node in graph.nodes():
        for child in node.elements():
            if isinstance(child, (Input, Output, Token)) and child.get("interfacename"):
                names.add(child.get("interfacename") or "")
    for name in sorted(names):
        node = ed.node_in(graph, name)
        if node is None:
            continue
        new = ed.valid_child_name(graph, name)
        for port in ed.downstream_ports(node):
            if port.get("nodename") == name:
                port.set("nodename", new)
        ed.rename(node, new)
        ed.note(node, f"node '{name}' shared its name with an interface input of '{graph.name}'; renamed '{new}'")
