"""Material libraries: many MaterialX documents (files, folders, zips) become one .blend of assets.

``convert(sources, output, options, progress)`` finds the documents (packages.py), keeps the slice ``--shard``
asks for, skips every document whose source bytes and options are unchanged since the last run (the manifest
beside the library), converts the rest (library_assets.convert_document) here and in ``jobs - 1`` worker
processes, each its own bpy writing a part .blend, then merges: every document's materials, top-level groups and
source record go into a fresh file, named in key order, saved as the library with Blender's catalog file beside
it. Each document built as if alone and named in key order is what makes one run, N workers, and N shards joined
with ``merge`` give the same library. One bad document never stops the batch: its entry carries the error.

Beside ``LIB.blend``: ``LIB.manifest.json`` (per document: fingerprint and report entry), ``blender_assets.cats.txt``
and ``LIB_files/`` (extracted packages, whose textures the library reads unless images are packed, and previews).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .library_assets import COLLECTIONS, PARK, Session, dedupe_shared, new_entry, safe_convert
from .packages import (
    Document,
    Manifest,
    PackageError,
    find_documents,
    find_licence,
    fingerprint,
    local_path,
    select_shard,
    shard_of,
    write_catalogs,
)

FORMAT_VERSION = 1  # bump when a converted document would differ: every fingerprint changes, reruns reconvert
_MARK = "MTLXLIB "  # a worker's result lines on stdout start with this (Blender prints its own lines there too)
_READY = "ready"  # a worker's first line of ours: it has loaded and takes tasks
_DONE = "done"  # its last: its part .blend is written
_CLI = Path(__file__).resolve().parents[1] / "cli.py"
_BOOT = ("import importlib, runpy, sys; runpy.run_path({cli!r})['load_package'](); "
         "sys.exit(importlib.import_module('mtlx_bridge.addon.tools.library').worker_main(sys.argv[-1]))")

Progress = Callable[[int, int, dict], None]  # (documents done, documents to do, the entry just finished)


@dataclass(frozen=True)
class LibraryOptions:
    jobs: int = 1
    previews: bool = False
    catalogs: str = "folders"  # packages.CATALOG_MODES
    pack_images: bool = False
    shard: tuple[int, int] = (1, 1)
    search_paths: tuple[str, ...] = ()
    preview_size: int = 64
    preview_samples: int = 4

    def conversion(self) -> dict[str, Any]:
        """The options a converted document depends on (fingerprinted, handed to the workers)."""
        import bpy

        return {"format": FORMAT_VERSION, "blender": list(bpy.app.version[:3]), "previews": self.previews,
                "catalogs": self.catalogs, "pack_images": self.pack_images, "search_paths": list(self.search_paths),
                "preview_size": self.preview_size, "preview_samples": self.preview_samples}


@dataclass
class LibraryReport:
    """What a library run did. ``documents`` holds one JSON-ready entry per document, in key order: key,
    source, materials, groups, warnings, unsupported, approximate, seconds, error ("" when clean), catalog,
    licence, tags, previews (asset name -> PNG) and skipped (unchanged since the last run)."""

    output: str
    documents: list[dict[str, Any]] = field(default_factory=list)
    converted: int = 0
    skipped: int = 0
    written: bool = False  # whether the library file was (re)written
    merge_seconds: float = 0.0
    seconds: float = 0.0

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [d for d in self.documents if d.get("error")]

    @property
    def ok(self) -> bool:
        return not self.failed

    def summary(self) -> str:
        assets = sum(len(d.get("materials", [])) + len(d.get("groups", [])) for d in self.documents)
        return (f"{len(self.documents)} documents: {self.converted} converted, {self.skipped} unchanged, "
                f"{len(self.failed)} failed; {assets} assets in {self.output} ({self.seconds:.1f} s)")

    def as_dict(self) -> dict[str, Any]:
        return {"output": self.output, "converted": self.converted, "skipped": self.skipped,
                "failed": len(self.failed), "written": self.written, "seconds": round(self.seconds, 3),
                "merge_seconds": round(self.merge_seconds, 3), "documents": self.documents}


def manifest_path(library: str | Path) -> Path:
    library = Path(library)
    return library.with_name(f"{library.stem}.manifest.json")


def files_folder(library: str | Path) -> Path:
    library = Path(library)
    return library.with_name(f"{library.stem}_files")


def _source(doc: Document) -> str:
    return f"{doc.path}:{doc.member}" if doc.in_zip else str(doc.path)


def _slug(key: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", Path(key).stem)[:40]
    return f"{stem}-{hashlib.sha256(key.encode()).hexdigest()[:10]}"


def convert(sources: Sequence[str | Path], output: str | Path, options: LibraryOptions = LibraryOptions(),
            progress: Progress | None = None) -> LibraryReport:
    """Convert the documents of `sources` into the asset library `output` (see the module docstring)."""
    start = time.perf_counter()
    output = Path(output).resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    files_dir, parts_dir = files_folder(output), files_folder(output) / "parts"
    previous = Manifest(manifest_path(output))
    if not output.is_file():  # a manifest without its library: nothing of it can be reused
        previous.entries = {}
    scan = find_documents(sources)
    index, count = options.shard
    documents = select_shard(scan.documents, index, count)
    report = LibraryReport(str(output))
    entries: dict[str, dict] = {}
    fingerprints: dict[str, str] = {}
    for key, message in scan.failures.items():
        if count == 1 or shard_of(Document(key, Path(key), package=key), count) == index:
            entries[key] = new_entry(key, key, message)
    conversion, digests, todo = options.conversion(), {}, []
    for doc in documents:
        try:
            fingerprints[doc.key] = fingerprint(doc, conversion, digests)
        except OSError as exc:
            entries[doc.key] = new_entry(doc.key, _source(doc), f"{_source(doc)}: error: {exc}")
            continue
        earlier = previous.unchanged(doc.key, fingerprints[doc.key])
        if earlier is not None and isinstance(earlier.get("entry"), dict):
            entries[doc.key] = {**earlier["entry"], "skipped": True}
        else:
            todo.append(doc)
    # The workers start now: they load Blender while the packages are extracted here.
    pool = _Pool(conversion, min(options.jobs, len(todo)), parts_dir) if todo else None
    tasks = []
    for doc in todo:
        try:
            path = local_path(doc, files_dir)
        except PackageError as exc:
            entries[doc.key] = new_entry(doc.key, _source(doc), str(exc))
            continue
        tasks.append({"key": doc.key, "path": str(path), "source": _source(doc),
                      "catalog": doc.catalog(options.catalogs), "slug": _slug(doc.key),
                      "previews_dir": str(files_dir / "previews"),
                      "licence": find_licence(doc, stop=None if doc.in_zip else _root_of(doc, sources))})
    for entry in pool.run(tasks, progress) if pool is not None else []:
        if not entry.get("error") and entry.get("blocks") and not Path(entry.get("part", "")).is_file():
            entry = {**new_entry(entry["key"], entry["source"]), "error": f"{entry['source']}: error: converted, "
                     "but the worker stopped before writing it out"}
        entries[entry["key"]] = {**entry, "skipped": False}
    report.converted = len(tasks)
    report.skipped = sum(1 for e in entries.values() if e.get("skipped"))
    if tasks or set(entries) != set(previous.entries) or not output.is_file():
        items = [(key, output if e.get("skipped") else Path(e["part"]), e) for key, e in sorted(entries.items())
                 if not e.get("error") and e.get("blocks")]
        merge_start = time.perf_counter()
        renamed = merge_into(output, items)
        report.merge_seconds = time.perf_counter() - merge_start
        for key, names in renamed.items():
            entries[key].update(names)
        write_catalogs(output.parent, [e["catalog"] for e in entries.values() if e.get("catalog")
                                       and not e.get("error")])
        report.written = True
    manifest = Manifest(manifest_path(output))
    # A source that could not be scanned has no fingerprint: it is listed (merge reports it) and tried again.
    manifest.entries = {key: {"fingerprint": fingerprints.get(key, ""),
                              "entry": _public(entries[key])}
                        for key in sorted(entries)}
    manifest.save()
    if pool is not None:
        pool.close()
    shutil.rmtree(parts_dir, ignore_errors=True)
    report.documents = [{**_public(entries[k]), "skipped": bool(entries[k].get("skipped"))}
                        for k in sorted(entries)]
    report.seconds = time.perf_counter() - start
    return report


def _public(entry: dict) -> dict:
    """An entry without what only this run needs (where its part was, whether it was skipped)."""
    return {k: v for k, v in entry.items() if k not in ("part", "skipped")}


def _root_of(doc: Document, sources: Sequence[str | Path]) -> Path | None:
    """The source folder a loose document was found in (licence files are looked for up to it)."""
    for src in sources:
        folder = Path(src).resolve()
        if folder.is_dir() and doc.path.resolve().is_relative_to(folder):
            return folder
    return None


class _Pool:
    """The conversion: here, and with more than one job also in jobs - 1 worker processes (started at once, so
    they load while the caller prepares the tasks), every one taking the next task when it is free, so a worker
    still starting up holds nothing back."""

    def __init__(self, conversion: dict, jobs: int, parts_dir: Path):
        self.conversion, self.parts_dir = conversion, parts_dir
        self.todo: queue.Queue = queue.Queue()
        self.results: queue.Queue = queue.Queue()
        self.go = threading.Event()  # set once every task is queued
        parts_dir.mkdir(parents=True, exist_ok=True)
        self.workers = []
        for i in range(jobs - 1):
            options_file = parts_dir / f"worker-{i}.json"
            options_file.write_text(json.dumps({"conversion": conversion, "parts": str(parts_dir),
                                                "prefix": f"w{i}"}))
            worker = _Worker(options_file, self.todo, self.results, self.go)
            worker.start()
            self.workers.append(worker)

    def run(self, tasks: list[dict], progress: Progress | None) -> list[dict]:
        """Convert the tasks; their entries, in the order they finished. Every part is written on return."""
        import bpy

        done: list[dict] = []

        def finished(entry: dict) -> None:
            done.append(entry)
            if progress is not None:
                progress(len(done), len(tasks), entry)

        for task in tasks:
            self.todo.put(task)
        self.go.set()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        session = Session(self.parts_dir, "main")
        while True:
            while not self.results.empty():
                finished(self.results.get())
            try:
                task = self.todo.get_nowait()
            except queue.Empty:
                break
            finished(safe_convert(task, self.conversion, session))
        session.flush()
        for worker in self.workers:
            worker.stop_if_idle()
        while any(w.is_alive() for w in self.workers) or not self.results.empty():
            try:
                finished(self.results.get(timeout=0.1))
            except queue.Empty:
                continue
        return done

    def close(self) -> None:
        """Wait for the worker processes to end (they have written their parts and are exiting)."""
        self.go.set()
        for worker in self.workers:
            worker.stop_if_idle()
            worker.proc.wait()


def worker_command(options_file: str) -> list[str]:
    """The command of one worker: this Python with the bpy module, or inside Blender a background Blender."""
    import bpy

    boot = _BOOT.format(cli=str(_CLI))
    if bpy.app.binary_path:  # inside Blender (the bpy module has no binary)
        return [bpy.app.binary_path, "--background", "--factory-startup", "--python-expr", boot, "--", options_file]
    return [sys.executable, "-c", boot, options_file]


class _Worker(threading.Thread):
    """One worker process and the thread feeding it: once the worker says it is ready, it gets a task (a JSON
    line on its stdin) whenever it has answered the last one, until none is left; then it writes its part and
    says done. A worker that dies fails the task it held; the others carry on with the rest."""

    def __init__(self, options_file: Path, todo: queue.Queue, results: queue.Queue, go: threading.Event):
        super().__init__(daemon=True)
        self.go = go
        self.log_path = options_file.with_suffix(".log")
        self.todo, self.results = todo, results
        self.busy = False  # holds (or held) a task: the main thread then waits for it to finish
        self.lock, self.stopping = threading.Lock(), False
        with open(self.log_path, "w") as log:
            self.proc = subprocess.Popen(worker_command(str(options_file)), stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, stderr=log, text=True, errors="replace")

    def run(self) -> None:
        try:
            if _read_answer(self.proc) != _READY:
                return
            self.go.wait()
            while True:
                with self.lock:  # taking a task and saying so are one step for stop_if_idle
                    if self.stopping:
                        return
                    try:
                        task = self.todo.get_nowait()
                    except queue.Empty:
                        return
                    self.busy = True
                entry = _ask(self.proc, task)
                if entry is None:
                    self.results.put(new_entry(task["key"], task["source"], self._died(task)))
                    return
                self.results.put(entry)
        finally:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()  # no more tasks: the worker writes its part, says done and ends
            if self.busy:
                _read_answer(self.proc)  # "done" (None if it died): its part is written, its exit not waited for

    def _died(self, task: dict) -> str:
        self.proc.wait()
        tail = self.log_path.read_text(errors="replace").strip().splitlines()[-3:]
        return (f"{task['source']}: error: the worker converting it stopped (exit code {self.proc.returncode}): "
                f"{' | '.join(tail) or 'no message'}")

    def stop_if_idle(self) -> None:
        """Called when nothing is left to do: a worker that never got a task (still starting) is ended now
        rather than waited for."""
        with self.lock:
            self.stopping = True
            if not self.busy and self.proc.poll() is None:
                self.proc.terminate()


def _read_answer(proc: subprocess.Popen) -> str | None:
    """The next line of ours a worker prints (Blender prints lines of its own too); None when it stopped."""
    for line in proc.stdout:
        if line.startswith(_MARK):
            return line[len(_MARK):].rstrip("\n")
    return None


def _ask(proc: subprocess.Popen, task: dict) -> dict | None:
    """Send one task to a worker and read its answer (None when the worker stopped)."""
    try:
        proc.stdin.write(json.dumps(task) + "\n")
        proc.stdin.flush()
    except OSError:
        return None
    answer = _read_answer(proc)
    try:
        return json.loads(answer) if answer and answer not in (_READY, _DONE) else None
    except ValueError:
        return None


def worker_main(options_file: str) -> int:
    """A worker process: convert each task read from stdin (one JSON line each), answering one line each; at
    the end of its input, write its part .blend."""
    import bpy

    options = json.loads(Path(options_file).read_text())
    bpy.ops.wm.read_factory_settings(use_empty=True)
    session = Session(options["parts"], options["prefix"])
    print(_MARK + _READY, flush=True)
    for line in sys.stdin:
        if line.strip():
            entry = safe_convert(json.loads(line), options["conversion"], session)
            print(_MARK + json.dumps(entry), flush=True)
    session.flush()
    print(_MARK + _DONE, flush=True)
    return 0


def merge_into(output: Path, items: list[tuple[str, Path, dict]]) -> dict[str, dict]:
    """A fresh file holding every item's datablocks (key, the file they are in, the entry listing them, see
    library_assets.Session), named in key order, saved as `output` (texture paths relative to it). Returns key
    -> the names they have there. Each file is read once; every datablock is first given a name nothing can
    hold, then its own, in key order: a name already taken gets Blender's suffix, exactly as if the documents
    had been appended one by one in that order."""
    import bpy

    from ..context import SOURCE_KEY

    bpy.ops.wm.read_factory_settings(use_empty=True)
    by_file: dict[Path, list[tuple[str, dict]]] = {}
    for key, path, entry in items:
        by_file.setdefault(path, []).append((key, entry))
    placed: dict[str, list[tuple[list, Any]]] = {}
    shared: dict[tuple, Any] = {}  # one copy of each shared definition group for the whole library
    serial = 0
    for path, members in by_file.items():
        before = {c: {b.as_pointer() for b in getattr(bpy.data, c)} for c in COLLECTIONS}
        with bpy.data.libraries.load(str(path), link=False) as (src, dst):
            for collection in ("materials", "node_groups", "texts"):
                available = set(getattr(src, collection))
                setattr(dst, collection, [b[2] for _, e in members for b in e["blocks"]
                                          if b[0] == collection and b[3] and b[2] in available])
        added = [(c, b, b.as_pointer()) for c in COLLECTIONS for b in getattr(bpy.data, c)
                 if b.as_pointer() not in before[c]]
        removed = dedupe_shared([b for c, b, _ in added if c == "node_groups"], shared)
        new: dict[str, dict[str, Any]] = {c: {} for c in COLLECTIONS}
        for collection, block, pointer in added:
            if pointer not in removed:
                new[collection][block.name] = block
        for key, entry in members:
            placed[key] = []
            for record in entry["blocks"]:
                block = new[record[0]].get(record[2])
                if block is not None:
                    serial += 1
                    block.name = f"{PARK}merge{serial}"
                    placed[key].append((record, block))
    names: dict[str, dict] = {}
    for key, _, _ in items:
        blocks = placed.get(key, [])
        for record, block in blocks:
            block.name = record[1]
        text = next((b for r, b in blocks if r[3] == "text"), None)
        if text is not None:
            text.use_fake_user = True  # nothing uses a text datablock: without this the save drops it
        for record, block in blocks:
            if record[3] == "asset":
                block.use_fake_user = True
                if text is not None:
                    block[SOURCE_KEY] = text.name  # the record's name may have changed
        names[key] = {"materials": [b.name for r, b in blocks if r[0] == "materials" and r[3] == "asset"],
                      "groups": [b.name for r, b in blocks if r[0] == "node_groups" and r[3] == "asset"],
                      "text": text.name if text is not None else "",
                      "blocks": [[r[0], r[1], b.name, r[3]] for r, b in blocks]}
    for library in list(bpy.data.libraries):  # appended, not linked: the file needs no library reference
        bpy.data.libraries.remove(library)
    bpy.ops.wm.save_as_mainfile(filepath=str(output), check_existing=False, relative_remap=True)
    return names


def merge(parts: Sequence[str | Path], output: str | Path) -> LibraryReport:
    """Join libraries written by ``convert`` (the shards of one run, say) into `output`: every document of every
    part, appended in key order (so the shards of a run join into what the unsharded run writes), the catalogs
    and a manifest for the whole. A document in two parts is taken from the first."""
    start = time.perf_counter()
    output = Path(output).resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    found: dict[str, tuple[Path, dict]] = {}
    for part in parts:
        part = Path(part).resolve()
        if not part.is_file():
            raise PackageError("no such library file", file=str(part))
        manifest = Manifest(manifest_path(part))
        if not manifest.entries:
            raise PackageError(f"no manifest beside it ({manifest.path.name}): merge joins libraries written by "
                               "the library command", file=str(part))
        for key, record in manifest.entries.items():
            found.setdefault(key, (part, record))
    items = [(key, part, record["entry"]) for key, (part, record) in sorted(found.items())
             if not record["entry"].get("error") and record["entry"].get("blocks")]
    renamed = merge_into(output, items)
    combined = Manifest(manifest_path(output))
    combined.entries = {key: {**record, "entry": {**record["entry"], **renamed.get(key, {})}}
                        for key, (_, record) in sorted(found.items())}
    combined.save()
    write_catalogs(output.parent, [r["entry"]["catalog"] for _, r in found.values()
                                   if r["entry"].get("catalog") and not r["entry"].get("error")])
    report = LibraryReport(str(output), documents=[r["entry"] for _, r in sorted(found.values(),
                                                                                  key=lambda v: v[1]["entry"]["key"])])
    report.written, report.seconds = True, time.perf_counter() - start
    return report
