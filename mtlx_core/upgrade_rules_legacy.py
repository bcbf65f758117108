"""Upgrade rules from MaterialX 1.22 to 1.36 (``upgrade.py`` has the table): the legacy steps MaterialX still runs.

They rename a few tags and attributes, turn ``opgraph``/``shader`` into ``nodegraph``/``nodedef``, and move 1.25
material overrides and 1.26 shader connections onto shaderrefs, which the 1.37 step then makes nodes.
Versions 1.27 to 1.33 never existed; MaterialX leaves such documents alone and so does ``upgrade.py``.
"""

from __future__ import annotations

from collections.abc import Iterator

from .model import Element, Input, Node, NodeDef, Output
from .upgrade_edit import Editor
from .upgrade_rules import shader_nodedef


def live_walk(root: Element) -> Iterator[Element]:
    """Elements in document order, each one's children read only after the caller is done with it (as
    MaterialX's tree iterator reads them), so children a rule just converted are visited as converted."""
    stack = [root]
    while stack:
        el = stack.pop()
        yield el
        stack.extend(reversed([c for c in el.children if isinstance(c, Element)]))


def upgrade_122(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if el.get("type") == "vector":
            el.set("type", "vector3")
            ed.note(el, f"<{el.tag}> '{el.name}' type vector became vector3")


def upgrade_123(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if el.tag == "shader" and "shadername" in el.attrs:
            el.set("node", el.attrs["shadername"])
            el.remove_attr("shadername")
            ed.note(el, f"<shader> '{el.name}' shadername= became node=")
    for assign in list(ed.doc.elements("assign")):
        ed.change_tag(assign, "materialassign")
        ed.note(assign, f"<assign> '{assign.name}' became <materialassign>")


def upgrade_124(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if isinstance(el, Input) and "graphname" in el.attrs:
            el.set("opgraph", el.attrs["graphname"])
            el.remove_attr("graphname")
            ed.note(el, f"input '{el.name}' graphname= became opgraph=")


def upgrade_125(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if el.tag == "constant":
            color = el.child("color")
            if color is not None:
                ed.rename(color, "value")
                ed.note(color, f"<constant> '{el.name}' parameter color became value")


def upgrade_126(ed: Editor) -> None:
    """1.26 -> 1.34: opgraphs are nodegraphs, shaders nodedefs, and opgraphnode parameters connections."""
    doc = ed.doc
    for el in live_walk(doc):
        for child in [c for c in el.children if isinstance(c, Element)]:
            _upgrade_126_child(ed, el, child)
    for mat in doc.elements("material"):
        for sr in mat.elements("shaderref"):
            if shader_nodedef(ed, sr) is None:
                nd = doc.find(sr.name)
                if isinstance(nd, NodeDef):
                    sr.set("nodedef", nd.name)
                    sr.set("node", nd.node)
                    ed.note(sr, f"<shaderref> '{sr.name}' now names its nodedef '{nd.name}'")
    for nd in doc.nodedefs():
        for port in nd.inputs():
            if "opgraph" not in port.attrs or "graphoutput" not in port.attrs:
                continue
            for mat in doc.elements("material"):
                for sr in mat.elements("shaderref"):
                    if shader_nodedef(ed, sr) is nd and sr.child(port.name) is None:
                        ed.new_element("bindinput", {"name": port.name, "type": port.type,
                                                     "nodegraph": port.attrs["opgraph"],
                                                     "output": port.attrs["graphoutput"]}, sr, port.line)
                        ed.note(sr, f"<shaderref> '{sr.name}' binds '{port.name}' to the graph output its nodedef "
                                    "named")
            port.remove_attr("opgraph")
            port.remove_attr("graphoutput")
    for info in doc.elements("geominfo"):
        for attr in list(info.elements("geomattr")):
            ed.change_tag(attr, "geomprop")
            ed.note(attr, f"<geomattr> '{attr.name}' became <geomprop>")
    _udim_set(ed)


def _upgrade_126_child(ed: Editor, el: Element, child: Element) -> None:
    if child.tag == "opgraph":
        ed.change_tag(child, "nodegraph")
        ed.note(child, f"<opgraph> '{child.name}' became <nodegraph>")
    elif child.tag == "shader":
        ed.change_tag(child, "nodedef")
        if "shadertype" in child.attrs:
            child.set("type", "surfaceshader")
        if "shaderprogram" in child.attrs:
            child.set("node", child.attrs["shaderprogram"])
        ed.note(child, f"<shader> '{child.name}' became <nodedef>")
    elif child.tag == "shaderref":
        if "shadertype" in child.attrs:
            child.set("type", "surfaceshader")
            child.remove_attr("shadertype")
            ed.note(child, f"<shaderref> '{child.name}' shadertype= became type=\"surfaceshader\"")
    elif child.tag == "parameter" and child.get("type") == "opgraphnode":
        if isinstance(el, Node):
            port = ed.change_tag(child, "input")
            port.set("nodename", port.get("value") or "")
            port.remove_attr("value")
            upstream = ed.connected_node(port)  # type: ignore[arg-type]
            port.set("type", upstream.type if upstream is not None else "color3")
            ed.note(port, f"opgraphnode parameter '{port.name}' became an input connected to '{port.nodename}'")
        elif isinstance(el, Output):
            if child.name == "in":
                el.set("nodename", child.get("value") or "")
            ed.detach(child)
            ed.note(el, f"output '{el.name}' opgraphnode parameter became nodename=")


def _udim_set(ed: Editor) -> None:
    infos = list(ed.doc.elements("geominfo"))
    props = [p for info in infos for p in info.elements("geomprop")]
    if not any(p.name == "udim" for p in props) or any(p.name == "udimset" for p in props):
        return
    udims = ", ".join(sorted({p.get("value") or "" for p in props if p.name == "udim"}))
    info = ed.new_element("geominfo", {"name": ed.valid_child_name(ed.doc, "geominfo1"), "geom": "/"}, ed.doc,
                          infos[0].line)
    ed.new_element("geomprop", {"name": "udimset", "type": "stringarray", "value": udims}, info, infos[0].line)
    ed.note(info, f"udim geomprops became a udimset \"{udims}\"")


def upgrade_134(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if el.get("type") == "matrix":
            el.set("type", "matrix44")
            ed.note(el, f"<{el.tag}> '{el.name}' type matrix became matrix44")
        if "default" in el.attrs and "value" not in el.attrs:
            el.set("value", el.attrs["default"])
            el.remove_attr("default")
            ed.note(el, f"<{el.tag}> '{el.name}' default= became value=")
        if el.tag == "materialassign" and el.get("material") != el.name:
            el.set("material", el.name)
            ed.note(el, f"<materialassign> '{el.name}' names its material by material=")


def upgrade_135(ed: Editor) -> None:
    for el in live_walk(ed.doc):
        if el.get("type") == "geomname" and el.get("value") == "*":
            el.set("value", "/")
            ed.note(el, f"<{el.tag}> '{el.name}' geomname \"*\" became \"/\"")
        if el.get("type") == "filename":
            old = el.get("value") or ""
            # MaterialX sets the value even when there was none (an empty one).
            el.set("value", old.replace("%UDIM", "<UDIM>").replace("%UVTILE", "<UVTILE>"))
            if el.attrs["value"] != old:
                ed.note(el, f"<{el.tag}> '{el.name}' filename tokens %UDIM/%UVTILE became <UDIM>/<UVTILE>")
        for child in [c for c in el.children if isinstance(c, Element)]:
            if el.tag == "material" and child.tag == "override":
                _override(ed, el, child)
            elif el.tag == "material" and child.tag == "materialinherit":
                el.set("inherit", child.get("material") or "")
                ed.detach(child)
                ed.note(el, f"<material> '{el.name}' <materialinherit> became inherit=")
            elif el.tag == "look" and child.tag == "lookinherit":
                el.set("inherit", child.get("look") or "")
                ed.detach(child)
                ed.note(el, f"<look> '{el.name}' <lookinherit> became inherit=")


def _override(ed: Editor, mat: Element, override: Element) -> None:
    """A 1.35 material <override> set the input whose publicname it names; it becomes a bindinput."""
    for sr in mat.elements("shaderref"):
        nd = shader_nodedef(ed, sr)
        for port in _active_inputs(ed, nd) if nd is not None else []:
            if port.get("publicname") == override.name and sr.child(override.name) is None:
                ed.new_element("bindinput", {"name": port.name, "type": port.type,
                                             "value": override.get("value") or ""}, sr, override.line)
                ed.note(sr, f"<override> '{override.name}' became <bindinput> '{port.name}'")
    ed.detach(override)


def _active_inputs(ed: Editor, nd: NodeDef) -> list[Input]:
    """A nodedef's inputs and those it inherits (its own first)."""
    found: list[Input] = []
    seen: set[str] = set()
    current: Element | None = nd
    while isinstance(current, NodeDef) and current.name not in seen:
        seen.add(current.name)
        found.extend(p for p in current.inputs() if all(p.name != q.name for q in found))
        current = ed.doc.find(current.get("inherit") or "")
    return found
