"""The isometric (Bergou 2006) bending kind against independent references: a plain
numpy evaluation from angles (arccos, not the cotangent identity), finite differences
of the energy, zero on flat states and rigid motions, and the continuum energy of a
cylinder."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from paperpbd.constraints.isometric import ARITY, N_ROWS, isometric_bending, isometric_residual
from paperpbd.constraints.rows import BILATERAL, rows_energy
from paperpbd.errors import SolverError
from paperpbd.pattern.generate import rectangle
from paperpbd.pattern.pattern import Pattern
from paperpbd.sheet import SheetModel


def equilateral_strip(nx: int, ny: int) -> Pattern:
    """A 1-wide strip of equilateral triangles (spacing 1 / nx), ny rows."""
    h = 1.0 / nx
    rows = [np.column_stack([np.arange(nx + 1) * h + 0.5 * h * (j % 2),
                             np.full(nx + 1, j * h * np.sqrt(3) / 2)]) for j in range(ny + 1)]
    pts = np.concatenate(rows)
    tri = Delaunay(pts).simplices
    p = pts[tri]
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    tri = tri[np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) > 1e-9 * h * h]
    return Pattern.from_arrays(pts, tri)


def energy(kind, x):
    return rows_energy(np.ascontiguousarray(x, dtype=np.float64), kind.residual, kind.verts,
                       kind.params, kind.target, kind.weight, kind.mode, kind.n_rows)


def reference_energy(sheet, x, stiffness):
    """Bergou's energy from scratch: for each interior edge, the two triangles found
    by a dictionary of their edges, the four rest angles by arccos, cot = 1 / tan."""
    tri = np.asarray(sheet.triangles)
    rest = np.asarray(sheet.rest)
    by_edge = {}
    for a, b, c in tri:
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
            by_edge.setdefault(frozenset((int(i), int(j))), []).append((int(i), int(j), int(k)))

    def angle(p, q, r):  # angle at p between p->q and p->r
        u, v = q - p, r - p
        return np.arccos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1))

    total = 0.0
    for faces in by_edge.values():
        if len(faces) != 2:
            continue
        (i0, i1, i2), (_, _, i3) = faces
        x0, x1, x2, x3 = rest[i0], rest[i1], rest[i2], rest[i3]
        cot = [1.0 / np.tan(angle(*args)) for args in
               ((x0, x1, x2), (x0, x1, x3), (x1, x0, x2), (x1, x0, x3))]
        c01, c02, c03, c04 = cot
        k = np.array([c03 + c04, c01 + c02, -c01 - c03, -c02 - c04])

        def area(p, q, r):
            return 0.5 * abs((q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0])

        a = area(x0, x1, x2) + area(x0, x1, x3)
        kx = k @ x[[i0, i1, i2, i3]]
        total += 0.5 * stiffness * 3.0 / a * (kx @ kx)
    return total


@pytest.fixture(scope="module")
def jittered():
    rng = np.random.default_rng(7)
    sheet = SheetModel(rectangle(1.0, 0.5, 8, 4))
    rest = sheet.rest + rng.uniform(-0.03, 0.03, sheet.rest.shape) * (
        (sheet.rest > 1e-9) & (sheet.rest < [1 - 1e-9, 0.5 - 1e-9]))
    return SheetModel(Pattern.from_arrays(rest, sheet.triangles))


def test_kind_shape_and_rows(jittered):
    kind = isometric_bending(jittered, 2.5)
    assert kind.name == "isometric" and kind.mode == BILATERAL
    assert np.isinf(kind.scale).all()  # an energy: never counted as a constraint error
    assert kind.error(jittered.flat_positions() + 1.0, kind.weight) == 0.0
    assert kind.n_rows == N_ROWS == 3 and kind.arity == ARITY == 4
    assert len(kind) == len(jittered.bend_hinge)
    np.testing.assert_array_equal(kind.weight, 2.5)
    # the first two vertices are the hinge, the last two the opposite vertices
    np.testing.assert_array_equal(np.sort(kind.verts[:, :2], 1),
                                  np.sort(jittered.edges[jittered.bend_hinge], 1))
    np.testing.assert_array_equal(np.sort(kind.verts[:, 2:], 1), jittered.bend_edges)


def test_energy_matches_the_numpy_reference(jittered):
    rng = np.random.default_rng(1)
    kind = isometric_bending(jittered, 0.7)
    x = jittered.flat_positions() + rng.normal(scale=0.05, size=(jittered.n_vertices, 3))
    np.testing.assert_allclose(energy(kind, x), reference_energy(jittered, x, 0.7), rtol=1e-10)
    # and the kind's own measure kernel (what the solvers call; no gradient rows)
    own_energy, own_error = kind.measure(x, kind.weight)
    np.testing.assert_allclose(own_energy, reference_energy(jittered, x, 0.7), rtol=1e-10)
    assert own_error == 0.0  # an energy: no error a solve drives to zero


def test_residual_gradient_matches_finite_differences(jittered):
    rng = np.random.default_rng(2)
    kind = isometric_bending(jittered, 1.0)
    x = jittered.flat_positions() + rng.normal(scale=0.05, size=(jittered.n_vertices, 3))
    c, g = np.zeros(3), np.zeros((3, 4, 3))
    cp, gp = np.zeros(3), np.zeros((3, 4, 3))
    eps = 1e-6
    # linear with a constant gradient: the params are its coefficients (RowConstraints.coef)
    isometric_residual(x, kind.verts, kind.params, kind.target, 0, c, g)
    np.testing.assert_allclose(c, kind.params[0] @ x[kind.verts[0]], rtol=1e-12)
    for a in range(4):
        np.testing.assert_array_equal(g[:, a, :], kind.params[0, a] * np.eye(3))
    for k in (0, len(kind) // 2, len(kind) - 1):
        assert isometric_residual(x, kind.verts, kind.params, kind.target, k, c, g) == 3
        for a in range(4):
            for s in range(3):
                xp, xm = x.copy(), x.copy()
                xp[kind.verts[k, a], s] += eps
                xm[kind.verts[k, a], s] -= eps
                isometric_residual(xp, kind.verts, kind.params, kind.target, k, cp, gp)
                plus = cp.copy()
                isometric_residual(xm, kind.verts, kind.params, kind.target, k, cp, gp)
                np.testing.assert_allclose((plus - cp) / (2 * eps), g[:, a, s], atol=1e-7)
    # and the energy's gradient sum_k w J^T c, against central differences of the energy
    grad = np.zeros_like(x)
    for k in range(len(kind)):
        isometric_residual(x, kind.verts, kind.params, kind.target, k, c, g)
        for a in range(4):
            grad[kind.verts[k, a]] += np.einsum("q,qs->s", c, g[:, a, :])
    for v, s in ((0, 2), (jittered.n_vertices // 2, 0), (jittered.n_vertices - 1, 1)):
        xp, xm = x.copy(), x.copy()
        xp[v, s] += eps
        xm[v, s] -= eps
        np.testing.assert_allclose((energy(kind, xp) - energy(kind, xm)) / (2 * eps),
                                   grad[v, s], rtol=1e-6, atol=1e-9)


def test_zero_on_flat_states_and_rigid_motions(jittered):
    kind = isometric_bending(jittered, 1.0)
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    x = jittered.flat_positions() @ q.T + rng.normal(size=3)
    assert energy(kind, x) < 1e-20
    # any affine map of the plane (the sheet stretched in-plane) is flat too
    a = rng.normal(size=(2, 3))
    assert energy(kind, jittered.rest @ a) < 1e-20
    bent = jittered.flat_positions()
    bent[:, 2] = 0.1 * bent[:, 0] ** 2
    assert energy(kind, bent) > 1e-4


@pytest.mark.parametrize("axis_angle", [0.0, 0.5])
def test_cylinder_energy_approaches_the_continuum_value(axis_angle):
    """A strip rolled to radius R (an isometry): Bergou's energy on a fine equilateral
    mesh is 3 x 0.5 * integral (k1 + k2)^2 dA = 1.5 A / R^2 (its normalisation; what
    paperpbd.material divides out), within 1% at 160 x 40 triangles' rows."""
    sheet = SheetModel(equilateral_strip(160, 40))
    kind = isometric_bending(sheet, 1.0)
    c, s = np.cos(axis_angle), np.sin(axis_angle)
    u = c * sheet.rest[:, 0] + s * sheet.rest[:, 1]
    v = -s * sheet.rest[:, 0] + c * sheet.rest[:, 1]
    radius = 0.3
    x = np.column_stack([radius * np.sin(u / radius), v, radius * (1 - np.cos(u / radius))])
    exact = 3.0 * 0.5 * sheet.pattern.area() / radius ** 2
    assert energy(kind, x) == pytest.approx(exact, rel=0.01)
    # twice the curvature, four times the energy (quadratic in the curvature)
    x2 = np.column_stack([0.5 * radius * np.sin(2 * u / radius), v,
                          0.5 * radius * (1 - np.cos(2 * u / radius))])
    assert energy(kind, x2) == pytest.approx(4 * exact, rel=0.02)


def test_bad_stiffness_is_one_clear_error(jittered):
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(SolverError, match="isometric bending stiffness"):
            isometric_bending(jittered, bad)
