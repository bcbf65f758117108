"""The table read backwards, indexed: which one-node recipes a Blender node type can be, and which RNA properties
gather must record for export to tell them apart (``selecting_props``).

Both are pure functions of the library and the table's code, but computing them means building the recipe of
every library nodedef (a few tenths of a second, on the first export in a process). So the index keeps only
what it needs to answer, per library: the property names and, per Blender node type, the names of the
nodedefs whose recipe is one node of that type. That summary is cached on disk beside mtlx_core's library
cache, keyed by the library's files and the code of the table, the core and the export records; a node type's
recipes are built only when an export meets a native node of that type. Pure Python.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path

from ...mtlx_core.library import Library
from ...mtlx_core.model import NodeDef
from ..exp.records import GNode
from .recipe import Recipe, recipe_for
from .reverse_color import PROPS_READ as _COLOR_PROPS
from .reverse_nodes import PROPS_READ
from .reverse_textures import PROPS_READ as _TEXTURE_PROPS

_SPECIAL_PROPS = PROPS_READ | _COLOR_PROPS | _TEXTURE_PROPS

_CACHE_VERSION = "1"
_TABLE = Path(__file__).resolve().parent  # addon/table
_CORE = _TABLE.parent.parent / "mtlx_core"
_RECORDS = _TABLE.parent / "exp" / "records.py"  # GNode's fields are left out of the properties
# Names a gathered node holds as fields of its own (a recipe labels a node through its ``label`` property).
_RECORD_FIELDS = frozenset(f.name for f in fields(GNode))


@dataclass
class _Index:
    library: Library  # held, so its id can't be reused by another library while this entry lives
    props: frozenset[str]  # every RNA property a recipe of the table sets
    by_type: dict[str, tuple[str, ...]]  # Blender node type -> nodedefs with a one-node recipe of that type
    recipes: dict[str, list[tuple[NodeDef, Recipe]]] = field(default_factory=dict)  # built on demand


_INDEX: dict[int, _Index] = {}


def selecting_props(library: Library) -> frozenset[str]:
    """The RNA properties gather records on a node (where it has them): every one a recipe of the table sets
    (the reverse table matches on them) and those the special mappings read (PROPS_READ of reverse_nodes.py,
    reverse_color.py and reverse_textures.py)."""
    return _index(library).props | _SPECIAL_PROPS


def candidates(library: Library, bl_idname: str) -> list[tuple[NodeDef, Recipe]]:
    """The library's nodedefs whose recipe is one node of this Blender type, with those recipes."""
    index = _index(library)
    got = index.recipes.get(bl_idname)
    if got is None:
        got = index.recipes[bl_idname] = []
        for name in index.by_type.get(bl_idname, ()):
            nd = library.nodedefs.get(name)
            recipe = recipe_for(nd) if nd is not None else None
            if recipe is not None:
                got.append((nd, recipe))
    return got


def _index(library: Library) -> _Index:
    hit = _INDEX.get(id(library))
    if hit is None or hit.library is not library:
        key = _cache_key(library)
        summary = _read(*key) if key is not None else None
        if summary is None:
            summary = _summarise(library)
            if key is not None:
                _write(*key, summary)
        props, by_type = summary
        hit = _INDEX[id(library)] = _Index(library, props, by_type)
    return hit


def _summarise(library: Library) -> tuple[frozenset[str], dict[str, tuple[str, ...]]]:
    """Build every recipe: the properties they set, and the one-node ones by Blender node type."""
    props: set[str] = set()
    by_type: dict[str, list[str]] = {}
    for name, nd in library.nodedefs.items():
        try:
            recipe = recipe_for(nd)
        except (KeyError, ValueError, TypeError):
            continue  # an entry that can't build this variant simply doesn't map it
        if recipe is None:
            continue
        props.update(k for bn in recipe.nodes for k in bn.props)
        if recipe.is_single:
            by_type.setdefault(recipe.nodes[0].bl_idname, []).append(name)
    return frozenset(props - _RECORD_FIELDS), {t: tuple(names) for t, names in by_type.items()}


# -- the disk cache ---------------------------------------------------------------------------------------------
def _stamp(path: Path | str) -> tuple[str, int, int]:
    st = os.stat(path)
    return str(path), st.st_size, st.st_mtime_ns


def _code_stamps() -> list[tuple[str, int, int]]:
    """The sources recipes are computed by (os.walk: several times faster than Path.rglob here)."""
    stamps = []
    for root in (_TABLE, _CORE):
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            stamps += [_stamp(os.path.join(folder, f)) for f in sorted(files) if f.endswith(".py")]
    return [*stamps, _stamp(_RECORDS)]


def _cache_key(library: Library) -> tuple[Path, str] | None:
    """Where this library's summary is cached, and the stamp it must carry to be current: one file per set of
    library files, rewritten when they or the code change (so edits don't pile up files). None for a library
    with a document not read from a file: its content can't be stamped cheaply, so it is summarised in memory."""
    files = [d.filename for d in library.documents if d.filename]
    if len(files) != len(library.documents):
        return None
    try:
        stamp = repr((_CACHE_VERSION, sys.version_info[:2], [_stamp(f) for f in files], _code_stamps(),
                      len(library.nodedefs)))
    except OSError:
        return None
    name = hashlib.sha256(repr(files).encode()).hexdigest()[:24]
    # mtlx_core/library.py keeps its parsed libraries in the same folder.
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mtlx_core"
    return base / f"reverse-index-{name}.json", hashlib.sha256(stamp.encode()).hexdigest()


def _read(path: Path, stamp: str) -> tuple[frozenset[str], dict[str, tuple[str, ...]]] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data["stamp"] != stamp:
            return None  # made for other files or other code
        props = frozenset(data["props"])
        by_type = {str(t): tuple(names) for t, names in data["by_type"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None  # missing or damaged: summarised again (and rewritten)
    if not all(isinstance(p, str) for p in props) or not all(isinstance(n, str) for v in by_type.values() for n in v):
        return None
    return props, by_type


def _write(path: Path, stamp: str, summary: tuple[frozenset[str], dict[str, tuple[str, ...]]]) -> None:
    props, by_type = summary
    text = json.dumps({"stamp": stamp, "props": sorted(props), "by_type": {t: list(v) for t, v in by_type.items()}})
    # A cache that can't be written is only slower, never wrong.
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
