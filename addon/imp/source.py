"""The source record: each import keeps its document's text in a text datablock, named on what it made.

Export starts from that document, so what Blender doesn't hold (node definitions, looks, comments, includes,
document attributes) comes back in place.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import bpy

from ..context import SOURCE_KEY


def record_source(text: str, filename: str, datablocks: Iterable[Any]) -> str:
    """Keep an imported document's source so export can give back what Blender doesn't hold; returns the name
    of the text datablock holding it."""
    block = bpy.data.texts.new(f"{Path(filename).name} (MaterialX source)")
    block.from_string(text)
    block["mtlx_filename"] = str(filename)
    for db in datablocks:
        db[SOURCE_KEY] = block.name
    return block.name
