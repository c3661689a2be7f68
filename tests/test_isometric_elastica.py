"""Issue 13's elastica target: a strip compressed by 20% between pinned ends, with
the isometric bending kind as its only bending energy, buckles into the Euler
elastica (tests/elastica.py, the exact elliptic-integral solution): centreline
within 1e-2 of the strip length (measured: 1.8e-4 with newton on 40 x 4 cells).
About 1.2 s, so not marked slow."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.constraints.isometric import isometric_bending
from tests.elastica import pinned_elastica


def _solved_strip(width: float, nx: int, ny: int, max_iterations: int):
    """A 1 x width strip, ends 0.8 apart from the start, solved with newton to 1e-6
    (capped); returns the Simulator and the elastica error of its centreline."""
    sheet = pp.SheetModel(pp.patterns.rectangle(1.0, width, nx, ny))
    r = sheet.rest
    # a small arch so that it buckles upwards
    start = np.column_stack([0.8 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0])])
    # weight 1 against newton's stretch penalty: the strain left is 1.7e-4 (the
    # penalty's trade-off), the shape does not depend on the weight's size
    sim = pp.Simulator(sheet, method="newton", bend_stiffness=0.0, positions=start,
                       constraints=(isometric_bending(sheet, 1.0),))
    # the whole end edges held on the line x = 0 and x = 0.8: hinges about y
    sim.grab(np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9)))
    sim.solve(1e-6, max_iterations)
    mid = np.flatnonzero(np.isclose(r[:, 1], width / 2))
    mid = mid[np.argsort(r[mid, 0])]
    exact = pinned_elastica(1.0, 0.2, s=r[mid, 0])
    return sim, np.linalg.norm(sim.positions[mid][:, [0, 2]] - exact, axis=1).max()


def test_pinned_strip_with_isometric_bending_is_the_elastica():
    sim, error = _solved_strip(0.1, 40, 4, 100)
    r = sim.sheet.rest
    assert sim.max_strain() < 1e-3
    assert error < 1e-2
    # the strip stays a strip: no twist across its width
    assert np.ptp(sim.positions[:, 1] - r[:, 1]) < 1e-3


@pytest.mark.slow
def test_10k_isometric_elastica_is_smooth():
    """The same at 10k vertices (200 x 50 cells): the centreline within 1e-2 of the
    length and no fold anywhere -- every dihedral between neighbouring faces under 10
    degrees (measured with newton, 60 iterations, 23 s: error 2.8e-5, max dihedral
    0.70 degrees)."""
    from paperpbd.metrics import dihedral_angles

    sim, error = _solved_strip(0.25, 200, 50, 60)
    assert sim.max_strain() < 1e-3
    assert error < 1e-2
    assert np.degrees(np.nanmax(np.abs(dihedral_angles(sim.sheet, sim.positions)))) < 10.0
