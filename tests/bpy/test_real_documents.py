"""Real documents come through whole: what the user gets after an import, checked where the user sees it.

Saved files are reopened (in a fresh process, or after a factory reset), the command line runs as a subprocess,
and values are rendered. The documents are in tests/data/real (see its README); the port-type sweep generates
its own.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.bpy.harness import ROOT, bridge, clear_data, render_output, reset_blender

pytestmark = pytest.mark.bpy
SAMPLES = ROOT / "samples"
REAL = ROOT / "tests" / "data" / "real"
CLI = [sys.executable, str(ROOT / "addon" / "cli.py")]
TEXTURE = SAMPLES / "textures" / "checker.png"
_REOPEN = textwrap.dedent("""\
    import json, sys
    import bpy
    bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
    print("REOPENED " + json.dumps({
        "materials": sorted(m.name for m in bpy.data.materials),
        "node_groups": sorted(g.name for g in bpy.data.node_groups),
        "fake_users": sorted(b.name for b in [*bpy.data.materials, *bpy.data.node_groups] if b.use_fake_user),
    }))
    """)


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, check=False, cwd=cwd)


def reopen(blend: Path) -> dict:
    """What a saved .blend holds, read by a fresh Blender process."""
    proc = subprocess.run([sys.executable, "-c", _REOPEN, str(blend)], capture_output=True, text=True, check=False)
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("REOPENED ")), None)
    assert line is not None, proc.stdout[-2000:] + proc.stderr[-2000:]
    return json.loads(line[len("REOPENED "):])


def importer():
    bridge()
    from mtlx_bridge.addon.imp.pipeline import import_materialx

    return import_materialx


def copy_real(name: str, folder: Path, texture_as: str | None = None) -> Path:
    target = folder / Path(name).name
    shutil.copy(REAL / name, target)
    if texture_as:
        shutil.copy(TEXTURE, folder / texture_as)
    return target




# -- 1. the saved .blend holds what was imported ----------------------------------------------------------------
@pytest.mark.parametrize(("sample", "materials", "groups"), [
    ("nested_material.mtlx", ["M_nested"], ["shadingNG", "shadingNG/colorNG"]),
    ("nested_seed.mtlx", [], ["parentNG", "parentNG/childNG"]),  # a bare nodegraph document
])
def test_cli_import_saves_every_material_and_group(tmp_path, sample, materials, groups):
    out = tmp_path / "x.blend"
    proc = cli("import", SAMPLES / sample, "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    held = reopen(out)
    assert held["materials"] == materials
    assert set(groups) <= set(held["node_groups"])
    # What the user imported is kept on purpose; what it uses is kept by the use.
    assert set(held["fake_users"]) == {*materials, groups[0]}


def test_document_group_of_loose_nodes_survives_the_save(tmp_path):
    doc = tmp_path / "loose.mtlx"
    doc.write_text('<?xml version="1.0"?>\n<materialx version="1.39">\n'
                   '  <constant name="c" type="float"><input name="value" type="float" value="0.5" /></constant>\n'
                   '  <output name="out" type="float" nodename="c" />\n</materialx>\n')
    out = tmp_path / "loose.blend"
    assert cli("import", doc, "-o", out, cwd=tmp_path).returncode == 0
    assert "loose (document)" in reopen(out)["node_groups"]


def test_operator_import_survives_save_and_reload(addon, tmp_path):
    import bpy

    reset_blender()
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_material.mtlx")) == {"FINISHED"}
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx")) == {"FINISHED"}
    first = tmp_path / "ui.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(first), check_existing=False)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(first))
    assert "M_nested" in bpy.data.materials
    assert {"shadingNG", "shadingNG/colorNG", "parentNG", "parentNG/childNG"} <= set(bpy.data.node_groups.keys())
    # Saved again after the reload (nothing uses them yet): still there.
    second = tmp_path / "ui_again.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(second), check_existing=False)
    reset_blender()
    held = reopen(second)
    assert held["materials"] == ["M_nested"] and "parentNG" in held["node_groups"]


def test_export_with_nothing_to_export_exits_1_and_writes_nothing(tmp_path):
    import bpy

    reset_blender()
    empty = tmp_path / "empty.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(empty), check_existing=False)
    out = tmp_path / "nothing.mtlx"
    proc = cli("export", empty, "-o", out, cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "nothing to export" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_export_of_a_cli_import_still_writes_the_document(tmp_path):
    blend = tmp_path / "m.blend"
    assert cli("import", SAMPLES / "nested_material.mtlx", "-o", blend, cwd=tmp_path).returncode == 0
    out = tmp_path / "m.mtlx"
    proc = cli("export", blend, "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "M_nested" in out.read_text() and "shadingNG" in out.read_text()


# -- 2. names the file already holds ----------------------------------------------------------------------------
def test_second_import_keeps_both_and_says_which_names_changed(tmp_path):
    import bpy

    import_materialx = importer()
    from mtlx_bridge.addon.imp.pipeline import keep_imported

    reset_blender()
    _, first = import_materialx(str(SAMPLES / "nested_material.mtlx"))
    assert first.renamed == {}
    report, second = import_materialx(str(SAMPLES / "nested_material.mtlx"))
    keep_imported(first)  # what the CLI and the operator do for the user
    keep_imported(second)
    assert second.renamed == {"M_nested": "M_nested.001", "shadingNG": "shadingNG.001",
                              "shadingNG/colorNG": "shadingNG/colorNG.001"}
    assert report.materials == ["M_nested.001"]
    assert report.renamed == second.renamed
    # The second copy is wired to its own groups, not to the first import's.
    material = bpy.data.materials["M_nested.001"]
    used = {n.node_tree.name for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeGroup"}
    assert "shadingNG.001" in used and "shadingNG" not in used
    assert bpy.data.node_groups["shadingNG.001"].nodes["colorNG"].node_tree.name == "shadingNG/colorNG.001"
    path = tmp_path / "twice.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False)
    reset_blender()
    assert reopen(path)["materials"] == ["M_nested", "M_nested.001"]


def test_operator_says_which_names_changed(addon, capfd, tmp_path):
    import bpy
    from mtlx_bridge.addon.blender.operators_import import log_warnings

    reset_blender()
    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    capfd.readouterr()
    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    said = capfd.readouterr().out
    assert "'parentNG' as 'parentNG.001'" in said and "'parentNG/childNG' as 'parentNG/childNG.001'" in said
    assert "nested_seed.mtlx import log" not in bpy.data.texts  # renames alone are no warnings to log
    # With warnings to log, the log lists the renames too, apart from the warnings.
    path = copy_real("bindings.mtlx", tmp_path)
    bpy.ops.import_scene.materialx(filepath=str(path))
    bpy.ops.import_scene.materialx(filepath=str(path))
    text = bpy.data.texts["bindings.mtlx import log"]
    assert "G -> G.001" in text.as_string()
    assert len(log_warnings(text)) == 2 and not [w for w in log_warnings(text) if "G.001" in w]


def test_cli_report_carries_the_renames(tmp_path):
    report = tmp_path / "r.json"
    assert cli("import", SAMPLES / "nested_seed.mtlx", "-o", tmp_path / "s.blend", "--report", report,
               cwd=tmp_path).returncode == 0
    assert json.loads(report.read_text())["renamed"] == {}


# -- 3. no tracebacks -------------------------------------------------------------------------------------------
def test_filename_from_a_constant_a_dot_and_an_interface(tmp_path):
    import bpy

    path = copy_real("filename_from_node.mtlx", tmp_path, texture_as="grid.png")
    reset_blender()
    report, result = importer()(str(path))
    assert result is not None, report.errors
    for graph in ("fromConstant", "fromDot", "fromInterface"):
        image = next(n for n in bpy.data.node_groups[graph].nodes if n.get("mtlx_category") == "image")
        tex = image if image.bl_idname == "ShaderNodeTexImage" else next(
            n for n in image.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage")
        assert tex.image is not None, graph
        assert Path(bpy.path.abspath(tex.image.filepath)) == tmp_path / "grid.png", graph
    assert not [w for w in report.warnings if "not found" in w]


def test_filename_from_a_node_that_computes_it_is_a_warning(tmp_path):
    doc = tmp_path / "computed.mtlx"
    doc.write_text(textwrap.dedent("""\
        <?xml version="1.0"?>
        <materialx version="1.39">
          <nodegraph name="G">
            <pick_texture name="pick" type="filename" />
            <image name="img" type="color3">
              <input name="file" type="filename" nodename="pick" />
            </image>
            <output name="out" type="color3" nodename="img" />
          </nodegraph>
        </materialx>
        """))
    reset_blender()
    report, result = importer()(str(doc))
    assert result is not None, report.errors
    assert any(":6:" in w and "reads node 'pick'" in w for w in report.warnings), report.warnings


def test_render_of_a_definitions_only_document_is_a_message(tmp_path):
    out = tmp_path / "defs.blend"
    proc = cli("import", REAL / "definitions_only.mtlx", "-o", out, "--render", tmp_path / "defs.png", cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "nothing to render" in proc.stderr and "Traceback" not in proc.stderr
    assert out.is_file()  # the import itself worked: its .blend is written


# The sweep: every port type read from every kind of source, in a graph and at the document level.
SWEEP_VALUES = {
    "float": "0.5", "integer": "2", "boolean": "true", "color3": "0.1, 0.2, 0.3", "color4": "0.1, 0.2, 0.3, 1",
    "vector2": "0.1, 0.2", "vector3": "0.1, 0.2, 0.3", "vector4": "0.1, 0.2, 0.3, 0.4",
    "matrix33": "1, 0, 0, 0, 1, 0, 0, 0, 1", "matrix44": "1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1",
    "string": "closest", "filename": "grid.png", "surfaceshader": None,
}
SWEEP_SOURCES = ("value", "node", "constant", "nodegraph", "interface")


def _consumers(mtype: str, src: str) -> list[str]:
    """Nodes whose input of type `mtype` reads `src` (attributes of the connection or value)."""
    out = [f'<dot name="use_dot" type="{mtype}"><input name="in" type="{mtype}" {src} /></dot>']
    if mtype in ("float", "color3", "color4", "vector2", "vector3", "vector4"):
        out.append(f'<multiply name="use_mul" type="{mtype}"><input name="in1" type="{mtype}" {src} /></multiply>')
    if mtype in ("integer", "boolean"):
        out.append(f'<convert name="use_convert" type="float"><input name="in" type="{mtype}" {src} /></convert>')
    if mtype == "boolean":
        out.append(f'<ifequal name="use_if" type="float"><input name="value1" type="boolean" {src} />'
                   '<input name="in1" type="float" value="1" /></ifequal>')
    if mtype == "filename":
        out.append(f'<image name="use_image" type="color3"><input name="file" type="filename" {src} /></image>')
    if mtype in ("string", "integer"):
        port = "filtertype" if mtype == "string" else "frameoffset"
        out.append(f'<image name="use_image" type="color3"><input name="file" type="filename" value="grid.png" />'
                   f'<input name="{port}" type="{mtype}" {src} /></image>')
    if mtype in ("matrix33", "matrix44"):
        out.append(f'<transformmatrix name="use_tm" type="vector3"><input name="in" type="vector3" value="1, 0, 0" />'
                   f'<input name="mat" type="{mtype}" {src} /></transformmatrix>')
    return out


def _source_elements(mtype: str, kind: str) -> tuple[list[str], str]:
    """The elements a source needs beside the consumers, and the consumers' connection attributes."""
    value = SWEEP_VALUES[mtype]
    if mtype == "surfaceshader":
        producer = '<surface_unlit name="{n}" type="surfaceshader"><input name="emission" type="float" value="1" />' \
                   '</surface_unlit>'
    elif kind == "node":
        producer = f'<dot name="{{n}}" type="{mtype}"><input name="in" type="{mtype}" value="{value}" /></dot>'
    else:
        producer = f'<constant name="{{n}}" type="{mtype}"><input name="value" type="{mtype}" value="{value}" />' \
                   '</constant>'
    if kind == "value":
        return [], f'value="{value}"'
    if kind in ("node", "constant"):
        return [producer.format(n="src")], 'nodename="src"'
    if kind == "nodegraph":
        inner = producer.format(n="inner")
        return [f'<nodegraph name="child">{inner}<output name="o" type="{mtype}" nodename="inner" /></nodegraph>'], \
            'nodegraph="child" output="o"'
    default = f' value="{value}"' if value is not None else ""
    return [f'<input name="gi" type="{mtype}"{default} />'], 'interfacename="gi"'


def sweep_document(mtype: str, kind: str, scope: str) -> str:
    elements, src = _source_elements(mtype, kind)
    body = [*elements, *_consumers(mtype, src)]
    if mtype == "surfaceshader" and scope == "document":
        body.append(f'<surfacematerial name="use_mat" type="material"><input name="surfaceshader" '
                    f'type="surfaceshader" {src} /></surfacematerial>')
    outputs = [f'<output name="out_dot" type="{mtype}" nodename="use_dot" />']
    if kind != "value":
        outputs.append(f'<output name="out_direct" type="{mtype}" {src} />')
    if scope == "graph":
        inner = "\n    ".join([*body, *outputs])
        return f'<?xml version="1.0"?>\n<materialx version="1.39">\n  <nodegraph name="G">\n    {inner}\n' \
               '  </nodegraph>\n</materialx>\n'
    # Document level: interface inputs are the document's own, and outputs are document outputs.
    inner = "\n  ".join([*body, *outputs[:1]])
    return f'<?xml version="1.0"?>\n<materialx version="1.39">\n  {inner}\n</materialx>\n'


def sweep_cases():
    for mtype, value in SWEEP_VALUES.items():
        for kind in SWEEP_SOURCES:
            if value is None and kind in ("value", "constant"):
                continue  # a closure has no value and no constant
            for scope in ("graph", "document"):
                yield pytest.param(mtype, kind, scope, id=f"{mtype}-{kind}-{scope}")


@pytest.mark.parametrize(("mtype", "kind", "scope"), list(sweep_cases()))
def test_every_port_type_from_every_source_imports(tmp_path, mtype, kind, scope):
    path = tmp_path / f"sweep_{mtype}_{kind}_{scope}.mtlx"
    path.write_text(sweep_document(mtype, kind, scope))
    shutil.copy(TEXTURE, tmp_path / "grid.png")
    clear_data()
    report, result = importer()(str(path))  # must not raise
    assert report.errors == [], report.errors
    assert result is not None
    assert not [w for w in report.warnings if "Traceback" in w or "Error:" in w]


def test_sweep_string_values_reach_the_image(tmp_path):
    """The sweep's string and filename sources are followed to their values, not just survived."""
    import bpy

    shutil.copy(TEXTURE, tmp_path / "grid.png")
    for kind in SWEEP_SOURCES:
        path = tmp_path / f"string_{kind}.mtlx"
        path.write_text(sweep_document("string", kind, "graph"))
        clear_data()
        report, result = importer()(str(path))
        assert result is not None, report.errors
        image = bpy.data.node_groups["G"].nodes["use_image"]
        strings = json.loads(image["mtlx_strings"])
        assert strings["filtertype"]["value"] == "closest", kind
        tex = image if image.bl_idname == "ShaderNodeTexImage" else next(
            n for n in image.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage")
        assert tex.interpolation == "Closest", kind


# -- 4. upgrade on import ---------------------------------------------------------------------------------------
def test_legacy_document_is_upgraded_on_import():
    import bpy

    reset_blender()
    report, result = importer()(str(REAL / "legacy_138.mtlx"))
    assert result is not None, report.errors
    upgraded = report.info
    assert any("version 1.38 became 1.39" in line for line in upgraded), report.warnings
    assert report.unsupported == []  # ND_normalmap and channels= are 1.39 nodes now, not placeholders
    assert not [w for w in report.warnings if "not found" in w or "undeclared" in w or "not declared" in w]
    source = bpy.data.texts[report.source].as_string()
    assert 'version="1.39"' in source and "channels" not in source  # export starts from the upgraded document


# -- 5. recovery ------------------------------------------------------------------------------------------------
def test_bad_value_is_a_warning_and_the_input_keeps_its_default():
    reset_blender()
    report, result = importer()(str(REAL / "bad_value.mtlx"))
    assert result is not None, report.errors
    bad = [w for w in report.warnings if "0.1, 0.2, 0.3" in w]
    assert len(bad) == 1, report.warnings  # validation's line, not repeated by the plan
    assert f"{REAL / 'bad_value.mtlx'}:6: warning:" in bad[0] and "(G/m/in2)" in bad[0]
    # in2 keeps ND_multiply_float's default 1: out = 0.5 * 1 + 0.25.
    assert render_output(result, "G", "out").pixel(1, 1)[:3] == pytest.approx((0.75,) * 3, abs=1e-4)


def test_strict_makes_a_bad_value_an_error(tmp_path):
    bridge()
    from mtlx_bridge.addon.context import ImportOptions

    reset_blender()
    report, result = importer()(str(REAL / "bad_value.mtlx"), ImportOptions(strict=True))
    assert result is None and any(":6: error: invalid float value" in e for e in report.errors)
    proc = cli("import", REAL / "bad_value.mtlx", "-o", tmp_path / "x.blend", "--strict", cwd=tmp_path)
    assert proc.returncode == 1 and ":6: error: invalid float value" in proc.stderr
    assert not (tmp_path / "x.blend").exists()


def library_document(materials: int, bad: int) -> tuple[str, list[int]]:
    """A material library: `materials` standard_surface materials, `bad` of them with one unparsable value.
    Returns the text and the lines of the bad values."""
    lines = ['<?xml version="1.0"?>', '<materialx version="1.39">']
    bad_lines = []
    for i in range(materials):
        lines.append(f'  <standard_surface name="SR_{i}" type="surfaceshader">')
        if i % (materials // bad) == 0 and len(bad_lines) < bad:
            bad_lines.append(len(lines) + 1)
            lines.append('    <input name="base" type="float" value="0.8 0.8 0.8" />')
        else:
            lines.append('    <input name="base" type="float" value="0.8" />')
        lines.append(f'    <input name="base_color" type="color3" value="{i / materials:.3f}, 0.5, 0.5" />')
        lines.append("  </standard_surface>")
        lines.append(f'  <surfacematerial name="M_{i}" type="material">')
        lines.append(f'    <input name="surfaceshader" type="surfaceshader" nodename="SR_{i}" />')
        lines.append("  </surfacematerial>")
    lines.append("</materialx>")
    return "\n".join(lines) + "\n", bad_lines


def test_66_material_library_with_12_bad_values_imports_whole(tmp_path):
    text, bad_lines = library_document(66, 12)
    path = tmp_path / "library.mtlx"
    path.write_text(text)
    assert len(bad_lines) == 12
    out = tmp_path / "library.blend"
    proc = cli("import", path, "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    warned = [ln for ln in proc.stderr.splitlines() if "invalid float value" in ln]
    assert [int(ln.split(":")[1]) for ln in warned] == bad_lines
    assert len(reopen(out)["materials"]) == 66


# -- 6. what validation says reaches the import -----------------------------------------------------------------
def test_value_beside_a_connection_the_connection_wins():
    reset_blender()
    report, result = importer()(str(REAL / "bindings.mtlx"))
    assert result is not None, report.errors
    assert any("too many bindings" in w for w in report.warnings)
    assert any("binds no value or connection" in w for w in report.warnings)
    # (0.5 from the constant, not 0.25) * 2 + the add's default 0.
    assert render_output(result, "G", "out").pixel(1, 1)[:3] == pytest.approx((1.0,) * 3, abs=1e-4)


def test_normalmap_with_space_is_a_normal_map_not_a_placeholder():
    reset_blender()
    report, result = importer()(str(REAL / "normalmap_space.mtlx"))
    assert result is not None, report.errors
    assert report.unsupported == []
    assert [w for w in report.warnings if "'space'" in w and ":7:" in w]


def test_windows_absolute_path_is_looked_up_by_its_file_name(tmp_path):
    import bpy

    path = copy_real("windows_path.mtlx", tmp_path, texture_as="grid.png")
    reset_blender()
    report, result = importer()(str(path))
    assert result is not None, report.errors
    said = [w for w in report.warnings if "absolute Windows path" in w]
    assert len(said) == 1 and ":5:" in said[0] and "'grid.png'" in said[0]
    image = next(i for i in bpy.data.images if i.get("mtlx_file"))
    assert Path(bpy.path.abspath(image.filepath)) == tmp_path / "grid.png"
    assert not [w for w in report.warnings if f"{tmp_path}/D:" in w]  # never joined whole to the folder


def test_windows_absolute_path_missing_here_is_not_joined_to_the_folder(tmp_path):
    path = copy_real("windows_path.mtlx", tmp_path)
    reset_blender()
    report, result = importer()(str(path))
    assert result is not None, report.errors
    assert any("absolute Windows path" in w for w in report.warnings)
    assert not [w for w in report.warnings if f"{tmp_path}/D:" in w]


def test_missing_companion_library_is_named_and_the_search_path_fixes_it():
    bridge()
    from mtlx_bridge.addon.context import ImportOptions

    reset_blender()
    path = REAL / "companion" / "uses_companion.mtlx"
    report, result = importer()(str(path))
    assert result is None
    assert "'companion_defs.mtlx'" in report.errors[0] and "--search-path" in report.errors[0]
    report, result = importer()(str(path), ImportOptions(search_paths=(str(REAL / "companion" /
                                                                           "companion_defs.mtlx"),)))
    assert result is not None, report.errors
    assert report.unsupported == []
