"""The whole mapping table loads without Blender: loading the package, importing every table module, the table,
a recipe for every library nodedef and the reverse index never import bpy.

Run in a fresh interpreter, so that what other tests imported (bpy among them, in a full run) can't hide an import.
"""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

CODE = r"""
import importlib, importlib.util, pkgutil, sys
spec = importlib.util.spec_from_file_location("mtlx_bridge_cli", "addon/cli.py")
cli = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cli)
package = cli.load_package()
from mtlx_bridge.addon import table as table_package
modules = [m.name for m in pkgutil.walk_packages(table_package.__path__, "mtlx_bridge.addon.table.")]
for name in modules:
    importlib.import_module(name)
from mtlx_bridge.addon.table.recipe import recipe_for, table
from mtlx_bridge.addon.table.reverse import selecting_props
from mtlx_bridge.mtlx_core.library import load_library
entries = table()
library = load_library()
recipes = sum(recipe_for(nd) is not None for nd in library.nodedefs.values())
props = selecting_props(library)
blender = sorted(k for k in sys.modules if k.split(".")[0] in ("bpy", "_bpy", "bpy_extras", "mathutils"))
print(len(modules), len(entries), len(library.nodedefs), recipes, len(props), blender)
sys.exit(1 if blender else 0)
"""


def test_the_whole_table_loads_without_bpy():
    proc = subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    modules, entries, nodedefs, recipes, props = (int(x) for x in proc.stdout.split()[:5])
    # Not vacuous: the families were imported, the table is full and most library nodedefs have a recipe.
    assert modules >= 10 and entries > 150 and nodedefs > 500 and recipes > nodedefs / 2 and props > 0, proc.stdout
