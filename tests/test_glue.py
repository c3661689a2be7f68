"""Glue kind: coincidence rows, seams paired by arc length, tabs, and their errors."""

import math

import numpy as np
import pytest

from paperpbd.constraints.glue import (
    GLUE_S,
    GLUE_SEAM,
    boundary_path,
    glue_gaps,
    glue_residual,
    pair_paths,
    seam_constraints,
    tab_constraints,
    zip_activation,
)
from paperpbd.constraints.rows import project_rows
from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Seam
from paperpbd.pattern.pattern import Pattern
from paperpbd.sheet import SheetModel
from tests.test_crease import check_gauss_newton


def ladder_strip(width=2.0, left=3, right=4, right_height=1.0):
    """A strip between a left column of ``left`` segments and a right one of ``right``
    segments (vertices 0..left on the left, bottom to top, then the right column)."""
    pl = [[0.0, i / left] for i in range(left + 1)]
    pr = [[width, right_height * j / right] for j in range(right + 1)]
    tri, i, j = [], 0, 0
    while i < left or j < right:
        if i < left and (j == right or (i + 1) / left <= (j + 1) / right):
            tri.append([i, left + 1 + j, i + 1])
            i += 1
        else:
            tri.append([i, left + 1 + j, left + 2 + j])
            j += 1
    return Pattern.from_arrays(pl + pr, tri)


def test_residual_is_the_weighted_difference_with_a_constant_gradient():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 3))
    verts = np.array([[4, 0, 1, 2]])
    params = np.array([[0.2, 0.5, 0.3, 0.0, 0.0]])
    c, g = np.zeros(3), np.full((3, 4, 3), 9.0)
    assert glue_residual(x, verts, params, np.array([1.0]), 0, c, g) == 3
    np.testing.assert_allclose(c, x[4] - 0.2 * x[0] - 0.5 * x[1] - 0.3 * x[2], atol=1e-15)
    for s in range(3):
        expect = np.zeros((4, 3))
        expect[:, s] = [1.0, -0.2, -0.5, -0.3]
        np.testing.assert_array_equal(g[s], expect)
    assert glue_residual(x, verts, params, np.array([0.0]), 0, c, g) == 0  # open: no rows


def test_strip_seam_pairs_every_vertex_by_arc_length_and_closes_a_ring():
    p = ladder_strip()
    sheet = SheetModel(p)
    a = boundary_path(sheet, [0, 3])
    b = boundary_path(sheet, [4, 8])
    np.testing.assert_array_equal(a, [0, 1, 2, 3])  # the short way, not round the strip
    np.testing.assert_array_equal(b, [4, 5, 6, 7, 8])
    rows = seam_constraints(sheet, [Seam([0, 3], [4, 8])])
    assert len(rows) == 7 and rows.linear and rows.n_rows == 3
    s = rows.params[:, GLUE_S]
    np.testing.assert_allclose(s, [0, 0.25, 1 / 3, 0.5, 2 / 3, 0.75, 1])
    expect = {  # vertex: {partner: weight}, from the arc lengths 1/3 (left) and 1/4 (right)
        0: {4: 1.0}, 5: {0: 0.25, 1: 0.75}, 1: {5: 2 / 3, 6: 1 / 3}, 6: {1: 0.5, 2: 0.5},
        2: {6: 1 / 3, 7: 2 / 3}, 7: {2: 0.75, 3: 0.25}, 3: {8: 1.0}}
    for v, w in zip(rows.verts, rows.params[:, :3], strict=True):
        got = {int(u): wt for u, wt in zip(v[1:], w, strict=True) if wt}
        assert got.keys() == expect[int(v[0])].keys()
        for u, wt in got.items():
            assert wt == pytest.approx(expect[int(v[0])][u], abs=1e-14)
    # rolled into a cylinder of circumference = width the two columns coincide: no gap
    x2 = p.rest
    r = 2.0 / (2 * math.pi)
    phi = 2 * math.pi * x2[:, 0] / 2.0
    ring = np.column_stack([r * np.cos(phi), r * np.sin(phi), x2[:, 1]])
    assert glue_gaps(ring, rows).max() < 1e-15
    np.testing.assert_allclose(glue_gaps(np.column_stack([x2, np.zeros(len(x2))]), rows), 2.0)
    # zip: the first half of the seam
    np.testing.assert_array_equal(zip_activation(rows, 0.5), [1, 1, 1, 1, 0, 0, 0])
    check_gauss_newton(rows, ring + np.random.default_rng(1).normal(scale=0.1, size=ring.shape))


def two_squares():
    rest = [[0, 0], [1, 0], [1, 1], [0, 1], [2, 0], [3, 0], [3, 1], [2, 1]]
    return Pattern.from_arrays(rest, [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])


def test_two_piece_seam_pulls_the_free_piece_onto_the_held_one():
    p = two_squares()
    rows = seam_constraints(p, [Seam([1, 2], [4, 7], "join"), Seam([2, 1], [7, 4])])
    # the second seam repeats the first's pairs: nothing added
    assert sorted(map(tuple, rows.verts[:, :2].tolist())) == [(1, 4), (2, 7)]
    assert set(rows.params[:, GLUE_SEAM]) == {0.0}
    x = np.column_stack([p.rest, np.zeros(8)])
    x[4:, 2] = 0.5
    inv_mass = np.r_[np.zeros(4), np.ones(4)]  # piece 1 held
    lam = np.zeros((len(rows), 3))
    project_rows(x, inv_mass, rows.residual, rows.verts, rows.params, rows.target,
                 rows.compliance(np.full(len(rows), np.inf)), rows.mode, lam, 3, 1)
    np.testing.assert_allclose(x[[4, 7]], x[[1, 2]], atol=1e-15)
    np.testing.assert_array_equal(x[:4], np.column_stack([p.rest[:4], np.zeros(4)]))


def test_paths_sharing_the_end_where_they_meet_and_waypoints():
    p = two_squares()
    # fold the first square onto itself along its diagonal: 0 and 2 are shared ends
    rows = seam_constraints(p, [Seam([0, 1, 2], [0, 3, 2])])
    assert rows.verts[:, :2].tolist() == [[1, 3]]
    # a waypoint picks the long way round
    np.testing.assert_array_equal(boundary_path(p, [0, 3, 2]), [0, 3, 2])
    np.testing.assert_array_equal(boundary_path(p, [0, 2]), [0, 1, 2])  # tie: loop order


def test_seam_errors_are_one_line():
    long = ladder_strip(right_height=1.02)
    with pytest.raises(PatternError, match=r"seam 0: the two paths differ in length by 1.96"):
        seam_constraints(long, [Seam([0, 3], [4, 8])])
    ok = ladder_strip(right_height=1.009)
    assert len(seam_constraints(ok, [Seam([0, 3], [4, 8])])) == 7
    p = two_squares()
    with pytest.raises(PatternError, match="overlap at vertex 1; gluing them would tear"):
        seam_constraints(p, [Seam([0, 1], [1, 2], "s")])
    with pytest.raises(PatternError, match="would tear"):
        seam_constraints(p, [Seam([0, 1, 2], [2, 3, 0])])
    with pytest.raises(PatternError, match="different boundary loops"):
        seam_constraints(p, [Seam([0, 5], [1, 2])])
    with pytest.raises(PatternError, match="vertex 9 is not on the boundary"):
        boundary_path(p, [0, 9])
    with pytest.raises(PatternError, match="overlap"):
        pair_paths(p.rest, np.array([0, 1, 2]), np.array([2, 1, 0]))


def test_tab_points_sit_at_their_barycentric_positions():
    p = two_squares()
    bary = np.array([[0.2, 0.3, 0.5], [1.0, 0.0, 0.0]])
    rows = tab_constraints([5, 6], [[0, 1, 2], [0, 2, 3]], bary, group=4)
    assert rows.linear and set(rows.params[:, GLUE_SEAM]) == {4.0}
    x = np.column_stack([p.rest, np.zeros(8)])
    want = np.stack([bary[0] @ x[[0, 1, 2]], x[0]])
    x[[5, 6]] = want
    assert glue_gaps(x, rows).max() < 1e-15
    with pytest.raises(PatternError, match="sum to 0.9"):
        tab_constraints([5], [[0, 1, 2]], [[0.3, 0.3, 0.3]])
    with pytest.raises(PatternError, match="tab: vertex 8 is not in 0..7"):
        tab_constraints([5], [[0, 1, 8]], [[0.3, 0.3, 0.4]], n_vertices=8)
    with pytest.raises(PatternError, match="corner of its own partner face"):
        tab_constraints([1], [[0, 1, 2]], [[0.3, 0.3, 0.4]])
