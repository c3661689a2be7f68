"""Material presets and the mapping to the simulator's weights, against numbers
worked by hand and against the energies they are meant to reproduce."""

import math

import numpy as np
import pytest

from paperpbd.constraints.isometric import isometric_bending
from paperpbd.constraints.rows import rows_energy
from paperpbd.errors import PaperpbdError
from paperpbd.material import PRESETS, Material, preset
from paperpbd.sheet import SheetModel
from tests.test_isometric import equilateral_strip


def test_plate_formulas_for_copy_paper_by_hand():
    m = Material("x", grammage=80, thickness=1e-4, youngs_modulus=4e9, poisson_ratio=0.3)
    assert m.stretching_stiffness == pytest.approx(4e5)  # 4e9 * 1e-4 N/m
    assert m.bending_rigidity == pytest.approx(4e9 * 1e-12 / (12 * 0.91))  # 3.663e-4 N m
    assert m.bending_rigidity == pytest.approx(3.663e-4, rel=1e-3)
    assert m.bending_length == pytest.approx(1e-4 / math.sqrt(12 * 0.91))  # 30.3 um


def test_presets_are_the_issue_weights_and_get_stiffer_with_weight():
    assert set(PRESETS) == {"paper-80", "paper-160", "card-300"}
    rig = [preset(n).bending_rigidity for n in ("paper-80", "paper-160", "card-300")]
    assert rig[0] < rig[1] < rig[2]
    assert preset("card-300").thickness == pytest.approx(0.35e-3)
    # density of every preset is a paper's (0.7 - 0.9 g/cm^3)
    for m in PRESETS.values():
        assert 700 <= m.grammage * 1e-3 / m.thickness <= 900
    with pytest.raises(PaperpbdError, match="unknown material 'foil'; presets: paper-80"):
        preset("foil")


def test_bad_material_numbers_are_one_clear_error():
    with pytest.raises(PaperpbdError, match="material 'bad': thickness must be a positive"):
        Material("bad", 80, -1.0, 4e9)
    with pytest.raises(PaperpbdError, match="poisson_ratio"):
        Material("bad", 80, 1e-4, 4e9, poisson_ratio=0.5)
    with pytest.raises(PaperpbdError, match="length_unit"):
        preset("paper-80").isometric_stiffness(0.0)


def test_isometric_weight_gives_the_plate_energy_of_a_rolled_strip():
    """A 100 mm x 25 mm strip of card (pattern in mm) rolled to R = 30 mm: the
    isometric kind at the material's weight, in simulator units times the stretch
    scale S a_e / L^2 * length_unit^2, is the plate's 0.5 D A / R^2 (within 2%)."""
    card = preset("card-300")
    unit = 1e-3
    pattern = equilateral_strip(160, 40)
    mm = pattern.rest * 100.0  # the strip in millimetres
    from paperpbd.pattern.pattern import Pattern

    sheet = SheetModel(Pattern.from_arrays(mm, pattern.triangles))
    w = card.isometric_stiffness(unit, sheet)
    kind = isometric_bending(sheet, w)
    radius = 30.0
    u, v = sheet.rest[:, 0], sheet.rest[:, 1]
    x = np.column_stack([radius * np.sin(u / radius), v, radius * (1 - np.cos(u / radius))])
    e_sim = rows_energy(x, kind.residual, kind.verts, kind.params, kind.target, kind.weight,
                        kind.mode, kind.n_rows)
    a_e = sheet.pattern.area() / len(sheet.edge_rest_length)
    edge2 = np.mean(sheet.edge_rest_length ** 2)
    scale = card.stretching_stiffness * a_e / edge2 * unit ** 2  # J per sim energy unit
    area_m2 = sheet.pattern.area() * unit ** 2
    plate = 0.5 * card.bending_rigidity * area_m2 / (radius * unit) ** 2
    assert e_sim * scale == pytest.approx(plate, rel=0.02)
    # the equilateral default: the same but for the strip's boundary (fewer edges)
    assert card.isometric_stiffness(unit) == pytest.approx(w, rel=0.02)


def test_bend_link_weight_matches_the_plate_at_its_radius():
    """One bend link of rest length l = sqrt(3) across a hinge along the ruling, bent
    at radius R: 0.5 k dl^2 (exact chord) equals the plate's 0.5 D kappa^2 a_e over
    the stretch scale, at R; at 2R it is 1/4 as stiff relative to the plate (quartic
    against quadratic)."""
    m = preset("paper-80")
    unit = 1e-3  # edge length 1 mm
    radius = 20.0
    k = m.bend_stiffness(unit, radius)
    link = math.sqrt(3.0)
    a_e = math.sqrt(3.0) / 6.0  # area per edge of an equilateral mesh, L = 1

    def link_energy(r):
        chord = 2 * r * math.sin(link / (2 * r))
        return 0.5 * k * (link - chord) ** 2

    def plate(r):  # over the stretch scale S a_e / L^2 * unit^2, in sim units
        return 0.5 * m.bending_rigidity * a_e / r ** 2 / (m.stretching_stiffness * a_e * unit ** 2)

    assert link_energy(radius) == pytest.approx(plate(radius), rel=1e-3)
    assert link_energy(2 * radius) / plate(2 * radius) == pytest.approx(0.25, rel=1e-2)
    # by hand: 21.33 (l_b R)^2 / L^4 with l_b in mm
    assert k == pytest.approx(576 / 27 * (m.bending_length / unit * radius) ** 2)
    assert m.bend_stiffness(unit, radius) < preset("card-300").bend_stiffness(unit, radius)
