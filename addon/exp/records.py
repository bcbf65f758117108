"""The plain records export works on: Blender node trees as Python data, with no bpy handles.

``gather`` fills them from Blender; everything after it (the table read backwards, natives, unmap) reads only
these, so it is pure Python and testable without Blender. This module imports nothing of bpy or the core.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# A socket value as gathered: a float, int or bool, a tuple of floats (colours, vectors), a string, or None.
SocketValue = float | int | bool | str | tuple[float, ...] | None
Link = tuple[str, str]  # (from node name, from socket identifier)
# What a node's record holds (the importer's custom properties, or what the reverse table makes): mtlx_category,
# mtlx_nodedef, mtlx_attrs and mtlx_children (JSON text), mtlx_socket_inputs / mtlx_socket_outputs (dicts).
Record = dict[str, Any]


@dataclass
class GSocket:
    identifier: str
    name: str
    kind: str  # socket.type: VALUE, RGBA, VECTOR, SHADER, INT, BOOLEAN, …
    value: SocketValue = None  # default_value as floats / tuples, None for shaders
    enabled: bool = True
    links: list[Link] = field(default_factory=list)
    # Inputs: the socket type the first link reads from; outputs: the socket type the first link feeds.
    from_kind: str = ""


@dataclass
class GNode:
    name: str
    bl_idname: str
    label: str = ""
    location: tuple[float, float] = (0.0, 0.0)
    # Selecting RNA properties; export passes add their own (exp/camera_coords.py: the camera's rows)
    props: dict[str, str | bool | int | float | tuple[float, ...]] = field(default_factory=dict)
    custom: Record = field(default_factory=dict)  # the node's mtlx_* custom properties
    inputs: list[GSocket] = field(default_factory=list)
    outputs: list[GSocket] = field(default_factory=list)
    group: str | None = None  # name of the gathered tree a group node instances
    image: dict[str, str] | None = None  # filepath, abspath, colorspace and source of an Image Texture's image
    # The table Cycles bakes from a Color Ramp or a curves node (gather._lut): table/reverse_color.py reads it.
    lut: dict | None = None

    # Plain loops: these run for every port and link of an export, and a generator costs twice as much.
    def input(self, identifier: str) -> GSocket | None:
        for s in self.inputs:
            if s.identifier == identifier:
                return s
        return None

    def output(self, identifier: str) -> GSocket | None:
        for s in self.outputs:
            if s.identifier == identifier:
                return s
        return None


@dataclass
class GInterfaceSocket:
    identifier: str
    name: str
    in_out: str  # "INPUT" | "OUTPUT"
    socket_type: str  # NodeSocketFloat, NodeSocketColor, …
    default: SocketValue = None


@dataclass
class GTree:
    name: str
    kind: str  # "group" | "material"
    custom: Record = field(default_factory=dict)
    interface: list[GInterfaceSocket] = field(default_factory=list)
    nodes: list[GNode] = field(default_factory=list)

    def node(self, name: str) -> GNode | None:
        for n in self.nodes:
            if n.name == name:
                return n
        return None

    def inputs(self) -> list[GInterfaceSocket]:
        return [s for s in self.interface if s.in_out == "INPUT"]

    def outputs(self) -> list[GInterfaceSocket]:
        return [s for s in self.interface if s.in_out == "OUTPUT"]

    def input_named(self, name: str) -> GInterfaceSocket | None:
        """The interface input of that name (a MaterialX port, or ``<port>.w``, the 4th channel of one)."""
        return next((s for s in self.interface if s.in_out == "INPUT" and s.name == name), None)

    def output_named(self, name: str) -> GInterfaceSocket | None:
        return next((s for s in self.interface if s.in_out == "OUTPUT" and s.name == name), None)

    def where(self) -> str:
        """The tree as a warning names it: "material 'M'" or "node group 'G'"."""
        return f"material '{self.name}'" if self.kind == "material" else f"node group '{self.name}'"


Trees = dict[str, GTree]  # gathered trees: material trees keyed "material:<name>", groups by datablock name


def fresh_name(name: str, taken: set[str]) -> str:
    """``name``, or ``name_1``, ``name_2``... the first not in ``taken``; added to it."""
    out, i = name, 1
    while out in taken:
        out, i = f"{name}_{i}", i + 1
    taken.add(out)
    return out
