"""The shared low layer (paperpbd.core) against exact references."""

import numpy as np
import pytest

from paperpbd.core import geometry as geo
from paperpbd.core import topology as topo


def _random_rotation(rng):
    axis = rng.normal(size=3)
    return geo.axis_angle(axis / np.linalg.norm(axis), rng.uniform(0.3, 3.0))


# ---------------------------------------------------------------------------- rotations


def test_axis_angle_quarter_turn_about_z():
    r = geo.axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    np.testing.assert_allclose(r, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("v", [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
def test_rotation_between_is_the_smallest(v):
    u, v = np.array([1.0, 0.0, 0.0]), np.array(v)
    r = geo.rotation_between(u, v)
    np.testing.assert_allclose(r @ u, v, atol=1e-15)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)
    # its angle is the angle between u and v (a half turn for opposite vectors)
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    assert angle == pytest.approx(np.arccos(u @ v), abs=1e-12)


# ---------------------------------------------------------------------------- rigid fit


def test_rigid_fit_recovers_a_known_motion(rng):
    src = rng.normal(size=(20, 3))
    r, t = _random_rotation(rng), rng.normal(size=3)
    rot, shift = geo.rigid_fit(src, src @ r.T + t)
    np.testing.assert_allclose(rot, r, atol=1e-12)
    np.testing.assert_allclose(shift, t, atol=1e-12)


def test_rigid_fit_of_a_flat_sheet_is_unique(rng):
    """Planar points (rank-2 cross-covariance): still the one proper rotation."""
    src = np.column_stack([rng.normal(size=(12, 2)), np.zeros(12)])
    r, t = _random_rotation(rng), rng.normal(size=3)
    rot, shift = geo.rigid_fit(src, src @ r.T + t)
    np.testing.assert_allclose(rot, r, atol=1e-12)
    np.testing.assert_allclose(shift, t, atol=1e-12)


def test_rigid_fit_weights_select_the_points_that_count(rng):
    src = rng.normal(size=(10, 3))
    r, t = _random_rotation(rng), rng.normal(size=3)
    dst = src @ r.T + t
    dst[7:] += rng.normal(size=(3, 3))  # outliers, weighted out
    w = np.r_[np.ones(7), np.zeros(3)]
    rot, shift = geo.rigid_fit(src, dst, w)
    np.testing.assert_allclose(rot, r, atol=1e-12)
    np.testing.assert_allclose(shift, t, atol=1e-12)
    # weighted least squares: the centroids coincide with the weights' centroid
    np.testing.assert_allclose(geo.rigid_align(src, dst, weights=w)[:7].mean(0),
                               dst[:7].mean(0), atol=1e-12)


def test_rigid_fit_never_reflects(rng):
    src = rng.normal(size=(8, 3))
    mirrored = src * np.array([1.0, 1.0, -1.0])
    rot, _ = geo.rigid_fit(src, mirrored)
    assert np.linalg.det(rot) == pytest.approx(1.0)


def test_rigid_fit_degenerate_cases():
    # no points, or all weights zero: identity
    rot, t = geo.rigid_fit(np.zeros((0, 3)), np.zeros((0, 3)))
    np.testing.assert_array_equal(rot, np.eye(3))
    np.testing.assert_array_equal(t, np.zeros(3))
    rot, t = geo.rigid_fit(np.ones((2, 3)), np.zeros((2, 3)), weights=np.zeros(2))
    np.testing.assert_array_equal(rot, np.eye(3))
    # one point: the translation onto it
    rot, t = geo.rigid_fit([[1.0, 2.0, 3.0]], [[0.0, -1.0, 5.0]])
    np.testing.assert_array_equal(rot, np.eye(3))
    np.testing.assert_allclose(t, [-1.0, -3.0, 2.0])
    # two points: the quarter turn about z that takes the x segment to the y segment,
    # and nothing about the segment (the smallest rotation)
    src = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    dst = np.array([[5.0, -1.0, 0.0], [5.0, 1.0, 0.0]])
    rot, t = geo.rigid_fit(src, dst)
    np.testing.assert_allclose(rot, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(geo.rigid_align(src, dst), dst, atol=1e-15)
    # several collinear points: the same answer as their two ends
    line = np.outer(np.linspace(0, 2, 5), [1.0, 0.0, 0.0])
    target = np.outer(np.linspace(-1, 1, 5), [0.0, 1.0, 0.0]) + [5.0, 0.0, 0.0]
    rot2, _ = geo.rigid_fit(line, target)
    np.testing.assert_allclose(rot2, rot, atol=1e-15)
    # every target at one spot: no rotation, the translation onto it
    rot, t = geo.rigid_fit(line, np.tile([1.0, 1.0, 1.0], (5, 1)))
    np.testing.assert_array_equal(rot, np.eye(3))
    np.testing.assert_allclose(t, [0.0, 1.0, 1.0])


# ---------------------------------------------------------------------------- normals, strain


def test_normals_of_a_folded_square():
    """Two triangles of the unit square, CCW, folded by 90 degrees about the diagonal."""
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    flat = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    np.testing.assert_allclose(geo.face_normals(tri, flat), [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(geo.vertex_normals(tri, flat), np.tile([0, 0, 1.0], (4, 1)))
    # fold vertex 3 up about the diagonal 0-2 by 90 degrees
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    folded = flat.copy()
    folded[3] = geo.axis_angle(d, -np.pi / 2) @ flat[3]
    table = topo.edge_table(tri)
    ang = geo.dihedral_angles(tri, table.edge_triangles, folded)
    diagonal = np.flatnonzero((table.edges == [0, 2]).all(1))[0]
    assert ang[diagonal] == pytest.approx(np.pi / 2, abs=1e-12)
    assert np.isnan(np.delete(ang, diagonal)).all()
    unit = geo.face_normals(tri, folded, unit=True)
    np.testing.assert_allclose(np.linalg.norm(unit, axis=1), 1.0)
    # vertex 1 has only the flat triangle; vertices 0 and 2 average both equal-area faces
    vn = geo.vertex_normals(tri, folded)
    np.testing.assert_allclose(vn[1], [0, 0, 1], atol=1e-15)
    expect = unit.sum(0) / np.linalg.norm(unit.sum(0))
    np.testing.assert_allclose(vn[0], expect, atol=1e-15)


def test_edge_strain_is_relative_length_change():
    x = np.array([[0, 0, 0], [1.1, 0, 0], [1.1, 0.5, 0]], float)
    edges = np.array([[0, 1], [1, 2]])
    np.testing.assert_allclose(geo.edge_strain(x, edges, np.array([1.0, 1.0])), [0.1, 0.5])
    np.testing.assert_allclose(geo.edge_lengths(x[:, :2], edges), [1.1, 0.5])


# ---------------------------------------------------------------------------- topology


def test_edge_table_of_a_square():
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    t = topo.edge_table(tri)
    np.testing.assert_array_equal(t.edges, [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]])
    np.testing.assert_array_equal(t.counts, [1, 2, 1, 1, 1])
    # half-edge order: triangle 1's (0, 2) is in the first block, triangle 0's (2, 0) in
    # the third
    np.testing.assert_array_equal(t.edge_triangles[1], [1, 0])
    np.testing.assert_array_equal(t.edge_opposite[1], [3, 1])
    np.testing.assert_array_equal(t.edge_triangles[[0, 2, 3, 4], 1], -1)
    loops = topo.boundary_loops(t.boundary_edges())
    assert len(loops) == 1
    np.testing.assert_array_equal(loops[0], [0, 1, 2, 3])  # CCW: the sheet on the left


def test_boundary_loops_of_a_ring():
    """A square ring of 8 triangles: an outer loop (CCW) and a hole (CW)."""
    outer = [0, 1, 2, 3]
    inner = [4, 5, 6, 7]
    tri = []
    for k in range(4):
        a, b, c, d = outer[k], outer[(k + 1) % 4], inner[(k + 1) % 4], inner[k]
        tri += [[a, b, c], [a, c, d]]
    loops = topo.boundary_loops(topo.edge_table(np.array(tri)).boundary_edges())
    assert [lp.tolist() for lp in loops] == [[0, 1, 2, 3], [4, 7, 6, 5]]


def test_fans_and_pieces_of_a_bow_tie():
    tri = np.array([[0, 1, 2], [0, 3, 4]])  # two triangles touching at vertex 0 only
    np.testing.assert_array_equal(topo.fans_per_vertex(tri, 5), [2, 1, 1, 1, 1])
    labels = topo.corner_fans(tri)
    assert labels[0] != labels[3]  # the two corners of vertex 0
    count, piece = topo.triangle_pieces(topo.edge_table(tri), 2)
    assert count == 2 and piece[0] != piece[1]
    square = np.array([[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(topo.fans_per_vertex(square, 4), [1, 1, 1, 1])
    assert topo.triangle_pieces(topo.edge_table(square), 2)[0] == 1


def test_vertex_adjacency_and_pieces():
    edges = np.array([[0, 1], [1, 2], [3, 4]])
    adj = topo.vertex_adjacency(edges, 5)
    assert adj.indices[adj.indptr[1]:adj.indptr[2]].tolist() == [0, 2]
    count, label = topo.vertex_pieces(adj)
    assert count == 2 and label.tolist() == [0, 0, 0, 1, 1]


def test_colour_links_share_no_vertex(rng):
    links = np.unique(np.sort(rng.integers(0, 30, size=(200, 2)), axis=1), axis=0)
    links = links[links[:, 0] != links[:, 1]]
    ptr, order = topo.colour_links(links, 30)
    assert sorted(order.tolist()) == list(range(len(links)))
    for c in range(len(ptr) - 1):
        v = links[order[ptr[c]:ptr[c + 1]]].ravel()
        assert len(np.unique(v)) == len(v)


# ---------------------------------------------------------------------------- settings, files


def test_one_fastmath_set_without_nan_assumptions():
    from paperpbd.core.jit import FASTMATH
    from paperpbd.shaping import kernels

    assert kernels.FASTMATH is FASTMATH
    assert FASTMATH == {"nsz", "arcp", "contract", "afn", "reassoc"}


def test_atomic_write_is_one_function(tmp_path):
    from paperpbd.core.files import atomic_write
    from paperpbd.pattern import io

    assert io.atomic_write is atomic_write
    out = atomic_write(tmp_path / "a" / "x.txt", lambda tmp: tmp.write_text("hi"))
    assert out.read_text() == "hi" and [p.name for p in out.parent.iterdir()] == ["x.txt"]


# ---------------------------------------------------------------------------- simulator API


def test_set_positions_checks_finiteness(strip_sheet):
    import paperpbd as pp

    sim = pp.Simulator(strip_sheet, method="gs")
    x = sim.positions.copy()
    x[:, 2] += 0.5
    sim.set_positions(x)
    np.testing.assert_array_equal(sim.positions, x)
    bad = x.copy()
    bad[7, 1] = np.nan
    with pytest.raises(pp.SolverError, match=r"position of vertex 7 is not finite"):
        sim.set_positions(bad)
    with pytest.raises(pp.SolverError, match=r"positions must be \d+ x 3"):
        sim.set_positions(x[:-1])
    np.testing.assert_array_equal(sim.positions, x)  # a refused call changes nothing
