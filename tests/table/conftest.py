"""Load the extension package as `mtlx_bridge` (no bpy) before any table test module is collected.

The mapping table (addon/table), the plain export records (addon/exp/records.py) and the core are pure Python, so
these tests run without Blender: the package is loaded the way addon/cli.py loads it, from the repository root
and without sys.path edits, which imports neither bpy nor the glue (tests/table/test_no_bpy.py checks that).
"""

from __future__ import annotations

import importlib.util
import sys

from tests.conftest import ROOT


def bridge():
    """The repository root as the package `mtlx_bridge` (idempotent), through addon/cli.py's load_package."""
    spec = importlib.util.spec_from_file_location("mtlx_bridge_cli", ROOT / "addon" / "cli.py")
    cli = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("mtlx_bridge_cli", cli)
    spec.loader.exec_module(cli)
    return cli.load_package()


bridge()
