"""Node definitions: find the MaterialX data libraries, load them once, and match nodes to nodedefs.

Search order (first hit for the standard libraries wins; explicit folders are always loaded as well):
1. explicit search paths (the ``search_paths`` argument, or ``--search-path`` on the CLI);
2. ``MATERIALX_SEARCH_PATH`` (``os.pathsep``-separated);
3. Blender's bundled libraries: ``bpy/lib/materialx/libraries`` of the bpy module, or a Blender install's copy;
4. the ``MaterialX`` Python package's ``libraries/``.
No copy is vendored. Parsed libraries are cached in memory and, keyed by file sizes and mtimes, on disk
(``$XDG_CACHE_HOME/mtlx_core``), so a small document does not pay for parsing the whole standard library.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import pickle
import sys
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from .model import Document, Implementation, Input, Node, NodeDef, NodeGraph, Output
from .read import read_file

# Folders of a standard library root that hold definitions and nodegraph implementations. Code-generator
# folders (genglsl, genosl, …) hold only target implementations and are skipped.
STANDARD_FOLDERS = ("stdlib", "pbrlib", "bxdf", "lights", "nprlib", "cmlib")
_CACHE_VERSION = "7"  # 7: later standard libraries fill in what the first lacks
# Separates a node's outputs from its inputs in a match key; not a name an input can have.
_OUTPUT_MARK = "<output>"


def _module_dir(name: str) -> Path | None:
    """A package's folder without importing it: importing bpy from the core is forbidden."""
    if name in sys.modules and getattr(sys.modules[name], "__file__", None):
        return Path(sys.modules[name].__file__).parent
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin:
        return None
    return Path(spec.origin).parent


def candidate_roots(search_paths: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """Every folder that may hold MaterialX libraries, in search order."""
    roots: list[Path] = [Path(p) for p in search_paths]
    env = os.environ.get("MATERIALX_SEARCH_PATH", "")
    roots += [Path(p) for p in env.split(os.pathsep) if p]
    # The extension's own copy (MaterialX 1.39.5, bundled by addon/build.py beside the package root) comes before
    # Blender's, which differs per release (1.39.2 in 4.5, 1.39.3 in 5.0, 1.39.4 in 5.3).
    roots.append(Path(__file__).resolve().parent.parent / "mtlx_libraries")
    bpy_dir = _module_dir("bpy")
    if bpy_dir is not None:
        roots.append(bpy_dir / "lib" / "materialx" / "libraries")
    exe = Path(sys.executable).resolve().parent
    # A Blender install keeps them next to the binary (Linux/Windows) or under Resources (macOS).
    roots += [exe / "lib" / "materialx" / "libraries", exe.parent / "Resources" / "lib" / "materialx" / "libraries"]
    mx_dir = _module_dir("MaterialX")
    if mx_dir is not None:
        roots.append(mx_dir / "libraries")
    return roots


def _expand_root(root: Path) -> Path:
    """Accept a folder that is a libraries root or contains one."""
    if (root / "stdlib").is_dir():
        return root
    if (root / "libraries" / "stdlib").is_dir():
        return root / "libraries"
    return root


_files_memo: dict[tuple, tuple[tuple[tuple[str, int], ...], list[Path]]] = {}


def library_files(search_paths: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """``_search_library_files``, remembered per process: walking the library folders costs ~65 ms, paid by
    every export. The walk is redone when a folder holding one of the files, or a search path itself, changes
    (a file added, removed or renamed there changes the folder's mtime)."""
    key = (tuple(str(p) for p in search_paths), os.environ.get("MATERIALX_SEARCH_PATH", ""))
    memo = _files_memo.get(key)
    if memo is not None and all(_mtime_ns(d) == m for d, m in memo[0]):
        return list(memo[1])
    files = _search_library_files(search_paths)
    folders = {str(p.parent) for p in files} | {str(Path(p)) for p in search_paths}
    _files_memo[key] = (tuple((d, _mtime_ns(d)) for d in sorted(folders)), files)
    return list(files)


def _mtime_ns(path: str) -> int:
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return -1


def _search_library_files(search_paths: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """The .mtlx files to load: explicit folders whole, then the first standard library found, then the other
    standard libraries found, which only fill in what the first lacks (``Library.add_document`` keeps the first
    definition of a name): Blender 4.5's bundled 1.39.2 has no ``fract``, MaterialX 1.39.5's has."""
    files: list[Path] = []
    standards: list[Path] = []
    explicit = [Path(p) for p in search_paths] + [
        Path(p) for p in os.environ.get("MATERIALX_SEARCH_PATH", "").split(os.pathsep) if p]
    for root in explicit:
        root = _expand_root(root)
        if (root / "stdlib" / "stdlib_defs.mtlx").is_file():
            standards.append(root)
            continue
        if root.is_file() and root.suffix == ".mtlx":
            files.append(root)
        elif root.is_dir():
            files += sorted(p for p in root.rglob("*.mtlx") if not _is_codegen(p, root))
    standards += [r for r in map(_expand_root, candidate_roots(())) if (r / "stdlib" / "stdlib_defs.mtlx").is_file()]
    seen: set[Path] = set()
    for standard in standards:
        if standard.resolve() in seen:
            continue
        seen.add(standard.resolve())
        for folder in STANDARD_FOLDERS:
            files += sorted(p for p in (standard / folder).rglob("*.mtlx") if not _is_codegen(p, standard))
    return files


def _is_codegen(path: Path, root: Path) -> bool:
    return any(part.startswith("gen") for part in path.relative_to(root).parts[:-1])


class Library:
    """Node definitions and their nodegraph implementations, indexed for matching."""

    def __init__(self, documents: Iterable[Document] = ()):
        self.documents: list[Document] = []
        self.nodedefs: dict[str, NodeDef] = {}
        self._by_category: dict[str, list[NodeDef]] = {}
        self._graphs: dict[str, NodeGraph] = {}
        # graph name -> nodedef names, the reverse of _graphs (names, not ids: the library is pickled)
        self._graph_nodedefs: dict[str, list[str]] = {}
        self._match_cache: dict[tuple, NodeDef | None] = {}
        self._namespaced = False  # does any nodedef category carry a namespace prefix?
        for doc in documents:
            self.add_document(doc)

    def add_document(self, doc: Document, override: bool = False) -> None:
        """Index a document's nodedefs and functional graphs (and those of what it includes)."""
        self._match_cache = {}
        for d in doc.all_documents():
            self.documents.append(d)
            for el in d.children:
                if isinstance(el, NodeDef):
                    if override or el.name not in self.nodedefs:
                        self.nodedefs[el.name] = el
                        self._namespaced = self._namespaced or ":" in el.qualified_node
                        self._by_category.setdefault(el.qualified_node, []).append(el)
                        if override:
                            self._by_category[el.qualified_node].sort(key=lambda n: n is not el)
                elif isinstance(el, NodeGraph) and el.nodedef_name:
                    if override or el.nodedef_name not in self._graphs:
                        self._graphs[el.nodedef_name] = el
                elif isinstance(el, Implementation) and el.get("nodegraph") and el.get("nodedef"):
                    graph = d.child(el.get("nodegraph") or "")
                    if isinstance(graph, NodeGraph) and (override or el.get("nodedef") not in self._graphs):
                        self._graphs[el.get("nodedef") or ""] = graph
                        self._graph_nodedefs.setdefault(graph.name, []).append(el.get("nodedef") or "")

    def with_document(self, doc: Document) -> Library:
        """A view that adds a document's own definitions, which win over the library's."""
        view = Library()
        view.documents = list(self.documents)
        view.nodedefs = dict(self.nodedefs)
        view._by_category = {k: list(v) for k, v in self._by_category.items()}
        view._graphs = dict(self._graphs)
        view._graph_nodedefs = {k: list(v) for k, v in self._graph_nodedefs.items()}
        view._match_cache = {}
        view._namespaced = self._namespaced
        view.add_document(doc, override=True)
        return view

    def categories(self) -> list[str]:
        return sorted(self._by_category)

    def nodedefs_for(self, category: str) -> list[NodeDef]:
        return self._by_category.get(category, [])

    def implementation_graph(self, nodedef: NodeDef) -> NodeGraph | None:
        """The functional nodegraph that implements a nodedef, if it has one."""
        return self._graphs.get(nodedef.name)

    def category_of(self, node: Node) -> str:
        """The category to look up: a namespace inherited from an enclosing graph qualifies the tag."""
        # Walking up for a namespace costs the nesting depth; skip it when no definition is namespaced.
        if ":" in node.tag or not self._namespaced:
            return node.tag
        ns = node.inherited("namespace")
        if ns and f"{ns}:{node.tag}" in self._by_category:
            return f"{ns}:{node.tag}"
        return node.tag

    def match(self, node: Node) -> NodeDef | None:
        """The nodedef of a node, as MaterialX picks it: explicit ``nodedef=``, else category, output type and
        input types must fit; the default version is preferred."""
        # Nodes of one signature always match the same nodedef; large documents repeat a few signatures.
        attrs = node.attrs
        signature: list[str | None] = [self.category_of(node), attrs.get("type"), attrs.get("version"),
                                       attrs.get("nodedef")]
        for c in node.children:
            if isinstance(c, Input):
                signature += (c.attrs.get("name"), c.attrs.get("type"))
            elif isinstance(c, Output):
                signature += (_OUTPUT_MARK, c.attrs.get("name"))
        key = tuple(signature)
        try:
            return self._match_cache[key]
        except KeyError:
            found = self._match_cache[key] = self._match_uncached(node)
            return found

    def _match_uncached(self, node: Node) -> NodeDef | None:
        explicit = node.get("nodedef")
        if explicit:
            return self.nodedefs.get(explicit)
        candidates = [nd for nd in self._by_category.get(self.category_of(node), []) if self._fits(node, nd)]
        if not candidates:
            return None
        version = node.get("version")
        if version:
            for nd in candidates:
                if nd.get("version") == version:
                    return nd
        for nd in candidates:
            if nd.get("isdefaultversion") == "true":
                return nd
        return candidates[0]

    def _fits(self, node: Node, nd: NodeDef) -> bool:
        outputs = self.nodedef_outputs(nd)
        node_type = node.type
        if node_type == "multioutput" or (not node_type and len(outputs) > 1):
            if len(outputs) < 2:
                return False
        elif not outputs or (node_type and outputs[0].type != node_type):
            return False
        for inp in node.inputs():
            nd_input = self.nodedef_input(nd, inp.name)
            if nd_input is None or (inp.type and nd_input.type != inp.type):
                return False
        return True

    def nodedef_input(self, nd: NodeDef, name: str) -> Input | None:
        """An input of a nodedef, looked up through its ``inherit=`` chain (versioned definitions use it)."""
        found = self._inherited_port(nd, name, NodeDef.input)
        return found if isinstance(found, Input) else None

    def nodedef_output(self, nd: NodeDef, name: str) -> Output | None:
        """An output of a nodedef, looked up through its ``inherit=`` chain."""
        found = self._inherited_port(nd, name, NodeDef.output_port)
        return found if isinstance(found, Output) else None

    def inherit_chain(self, nd: NodeDef) -> Iterator[NodeDef]:
        """A nodedef, then the nodedefs it ``inherit``s from, nearest first (a loop in the chain ends it)."""
        seen: set[str] = set()
        current: NodeDef | None = nd
        while current is not None and current.name not in seen:
            yield current
            seen.add(current.name)
            current = self.nodedefs.get(current.get("inherit") or "")

    def nodedef_outputs(self, nd: NodeDef) -> list[Output]:
        """A nodedef's outputs; a derived version that declares none has its base's (``inherit=``)."""
        return next((outs for d in self.inherit_chain(nd) if (outs := d.outputs())), [])

    def _inherited_port(self, nd: NodeDef, name: str, getter) -> Input | Output | None:
        return next((found for d in self.inherit_chain(nd) if (found := getter(d, name)) is not None), None)

    def nodedef_for_graph(self, graph: NodeGraph) -> NodeDef | None:
        """The nodedef a functional graph implements, whether it says ``nodedef=`` or an ``<implementation
        nodegraph=...>`` element links them (as bxdf/standard_surface.mtlx does)."""
        if graph.nodedef_name:
            return self.nodedefs.get(graph.nodedef_name)
        linked = [self.nodedefs[n] for n in self._graph_nodedefs.get(graph.name, ()) if n in self.nodedefs]
        # Versions of one node may share a graph (standard_surface 1.0.0 and 1.0.1); the most derived nodedef
        # declares every input the graph can use.
        return max(linked, key=self._inherit_depth, default=None)

    def _inherit_depth(self, nd: NodeDef) -> int:
        return sum(1 for _ in self.inherit_chain(nd)) - 1


_memory_cache: dict[tuple, Library] = {}


def load_library(search_paths: Sequence[str | os.PathLike] = (), use_disk_cache: bool = True) -> Library:
    """Load (or fetch from cache) the definitions found on the search path."""
    files = library_files(search_paths)
    stamp = tuple((str(p), (st := p.stat()).st_size, st.st_mtime_ns) for p in files)
    if stamp in _memory_cache:
        return _memory_cache[stamp]
    lib = _load_from_disk_cache(stamp) if use_disk_cache else None
    if lib is None:
        lib = Library(read_file(p) for p in files)
        if use_disk_cache:
            _store_disk_cache(stamp, lib)
    _memory_cache[stamp] = lib
    return lib


def _cache_path(stamp: tuple) -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mtlx_core"
    digest = hashlib.sha256(repr((_CACHE_VERSION, __name__, sys.version_info[:2], stamp)).encode()).hexdigest()[:24]
    return base / f"library-{digest}.pickle"


def _load_from_disk_cache(stamp: tuple) -> Library | None:
    path = _cache_path(stamp)
    try:
        with path.open("rb") as fh:
            lib = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError):
        return None
    return lib if isinstance(lib, Library) else None


def _store_disk_cache(stamp: tuple, lib: Library) -> None:
    path = _cache_path(stamp)
    # A cache that can't be written is only slower, never wrong.
    with contextlib.suppress(OSError, pickle.PicklingError, RecursionError):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with tmp.open("wb") as fh:
            pickle.dump(lib, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
