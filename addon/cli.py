"""Headless MaterialX import/export for pipelines.

    python addon/cli.py import FILE.mtlx -o OUT.blend [--report REPORT.json] [--render OUT.png|OUT.exr]
    blender --background --python addon/cli.py -- import FILE.mtlx -o OUT.blend

Exit 0 on success, 1 when the document has errors (printed as FILE:LINE: ...), 2 on usage errors.

Why a loader: inside Blender the extension is the package ``bl_ext.<repo>.<id>`` and imports itself relatively;
the extension rules forbid editing sys.path. Run as a script, this file loads the repository root as a package
named ``mtlx_bridge`` straight from its ``__init__.py`` with importlib (no sys.path change), and everything
below it then imports relatively exactly as it does inside Blender. Tests use the same ``load_package``.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

PACKAGE_NAME = "mtlx_bridge"
ROOT = Path(__file__).resolve().parent.parent


def load_package(name: str = PACKAGE_NAME):
    """Import the repository root as a package called `name` (idempotent) and return it."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "__init__.py",
                                                  submodule_search_locations=[str(ROOT)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _argv() -> list[str]:
    """Arguments after '--' when run by Blender, else the script's own."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1:]
    return sys.argv[1:]


def main() -> int:
    load_package()
    commands = importlib.import_module(f"{PACKAGE_NAME}.addon.tools.commands")
    return commands.main(_argv())


if __name__ == "__main__":
    sys.exit(main())
