"""The packaged extension: manifest validity, the build script, and a real install into a clean Blender.

The install test builds the linux-x64 zip with ``addon/build.py``, installs it with Blender's own operator into
an empty user directory, and imports a sample through the installed add-on, in a subprocess whose ``sys.path``
holds only Blender (the bpy module, plus numpy which every Blender ships) and the standard library: the venv's
site-packages, and so the venv's lxml, is not on it. The import therefore works only if Blender installed the
bundled lxml wheel, and the test checks that ``lxml`` really comes from the extensions' site-packages.
"""

from __future__ import annotations

import importlib.util
import json
import platform
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT

pytestmark = pytest.mark.bpy
SAMPLES = ROOT / "samples"
SITE = Path(importlib.util.find_spec("bpy").origin).parent.parent
BLENDER_EXT = next(SITE.glob("bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
MANIFEST = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
EXT_ID = MANIFEST["id"]


def _build_script():
    spec = importlib.util.spec_from_file_location("mtlx_build_script", ROOT / "addon" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build_script = _build_script()


# -- the manifest ----------------------------------------------------------------------------------------------
def test_manifest_passes_blenders_validator():
    proc = subprocess.run([sys.executable, str(BLENDER_EXT), "validate", str(ROOT)], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_manifest_requirements():
    assert MANIFEST["blender_version_min"] == "5.0.0"
    assert MANIFEST["license"] == ["SPDX:GPL-3.0-or-later"]
    assert MANIFEST["permissions"]["files"]
    assert set(MANIFEST["platforms"]) == {"linux-x64", "windows-x64", "macos-arm64", "macos-x64"}
    patterns = MANIFEST["build"]["paths_exclude_pattern"]
    for kept_out in ("/tests/", "/bench/", "/scripts/", "/out/", ".*", "/addon/build.py", "/wheels/"):
        assert kept_out in patterns


def test_manifest_wheels_are_the_pinned_lxml_for_every_platform():
    version = build_script.pinned_version(ROOT / "requirements.txt")
    names = [w.rsplit("/", 1)[-1] for w in MANIFEST["wheels"]]
    assert all(w.startswith("./wheels/") for w in MANIFEST["wheels"])
    assert all(n.startswith(f"lxml-{version}-cp311-cp311-") and n.endswith(".whl") for n in names)
    covered = set().union(*(build_script.wheel_platforms(n) for n in names))
    assert covered == set(MANIFEST["platforms"])


@pytest.mark.parametrize(("wheel", "platforms"), [
    ("lxml-6.2.1-cp311-cp311-manylinux_2_26_x86_64.manylinux_2_28_x86_64.whl", {"linux-x64"}),
    ("lxml-6.2.1-cp311-cp311-win_amd64.whl", {"windows-x64"}),
    ("lxml-6.2.1-cp311-cp311-macosx_10_9_universal2.whl", {"macos-x64", "macos-arm64"}),
    ("lxml-6.2.1-cp311-cp311-macosx_10_9_x86_64.whl", {"macos-x64"}),
    ("lxml-6.2.1-cp311-cp311-macosx_11_0_arm64.whl", {"macos-arm64"}),
    ("lxml-6.2.1-cp311-cp311-manylinux_2_28_aarch64.whl", {"linux-arm64"}),
])
def test_wheel_platforms(wheel, platforms):
    assert build_script.wheel_platforms(wheel) == platforms


def test_replace_array_rewrites_only_that_array():
    text = 'a = 1\nwheels = [\n  "./wheels/x.whl",\n]\n\n[build]\npaths = ["keep"]\n'
    new = build_script.replace_array(text, "wheels", ["./wheels/y.whl"])
    data = tomllib.loads(new)
    assert data["wheels"] == ["./wheels/y.whl"]
    assert data["a"] == 1 and data["build"]["paths"] == ["keep"]


def test_sync_manifest_wheels_rewrites_the_list_when_the_pin_moves(tmp_path):
    text = (ROOT / "blender_manifest.toml").read_text()
    (tmp_path / "blender_manifest.toml").write_text(text)
    manifest = tomllib.loads(text)
    moved = {p: f"lxml-9.9.9-cp311-cp311-{tag}.whl" for p, tag in build_script.PIP_PLATFORMS.items()}
    assert build_script.sync_manifest_wheels(tmp_path, manifest, moved)
    rewritten = tomllib.loads((tmp_path / "blender_manifest.toml").read_text())
    assert rewritten["wheels"] == [f"./wheels/{moved[p]}" for p in manifest["platforms"]]
    assert {k: v for k, v in rewritten.items() if k != "wheels"} == {k: v for k, v in manifest.items() if k != "wheels"}
    same = {p: build_script.wheel_for(manifest, p) for p in manifest["platforms"]}
    assert not build_script.sync_manifest_wheels(ROOT, manifest, same)  # already right: the work tree is untouched


def test_staged_tree_skips_what_the_manifest_excludes(tmp_path):
    names = [w.rsplit("/", 1)[-1] for w in MANIFEST["wheels"]]
    wheels = {p: build_script.wheel_for(MANIFEST, p) for p in MANIFEST["platforms"]}
    if not all((ROOT / "wheels" / n).is_file() for n in names):
        pytest.skip("the wheels are not downloaded yet (addon/build.py fetches them)")
    stage = tmp_path / "stage"
    build_script.stage_tree(ROOT, stage, MANIFEST, ["linux-x64"], wheels)
    staged = tomllib.loads((stage / "blender_manifest.toml").read_text())
    assert staged["platforms"] == ["linux-x64"] and len(staged["wheels"]) == 1
    assert sorted(p.name for p in (stage / "wheels").iterdir()) == [wheels["linux-x64"]]
    for skipped in ("tests", "bench", "scripts", "out", ".venv", ".git", ".ci"):
        assert not (stage / skipped).exists(), skipped
    assert (stage / "__init__.py").is_file() and (stage / "mtlx_core").is_dir()


def test_build_script_is_inert_on_import():
    # Loading the module (done above) ran nothing: no zip, and main() is only called under __main__.
    assert callable(build_script.main)
    assert not list((ROOT / "addon").glob("*.zip"))


# -- build and install -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def linux_zip(tmp_path_factory) -> Path:
    if not (sys.platform.startswith("linux") and platform.machine() in {"x86_64", "AMD64"}):
        pytest.skip("the install test runs the linux-x64 package")
    out = tmp_path_factory.mktemp("ext_out")
    proc = subprocess.run([sys.executable, str(ROOT / "addon" / "build.py"), "--out", str(out),
                           "--platform", "linux-x64"], capture_output=True, text=True, check=False, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    zip_path = out / f"{EXT_ID}-{MANIFEST['version']}-linux_x64.zip"
    assert str(zip_path.resolve()) in proc.stdout.splitlines()
    return zip_path


def test_zip_holds_the_extension_and_only_its_own_wheel(linux_zip):
    names = zipfile.ZipFile(linux_zip).namelist()
    assert "__init__.py" in names and "blender_manifest.toml" in names
    assert "addon/operators.py" in names and "mtlx_core/read.py" in names
    wheels = [n for n in names if n.endswith(".whl")]
    assert len(wheels) == 1 and "manylinux" in wheels[0] and wheels[0].startswith("wheels/lxml-")
    for left_out in ("tests/", "bench/", "scripts/", "out/", ".ci/", ".git/", ".venv/"):
        assert not any(n.startswith(left_out) for n in names), left_out
    assert "addon/build.py" not in names
    assert not any("__pycache__" in n or n.endswith(".exr") for n in names)


# Runs in the clean subprocess: install, enable, import, (export), report as JSON.
_INSTALL_SCRIPT = r"""
import json, os, sys
shim, zip_path, sample, workdir, ext_id = sys.argv[1:6]
sys.path.insert(0, shim)
out = {"sys_path": list(sys.path)}
try:
    import lxml
    out["lxml_before_install"] = lxml.__file__
except ImportError:
    out["lxml_before_install"] = None
import bpy
out["install"] = sorted(bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True))
module = "bl_ext.user_default." + ext_id
out["enabled"] = module in bpy.context.preferences.addons
# Enabling must stay cheap: neither the core nor lxml is loaded until an operator runs.
out["heavy_at_enable"] = sorted(m for m in sys.modules if m == "lxml" or m.startswith(module + ".mtlx_core"))
out["site_packages"] = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local", "lib",
                                    "python{}.{}".format(*sys.version_info[:2]), "site-packages")
out["extension_dir"] = os.path.join(bpy.utils.user_resource("EXTENSIONS"), "user_default", ext_id)
before = set(bpy.data.node_groups.keys())
out["import"] = sorted(bpy.ops.import_scene.materialx(filepath=sample))
out["new_groups"] = sorted(set(bpy.data.node_groups.keys()) - before)
import lxml.etree
out["lxml"] = lxml.__file__
out["lxml_etree"] = lxml.etree.__file__
out["importer"] = sys.modules[module + ".addon.importer"].__file__
out["reader"] = sys.modules[module + ".mtlx_core.read"].__file__
if hasattr(bpy.types, "EXPORT_SCENE_OT_materialx"):
    # A material through the installed add-on: imported onto a new object, then exported as the active one.
    mesh = bpy.data.meshes.new("probe")
    probe = bpy.data.objects.new("probe", mesh)
    bpy.context.scene.collection.objects.link(probe)
    bpy.context.view_layer.objects.active = probe
    out["import_material"] = sorted(bpy.ops.import_scene.materialx(
        filepath=os.path.join(os.path.dirname(sample), "nested_material.mtlx"), assign_to_object="probe"))
    out["assigned"] = probe.active_material.name if probe.active_material else None
    target = os.path.join(workdir, "exported.mtlx")
    props = bpy.ops.export_scene.materialx.get_rna_type().properties.keys()
    kwargs = {"filepath": target}
    if "selection" in props:
        kwargs["selection"] = "ACTIVE_MATERIAL"
    out["export"] = sorted(bpy.ops.export_scene.materialx(**kwargs))
    out["exported_text"] = open(target, encoding="utf-8").read() if os.path.exists(target) else ""
print("RESULT " + json.dumps(out))
"""


def _shim(folder: Path) -> Path:
    """A folder that exposes only bpy (and numpy, which Blender bundles) from the venv, as symlinks."""
    folder.mkdir()
    for name in ("bpy", "numpy"):
        if (SITE / name).is_dir():
            (folder / name).symlink_to(SITE / name, target_is_directory=True)
    return folder


def test_installed_extension_imports_with_its_bundled_lxml(linux_zip, tmp_path):
    user = tmp_path / "blender_user"
    env = {"BLENDER_USER_RESOURCES": str(user / "resources"), "BLENDER_USER_CONFIG": str(user / "config"),
           "BLENDER_USER_SCRIPTS": str(user / "scripts"), "HOME": str(user), "PATH": "/usr/bin:/bin"}
    # -I: no PYTHON* variables, no user site; -S: no site-packages at all (so not the venv's lxml).
    cmd = [sys.executable, "-I", "-S", "-c", _INSTALL_SCRIPT, str(_shim(tmp_path / "shim")), str(linux_zip),
           str(SAMPLES / "nested_seed.mtlx"), str(tmp_path), EXT_ID]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env, cwd=tmp_path, timeout=300)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT "):])
    assert out["lxml_before_install"] is None, "the venv's lxml leaked into the clean interpreter"
    assert not any("site-packages" in p for p in out["sys_path"])
    assert out["install"] == ["FINISHED"] and out["enabled"]
    assert out["heavy_at_enable"] == []
    site = Path(out["site_packages"]).resolve()
    assert Path(out["lxml"]).resolve().is_relative_to(site), out["lxml"]
    assert Path(out["lxml_etree"]).resolve().is_relative_to(site), out["lxml_etree"]
    assert str(user) in out["site_packages"]
    ext_dir = Path(out["extension_dir"]).resolve()
    assert Path(out["importer"]).resolve().is_relative_to(ext_dir)
    assert Path(out["reader"]).resolve().is_relative_to(ext_dir)
    assert out["import"] == ["FINISHED"]
    assert {"parentNG", "parentNG/childNG"} <= set(out["new_groups"])
    if "export" in out:
        assert out["import_material"] == ["FINISHED"] and out["assigned"] == "M_nested"
        assert out["export"] == ["FINISHED"]
        assert 'name="M_nested"' in out["exported_text"] and "<nodegraph" in out["exported_text"]
