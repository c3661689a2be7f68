"""The fold and glue scene steps, grab sets and several pieces, played as a user plays
them (scene files, the default solver)."""

import dataclasses

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.constraints.crease import crease_constraints, fold_angle
from paperpbd.errors import SceneError
from paperpbd.pattern.marks import Creases
from paperpbd.pattern.pattern import Pattern
from paperpbd.scene import parse_scene, run_scene

STRIP = {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 20, "ny": 5}
LEFT = [{"near": [0, 0]}, {"near": [0, 0.25]}]
RIGHT = [{"near": [1, 0]}, {"near": [1, 0.25]}]


def _edge_gap(run):
    """Largest distance between the strip's two short edges, vertex by vertex."""
    p, x = run.scene.pattern, run.sim.positions
    left = np.flatnonzero(np.abs(p.rest[:, 0]) < 1e-9)
    right = np.flatnonzero(np.abs(p.rest[:, 0] - 1) < 1e-9)
    left, right = left[np.argsort(p.rest[left, 1])], right[np.argsort(p.rest[right, 1])]
    return float(np.linalg.norm(x[left] - x[right], axis=1).max())


def test_a_strip_glued_end_to_end_closes_along_its_whole_seam(tmp_path):
    """Rolled nearly shut (a 0.05 gap), let go, glued: the two short edges meet at
    every vertex, not only where the strip was held."""
    scene = parse_scene({
        "pattern": STRIP,
        "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                  {"cylinder": {"a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]},
                                "distance": 0.05}},
                  {"release": "all"},
                  {"glue": {"seams": [{"a": LEFT, "b": RIGHT}], "frames": 10}},
                  {"solve": {"tolerance": 1e-7, "max_iterations": 400}}]}, "ring.json", tmp_path)
    run = run_scene(scene)
    m = run.metrics()
    assert m["seams"] == 1
    assert _edge_gap(run) < 1e-6  # the whole seam, every vertex
    assert m["max_seam_gap"] < 1e-6
    assert m["max_strain"] < 1e-5


def test_a_piece_nobody_touches_stays_exactly_where_it_is():
    """Two strips; one is grabbed and dragged, the other is left alone: its vertices
    keep their positions bit for bit, whichever solver runs."""
    a = pp.patterns.rectangle(1.0, 0.25, 10, 3)
    b_rest = a.rest + [0.0, 0.5]
    n = a.n_vertices
    two = Pattern.from_arrays(np.vstack([a.rest, b_rest]),
                              np.vstack([a.triangles, a.triangles + n]))
    sheet = pp.SheetModel(two)
    assert sheet.n_pieces == 2
    for method in ("auto", "gs", "hybrid"):
        sim = pp.Simulator(sheet, method=method, iterations=20)
        still = sim.positions[n:].copy()
        end = two.nearest_vertex([1, 0.125])[0]
        sim.grab([two.nearest_vertex([0, 0.125])[0], end])
        sim.drag(end, [0.6, 0.125, 0.3], frames=5)
        sim.release()
        sim.solve(1e-6, 50)
        assert np.array_equal(sim.positions[n:], still), method
        assert not np.array_equal(sim.positions[:n], sheet.flat_positions()[:n])


def _hinge_sheet(angle):
    p = Pattern.from_arrays([[0, 0], [0, 1], [-1, 0.5], [1, 0.5]], [[0, 1, 2], [1, 0, 3]])
    return pp.SheetModel(dataclasses.replace(
        p, creases=Creases([[0, 1]], ["V" if angle >= 0 else "M"], [angle], [0], ("h",))))


@pytest.mark.parametrize("angle", [0.0, 180.0, -180.0])
def test_a_crease_held_flat_or_folded_flat_stays_finite_and_exact(angle):
    """1000 frames at exactly 0 and at +-180 degrees (folded flat): no flip, no NaN."""
    sheet = _hinge_sheet(angle)
    kind = crease_constraints(sheet)
    sim = pp.Simulator(sheet, method="newton", iterations=3, tolerance=1e-9, constraints=(kind,))
    sim.grab([0, 1, 2])
    sim.set_row_target("crease", kind.target)
    sim.solve(1e-10, 200)  # fold it there first
    for _ in range(1000):
        sim.step()
        assert np.isfinite(sim.positions).all()
    theta = np.degrees(fold_angle(sim.positions, kind.verts))[0]
    err = (theta - angle + 180.0) % 360.0 - 180.0
    assert abs(err) < 1e-3
    assert sim.max_strain() < 1e-6


def _cube_net(tmp_path):
    import json

    from paperpbd.pattern.unfold import unfold_mesh, write_net
    from tests.test_unfold import cube

    points, faces = cube()[:2]
    write_net(unfold_mesh(points, faces), tmp_path / "net.obj", tmp_path / "a.json")
    held = json.loads((tmp_path / "a.json").read_text())["steps"][0]  # the first face
    return "net.obj", held


def test_fold_step_by_angle_then_by_fraction(tmp_path):
    """A fold by "angle" turns every chosen crease to that angle in its own direction
    (the cube's tree creases are mountains: -45); "fraction" 1 then takes them to the
    pattern's -90.  Polygon diagonals stay flat throughout."""
    net, held = _cube_net(tmp_path)
    steps = [held, {"fold": {"angle": 45, "frames": 10}}]
    run = run_scene(parse_scene({"pattern": net, "steps": steps}, "f.json", tmp_path))
    kind = run.sim.model.row("crease")
    theta = np.degrees(fold_angle(run.sim.positions, kind.verts))
    tree = kind.target != 0
    np.testing.assert_allclose(theta[tree], -45.0, atol=0.1)
    np.testing.assert_allclose(theta[~tree], 0.0, atol=0.1)
    steps.append({"fold": {"fraction": 1.0, "frames": 10}})
    run = run_scene(parse_scene({"pattern": net, "steps": steps}, "f.json", tmp_path))
    theta = np.degrees(fold_angle(run.sim.positions, kind.verts))
    np.testing.assert_allclose(theta[tree], -90.0, atol=0.1)
    assert run.metrics()["max_crease_error_deg"] < 0.1


def test_bad_assembly_input_is_one_clear_line(tmp_path):
    def fails(steps, match, pattern=STRIP):
        with pytest.raises(SceneError, match=match):
            parse_scene({"pattern": pattern, "steps": steps}, "bad.json", tmp_path)

    # glue paths of different lengths (a short edge onto a long one)
    fails([{"glue": {"seams": [{"a": LEFT, "b": [{"near": [0, 0]}, {"near": [1, 0]}]}]}}],
          r"bad.json: steps\[0\].glue.seams\[0\]: .*differ")
    fails([{"fold": {"frames": 5}}], "has no creases to fold")
    fails([{"glue": {"seams": "all"}}], "names no seams")
    fails([{"grab": {"path": [{"near": [0, 0]}]}}], r"steps\[0\].grab.path: expected at least 2")
    net = _cube_net(tmp_path)[0]
    fails([{"fold": {"angle": 200}}], r"steps\[0\].fold.angle: must be <= 180", net)
    fails([{"fold": {"creases": [999]}}], r"steps\[0\].fold.creases\[0\]: expected a crease edge",
          net)


def test_the_diagonal_crease_pattern_folds_into_its_folded_form(tmp_path):
    """diagonal-cp.fold folded flat (its valley at 180 degrees) is diagonal-folded.fold
    within 1e-6 after rigid alignment; written back as FOLD with a foldedForm frame."""
    import json
    from pathlib import Path

    from paperpbd.core.geometry import rigid_align
    from paperpbd.pattern.io import write_mesh

    data = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "fold"
    if not data.is_dir():
        pytest.skip("the shared FOLD examples are not beside the repository")
    scene = parse_scene({"pattern": str(data / "diagonal-cp.fold"),
                         "steps": [{"grab": [0, 1, 3]},
                                   {"fold": {"creases": "all", "frames": 30}},
                                   {"solve": {"tolerance": 1e-9, "max_iterations": 200}}]},
                        "d.json", tmp_path)
    run = run_scene(scene)
    out = write_mesh(tmp_path / "folded.fold", scene.pattern, run.sim.positions)
    written = json.loads(out.read_text())
    frame = written["file_frames"][0]
    assert "foldedForm" in frame["frame_classes"]
    x = np.array(frame["vertices_coords"], float)
    y = np.array(json.loads((data / "diagonal-folded.fold").read_text())["vertices_coords"],
                 float)
    y = np.column_stack([y, np.zeros(len(y))])
    assert np.abs(rigid_align(x, y) - y).max() < 1e-6
