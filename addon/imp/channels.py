"""The 4th channel of color4/vector4 ports as a companion float socket, for the plan (no bpy).

A Cycles link carries three floats, so a color4 or vector4 port is two Blender sockets: the Colour/Vector socket
named like the port (red, green, blue or x, y, z) and a Float socket named ``<port>.w`` (alpha or w, the suffix
``FOURTH``; MaterialX names can't hold a dot, so no port of a document is ever mistaken for one). The planner
expands every such port once, here, and the builder makes the sockets it is given like any others:

* a group's interface inputs and outputs (nodegraphs, definitions, placeholders) gain the companion after the
  port, with the 4th component of the default;
* a recipe node gains a companion input or output where its recipe names ``<port>.w`` (channel4.py lifts every
  component-wise recipe onto both; a recipe that names none keeps the port 3-channel, as it was);
* a value written on a port also writes its 4th component on the companion;
* a link between two 4-channel ports is doubled by a link between their companions, where both ends have one.

Export reads the pair back as one port (exp/unmap.py): the 4th component of a value comes from the companion.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ..table.types import FOUR_CHANNEL_TYPES, companion, is_companion
from . import matrices


def expand_sockets(sockets: Iterable[Any]) -> list[Any]:
    """Interface sockets (SocketPlans) with a Float companion after every color4/vector4 one."""
    out: list[Any] = []
    for sp in matrices.expand_sockets(sockets):  # a matrix port is its rows first
        out.append(sp)
        if sp.mtlx_type in FOUR_CHANNEL_TYPES and sp.socket_type:
            default = companion_value(sp.default) if sp.default is not None else None
            out.append(dataclasses.replace(sp, name=companion(sp.name), mtlx_type="float",
                                           socket_type="NodeSocketFloat", default=default, attrs={}))
    return out


def companion_value(value: Any) -> float | None:
    """The 4th component of a color4/vector4 value (None for a value of another shape)."""
    if isinstance(value, tuple) and len(value) >= 4:
        return float(value[3])
    return None


def expand_interface(types: tuple[dict[str, str], dict[str, str]], defaults: dict[str, Any],
                     carried: Callable[[str], bool]) -> None:
    """A recipe node's interface (input and output types, input defaults) with the companions its recipe
    ``carried``, in place; each companion right after its port, as the group interface lists them."""
    for ports in types:
        expanded: dict[str, str] = {}
        for name, mtype in ports.items():
            expanded[name] = mtype
            if mtype in FOUR_CHANNEL_TYPES and carried(companion(name)):
                expanded[companion(name)] = "float"
        ports.clear()
        ports.update(expanded)
    for name, value in list(defaults.items()):
        fourth = companion_value(value)
        if fourth is not None and carried(companion(name)):
            defaults[companion(name)] = fourth


def prune_links(tree: Any, trees: Mapping[str, Any], group_input: str, group_output: str) -> None:
    """Drop a tree plan's companion links (in place) whose source or target has no such socket: a recipe that
    keeps its port 3-channel. ``trees``: every tree plan by key (the groups the tree's nodes instance)."""
    if not any(is_companion(lk.to_port) for lk in tree.links):
        return
    inputs_of: dict[str, set[str]] = {group_output: {sp.name for sp in tree.outputs}}
    outputs_of: dict[str, set[str]] = {group_input: {sp.name for sp in tree.inputs}}
    for node in tree.nodes:
        if node.recipe is not None:
            inputs_of[node.name], outputs_of[node.name] = set(node.recipe.inputs), set(node.recipe.outputs)
        elif node.group in trees:
            inputs_of[node.name] = {sp.name for sp in trees[node.group].inputs}
            outputs_of[node.name] = {sp.name for sp in trees[node.group].outputs}
    tree.links[:] = [lk for lk in tree.links if not is_companion(lk.to_port) or (
        lk.to_port in inputs_of.get(lk.to_node, ()) and lk.from_port in outputs_of.get(lk.from_node, ()))]
