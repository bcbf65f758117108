"""The add-on's user interface, headless: registration, drag and drop, the import log, preferences, the shader
editor panel, undo, and imports that fail leaving bpy.data exactly as it was."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path
from types import SimpleNamespace

import pytest

from tests.bpy.harness import ROOT, bridge, one_node_document, reset_blender

pytestmark = pytest.mark.bpy
SAMPLES = ROOT / "samples"


def own_classes() -> list:
    bridge()
    from mtlx_bridge.addon.blender import operators_import as operators
    from mtlx_bridge.addon.blender import preferences, ui

    return [*preferences.classes, *operators.classes, *ui.classes]


WARNING_DOC = one_node_document("frobnicate", "float", {})  # no definition: a placeholder and warnings
BROKEN_DOC = textwrap.dedent("""\
    <?xml version="1.0"?>
    <materialx version="1.39">
      <nodegraph name="G">
        <output name="out" type="float" nodename="missing" />
      </nodegraph>
    </materialx>
    """)
LIBRARY_DOC = textwrap.dedent("""\
    <?xml version="1.0"?>
    <materialx version="1.39">
      <nodedef name="ND_twice_float" node="twice">
        <input name="in" type="float" value="0" />
        <output name="out" type="float" />
      </nodedef>
      <nodegraph name="NG_twice_float" nodedef="ND_twice_float">
        <multiply name="m" type="float">
          <input name="in1" type="float" interfacename="in" />
          <input name="in2" type="float" value="2" />
        </multiply>
        <output name="out" type="float" nodename="m" />
      </nodegraph>
    </materialx>
    """)
USES_LIBRARY_DOC = one_node_document("twice", "float", {"in": ("float", "0.25")})


@pytest.fixture()
def fresh(addon):
    reset_blender()
    return addon


@pytest.fixture()
def prefs(addon):
    """Preferences as Blender holds them for an enabled add-on (an entry in preferences.addons)."""
    import bpy
    from mtlx_bridge.addon.blender.preferences import ROOT_PACKAGE, preferences

    entry = bpy.context.preferences.addons.new()
    entry.module = ROOT_PACKAGE
    yield preferences(bpy.context)
    bpy.context.preferences.addons.remove(entry)


def _write(folder: Path, name: str, text: str) -> str:
    path = folder / name
    path.write_text(text)
    return str(path)


def _snapshot() -> dict[str, list[str]]:
    """Every datablock name in bpy.data, per collection."""
    import bpy

    out = {}
    for attr in dir(bpy.data):
        coll = getattr(bpy.data, attr, None)
        if isinstance(coll, bpy.types.bpy_prop_collection):
            out[attr] = sorted(coll.keys())
    return out


def _mesh_object(name: str = "Cube"):
    import bpy

    obj = bpy.data.objects.new(name, bpy.data.meshes.new(name))
    bpy.context.scene.collection.objects.link(obj)
    return obj


# -- registration ----------------------------------------------------------------------------------------------
def test_registration_adds_classes_and_menu_entries(addon):
    import bpy
    from mtlx_bridge.addon.blender import operators_import as operators

    assert len(own_classes()) == 7
    for cls in own_classes():
        assert cls.is_registered, cls
    assert hasattr(bpy.types, "IMPORT_SCENE_OT_materialx") and hasattr(bpy.types, "NODE_PT_materialx")
    assert operators.menu_import in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()


def test_register_unregister_register_again(addon):
    import bpy

    addon.unregister()
    assert not any(cls.is_registered for cls in own_classes())
    from mtlx_bridge.addon.blender import operators_import as operators

    assert operators.menu_import not in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
    addon.register()
    assert all(cls.is_registered for cls in own_classes())


def test_export_operators_register_only_with_their_module(addon):
    import importlib.util

    import bpy

    present = importlib.util.find_spec("mtlx_bridge.addon.blender.operators_export") is not None
    assert hasattr(bpy.types, "EXPORT_SCENE_OT_materialx") is present
    assert hasattr(bpy.types, "NODE_OT_materialx_publish_definition") is present
    if present:
        from mtlx_bridge.addon.blender import operators_export

        assert operators_export.menu_export in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()


def test_file_handler_claims_mtlx_and_zip_packages_for_the_import_operator(addon):
    import bpy

    handler = bpy.types.MATERIALX_FH_mtlx
    assert handler.bl_file_extensions == ".mtlx;.zip"
    assert handler.bl_import_operator == "import_scene.materialx"
    assert issubclass(handler, bpy.types.FileHandler)


@pytest.mark.parametrize(("area", "region", "tree_type", "accepted"), [
    ("VIEW_3D", "WINDOW", None, True),
    ("NODE_EDITOR", "WINDOW", "ShaderNodeTree", True),
    ("NODE_EDITOR", "WINDOW", "GeometryNodeTree", False),
    ("VIEW_3D", "HEADER", None, False),
    ("PROPERTIES", "WINDOW", None, False),
])
def test_file_handler_poll_drop(addon, area, region, tree_type, accepted):
    import bpy

    context = SimpleNamespace(area=SimpleNamespace(type=area), region=SimpleNamespace(type=region),
                              space_data=SimpleNamespace(type=area, tree_type=tree_type))
    assert bpy.types.MATERIALX_FH_mtlx.poll_drop(context) is accepted
    assert not bpy.types.MATERIALX_FH_mtlx.poll_drop(SimpleNamespace(area=None, region=None, space_data=None))


# -- landing: drop on an object, drop on a shader editor --------------------------------------------------------
def test_drop_on_object_assigns_the_imported_material(fresh):
    import bpy

    cube = _mesh_object("Cube")
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_material.mtlx"),
                                          assign_to_object="Cube") == {"FINISHED"}
    assert cube.active_material is not None and cube.active_material.name == "M_nested"
    assert len(cube.material_slots) == 1


def test_drop_on_object_replaces_only_the_active_slot(fresh):
    import bpy

    cube = _mesh_object("Cube")
    first, second = bpy.data.materials.new("first"), bpy.data.materials.new("second")
    cube.data.materials.append(first)
    cube.data.materials.append(second)
    cube.active_material_index = 1
    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_material.mtlx"), assign_to_object="Cube")
    assert [s.material.name for s in cube.material_slots] == ["first", "M_nested"]


def test_drop_on_object_without_material_slots_keeps_the_import(fresh):
    import bpy

    empty = bpy.data.objects.new("Empty", None)
    bpy.context.scene.collection.objects.link(empty)
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_material.mtlx"),
                                          assign_to_object="Empty") == {"FINISHED"}
    assert "M_nested" in bpy.data.materials
    assert len(empty.material_slots) == 0


def test_drop_on_shader_editor_places_the_graph(fresh):
    import bpy

    mat = bpy.data.materials.new("Target")
    if mat.node_tree is None:  # 5.0 gives new materials a tree; use_nodes is deprecated
        mat.use_nodes = True
    before = set(mat.node_tree.nodes.keys())
    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"), target_tree="material:Target",
                                   drop_location=(120.0, -40.0))
    added = [n for n in mat.node_tree.nodes if n.name not in before]
    assert len(added) == 1 and added[0].bl_idname == "ShaderNodeGroup"
    assert added[0].node_tree == bpy.data.node_groups["parentNG"]
    assert tuple(added[0].location) == pytest.approx((120.0, -40.0))
    assert mat.node_tree.nodes.active == added[0]


def test_invoke_with_a_file_runs_the_drop_path(fresh):
    """What a drop does: invoke with filepath set (the options popup runs straight through in background)."""
    import bpy

    assert bpy.ops.import_scene.materialx("INVOKE_DEFAULT", filepath=str(SAMPLES / "nested_seed.mtlx")) \
        == {"FINISHED"}
    assert "parentNG" in bpy.data.node_groups


def test_tree_reference_round_trips(fresh):
    import bpy
    from mtlx_bridge.addon.blender.operators_import import resolve_tree, tree_reference

    mat = bpy.data.materials.new("M")
    if mat.node_tree is None:  # 5.0 gives new materials a tree; use_nodes is deprecated
        mat.use_nodes = True
    group = bpy.data.node_groups.new("G", "ShaderNodeTree")
    geo = bpy.data.node_groups.new("Geo", "GeometryNodeTree")
    assert tree_reference(SimpleNamespace(edit_tree=mat.node_tree, id=mat)) == "material:M"
    assert tree_reference(SimpleNamespace(edit_tree=group, id=mat)) == "group:G"
    assert tree_reference(SimpleNamespace(edit_tree=geo, id=None)) == ""
    assert resolve_tree("material:M") == mat.node_tree
    assert resolve_tree("group:G") == group
    assert resolve_tree("group:nope") is None and resolve_tree("bogus") is None


def _viewport():
    """A 100x100 perspective view from (0, 0, 10) looking down -Z, as a 3D viewport region sees it."""
    from mathutils import Matrix

    near, far = 0.1, 100.0
    proj = Matrix(((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)),
                   (0, 0, -1, 0)))
    view = Matrix.Translation((0, 0, -10))
    region = SimpleNamespace(type="WINDOW", width=100, height=100)
    rv3d = SimpleNamespace(is_perspective=True, view_matrix=view, perspective_matrix=proj @ view,
                           view_perspective="PERSP")
    return region, rv3d


def _plane(name: str):
    import bpy

    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [], [(0, 1, 2, 3)])
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


@pytest.mark.parametrize(("mouse", "expected"), [((50, 50), "Plane"), ((2, 2), "Other")])
def test_drop_in_viewport_aims_at_the_object_under_the_cursor(fresh, mouse, expected):
    import bpy
    from mtlx_bridge.addon.blender.operators_import import IMPORT_SCENE_OT_materialx

    _plane("Plane")
    other = _mesh_object("Other")  # active, and nowhere near the ray: the fallback when the drop hits nothing
    region, rv3d = _viewport()
    context = SimpleNamespace(area=SimpleNamespace(type="VIEW_3D"), region=region, region_data=rv3d,
                              scene=bpy.context.scene, evaluated_depsgraph_get=bpy.context.evaluated_depsgraph_get,
                              active_object=other)
    op = SimpleNamespace(assign_to_object="", target_tree="", drop_location=(0.0, 0.0))
    IMPORT_SCENE_OT_materialx.aim_drop(op, context, SimpleNamespace(mouse_region_x=mouse[0], mouse_region_y=mouse[1]))
    assert op.assign_to_object == expected
    assert op.target_tree == ""


def test_drop_in_shader_editor_aims_at_the_edited_tree(fresh):
    import bpy
    from mtlx_bridge.addon.blender.operators_import import IMPORT_SCENE_OT_materialx

    mat = bpy.data.materials.new("Target")
    if mat.node_tree is None:
        mat.use_nodes = True
    space = SimpleNamespace(type="NODE_EDITOR", edit_tree=mat.node_tree, id=mat, cursor_location=(30.0, 40.0))
    context = SimpleNamespace(area=SimpleNamespace(type="NODE_EDITOR"), space_data=space)
    op = SimpleNamespace(assign_to_object="", target_tree="", drop_location=(0.0, 0.0))
    IMPORT_SCENE_OT_materialx.aim_drop(op, context, SimpleNamespace(mouse_region_x=0, mouse_region_y=0))
    assert op.target_tree == "material:Target" and tuple(op.drop_location) == (30.0, 40.0)
    assert op.assign_to_object == ""


# -- the report line and the import log ------------------------------------------------------------------------
def test_warnings_go_to_a_text_named_after_the_file(fresh, tmp_path):
    import bpy
    from mtlx_bridge.addon.blender.operators_import import LOG_PROP, log_warnings

    path = _write(tmp_path, "odd.mtlx", WARNING_DOC)
    assert bpy.ops.import_scene.materialx(filepath=path) == {"FINISHED"}
    log = bpy.data.texts["odd.mtlx import log"]
    warnings = log_warnings(log)
    assert len(warnings) >= 1 and all("frobnicate" in w for w in warnings)
    assert "unsupported nodes" in log.as_string() and "G/n" in log.as_string()
    assert bpy.data.node_groups["G"][LOG_PROP] == log.name
    # A second import of the same file refreshes that text instead of adding "odd.mtlx import log.001".
    bpy.ops.import_scene.materialx(filepath=path)
    assert [t.name for t in bpy.data.texts if "import log" in t.name] == ["odd.mtlx import log"]
    assert len(log_warnings(log)) == len(warnings)


def test_clean_import_writes_no_log(fresh):
    import bpy

    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    assert not [t for t in bpy.data.texts if t.name.endswith("import log")]


def test_summary_is_one_line():
    bridge()
    from mtlx_bridge.addon.blender.operators_import import FileOutcome, RunSummary
    from mtlx_bridge.addon.context import ImportReport

    report = ImportReport(file="/x/a.mtlx", materials=["M"], node_groups=["G", "G/c"], nodes=7, max_depth=2,
                          warnings=["w1", "w2", "w3"], unsupported=[{"category": "foo"}])
    summary = RunSummary([FileOutcome("/x/a.mtlx", report, result=object(), log="a.mtlx import log"),
                          FileOutcome("/x/b.mtlx", ImportReport(file="/x/b.mtlx", errors=["e1", "e2"]))])
    level, line = summary.line()
    assert level == "WARNING" and "\n" not in line
    assert "3 warning(s)" in line and "'a.mtlx import log'" in line and "1 unsupported" in line
    assert "b.mtlx not imported: e1 (+1 more" in line
    level, line = RunSummary([FileOutcome("/x/b.mtlx", ImportReport(file="/x/b.mtlx", errors=["e1"]))]).line()
    assert level == "ERROR" and line == "b.mtlx not imported: e1"


# -- progress --------------------------------------------------------------------------------------------------
def test_progress_is_passed_to_an_importer_that_takes_it(fresh, monkeypatch):
    import bpy
    from mtlx_bridge.addon.blender import operators_import as operators
    from mtlx_bridge.addon.context import ImportReport
    from mtlx_bridge.addon.imp import pipeline as importer

    seen = []

    def fake_import(path, options=None, progress=None):
        for step in (0.0, 0.5, 1.0):
            progress(step, f"step {step}")
            seen.append(step)
        return ImportReport(file=path, errors=["stop"]), None

    monkeypatch.setattr(importer, "import_materialx", fake_import)
    with operators.Progress(bpy.context, files=2) as progress:
        operators.run_importer("/x/a.mtlx", None, progress.for_file(1, "a.mtlx"))
        assert progress.last == (1.0, "step 1.0")  # second of two files, finished
    assert seen == [0.0, 0.5, 1.0]


def test_progress_brackets_an_importer_without_a_callback(fresh, monkeypatch):
    import bpy
    from mtlx_bridge.addon.blender import operators_import as operators
    from mtlx_bridge.addon.context import ImportReport
    from mtlx_bridge.addon.imp import pipeline as importer

    monkeypatch.setattr(importer, "import_materialx", lambda path, options=None: (ImportReport(file=path), None))
    with operators.Progress(bpy.context, files=1) as progress:
        operators.run_importer("/x/a.mtlx", None, progress.for_file(0, "a.mtlx"))
        assert progress.last == (1.0, "done")


# -- preferences -> options ------------------------------------------------------------------------------------
def test_preferences_build_the_import_options(fresh, prefs, tmp_path):
    import bpy
    from mtlx_bridge.addon.blender.preferences import import_options_from
    from mtlx_bridge.addon.context import ImportOptions

    lib, tex = tmp_path / "lib", tmp_path / "tex"
    for folder in (str(lib), "", str(lib) + "/"):
        prefs.library_paths.add().path = folder
    prefs.texture_paths.add().path = str(tex)
    options = import_options_from(SimpleNamespace(strict=True), bpy.context)
    assert options == ImportOptions(search_paths=(str(lib),), texture_paths=(str(tex),), strict=True)
    assert import_options_from(SimpleNamespace(), bpy.context).strict is False


def test_import_options_without_preferences(fresh):
    import bpy
    from mtlx_bridge.addon.blender.preferences import import_options_from, preferences
    from mtlx_bridge.addon.context import ImportOptions

    assert preferences(bpy.context) is None
    assert import_options_from(SimpleNamespace(strict=False), bpy.context) == ImportOptions()


def test_library_folder_from_preferences_reaches_the_import(fresh, prefs, tmp_path):
    import bpy

    lib = tmp_path / "lib"
    lib.mkdir()
    _write(lib, "twice.mtlx", LIBRARY_DOC)
    doc = _write(tmp_path, "uses.mtlx", USES_LIBRARY_DOC)
    again = _write(tmp_path, "again.mtlx", USES_LIBRARY_DOC)
    bpy.ops.import_scene.materialx(filepath=doc)
    assert "uses.mtlx import log" in bpy.data.texts  # without the folder: unsupported, a placeholder
    assert "mx/ND_twice_float" not in bpy.data.node_groups
    # (no factory reset here: it would free the preferences this test holds)
    prefs.library_paths.add().path = str(lib)
    bpy.ops.import_scene.materialx(filepath=again)
    assert "mx/ND_twice_float" in bpy.data.node_groups
    assert "again.mtlx import log" not in bpy.data.texts


TEXTURE_DOC = textwrap.dedent("""\
    <?xml version="1.0"?>
    <materialx version="1.39">
      <nodegraph name="G">
        <image name="img" type="color3">
          <input name="file" type="filename" value="only_in_pref.png" />
        </image>
        <output name="out" type="color3" nodename="img" />
      </nodegraph>
    </materialx>
    """)


def test_texture_folder_from_preferences_reaches_the_build(fresh, prefs, tmp_path):
    """A texture found only in a "Texture Folders" preference folder is the one loaded (the preference once
    stopped half-way: the build hooks never saw the options)."""
    import bpy

    tex = tmp_path / "textures"
    tex.mkdir()
    image = bpy.data.images.new("seed", 2, 2)
    image.pixels[:] = [0.25, 0.5, 0.75, 1.0] * 4
    image.filepath_raw = str(tex / "only_in_pref.png")
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)
    (tmp_path / "docs").mkdir()
    doc = _write(tmp_path / "docs", "tex.mtlx", TEXTURE_DOC)
    prefs.texture_paths.add().path = str(tex)
    assert bpy.ops.import_scene.materialx(filepath=doc) == {"FINISHED"}
    loaded = [i for i in bpy.data.images if i.get("mtlx_file") == "only_in_pref.png"]
    assert len(loaded) == 1
    assert Path(bpy.path.abspath(loaded[0].filepath)).resolve() == (tex / "only_in_pref.png").resolve()
    assert tuple(loaded[0].size) == (2, 2) and abs(loaded[0].pixels[1] - 0.5) < 0.01  # the file itself was read
    assert "tex.mtlx import log" not in bpy.data.texts  # no "image file not found" warning


def test_preferences_build_the_export_options(fresh, prefs, tmp_path):
    import bpy
    from mtlx_bridge.addon.blender.preferences import export_defaults, export_options_from

    @dataclasses.dataclass(frozen=True)
    class Options:  # the shape of exporter.ExportOptions
        surface: str = "open_pbr"
        flatten: bool = False
        search_paths: tuple[str, ...] = ()
        backup: bool = False

    class FakeOperator:
        """An operator whose `surface` the user set and whose `flatten` is left at its default."""

        surface, flatten, backup = "open_pbr", False, True

        class properties:  # noqa: N801 (mirrors bpy's OperatorProperties)
            bl_rna = SimpleNamespace(properties={"surface": 0, "flatten": 0, "backup": 0})

            @staticmethod
            def is_property_set(name):
                return name == "surface"

    prefs.export_surface = "standard"
    prefs.export_flatten = True
    prefs.library_paths.add().path = str(tmp_path)
    assert export_defaults(bpy.context).surface == "standard"
    options = export_options_from(FakeOperator(), bpy.context, Options)
    assert options == Options(surface="open_pbr", flatten=True, search_paths=(str(tmp_path),), backup=True)


def test_preference_folder_operators(fresh, prefs):
    import bpy

    bpy.ops.materialx.path_add(kind="TEXTURE")
    bpy.ops.materialx.path_add(kind="TEXTURE")
    assert len(prefs.texture_paths) == 2
    bpy.ops.materialx.path_remove(kind="TEXTURE", index=0)
    assert len(prefs.texture_paths) == 1 and len(prefs.library_paths) == 0


# -- the shader editor panel -----------------------------------------------------------------------------------
class FakeLayout:
    """Records what a draw function puts in the layout."""

    def __init__(self):
        self.labels: list[str] = []
        self.operators: list[tuple[str, SimpleNamespace]] = []

    def label(self, text="", icon="NONE"):
        self.labels.append(text)

    def operator(self, idname, text="", icon="NONE"):
        props = SimpleNamespace(bl_rna=SimpleNamespace(properties={"selection": 0, "node_group": 0}))
        self.operators.append((idname, props))
        return props

    def column(self, **_kw):
        return self

    def box(self):
        return self

    def row(self, **_kw):
        return self


def _editor(tree, owner=None):
    return SimpleNamespace(space_data=SimpleNamespace(type="NODE_EDITOR", tree_type="ShaderNodeTree", edit_tree=tree,
                                                      id=owner))


def test_panel_poll(addon):
    import bpy

    panel = bpy.types.NODE_PT_materialx
    assert panel.bl_space_type == "NODE_EDITOR" and panel.bl_region_type == "UI" and panel.bl_category == "MaterialX"
    assert panel.poll(SimpleNamespace(space_data=SimpleNamespace(type="NODE_EDITOR", tree_type="ShaderNodeTree")))
    assert not panel.poll(SimpleNamespace(space_data=SimpleNamespace(type="NODE_EDITOR",
                                                                     tree_type="GeometryNodeTree")))
    assert not panel.poll(SimpleNamespace(space_data=None))


def test_panel_describes_the_selected_group(fresh, tmp_path):
    import bpy
    from mtlx_bridge.addon.blender.ui import panel_target

    bpy.ops.import_scene.materialx(filepath=_write(tmp_path, "odd.mtlx", WARNING_DOC))
    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    parent, child = bpy.data.node_groups["parentNG"], bpy.data.node_groups["parentNG/childNG"]
    for node in parent.nodes:
        node.select = False
    assert panel_target(_editor(parent)) == ("group", parent)  # editing the group itself
    parent.nodes.active = parent.nodes["childNG"]
    parent.nodes["childNG"].select = True
    assert panel_target(_editor(parent)) == ("group", child)  # its selected group node wins
    layout = FakeLayout()
    bpy.types.NODE_PT_materialx.draw(SimpleNamespace(layout=layout), _editor(parent))
    assert "Name path: parentNG/childNG" in layout.labels
    assert any(label.startswith("Active node: parentNG/childNG") for label in layout.labels)

    layout = FakeLayout()
    bpy.types.NODE_PT_materialx.draw(SimpleNamespace(layout=layout), _editor(bpy.data.node_groups["G"]))
    assert "Name path: G" in layout.labels
    assert any("warning(s) in 'odd.mtlx import log'" in label for label in layout.labels)
    assert any("frobnicate" in label for label in layout.labels)


def test_panel_describes_a_material(fresh):
    import bpy
    from mtlx_bridge.addon.blender.ui import panel_target

    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_material.mtlx"))
    mat = bpy.data.materials["M_nested"]
    for node in mat.node_tree.nodes:
        node.select = False
    assert panel_target(_editor(mat.node_tree, mat)) == ("material", mat)
    layout = FakeLayout()
    bpy.types.NODE_PT_materialx.draw(SimpleNamespace(layout=layout), _editor(mat.node_tree, mat))
    assert "Material: M_nested" in layout.labels and "Name path: M_nested" in layout.labels


def test_panel_buttons_follow_the_export_operators(fresh, monkeypatch):
    import bpy
    from mtlx_bridge.addon.blender import ui

    bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    group = bpy.data.node_groups["parentNG"]
    monkeypatch.setattr(ui, "operator_available", lambda idname: True)
    layout = FakeLayout()
    ui.draw_panel(layout, _editor(group))
    assert [idname for idname, _ in layout.operators] == [ui.EXPORT_OPERATOR, ui.PUBLISH_OPERATOR]
    export_props, publish_props = (props for _, props in layout.operators)
    assert export_props.selection == "SELECTED_GROUP" and export_props.node_group == "parentNG"
    assert publish_props.node_group == "parentNG"
    monkeypatch.setattr(ui, "operator_available", lambda idname: False)
    layout = FakeLayout()
    ui.draw_panel(layout, _editor(group))
    assert layout.operators == []


def test_operator_available_tracks_registration(addon):
    import bpy
    from mtlx_bridge.addon.blender.ui import operator_available

    assert operator_available("import_scene.materialx")
    assert not operator_available("import_scene.no_such_thing")
    assert operator_available("export_scene.materialx") is hasattr(bpy.types, "EXPORT_SCENE_OT_materialx")


# -- undo and failure ------------------------------------------------------------------------------------------
def test_one_import_is_one_undo_step(fresh):
    import bpy

    bpy.ops.ed.undo_push(message="before the import")
    before = _snapshot()
    # undo=True: what Blender does for a menu or drop; a bare Python call pushes no undo step.
    assert bpy.ops.import_scene.materialx("EXEC_DEFAULT", True, filepath=str(SAMPLES / "nested_seed.mtlx")) \
        == {"FINISHED"}
    assert "parentNG" in bpy.data.node_groups
    bpy.ops.ed.undo()
    assert _snapshot() == before
    bpy.ops.ed.redo()
    assert {"parentNG", "parentNG/childNG"} <= set(bpy.data.node_groups.keys())


def test_document_with_errors_changes_nothing(fresh, tmp_path):
    import bpy

    bpy.ops.ed.undo_push(message="before the import")
    before = _snapshot()
    with pytest.raises(RuntimeError, match=r"bad\.mtlx not imported"):  # an ERROR report raises in Python
        bpy.ops.import_scene.materialx("EXEC_DEFAULT", True, filepath=_write(tmp_path, "bad.mtlx", BROKEN_DOC))
    assert _snapshot() == before
    assert not bpy.ops.ed.undo.poll()  # CANCELLED: no undo step was pushed


def test_missing_file_changes_nothing(fresh, tmp_path):
    before = _snapshot()
    import bpy

    with pytest.raises(RuntimeError, match="not imported"):
        bpy.ops.import_scene.materialx(filepath=str(tmp_path / "absent.mtlx"))
    assert _snapshot() == before


class _Exploding(dict):
    """Tree properties whose reading fails: the builder has made earlier trees and this tree's group by then."""

    def __init__(self, exc: BaseException):
        super().__init__()
        self.exc = exc

    def items(self):
        raise self.exc


@pytest.mark.parametrize("exc", [RuntimeError("boom in the middle of the build"), KeyboardInterrupt()])
def test_build_failing_half_way_is_rolled_back(fresh, monkeypatch, exc):
    import bpy
    from mtlx_bridge.addon.imp import pipeline as importer

    real = importer.plan_document

    def exploding_plan(doc, library):
        plan = real(doc, library)
        plan.trees[-1].props = _Exploding(exc)
        return plan

    monkeypatch.setattr(importer, "plan_document", exploding_plan)
    before = _snapshot()
    with pytest.raises(RuntimeError, match=r"nested_seed\.mtlx not imported"):
        bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx"))
    assert _snapshot() == before


def test_bug_after_the_import_still_leaves_an_undoable_import(fresh, monkeypatch):
    import bpy
    from mtlx_bridge.addon.blender import operators_import as operators

    def broken_log(report):
        raise ValueError("log bug")

    monkeypatch.setattr(operators, "write_log", broken_log)
    assert bpy.ops.import_scene.materialx(filepath=str(SAMPLES / "nested_seed.mtlx")) == {"FINISHED"}
    assert "parentNG" in bpy.data.node_groups


def test_several_files_in_one_run(fresh, tmp_path):
    import bpy

    files = [{"name": "nested_seed.mtlx"}, {"name": "nested_three_level.mtlx"}]
    assert bpy.ops.import_scene.materialx(directory=str(SAMPLES), files=files) == {"FINISHED"}
    assert {"parentNG", "topNG"} <= set(bpy.data.node_groups.keys())


def test_one_bad_file_among_several_keeps_the_good_ones(fresh, tmp_path):
    import bpy

    _write(tmp_path, "bad.mtlx", BROKEN_DOC)
    _write(tmp_path, "good.mtlx", (SAMPLES / "nested_seed.mtlx").read_text())
    _write(tmp_path, "notes.txt", "not MaterialX")
    files = [{"name": "bad.mtlx"}, {"name": "notes.txt"}, {"name": "good.mtlx"}]
    # A WARNING report (not ERROR): the run imported something, so it is one undo step.
    assert bpy.ops.import_scene.materialx(directory=str(tmp_path), files=files) == {"FINISHED"}
    assert "parentNG" in bpy.data.node_groups and "G" not in bpy.data.node_groups
