"""Nets made by unfold assemble into their solids through what a user runs: the scene
`unfold` writes, played by the scene runner with the default solver (auto)."""

import numpy as np
import pytest

from paperpbd.constraints.crease import fold_angle
from paperpbd.constraints.glue import glue_gaps
from paperpbd.pattern.unfold import unfold_mesh, write_net
from paperpbd.scene import load_scene, run_scene
from tests.test_assemble import rigid_fit
from tests.test_unfold import cube, icosahedron, octahedron


def assemble(tmp_path, points, faces):
    net = unfold_mesh(points, faces)
    write_net(net, tmp_path / "net.obj", tmp_path / "assemble.json")
    scene = load_scene(tmp_path / "assemble.json")
    run = run_scene(scene)
    sim, x = run.sim, run.sim.positions
    y = np.asarray(points, float)[net.model_vertex]
    edge = float(np.mean(scene.sheet.edge_rest_length))
    crease, glue = sim.model.row("crease"), sim.model.row("glue")
    return run, dict(
        position_error=np.linalg.norm(rigid_fit(x, y) - y, axis=1).max() / edge,
        seam_gap=glue_gaps(x, glue).max() / edge,
        strain=sim.max_strain(),
        theta=fold_angle(x, crease.verts), target=crease.target)


@pytest.mark.parametrize("solid", [cube, octahedron, icosahedron])
def test_unfolded_nets_assemble_with_the_default_solver(tmp_path, solid):
    points, faces = solid()[:2]
    run, r = assemble(tmp_path, points, faces)
    assert run.sim.method in ("newton", "hybrid")  # what auto picked
    # every vertex within 1e-4 of the edge length of where the solid has it
    assert r["position_error"] < 1e-4
    assert r["seam_gap"] < 1e-5
    assert r["strain"] < 1e-5
    # no crease the wrong way (polygon diagonals, held at 0, within 0.1 deg of flat),
    # and each at its dihedral
    folded = r["target"] != 0
    assert np.all(np.sign(r["theta"][folded]) == np.sign(r["target"][folded]))
    assert np.degrees(np.abs(r["theta"] - r["target"]).max()) < 0.1
    m = run.metrics()
    assert m["seams"] > 0 and m["creases"] == len(r["target"]) and m["pieces"] == 1
    assert m["max_seam_gap"] < 1e-5 and m["max_crease_error_deg"] < 0.1


def test_a_four_piece_low_poly_model_assembles_through_the_scene(tmp_path):
    """224 faces, unfolded into 4 pieces laid out apart: the glue step carries each
    loose piece to its seam, then zips; every vertex ends on the model."""
    from tests.test_unfold import bumpy_sphere

    points, faces = bumpy_sphere()
    run, r = assemble(tmp_path, points, faces)
    assert run.metrics()["pieces"] == 4
    assert r["position_error"] < 1e-4
    assert r["seam_gap"] < 1e-5
    assert r["strain"] < 1e-5


def test_the_soft_start_folds_a_net_in_fewer_iterations(tmp_path, monkeypatch):
    """newton starts a call on a creased sheet with a 100 times softer stretch penalty
    (SOFT_PENALTY): the flaps turn in longer steps.  The cube net's scene (fold, glue,
    solve) measured 2026-12-17: 120 iterations, against 187 with the stiff penalty
    throughout (457 before newton's geodesic correction of rejected steps; the bumpy
    sphere's net: 224 against 1806); both end within the solve's tolerance.  Measured
    without the fold's rigid motion (shaping/rigid_fold.py), which folds a net exactly and
    leaves its solver nothing to do (the next test), and without its frames continuing
    the last frame's motion (61 and 62 iterations with it)."""
    from paperpbd.shaping import rigid_fold
    from paperpbd.solvers import newton

    monkeypatch.setattr(rigid_fold, "plan", lambda *args: None)
    monkeypatch.setattr(rigid_fold.RegionMotion, "continued", lambda *args: None)
    points, faces = cube()[:2]
    runs, default = {}, newton.SOFT_PENALTY
    for soft in (default, 1.0):
        monkeypatch.setattr(newton, "SOFT_PENALTY", soft)
        run, r = assemble(tmp_path / str(soft), points, faces)
        assert run.sim.method == "newton"
        assert all(s["converged"] for s in run.metrics()["solves"])
        assert r["position_error"] < 1e-5 and r["strain"] < 1e-6
        runs[soft] = run.metrics()["iterations"]
    assert runs[default] < 0.75 * runs[1.0], runs


def test_a_net_folds_by_its_rigid_motion(tmp_path):
    """A net's creases cut it into a tree of faces: each fold frame starts from every
    face turned about its crease to the frame's angle, so the fold, the glue and the
    solve after them run no solver iteration (the cube: 120 without the motion, the
    test above) and the model closes exactly."""
    points, faces = cube()[:2]
    run, r = assemble(tmp_path, points, faces)
    m = run.metrics()
    assert all(s["converged"] for s in m["solves"])
    assert m["iterations"] == 0, m["iterations"]
    assert r["position_error"] < 1e-12 and r["seam_gap"] < 1e-12 and r["strain"] < 1e-12, r
