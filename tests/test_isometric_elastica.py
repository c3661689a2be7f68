"""Issue 13's elastica target: a strip compressed by 20% between pinned ends, with
the isometric bending kind as its only bending energy, buckles into the Euler
elastica (tests/elastica.py, the exact elliptic-integral solution): centreline
within 1e-2 of the strip length (measured: 1.8e-4 with newton on 40 x 4 cells).
About 1.2 s, so not marked slow."""

import numpy as np

import paperpbd as pp
from paperpbd.constraints.isometric import isometric_bending
from tests.elastica import pinned_elastica


def test_pinned_strip_with_isometric_bending_is_the_elastica():
    sheet = pp.SheetModel(pp.patterns.rectangle(1.0, 0.1, 40, 4))
    r = sheet.rest
    # ends 0.8 apart from the start; a small arch so that it buckles upwards
    start = np.column_stack([0.8 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0])])
    # weight 1 against newton's stretch penalty: the strain left is 1.7e-4 (the
    # penalty's trade-off), the shape does not depend on the weight's size
    sim = pp.Simulator(sheet, method="newton", bend_stiffness=0.0, positions=start,
                       constraints=(isometric_bending(sheet, 1.0),))
    # the whole end edges held on the line x = 0 and x = 0.8: hinges about y
    sim.grab(np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9)))
    sim.solve(1e-6, 100)
    assert sim.max_strain() < 1e-3
    mid = np.flatnonzero(np.isclose(r[:, 1], 0.05))
    mid = mid[np.argsort(r[mid, 0])]
    got = sim.positions[mid][:, [0, 2]]
    exact = pinned_elastica(1.0, 0.2, s=r[mid, 0])
    assert np.linalg.norm(got - exact, axis=1).max() < 1e-2
    # the strip stays a strip: no twist across its width
    assert np.ptp(sim.positions[:, 1] - r[:, 1]) < 1e-3
