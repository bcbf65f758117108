"""Blender's Camera and Window texture coordinates on the way out, as world-space position through the scene
camera's matrices.

MaterialX has no camera, but both outputs are a fixed function of the world-space position once the camera
stands still. Measured in Cycles (perspective and orthographic cameras, rotated and moved, lens shift, a
non-square resolution and pixel aspect): Camera = diag(1, 1, -1) · inverse(camera.matrix_world) · P (Cycles'
camera space looks down +Z), within 1.9e-5 of values near 5 (float32); Window = (x / w, y / w) · 1/2 + 1/2 with
(x, y, _, w) = projection · view · P, the projection being Blender's own ``Object.calc_matrix_camera`` for the
render resolution and pixel aspect, and z = 0, within 3.3e-6.

This pass gives each Texture Coordinate node whose Camera or Window output is used those matrices' rows (world
position -> each output channel; for Window the 1/2 is folded into x's and y's rows, which are then divided by
w's), and the reverse table (table/reverse_nodes2.texcoord) writes them as dot products of ``position`` (world)
with constant rows: exact for the camera as it stands at export, warned about since it won't follow the camera.
Without a scene camera nothing is given and the outputs are lost with their reason, as before. A panoramic
camera maps Window through its projection, which has no matrix: Window is lost there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..table.reverse_nodes2 import CAMERA_ROWS, WINDOW_ROWS
from .records import GNode, Trees

TEXCOORD = "ShaderNodeTexCoord"
Rows = tuple[float, ...]  # 12 floats: three rows (a, b, c, d) giving a·Px + b·Py + c·Pz + d


@dataclass(frozen=True)
class CameraView:
    """The scene camera as export needs it (gather_spaces.scene_camera makes it from Blender)."""

    name: str
    frame: int
    resolution: tuple[int, int]
    camera_rows: Rows
    window_rows: Rows | None  # None: a panoramic camera, whose Window has no matrix form


def camera_rows(world_to_camera: list[list[float]]) -> Rows:
    """Camera-space rows from the inverse of the camera's world matrix (4x4, rows): z negated."""
    rows = world_to_camera[:3]
    return tuple(float(c) * (-1.0 if i == 2 else 1.0) for i, row in enumerate(rows) for c in row)


def window_rows(projection_view: list[list[float]]) -> Rows:
    """Window rows from projection · view (4x4, rows): x and y as (row + w's row) / 2, so that dividing them by
    w's row gives x / w · 1/2 + 1/2; then w's row."""
    x, y, _z, w = projection_view
    return (*(0.5 * (a + b) for a, b in zip(x, w, strict=True)), *(0.5 * (a + b) for a, b in zip(y, w, strict=True)),
            *(float(c) for c in w))


def attach_camera(trees: Trees, camera_of: Callable[[], CameraView | None]) -> list[str]:
    """Give every Texture Coordinate node whose Camera or Window output is used the scene camera's rows (in
    its props, for the reverse table); the warnings. ``camera_of()`` reads the scene (gather_spaces), so it is
    asked only when some node uses those outputs."""
    users = [(tree, node) for tree in trees.values() for node in tree.nodes if _uses_camera(node)]
    if not users:
        return []
    view = camera_of()
    if view is None:
        return []  # the reverse table then names the outputs as lost, with the reason
    warnings = []
    for tree, node in users:
        node.props[CAMERA_ROWS] = view.camera_rows
        if view.window_rows is not None:
            node.props[WINDOW_ROWS] = view.window_rows
        used = [o for o in ("Camera", "Window") if _used(node, o) and (o == "Camera" or view.window_rows)]
        if not used:
            continue  # Window alone, through a panoramic camera: lost, with its reason
        warnings.append(f"{tree.where()}: Texture Coordinate '{node.name}': {' and '.join(used)} coordinates "
                        f"written for camera '{view.name}' as it stands at frame {view.frame} ({view.resolution[0]} x "
                        f"{view.resolution[1]}); MaterialX has no camera, so they don't follow it when it moves")
    return warnings


def _used(node: GNode, identifier: str) -> bool:
    sock = node.output(identifier)
    return sock is not None and bool(sock.from_kind)


def _uses_camera(node: GNode) -> bool:
    return node.bl_idname == TEXCOORD and (_used(node, "Camera") or _used(node, "Window"))
