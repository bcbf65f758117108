"""The preview ball (addon/tools/render.py: setup_preview_scene): UV-mapped, pole up, lit, deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from tests.bpy.harness import clear_data, import_text

SIZE, SAMPLES = 40, 8  # small: these tests measure the pattern, not the picture


def _material_doc(base_color: str, graph: str = "") -> str:
    """A standard_surface with no specular (so the shading is neutral: white key light, grey environment)."""
    return ('<?xml version="1.0"?>\n<materialx version="1.39">\n' + graph +
            '  <standard_surface name="SR" type="surfaceshader">\n'
            f'    {base_color}\n'
            '    <input name="specular" type="float" value="0" />\n'
            '  </standard_surface>\n'
            '  <surfacematerial name="M" type="material">\n'
            '    <input name="surfaceshader" type="surfaceshader" nodename="SR" />\n'
            '  </surfacematerial>\n</materialx>\n')


CONSTANT = _material_doc('<input name="base_color" type="color3" value="0.8, 0.4, 0.2" />')
CHECKER = _material_doc(
    '<input name="base_color" type="color3" nodegraph="NG" output="out" />',
    '  <nodegraph name="NG">\n'
    '    <checkerboard name="check" type="color3">\n'
    '      <input name="color1" type="color3" value="0.8, 0.1, 0.05" />\n'
    '      <input name="color2" type="color3" value="0.05, 0.1, 0.8" />\n'
    '      <input name="uvtiling" type="vector2" value="8, 4" />\n'
    '    </checkerboard>\n'
    '    <output name="out" type="color3" nodename="check" />\n'
    '  </nodegraph>\n')
# base colour (u, v, 0): red follows u, green follows v
TEXCOORD = _material_doc(
    '<input name="base_color" type="color3" nodegraph="NG" output="out" />',
    '  <nodegraph name="NG">\n'
    '    <texcoord name="tc" type="vector2" />\n'
    '    <separate2 name="sep" type="multioutput"><input name="in" type="vector2" nodename="tc" /></separate2>\n'
    '    <combine3 name="rgb" type="color3">\n'
    '      <input name="in1" type="float" nodename="sep" output="outx" />\n'
    '      <input name="in2" type="float" nodename="sep" output="outy" />\n'
    '      <input name="in3" type="float" value="0" />\n'
    '    </combine3>\n'
    '    <output name="out" type="color3" nodename="rgb" />\n'
    '  </nodegraph>\n')


def _ball(text: str, size: int = SIZE, samples: int = SAMPLES) -> np.ndarray:
    """The preview of the document's material on a transparent film: (rows top to bottom, columns, RGBA)."""
    from mtlx_bridge.addon.tools.render import render, setup_preview_scene

    clear_data()
    report, result = import_text(text)
    assert result is not None, report.errors
    assert not report.unsupported, report.unsupported
    scene = setup_preview_scene(result.materials["material:M"], size=size, samples=samples, backdrop=False)
    rendered = render(scene)
    px = np.array(rendered.pixels, dtype=np.float64).reshape(rendered.height, rendered.width, 4)
    return px[::-1]  # Blender's rows start at the bottom


def _covered(px: np.ndarray) -> np.ndarray:
    """Pixels wholly on the ball (the film is transparent around it)."""
    return px[..., 3] > 0.999


def _chroma(px: np.ndarray) -> np.ndarray:
    rgb = px[..., :3]
    return rgb / np.maximum(rgb.sum(axis=-1, keepdims=True), 1e-9)


def test_ball_covers_the_middle_of_the_frame():
    px = _ball(CONSTANT)
    covered = _covered(px)
    assert 0.35 < covered.mean() < 0.65, covered.mean()
    assert covered[SIZE // 2, SIZE // 2] and not covered[0, 0] and not covered[-1, -1]
    assert np.all(px[~(px[..., 3] > 0)][..., :3] == 0.0)  # transparent film: nothing but the ball


def test_constant_material_is_shaded_but_has_no_pattern():
    px = _ball(CONSTANT)
    on = _covered(px)
    luminance = px[..., :3].sum(axis=-1)[on]
    assert luminance.max() > 4 * np.percentile(luminance, 5), "the ball is not shaded"
    chroma = _chroma(px)[on]
    lit = luminance > 0.05  # where the noise of a few samples doesn't dominate the colour
    # One colour everywhere: the light is neutral, so only brightness varies.
    assert np.abs(chroma[lit] - np.array([0.8, 0.4, 0.2]) / 1.4).max() < 0.03


def test_checkerboard_shows_its_squares():
    px = _ball(CHECKER)
    on = _covered(px)
    chroma = _chroma(px)[on]
    reddish, bluish = chroma[:, 0] > 0.6, chroma[:, 2] > 0.6
    assert reddish.mean() > 0.25 and bluish.mean() > 0.25, (reddish.mean(), bluish.mean())
    # 4 rows of squares from pole to pole: the centre column changes colour at least twice on the ball.
    column = _chroma(px)[:, SIZE // 2, 0][on[:, SIZE // 2]]
    changes = np.count_nonzero(np.diff(column > 0.5))
    assert changes >= 2, column


def test_pole_is_up_and_u_runs_left_to_right():
    """v grows bottom to top (pole up), u left to right with u = 0.5 facing the camera (seam at the back).

    Shading multiplies red and green alike, so green/red is v/u wherever the ball is lit."""
    px = _ball(TEXCOORD)
    on = _covered(px) & (px[..., :3].sum(axis=-1) > 0.02)
    mid = SIZE // 2
    ratio = px[..., 1] / np.maximum(px[..., 0], 1e-9)  # v / u
    column = ratio[:, mid][on[:, mid]]  # top to bottom, u = 0.5 here
    # v / 0.5 from about 2 near the top pole down to about 0 near the bottom one (a pole facing the camera
    # would make top and bottom alike, v varying from the centre out)
    quarter = len(column) // 4
    assert column[0] > 1.5 and column[-1] < 0.6, column
    assert column[:quarter].mean() > 1.25 and column[-quarter:].mean() < 0.75, column
    assert np.all(np.diff(column) < 0.02), column  # monotonic down the column (up to noise)
    # Along the equator v = 0.5: red/green is u / 0.5, growing left to right (0.7 to 1.3 on the pixels
    # wholly on the ball).
    row = (px[mid, :, 0] / np.maximum(px[mid, :, 1], 1e-9))[on[mid]]
    assert row[0] < 0.8 and row[-1] > 1.2 and np.all(np.diff(row) > -0.02), row


def test_preview_is_deterministic():
    first = _ball(CHECKER)
    assert np.array_equal(first, _ball(CHECKER))


@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_render_preview_writes_the_ball(tmp_path, suffix):
    import bpy
    from mtlx_bridge.addon.tools.preview import render_preview

    clear_data()
    report, result = import_text(CHECKER)
    assert result is not None, report.errors
    path = render_preview(result, str(tmp_path / f"ball{suffix}"), size=24)
    image = bpy.data.images.load(path, check_existing=False)
    try:
        assert tuple(image.size) == (24, 24)
        px = np.empty(24 * 24 * 4, dtype=np.float32)
        image.pixels.foreach_get(px)
        px = px.reshape(24, 24, 4)
        assert np.all(px[..., 3] > 0.99)  # the backdrop fills the frame around the ball
        assert px[12, 12, :3].std() > 0.05  # the middle is the coloured ball, the corner the grey backdrop
        assert px[0, 0, :3].std() < 0.01
    finally:
        bpy.data.images.remove(image)
