"""The export side on plain records, no Blender: the table read backwards (reverse_node on gathered-node records),
its index cached on disk, and the file names written for exported images.

Pure Python (moved from tests/bpy/test_export_native.py, which still exports real Blender trees).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT


def test_finish_filenames_leaves_other_files_alone():
    from mtlx_bridge.addon.exp.natives import finish_filenames
    from mtlx_bridge.mtlx_core.read import read_string

    text = ('<materialx version="1.39"><nodegraph name="g"><image name="a" type="color3"><input name="file" '
            'type="filename" value="/x/t/a.png" /></image><image name="b" type="color3"><input name="file" '
            'type="filename" value="/x/t/b.png" /></image></nodegraph><image name="c" type="color3"><input '
            'name="file" type="filename" value="kept/c.png" /></image></materialx>')
    doc = read_string(text)
    finish_filenames(doc, "/x/out/doc.mtlx", "relative", {"/x/t/a.png", "/x/t/b.png"})
    assert doc.get("fileprefix") is None  # c.png is not ours: a prefix on the document would move it
    assert doc.child("g").get("fileprefix") == "../t/"
    assert doc.child("g").child("a").input("file").value == "a.png"
    assert doc.child("c").input("file").value == "kept/c.png"


def test_reverse_node_alone_gives_one_record():
    """Without the pre-pass, reverse_node still maps a node to one record: identity links carried by
    mtlx_socket_inputs, converted ones written as their values."""
    import json

    from mtlx_bridge.addon.exp.records import GNode, GSocket
    from mtlx_bridge.addon.table.reverse import reverse_node
    from mtlx_bridge.mtlx_core.library import load_library

    library = load_library()
    inputs = [GSocket("Base Color", "Base Color", "RGBA", (0.5, 0.4, 0.3, 1.0), links=[("g", "Socket_0")],
                      from_kind="RGBA"),
              GSocket("Specular IOR Level", "Specular IOR Level", "VALUE", 0.25, links=[("v", "Value")],
                      from_kind="VALUE")]
    inputs += [GSocket(n, n, "VALUE", v) for n, v in (("Metallic", 0.1), ("Roughness", 0.5), ("IOR", 1.5),
                                                     ("Alpha", 1.0), ("Diffuse Roughness", 0.0),
                                                     ("Subsurface Weight", 0.0), ("Subsurface Scale", 0.05),
                                                     ("Subsurface Anisotropy", 0.0), ("Anisotropic", 0.0),
                                                     ("Anisotropic Rotation", 0.0), ("Transmission Weight", 0.0),
                                                     ("Coat Weight", 0.0), ("Coat Roughness", 0.03),
                                                     ("Coat IOR", 1.5), ("Sheen Weight", 0.0),
                                                     ("Sheen Roughness", 0.5), ("Emission Strength", 0.0),
                                                     ("Thin Film Thickness", 0.0), ("Thin Film IOR", 1.33))]
    inputs += [GSocket(n, n, "RGBA", v) for n, v in (("Subsurface Radius", (1.0, 0.2, 0.1)),
                                                    ("Specular Tint", (1.0, 1.0, 1.0, 1.0)),
                                                    ("Coat Tint", (1.0, 1.0, 1.0, 1.0)),
                                                    ("Sheen Tint", (1.0, 1.0, 1.0, 1.0)),
                                                    ("Emission Color", (1.0, 1.0, 1.0, 1.0)))]
    node = GNode("P", "ShaderNodeBsdfPrincipled", inputs=inputs, outputs=[GSocket("BSDF", "BSDF", "SHADER")])
    rec = reverse_node(node, library)
    assert rec["mtlx_category"] == "open_pbr_surface"
    assert rec["mtlx_socket_inputs"]["base_color"] == "Base Color"
    assert rec["mtlx_socket_outputs"] == {"out": "BSDF"}
    children = {dict(p)["name"]: dict(p) for _, p in json.loads(rec["mtlx_children"])}
    assert children["specular_weight"]["value"] == "0.5"  # 2 x 0.25, the link dropped
    assert children["base_metalness"]["value"] == "0.1"
    assert reverse_node(GNode("A", "ShaderNodeAddShader"), library) is None
    log10 = GNode("L", "ShaderNodeMath", props={"operation": "LOGARITHM", "use_clamp": False},
                  inputs=[GSocket("Value", "Value", "VALUE", 5.0), GSocket("Value_001", "Value", "VALUE", 10.0)],
                  outputs=[GSocket("Value", "Value", "VALUE")])
    assert reverse_node(log10, library) is None  # ln(x) / ln(10) takes three nodes: not the table's ln


_INDEX_RUN = r"""
import importlib.util, json, sys
from pathlib import Path
spec = importlib.util.spec_from_file_location("mtlx_bridge_cli", "addon/cli.py")
cli = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cli)
cli.load_package()
from mtlx_bridge.addon.table import recipe, reverse_index
from mtlx_bridge.mtlx_core.library import load_library
library = load_library()
folder = Path(sys.argv[1]) / "mtlx_core"


def run(damage=None):
    # As in a new process: nothing remembered in memory, so only the disk cache can spare the recipes.
    reverse_index._INDEX.clear()
    recipe._RECIPES.clear()
    if damage is not None:
        for path in folder.glob("reverse-index-*.json"):
            path.write_text(damage(path.read_text()))
    props = reverse_index.selecting_props(library)
    built = len(recipe._RECIPES)
    types = sorted(reverse_index._index(library).by_type)
    found = {t: [nd.name for nd, _ in reverse_index.candidates(library, t)] for t in types}
    files = sorted(folder.glob("reverse-index-*.json"))
    return {"props": sorted(props), "built": built, "found": found, "files": [p.read_text() for p in files]}


stale = lambda text: json.dumps({**json.loads(text), "stamp": "other code", "props": [], "by_type": {}})
runs = [run(), run(), run(stale), run(lambda text: '{"props": [')]
print(json.dumps({"total": len(library.nodedefs), "runs": runs}))
"""


@pytest.mark.slow  # builds every recipe in a real process
def test_reverse_index_is_cached_on_disk_and_gives_what_the_recipes_give(tmp_path):
    """The first export in a process needs the selecting properties: from the disk cache no recipe is built, and
    what the cache answers (properties, and the one-node recipes per Blender node type) is what building every
    recipe gives. A damaged cache file, or one made for other code or library files, is rebuilt, never trusted."""
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-c", _INDEX_RUN, str(tmp_path)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    got = json.loads(proc.stdout.splitlines()[-1])
    fresh, cached, *rebuilt = got["runs"]
    assert fresh["built"] > got["total"] / 2  # no cache yet: every recipe was built
    assert "phase" in fresh["props"] and "operation" in fresh["props"]
    assert len(fresh["found"]["ShaderNodeMath"]) > 20
    assert len(fresh["files"]) == 1
    assert cached["built"] == 0
    assert cached["props"] == fresh["props"] and cached["found"] == fresh["found"]
    for run in rebuilt:
        assert run["built"] > 0 and run["props"] == fresh["props"] and run["found"] == fresh["found"]
        assert run["files"] == fresh["files"]  # rewritten whole, in place
