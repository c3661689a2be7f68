"""The constrained quality triangulation: creases are mesh edges exactly, drawn vertices
keep their coordinates, minimum angle, holes and slits, and bad input."""

import numpy as np
import pytest

from paperpbd.errors import PatternError
from paperpbd.pattern.triangulate import CreaseLine, triangulate
from paperpbd.sheet import SheetModel

SQ = np.array([[0, 0], [10, 0], [10, 10], [0, 10.0]])


def min_angles(p):
    """(M,) smallest angle of each triangle, degrees."""
    r = p.rest[p.triangles]
    out = []
    for k in range(3):
        a, b = r[:, (k + 1) % 3] - r[:, k], r[:, (k + 2) % 3] - r[:, k]
        cos = (a * b).sum(1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.min(out, axis=0)


def edge_set(p):
    t = p.triangles.tolist()
    return {tuple(sorted(e)) for a, b, c in t for e in ((a, b), (b, c), (c, a))}


def test_creases_are_mesh_edges_and_angles_hold():
    creases = [CreaseLine(np.array([[0, 0], [10, 10]]), "V", 120.0, "diag"),
               CreaseLine(np.array([[0, 5], [3, 5], [10, 7]]), "M"),
               (np.array([[5, 0], [5, 10]]), "facet")]
    p = triangulate([SQ], creases=creases, spacing=0.7, units="cm")
    assert p.units == "cm"
    assert abs(p.area() - 100.0) <= 1e-9
    assert min_angles(p).min() >= 20.0 - 1e-9
    # longest edge bounded by the spacing's equilateral area: no edge far beyond it
    e = np.array(sorted(edge_set(p)))
    assert np.linalg.norm(p.rest[e[:, 0]] - p.rest[e[:, 1]], axis=1).max() <= 2 * 0.7
    cr = p.creases
    assert edge_set(p) >= {tuple(x) for x in cr.edges.tolist()}
    assert cr.line_names == ("diag", "crease 1")  # the facet line is no crease
    # per line: edges on the drawn polyline, lengths summing to the polyline's
    for k, poly, ang in ((0, [[0, 0], [10, 10]], 120.0), (1, [[0, 5], [3, 5], [10, 7]], -180.0)):
        rows = cr.line == k
        poly = np.array(poly, float)
        ends = p.rest[cr.edges[rows]]  # (R, 2, 2)
        seglen = sum(np.linalg.norm(b - a) for a, b in zip(poly[:-1], poly[1:], strict=True))
        assert abs(np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1).sum() - seglen) <= 1e-12
        for pt in poly:
            assert p.nearest_vertex(pt)[1] == 0.0
        assert np.all(cr.angle[rows] == ang)
    # the crease crossing makes a vertex at the intersection (5, 5) and (5, 5.571428...)
    assert p.nearest_vertex([5, 5])[1] <= 1e-12
    assert p.nearest_vertex([5, 5 + 2 * 2 / 7])[1] <= 1e-12


def test_min_angle_away_from_a_small_input_angle():
    t = np.tan(np.radians(10))
    p = triangulate([SQ], creases=[(np.array([[0, 0], [10, 10 * t]]), "V")], spacing=0.5)
    m = min_angles(p)
    centre = p.rest[p.triangles].mean(axis=1)
    far = np.linalg.norm(centre, axis=1) > 1.0  # a spacing or two from the 10 degree corner
    assert m[far].min() >= 20.0 - 1e-9
    assert m.min() >= 10.0 - 1e-9  # the input angle itself is the floor


def test_holes_and_slits():
    hole = np.array([[6, 6], [8, 6], [8, 8], [6, 8.0]])
    slit = np.array([[2, 2], [2, 8.0]])
    edge_slit = np.array([[4, 0], [4, 3.0]])
    p = triangulate([SQ], [hole], [slit, edge_slit], spacing=0.5)
    assert abs(p.area() - 96.0) <= 1e-9
    sheet = SheetModel(p)
    assert sheet.n_pieces == 1
    # outer loop (with the edge slit's two sides), the hole, the inner slit's two sides
    loops = sorted(len(loop) for loop in sheet.boundary_loops)
    assert loops == [8 / 0.5, 2 * 6 / 0.5, 40 / 0.5 + 2 * 3 / 0.5]
    # the inner slit: its interior vertices come twice, its two ends once
    on = np.abs(p.rest[:, 0] - 2) <= 1e-12
    ys = np.sort(p.rest[on & (p.rest[:, 1] >= 2) & (p.rest[:, 1] <= 8), 1])
    assert ys[0] == 2 and ys[-1] == 8 and np.sum(ys == 2) == 1 and np.sum(ys == 8) == 1
    assert np.all(np.unique(ys[1:-1], return_counts=True)[1] == 2)
    # the slit from the edge: its boundary end (4, 0) splits, its inner end (4, 3) does not
    assert np.sum(np.all(p.rest == [4, 0], axis=1)) == 2
    assert np.sum(np.all(p.rest == [4, 3], axis=1)) == 1


def test_two_pieces_and_overlap_errors():
    other = SQ + [20, 0]
    p = triangulate([SQ, other], spacing=2.0)
    assert SheetModel(p).n_pieces == 2
    with pytest.raises(PatternError, match=r"overlapping pieces: outline piece 0 crosses "
                                           r"outline piece 1 at \(10, 5\)"):
        triangulate([SQ, SQ + [5, 5]], spacing=2.0)
    with pytest.raises(PatternError, match=r"overlapping pieces: 2 pieces and 0 holes given"):
        triangulate([SQ, SQ * 0.2 + 4], spacing=2.0)


def test_dangling_crease_is_an_error():
    with pytest.raises(PatternError, match=r"fold line crease 0 ends inside the paper at "
                                           r"\(5, 5\)"):
        triangulate([SQ], creases=[(np.array([[0, 5], [5, 5.0]]), "M")], spacing=2.0)


def test_bad_parameters_one_line():
    with pytest.raises(PatternError, match=r"spacing 0.0001 would make about 2.31e\+10"):
        triangulate([SQ], spacing=1e-4)
    with pytest.raises(PatternError, match=r"spacing must be > 0"):
        triangulate([SQ], spacing=0.0)
    with pytest.raises(PatternError, match=r"min_angle must be in \(0, 33\]"):
        triangulate([SQ], min_angle=40)


def test_parallel_lines_are_not_all_candidate_crossings():
    """3000 horizontal segments 0.004 apart: their boxes are flat along y, so a grid of
    one cell size for both axes (twice the median length) held them all in one cell,
    4.5 million candidate pairs (20,000 lines: 2e8, minutes); per axis, a few thousand."""
    from paperpbd.pattern.triangulate import _candidate_pairs

    n = 3000
    y = 0.004 * np.arange(n)
    lo = np.column_stack([np.zeros(n), y])
    hi = np.column_stack([np.full(n, 80.0), y])
    i, j = _candidate_pairs(lo, hi)
    assert len(i) < 5 * n
    # boxes that overlap are still among the candidates: a vertical line across them all
    lo, hi = np.vstack([lo, [40.0, 0.0]]), np.vstack([hi, [40.0, y[-1]]])
    i, j = _candidate_pairs(lo, hi)
    assert set(i[j == n].tolist()) == set(range(n))


def test_lines_closer_than_any_mesh_allows_are_named(monkeypatch):
    """Lines packed closer than the spacing need triangles as small as the gaps between
    them, which the spacing's own triangle estimate does not see: Triangle stops at a
    cap of points and the error says where the lines crowd."""
    from paperpbd.pattern import triangulate as tri
    from paperpbd.pattern.triangulate import Line, mesh_lines

    monkeypatch.setattr(tri, "MAX_TRIANGLES", 2e4)
    square = Line(np.array([[0, 0], [80, 0], [80, 80], [0, 80.0]]), "outline", closed=True)
    creases = [Line(np.array([[0, 40 + 0.01 * k], [80, 40 + 0.01 * k]]), "M")
               for k in range(1, 31)]
    with pytest.raises(PatternError, match=r"x: lines as close as 0\.01 near \(.*, 40\.\d+\): "
                                           r"the mesh would need more than 20000 triangles"):
        mesh_lines([square, *creases], spacing=4.0, source="x")
    assert mesh_lines([square, *creases[::10]], spacing=4.0, source="x").pattern.n_triangles


@pytest.mark.parametrize("scale", [1e-3, 1e-1])
def test_a_pattern_meshes_the_same_in_any_unit(scale):
    """A triangle's area bound under 1e-4 came out in exponent notation, whose
    exponent Triangle's switch parser drops ('a6.2e-05' is an area of 6.2): a unit
    square at spacing 0.012 had 1,366 vertices where 0.02 had 13,005."""
    ref = triangulate([SQ], spacing=0.25)
    small = triangulate([SQ * scale], spacing=0.25 * scale)
    # the same to Triangle's rounding (2,968 against 2,960 vertices at 1e-1)
    assert abs(len(small.rest) - len(ref.rest)) <= 0.02 * len(ref.rest)
    e = np.array(sorted(edge_set(small)))
    longest = np.linalg.norm(small.rest[e[:, 0]] - small.rest[e[:, 1]], axis=1).max()
    assert longest <= 2 * 0.25 * scale
