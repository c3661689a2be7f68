"""Nets made by unfold fold and zip back into their models with the crease and glue rows.

The driver is a plain XPBD loop over the generic row kernels (the solvers wire the
kinds in their own way): stretch rows (hard), crease rows driven from flat to their
targets, then the seams zipped in order of arc length, then iterations at the end.
"""

import numpy as np
import pytest

from paperpbd.constraints.crease import crease_constraints, fold_angle
from paperpbd.constraints.glue import glue_gaps, seam_constraints, zip_activation
from paperpbd.constraints.rows import project_rows
from paperpbd.pattern.marks import Creases
from paperpbd.pattern.unfold import unfold_mesh
from tests.test_crease import stretch_rows
from tests.test_unfold import bumpy_sphere, cube, icosahedron, octahedron


def rigid_fit(x, y):
    """x (N, 3) moved onto y by the best rotation and translation (Kabsch)."""
    xc, yc = x - x.mean(0), y - y.mean(0)
    u, _, vt = np.linalg.svd(xc.T @ yc)
    r = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    return xc @ r + y.mean(0)


def sweep(rows, x, inv_mass, target, iterations=1):
    lam = np.zeros((len(rows), rows.n_rows))
    project_rows(x, inv_mass, rows.residual, rows.verts, rows.params, target,
                 rows.compliance(), rows.mode, lam, rows.n_rows, iterations)


def assemble(points, faces, fold_frames=60, glue_frames=40, per_frame=20, final=2000):
    net = unfold_mesh(points, faces)
    pat = net.pattern
    creases = crease_constraints(pat)
    nf = len(net.flat_edges)
    # a polygon's diagonals held flat (the sheet's bend resistance does this in a scene)
    flat = crease_constraints(pat, Creases(net.flat_edges, ["V"] * nf, np.zeros(nf),
                                           np.zeros(nf, np.int64)))
    glue = seam_constraints(pat)
    stretch, edges, rest = stretch_rows(pat)
    x = np.column_stack([pat.rest, np.zeros(pat.n_vertices)])
    inv_mass = np.ones(pat.n_vertices)
    inv_mass[np.unique(pat.triangles[net.triangle_face == net.triangle_face[0]])] = 0.0

    def frame(fold_target, activation, iterations):
        for _ in range(iterations):
            sweep(creases, x, inv_mass, fold_target)
            sweep(flat, x, inv_mass, flat.target)
            sweep(glue, x, inv_mass, activation)
            sweep(stretch, x, inv_mass, stretch.target, 3)

    closed = np.zeros(len(glue))
    for f in range(1, fold_frames + 1):
        frame(creases.target * f / fold_frames, closed, per_frame)
    for f in range(1, glue_frames + 1):
        frame(creases.target, zip_activation(glue, f / glue_frames), per_frame)
    frame(creases.target, np.ones(len(glue)), final)
    y = points[net.model_vertex]
    edge = rest.mean()
    return dict(
        pieces=net.n_pieces,
        position_error=np.linalg.norm(rigid_fit(x, y) - y, axis=1).max() / edge,
        strain=np.abs(np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1) / rest - 1).max(),
        crease_error=np.abs(fold_angle(x, creases.verts) - creases.target).max(),
        seam_gap=glue_gaps(x, glue).max() / edge)


def check(result):
    assert result["position_error"] < 1e-4
    assert result["seam_gap"] < 1e-5
    assert result["strain"] < 1e-5
    assert np.degrees(result["crease_error"]) < 0.1  # and so no crease the wrong way


@pytest.mark.parametrize("solid", [cube, octahedron, icosahedron])
def test_platonic_nets_assemble_into_their_solids(solid):
    points, faces = solid()[:2]
    check(assemble(points, faces))


@pytest.mark.slow
def test_a_four_piece_net_of_224_faces_assembles():
    points, faces = bumpy_sphere()
    result = assemble(points, faces, final=40000)
    assert result["pieces"] == 4
    check(result)
