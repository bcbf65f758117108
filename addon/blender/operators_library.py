"""File > Import > MaterialX Library: a folder or zip of MaterialX becomes an asset library .blend.

The conversion runs the headless ``library`` command (addon/tools/library_cli.py) in a separate process, so the
artist's open file is never touched and Blender stays responsive: a modal operator follows the command's
progress lines (``[done/total] …``) on the status bar and the window manager's progress cursor, and Esc stops
it. When the library is written, its folder can be added to Preferences > File Paths > Asset Libraries.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

CLI = Path(__file__).resolve().parents[1] / "cli.py"
PROGRESS = re.compile(r"^\[(\d+)/(\d+)\]")


def library_command(sources: list[str], output: str, jobs: int, previews: bool, catalogs: str,
                    pack_images: bool) -> list[str]:
    """The command line of the conversion: this Blender in background mode running addon/cli.py, or (bpy as a
    Python module, which has no Blender executable) this Python."""
    args = ["library", *sources, "-o", output, "--jobs", str(jobs), "--catalogs", catalogs]
    args += ["--previews"] if previews else []
    args += ["--pack-images"] if pack_images else []
    binary = bpy.app.binary_path
    if binary and Path(binary).name.lower().startswith("blender"):
        return [binary, "--background", "--python", str(CLI), "--", *args]
    return [sys.executable, str(CLI), *args]


def add_asset_library(folder: str, name: str) -> str:
    """Add `folder` to the preferences' asset libraries (once); the library's name."""
    libraries = bpy.context.preferences.filepaths.asset_libraries
    for lib in libraries:
        if os.path.normpath(bpy.path.abspath(lib.path)) == os.path.normpath(folder):
            return lib.name
    lib = libraries.new(name=name, directory=folder) if hasattr(libraries, "new") else None
    if lib is None:  # older API: the operator adds one named after the folder
        bpy.ops.preferences.asset_library_add(directory=folder)
        lib = libraries[-1]
    return lib.name


class IMPORT_SCENE_OT_materialx_library(bpy.types.Operator):  # noqa: N801 (Blender's naming rule)
    """Convert a folder or zip of MaterialX documents into an asset library .blend (in the background)"""

    bl_idname = "import_scene.materialx_library"
    bl_label = "Import MaterialX Library"
    bl_options = {"REGISTER"}  # noqa: RUF012 (Blender reads a set here)

    source: StringProperty(name="Source", subtype="FILE_PATH",  # type: ignore[valid-type]
                           description="A folder (searched recursively) or a .zip of MaterialX documents")
    output: StringProperty(name="Library File", subtype="FILE_PATH",  # type: ignore[valid-type]
                           description="The asset library .blend to write (a rerun converts only what changed)")
    jobs: IntProperty(name="Processes", default=max(1, (os.cpu_count() or 2) // 2), min=1,  # type: ignore[valid-type]
                      max=64, description="Conversion processes, each its own Blender")
    previews: BoolProperty(name="Previews", default=True,  # type: ignore[valid-type]
                           description="Render a small Cycles preview of every asset")
    catalogs: EnumProperty(name="Catalogs", default="folders", items=(  # type: ignore[valid-type]
        ("folders", "Folders", "One catalog per folder of the source"),
        ("files", "Files", "One catalog per document"),
        ("none", "None", "No catalogs")))
    pack_images: BoolProperty(name="Pack Textures", default=False,  # type: ignore[valid-type]
                              description="Pack the textures into the library .blend")
    add_library: BoolProperty(name="Add as Asset Library", default=True,  # type: ignore[valid-type]
                              description="Add the library's folder to Preferences > File Paths > Asset Libraries")
    wait: BoolProperty(default=False, options={"HIDDEN", "SKIP_SAVE"})  # type: ignore[valid-type]

    _process: subprocess.Popen | None = None
    _timer = None
    _lines: list[str]

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self, width=420)

    def draw(self, context) -> None:
        layout = self.layout
        layout.use_property_split = True
        for name in ("source", "output", "jobs", "previews", "catalogs", "pack_images", "add_library"):
            layout.prop(self, name)

    def _paths(self) -> tuple[str, str] | str:
        source = bpy.path.abspath(self.source)
        output = bpy.path.abspath(self.output)
        if not source or not os.path.exists(source):
            return f"no such folder or zip: '{self.source}'"
        if not output.lower().endswith(".blend"):
            return "the library file must be a .blend"
        if bpy.data.filepath and os.path.samefile(os.path.dirname(output) or ".", os.path.dirname(bpy.data.filepath)) \
                and Path(output).name == Path(bpy.data.filepath).name:
            return "the library file can't be the open file"
        return source, output

    def execute(self, context):
        paths = self._paths()
        if isinstance(paths, str):
            self.report({"ERROR"}, paths)
            return {"CANCELLED"}
        source, output = paths
        command = library_command([source], output, self.jobs, self.previews, self.catalogs, self.pack_images)
        try:
            self._process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                             bufsize=1)
        except OSError as exc:
            self.report({"ERROR"}, f"could not start the conversion: {exc}")
            return {"CANCELLED"}
        self._lines = []
        if self.wait or context.window is None:  # scripts and background mode: run to the end here
            for line in self._process.stdout:
                self._lines.append(line.rstrip())
            return self._finish(context, self._process.wait())
        wm = context.window_manager
        wm.progress_begin(0, 1)
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        os.set_blocking(self._process.stdout.fileno(), False)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._process.terminate()
            self._process.wait()
            self._end_modal(context)
            self.report({"WARNING"}, "MaterialX library conversion stopped; a rerun continues where it stopped")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        for line in iter(self._process.stdout.readline, ""):
            self._lines.append(line.rstrip())
            found = PROGRESS.match(line)
            if found:
                done, total = int(found.group(1)), int(found.group(2))
                context.window_manager.progress_update(done / max(total, 1))
                context.workspace.status_text_set(f"MaterialX library: {line.strip()}")
        code = self._process.poll()
        if code is None:
            return {"PASS_THROUGH"}
        for line in self._process.stdout.read().splitlines():
            self._lines.append(line)
        self._end_modal(context)
        return self._finish(context, code)

    def _end_modal(self, context) -> None:
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def _finish(self, context, code: int):
        output = bpy.path.abspath(self.output)
        summary = next((line for line in reversed(self._lines) if line and not PROGRESS.match(line)), "")
        for line in self._lines:
            print(f"MaterialX library: {line}")
        if not os.path.isfile(output):
            self.report({"ERROR"}, f"MaterialX library not written: {summary or f'exit code {code}'}")
            return {"CANCELLED"}
        name = ""
        if self.add_library:
            name = add_asset_library(os.path.dirname(output), Path(output).stem)
        where = f"; asset library '{name}'" if name else ""
        level = "INFO" if code == 0 else "WARNING"  # 1: some documents failed, listed in the system console
        self.report({level}, f"{summary or 'MaterialX library written'}{where}")
        return {"FINISHED"}


def menu_import(self, context) -> None:
    self.layout.operator(IMPORT_SCENE_OT_materialx_library.bl_idname, text="MaterialX Library (folder, .zip)")


classes = (IMPORT_SCENE_OT_materialx_library,)
menus = ((bpy.types.TOPBAR_MT_file_import, menu_import),)
