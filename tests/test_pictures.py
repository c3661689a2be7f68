"""What the pictures must show: the automatic camera frames its points tightly and centred
(checked with a pinhole projection written here), playback keeps every frame of the
motion inside the picture, GIF handles keep their orange, the strain colour bar stands
clear of the sheet, and shading is smooth unless flat is asked for."""

import numpy as np
import pytest
from PIL import Image

from paperpbd.render.offscreen import (
    BACKGROUND,
    FILL,
    HANDLE_COLOUR,
    STRAIN_FRAME,
    SheetView,
    auto_camera,
    gif_frame,
    make_plotter,
    picture_of_pattern,
    play_scene,
    render_still,
)
from paperpbd.render.view import View
from paperpbd.scene import parse_scene

BG = np.array(BACKGROUND) * 255
HANDLE = np.array(HANDLE_COLOUR) * 255


def _project(points, camera, aspect):
    """Pinhole projection to normalised screen coordinates in [-1, 1] (x right, y up) for
    a 30 degree vertical view angle (VTK's default, which pyvista keeps)."""
    eye, focal, up = (np.asarray(v, float) for v in camera)
    back = (eye - focal) / np.linalg.norm(eye - focal)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    true_up = np.cross(back, right)
    q = points - eye
    depth = -(q @ back)
    tv = np.tan(np.radians(15.0))
    return np.column_stack([(q @ right) / depth / (tv * aspect), (q @ true_up) / depth / tv])


def _foreground(img):
    return np.abs(img.astype(float) - BG).max(axis=2) > 12


@pytest.mark.parametrize("direction", [(0.35, -1.0, 0.9), (0.0, 0.0, 1.0), (1.0, 0.2, 0.1)])
@pytest.mark.parametrize("aspect", [4 / 3, 0.6])
def test_auto_camera_fills_and_centres(rng, direction, aspect):
    pts = rng.standard_normal((300, 3)) * np.array([1.0, 0.3, 0.5]) + np.array([5, -2, 1])
    cam = auto_camera(pts, View(direction=direction), aspect)
    s = _project(pts, cam, aspect)
    lo, hi = s.min(axis=0), s.max(axis=0)
    # the limiting side is filled to FILL (2 % for the few centring passes), the other within
    assert max(hi[0] - lo[0], hi[1] - lo[1]) / 2 == pytest.approx(FILL, abs=0.02)
    assert np.all(np.abs(s) <= 1.0)
    # centred: the projection's middle within 2 % of the picture's half size of the centre
    np.testing.assert_allclose(0.5 * (lo + hi), 0.0, atol=0.02)


def test_auto_camera_centres_in_a_sub_frame(rng):
    pts = rng.standard_normal((200, 3))
    x0, y0, x1, y1 = STRAIN_FRAME
    cam = auto_camera(pts, View(), 4 / 3, STRAIN_FRAME)
    s = _project(pts, cam, 4 / 3)
    assert s[:, 0].max() <= 2 * x1 - 1 + 1e-9  # nothing right of the frame (the bar's strip)
    mid = 0.5 * (s.min(axis=0) + s.max(axis=0))
    np.testing.assert_allclose(mid, [x0 + x1 - 1, y0 + y1 - 1], atol=0.03)


def _drag_scene(frames=6):
    return parse_scene({
        "pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 16, "ny": 4},
        "solver": {"method": "newton", "iterations": 5},
        "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                  {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.3, 0.125, 0.4],
                            "frames": frames}}],
        "view": {"window_size": [240, 180], "multi_samples": 0}}, "s.json")


def test_playback_frames_the_whole_motion():
    images = []
    play_scene(_drag_scene(), progress=False, on_image=lambda f, im: images.append(im))
    fg = [_foreground(im) for im in images]
    for m in fg:  # no frame touches the border: nothing of the motion is cut off
        assert m.any() and not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())
    union = np.logical_or.reduce(fg)
    cols, rows = np.flatnonzero(union.any(axis=0)), np.flatnonzero(union.any(axis=1))
    # the union of the frames fills the picture: the 3D box's corners project a little
    # wider than the sheet, so 70 % of one side is the least a tight fit gives
    assert max((cols[-1] - cols[0]) / union.shape[1], (rows[-1] - rows[0]) / union.shape[0]) > 0.7


def test_gif_handles_keep_their_colour(tmp_path):
    raw = []
    play_scene(_drag_scene(3), gif=tmp_path / "a.gif", progress=False,
               on_image=lambda f, im: raw.append(im))
    gif = Image.open(tmp_path / "a.gif")
    gif.seek(gif.n_frames - 1)
    frame = np.asarray(gif.convert("RGB")).astype(int)
    img = raw[-1].astype(int)
    # handle pixels in the rendered frame: orange of any shade (red high, blue low)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 120) & (r > 1.6 * g) & (g > 2 * b) & (b < 60)
    assert orange.sum() > 10
    # in the GIF they keep their colour: within 20 of 255 per channel (a median-cut palette
    # of 128 colours, where the handles are a few pixels, gave pink or brown: 60+ off)
    assert np.abs(frame[orange] - img[orange]).max() <= 20
    # and the palette each frame is written with holds the handle colour exactly
    pal = np.asarray(gif_frame(Image.fromarray(raw[-1])).getpalette()).reshape(-1, 3)
    assert (pal == np.round(HANDLE)).all(axis=1).any()


def test_strain_bar_stands_clear_of_the_sheet(strip):
    view = View(window_size=(400, 300), strain=True, multi_samples=0)
    img = render_still(picture_of_pattern(strip), view)
    plain = render_still(picture_of_pattern(strip), View(window_size=(400, 300),
                                                         multi_samples=0))
    sheet_cols = np.flatnonzero(_foreground(plain).any(axis=0))
    bar_cols = np.flatnonzero(_foreground(img)[:, int(STRAIN_FRAME[2] * 400):].any(axis=0))
    assert len(bar_cols) > 5  # the bar and its labels are drawn right of the frame
    # with the strain map the sheet is framed left of the bar's strip
    strain_sheet = _foreground(img)[:, : int(STRAIN_FRAME[2] * 400)]
    assert strain_sheet.any() and len(sheet_cols) > 0
    assert not _foreground(img)[:, int(STRAIN_FRAME[2] * 400) - 2].any()  # a gap before the bar


@pytest.mark.parametrize("shading,want", [("smooth", "Gouraud"), ("flat", "Flat")])
def test_shading(strip, shading, want):
    view = View(window_size=(64, 48), shading=shading)
    plotter = make_plotter(view)
    flat = np.column_stack([strip.rest, np.zeros(strip.n_vertices)])
    sv = SheetView(plotter, strip.triangles, strip.uv, flat, None, strip.rest, view)
    assert sv.front.prop.GetInterpolationAsString() == want
    assert sv.back.prop.GetInterpolationAsString() == want
    plotter.close()
