"""Off-screen rendering: the texture on the printed side, paper colour on the back,
frames of a drag, the strain colour map, handles, the view section, the CLI commands
and the live window's logic (driven without a display)."""

import json
import os

import numpy as np
import pytest
from PIL import Image

import paperpbd as pp
from paperpbd.cli.main import main
from paperpbd.errors import SceneError
from paperpbd.render.offscreen import (
    BACKGROUND,
    FEATURE_ANGLE,
    PAPER_COLOUR,
    CornerNormals,
    GifWriter,
    SheetView,
    count_frames,
    make_plotter,
    picture_of_pattern,
    play_scene,
    render_still,
    screenshot,
    triangle_strain,
)
from paperpbd.render.view import View
from paperpbd.scene import parse_scene

SMALL = (240, 180)
TOP = ((0.5, 0.125, 2.0), (0.5, 0.125, 0.0), (0, 1, 0))  # above the strip, y up on screen
BELOW = ((0.5, 0.125, -2.0), (0.5, 0.125, 0.0), (0, 1, 0))
BG = np.array(BACKGROUND) * 255


def _foreground(img):
    return np.abs(img.astype(float) - BG).max(axis=2) > 12


def _reds(img):
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 120) & (r > 2 * g + 20) & (r > 2 * b + 20)


def _blues(img):
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b > 120) & (b > 2 * r + 20) & (b > 2 * g + 20)


@pytest.fixture(scope="module")
def texture(tmp_path_factory):
    """Top half of the image red, bottom half blue (row 0 is the top of the image)."""
    img = np.zeros((64, 256, 3), np.uint8)
    img[:32] = (230, 20, 20)
    img[32:] = (20, 20, 230)
    path = tmp_path_factory.mktemp("tex") / "redblue.png"
    Image.fromarray(img).save(path)
    return path


@pytest.fixture(scope="module")
def strip(texture):
    p = pp.patterns.rectangle(1.0, 0.25, 20, 5)
    return pp.Pattern(p.rest, p.triangles, p.uv, texture, p.source)


def test_texture_on_the_printed_side_the_right_way_up(strip):
    img = render_still(picture_of_pattern(strip), View(camera=TOP, window_size=SMALL))
    fg = _foreground(img)
    assert fg.mean() > 0.12  # not blank: the strip fills a good part of the picture
    red, blue = _reds(img), _blues(img)
    assert red.sum() > 500 and blue.sum() > 500
    # uv v = 1 is the image's top row: red must be above blue on screen (rows grow down)
    rows = np.arange(img.shape[0])[:, None]
    assert (rows * red).sum() / red.sum() < (rows * blue).sum() / blue.sum()


def test_back_side_is_plain_paper(strip):
    img = render_still(picture_of_pattern(strip), View(camera=BELOW, window_size=SMALL))
    fg = _foreground(img)
    assert fg.mean() > 0.12
    assert _reds(img).sum() == 0 and _blues(img).sum() == 0
    # paper colour, shaded (the light kit is slightly warm): about the paper.s proportions
    px = img[fg].astype(float)
    paper = np.array(PAPER_COLOUR)
    ratio = px / px.max(axis=1, keepdims=True)
    np.testing.assert_allclose(np.median(ratio, axis=0), paper / paper.max(), atol=0.05)


def test_strain_map_changes_when_strain_is_injected(strip):
    view = View(camera=TOP, window_size=SMALL, strain=True, strain_range=(1e-6, 1e-2))
    flat = np.column_stack([strip.rest, np.zeros(strip.n_vertices)])
    plotter = make_plotter(view)
    sv = SheetView(plotter, strip.triangles, strip.uv, flat, strip.texture, strip.rest, view)
    sv.set_camera(TOP)
    sv.update(flat)
    a = screenshot(plotter)
    stretched = flat * np.array([1.02, 1.0, 1.0])  # 2 % strain along x: past the top of the bar
    sv.update(stretched)
    b = screenshot(plotter)
    plotter.close()
    # unstrained: viridis' low end (dark purple: blue above green); strained: its high end
    # (yellow: red and green far above blue); sample the sheet's middle
    h, w = a.shape[:2]
    pa = a[h // 2 - 5:h // 2 + 5, w // 2 - 20:w // 2].reshape(-1, 3).astype(int).mean(0)
    pb = b[h // 2 - 5:h // 2 + 5, w // 2 - 20:w // 2].reshape(-1, 3).astype(int).mean(0)
    assert pa[2] > pa[1] + 30 and pa.max() < 150
    assert pb[0] > pb[2] + 80 and pb[1] > pb[2] + 80
    assert not _reds(a).any() and not _blues(b).any()  # the texture is not drawn


def test_triangle_strain_matches_edge_strain(strip, rng):
    sheet = pp.SheetModel(strip)
    x = sheet.flat_positions() + 1e-3 * rng.standard_normal((strip.n_vertices, 3))
    per_tri = triangle_strain(strip.rest, strip.triangles, x)
    edge = pp.metrics.edge_strain(sheet, x)
    np.testing.assert_allclose(per_tri.max(), edge.max(), rtol=1e-12)
    # each triangle's value is the largest of its own edges
    t = 7
    e = [(0, 1), (1, 2), (2, 0)]
    want = max(abs(np.linalg.norm(x[strip.triangles[t, i]] - x[strip.triangles[t, j]])
                   - np.linalg.norm(strip.rest[strip.triangles[t, i]]
                                    - strip.rest[strip.triangles[t, j]]))
               / np.linalg.norm(strip.rest[strip.triangles[t, i]]
                                - strip.rest[strip.triangles[t, j]]) for i, j in e)
    assert per_tri[t] == pytest.approx(want, rel=1e-12)


def test_handles_are_drawn_on_grabbed_vertices(strip):
    view = View(camera=TOP, window_size=(480, 360))
    flat = np.column_stack([strip.rest, np.zeros(strip.n_vertices)])
    plain = render_still(picture_of_pattern(strip, flat), view)
    a, _ = strip.nearest_vertex([0, 0.125])
    b, _ = strip.nearest_vertex([1, 0.125])
    handles = render_still(picture_of_pattern(strip, flat, [a, b]), view)
    r, g, bl = (handles[..., k].astype(int) for k in range(3))
    orange = (r > 150) & (g > 40) & (g < 160) & (bl < 60)
    assert orange.sum() > 40 and not ((plain[..., 1] > 40) & (plain[..., 1] < 160)
                                      & (plain[..., 0] > 150) & (plain[..., 2] < 60)).any()


def _scene_dict(texture, frames=4, view=None, solve=True):
    d = {"pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 16, "ny": 4},
         "texture": str(texture), "solver": {"method": "newton", "iterations": 5},
         "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                   {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                             "frames": frames}},
                   {"solve": {"tolerance": 1e-5, "max_iterations": 50}}][:3 if solve else 2]}
    d["view"] = view or {"window_size": list(SMALL)}
    return d


def test_playback_frames_differ_and_are_written(texture, tmp_path):
    scene = parse_scene(_scene_dict(texture, frames=4), "s.json", tmp_path)
    assert count_frames(scene) == 5
    images = []
    stats = play_scene(scene, tmp_path / "shots", every=2, gif=tmp_path / "a.gif",
                       progress=False, on_image=lambda f, im: images.append((f, im)))
    assert stats.frames == 5
    frames = [f for f, _ in images]
    assert frames == [0, 2, 4, 5]  # the first, every 2nd, and the last
    pngs = sorted(p.name for p in (tmp_path / "shots").glob("*.png"))
    assert pngs == [f"frame_{f:05d}.png" for f in frames]
    for (_, x), (_, y) in zip(images, images[1:], strict=False):
        assert np.abs(x.astype(int) - y.astype(int)).max() > 50  # the sheet moved on screen
        assert _foreground(y).mean() > 0.05
    gif = Image.open(tmp_path / "a.gif")
    assert gif.n_frames == 4 and gif.size == SMALL
    assert stats.solve_time > 0 and stats.render_time > 0
    assert stats.metrics["frames"] == 5


def test_gif_writer_scales_frames(tmp_path):
    w = GifWriter(tmp_path / "x.gif", fps=10, max_width=50)
    for k in range(3):
        w.add(np.full((40, 100, 3), 80 * k, np.uint8))
    w.close()
    im = Image.open(tmp_path / "x.gif")
    assert im.size == (50, 20) and im.n_frames == 3


def test_view_section_is_validated(texture, tmp_path):
    d = _scene_dict(texture, view={"camera": {"position": [0, 0, 2], "focal_point": [0, 0, 0],
                                              "up": [0, 1, 0]}, "strain": True,
                                   "strain_range": [1e-5, 1e-3], "window_size": [320, 200],
                                   "multi_samples": 0})
    v = parse_scene(d, "s.json", tmp_path).extras["view"]
    assert v.strain and v.strain_range == (1e-5, 1e-3) and v.window_size == (320, 200)
    assert v.multi_samples == 0 and parse_scene(_scene_dict(texture), "s.json",
                                                tmp_path).extras["view"].multi_samples == 4
    assert v.camera[0] == (0, 0, 2)
    bad = [({"camera": {"position": [0, 0, 1], "focal_point": [0, 0, 1]}},
            "view.camera: position and focal_point coincide"),
           ({"camera": {"position": [0, 0, 1], "focal_point": [0, 0, 0], "up": [0, 0, 1]}},
            "view.camera.up: is parallel"),
           ({"strain_range": [1e-3, 1e-5]}, "view.strain_range: lo must be below hi"),
           ({"window_size": [10, 100]}, r"view.window_size\[0\]"),
           ({"strain": "yes"}, "view.strain: expected true or false"),
           ({"multi_samples": 32}, "view.multi_samples: must be <= 16"),
           ({"zoom": 2}, "view: unknown key 'zoom'")]
    for view, msg in bad:
        with pytest.raises(SceneError, match=msg):
            parse_scene(_scene_dict(texture, view=view), "s.json", tmp_path)


def test_render_command_scene_and_result_mesh(texture, tmp_path, capsys):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(_scene_dict(texture, frames=2, solve=False)))
    out = tmp_path / "final.png"
    assert main(["render", str(scene), "-o", str(out), "--size", "200x150"]) == 0
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (150, 200, 3) and _foreground(img).mean() > 0.02
    assert _reds(img).any() or _blues(img).any()
    # --flat: the pattern before any step, both halves of the texture in view
    assert main(["render", str(scene), "-o", str(out), "--size", "200x150", "--flat"]) == 0
    img = np.asarray(Image.open(out).convert("RGB"))
    assert _reds(img).sum() > 100 and _blues(img).sum() > 100
    # a result mesh from `run` (point data rest and uv), with the texture given
    vtu = tmp_path / "final.vtu"
    assert main(["run", str(scene), "-o", str(vtu), "-q"]) == 0
    out2 = tmp_path / "mesh.png"
    assert main(["render", str(vtu), "-o", str(out2), "--texture", str(texture),
                 "--size", "200x150"]) == 0
    img2 = np.asarray(Image.open(out2).convert("RGB"))
    assert _reds(img2).any() or _blues(img2).any()
    assert main(["render", str(vtu), "-o", str(tmp_path / "s.png"), "--strain",
                 "--size", "200x150"]) == 0
    assert "strain map" in capsys.readouterr().out
    # an OBJ result has no rest coordinates: drawn, with a note instead of a strain map
    obj = tmp_path / "final.obj"
    assert main(["run", str(scene), "-o", str(obj), "-q"]) == 0
    assert main(["render", str(obj), "-o", str(tmp_path / "o.png"), "--strain",
                 "--size", "200x150"]) == 0
    assert "no strain map" in capsys.readouterr().out
    assert main(["render", str(scene), "-o", str(tmp_path / "x.jpg")]) == 2
    assert "use a .png name" in capsys.readouterr().err


def test_interactive_offscreen_and_no_display_fallback(texture, tmp_path, capsys, monkeypatch):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(_scene_dict(texture, frames=3)))
    shots, gif = tmp_path / "shots", tmp_path / "play.gif"
    assert main(["interactive", str(scene), "--offscreen", "--screenshots", str(shots),
                 "--gif", str(gif), "--every", "1"]) == 0
    cap = capsys.readouterr()
    assert cap.err == ""  # stderr is not a terminal here: no progress bar (tests/test_progress.py)
    assert "solve" in cap.out and "render" in cap.out
    assert len(list(shots.glob("frame_*.png"))) == 5 and Image.open(gif).n_frames == 5
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["interactive", str(scene), "--gif", str(gif), "-q"]) == 0
    assert "no display" in capsys.readouterr().err
    assert main(["interactive", str(scene), "--offscreen", "--every", "0"]) == 2
    assert main(["interactive", str(scene), "--offscreen", "--gif", str(tmp_path / "a.png")]) == 2


def test_live_window_logic_off_screen(texture, tmp_path):
    from paperpbd.render.window import LiveWindow

    scene = parse_scene(_scene_dict(texture, frames=3, solve=False), "s.json", tmp_path)
    out = open(os.devnull, "w")
    win = LiveWindow(scene, save_path=tmp_path / "state.vtu", off_screen=True, out=out)
    win.play()
    from paperpbd.scene import run_scene

    np.testing.assert_array_equal(win.sim.positions, run_scene(scene).sim.positions)
    before = win.sim.positions.copy()
    b = int(win.sim.control.grabbed[1])
    target = win.sim.positions[b] + np.array([-0.1, 0.0, 0.05])
    win.move_handle(b, target)
    np.testing.assert_allclose(win.sim.positions[b], target, atol=1e-9)
    assert np.abs(win.sim.positions - before).max() > 1e-3
    # picking grabs the nearest vertex; release lets go of the selected handle
    v, _ = scene.pattern.nearest_vertex([0.5, 0.0])
    win.pick(win.sim.positions[v] + 1e-4)
    assert v in win.sim.control.grabbed and win.selected == v
    win.release_selected()
    assert v not in win.sim.control.grabbed and len(win.sim.control.grabbed) == 2
    modes = [win.cycle_mode() for _ in win.modes]
    assert modes[-1] == "free" and set(modes) == set(win.modes)
    path = win.save()
    saved = pp.load_pattern(path)
    assert saved.n_vertices == scene.pattern.n_vertices
    import meshio

    np.testing.assert_allclose(meshio.read(path).points, win.sim.positions, atol=1e-12)
    win.plotter.close()
    out.close()


def test_live_window_cylinder_mode_rolls_the_sheet(texture, tmp_path):
    from paperpbd.render.window import LiveWindow

    scene = parse_scene(_scene_dict(texture, frames=1), "s.json", tmp_path)
    win = LiveWindow(scene, off_screen=True, out=open(os.devnull, "w"))
    a, _ = scene.pattern.nearest_vertex([0, 0.125])
    b, _ = scene.pattern.nearest_vertex([1, 0.125])
    win.grab_vertex(a)
    win.grab_vertex(b)
    assert win.cycle_mode() == "cylinder"
    pa = win.sim.positions[a].copy()
    win.move_handle(b, pa + np.array([0.3, 0.0, 0.0]))  # chord 0.3 of rest length 1
    x = win.sim.positions
    # rolled: the strip's middle rises (or sinks) well out of the plane, strain stays small
    assert np.ptp(x[:, 2]) > 0.15
    assert win.sim.max_strain() < 0.05
    win.plotter.close()


def test_live_window_show_off_screen_widgets_drive_the_sheet(texture, tmp_path):
    """The window's set-up without a display: the scene plays, each grabbed vertex gets a
    sphere widget on it, and moving a widget (its interaction event) moves the sheet."""
    from paperpbd.render.offscreen import screenshot
    from paperpbd.render.window import LiveWindow

    scene = parse_scene(_scene_dict(texture, frames=2, solve=False), "s.json", tmp_path)
    win = LiveWindow(scene, off_screen=True, out=open(os.devnull, "w"))
    win.show()
    assert sorted(win.widgets) == sorted(int(v) for v in win.sim.control.grabbed)
    for v, widget in win.widgets.items():
        np.testing.assert_allclose(widget.GetCenter(), win.sim.positions[v], atol=1e-12)
    before = screenshot(win.plotter)
    v = int(win.sim.control.grabbed[1])
    goal = win.sim.positions[v] + np.array([-0.15, 0.0, 0.1])
    win.widgets[v].SetCenter(*goal)
    win.widgets[v].InvokeEvent("InteractionEvent")
    np.testing.assert_allclose(win.sim.positions[v], goal, atol=1e-9)
    after = screenshot(win.plotter)
    assert np.abs(after.astype(int) - before.astype(int)).max() > 50
    win.plotter.close()


def test_live_window_cone_mode_closes_a_sector(tmp_path):
    """Cone mode: moving one end of a 120-degree sector's arc towards the other closes it
    into a cone (exact shaping, so the strain stays at round-off)."""
    from paperpbd.render.window import LiveWindow

    d = {"pattern": {"generator": "sector", "radius": 1.0, "angle": 120.0, "n_radial": 8},
         "solver": {"method": "newton", "iterations": 5}, "steps": [],
         "view": {"window_size": list(SMALL)}}
    scene = parse_scene(d, "s.json", tmp_path)
    win = LiveWindow(scene, off_screen=True, out=open(os.devnull, "w"))
    a, _ = scene.pattern.nearest_vertex([1.0, 0.0])
    b, _ = scene.pattern.nearest_vertex([np.cos(np.radians(120)), np.sin(np.radians(120))])
    win.grab_vertex(a)
    win.grab_vertex(b)
    while win.mode != "cone":
        win.cycle_mode()
    pa, pb = win.sim.positions[a].copy(), win.sim.positions[b].copy()
    for t in (0.25, 0.5, 0.8):
        win.move_handle(b, pb + t * (pa - pb))
    x = win.sim.positions
    assert np.linalg.norm(x[a] - x[b]) == pytest.approx(0.2 * np.linalg.norm(pa - pb), rel=1e-6)
    assert np.ptp(x[:, 2]) > 0.3 and win.sim.max_strain() < 1e-6
    win.plotter.close()


@pytest.mark.parametrize("fold_deg", [10.0, 90.0, 170.0])
def test_corner_normals_keep_a_fold_sharp_and_a_bend_smooth(fold_deg):
    """Two triangles on the hinge x = 0; the right one turned up by the fold."""
    from paperpbd.core.geometry import face_normals

    a = np.radians(fold_deg)
    x = np.array([[0, 0, 0], [0, 1, 0], [-1, 0, 0], [np.cos(a), 0, np.sin(a)]], float)
    tri = np.array([[0, 1, 2], [1, 0, 3]])
    n = CornerNormals(tri)(x).reshape(2, 3, 3)
    left, right = face_normals(tri, x, unit=True)
    if fold_deg < FEATURE_ANGLE:  # the hinge's corners share the mean normal
        mean = (left + right) / np.linalg.norm(left + right)
        assert np.allclose(n[0, :2], mean) and np.allclose(n[1, :2], mean)
        assert np.allclose(n[0, 2], left) and np.allclose(n[1, 2], right)
    else:  # each triangle lit as its own face
        assert np.allclose(n[0], left) and np.allclose(n[1], right)


def test_layers_folded_flat_are_drawn_apart_on_the_side_the_fold_puts_them():
    """A zigzag of three strips on the hinges x = 0 (valley) and x = -1 (mountain),
    folded flat: the strip x in [0, 1] turned onto the middle one over the printed side,
    the strip x in [-2, -1] under it.  At 180 degrees the three lie in one plane;
    drawn, the valley's flap is above the middle strip and the mountain's below it, the
    middle strip (next to both) in between.  Short of FLAT_FOLD nothing moves."""
    from paperpbd.core.geometry import face_normals
    from paperpbd.render.offscreen import FLAT_FOLD, FlatLayers

    rest = np.array([[-2, 0], [-2, 1], [-1, 0], [-1, 1], [0, 0], [0, 1], [1, 0], [1, 1]], float)
    tri = np.array([[0, 2, 3], [0, 3, 1], [2, 4, 5], [2, 5, 3], [4, 6, 7], [4, 7, 5]])

    def folded(deg):
        a = np.radians(deg)
        x = np.column_stack([rest, np.zeros(8)])
        # the valley flap x > 0 turns up about x = 0, the mountain flap x < -1 down
        for v, sign, hinge in ((6, 1, 0.0), (7, 1, 0.0), (0, -1, -1.0), (1, -1, -1.0)):
            d = abs(rest[v, 0] - hinge)
            x[v, 0] = hinge + np.sign(rest[v, 0] - hinge) * d * np.cos(a)
            x[v, 2] = sign * d * np.sin(a)
        return x

    layers = FlatLayers(CornerNormals(tri), [[4, 5], [2, 3]], [1.0, -1.0])
    x = folded(180.0)
    unit = face_normals(tri, x, unit=True)
    z = layers(unit, 1e-3)[:, 2]
    assert np.all(z[4:] > 0) and np.all(z[:2] < 0) and np.allclose(z[2:4], 0)  # flap over
    assert np.allclose(np.abs(z[z != 0]), 1e-3)
    assert layers(face_normals(tri, folded(FLAT_FOLD - 1), unit=True), 1e-3) is None
