"""Material packages: finding MaterialX documents in files, folders and zips, extracting zips safely, slicing
the work into shards, and the rerun manifest. No bpy: the library converter and the import command share it.

A *document* is one .mtlx file to convert; its *package* is the zip it came in, or the folder holding a loose
document. Every document has a *key*, a POSIX path starting with its source's name (``downloads/wood/Oak.zip/
Oak.mtlx``): keys order the work, name catalogs, pick shards and index the manifest, so the same inputs give the
same library on any machine.

A zip is read only through ``extract``: every member is checked before one byte is written (no absolute name,
no ``..``, no drive letter, no symlink, no encryption, sizes and count bounded), and the bytes written are counted
against the bounds as they come (the sizes a zip declares can lie).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import stat
import uuid
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from ...mtlx_core.errors import MtlxError

DOCUMENT_SUFFIX = ".mtlx"
CATALOG_MODES = ("folders", "files", "none")
_LICENCE_RE = re.compile(r"^(licen[cs]e|copying)([._-].*)?$", re.IGNORECASE)
_LICENCE_READ = 4096  # bytes of a licence file read: its first line names it
_CHUNK = 1 << 20
_MARKER = ".mtlx_extracted.json"  # beside an extracted package: which zip bytes it holds


class PackageError(MtlxError):
    """A source that can't be used: missing, not a zip, or a zip member that is unsafe or too large."""


@dataclass(frozen=True)
class ZipLimits:
    """Bounds on what one zip may extract (a zip bomb stops at the first bound it crosses)."""

    max_members: int = 20_000
    max_member_bytes: int = 1 << 30  # 1 GiB: the largest texture a material package plausibly holds
    max_total_bytes: int = 4 << 30


@dataclass(frozen=True)
class Document:
    """One MaterialX document to convert."""

    key: str  # POSIX, starts with the source's name; unique in a scan
    path: Path  # the .mtlx on disk, or the zip holding it
    member: str | None = None  # the document's name inside the zip
    package: str = ""  # key of the zip, or of the folder of a loose document

    @property
    def in_zip(self) -> bool:
        return self.member is not None

    def catalog(self, mode: str) -> str | None:
        """The catalog path: the key's folders (a zip counts as a folder, named without .zip), plus with
        "files" the document's own name; None with "none"."""
        if mode == "none":
            return None
        parts = list(PurePosixPath(self.key).parts)
        stem = PurePosixPath(parts.pop()).stem
        parts = [p[:-4] if p.lower().endswith(".zip") else p for p in parts]
        if mode == "files":
            parts.append(stem)
        cleaned = [re.sub(r"[:\\]", "-", p).strip() for p in parts]
        return "/".join(p for p in cleaned if p) or stem


@dataclass
class Scan:
    """What the sources hold: the documents, and the sources that could not be read (key -> message)."""

    documents: list[Document] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)


def find_documents(sources: Sequence[str | os.PathLike]) -> Scan:
    """Every .mtlx in the sources (files, folders searched recursively, zips), sorted by key. A missing source
    or an unreadable or unsafe zip is a failure named by its key; the rest is still scanned."""
    scan = Scan()
    seen: set[str] = set()
    for src in sources:
        path = Path(src)
        if not path.exists():
            scan.failures[path.name or str(path)] = f"{path}: error: no such file or folder"
        elif path.is_dir():
            for found in sorted(p for p in path.rglob("*") if p.is_file()):
                rel = found.relative_to(path).as_posix()
                key = f"{path.resolve().name}/{rel}"
                if found.suffix.lower() == DOCUMENT_SUFFIX:
                    _add(scan, seen, Document(key, found, package=str(PurePosixPath(key).parent)))
                elif found.suffix.lower() == ".zip":
                    _scan_zip(scan, seen, found, key)
        elif path.suffix.lower() == ".zip":
            _scan_zip(scan, seen, path, path.name)
        else:
            _add(scan, seen, Document(path.name, path, package=path.name))
    scan.documents.sort(key=lambda d: d.key)
    return scan


def _add(scan: Scan, seen: set[str], doc: Document) -> None:
    if doc.key in seen:  # two sources of one name: the second is told apart by its position
        doc = Document(f"{doc.key}~{len(seen)}", doc.path, doc.member, doc.package)
    seen.add(doc.key)
    scan.documents.append(doc)


def _scan_zip(scan: Scan, seen: set[str], path: Path, key: str) -> None:
    try:
        members = check_zip(path)
    except PackageError as exc:
        scan.failures[key] = str(exc)
        return
    for info in members:
        if not info.is_dir() and info.filename.lower().endswith(DOCUMENT_SUFFIX):
            _add(scan, seen, Document(f"{key}/{info.filename}", path, info.filename, package=key))


def check_zip(path: str | os.PathLike, limits: ZipLimits = ZipLimits()) -> list[zipfile.ZipInfo]:
    """The members of a zip, every one checked safe to extract; PackageError naming the zip and the member
    otherwise."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.infolist()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError) as exc:
        raise PackageError(f"not a readable zip ({exc})", file=str(path)) from None
    if len(members) > limits.max_members:
        raise PackageError(f"holds {len(members)} members, more than the {limits.max_members} allowed",
                           file=str(path))
    total, names = 0, set()
    for info in members:
        _check_member(path, info, limits)
        name = _member_path(info.filename)
        if name in names:
            raise PackageError(f"member '{info.filename}' appears twice", file=str(path))
        names.add(name)
        total += info.file_size
        if total > limits.max_total_bytes:
            raise PackageError(f"unpacks to more than {limits.max_total_bytes} bytes", file=str(path))
    return members


def _member_path(name: str) -> str:
    """A member's name as a relative POSIX path (Windows zips use backslashes)."""
    return name.replace("\\", "/").rstrip("/")


def _check_member(path: Path, info: zipfile.ZipInfo, limits: ZipLimits) -> None:
    def refuse(why: str) -> PackageError:
        return PackageError(f"member '{info.filename}' {why}; nothing is extracted from this zip", file=str(path))

    name = info.filename.replace("\\", "/")
    parts = PurePosixPath(name).parts
    if not name or name.startswith("/") or re.match(r"^[A-Za-z]:", name) or "\0" in name:
        raise refuse("has an absolute name")
    if ".." in parts:
        raise refuse("names a path outside the zip's folder ('..')")
    if stat.S_ISLNK(info.external_attr >> 16):
        raise refuse("is a symbolic link")
    if info.flag_bits & 0x1:
        raise refuse("is encrypted")
    if info.file_size > limits.max_member_bytes:
        raise refuse(f"unpacks to {info.file_size} bytes, more than the {limits.max_member_bytes} allowed")


def extract(zip_path: str | os.PathLike, dest: str | os.PathLike, limits: ZipLimits = ZipLimits()) -> list[Path]:
    """Extract a zip into `dest` (made if missing) and return the .mtlx documents it held, sorted. Every member
    is checked first (``check_zip``): an unsafe zip writes nothing. Extracting the same zip bytes again into
    the same folder is skipped (a marker file records them)."""
    zip_path, dest = Path(zip_path), Path(dest)
    members = check_zip(zip_path, limits)
    digest = file_digest(zip_path)
    marker = dest / _MARKER
    documents = sorted(dest / _member_path(i.filename) for i in members
                       if not i.is_dir() and i.filename.lower().endswith(DOCUMENT_SUFFIX))
    if _read_json(marker).get("sha256") == digest and all(d.is_file() for d in documents):
        return documents
    if dest.exists():
        shutil.rmtree(dest)  # a different zip was here: what it left must not mix with this one
    dest.mkdir(parents=True)
    root = dest.resolve()
    total = 0
    try:
        with zipfile.ZipFile(zip_path) as zf:
            for info in members:
                target = (root / _member_path(info.filename)).resolve()
                if not target.is_relative_to(root):  # belt and braces over _check_member
                    raise PackageError(f"member '{info.filename}' would be written outside {root}",
                                       file=str(zip_path))
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                total += _copy_member(zf, info, target, zip_path, limits, limits.max_total_bytes - total)
    except (zipfile.BadZipFile, OSError, EOFError, NotImplementedError) as exc:
        shutil.rmtree(dest, ignore_errors=True)
        raise PackageError(f"can't extract ({exc})", file=str(zip_path)) from None
    except PackageError:
        shutil.rmtree(dest, ignore_errors=True)
        raise
    marker.write_text(json.dumps({"zip": str(zip_path.resolve()), "sha256": digest}))
    return documents


def extract_documents(zip_path: str | os.PathLike, dest: str | os.PathLike,
                      limits: ZipLimits = ZipLimits()) -> list[Path]:
    """``extract`` for an import of one package: a zip without a .mtlx document is refused like a bad zip."""
    documents = extract(zip_path, dest, limits)
    if not documents:
        raise PackageError("the zip holds no .mtlx document", file=str(zip_path))
    return documents


def _copy_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, target: Path, zip_path: Path, limits: ZipLimits,
                 budget: int) -> int:
    """Stream one member to disk, stopping as soon as it passes its declared size or a bound."""
    allowed = min(info.file_size, limits.max_member_bytes, budget)
    written = 0
    try:
        with zf.open(info) as src, open(target, "wb") as out:
            while chunk := src.read(_CHUNK):
                written += len(chunk)
                if written > allowed:
                    raise PackageError(f"member '{info.filename}' unpacks to more than it declares or is "
                                       "allowed", file=str(zip_path))
                out.write(chunk)
    except zipfile.BadZipFile as exc:
        raise PackageError(f"member '{info.filename}' is damaged ({exc})", file=str(zip_path)) from None
    return written


def package_folder(doc: Document, files_dir: str | os.PathLike) -> Path:
    """Where a zipped document's package is extracted under `files_dir`: one folder per zip, named after its
    key (so two zips of one name in different folders don't meet)."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", doc.package.removesuffix(".zip").removesuffix(".ZIP"))
    return Path(files_dir) / safe


def local_path(doc: Document, files_dir: str | os.PathLike, limits: ZipLimits = ZipLimits()) -> Path:
    """The document on disk: itself, or (a zip member) its place in the extracted package."""
    if not doc.in_zip:
        return doc.path
    folder = package_folder(doc, files_dir)
    extract(doc.path, folder, limits)
    return folder / _member_path(doc.member)


# -- shards ---------------------------------------------------------------------------------------------------
def parse_shard(text: str) -> tuple[int, int]:
    """``"I/N"`` -> (I, N) with 1 <= I <= N; ValueError otherwise (argparse turns it into a usage error)."""
    match = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text)
    if not match or not 1 <= int(match[1]) <= int(match[2]):
        raise ValueError(f"shard must be I/N with 1 <= I <= N, not '{text}'")
    return int(match[1]), int(match[2])


def shard_of(doc: Document, count: int) -> int:
    """Which shard (1-based) of `count` holds a document: a hash of its package, so a zip is extracted by one
    shard only and adding a package moves no other package."""
    return int(hashlib.sha256(doc.package.encode()).hexdigest()[:12], 16) % count + 1


def select_shard(documents: Iterable[Document], index: int, count: int) -> list[Document]:
    return [d for d in documents if count == 1 or shard_of(d, count) == index]


# -- fingerprints, the manifest, licences ----------------------------------------------------------------------
def file_digest(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def fingerprint(doc: Document, options: dict, digests: dict[Path, str] | None = None) -> str:
    """A hash of the document's source bytes (the whole zip for a zipped one: its textures count) and the
    options that change the result. `digests` caches file hashes across the documents of one zip."""
    digests = digests if digests is not None else {}
    if doc.path not in digests:
        digests[doc.path] = file_digest(doc.path)
    text = json.dumps({"source": digests[doc.path], "member": doc.member, "options": options}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


class Manifest:
    """What a library was built from: per document key its fingerprint and its report entry. Written beside the
    library as JSON; a rerun converts only documents whose fingerprint changed."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        data = _read_json(self.path)
        self.entries: dict[str, dict] = data.get("documents", {}) if isinstance(data, dict) else {}

    def unchanged(self, key: str, fingerprint_: str) -> dict | None:
        """The previous entry of a document whose fingerprint is the same, else None."""
        entry = self.entries.get(key)
        return entry if isinstance(entry, dict) and entry.get("fingerprint") == fingerprint_ else None

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        tmp.write_text(json.dumps({"version": 1, "documents": dict(sorted(self.entries.items()))}, indent=1))
        tmp.replace(self.path)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def find_licence(doc: Document, stop: str | os.PathLike | None = None) -> str:
    """The first line of the licence file of a document's package ("" when none): a LICENSE*, LICENCE* or
    COPYING* file in the document's folder or one above it (inside the zip, or up to `stop` on disk)."""
    if doc.in_zip:
        return _zip_licence(doc)
    folder = doc.path.resolve().parent
    stop_at = Path(stop).resolve() if stop is not None else folder
    while True:
        for candidate in sorted(folder.iterdir()):
            if candidate.is_file() and _LICENCE_RE.match(candidate.name):
                return _first_line(candidate.read_bytes()[:_LICENCE_READ]) or candidate.name
        if folder == stop_at or folder.parent == folder or not folder.is_relative_to(stop_at):
            return ""
        folder = folder.parent


def _zip_licence(doc: Document) -> str:
    try:
        with zipfile.ZipFile(doc.path) as zf:
            names = {_member_path(i.filename): i for i in zf.infolist() if not i.is_dir()}
            folder = PurePosixPath(_member_path(doc.member)).parent
            while True:
                for name in sorted(names):
                    p = PurePosixPath(name)
                    if p.parent == folder and _LICENCE_RE.match(p.name):
                        with zf.open(names[name]) as f:
                            return _first_line(f.read(_LICENCE_READ)) or p.name
                if folder == folder.parent:
                    return ""
                folder = folder.parent
    except (zipfile.BadZipFile, OSError):
        return ""


def _first_line(data: bytes) -> str:
    text = data.decode("utf-8", "replace")
    return next((line.strip()[:200] for line in text.splitlines() if line.strip()), "")


# -- asset catalogs ----------------------------------------------------------------------------------------------
CATALOG_FILE = "blender_assets.cats.txt"
_CATALOG_NAMESPACE = uuid.UUID("6f1d3c52-1a3e-4b7e-9a55-0c8f5e7d2a41")  # ours: catalog ids are uuid5 in it


def catalog_id(path: str) -> str:
    """A catalog's UUID, derived from its path: every run, shard and machine names a catalog alike."""
    return str(uuid.uuid5(_CATALOG_NAMESPACE, path))


def catalog_simple_name(path: str) -> str:
    return path.replace("/", "-")


def write_catalogs(folder: str | os.PathLike, paths: Iterable[str]) -> Path | None:
    """Write Blender's catalog definition file in `folder`: ``VERSION 1`` then ``UUID:path:simple name`` per
    catalog, parents included (Blender shows a tree). The catalogs the file already lists are kept: the folder
    is the asset library, and other files in it may use them. None (nothing written) when there is none."""
    every: set[str] = set(read_catalogs(folder).values())
    for path in paths:
        parts = path.split("/")
        every.update("/".join(parts[:i]) for i in range(1, len(parts) + 1))
    if not every:
        return None
    lines = ["# Blender assets catalog definition file, written by the MaterialX library converter.",
             "VERSION 1", ""]
    lines += [f"{catalog_id(p)}:{p}:{catalog_simple_name(p)}" for p in sorted(every)]
    target = Path(folder) / CATALOG_FILE
    target.write_text("\n".join(lines) + "\n")
    return target


def read_catalogs(folder: str | os.PathLike) -> dict[str, str]:
    """UUID -> path of the catalog file in `folder` (empty when there is none)."""
    try:
        text = (Path(folder) / CATALOG_FILE).read_text()
    except OSError:
        return {}
    found = {}
    for line in text.splitlines():
        parts = line.split(":")
        if len(parts) >= 2 and not line.startswith("#") and not line.startswith("VERSION"):
            found[parts[0]] = parts[1]
    return found
