"""The packaged extension: manifest validity, the build script, and a real install into a clean Blender.

The install test builds the linux-x64 zip with ``addon/build.py``, installs it with Blender's own operator into
an empty user directory, and imports samples through the installed add-on, in a subprocess whose ``sys.path``
holds only Blender (the bpy module, plus numpy which every Blender ships) and the standard library: the venv's
site-packages, and so the venv's lxml, is not on it. The import therefore works only if Blender installed the
bundled lxml wheel for its own Python, and the test checks that ``lxml`` really comes from the extensions'
site-packages. It runs against the bpy of the venv pytest runs in; CI runs tests/bpy once per supported Blender
(scripts/test.sh --blender 4.5|5.0|5.3), and the test's id names the bpy version.
"""

from __future__ import annotations

import importlib.metadata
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
BPY_VERSION = importlib.metadata.version("bpy")
REQUIREMENTS = sorted((ROOT / "requirements").glob("bpy-*.txt"))


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split(".")[:3])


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
    # The oldest supported Blender (4.5 LTS) is the minimum, and the bpy running this suite is not older.
    oldest = min(_version(f.stem.removeprefix("bpy-")) for f in REQUIREMENTS)
    assert oldest == (4, 5)
    assert _version(MANIFEST["blender_version_min"]) == (*oldest, 0)
    assert _version(BPY_VERSION) >= _version(MANIFEST["blender_version_min"])
    assert MANIFEST["license"] == ["SPDX:GPL-3.0-or-later"]
    assert MANIFEST["permissions"]["files"]
    assert set(MANIFEST["platforms"]) == {"linux-x64", "windows-x64", "macos-arm64", "macos-x64"}
    patterns = MANIFEST["build"]["paths_exclude_pattern"]
    for kept_out in ("/tests/", "/bench/", "/scripts/", "/out/", ".*", "/addon/build.py", "/wheels/",
                     "/requirements/"):
        assert kept_out in patterns


def test_manifest_wheels_are_the_pinned_lxml_for_every_platform_and_python():
    version = build_script.pinned_version(ROOT / "requirements.txt")
    names = [w.rsplit("/", 1)[-1] for w in MANIFEST["wheels"]]
    assert all(w.startswith("./wheels/") for w in MANIFEST["wheels"])
    assert all(n.startswith(f"lxml-{version}-cp3") and n.endswith(".whl") for n in names)
    assert len(set(names)) == len(names)
    for platform_ in MANIFEST["platforms"]:
        for python in build_script.PYTHON_VERSIONS:
            assert build_script.wheel_for(MANIFEST, platform_, python), (platform_, python)
    assert {py for n in names for py in build_script.wheel_pythons(n)} == set(build_script.PYTHON_VERSIONS)


def test_every_supported_blender_has_its_python_among_the_wheels():
    # requirements/bpy-<version>.txt names the CPython that bpy is built for; the manifest must carry it.
    pythons = set()
    for req in REQUIREMENTS:
        text = req.read_text()
        assert f"bpy=={req.stem.removeprefix('bpy-')}." in text, req
        assert "-r common.txt" in text.splitlines(), req
        pythons |= {line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("# python:")}
    assert {r.stem for r in REQUIREMENTS} == {"bpy-4.5", "bpy-5.0", "bpy-5.3"}
    assert pythons == set(build_script.PYTHON_VERSIONS)
    running = "{}.{}".format(*sys.version_info[:2])
    assert running in pythons
    # The default (requirements.txt) is the current release, 5.3, as in scripts/bootstrap.sh (README), and every
    # version shares one lxml pin.
    assert build_script.pinned_version(ROOT / "requirements.txt", "bpy").startswith("5.3.")
    assert "\ndefault_blender=5.3\n" in (ROOT / "scripts" / "bootstrap.sh").read_text()
    default_lxml = build_script.pinned_version(ROOT / "requirements.txt")
    assert {build_script.pinned_version(r) for r in REQUIREMENTS} == {default_lxml}


def test_pinned_version_follows_includes(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "common.txt").write_text("# shared\nLXML == 9.1.2  # pinned\nmaterialx==1.39.5\n")
    (tmp_path / "req.txt").write_text("bpy==5.3.1\n-r sub/common.txt\n")
    assert build_script.pinned_version(tmp_path / "req.txt") == "9.1.2"
    assert build_script.pinned_version(tmp_path / "req.txt", "materialx") == "1.39.5"
    assert build_script.pinned_version(tmp_path / "req.txt", "bpy") == "5.3.1"
    with pytest.raises(build_script.BuildError):
        build_script.pinned_version(tmp_path / "req.txt", "numpy")


@pytest.mark.parametrize(("wheel", "pythons"), [
    ("lxml-6.2.1-cp311-cp311-win_amd64.whl", {"3.11"}),
    ("lxml-6.2.1-cp313-cp313-macosx_10_13_universal2.whl", {"3.13"}),
    ("x-1-cp311.cp313-abi3-any.whl", {"3.11", "3.13"}),
    ("x-1-py3-none-any.whl", set()),
])
def test_wheel_pythons(wheel, pythons):
    assert build_script.wheel_pythons(wheel) == pythons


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
    moved = {(p, py): f"lxml-9.9.9-{build_script.python_tag(py)}-{build_script.python_tag(py)}-{tag}.whl"
             for p, tag in build_script.PIP_PLATFORMS.items() for py in build_script.PYTHON_VERSIONS}
    assert build_script.sync_manifest_wheels(tmp_path, manifest, moved)
    rewritten = tomllib.loads((tmp_path / "blender_manifest.toml").read_text())
    assert rewritten["wheels"] == [f"./wheels/{moved[(p, py)]}" for p in manifest["platforms"]
                                   for py in build_script.PYTHON_VERSIONS]
    assert {k: v for k, v in rewritten.items() if k != "wheels"} == {k: v for k, v in manifest.items() if k != "wheels"}
    same = build_script.manifest_wheels(manifest)
    assert not build_script.sync_manifest_wheels(ROOT, manifest, same)  # already right: the work tree is untouched


def _fake_materialx_wheel(folder: Path) -> Path:
    path = folder / "materialx-1.39.5-cp311-cp311-manylinux_2_28_x86_64.whl"
    with zipfile.ZipFile(path, "w") as whl:
        whl.writestr("MaterialX/__init__.py", "")
        whl.writestr("MaterialX/libraries/stdlib/stdlib_defs.mtlx", "<materialx version=\"1.39\"/>\n")
        whl.writestr("MaterialX/libraries/pbrlib/genosl/mx_x.osl", "// osl\n")
        whl.writestr("materialx-1.39.5.dist-info/licenses/LICENSE", "Apache License\nVersion 2.0\n")
    return path


def test_staged_tree_skips_what_the_manifest_excludes(tmp_path):
    # A miniature work tree (the manifest, sources, folders the build must leave out, empty stand-in wheels), so
    # the test needs no download.
    root = tmp_path / "root"
    wheels = build_script.manifest_wheels(MANIFEST)
    for rel in ("__init__.py", "mtlx_core/read.py", "addon/build.py", "tests/t.py", "bench/b.py", "scripts/s.sh",
                "out/o.png", ".venv/bin/python", ".git/HEAD", ".ci/run", "requirements/common.txt",
                "mtlx_libraries/stale.mtlx", *(f"wheels/{n}" for n in wheels.values())):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("")
    (root / "blender_manifest.toml").write_text((ROOT / "blender_manifest.toml").read_text())
    stage = tmp_path / "stage"
    build_script.stage_tree(root, stage, MANIFEST, ["linux-x64"], wheels, (_fake_materialx_wheel(tmp_path), "1.39.5"))
    staged = tomllib.loads((stage / "blender_manifest.toml").read_text())
    linux = sorted({wheels[("linux-x64", py)] for py in build_script.PYTHON_VERSIONS})
    assert staged["platforms"] == ["linux-x64"] and len(staged["wheels"]) == len(build_script.PYTHON_VERSIONS)
    assert sorted(p.name for p in (stage / "wheels").iterdir()) == linux
    for skipped in ("tests", "bench", "scripts", "out", ".venv", ".git", ".ci", "requirements"):
        assert not (stage / skipped).exists(), skipped
    assert (stage / "__init__.py").is_file() and (stage / "mtlx_core").is_dir()
    libraries = stage / build_script.LIBRARIES_DIR
    assert not (libraries / "stale.mtlx").exists()  # always unpacked afresh, never copied from the work tree
    assert (libraries / "stdlib" / "stdlib_defs.mtlx").is_file() and (libraries / "pbrlib" / "genosl").is_dir()
    assert (libraries / "VERSION").read_text() == "1.39.5\n"
    assert (libraries / "LICENSE").read_text().startswith("Apache License")
    assert "Apache-2.0" in (libraries / "SOURCE.txt").read_text()
    assert not (ROOT / build_script.LIBRARIES_DIR).exists()  # never in the work tree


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


def test_zip_holds_the_extension_its_own_wheels_and_the_materialx_libraries(linux_zip):
    zf = zipfile.ZipFile(linux_zip)
    names = zf.namelist()
    assert "__init__.py" in names and "blender_manifest.toml" in names
    assert "addon/__init__.py" in names and "mtlx_core/read.py" in names
    wheels = sorted(n for n in names if n.endswith(".whl"))
    assert all("manylinux" in w and w.startswith("wheels/lxml-") for w in wheels)
    assert {py for w in wheels for py in build_script.wheel_pythons(w)} == set(build_script.PYTHON_VERSIONS)
    assert len(wheels) == len(build_script.PYTHON_VERSIONS)
    for left_out in ("tests/", "bench/", "scripts/", "out/", ".ci/", ".git/", ".venv/", "requirements/"):
        assert not any(n.startswith(left_out) for n in names), left_out
    assert "addon/build.py" not in names
    assert not any("__pycache__" in n or n.endswith(".exr") for n in names)
    # MaterialX's data libraries, at the package root beside __init__.py, with their version and licence.
    mx_version = build_script.pinned_version(ROOT / "requirements.txt", "materialx")
    assert zf.read("mtlx_libraries/VERSION").decode() == f"{mx_version}\n"
    assert b"Apache License" in zf.read("mtlx_libraries/LICENSE")
    for path in ("stdlib/stdlib_defs.mtlx", "pbrlib/pbrlib_defs.mtlx", "bxdf/standard_surface.mtlx"):
        assert f"mtlx_libraries/{path}" in names, path


def test_zip_passes_blenders_validator(linux_zip):
    proc = subprocess.run([sys.executable, str(BLENDER_EXT), "validate", str(linux_zip)], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


# Runs in the clean subprocess: install, enable, import, (export), report as JSON.
_INSTALL_SCRIPT = r"""
import json, os, sys
shim, zip_path, samples, workdir, ext_id = sys.argv[1:6]
sys.path.insert(0, shim)
out = {"sys_path": list(sys.path)}
try:
    import lxml
    out["lxml_before_install"] = lxml.__file__
except ImportError:
    out["lxml_before_install"] = None
import bpy
out["blender"] = list(bpy.app.version)
out["install"] = sorted(bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True))
module = "bl_ext.user_default." + ext_id
out["enabled"] = module in bpy.context.preferences.addons
# Enabling must stay cheap: neither the core nor lxml is loaded until an operator runs.
out["heavy_at_enable"] = sorted(m for m in sys.modules if m == "lxml" or m.startswith(module + ".mtlx_core"))
out["site_packages"] = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local", "lib",
                                    "python{}.{}".format(*sys.version_info[:2]), "site-packages")
out["extension_dir"] = os.path.join(bpy.utils.user_resource("EXTENSIONS"), "user_default", ext_id)
out["libraries_version"] = open(os.path.join(out["extension_dir"], "mtlx_libraries", "VERSION")).read().strip()


def group_nesting(names):
    # {group: sorted names of the node groups its group nodes instance}
    return {name: sorted(n.node_tree.name for n in bpy.data.node_groups[name].nodes
                         if n.bl_idname == "ShaderNodeGroup" and n.node_tree is not None) for name in names}


# The nested material: a standard_surface reading a nodegraph nested in a nodegraph.
before = set(bpy.data.node_groups.keys())
materials_before = set(bpy.data.materials.keys())
mesh = bpy.data.meshes.new("probe")
probe = bpy.data.objects.new("probe", mesh)
bpy.context.scene.collection.objects.link(probe)
bpy.context.view_layer.objects.active = probe
out["import_material"] = sorted(bpy.ops.import_scene.materialx(
    filepath=os.path.join(samples, "nested_material.mtlx"), assign_to_object="probe"))
out["material_groups"] = group_nesting(sorted(set(bpy.data.node_groups.keys()) - before))
out["new_materials"] = sorted(set(bpy.data.materials.keys()) - materials_before)
out["assigned"] = probe.active_material.name if probe.active_material else None
mat = bpy.data.materials.get("M_nested")
out["material_group_nodes"] = sorted(n.node_tree.name for n in mat.node_tree.nodes
                                     if n.bl_idname == "ShaderNodeGroup" and n.node_tree) if mat else []
# The nested seed: four kinds of nested connection.
before = set(bpy.data.node_groups.keys())
out["import"] = sorted(bpy.ops.import_scene.materialx(filepath=os.path.join(samples, "nested_seed.mtlx")))
out["new_groups"] = sorted(set(bpy.data.node_groups.keys()) - before)
import lxml.etree
out["lxml"] = lxml.__file__
out["lxml_etree"] = lxml.etree.__file__
out["modules"] = {m: getattr(sys.modules[m], "__file__", None) for m in sorted(sys.modules)
                  if m.startswith(module + ".")}
if hasattr(bpy.types, "EXPORT_SCENE_OT_materialx"):
    target = os.path.join(workdir, "exported.mtlx")
    props = bpy.ops.export_scene.materialx.get_rna_type().properties.keys()
    kwargs = {"filepath": target}
    if "selection" in props:
        kwargs["selection"] = "ACTIVE_MATERIAL"
    bpy.context.view_layer.objects.active = probe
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


@pytest.mark.parametrize("bpy_version", [BPY_VERSION], ids=lambda v: f"bpy-{v}")
def test_installed_extension_imports_with_its_bundled_lxml(linux_zip, tmp_path, bpy_version):
    user = tmp_path / "blender_user"
    env = {"BLENDER_USER_RESOURCES": str(user / "resources"), "BLENDER_USER_CONFIG": str(user / "config"),
           "BLENDER_USER_SCRIPTS": str(user / "scripts"), "HOME": str(user), "PATH": "/usr/bin:/bin"}
    # -I: no PYTHON* variables, no user site; -S: no site-packages at all (so not the venv's lxml).
    cmd = [sys.executable, "-I", "-S", "-c", _INSTALL_SCRIPT, str(_shim(tmp_path / "shim")), str(linux_zip),
           str(SAMPLES), str(tmp_path), EXT_ID]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env, cwd=tmp_path, timeout=300)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT "):])
    assert ".".join(map(str, out["blender"])) == bpy_version
    assert out["lxml_before_install"] is None, "the venv's lxml leaked into the clean interpreter"
    assert not any("site-packages" in p for p in out["sys_path"])
    assert out["install"] == ["FINISHED"] and out["enabled"]
    assert out["heavy_at_enable"] == []
    site = Path(out["site_packages"]).resolve()
    assert Path(out["lxml"]).resolve().is_relative_to(site), out["lxml"]
    assert Path(out["lxml_etree"]).resolve().is_relative_to(site), out["lxml_etree"]
    # The wheel for this Blender's own Python was the one installed.
    assert "cpython-{}{}".format(*sys.version_info[:2]) in Path(out["lxml_etree"]).name, out["lxml_etree"]
    assert str(user) in out["site_packages"]
    ext_dir = Path(out["extension_dir"]).resolve()
    assert out["libraries_version"] == build_script.pinned_version(ROOT / "requirements.txt", "materialx")
    # Every module of the add-on came from the installed extension (none from this work tree).
    assert f"bl_ext.user_default.{EXT_ID}.mtlx_core.read" in out["modules"]
    outside = {m: f for m, f in out["modules"].items() if f and not Path(f).resolve().is_relative_to(ext_dir)}
    assert not outside, outside
    # samples/nested_material.mtlx: nested groups, the child instanced inside its parent, the material using it.
    assert out["import_material"] == ["FINISHED"]
    assert "shadingNG/colorNG" in out["material_groups"].get("shadingNG", []), out["material_groups"]
    assert "shadingNG/colorNG" in out["material_groups"]
    assert "M_nested" in out["new_materials"] and out["assigned"] == "M_nested"
    assert "shadingNG" in out["material_group_nodes"]
    assert out["import"] == ["FINISHED"]
    assert {"parentNG", "parentNG/childNG"} <= set(out["new_groups"])
    if "export" in out:
        assert out["export"] == ["FINISHED"]
        assert 'name="M_nested"' in out["exported_text"] and "<nodegraph" in out["exported_text"]
