"""How far apart paper lets two of its points go: the shortest path on the flat sheet
(core/geodesic.py), against exact lengths, and the Simulator's taut grabs that use it."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.core.geodesic import RestPaths
from paperpbd.pattern.generate import rectangle, slit_rectangle
from paperpbd.pattern.pattern import Pattern
from tests.test_converge import jittered_strip


def paths(sheet):
    return RestPaths(sheet.rest, sheet.triangles, sheet.piece)


def slit_square(slit=(0.5, 0.0, 0.8)):
    """A unit square cut along x = 0.5 from y0 to y1 (from the bottom edge: a U)."""
    return slit_rectangle(1.0, 1.0, 20, 20, slits=(slit,))


@pytest.mark.parametrize("a, b, exact", [
    # the two lips at the mouth: around the tip (0.5, 0.8)
    ((0.45, 0.0), (0.55, 0.0), 2 * np.hypot(0.05, 0.8)),
    ((0.0, 0.0), (1.0, 0.0), 2 * np.hypot(0.5, 0.8)),
    ((0.0, 1.0), (1.0, 0.0), np.hypot(0.5, 0.2) + np.hypot(0.5, 0.8)),
    # lines the paper holds: straight, past the tip and along the outline
    ((0.0, 1.0), (1.0, 0.9), np.hypot(1.0, 0.1)),
    ((0.0, 0.0), (0.45, 0.0), 0.45),
    ((0.5, 0.8), (0.0, 0.0), np.hypot(0.5, 0.8)),
])
def test_paths_around_a_slit_are_exact(a, b, exact):
    p = slit_square()
    g = paths(pp.SheetModel(p))
    va, vb = p.nearest_vertex(a)[0], p.nearest_vertex(b)[0]
    assert g.distance(va, vb) == pytest.approx(exact, rel=1e-12)
    assert g.distance(vb, va) == pytest.approx(exact, rel=1e-12)


def test_a_slit_inside_the_sheet_has_two_tips_to_go_around():
    p = slit_square((0.5, 0.2, 0.8))
    g = paths(pp.SheetModel(p))
    assert len(g.reflex) == 2
    a, b = p.nearest_vertex([0.3, 0.5])[0], p.nearest_vertex([0.7, 0.5])[0]
    assert g.distance(a, b) == pytest.approx(2 * np.hypot(0.2, 0.3), rel=1e-12)


def test_a_convex_irregular_sheet_holds_every_straight_line():
    """Jittered Delaunay: lines through vertices and along edges, no corner to go round."""
    sheet = pp.SheetModel(jittered_strip(60, 15, seed=1))
    g = paths(sheet)
    assert g.reflex.size == 0
    rng = np.random.default_rng(0)
    for a, b in rng.integers(0, sheet.n_vertices, (40, 2)):
        assert g.visible(int(a), int(b))
        assert g.distance(int(a), int(b)) == pytest.approx(
            np.linalg.norm(sheet.rest[a] - sheet.rest[b]), rel=1e-12)


def test_two_pieces_have_no_path_between_them():
    a, b = rectangle(1.0, 0.5, 4, 2), rectangle(1.0, 0.5, 4, 2)
    rest = np.vstack([a.rest, b.rest + [2.0, 0.0]])
    tri = np.vstack([a.triangles, b.triangles + len(a.rest)])
    sheet = pp.SheetModel(Pattern.from_arrays(rest, tri))
    assert paths(sheet).distance(0, len(a.rest)) == np.inf


def test_grabs_across_a_slit_may_go_farther_apart_than_their_straight_line():
    """A finger of a U folded up by 60 degrees along the slit's tip: its tip goes 0.81
    from the other finger's, where the straight line between them at rest is 0.1 and
    the path around the tip 1.6.  Before, the grabs counted as taut at 0.1 and the
    carried one was held 0.45 short of where it was put."""
    p = slit_square()
    sheet = pp.SheetModel(p)
    a, b = p.nearest_vertex([0.45, 0.0])[0], p.nearest_vertex([0.55, 0.0])[0]
    sim = pp.Simulator(sheet)
    sim.grab([a, b, p.nearest_vertex([0.0, 1.0])[0]])
    to = np.array([0.55, 0.8 - 0.8 * np.cos(np.pi / 3), 0.8 * np.sin(np.pi / 3)])
    sim.drag(b, to, frames=20)
    assert sim.infeasible_grabs().size == 0
    assert np.allclose(sim.held_targets()[1], to)
    assert np.allclose(sim.positions[b], to)
    assert sim.max_strain() < 1e-3
    # beyond the path around the tip the paper is taut again, held at its length
    sim = pp.Simulator(sheet)
    sim.grab([a, b])
    sim.set_target(b, [0.55, -1.7, 0.0])
    held = sim.held_targets()
    assert sorted(sim.infeasible_grabs().tolist()) == sorted([a, b])
    assert np.linalg.norm(held[1] - held[0]) == pytest.approx(2 * np.hypot(0.05, 0.8), rel=1e-9)


def test_the_two_lips_of_a_slit_are_as_far_apart_as_the_way_round_its_tip():
    """A slit's lips have a vertex each at one place; the straight line that reaches
    the other lip's is not on the paper.  It was taken for one: from the left finger's
    tip to the right lip's vertex 0.30, the straight line, and back 1.30, round the tip."""
    p = slit_square()
    sheet = pp.SheetModel(p)
    g = paths(sheet)
    copies = np.flatnonzero(np.all(np.isclose(sheet.rest, [0.5, 0.3]), axis=1))
    assert len(copies) == 2
    side = [sheet.rest[sheet.neighbors[sheet.neighbors_ptr[v]:sheet.neighbors_ptr[v + 1]], 0]
            .mean() for v in copies]
    left, right = copies[np.argsort(side)]
    assert g.distance(left, right) == pytest.approx(2 * 0.5, rel=1e-12)
    tip = p.nearest_vertex([0.45, 0.0])[0]
    assert g.distance(tip, left) == pytest.approx(np.hypot(0.05, 0.3), rel=1e-12)
    for ends in ((tip, right), (right, tip)):
        assert g.distance(*ends) == pytest.approx(np.hypot(0.05, 0.8) + 0.5, rel=1e-12)
