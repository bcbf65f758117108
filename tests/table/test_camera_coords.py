"""exp/camera_coords.py on records (no Blender): the rows and who gets them (tests/table/test_reverse_blender.py
evaluates what the reverse table writes from them)."""

from __future__ import annotations

import random

import pytest
from mtlx_bridge.addon.exp.camera_coords import (
    CAMERA_ROWS,
    WINDOW_ROWS,
    CameraView,
    attach_camera,
    camera_rows,
    window_rows,
)
from mtlx_bridge.addon.exp.records import GNode, GSocket, GTree

# A perspective projection times a view matrix (rows), as Blender's calc_matrix_camera gives for a moved camera
PROJECTION_VIEW = [[1.2, 0.1, -0.3, 0.4], [0.05, 1.9, 0.2, -0.1], [0.0, 0.1, -1.0, 4.0], [0.02, -0.1, -0.99, 5.2]]
WORLD_TO_CAMERA = [[0.9, -0.3, 0.1, -0.4], [0.3, 0.95, 0.05, 0.7], [-0.1, 0.0, 0.99, -5.0], [0.0, 0.0, 0.0, 1.0]]


def _apply(rows, p):
    return [sum(r * c for r, c in zip(rows[i:i + 3], p, strict=True)) + rows[i + 3] for i in range(0, 12, 4)]


def test_rows_give_cycles_camera_and_window():
    rng = random.Random(3)
    cam, win = camera_rows(WORLD_TO_CAMERA), window_rows(PROJECTION_VIEW)
    for _ in range(20):
        p = [rng.uniform(-3, 3) for _ in range(3)]
        want_cam = [sum(a * b for a, b in zip(row, [*p, 1.0], strict=True)) for row in WORLD_TO_CAMERA[:3]]
        want_cam[2] = -want_cam[2]  # Cycles' camera space looks down +Z
        assert _apply(cam, p) == pytest.approx(want_cam)
        h = [sum(a * b for a, b in zip(row, [*p, 1.0], strict=True)) for row in PROJECTION_VIEW]
        x, y, w = _apply(win, p)
        assert (x / w, y / w) == pytest.approx((h[0] / h[3] * 0.5 + 0.5, h[1] / h[3] * 0.5 + 0.5))


def _tree(*used: str) -> GTree:
    coord = GNode("Coords", "ShaderNodeTexCoord", outputs=[GSocket(o, o, "VECTOR", from_kind="VECTOR" if o in used
                                                                    else "") for o in ("UV", "Camera", "Window")])
    return GTree("g", "group", nodes=[coord])


VIEW = CameraView("Cam", 7, (640, 480), camera_rows(WORLD_TO_CAMERA), window_rows(PROJECTION_VIEW))


def test_the_camera_is_asked_only_when_an_output_reads_it():
    asked = []
    trees = {"g": _tree("UV")}
    assert attach_camera(trees, lambda: asked.append(1) or VIEW) == [] and asked == []
    assert CAMERA_ROWS not in trees["g"].nodes[0].props


def test_rows_and_the_warning_name_the_camera():
    trees = {"g": _tree("Camera", "Window")}
    warnings = attach_camera(trees, lambda: VIEW)
    props = trees["g"].nodes[0].props
    assert props[CAMERA_ROWS] == VIEW.camera_rows and props[WINDOW_ROWS] == VIEW.window_rows
    assert len(warnings) == 1 and "Camera and Window coordinates written for camera 'Cam'" in warnings[0]
    assert "frame 7 (640 x 480)" in warnings[0]


def test_no_camera_or_a_panoramic_one():
    trees = {"g": _tree("Camera", "Window")}
    assert attach_camera(trees, lambda: None) == [] and not trees["g"].nodes[0].props
    pano = CameraView("Pano", 1, (64, 32), VIEW.camera_rows, None)
    trees = {"g": _tree("Window")}
    assert attach_camera(trees, lambda: pano) == []  # Window alone through a panorama: lost, with its reason
    assert WINDOW_ROWS not in trees["g"].nodes[0].props
