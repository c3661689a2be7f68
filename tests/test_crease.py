"""Crease kind: signed fold angle, residual and gradient, projection and Gauss-Newton rows."""

import math

import numba as nb
import numpy as np
import pytest

from paperpbd.constraints.base import RowConstraints
from paperpbd.constraints.crease import (
    crease_constraints,
    crease_edge_mask,
    crease_hinges,
    crease_line_near,
    crease_residual,
    crease_side,
    fold_angle,
)
from paperpbd.constraints.rows import assemble_rows, project_rows, rows_energy
from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases
from paperpbd.pattern.pattern import Pattern
from paperpbd.sheet import SheetModel
from tests.reference import crease_reference

HINGE = np.array([[0, 1, 2, 3]])


def wing_config(angle, tilt=0.0):
    """Hinge 0 -> 1 on the x axis, wing 2 left (+y) flat, wing 3 right (-y) turned up by
    ``angle`` about the hinge: a valley of ``angle`` radians when angle > 0."""
    return np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.3, 0.8, tilt],
                     [0.6, -math.cos(angle), math.sin(angle)]])


def residual(x, target, unsigned=False, lh=1.0):
    c, g = np.zeros(1), np.zeros((1, 4, 3))
    r = crease_residual(x, HINGE, np.array([[lh, float(unsigned)]]), np.array([target]), 0, c, g)
    assert r == 1
    return c[0], g[0].copy()


def test_valley_is_positive_on_a_hand_built_fold():
    # the wing right of the hinge raised towards the printed side (+z): a valley
    for deg in (1, 30, 90, 150, 179):
        x = wing_config(math.radians(deg))
        assert fold_angle(x, HINGE)[0] == pytest.approx(math.radians(deg), abs=1e-13)
        x[:, 2] *= -1  # mirrored below the sheet: the wing falls away, a mountain
        assert fold_angle(x, HINGE)[0] == pytest.approx(-math.radians(deg), abs=1e-13)
    # raising the other wing instead is a valley too
    x = np.array([[0, 0, 0], [1, 0, 0], [0.5, math.cos(0.4), math.sin(0.4)], [0.5, -1, 0]], float)
    assert fold_angle(x, HINGE)[0] == pytest.approx(0.4, abs=1e-13)


@pytest.mark.parametrize("unsigned", [False, True])
def test_residual_and_gradient_match_reference_and_finite_differences(unsigned):
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = wing_config(rng.uniform(-3.0, 3.0), tilt=rng.uniform(-0.3, 0.3))
        x += rng.normal(scale=0.05, size=x.shape)
        target = rng.uniform(-3.0, 3.0)
        lh = rng.uniform(0.5, 2.0)
        c, g = residual(x, target, unsigned, lh)
        ang, c_ref, g_ref = crease_reference(x, HINGE[0], lh, target, unsigned)
        assert fold_angle(x, HINGE)[0] == pytest.approx(ang, abs=1e-12)
        assert c == pytest.approx(c_ref, abs=1e-12)
        np.testing.assert_allclose(g, g_ref, atol=1e-12)
        h = 1e-6
        fd = np.zeros((4, 3))
        for v in range(4):
            for s in range(3):
                xp, xm = x.copy(), x.copy()
                xp[v, s] += h
                xm[v, s] -= h
                fd[v, s] = (residual(xp, target, unsigned, lh)[0]
                            - residual(xm, target, unsigned, lh)[0]) / (2 * h)
        np.testing.assert_allclose(g, fd, atol=1e-7)


def test_exactly_flat_and_fully_folded_are_finite_with_the_right_sign():
    flat = wing_config(0.0)
    assert fold_angle(flat, HINGE)[0] == 0.0
    c, g = residual(flat, math.radians(90))
    assert c == pytest.approx(-math.pi / 2) and np.isfinite(g).all()
    # the only pull out of the plane: wing 3 moves up (+z) to make a valley
    assert g[3, 2] > 0 and g[2, 2] > 0
    c, g = residual(flat, math.radians(-90))
    assert c == pytest.approx(math.pi / 2) and g[3, 2] > 0  # c > 0: the step moves it down
    # folded flat: wing 3 lies exactly on wing 2's side (atan2 gives +pi or -pi)
    for z in (0.0, -0.0):
        folded = np.array([[0, 0, 0], [1, 0, 0], [0.3, 0.8, 0.0], [0.6, 1.0, z]])
        assert abs(fold_angle(folded, HINGE)[0]) == pytest.approx(math.pi)
        for target_deg, expect in ((180, 0.0), (-180, 0.0), (90, math.pi / 2),
                                   (-90, -math.pi / 2)):
            c, g = residual(folded, math.radians(target_deg))
            assert c == pytest.approx(expect, abs=1e-12), target_deg
            assert np.isfinite(g).all() and np.abs(g).max() > 0
    # continuous through +-180: just short of and just past a flat fold
    c1, _ = residual(wing_config(math.pi - 1e-7), math.pi)
    c2, _ = residual(wing_config(math.pi + 1e-7), math.pi)
    assert c1 == pytest.approx(-1e-7, abs=1e-12) and c2 == pytest.approx(1e-7, abs=1e-12)


@nb.njit(cache=True, inline="always")
def stretch_residual(x, verts, params, target, k, c, g):
    """A plain distance constraint |x_i - x_j| - rest, for these tests only."""
    i, j = verts[k, 0], verts[k, 1]
    d0, d1, d2 = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
    length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    c[0] = length - params[k, 0]
    g[0, 0, 0], g[0, 0, 1], g[0, 0, 2] = d0 / length, d1 / length, d2 / length
    g[0, 1, 0], g[0, 1, 1], g[0, 1, 2] = -d0 / length, -d1 / length, -d2 / length
    return 1


def square_pattern(creases):
    """Unit square, triangles (0, 1, 2) and (0, 2, 3), crease along the diagonal 0-2."""
    p = Pattern.from_arrays([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    return Pattern(p.rest, p.triangles, p.uv, creases=creases)


def stretch_rows(pattern):
    t = pattern.triangles
    e = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), 1), axis=0)
    rest = np.linalg.norm(pattern.rest[e[:, 0]] - pattern.rest[e[:, 1]], axis=1)
    return RowConstraints("stretch", e, rest[:, None], np.zeros(len(e)), np.full(len(e), np.inf),
                          1, stretch_residual), e, rest


def fold(pattern, crease_deg, frames, start=None, assignment="V"):
    rows = crease_constraints(pattern, Creases([[0, 2]], [assignment], [crease_deg], [0],
                                               ("diag",)))
    stretch, e, rest = stretch_rows(pattern)
    x = np.column_stack([pattern.rest, np.zeros(4)]) if start is None else start.copy()
    inv_mass = np.ones(4)
    for _ in range(frames):
        lam_c, lam_s = np.zeros((1, 1)), np.zeros((len(e), 1))
        project_rows(x, inv_mass, rows.residual, rows.verts, rows.params, rows.target,
                     rows.compliance(), rows.mode, lam_c, 1, 1)
        project_rows(x, inv_mass, stretch.residual, stretch.verts, stretch.params,
                     stretch.target, stretch.compliance(), stretch.mode, lam_s, 1, 5)
    strain = np.abs(np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1) / rest - 1).max()
    return x, fold_angle(x, rows.verts)[0], strain


def test_projection_folds_a_valley_to_90_degrees_keeping_edge_lengths():
    pattern = square_pattern(Creases())
    x, theta, strain = fold(pattern, 90.0, 200)
    assert math.degrees(theta) == pytest.approx(90.0, abs=0.1)
    assert strain < 1e-5
    # a valley: the wing vertices rise towards the printed side (+z)
    assert x[1, 2] - x[0, 2] > 0 or x[3, 2] - x[0, 2] > 0


@pytest.mark.parametrize("start_deg", [-10.0, 10.0])
def test_an_unassigned_crease_folds_to_its_angle_on_the_side_it_starts(start_deg):
    pattern = square_pattern(Creases())
    x0 = np.column_stack([pattern.rest, np.zeros(4)])
    # wing vertex 3 (left of the hinge 0 -> 2) turned by start_deg about the diagonal
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    v = x0[3] - x0[0]
    a = math.radians(start_deg)
    x0[3] = (v * math.cos(a) + np.cross(axis, v) * math.sin(a)
             + axis * (axis @ v) * (1 - math.cos(a)))
    theta0 = fold_angle(x0, crease_constraints(square_pattern(
        Creases([[0, 2]], ["U"], [90.0], [0], ("d",)))).verts)[0]
    assert abs(math.degrees(theta0)) == pytest.approx(10.0)
    _, theta, strain = fold(pattern, 90.0, 200, start=x0, assignment="U")
    assert math.degrees(theta) == pytest.approx(90.0 * np.sign(theta0), abs=0.1)
    assert strain < 1e-5


@pytest.mark.parametrize("deg", [0.0, 180.0, -180.0])
def test_creases_held_at_0_and_180_for_1000_frames_stay_exact(deg):
    pattern = square_pattern(Creases())
    start = np.column_stack([pattern.rest, np.zeros(4)])
    if deg:
        start[3] = [1.0, 0.0, 0.0]  # wing 3 folded flat onto wing 1 (printed sides together)
    x, theta, strain = fold(pattern, deg, 1000, start)
    assert np.isfinite(x).all()
    assert abs(math.degrees(theta)) == pytest.approx(abs(deg), abs=1e-9)
    np.testing.assert_array_equal(x, start)


def test_builder_finds_the_two_triangles_and_drops_free_creases():
    p = square_pattern(Creases([[2, 0], [0, 2]], ["V", "F"], [45.0, np.nan], [0, 1],
                               ("a", "b")))
    rows = crease_constraints(p, weight=7.0)
    assert len(rows) == 1 and rows.n_rows == 1
    i, j, k, l = rows.verts[0]
    assert (i, j) == (0, 2)
    # (i, j, k) and (j, i, l) are counter-clockwise triangles of the pattern
    tri = {tuple(np.roll(t, r)) for t in p.triangles.tolist() for r in range(3)}
    assert (i, j, k) in tri and (j, i, l) in tri
    assert rows.target[0] == pytest.approx(math.radians(45))
    assert rows.params[0, 0] == pytest.approx(math.sqrt(2)) and rows.weight[0] == 7.0
    sheet = SheetModel(p)
    mask = crease_edge_mask(sheet)  # both creases, the free one too, carry no bend link
    assert sheet.edges[mask].tolist() == [[0, 2]] and mask[sheet.bend_hinge].all()
    from_sheet = crease_constraints(sheet, weight=7.0)  # a SheetModel works too
    np.testing.assert_array_equal(from_sheet.verts, rows.verts)
    np.testing.assert_array_equal(from_sheet.params, rows.params)


def test_bad_creases_are_one_line_errors():
    p = square_pattern(Creases([[1, 3]], ["M"], [-90.0], [0], ("crease-7",)))
    with pytest.raises(PatternError, match="crease crease-7: edge .1, 3. is not an edge"):
        crease_constraints(p)
    p = square_pattern(Creases([[0, 1]], ["M"], [-90.0], [0], ("rim",)))
    with pytest.raises(PatternError, match="crease rim: .* lies on the boundary"):
        crease_constraints(p)
    p = square_pattern(Creases([[0, 2]], ["V"], [190.0], [0], ("steep",)))
    with pytest.raises(PatternError, match=r"crease steep: fold angle 190.0 .*\[-180, 180\]"):
        crease_constraints(p)
    with pytest.raises(PatternError):
        crease_hinges(p.triangles, [[0, 5]])


def dense_slots(verts, n):
    """slots (K, A, A, 3, 3) into a dense (3N, 3N) matrix flattened, every vertex free."""
    k, a = verts.shape
    slots = np.zeros((k, a, a, 3, 3), np.int64)
    for q in range(k):
        for p in range(a):
            for r in range(a):
                for s in range(3):
                    for t in range(3):
                        slots[q, p, r, s, t] = (3 * verts[q, p] + s) * 3 * n + 3 * verts[q, r] + t
    return slots


def check_gauss_newton(rows, x):
    """assemble_rows against finite differences of rows_energy and of the residual
    (hard rows, weight inf, are assembled with weight 1: a solver's own hard weight)."""
    import dataclasses

    rows = dataclasses.replace(rows, weight=np.where(np.isinf(rows.weight), 1.0, rows.weight))
    n = len(x)
    dof = 3 * np.arange(n, dtype=np.int64)
    data, grad = np.zeros(9 * n * n), np.zeros(3 * n)
    args = (rows.residual, rows.verts, rows.params, rows.target)
    energy = assemble_rows(x, *args, rows.weight, rows.mode, rows.n_rows, dof,
                           dense_slots(rows.verts, n), data, grad)
    assert energy == pytest.approx(rows_energy(x, *args, rows.weight, rows.mode, rows.n_rows))

    def rows_of(y):
        out = []
        c, g = np.zeros(rows.n_rows), np.zeros((rows.n_rows, rows.arity, 3))
        for q in range(len(rows)):
            r = rows.residual(y, rows.verts, rows.params, rows.target, q, c, g)
            out.extend(np.sqrt(rows.weight[q]) * c[:r])
        return np.array(out)

    h = 1e-6
    jac = np.zeros((len(rows_of(x)), 3 * n))
    fd_grad = np.zeros(3 * n)
    for d in range(3 * n):
        xp, xm = x.copy(), x.copy()
        xp.flat[d] += h
        xm.flat[d] -= h
        jac[:, d] = (rows_of(xp) - rows_of(xm)) / (2 * h)
        fd_grad[d] = (rows_energy(xp, *args, rows.weight, rows.mode, rows.n_rows)
                      - rows_energy(xm, *args, rows.weight, rows.mode, rows.n_rows)) / (2 * h)
    scale = max(1.0, np.abs(grad).max())
    np.testing.assert_allclose(grad, fd_grad, atol=1e-6 * scale)
    np.testing.assert_allclose(data.reshape(3 * n, 3 * n), jac.T @ jac,
                               atol=1e-6 * max(1.0, np.abs(data).max()))


def test_gauss_newton_rows_match_finite_differences():
    p = square_pattern(Creases([[0, 2]], ["M"], [-60.0], [0], ("d",)))
    rows = crease_constraints(p, weight=3.0)
    x = np.column_stack([p.rest, np.zeros(4)])
    x[3] = [0.1, 0.9, 0.6]
    x[1] += [0.05, -0.02, -0.3]
    check_gauss_newton(rows, x)


def test_a_pattern_without_creases_has_no_crease_rows():
    rows = crease_constraints(square_pattern(Creases()))
    assert len(rows) == 0 and rows.params.shape == (0, 2) and rows.verts.shape == (0, 4)


def test_the_side_of_a_crease_and_the_line_near_a_point():
    # a 3 x 1 strip of squares with two vertical crease lines at x = 1 and x = 2
    rest = [[x, y] for y in (0.0, 1.0) for x in (0.0, 1.0, 2.0, 3.0)]
    tri = [[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6]]
    p0 = Pattern.from_arrays(rest, tri)
    creases = Creases([[1, 5], [2, 6]], ["V", "M"], [90.0, -45.0], [0, 1], ("x1", "x2"))
    p = Pattern(p0.rest, p0.triangles, p0.uv, creases=creases)
    assert crease_line_near(p, [1.1, 0.5])[0] == 0 and crease_line_near(p, [2.6, 0.2])[0] == 1
    # hinge 1 -> 5 is an edge of triangle (0, 1, 5): wing 0's side, without the hinge
    np.testing.assert_array_equal(crease_side(p, 0), [0, 4])
    np.testing.assert_array_equal(crease_side(p, 1), [0, 1, 4, 5])  # (1, 2, 6): wing 1
    # a crease that stops inside the sheet divides nothing
    rest2 = [[x, y] for y in (0.0, 1.0, 2.0) for x in (0.0, 1.0, 2.0)]
    tri2 = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]]
    p2 = Pattern.from_arrays(rest2, tri2)
    with pytest.raises(PatternError, match="crease half does not divide the sheet"):
        crease_side(Pattern(p2.rest, p2.triangles, p2.uv, creases=Creases(
            [[1, 4]], ["V"], [90.0], [0], ("half",))), 0)
