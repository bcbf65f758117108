"""addon/tools/packages.py without Blender: finding documents, safe zip extraction, shards, fingerprints, the
manifest, licences and the catalog file."""

from __future__ import annotations

import runpy
import stat
import uuid
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
runpy.run_path(str(ROOT / "addon" / "cli.py"))["load_package"]()  # the loader addon/cli.py uses itself

from mtlx_bridge.addon.tools import packages  # noqa: E402
from mtlx_bridge.mtlx_core.errors import MtlxError  # noqa: E402

DOC = '<?xml version="1.0"?>\n<materialx version="1.39"/>\n'


def _zip(path: Path, members: dict[str, bytes | str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def _tree(root: Path) -> Path:
    """downloads/ with a loose document, a folder of two, and a zip holding a document, a texture, a licence."""
    (root / "wood").mkdir(parents=True)
    (root / "loose.mtlx").write_text(DOC)
    (root / "wood" / "oak.mtlx").write_text(DOC)
    (root / "wood" / "ash.MTLX").write_text(DOC)
    (root / "wood" / "notes.txt").write_text("not a document")
    _zip(root / "metal" / "Steel.zip", {"Steel/Steel.mtlx": DOC, "Steel/tex.png": b"png", "LICENSE": "CC0 1.0\n"})
    return root


def test_find_documents_walks_folders_and_zips_in_key_order(tmp_path):
    root = _tree(tmp_path / "downloads")
    scan = packages.find_documents([root])
    assert [d.key for d in scan.documents] == ["downloads/loose.mtlx", "downloads/metal/Steel.zip/Steel/Steel.mtlx",
                                              "downloads/wood/ash.MTLX", "downloads/wood/oak.mtlx"]
    assert not scan.failures
    steel = scan.documents[1]
    assert steel.in_zip and steel.member == "Steel/Steel.mtlx" and steel.package == "downloads/metal/Steel.zip"
    assert steel.catalog("folders") == "downloads/metal/Steel/Steel"
    assert steel.catalog("files") == "downloads/metal/Steel/Steel/Steel"
    assert steel.catalog("none") is None
    assert scan.documents[3].catalog("folders") == "downloads/wood"


def test_find_documents_takes_single_files_and_zips_and_names_what_is_missing(tmp_path):
    doc = tmp_path / "one.mtlx"
    doc.write_text(DOC)
    pkg = _zip(tmp_path / "pkg.zip", {"a.mtlx": DOC})
    scan = packages.find_documents([doc, pkg, tmp_path / "gone"])
    assert [d.key for d in scan.documents] == ["one.mtlx", "pkg.zip/a.mtlx"]
    assert "no such file or folder" in scan.failures["gone"]


@pytest.mark.parametrize("name, why", [
    ("../escape.txt", "outside the zip's folder"),
    ("a/../../escape.txt", "outside the zip's folder"),
    ("/etc/passwd", "absolute name"),
    ("C:/Windows/x.txt", "absolute name"),
    ("..\\escape.txt", "outside the zip's folder"),
])
def test_unsafe_member_names_are_refused_and_nothing_is_written(tmp_path, name, why):
    bad = _zip(tmp_path / "evil.zip", {"ok.mtlx": DOC, name: "x"})
    dest = tmp_path / "out"
    with pytest.raises(packages.PackageError) as err:
        packages.extract(bad, dest)
    assert isinstance(err.value, MtlxError)
    text = str(err.value)
    assert str(bad) in text and name in text and why in text
    assert not dest.exists() and not (tmp_path / "escape.txt").exists()
    scan = packages.find_documents([bad])
    assert not scan.documents and why in scan.failures["evil.zip"]


def test_a_symlink_member_is_refused(tmp_path):
    path = tmp_path / "link.zip"
    with zipfile.ZipFile(path, "w") as zf:
        info = zipfile.ZipInfo("tex.png")
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc/passwd")
        zf.writestr("a.mtlx", DOC)
    with pytest.raises(packages.PackageError, match="symbolic link"):
        packages.extract(path, tmp_path / "out")


def test_a_broken_zip_is_a_clear_error(tmp_path):
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"PK\x03\x04 this is not a zip")
    with pytest.raises(packages.PackageError, match="not a readable zip") as err:
        packages.extract(bad, tmp_path / "out")
    assert str(err.value).startswith(f"{bad}: error:")


def test_sizes_and_count_are_bounded(tmp_path):
    big = _zip(tmp_path / "big.zip", {"a.mtlx": DOC, "tex.png": b"\0" * 5000})
    with pytest.raises(packages.PackageError, match=r"'tex\.png' unpacks to 5000 bytes"):
        packages.extract(big, tmp_path / "o1", packages.ZipLimits(max_member_bytes=4000))
    with pytest.raises(packages.PackageError, match="unpacks to more than 3000 bytes"):
        packages.extract(big, tmp_path / "o2", packages.ZipLimits(max_total_bytes=3000))
    with pytest.raises(packages.PackageError, match="holds 2 members, more than the 1 allowed"):
        packages.extract(big, tmp_path / "o3", packages.ZipLimits(max_members=1))
    assert not any((tmp_path / o).exists() for o in ("o1", "o2", "o3"))


def test_a_member_that_lies_about_its_size_is_refused_and_nothing_is_left(tmp_path):
    path = _zip(tmp_path / "liar.zip", {"a.mtlx": DOC, "tex.png": b"\1" * 10_000})
    # Declare 100 bytes for tex.png in the central directory (a bomb declares small sizes): 10,000 are there.
    data = bytearray(path.read_bytes())
    central = data.rfind(b"PK\x01\x02")  # tex.png's central directory record is the last one
    data[central + 24:central + 28] = (100).to_bytes(4, "little")
    path.write_bytes(bytes(data))
    assert [i.file_size for i in packages.check_zip(path)] == [len(DOC), 100]  # it passes the declared checks
    with pytest.raises(packages.PackageError, match=r"member 'tex\.png'") as err:
        packages.extract(path, tmp_path / "out")
    assert str(path) in str(err.value)
    assert not (tmp_path / "out").exists()


def test_extract_returns_the_documents_and_a_second_extract_reuses_them(tmp_path):
    pkg = _zip(tmp_path / "p.zip", {"x/b.mtlx": DOC, "a.mtlx": DOC, "x/tex.png": b"png"})
    dest = tmp_path / "out"
    docs = packages.extract(pkg, dest)
    assert docs == [dest / "a.mtlx", dest / "x" / "b.mtlx"]
    assert (dest / "x" / "tex.png").read_bytes() == b"png"
    stamp = (dest / "a.mtlx").stat().st_mtime_ns
    assert packages.extract(pkg, dest) == docs
    assert (dest / "a.mtlx").stat().st_mtime_ns == stamp  # not written again
    _zip(pkg, {"c.mtlx": DOC})  # a different zip in the same place replaces what the first left
    assert packages.extract(pkg, dest) == [dest / "c.mtlx"] and not (dest / "a.mtlx").exists()


def test_a_package_to_import_must_hold_a_document(tmp_path):
    pkg = _zip(tmp_path / "textures_only.zip", {"tex.png": b"png"})
    with pytest.raises(packages.PackageError, match=r"holds no \.mtlx document") as info:
        packages.extract_documents(pkg, tmp_path / "out")
    assert "textures_only.zip" in str(info.value)
    assert packages.extract_documents(_zip(tmp_path / "p.zip", {"a.mtlx": DOC}), tmp_path / "o2") == [
        tmp_path / "o2" / "a.mtlx"]


def test_shards_partition_by_package_deterministically(tmp_path):
    root = tmp_path / "lib"
    for i in range(12):
        _zip(root / f"p{i:02d}.zip", {"a.mtlx": DOC, "b.mtlx": DOC})
    docs = packages.find_documents([root]).documents
    parts = [packages.select_shard(docs, i, 3) for i in (1, 2, 3)]
    assert sorted(d.key for p in parts for d in p) == [d.key for d in docs]  # every document exactly once
    assert all(parts)  # 12 packages over 3 shards: none empty
    for part in parts:  # the two documents of a zip stay in one shard
        packages_in = {d.package for d in part}
        assert all(d.package in packages_in for d in docs if d.package in packages_in) and len(part) % 2 == 0
    assert packages.select_shard(docs, 1, 1) == docs
    assert [d.key for d in packages.select_shard(packages.find_documents([root]).documents, 2, 3)] == \
        [d.key for d in parts[1]]


@pytest.mark.parametrize("text", ["0/2", "3/2", "a/b", "1", "1/0"])
def test_parse_shard_refuses_nonsense(text):
    with pytest.raises(ValueError, match="I/N"):
        packages.parse_shard(text)


def test_fingerprint_follows_source_bytes_and_options(tmp_path):
    doc = tmp_path / "a.mtlx"
    doc.write_text(DOC)
    d = packages.find_documents([doc]).documents[0]
    one = packages.fingerprint(d, {"previews": False})
    assert one == packages.fingerprint(d, {"previews": False})
    assert one != packages.fingerprint(d, {"previews": True})
    doc.write_text(DOC.replace("1.39", "1.38"))
    assert one != packages.fingerprint(d, {"previews": False})


def test_manifest_round_trip(tmp_path):
    m = packages.Manifest(tmp_path / "LIB.manifest.json")
    assert m.entries == {}
    m.entries["k"] = {"fingerprint": "abc", "entry": {"key": "k"}}
    m.save()
    again = packages.Manifest(tmp_path / "LIB.manifest.json")
    assert again.unchanged("k", "abc") == {"fingerprint": "abc", "entry": {"key": "k"}}
    assert again.unchanged("k", "other") is None and again.unchanged("missing", "abc") is None
    (tmp_path / "broken.json").write_text("{not json")
    assert packages.Manifest(tmp_path / "broken.json").entries == {}


def test_licence_is_found_in_the_package(tmp_path):
    root = _tree(tmp_path / "downloads")
    docs = {d.key: d for d in packages.find_documents([root]).documents}
    assert packages.find_licence(docs["downloads/metal/Steel.zip/Steel/Steel.mtlx"]) == "CC0 1.0"
    assert packages.find_licence(docs["downloads/wood/oak.mtlx"], stop=root) == ""
    (root / "LICENCE.md").write_text("\n\n  MIT License  \n...")
    assert packages.find_licence(docs["downloads/wood/oak.mtlx"], stop=root) == "MIT License"
    assert packages.find_licence(docs["downloads/wood/oak.mtlx"]) == ""  # not above its folder without a stop


def test_catalog_file_lists_every_catalog_and_its_parents(tmp_path):
    written = packages.write_catalogs(tmp_path, ["lib/wood", "lib/metal/steel", "lib/wood"])
    lines = written.read_text().splitlines()
    assert "VERSION 1" in lines
    rows = [line.split(":") for line in lines if line and not line.startswith(("#", "VERSION"))]
    assert [r[1] for r in rows] == ["lib", "lib/metal", "lib/metal/steel", "lib/wood"]
    assert all(uuid.UUID(r[0]) and r[0] == packages.catalog_id(r[1]) and r[2] == r[1].replace("/", "-")
               for r in rows)
    assert packages.read_catalogs(tmp_path) == {r[0]: r[1] for r in rows}
    assert packages.write_catalogs(tmp_path / "none", []) is None


def test_catalogs_already_in_the_folder_are_kept(tmp_path):
    packages.write_catalogs(tmp_path, ["other/library"])
    packages.write_catalogs(tmp_path, ["lib/wood"])
    assert sorted(packages.read_catalogs(tmp_path).values()) == ["lib", "lib/wood", "other", "other/library"]
