"""The passes every way out of Blender runs: gather -> (a ``prepare`` hook: the bake) -> scope.separate_top_level
-> expand_natives -> Unmapper with the reverse table.

Export (pipeline.py) and publish (publish.py) both start here, so a native node comes out as the same MaterialX
nodes whichever writes it. The table's reverse entries (table/reverse.py) are the only path from a Blender node
to MaterialX: ``expand_natives`` writes every node of a native node's expansion, and what it leaves native (the
Material Output, nodes with no equivalent) goes through ``reverse_node``, whose per-export memo lives in the
ExportContext's cache.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from ...mtlx_core.library import load_library
from ..context import ExportContext
from ..table.reverse import Memo, reverse_node, selecting_props
from .camera_coords import attach_camera
from .gather import gather
from .gather_spaces import scene_camera, texture_spaces
from .generated import rewrite_generated
from .natives import NativeExport, expand_natives
from .records import GNode, Record, Trees
from .scope import separate_top_level
from .unmap import Unmapper

REVERSE_MEMO = "reverse_node"  # ExportContext.cache key of reverse_node's memo


@dataclass
class Unmapped:
    """What the passes give the writers: the gathered trees (native nodes expanded), the unmapper that turns
    them into elements, and what expanding the natives found (warnings, image files written)."""

    trees: Trees
    unmapper: Unmapper
    natives: NativeExport


def reverser(ctx: ExportContext) -> Callable[[GNode], Record | None]:
    """The unmapper's way to a record for a node still native: ``reverse_node`` with the export's surface
    model, remembering per export (in ``ctx.cache``)."""
    if ctx.library is None:
        ctx.library = load_library(ctx.options.search_paths)
    library, surface = ctx.library, ctx.options.surface
    memo: Memo = ctx.cache.setdefault(REVERSE_MEMO, {})

    def reverse(node: GNode) -> Record | None:
        return reverse_node(node, library, surface, memo)

    return reverse


def unmap_trees(ctx: ExportContext, materials: Iterable = (), node_groups: Iterable = (),
                prepare: Callable[[Trees], None] | None = None) -> Unmapped:
    """Gather materials and node groups (and every group they use), expand their native nodes, and make the
    unmapper that writes them. ``prepare`` edits the gathered trees before the natives pass (the bake fallback
    puts its images there: bake_cycles.py). Loads ``ctx.library`` from the options' search paths when it isn't
    set."""
    if ctx.library is None:
        ctx.library = load_library(ctx.options.search_paths)
    materials, node_groups = tuple(materials), tuple(node_groups)
    trees = gather(materials, node_groups, selecting_props(ctx.library))
    # before the bake, which then doesn't take Generated coordinates for inexpressible
    generated = rewrite_generated(trees, lambda: texture_spaces(materials))
    generated += attach_camera(trees, scene_camera)
    if prepare is not None:
        prepare(trees)
    renamed = separate_top_level(trees)
    natives = expand_natives(trees, ctx.library, ctx.options.surface)  # native nodes -> the MaterialX nodes they are
    natives.warnings[:0] = [f"{where}: renamed '{new}' so that it doesn't take another material's nodegraph name"
                            for where, new in renamed] + generated
    return Unmapped(trees, Unmapper(trees, ctx.library, reverse=reverser(ctx)), natives)
