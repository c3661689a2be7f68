"""Shaping geometry: exact and paper maps, sides, apex search, auto choice,
non-rotating regions, influence range, repeated cylinders."""

import numpy as np
import pytest

from paperpbd import metrics
from paperpbd.pattern import Pattern
from paperpbd.pattern.generate import rectangle, sector, slit_rectangle
from paperpbd.shaping import (
    apex_check,
    choose_shape,
    cone,
    cone_map,
    cylinder,
    exact_turn,
    find_apex,
    influence_range,
    nonrotating,
    paper_apex,
    roll_map,
)
from paperpbd.shaping.common import components
from paperpbd.shaping.cylinder import exact_circle
from paperpbd.sheet import SheetModel


def near(pattern, p):
    return pattern.nearest_vertex(p)[0]


def sector_pair(angle, n_radial=8, n_angular=24):
    p = sector(1.0, angle, n_radial, n_angular)
    corner = [np.cos(np.radians(angle)), np.sin(np.radians(angle))]
    return p, SheetModel(p), near(p, [1, 0]), near(p, corner)


@pytest.mark.parametrize("turn", [0.1, 1.0, np.pi, 5.0, 2 * np.pi])
def test_exact_turn_inverts_the_chord_formula(turn):
    chord = 2 * (1 / turn) * np.sin(turn / 2)
    assert exact_turn(1.0, chord) == pytest.approx(turn, abs=1e-9)


@pytest.mark.parametrize("chord", [0.0, 0.25, 0.7])
def test_discrete_circle_keeps_spacings_and_chord(chord):
    knots = np.sort(np.r_[0.0, np.random.default_rng(1).uniform(0, 1, 30), 1.0])
    radius, ang = exact_circle(knots, chord)
    pts = radius * np.column_stack([np.sin(ang), 1 - np.cos(ang)])
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1) == pytest.approx(np.diff(knots),
                                                                         abs=1e-12)
    assert np.linalg.norm(pts[-1] - pts[0]) == pytest.approx(chord, abs=1e-12)


@pytest.mark.parametrize("variant", ["exact", "paper"])
@pytest.mark.parametrize("chord", [0.0, 0.5])
def test_rolled_strip_keeps_every_edge(variant, chord):
    p = rectangle(1, 0.25, 40, 10)
    sheet = SheetModel(p)
    a, b = near(p, [0, 0.125]), near(p, [1, 0.125])
    shape, info = roll_map(sheet, a, b, chord, variant)
    assert metrics.edge_strain(sheet, shape).max() < 1e-12
    if variant == "paper":  # eq. 5: a full turn at 0, a half turn at half distance
        assert info["turn"] == pytest.approx(2 * np.pi * (1 - chord))
    else:
        assert np.linalg.norm(shape[b] - shape[a]) == pytest.approx(chord, abs=1e-12)
    if chord == 0.0:
        assert np.linalg.norm(shape[b] - shape[a]) < 1e-12


@pytest.mark.parametrize("side, sign", [("out", 1.0), ("in", -1.0)])
def test_cylinder_side_puts_the_printed_side_out_or_in(side, sign):
    p = rectangle(1, 0.25, 40, 10)
    sheet = SheetModel(p)
    a, b = near(p, [0, 0.125]), near(p, [1, 0.125])
    shape, info = roll_map(sheet, a, b, 0.3, "exact", side)
    rho = info["radius"]
    centre_z = -rho if side == "out" else rho
    radial = np.column_stack([shape[:, 0], 0 * shape[:, 0], shape[:, 2] - centre_z])
    n = sheet.vertex_normals(shape)
    assert (sign * (n * radial).sum(1) > 0).all()


@pytest.mark.parametrize("side, sign", [("out", 1.0), ("in", -1.0)])
@pytest.mark.parametrize("variant", ["exact", "paper"])
def test_cone_side_puts_the_printed_side_out_or_in(side, sign, variant):
    p, sheet, a, b = sector_pair(120.0)
    apex = near(p, [0, 0])
    shape, _ = cone_map(sheet, a, b, apex, 0.2, variant, side)
    radial = np.column_stack([shape[:, :2] - shape[apex, :2], 0 * shape[:, 0]])
    n = sheet.vertex_normals(shape)
    far = np.linalg.norm(p.rest, axis=1) > 0.2
    assert (sign * (n[far] * radial[far]).sum(1) > 0).all()


def test_paper_cone_closed_is_the_smooth_exact_cone():
    # at closure S_f = 1 and eq. 6-8 give the cone of base radius S / (pi c)
    p, sheet, a, b = sector_pair(200.0)
    apex = near(p, [0, 0])
    paper, info = cone_map(sheet, a, b, apex, 0.0, "paper")
    assert info["S_f"] == 1.0
    phi = np.radians(200.0)
    sb = phi / (2 * np.pi)
    l = np.linalg.norm(p.rest, axis=1)
    psi = np.mod(np.arctan2(p.rest[:, 1], p.rest[:, 0]), 2 * np.pi)
    smooth = np.column_stack([l * sb * np.cos(psi / sb), l * sb * np.sin(psi / sb),
                              -l * np.sqrt(1 - sb * sb)])
    aligned = metrics.rigid_align(paper, smooth)
    assert np.abs(aligned - smooth).max() < 1e-12


def test_exact_cone_keeps_every_edge_of_a_sector():
    p, sheet, a, b = sector_pair(75.0)
    for chord in (0.0, 0.2, 0.5):
        shape, _ = cone_map(sheet, a, b, near(p, [0, 0]), chord)
        assert metrics.edge_strain(sheet, shape).max() < 1e-12
        assert np.linalg.norm(shape[a] - shape[b]) == pytest.approx(chord, abs=1e-12)


def test_apex_of_a_wide_sector_is_the_paper_rule():
    p, sheet, a, b = sector_pair(270.0)
    apex, report = find_apex(sheet, a, b)
    assert apex == near(p, [0, 0]) and report["rule"] == "paper" and report["valid"]


def test_narrow_sector_apex_falls_back_from_the_outer_arc():
    p, sheet, a, b = sector_pair(60.0)
    wrong = paper_apex(sheet, a, b)
    assert np.linalg.norm(p.rest[wrong]) == pytest.approx(1.0)  # the arc's midpoint
    assert not apex_check(sheet, wrong, a, b)["valid"]
    apex, report = find_apex(sheet, a, b)
    assert apex == near(p, [0, 0]) and report["rule"] == "fallback"
    # the search checks only vertices whose edges point at A and B: the same answer as
    # the full check of every boundary vertex
    loop = next(lp for lp in sheet.boundary_loops if a in lp)
    valid = [c for c in (apex_check(sheet, int(v), a, b) for v in loop) if c["valid"]]
    assert apex == min(valid, key=lambda c: c["path_a"] + c["path_b"])["apex"]


def test_a_named_apex_is_used():
    p, sheet, a, b = sector_pair(60.0)
    named = near(p, [0.5, 0.0])
    res = cone(sheet, sheet.flat_positions(), a, b, distance=0.0, apex=named)
    assert res.info["apex"] == named and res.info["apex_search"]["rule"] == "given"


def test_auto_chooses_cylinder_or_cone():
    strip = rectangle(1, 0.25, 20, 5)
    s = SheetModel(strip)
    assert choose_shape(s, near(strip, [0, 0.125]), near(strip, [1, 0.125])) == "cylinder"
    square = rectangle(1, 1, 10, 10)
    q = SheetModel(square)
    assert choose_shape(q, near(square, [0, 0]), near(square, [1, 0])) == "cylinder"
    p, sheet, a, b = sector_pair(100.0)
    assert choose_shape(sheet, a, b) == "cone"


def slit_case():
    p = slit_rectangle(1.0, 1.0, 24, 24, slits=((1 / 3, 0.0, 0.5), (2 / 3, 0.0, 0.5)))
    return p, SheetModel(p), near(p, [1, 0]), near(p, [1, 1])


def test_nonrotating_regions_of_a_slit_pattern():
    p, sheet, a, b = slit_case()
    x, y = p.rest[:, 0], p.rest[:, 1]
    original = np.arange(p.n_vertices) < 25 * 25  # the left copy of a split vertex
    # rolling about axes parallel to x (A-B runs up the right edge), the parts left of
    # a slit and below its tip are cut off from the A-B line
    expected = (y < 0.5 - 1e-9) & ((x < 2 / 3 - 1e-9) |
                                   (np.isclose(x, 2 / 3) & original))
    assert np.array_equal(nonrotating(sheet, a, b), expected)


@pytest.mark.parametrize("variant", ["exact", "paper"])
def test_nonrotating_regions_move_rigidly(variant):
    p, sheet, a, b = slit_case()
    res = cylinder(sheet, sheet.flat_positions(), a, b, distance=0.3, variant=variant)
    x = res.positions
    cut = nonrotating(sheet, a, b)
    count, label = components(sheet, cut)
    assert count == 2
    for g in range(count):
        m = np.flatnonzero(label == g)
        d3 = np.linalg.norm(x[m, None] - x[None, m], axis=2)
        d2 = np.linalg.norm(p.rest[m, None] - p.rest[None, m], axis=2)
        assert np.abs(d3 - d2).max() < 1e-9
    # and they stay attached: every edge keeps its length
    assert metrics.edge_strain(sheet, x).max() < 1e-9
    # while the strip itself rolled
    assert np.ptp(x[~cut] @ np.cross(x[b] - x[a], [1, 0, 0])) > 0.1


def notched_sector():
    """A 90 degree sector (rays every 7.5 degrees, rings every 0.1) with a notch bitten
    out of its straight edge at psi = 0: the cells with 0.4 < r < 0.6, 0 < psi < 22.5."""
    base = sector(1.0, 90.0, 10, 12)
    r, t = base.rest, base.triangles
    c = r[t].mean(1)
    cr, cpsi = np.linalg.norm(c, axis=1), np.degrees(np.arctan2(c[:, 1], c[:, 0]))
    keep = ~((cr > 0.4) & (cr < 0.6) & (cpsi < 22.5))
    t = t[keep]
    used = np.unique(t)
    remap = -np.ones(len(r), np.int64)
    remap[used] = np.arange(len(used))
    return Pattern.from_arrays(r[used], remap[t])


def test_influence_range_excludes_exactly_what_the_notch_hides():
    p = notched_sector()
    sheet = SheetModel(p)
    rad = np.linalg.norm(p.rest, axis=1)
    psi = np.degrees(np.arctan2(p.rest[:, 1], p.rest[:, 0]))
    ring, ray = np.rint(rad * 10).astype(int), np.rint(psi / 7.5).astype(int)
    # exact geometry: the segment to the apex is radial, so it passes through the
    # notch exactly when the vertex lies beyond it (r >= 0.6) on a ray inside its
    # opening (psi < 22.5); the ray psi = 22.5 runs along the notch's edge, in the sheet
    hidden = (ring >= 6) & (ray < 3)
    assert hidden.sum() == 15
    inside = influence_range(sheet, near(p, [0, 0]))
    assert np.array_equal(~inside, hidden)


def test_a_second_cylinder_on_a_rolled_sheet():
    p = rectangle(2.0, 0.25, 80, 10)
    sheet = SheetModel(p)
    a1, b1 = near(p, [0, 0.125]), near(p, [0.5, 0.125])
    a2, b2 = near(p, [1.5, 0.125]), near(p, [2.0, 0.125])
    first = cylinder(sheet, sheet.flat_positions(), a1, b1, distance=0.0)
    assert first.info["mode"] == "placed"
    second = cylinder(sheet, first.positions, a2, b2, distance=0.0)
    assert second.info["mode"] == "composed" and second.info["anchor"] == "a"
    x = second.positions
    assert metrics.edge_strain(sheet, x).max() < 1e-9
    assert np.linalg.norm(x[a1] - x[b1]) < 1e-9 and np.linalg.norm(x[a2] - x[b2]) < 1e-9
    # the targets follow A and B where the second roll left them
    assert np.abs(second.targets - x[[a2, b2]]).max() < 1e-9
    # the first tube is untouched
    before = p.rest[:, 0] < 1.5
    assert np.abs(x[before] - first.positions[before]).max() < 1e-12
    # rolled the other way round (A on the bent side): the same tubes
    other = cylinder(sheet, first.positions, b2, a2, distance=0.0)
    assert other.info["anchor"] == "b"
    assert metrics.edge_strain(sheet, other.positions).max() < 1e-9


def test_two_darts_close_one_after_the_other():
    import json
    from pathlib import Path

    from paperpbd.scene import parse_scene, run_scene

    path = Path(__file__).resolve().parents[1] / "assets" / "scenes" / "fig14_darts.json"
    raw = json.loads(path.read_text())
    raw["steps"] = raw["steps"][:4] + [{"solve": {"tolerance": 1e-6, "max_iterations": 60}}]
    run = run_scene(parse_scene(raw, source=str(path), scene_dir=path.parent))
    sim = run.sim
    g = sim.control.grabbed
    x = sim.positions
    assert sim.max_strain() < 1e-3  # measured 1.2e-4: the solver is not done after 60
    first, second = run.scene.steps[1][1], run.scene.steps[3][1]
    assert first.infos == [] and second.infos == []  # framed steps record on the run
    for step in (first, second):
        assert np.linalg.norm(x[step.a] - x[step.b]) < 2e-2
    assert len(g) == 4
    modes = [s["mode"] for s in run.shapings]
    assert modes == ["placed", "continued"]


def test_every_dart_of_the_disk_closes_its_own_gap():
    """A dart's far end lies on the line of the apex's boundary neighbour; with the
    pattern file's coordinates rounded to 6 decimals the fifth dart's B came out at
    -1e-6 rad from the ray the angles start on, a full turn, so its cone took the
    24-degree gap for the sheet: the cone map was strained 0.83 (the other darts
    1e-2), and fig14_darts.json's paper variant folded the sheet 179 degrees."""
    import json
    from pathlib import Path

    from paperpbd.scene import parse_scene
    from paperpbd.shaping.cone import cone_map

    path = Path(__file__).resolve().parents[1] / "assets" / "scenes" / "fig14_darts.json"
    raw = json.loads(path.read_text())
    scene = parse_scene(raw, source=str(path), scene_dir=path.parent)
    sheet, pattern = scene.sheet, scene.pattern
    darts = [s["cone"] for s in raw["steps"] if "cone" in s]
    assert len(darts) == 5
    for dart in darts:
        a, b, apex = (pattern.nearest_vertex(dart[k]["near"])[0] for k in ("a", "b", "apex"))
        gap = np.linalg.norm(sheet.rest[a] - sheet.rest[b])
        for variant in ("exact", "paper"):
            x, info = cone_map(sheet, a, b, apex, 0.875 * gap, variant)
            assert np.degrees(info["angle"]) == pytest.approx(336.0, abs=0.1), dart
            assert metrics.edge_strain(sheet, x).max() < 0.1, (dart, variant)


def test_the_darts_close_in_the_papers_variant():
    """fig14_darts.json with the paper's cone step (five darts closed in turn): every
    frame stays under 1e-3, the solve ends under 1e-4 and nothing folds (measured
    2026-12-22: worst frame 2.3e-4, final 8.6e-7, largest angle between faces 63
    degrees; before the dart fix 5.6e-2, 2.4e-3 and 179.5).  Not under the solve's
    1e-6: each dart's cone map starts from the last one's solved state, and on an
    AVX-512 machine (2026-12-24: 3.4e-4, 2.6e-5, 81 degrees) the rounding of those
    solves left two rim grabs 2.6e-3 farther apart than the paper between them (at
    30f30bd, on the same machine: 3.5e-4, 9.6e-7, 80 degrees)."""
    import json
    from pathlib import Path

    from paperpbd.scene import parse_scene, run_scene

    path = Path(__file__).resolve().parents[1] / "assets" / "scenes" / "fig14_darts.json"
    raw = json.loads(path.read_text())
    cones = [step["cone"] for step in raw["steps"] if "cone" in step]
    assert len(cones) == 5
    for dart in cones:
        dart["variant"] = "paper"
    run = run_scene(parse_scene(raw, source=str(path), scene_dir=path.parent))
    assert max(run.frame_max_strain) < 1e-3
    assert run.sim.max_strain() < 1e-4
    assert np.degrees(np.nanmax(metrics.dihedral_angles(run.sim.sheet, run.sim.positions))) < 90


@pytest.mark.parametrize("turn", [0.3, 1.1])
def test_a_roll_of_a_pattern_with_rounded_coordinates_stays_exact(turn):
    """A 20 x 5 cm strip turned in the plane and written with 6 decimals (in metres, as
    pattern files round): the vertices of the edge the roll runs along sit off its line
    by their rounding.  With a tolerance of 1e-9 of the size they counted as off the
    sheet, 203 of 451 vertices as cut off from the roll, and the exact roll was
    strained 5e-2 (8.7 at 1.1 rad)."""
    base = rectangle(0.2, 0.05, 40, 10)
    c, s = np.cos(turn), np.sin(turn)
    rest = np.round(base.rest @ np.array([[c, s], [-s, c]]) + [0.11, 0.07], 6)
    sheet = SheetModel(Pattern.from_arrays(rest, base.triangles))
    a = int(np.argmin(np.linalg.norm(base.rest - [0.0, 0.0], axis=1)))
    b = int(np.argmin(np.linalg.norm(base.rest - [0.2, 0.0], axis=1)))
    assert not nonrotating(sheet, a, b).any()
    shape, _ = roll_map(sheet, a, b, 0.1, "exact")
    assert metrics.edge_strain(sheet, shape).max() < 1e-5
