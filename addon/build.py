"""Build the extension packages: one zip per platform, each with its own unmodified lxml wheels from PyPI and
MaterialX's data libraries.

    python addon/build.py --out DIR [--platform linux-x64 ...] [--offline] [--blender BLENDER | --blender-ext PATH]

Steps: fetch the lxml wheels of the version requirements.txt pins, one per platform and per CPython that a
supported Blender embeds (3.11 for Blender 4.5 LTS and 5.0, 3.13 for 5.1 to 5.3), into ./wheels/ (``pip download
--only-binary=:all: --platform TAG --python-version X.Y --implementation cp --no-deps``; a wheel already there is
reused, so a second build needs no network); keep blender_manifest.toml's ``wheels`` list equal to those files
(rewritten only when the pin changed); Blender installs the one matching its own Python. Fetch the ``materialx``
wheel of the pinned version the same way and unpack its ``MaterialX/libraries/`` (data files, Apache-2.0) into the
staged copy as ``mtlx_libraries/``, with ``VERSION`` (the MaterialX version), ``LICENSE`` (the wheel's own
licence file) and ``SOURCE.txt`` (the wheel it came from and its sha256). Then run Blender's own ``extension
build --split-platforms``: the standalone ``blender_ext.py`` shipped inside the bpy module, or ``BLENDER --command
extension build``. Prints the path of every zip it wrote, ``DIR/<id>-<version>-<platform>.zip``.

The build runs on a staged copy of the repository, so ``--platform`` can build a subset without touching the
manifest in the work tree, and the fetched libraries never enter the work tree; the copy skips only what the
manifest's own exclude patterns drop anyway. Installed, the libraries are at ``<extension>/mtlx_libraries``, beside
the package's ``__init__.py`` (``bpy.utils.user_resource("EXTENSIONS")/<repository>/<id>/mtlx_libraries``).

This is a standalone script, never imported by the extension (the manifest excludes it from the zip); it has
no side effects on import.
Exit codes: 0 built, 1 build or download failed, 2 usage error.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = "blender_manifest.toml"
WHEEL_DIR = "wheels"
REQUIREMENTS = "requirements.txt"
DISTRIBUTION = "lxml"
# The CPython of every supported Blender: 4.5 LTS and 5.0 embed 3.11, 5.1 to 5.3 embed 3.13 (requirements/bpy-*.txt
# name them too). The manifest lists one lxml wheel per platform and per version; Blender installs the matching one.
PYTHON_VERSIONS = ("3.11", "3.13")
# MaterialX's data libraries, from the wheel of the version requirements.txt pins (the files are the same in every
# platform's wheel; this one is picked so every build unpacks the same bytes).
MATERIALX = "materialx"
MATERIALX_WHEEL_TAGS = ("manylinux_2_28_x86_64", "3.11")
LIBRARIES_DIR = "mtlx_libraries"
LIBRARIES_LICENSE = "Apache-2.0"
# Blender platform -> the newest pip platform tag its Blender 4.5-5.3 builds run on (glibc 2.28, macOS 11): pip then
# picks the best wheel at or below it, the same one a user's pip would pick on that machine.
PIP_PLATFORMS = {
    "linux-x64": "manylinux_2_28_x86_64",
    "windows-x64": "win_amd64",
    "macos-arm64": "macosx_11_0_arm64",
    "macos-x64": "macosx_11_0_x86_64",
}
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class BuildError(Exception):
    """An expected failure, reported as one message without a traceback."""


# -- wheels ------------------------------------------------------------------------------------------------------
def wheel_platforms(filename: str) -> set[str]:
    """The Blender platforms a wheel installs on, from its platform tags (compressed tag sets allowed)."""
    tags = filename.removesuffix(".whl").split("-")[-1].split(".")
    found: set[str] = set()
    for tag in tags:
        if tag == "any":
            return set(PIP_PLATFORMS)
        arch = {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64", "arm64": "arm64"}
        if tag.startswith(("manylinux", "musllinux", "linux")):
            found.update(f"linux-{arch[a]}" for a in arch if tag.endswith("_" + a))
        elif tag.startswith("win"):
            found.update(f"windows-{arch[a]}" for a in arch if tag.endswith("_" + a))
        elif tag.startswith("macosx"):
            if tag.endswith("_universal2"):
                found.update({"macos-x64", "macos-arm64"})
            found.update(f"macos-{arch[a]}" for a in arch if tag.endswith("_" + a))
    return found


def pinned_version(requirements: Path, distribution: str = DISTRIBUTION) -> str:
    """The exact version a requirements file pins (``name==version``), following its ``-r FILE`` includes."""
    pattern = re.compile(rf"^\s*{re.escape(distribution)}\s*==\s*([^\s;#]+)", re.IGNORECASE)
    include = re.compile(r"^\s*(?:-r|--requirement)[\s=]+(\S+)")
    seen: set[Path] = set()

    def search(path: Path) -> str | None:
        if path.resolve() in seen or not path.is_file():
            return None
        seen.add(path.resolve())
        for line in path.read_text(encoding="utf-8").splitlines():
            if (match := pattern.match(line)) is not None:
                return match.group(1)
            if (inc := include.match(line)) is not None and (found := search(path.parent / inc.group(1))):
                return found
        return None

    version = search(requirements)
    if version is None:
        raise BuildError(f"{requirements}: no '{distribution}==VERSION' pin (includes followed)")
    return version


def python_tag(python: str) -> str:
    """``3.13`` -> ``cp313``."""
    return "cp" + python.replace(".", "")


def wheel_pythons(filename: str) -> set[str]:
    """The CPython versions (``3.11``) a CPython-specific wheel is for, from its python tag (``cp311.cp312``)."""
    parts = filename.removesuffix(".whl").split("-")
    tags = parts[-3].split(".") if len(parts) >= 5 else []
    return {f"{t[2]}.{t[3:]}" for t in tags if re.fullmatch(r"cp3\d+", t)}


def _is_wheel_of(filename: str, version: str, python: str, distribution: str = DISTRIBUTION) -> bool:
    parts = filename.removesuffix(".whl").split("-")
    return (len(parts) >= 5 and parts[0].lower() == distribution and parts[1] == version and filename.endswith(".whl")
            and python in wheel_pythons(filename))


def _pick(names: Sequence[str], platform: str, python: str, version: str | None = None) -> str | None:
    """The wheel among `names` for that platform and CPython (of `version`, if given); a single-platform wheel
    before a universal one, as pip picks for that machine."""
    fits = [n for n in names if platform in wheel_platforms(n) and python in wheel_pythons(n)
            and (version is None or _is_wheel_of(n, version, python))]
    return min(fits, key=lambda n: (len(wheel_platforms(n)), n), default=None)


def _pip_download(requirement: str, pip_platform: str, python: str, dest: Path, what: str) -> Path:
    """Download exactly one binary wheel of `requirement` for that platform and CPython into `dest`."""
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mtlx_wheel_") as tmp:
        cmd = [sys.executable, "-m", "pip", "download", requirement, "--only-binary=:all:", "--platform",
               pip_platform, "--python-version", python, "--implementation", "cp", "--no-deps",
               "--disable-pip-version-check", "-d", tmp]
        print(f"downloading {requirement} for {what}", flush=True)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        got = sorted(Path(tmp).glob("*.whl"))
        if proc.returncode != 0 or len(got) != 1:
            raise BuildError(f"pip download of {requirement} for {what} failed:\n"
                             f"{proc.stderr.strip() or proc.stdout.strip()}")
        target = dest / got[0].name
        shutil.move(str(got[0]), target)
        return target


def download_wheel(platform: str, python: str, version: str, wheel_dir: Path, *, offline: bool,
                   listed: Sequence[str]) -> str:
    """Return the file name of the lxml wheel for `platform` and CPython `python` in wheel_dir, downloading it
    when absent."""
    listed_name = _pick(listed, platform, python, version)
    if listed_name is not None and (wheel_dir / listed_name).is_file():
        return listed_name
    if offline:  # any fitting wheel already downloaded will do
        cached = _pick([p.name for p in wheel_dir.glob("*.whl")], platform, python, version)
        if cached is not None:
            return cached
    # Not listed (the pin moved) or not downloaded yet: pip decides, so the list is what a user's pip would pick.
    what = f"{platform}, Python {python}"
    if offline:
        raise BuildError(f"no {DISTRIBUTION} {version} wheel for {what} in {wheel_dir} and --offline was given")
    got = _pip_download(f"{DISTRIBUTION}=={version}", PIP_PLATFORMS[platform], python, wheel_dir, what)
    if platform not in wheel_platforms(got.name) or python not in wheel_pythons(got.name):
        got.unlink()
        raise BuildError(f"pip picked {got.name}, which does not install on {what}")
    return got.name


def fetch_wheels(platforms: Sequence[str], version: str, wheel_dir: Path, *, offline: bool,
                 listed: Sequence[str]) -> dict[tuple[str, str], str]:
    """The lxml wheel of every (platform, Python) pair: {(platform, python): file name}."""
    return {(p, py): download_wheel(p, py, version, wheel_dir, offline=offline, listed=listed)
            for p in platforms for py in PYTHON_VERSIONS}


def materialx_wheel(version: str, wheel_dir: Path, *, offline: bool) -> Path:
    """The materialx wheel whose libraries/ the extension bundles, from wheel_dir or downloaded into it."""
    pip_platform, python = MATERIALX_WHEEL_TAGS
    cached = sorted(p for p in wheel_dir.glob("*.whl")
                    if _is_wheel_of(p.name, version, python, MATERIALX) and "linux-x64" in wheel_platforms(p.name))
    if cached:
        return cached[0]
    if offline:
        raise BuildError(f"no {MATERIALX} {version} wheel in {wheel_dir} and --offline was given")
    return _pip_download(f"{MATERIALX}=={version}", pip_platform, python, wheel_dir, "its data libraries")


def unpack_libraries(wheel: Path, dest: Path, version: str) -> int:
    """Unpack the wheel's ``MaterialX/libraries/`` into `dest` with VERSION, LICENSE and SOURCE.txt; return the
    number of library files."""
    import hashlib

    prefix = "MaterialX/libraries/"
    count = 0
    with zipfile.ZipFile(wheel) as whl:
        names = whl.namelist()
        licences = sorted(n for n in names if re.fullmatch(r"[^/]+\.dist-info/(licenses/)?LICEN[CS]E[^/]*", n))
        if not licences:
            raise BuildError(f"{wheel.name} has no licence file in its .dist-info")
        for name in names:
            if not name.startswith(prefix) or name.endswith("/"):
                continue
            rel = name[len(prefix):]
            if any(part in {"", ".", ".."} for part in rel.split("/")):
                raise BuildError(f"{wheel.name}: unexpected path {name!r}")
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(whl.read(name))
            count += 1
        if not (dest / "stdlib" / "stdlib_defs.mtlx").is_file():
            raise BuildError(f"{wheel.name} holds no MaterialX/libraries/stdlib/stdlib_defs.mtlx")
        (dest / "LICENSE").write_bytes(whl.read(licences[0]))
    digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
    (dest / "VERSION").write_text(f"{version}\n", encoding="utf-8")
    (dest / "SOURCE.txt").write_text(
        f"MaterialX {version} data libraries: the libraries/ folder of the PyPI wheel {wheel.name}\n"
        f"(sha256 {digest}), unmodified. Licence: {LIBRARIES_LICENSE} (LICENSE, copied from that wheel).\n",
        encoding="utf-8")
    return count


# -- manifest ----------------------------------------------------------------------------------------------------
def replace_array(text: str, key: str, values: Sequence[str]) -> str:
    """Rewrite the top-level TOML array `key = [...]` (one value a line), keeping the rest of the text as is."""
    body = "".join(f'  "{v}",\n' for v in values)
    pattern = re.compile(rf"^{re.escape(key)}\s*=\s*\[[^\]]*\]", re.MULTILINE)
    new, count = pattern.subn(lambda _m: f"{key} = [\n{body}]", text, count=1)
    if count != 1:
        raise BuildError(f"{MANIFEST}: no top-level '{key} = [...]' array to rewrite")
    return new


def _rel(name: str) -> str:
    return f"./{WHEEL_DIR}/{name}"


def _listed_names(manifest: dict) -> list[str]:
    return [w.replace("\\", "/").rsplit("/", 1)[-1] for w in manifest.get("wheels", [])]


def wheel_for(manifest: dict, platform: str, python: str) -> str | None:
    """The manifest's wheel for `platform` and CPython `python`: a single-platform wheel before a universal one,
    as pip picks."""
    return _pick(_listed_names(manifest), platform, python)


def manifest_wheels(manifest: dict) -> dict[tuple[str, str], str | None]:
    """{(platform, python): the manifest's wheel or None} for every declared platform and supported Python."""
    return {(p, py): wheel_for(manifest, p, py) for p in manifest["platforms"] for py in PYTHON_VERSIONS}


def _ordered(wheels: dict[tuple[str, str], str], platforms: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(wheels[(p, py)] for p in platforms for py in PYTHON_VERSIONS))


def sync_manifest_wheels(root: Path, manifest: dict, wheels: dict[tuple[str, str], str]) -> bool:
    """Make the manifest list exactly these wheels (platform order, then Python order). True if rewritten."""
    wanted = _ordered(wheels, manifest["platforms"])
    if _listed_names(manifest) == wanted:
        return False
    path = root / MANIFEST
    path.write_text(replace_array(path.read_text(encoding="utf-8"), "wheels", [_rel(n) for n in wanted]),
                    encoding="utf-8")
    return True


# -- staging and Blender's build ---------------------------------------------------------------------------------
def _top_level_excludes(manifest: dict) -> set[str]:
    """Top-level folders the manifest excludes ("/name/"): not worth copying into the staging tree."""
    patterns = manifest.get("build", {}).get("paths_exclude_pattern", [])
    return {p.strip("/") for p in patterns if re.fullmatch(r"/[^/*?\[\]!]+/", p)}


def stage_tree(root: Path, stage: Path, manifest: dict, platforms: Sequence[str],
               wheels: dict[tuple[str, str], str], libraries: tuple[Path, str] | None = None) -> None:
    """Copy the extension sources to `stage` with a manifest narrowed to `platforms` and their wheels, and unpack
    `libraries` (a materialx wheel and its version) as mtlx_libraries/."""
    skip_top = _top_level_excludes(manifest) | {WHEEL_DIR, MANIFEST, LIBRARIES_DIR}

    def ignore(folder: str, names: list[str]) -> set[str]:
        at_top = Path(folder) == root
        return {n for n in names if n == "__pycache__" or (at_top and (n in skip_top or n.startswith(".")))}

    shutil.copytree(root, stage, ignore=ignore, symlinks=False)
    (stage / WHEEL_DIR).mkdir()
    names = _ordered(wheels, platforms)
    for name in names:
        src, dst = root / WHEEL_DIR / name, stage / WHEEL_DIR / name
        try:
            os.link(src, dst)  # wheels are a few MB each; a hard link is free when the file system allows it
        except OSError:
            shutil.copy2(src, dst)
    if libraries is not None:
        unpack_libraries(libraries[0], stage / LIBRARIES_DIR, libraries[1])
    text = (root / MANIFEST).read_text(encoding="utf-8")
    text = replace_array(text, "platforms", list(platforms))
    text = replace_array(text, "wheels", [_rel(n) for n in names])
    (stage / MANIFEST).write_text(text, encoding="utf-8")


def find_blender_ext() -> Path:
    """Blender's standalone extension tool inside the installed bpy module."""
    import importlib.util

    spec = importlib.util.find_spec("bpy")  # locates the module without importing Blender
    if spec is None or not spec.origin:
        raise BuildError("the bpy module is not installed: pass --blender BLENDER or --blender-ext PATH")
    found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise BuildError(f"no blender_ext.py under {Path(spec.origin).parent}")
    return found[-1]


def run_blender_build(stage: Path, out: Path, *, blender: str | None, blender_ext: Path | None) -> None:
    args = ["build", "--source-dir", str(stage), "--output-dir", str(out), "--split-platforms"]
    if blender:
        cmd = [blender, "--factory-startup", "--command", "extension", *args]
    else:
        cmd = [sys.executable, str(blender_ext or find_blender_ext()), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise BuildError(f"extension build failed ({proc.returncode}):\n{proc.stdout.strip()}\n{proc.stderr.strip()}")


def build(out: Path, platforms: Sequence[str] | None = None, *, root: Path = ROOT, offline: bool = False,
          blender: str | None = None, blender_ext: Path | None = None) -> list[Path]:
    """Build one zip per platform into `out` and return their paths."""
    manifest_path = root / MANIFEST
    manifest = tomllib.loads(manifest_path.read_text(encoding="utf-8"))
    declared = list(manifest.get("platforms", []))
    platforms = list(dict.fromkeys(platforms or declared))
    unknown = [p for p in platforms if p not in declared or p not in PIP_PLATFORMS]
    if unknown:
        raise BuildError(f"unknown platform(s) {', '.join(unknown)}; the manifest declares {', '.join(declared)}")
    version = pinned_version(root / REQUIREMENTS)
    listed = _listed_names(manifest)
    wheel_dir = root / WHEEL_DIR
    wheels = fetch_wheels(platforms, version, wheel_dir, offline=offline, listed=listed)
    if any(name not in listed for name in wheels.values()) or None in manifest_wheels(manifest).values():
        # The pin moved (or the list was edited): the manifest must name every platform's wheels, so fetch all.
        wheels.update(fetch_wheels([p for p in declared if p not in platforms], version, wheel_dir,
                                   offline=offline, listed=listed))
        if sync_manifest_wheels(root, manifest, wheels):
            print(f"updated the wheels list in {manifest_path}", flush=True)
    mx_version = pinned_version(root / REQUIREMENTS, MATERIALX)
    mx_wheel = materialx_wheel(mx_version, wheel_dir, offline=offline)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mtlx_ext_") as tmp:
        stage = Path(tmp) / manifest["id"]
        stage_tree(root, stage, manifest, platforms, wheels, (mx_wheel, mx_version))
        run_blender_build(stage, out.resolve(), blender=blender, blender_ext=blender_ext)
    zips = [out / f"{manifest['id']}-{manifest['version']}-{p.replace('-', '_')}.zip" for p in platforms]
    missing = [str(z) for z in zips if not z.is_file()]
    if missing:
        raise BuildError(f"Blender's build did not write {', '.join(missing)}")
    return zips


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="addon/build.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder for the zips")
    parser.add_argument("--platform", action="append", choices=sorted(PIP_PLATFORMS), metavar="PLATFORM",
                        help=f"build only this platform (repeatable; default: all of {', '.join(PIP_PLATFORMS)})")
    parser.add_argument("--offline", action="store_true",
                        help="never download: use the wheels (lxml and materialx) in ./wheels/")
    tool = parser.add_mutually_exclusive_group()
    tool.add_argument("--blender", metavar="BLENDER", help="a Blender binary to run 'extension build' with")
    tool.add_argument("--blender-ext", type=Path, metavar="PATH", help="Blender's blender_ext.py to run")
    args = parser.parse_args(argv)
    try:
        zips = build(args.out, args.platform, offline=args.offline, blender=args.blender,
                     blender_ext=args.blender_ext)
    except BuildError as exc:
        print(f"addon/build.py: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    for path in zips:
        print(path.resolve())
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
