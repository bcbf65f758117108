"""The core must stay usable without Blender: importing it (all of it) never imports bpy."""

import subprocess
import sys

from tests.conftest import ROOT


def test_import_mtlx_core_never_imports_bpy():
    code = (
        "import sys, pkgutil, importlib, mtlx_core\n"
        "for m in pkgutil.iter_modules(mtlx_core.__path__):\n"
        "    if m.name != '__main__':\n"
        "        importlib.import_module('mtlx_core.' + m.name)\n"
        "from mtlx_core.library import load_library\n"
        "load_library()\n"
        "bad = sorted(k for k in sys.modules if k == 'bpy' or k.startswith('bpy.') or k.startswith('_bpy'))\n"
        "print(len(sys.modules)); sys.exit(1 if bad else 0)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
