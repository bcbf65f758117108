"""Build the extension packages: one zip per platform, each with its own unmodified lxml wheel from PyPI.

    python addon/build.py --out DIR [--platform linux-x64 ...] [--offline] [--blender BLENDER | --blender-ext PATH]

Steps: fetch the lxml wheels of the version requirements.txt pins into ./wheels/ (``pip download
--only-binary=:all: --platform TAG --python-version 3.11 --implementation cp --no-deps``; a wheel already there is
reused, so a second build needs no network), keep blender_manifest.toml's ``wheels`` list equal to those files
(rewritten only when the pin changed), then run Blender's own ``extension build --split-platforms``: the
standalone ``blender_ext.py`` shipped inside the bpy module, or ``BLENDER --command extension build``. Prints the
path of every zip it wrote, ``DIR/<id>-<version>-<platform>.zip``.

The build runs on a staged copy of the repository, so ``--platform`` can build a subset without touching the
manifest in the work tree; the copy skips only what the manifest's own exclude patterns drop anyway.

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
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = "blender_manifest.toml"
WHEEL_DIR = "wheels"
DISTRIBUTION = "lxml"
PYTHON_VERSION = "3.11"  # Blender 5.0 embeds CPython 3.11
# Blender platform -> the newest pip platform tag its Blender 5.0 builds run on (glibc 2.28, macOS 11): pip then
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
    """The exact version requirements.txt pins (``name==version``)."""
    pattern = re.compile(rf"^\s*{re.escape(distribution)}\s*==\s*([^\s;#]+)", re.IGNORECASE | re.MULTILINE)
    match = pattern.search(requirements.read_text(encoding="utf-8"))
    if match is None:
        raise BuildError(f"{requirements}: no '{distribution}==VERSION' pin")
    return match.group(1)


def _is_wheel_of(filename: str, version: str) -> bool:
    parts = filename.removesuffix(".whl").split("-")
    return len(parts) >= 5 and parts[0].lower() == DISTRIBUTION and parts[1] == version and filename.endswith(".whl")


def _cached_wheel(wheel_dir: Path, platform: str, version: str, listed: Sequence[str]) -> str | None:
    """A wheel already in wheels/ for this platform, preferring the manifest's list and a thin wheel."""
    names = [p.name for p in wheel_dir.glob("*.whl")] if wheel_dir.is_dir() else []
    fits = [n for n in names if _is_wheel_of(n, version) and platform in wheel_platforms(n)]
    # pip prefers a single-architecture wheel over universal2; choosing the same keeps the list deterministic.
    fits.sort(key=lambda n: (n not in listed, len(wheel_platforms(n)), n))
    return fits[0] if fits else None


def download_wheel(platform: str, version: str, wheel_dir: Path, *, offline: bool, listed: Sequence[str]) -> str:
    """Return the file name of the lxml wheel for `platform` in wheel_dir, downloading it when absent."""
    cached = _cached_wheel(wheel_dir, platform, version, listed)
    if cached is not None:
        return cached
    if offline:
        raise BuildError(f"no {DISTRIBUTION} {version} wheel for {platform} in {wheel_dir} and --offline was given")
    wheel_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mtlx_wheel_") as tmp:
        cmd = [sys.executable, "-m", "pip", "download", f"{DISTRIBUTION}=={version}", "--only-binary=:all:",
               "--platform", PIP_PLATFORMS[platform], "--python-version", PYTHON_VERSION, "--implementation", "cp",
               "--no-deps", "--disable-pip-version-check", "-d", tmp]
        print(f"downloading {DISTRIBUTION}=={version} for {platform}", flush=True)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        got = sorted(Path(tmp).glob("*.whl"))
        if proc.returncode != 0 or len(got) != 1:
            raise BuildError(f"pip download for {platform} failed:\n{proc.stderr.strip() or proc.stdout.strip()}")
        if platform not in wheel_platforms(got[0].name):
            raise BuildError(f"pip picked {got[0].name}, which does not install on {platform}")
        shutil.move(str(got[0]), wheel_dir / got[0].name)
        return got[0].name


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


def wheel_for(manifest: dict, platform: str) -> str | None:
    """The manifest's wheel for `platform`: a single-platform wheel before a universal one, as pip picks."""
    fits = sorted((n for n in _listed_names(manifest) if platform in wheel_platforms(n)),
                  key=lambda n: (len(wheel_platforms(n)), n))
    return fits[0] if fits else None


def sync_manifest_wheels(root: Path, manifest: dict, wheels: dict[str, str]) -> bool:
    """Make the manifest list exactly these wheels (one per platform, in platform order). True if rewritten."""
    wanted = list(dict.fromkeys(wheels[p] for p in manifest["platforms"]))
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


def stage_tree(root: Path, stage: Path, manifest: dict, platforms: Sequence[str], wheels: dict[str, str]) -> None:
    """Copy the extension sources to `stage` with a manifest narrowed to `platforms` and their wheels."""
    skip_top = _top_level_excludes(manifest) | {WHEEL_DIR, MANIFEST}

    def ignore(folder: str, names: list[str]) -> set[str]:
        at_top = Path(folder) == root
        return {n for n in names if n == "__pycache__" or (at_top and (n in skip_top or n.startswith(".")))}

    shutil.copytree(root, stage, ignore=ignore, symlinks=False)
    (stage / WHEEL_DIR).mkdir()
    names = list(dict.fromkeys(wheels[p] for p in platforms))
    for name in names:
        src, dst = root / WHEEL_DIR / name, stage / WHEEL_DIR / name
        try:
            os.link(src, dst)  # wheels are a few MB each; a hard link is free when the file system allows it
        except OSError:
            shutil.copy2(src, dst)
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
    version = pinned_version(root / "requirements.txt")
    listed = _listed_names(manifest)
    wheel_dir = root / WHEEL_DIR
    wheels = {p: download_wheel(p, version, wheel_dir, offline=offline, listed=listed) for p in platforms}
    if any(wheels[p] not in listed for p in platforms):
        # The pin moved (or the list was edited): the manifest must name every platform's wheel, so fetch all.
        wheels.update({p: download_wheel(p, version, wheel_dir, offline=offline, listed=[]) for p in declared
                       if p not in wheels})
        if sync_manifest_wheels(root, manifest, wheels):
            print(f"updated the wheels list in {manifest_path}", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mtlx_ext_") as tmp:
        stage = Path(tmp) / manifest["id"]
        stage_tree(root, stage, manifest, platforms, wheels)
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
    parser.add_argument("--offline", action="store_true", help="never download: use the wheels in ./wheels/")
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
