"""The ``move`` step (a vertex set moved rigidly: lift a flap about its hinge line) and
the ``pieces`` section (each piece placed rigidly, with its own texture), played as a
user plays them: scene files with the default solver."""

import dataclasses

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import SceneError
from paperpbd.pattern.io import write_mesh
from paperpbd.pattern.marks import Creases
from paperpbd.pattern.marksfile import write_marks
from paperpbd.pattern.pattern import Pattern
from paperpbd.scene import parse_scene, run_scene


def _hinged_rectangle(tmp_path, assignment="F"):
    """A 1 x 0.5 rectangle, 10 x 5 cells, with a crease line along x = 0.5, written as
    a mesh and its marks sidecar (the way a user's pattern comes in)."""
    p = pp.patterns.rectangle(1.0, 0.5, 10, 5)
    r = p.rest
    on = np.flatnonzero(np.abs(r[:, 0] - 0.5) < 1e-9)
    on = on[np.argsort(r[on, 1])]
    edges = np.column_stack([on[:-1], on[1:]])
    angle = np.full(len(edges), np.nan if assignment == "F" else 90.0)
    p = dataclasses.replace(p, creases=Creases(edges, [assignment] * len(edges), angle,
                                               np.zeros(len(edges), np.int64), ("hinge",)))
    write_mesh(tmp_path / "hinged.obj", p, np.column_stack([r, np.zeros(len(r))]))
    write_marks(tmp_path / "hinged.obj", p)
    return p


def test_a_flap_lifted_about_its_hinge_line_ends_where_the_rotation_puts_it(tmp_path):
    """Hold the right half (hinge excluded), turn the other side of the crease line
    ("side_of", the line read back from the marks file) 90 degrees about the hinge line
    through its end vertices: the flap sits exactly on the rotated rest positions; the
    free hinge vertices are put on the line by the solver, and no edge stretches (a
    free crease: no bend link across it).  Reference: the rotation written out by hand,
    (x, y) -> (0.5, y, -(x - 0.5)) (right-handed about +y, the line from (0.5, 0) to
    (0.5, 0.5))."""
    p = _hinged_rectangle(tmp_path)
    r = p.rest
    right = [int(v) for v in np.flatnonzero(r[:, 0] > 0.5 + 1e-9)]
    scene = parse_scene({
        "pattern": "hinged.obj",
        "steps": [{"grab": right},
                  {"move": {"vertices": {"side_of": {"near": [0.5, 0.25]}},
                            "rotate": {"axis": [{"near": [0.5, 0]}, {"near": [0.5, 0.5]}],
                                       "angle": 90}, "frames": 20}},
                  {"solve": {"tolerance": 1e-9, "max_iterations": 200}}]}, "m.json", tmp_path)
    flap = np.flatnonzero(r[:, 0] < 0.5 - 1e-9)
    assert len(scene.pattern.creases) == 5 and len(set(scene.pattern.creases.line)) == 5
    np.testing.assert_array_equal(scene.steps[1][1].vertices, flap)
    run = run_scene(scene)
    x = run.sim.positions
    want = np.column_stack([np.full(len(flap), 0.5), r[flap, 1], -(r[flap, 0] - 0.5)])
    assert np.abs(x[flap] - want).max() < 1e-9
    assert x[flap, 2].min() > 0.1 - 1e-9  # the flap stands up, the printed side in
    hinge = np.flatnonzero(np.abs(r[:, 0] - 0.5) < 1e-9)
    assert np.abs(x[hinge] - np.column_stack([r[hinge], np.zeros(len(hinge))])).max() < 1e-6
    assert np.abs(x[right, 2]).max() == 0.0 and run.sim.max_strain() < 1e-6


def test_move_translates_a_boundary_path_and_grabs_it(tmp_path):
    """A strip's right edge (a boundary path) translated up by 0.2 with the left edge
    held: the edge ends exactly 0.2 higher, and stays grabbed for later steps."""
    steps = [{"grab": {"path": [{"near": [0, 0]}, {"near": [0, 0.25]}]}},
             {"move": {"vertices": {"path": [{"near": [1, 0]}, {"near": [1, 0.25]}]},
                       "translate": [-0.1, 0, 0.2], "frames": 10}},
             {"drag": {"vertex": {"near": [1, 0]}, "to": [0.9, 0, 0.2], "frames": 1}}]
    scene = parse_scene({"pattern": {"generator": "rectangle", "width": 1, "height": 0.25,
                                     "nx": 20, "ny": 5}, "steps": steps}, "t.json", tmp_path)
    run = run_scene(scene)
    r, x = scene.pattern.rest, run.sim.positions
    right = np.flatnonzero(np.abs(r[:, 0] - 1) < 1e-9)
    np.testing.assert_allclose(x[right], np.column_stack([r[right] + [-0.1, 0], 0.2 +
                                                          0 * r[right, 0]]), atol=1e-12)
    assert run.sim.max_strain() < 1e-3


def test_move_errors_name_the_key(tmp_path):
    base = {"pattern": {"generator": "rectangle", "nx": 4, "ny": 2}}
    bad = [({"vertices": [0]}, "give 'translate', 'rotate' or both"),
           ({"vertices": [0], "rotate": {"axis": [0, 0, 0], "angle": 5}}, "rotate.axis"),
           ({"vertices": [0], "rotate": {"axis": [1, 1], "angle": 5}}, "two different"),
           ({"vertices": [0], "rotate": {"axis": [0, 1], "angle": 5, "about": [0, 0, 0]}},
            "rotate.about"),
           ({"vertices": [0], "translate": [0, 1]}, "move.translate"),
           ({"vertices": [99], "translate": [0, 0, 1]}, "out of range")]
    for spec, msg in bad:
        with pytest.raises(SceneError, match=msg) as err:
            parse_scene({**base, "steps": [{"move": spec}]}, "s.json", tmp_path)
        assert "\n" not in str(err.value) and "steps[0].move" in str(err.value)


def _two_strips():
    a = pp.patterns.rectangle(1.0, 0.25, 10, 3)
    n = a.n_vertices
    return Pattern.from_arrays(np.vstack([a.rest, a.rest + [0.0, 0.5]]),
                               np.vstack([a.triangles, a.triangles + n])), n


def test_pieces_are_placed_rigidly_and_one_nobody_touches_stays_bit_for_bit(tmp_path):
    """Piece 1 (found by a near point) turned 90 degrees about x through (0, 0.5, 0) and
    lifted: its vertices are at the hand-computed placement before and after piece 0
    is dragged, bit for bit; piece 0 bends."""
    two, n = _two_strips()
    write_mesh(tmp_path / "two.obj", two, np.column_stack([two.rest, np.zeros(2 * n)]))
    scene = parse_scene({
        "pattern": "two.obj",
        "pieces": [{"piece": {"near": [0.5, 0.6]},
                    "rotate": {"axis": [1, 0, 0], "angle": 90, "about": [0, 0.5, 0]},
                    "translate": [0, 0, 0.1]}],
        "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                  {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                            "frames": 5}},
                  {"solve": {"tolerance": 1e-6, "max_iterations": 50}}]}, "p.json", tmp_path)
    r = two.rest[n:]
    want = np.column_stack([r[:, 0], np.full(n, 0.5), r[:, 1] - 0.5 + 0.1])
    np.testing.assert_allclose(scene.positions[n:], want, atol=1e-15)
    placed = scene.positions[n:].copy()
    assert np.array_equal(scene.positions[:n], np.column_stack([two.rest[:n], np.zeros(n)]))
    run = run_scene(scene)
    assert np.array_equal(run.sim.positions[n:], placed)
    assert np.abs(run.sim.positions[:n, 2]).max() > 0.1
    assert run.sim.max_strain() < 1e-5


def test_pieces_errors_name_the_key(tmp_path):
    two, n = _two_strips()
    write_mesh(tmp_path / "two.obj", two, np.column_stack([two.rest, np.zeros(2 * n)]))
    bad = [([{"piece": 2}], r"pieces\[0\].piece: expected a piece 0..1"),
           ([{"piece": 0}, {"piece": {"near": [0, 0]}}], "placed already at pieces"),
           ([{"piece": 0, "rotate": {"axis": [0, 0, 0], "angle": 3}}], "pieces.0..rotate.axis"),
           ([{"piece": 0, "translate": [1, 2]}], r"pieces\[0\].translate"),
           ([{"piece": 0, "texture": "missing.png"}], r"pieces\[0\].texture"),
           ({"piece": 0}, "pieces: expected a list")]
    for spec, msg in bad:
        with pytest.raises(SceneError, match=msg) as err:
            parse_scene({"pattern": "two.obj", "pieces": spec, "steps": []}, "s.json", tmp_path)
        assert "\n" not in str(err.value)


def test_a_texture_per_piece_becomes_one_atlas(tmp_path):
    """Two pieces with their own images: the scene's pattern carries one atlas image,
    each piece's uv inside its own tile, and the atlas pixels there are that image's."""
    from PIL import Image

    two, n = _two_strips()
    write_mesh(tmp_path / "two.obj", two, np.column_stack([two.rest, np.zeros(2 * n)]))
    Image.new("RGB", (40, 20), (255, 0, 0)).save(tmp_path / "red.png")
    Image.new("RGB", (40, 20), (0, 0, 255)).save(tmp_path / "blue.png")
    scene = parse_scene({"pattern": "two.obj",
                         "pieces": [{"piece": 0, "texture": "red.png"},
                                    {"piece": 1, "texture": "blue.png"}],
                         "steps": []}, "s.json", tmp_path)
    assert scene.positions is None  # nothing moved: the flat pattern
    im = np.asarray(Image.open(scene.pattern.texture).convert("RGB"))
    h, w = im.shape[:2]
    for piece, colour in ((0, (255, 0, 0)), (1, (0, 0, 255))):
        uv = scene.pattern.uv[scene.sheet.piece == piece]
        px = np.clip((uv[:, 0] * w).astype(int), 0, w - 1)
        py = np.clip(((1 - uv[:, 1]) * h).astype(int), 0, h - 1)
        assert (im[py, px] == colour).all(), piece


def test_info_lists_the_pieces_a_scene_can_name(tmp_path, capsys):
    from paperpbd.cli.main import main

    two, n = _two_strips()
    write_mesh(tmp_path / "two.obj", two, np.column_stack([two.rest, np.zeros(2 * n)]))
    assert main(["info", str(tmp_path / "two.obj")]) == 0
    out = capsys.readouterr().out
    assert f"piece 0: {n} vertices, [0, 1] x [0, 0.25], first vertex 0" in out
    assert f"piece 1: {n} vertices, [0, 1] x [0.5, 0.75], first vertex {n}" in out


@pytest.mark.parametrize("placed", [False, True])
@pytest.mark.parametrize("shaping", [
    {"cylinder": {"a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]}, "distance": 0.3}},
    {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.3, 0.125, 0.0], "frames": 5,
              "shape": "cylinder"}}], ids=["cylinder", "shaped drag"])
def test_shaping_one_piece_never_moves_another(tmp_path, placed, shaping):
    """A cylinder rolls piece 0 (A and B brought close); piece 1, flat where the pattern
    has it or placed by the scene, keeps its positions bit for bit."""
    two, n = _two_strips()
    write_mesh(tmp_path / "two.obj", two, np.column_stack([two.rest, np.zeros(2 * n)]))
    pieces = [{"piece": 1, "rotate": {"axis": [1, 0, 0], "angle": 90, "about": [0, 0.5, 0]},
               "translate": [0, 0, 0.1]}] if placed else []
    scene = parse_scene({"pattern": "two.obj", "pieces": pieces,
                         "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                                   shaping,
                                   {"solve": {"tolerance": 1e-7, "max_iterations": 100}}]},
                        "s.json", tmp_path)
    start = scene.simulator().positions.copy()
    run = run_scene(scene)
    x = run.sim.positions
    assert np.array_equal(x[n:], start[n:])
    a, b = two.nearest_vertex([0, 0.125])[0], two.nearest_vertex([1, 0.125])[0]
    want = 0.3 if "cylinder" in shaping else np.linalg.norm([0.3, 0.125, 0.0] - start[a])
    assert abs(np.linalg.norm(x[a] - x[b]) - want) < 1e-6
    assert np.ptp(x[:n, 2]) > 0.3 and run.sim.max_strain() < 1e-6
