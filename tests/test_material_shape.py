"""The bending stiffness changes a shape, monotonically and by the right amount.

An inextensible sheet with no other force takes a shape that does not depend on its
bending stiffness (the elastica, a rolled cylinder): stiffness matters against
something else.  Here a crease across the middle of a strip, folded towards 90
degrees, fights the bending of the arms: the strip's ends are pinned 0.8 of its
length apart, so straight arms meet at 73.7 degrees, and a 90-degree fold needs bent
arms.  A stiffer sheet folds less.  The reference (tests/elastica.py,
``creased_strip_fold_angle``) minimises the same two energies on a planar rod:
bending rigidity D = BERGOU_NORMALISATION x the isometric weight (paperpbd.material),
the crease's rotational stiffness its weight times the sum of its hinge lengths
squared (constraints/crease.py).

Measured (newton, 40 x 4 cells, 20 fold frames of 25 iterations and a solve): 89.46,
85.98, 77.66, 74.25 degrees at weights 0.1, 1, 10, 100 against the rod's 89.40, 85.55,
77.23, 74.18 -- at most 0.43 degrees apart (the sheet's arms bend a little less than
the rod's: BERGOU_NORMALISATION on this mesh), so the bound is 1 degree.  The paper's
compression-only bend links (``bend_stiffness``) give no such shape here: the arms
twist and the fold is uneven across the width (from 59 to 94 degrees at k = 0.05 to
100), so this is the isometric material's test."""

import dataclasses

import numpy as np

import paperpbd as pp
from paperpbd.constraints.crease import CREASE_HINGE_LENGTH, crease_constraints, fold_angle
from paperpbd.constraints.isometric import isometric_bending
from paperpbd.material import BERGOU_NORMALISATION
from paperpbd.pattern.marks import Creases
from tests.elastica import creased_strip_fold_angle

WIDTH = 0.1
TARGET = -90.0  # a mountain: the strip arches up (+z), its arms fall away from the top


def creased_strip() -> pp.SheetModel:
    p = pp.patterns.rectangle(1.0, WIDTH, 40, 4)
    sheet = pp.SheetModel(p)
    middle = [e for e in sheet.edges.tolist() if np.allclose(p.rest[e, 0], 0.5)]
    n = len(middle)
    return pp.SheetModel(dataclasses.replace(
        p, creases=Creases(middle, ["M"] * n, [TARGET] * n, [0] * n, ("middle",))))


def folded_angle(sheet: pp.SheetModel, stiffness: float) -> tuple[float, pp.Simulator]:
    """Mean fold angle (degrees, magnitude) of the crease after 20 fold frames and a solve."""
    r = sheet.rest
    start = np.column_stack([0.8 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0])])
    crease = crease_constraints(sheet)
    sim = pp.Simulator(sheet, method="newton", bend_stiffness=0.0, iterations=25,
                       tolerance=1e-9, positions=start,
                       constraints=(crease, isometric_bending(sheet, stiffness)))
    sim.grab(np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9)))
    for f in range(1, 21):
        sim.set_row_target("crease", np.full(len(crease), np.radians(TARGET * f / 20)))
        sim.step()
    sim.solve(1e-9, 300)  # the crease fights the bending: it stops at the minimum
    theta = np.degrees(fold_angle(sim.positions, sim.model.row("crease").verts))
    assert np.ptp(theta) < 0.1  # the strip does not twist
    return float(-theta.mean()), sim


def test_a_stiffer_sheet_folds_less_by_the_rods_amount():
    sheet = creased_strip()
    crease = crease_constraints(sheet)
    rotational = float(np.sum(crease.weight * crease.params[:, CREASE_HINGE_LENGTH] ** 2))
    got, want = [], []
    for w in (0.1, 1.0, 10.0, 100.0):
        angle, sim = folded_angle(sheet, w)
        assert sim.max_strain() < 1e-4
        got.append(angle)
        want.append(np.degrees(creased_strip_fold_angle(
            BERGOU_NORMALISATION * w * WIDTH, rotational, np.radians(-TARGET))))
    assert np.all(np.diff(got) < -0.05), got  # strictly less folded, stiffer
    np.testing.assert_allclose(got, want, atol=1.0)
    # between the limits: the crease's own 90 degrees, and straight arms
    assert 2 * np.degrees(np.arccos(0.8)) < got[-1] < got[0] < 90.0
