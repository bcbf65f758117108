"""Place nodes readably: MaterialX xpos/ypos where given, else columns by depth from the tree's inputs."""

from __future__ import annotations

from typing import Any

from .plan import GROUP_INPUT, GROUP_OUTPUT, TreePlan

COLUMN_WIDTH = 260.0
ROW_HEIGHT = 220.0


def columns(tp: TreePlan) -> dict[str, int]:
    """Longest-path depth of every node from the tree's sources, iteratively (Kahn's order)."""
    names = [n.name for n in tp.nodes]
    incoming: dict[str, list[str]] = {n: [] for n in names}
    outgoing: dict[str, list[str]] = {n: [] for n in names}
    for link in tp.links:
        if link.from_node in incoming and link.to_node in incoming:
            incoming[link.to_node].append(link.from_node)
            outgoing[link.from_node].append(link.to_node)
    pending = {n: len(v) for n, v in incoming.items()}
    col = {n: 0 for n in names}
    ready = [n for n in names if pending[n] == 0]
    while ready:
        name = ready.pop()
        for nxt in outgoing[name]:
            col[nxt] = max(col[nxt], col[name] + 1)
            pending[nxt] -= 1
            if pending[nxt] == 0:
                ready.append(nxt)
    return col


def layout_tree(tree: Any, tp: TreePlan, built: dict[str, Any]) -> None:
    col = columns(tp)
    rows: dict[int, int] = {}
    wanted: dict[str, tuple[float, float]] = {}
    for np_ in tp.nodes:
        if np_.location is not None:
            wanted[np_.name] = np_.location
            continue
        c = col.get(np_.name, 0) + 1
        r = rows.get(c, 0)
        rows[c] = r + 1
        wanted[np_.name] = (c * COLUMN_WIDTH, -r * ROW_HEIGHT)
    last = max((c for c in rows), default=0) + 1
    wanted[GROUP_INPUT] = (0.0, 0.0)
    wanted[GROUP_OUTPUT] = (last * COLUMN_WIDTH, 0.0)
    flat: list[float] = []
    if len(tree.nodes) == len(built):
        # The tree holds what the build made and nothing else, in the order it made them (``built``'s, as bpy
        # appends each new node): no node proxy needs reading.
        for name in built:
            flat.extend(wanted.get(name, (0.0, 0.0)))
    else:
        # Proxies are recreated on every access; the pointer identifies a node.
        by_node = {b.node.as_pointer(): name for name, b in built.items()}
        for node in tree.nodes:
            flat.extend(wanted.get(by_node.get(node.as_pointer(), ""), (0.0, 0.0)))
    # One bulk write instead of one tree update per node (shared FACTS: 0.23 ms for 500 nodes).
    tree.nodes.foreach_set("location", flat)
