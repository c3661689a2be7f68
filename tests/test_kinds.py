"""Every solver handles every constraint kind through the same interface (issue 10):
each kind's Gauss-Newton rows and projection against plain numpy references, then
gs, newton, pd and hybrid each satisfying a problem that only that kind can solve."""

import dataclasses

import numpy as np
import pytest

from paperpbd.constraints.crease import crease_constraints, fold_angle
from paperpbd.constraints.glue import seam_constraints
from paperpbd.model import Model
from paperpbd.pattern.marks import Creases, Seam
from paperpbd.pattern.pattern import Pattern
from paperpbd.sheet import SheetModel
from paperpbd.simulator import Simulator
from paperpbd.solvers import GaussNewtonSolver
from paperpbd.state import Control
from tests.reference import crease_reference

METHODS = ("gs", "newton", "pd", "hybrid")


def hinge_sheet():
    """Two triangles sharing the edge (0, 1) along y: a crease there (valley, 90 deg)."""
    p = Pattern.from_arrays([[0, 0], [0, 1], [-1, 0.5], [1, 0.5]], [[0, 1, 2], [1, 0, 3]])
    return SheetModel(dataclasses.replace(
        p, creases=Creases([[0, 1]], ["V"], [90.0], [0], ("hinge",))))


def two_pieces():
    """Two unit squares side by side, 0.5 apart: piece A's right edge (1,0)-(1,1) is
    glued onto piece B's left edge (1.5,0)-(1.5,1)."""
    a = [[0, 0], [1, 0], [1, 1], [0, 1]]
    b = [[1.5, 0], [2.5, 0], [2.5, 1], [1.5, 1]]
    tri = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]
    return SheetModel(Pattern.from_arrays(a + b, tri)), Seam([1, 2], [4, 7])


# ------------------------------------------------------------------ numpy references

def _link_residuals(x, sheet):
    d = x[sheet.links[:, 0]] - x[sheet.links[:, 1]]
    return np.linalg.norm(d, axis=1) - sheet.link_rest_length


def _glue_residuals(x, kind):
    w = kind.params[:, :3]
    v = kind.verts
    return (x[v[:, 0]] - (w[:, :, None] * x[v[:, 1:]]).sum(1)).ravel()


def _crease_residuals(x, kind):
    lh, unsigned = kind.params[:, 0], kind.params[:, 1] > 0
    return np.array([crease_reference(x, kind.verts[k], lh[k], kind.target[k], unsigned[k])[1]
                     for k in range(len(kind))])


def _gauss_newton_reference(f, x, w):
    """grad = J^T W c and H = J^T W J, J by central differences of the residuals f."""
    c = f(x)
    jac = np.zeros((len(c), x.size))
    h = 1e-7
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        jac[:, i] = (f(x + e.reshape(x.shape)) - f(x - e.reshape(x.shape))) / (2 * h)
    return jac.T @ (w * c), jac.T @ (w[:, None] * jac)


def _assembled(kind_index, model, x, weight, target=None):
    """The kind's own Gauss-Newton rows, assembled by the solver's sparse pattern with
    nothing grabbed, as a dense gradient and matrix."""
    solver = GaussNewtonSolver(model)
    solver.refresh(Control())
    pat = solver._build_pattern(False)
    kind = model.kinds[kind_index]
    kind.assemble(x, weight, solver.dof, pat.slots[kind_index], pat.data, pat.grad, target)
    import scipy.sparse as sp

    h = sp.csr_matrix((pat.data, pat.indices, pat.indptr)).toarray()
    return pat.grad.copy(), h


def test_links_rows_match_numpy(rng):
    sheet = hinge_sheet()
    model = Model(sheet, bend_stiffness=0.5)
    x = sheet.flat_positions() + 0.1 * rng.standard_normal((4, 3))
    x[3] = [0.2, 0.5, 0.0]  # bend link (2, 3) compressed: active
    w = np.where(sheet.link_is_bend, 0.5, 7.0)
    got_g, got_h = _assembled(0, model, x, w)
    ref_g, ref_h = _gauss_newton_reference(lambda y: _link_residuals(y, sheet), x, w)
    np.testing.assert_allclose(got_g, ref_g, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(got_h, ref_h, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("kind_name", ["crease", "glue"])
def test_row_kind_rows_match_numpy(kind_name, rng):
    if kind_name == "crease":
        sheet = hinge_sheet()
        kind = crease_constraints(sheet)
        f = lambda y: _crease_residuals(y, kind)  # noqa: E731
        x = sheet.flat_positions() + 0.1 * rng.standard_normal((4, 3))
        w = np.full(1, 3.0)
        wr = w
    else:
        sheet, seam = two_pieces()
        kind = seam_constraints(sheet, [seam])
        f = lambda y: _glue_residuals(y, kind)  # noqa: E731
        x = sheet.flat_positions() + 0.1 * rng.standard_normal((8, 3))
        w = np.full(len(kind), 3.0)
        wr = np.repeat(w, 3)
    model = Model(sheet, 0.05, (kind,))
    got_g, got_h = _assembled(1, model, x, w)
    ref_g, ref_h = _gauss_newton_reference(f, x, wr)
    np.testing.assert_allclose(got_g, ref_g, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(got_h, ref_h, rtol=1e-5, atol=1e-6)
    # one XPBD sweep of a hard kind against the textbook update, row by row
    got = x.copy()
    inv_mass = np.ones(len(x))
    kind.project(got, inv_mass, np.zeros((len(kind), kind.n_rows)), np.full(len(kind), np.inf), 1)
    ref = x.copy()
    for k in range(len(kind)):
        for q in range(kind.n_rows):
            def row(y, k=k, q=q):
                return f(y)[k * kind.n_rows + q]
            g = np.array([(row(ref + e) - row(ref - e)) / 2e-7
                          for e in 1e-7 * np.eye(ref.size).reshape(-1, *ref.shape)])
            ref = ref - row(ref) / (g @ g) * g.reshape(ref.shape)
    np.testing.assert_allclose(got, ref, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_every_solver_folds_a_crease(method):
    """The crease alone moves the free wing: fold to 90 deg, edges kept."""
    sheet = hinge_sheet()
    sim = Simulator(sheet, method=method, iterations=200, tolerance=1e-8,
                    constraints=(crease_constraints(sheet),))
    sim.grab([0, 1, 2])
    for f in range(1, 11):
        sim.set_row_target("crease", np.radians([90.0 * f / 10]))
        sim.step()
    sim.solve(1e-8, 5000)
    theta = np.degrees(fold_angle(sim.positions, sim.model.row("crease").verts))[0]
    assert abs(theta - 90.0) < 0.1
    assert sim.max_strain() < 1e-5
    # a valley brings the printed (+z) sides together: the wing rises
    assert sim.positions[3, 2] > 0.4


@pytest.mark.parametrize("method", METHODS)
def test_every_solver_closes_a_glue_seam(method):
    """Glue alone pulls the free piece B onto piece A's edge (B's left edge meets A's
    right edge); nothing else acts on B."""
    sheet, seam = two_pieces()
    sim = Simulator(sheet, method=method, iterations=300, tolerance=1e-9,
                    constraints=(seam_constraints(sheet, [seam]),))
    sim.grab([0, 1, 2, 3])
    sim.set_row_scale("glue", np.ones(len(sim.model.row("glue"))))
    for _ in range(20):
        sim.step()
    x = sim.positions
    assert np.linalg.norm(x[4] - x[1]) < 1e-6 and np.linalg.norm(x[7] - x[2]) < 1e-6
    assert sim.max_strain() < 1e-5
