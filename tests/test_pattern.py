import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import PatternError
from paperpbd.pattern import generate


def _square():
    rest = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return rest, np.array([[0, 1, 2], [0, 2, 3]])


@pytest.mark.parametrize("make, area", [
    (lambda: generate.rectangle(2, 0.5, 8, 2), 1.0),
    (lambda: generate.sector(1, 90, 8), np.pi / 4),
    (lambda: generate.sector(1, 300, 8), np.pi * 300 / 360),
    (lambda: generate.annulus_sector(0.5, 1, 180, 4), np.pi / 2 * (1 - 0.25)),
])
def test_generators_are_valid_and_cover_the_shape(make, area):
    p = make()
    sheet = pp.SheetModel(p)
    assert sheet.n_pieces == 1 and len(sheet.boundary_loops) == 1
    # polygonal approximation of arcs: the area is below the exact one, within h^2
    assert area * 0.97 < p.area() <= area + 1e-12


def test_slit_rectangle_cuts_open_the_boundary():
    p = generate.slit_rectangle(1, 1, 6, 6, slits=[(0.5, 0.0, 0.5)])
    sheet = pp.SheetModel(p)
    plain = generate.rectangle(1, 1, 6, 6)
    # the 3 vertices on the slit below its tip are doubled
    assert p.n_vertices == plain.n_vertices + 3
    assert sheet.n_pieces == 1 and len(sheet.boundary_loops) == 1
    loop = sheet.boundary_loops[0]
    assert len(loop) == 24 + 6  # outer boundary plus both lips of the slit
    full = generate.slit_rectangle(1, 1, 6, 6, slits=[(0.5, 0.0, 1.0)])
    assert pp.SheetModel(full).n_pieces == 2


def test_sheet_model_counts_on_a_grid():
    p = generate.rectangle(1, 1, 4, 3)
    s = pp.SheetModel(p)
    n_edges = 4 * 4 + 5 * 3 + 12  # horizontal + vertical + diagonals
    assert s.n_edges == n_edges
    assert len(s.bend_edges) == n_edges - 2 * (4 + 3)  # one per interior edge
    assert np.allclose(s.edge_rest_length,
                       np.linalg.norm(p.rest[s.edges[:, 0]] - p.rest[s.edges[:, 1]], axis=1))
    assert not s.edges.flags.writeable


def test_clockwise_input_is_flipped_counter_clockwise():
    rest, tri = _square()
    p = pp.Pattern.from_arrays(rest, tri[:, ::-1])
    a, b, c = (p.rest[p.triangles[:, k]] for k in range(3))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    assert (cross > 0).all()


@pytest.mark.parametrize("rest, tri, message", [
    ([[0, 0], [1, 0], [np.nan, 1]], [[0, 1, 2]], "vertex 2 has a non-finite coordinate"),
    ([[0, 0], [1, 0], [0, np.inf]], [[0, 1, 2]], "vertex 2 has a non-finite coordinate"),
    ([[0, 0], [1, 0], [0, 1]], np.zeros((0, 3), int), "the mesh has no triangles"),
    ([[0, 0], [1, 0], [0, 1]], [[0, 1, 5]], "triangle 0 refers to vertex outside 0..2"),
    ([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 1]],
     "triangle 1 has zero area (vertices 1, 3, 1)"),
    ([[0, 0], [1, 0], [2, 0], [0, 1]], [[0, 1, 3], [0, 1, 2]],
     "triangle 1 has zero area (vertices 0, 1, 2)"),
    ([[0, 0], [1, 0], [0, 1]], [[0, 1, 2], [1, 2, 0]], "triangles 0 and 1 are duplicates"),
    ([[0, 0], [1, 0], [0, 1], [1, 1], [-1, -1]], [[0, 1, 2], [1, 3, 2]],
     "vertex 4 is not used by any triangle"),
    ([[0, 0], [1, 0], [0, 1], [0, -1], [0.5, 2]], [[0, 1, 2], [1, 0, 3], [0, 1, 4]],
     "edge (0, 1) is non-manifold: shared by 3 triangles"),
    ([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [3, 2, 0]],
     "triangles 0 and 1 have inconsistent orientation"),
    ([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], [[0, 1, 2], [0, 3, 4]],
     "vertex 0 is non-manifold: 2 separate fans"),
])
def test_bad_patterns_are_named(rest, tri, message):
    with pytest.raises(PatternError, match=message.replace("(", r"\(").replace(")", r"\)")):
        pp.Pattern.from_arrays(np.array(rest, float), np.array(tri))


def test_uv_of_the_wrong_length_is_an_error():
    rest, tri = _square()
    with pytest.raises(PatternError, match=r"UVs must be 4 x 2 \(one per vertex\)"):
        pp.Pattern.from_arrays(rest, tri, uv=np.zeros((3, 2)))


def test_folded_over_pattern_is_an_error():
    # consistent topology, but one triangle flipped over its neighbour in the plane
    rest = np.array([[0, 0], [1, 0], [0.5, 1], [0.5, 0.5]], float)
    tri = np.array([[0, 1, 2], [1, 0, 3]])
    with pytest.raises(PatternError, match="folded over"):
        pp.Pattern.from_arrays(rest, tri)


def test_default_uv_is_the_normalised_rest():
    p = generate.rectangle(2, 0.5, 4, 2)
    assert np.allclose(p.uv.min(0), 0) and np.allclose(p.uv.max(0), 1)
