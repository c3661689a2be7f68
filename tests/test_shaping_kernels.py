"""The shaping kernels against plain numpy references on small cases."""

import numpy as np

from paperpbd.pattern import Pattern
from paperpbd.pattern.generate import rectangle, sector
from paperpbd.shaping.common import segments_cross, spring_correction
from paperpbd.sheet import SheetModel


def notched():
    base = sector(1.0, 90.0, 10, 12)
    r, t = base.rest, base.triangles
    c = r[t].mean(1)
    cr, cpsi = np.linalg.norm(c, axis=1), np.degrees(np.arctan2(c[:, 1], c[:, 0]))
    t = t[~((cr > 0.4) & (cr < 0.6) & (cpsi < 22.5))]
    used = np.unique(t)
    remap = -np.ones(len(r), np.int64)
    remap[used] = np.arange(len(used))
    return Pattern.from_arrays(r[used], remap[t])


def inside_sheet(pattern, pts, tol=1e-9):
    """Naive: is each point in some triangle (barycentric coordinates >= -tol)?"""
    a, b, c = (pattern.rest[pattern.triangles[:, k]] for k in range(3))
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    w = pts[:, None, :] - a[None]
    u = (w[..., 0] * v1[:, 1] - w[..., 1] * v1[:, 0]) / den
    v = (v0[:, 0] * w[..., 1] - v0[:, 1] * w[..., 0]) / den
    return ((u >= -tol) & (v >= -tol) & (u + v <= 1 + tol)).any(axis=1)


def random_points(pattern, n, rng):
    tri = pattern.triangles[rng.integers(0, pattern.n_triangles, n)]
    w = rng.dirichlet(np.ones(3), n)
    return np.einsum("nk,nkd->nd", w, pattern.rest[tri])


def test_segment_test_matches_dense_sampling(rng):
    p = notched()
    sheet = SheetModel(p)
    a, b = random_points(p, 200, rng), random_points(p, 200, rng)
    got = segments_cross(sheet, a, b)
    ts = np.linspace(0, 1, 401)
    want = np.array([not inside_sheet(p, a[i] + np.outer(ts, b[i] - a[i])).all()
                     for i in range(len(a))])
    assert got.sum() > 20 and (~got).sum() > 20  # both answers occur
    assert np.array_equal(got, want)


def test_segments_along_the_boundary_or_from_it_inward_stay_inside():
    p = rectangle(1.0, 1.0, 4, 4)
    sheet = SheetModel(p)
    corner, far = p.nearest_vertex([0, 0])[0], p.nearest_vertex([1, 0])[0]
    centre = p.nearest_vertex([0.5, 0.5])[0]
    p_pts = p.rest[[corner, corner, corner]]
    q_pts = np.array([p.rest[far], p.rest[centre], [-0.5, 0.5]])
    got = segments_cross(sheet, p_pts, q_pts, p_vertex=[corner] * 3)
    assert got.tolist() == [False, False, True]


def correct_springs_reference(x, edges, rest, movable, k, iterations):
    x = x.copy()
    for _ in range(iterations):
        delta = np.zeros_like(x)
        count = np.zeros(len(x))
        for (i, j), r in zip(edges, rest, strict=True):
            e = x[j] - x[i]
            length = np.linalg.norm(e)
            d = length - r
            wi, wj = float(movable[i]), float(movable[j])
            if wi + wj == 0:
                continue
            dp = d * e / length / (wi + wj)
            delta[i] += wi * dp
            delta[j] -= wj * dp
            count[i] += wi
            count[j] += wj
        ok = count > 0
        x[ok] += k * delta[ok] / count[ok, None]
    return x


def test_spring_correction_matches_reference_and_reduces_strain(rng):
    p = rectangle(1.0, 0.5, 8, 4)
    sheet = SheetModel(p)
    x0 = sheet.flat_positions() + 0.005 * rng.standard_normal((p.n_vertices, 3))
    movable = rng.random(p.n_vertices) > 0.2
    want = correct_springs_reference(x0, sheet.edges, sheet.edge_rest_length, movable, 0.8, 7)
    got = x0.copy()
    spring_correction(sheet, got, movable, iterations=7, stiffness=0.8)
    assert np.abs(got - want).max() < 1e-12
    assert np.array_equal(got[~movable], x0[~movable])

    e = sheet.edges
    free = movable[e[:, 0]] | movable[e[:, 1]]  # an edge between held vertices cannot change

    def strain(x):
        s = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1) / sheet.edge_rest_length - 1
        return np.sqrt(np.mean(s[free] ** 2))

    more = x0.copy()
    spring_correction(sheet, more, movable, iterations=200)
    assert strain(more) < 0.5 * strain(x0)
