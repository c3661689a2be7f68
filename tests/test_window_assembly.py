"""The live window's assembly keys, driven off-screen: ``]`` / ``[`` move the fold
fraction of every crease, ``z`` / ``x`` zip every seam further / back."""

import os

import numpy as np

from paperpbd.constraints.crease import fold_angle
from paperpbd.constraints.glue import glue_gaps
from paperpbd.render.window import FOLD_STEP, LiveWindow
from paperpbd.scene import parse_scene
from tests.test_assembly_steps import _cube_net


def _press(win, key, times=1):
    """What a key press runs: the callbacks the window registered for that key."""
    for _ in range(times):
        for callback in win.plotter.iren._key_press_event_callbacks[key]:
            callback()


def test_fold_and_zip_keys_assemble_a_cube_net(tmp_path):
    net, held = _cube_net(tmp_path)
    scene = parse_scene({"pattern": net, "steps": [held],
                         "view": {"window_size": [160, 120]}}, "c.json", tmp_path)
    win = LiveWindow(scene, off_screen=True, out=open(os.devnull, "w"), progress=False)
    win.show()
    kind = win.sim.model.row("crease")
    assert win.fold_fraction == 0.0
    _press(win, "bracketright", 3)  # three tenths: every crease at 0.3 of its angle
    assert abs(win.fold_fraction - 3 * FOLD_STEP) < 1e-12
    np.testing.assert_allclose(win.sim.control.row_target["crease"], 0.3 * kind.target)
    theta = fold_angle(win.sim.positions, kind.verts)
    np.testing.assert_allclose(np.degrees(theta), np.degrees(0.3 * kind.target), atol=0.1)
    _press(win, "bracketleft")  # one back
    np.testing.assert_allclose(win.sim.control.row_target["crease"], 0.2 * kind.target)
    win.set_fold(1.0, frames=20)
    _press(win, "]")  # clamped at a full fold
    assert win.fold_fraction == 1.0
    win.sim.solve(1e-8, 200)
    theta = fold_angle(win.sim.positions, kind.verts)
    np.testing.assert_allclose(np.degrees(theta), np.degrees(kind.target), atol=0.1)
    # the cube's five tree creases are at -90 (mountains), its diagonals flat
    assert np.isclose(np.degrees(kind.target), -90).sum() == 5
    glue = win.sim.model.row("glue")
    assert not win.sim.control.row_scale["glue"].any()
    _press(win, "z", 2)  # half of every seam
    assert 0 < win.sim.control.row_scale["glue"].mean() < 1
    _press(win, "z", 3)  # then all of it (clamped at 1)
    assert win.zip_fraction == 1.0 and win.sim.control.row_scale["glue"].all()
    win.sim.solve(1e-9, 200)
    edge = float(np.median(scene.sheet.edge_rest_length))
    assert glue_gaps(win.sim.positions, glue).max() < 1e-5 * edge
    _press(win, "x", 4)  # open them again: nothing glued by the scene stays on
    assert not win.sim.control.row_scale["glue"].any()
    win.plotter.close()


def test_keys_on_a_plain_sheet_say_there_is_nothing_to_fold(tmp_path):
    scene = parse_scene({"pattern": {"generator": "rectangle", "nx": 4, "ny": 2},
                         "steps": [], "view": {"window_size": [160, 120]}}, "p.json", tmp_path)
    out = tmp_path / "out.txt"
    with open(out, "w") as f:
        win = LiveWindow(scene, off_screen=True, out=f, progress=False)
        win.show()
        before = win.sim.positions.copy()
        _press(win, "]")
        _press(win, "z")
    text = out.read_text()
    assert "no creases to fold" in text and "no seams to zip" in text
    assert np.array_equal(win.sim.positions, before)
    win.plotter.close()
