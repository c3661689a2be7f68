"""Every gallery scene (assets/gallery/*.json) plays to its closed, folded shape: seams
glued (gap under 1e-4 of the mean edge), creases at their targets (under 0.5 degree),
strain under 1e-4; and each result is checked against the shape its net makes, worked
out here from the drawing's geometry (assets/gallery/make_gallery.py), not from the
code that folds it."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares

from paperpbd.scene import load_scene, run_scene

GALLERY = Path(__file__).resolve().parents[1] / "assets" / "gallery"
SCENES = sorted(p.name for p in GALLERY.glob("*.json"))
SLOW = {"popup_card_fold.json", "waterbomb_fold.json"}  # 3-5 s each on the 2-core machine


def near(rest, p):
    """Index of the rest vertex nearest the 2D point p."""
    return int(np.argmin(np.linalg.norm(rest - np.asarray(p, float), axis=1)))


def normal(x, tri):
    n = np.cross(x[tri[1]] - x[tri[0]], x[tri[2]] - x[tri[0]])
    return n / np.linalg.norm(n)


def on_solid(x, corners, tol=5e-3):
    """Every vertex (N, 3) lies on the surface of the convex solid with these corners
    (K, 3): inside all of its face planes and on one of them.  ``tol`` in mm: a face's
    inner vertex may stand out of its plane by sqrt(2 strain) times the edge (2e-3 mm
    at strain 1e-9 on 40 mm)."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(corners).equations
    dist = x @ eq[:, :3].T + eq[:, 3]  # (N, F), <= 0 inside
    assert dist.max() < tol and np.abs(dist).min(axis=1).max() < tol


def distances(points):
    return np.sort([np.linalg.norm(a - b) for k, a in enumerate(points) for b in points[k + 1:]])


def check_cube(x, rest, tris):
    """The net's face corners (rest points 10 + 40 k, as drawn) land on 8 points whose 28
    distances are a 40 mm cube's (12 edges, 12 face diagonals, 4 space diagonals), and
    every vertex lies on that cube's faces."""
    grid = np.all(np.abs((rest - 10) / 40 - np.round((rest - 10) / 40)) < 1e-9, axis=1)
    corners = []
    for p in x[grid]:
        if not any(np.linalg.norm(p - c) < 1e-3 for c in corners):
            corners.append(p)
    d = distances(corners)
    want = np.array([40.0] * 12 + [40 * math.sqrt(2)] * 12 + [40 * math.sqrt(3)] * 4)
    assert len(d) == 28 and np.abs(d - want).max() < 1e-4 * 40
    on_solid(x, np.array(corners))


def check_pyramid(x, rest, tris):
    """The fan's apex and its four base corners (the drawing's geometry: slant 45 mm,
    base 40 mm, make_gallery.pyramid) make the square pyramid: 4 base edges, 2 base
    diagonals, 4 slant edges; every vertex lies on its faces."""
    m, s, slant = 10.0, 40.0, 45.0
    theta = 2 * math.asin(s / 2 / slant)
    apex = np.array([m + s + 20 + slant, m + 20 + s / 2 + 35])
    start = math.pi / 2 + 2 * theta
    fan = [apex + slant * np.array([math.cos(start - k * theta), -math.sin(start - k * theta)])
           for k in range(5)]
    # the page's height (fan, apex and base, y down); pattern y = height - y_svg
    height = max(max(p[1] for p in [*fan, apex]), m + 20 + s) + m
    pts = [np.array([p[0], height - p[1]]) for p in [apex, *fan[:4]]]
    corners = np.array([x[near(rest, p)] for p in pts])
    # the SVG's page height is written to 6 digits (107.064): y is off by 5e-4 mm
    assert all(np.linalg.norm(rest[near(rest, p)] - p) < 1e-3 for p in pts)
    want = np.sort([40.0] * 4 + [40 * math.sqrt(2)] * 2 + [45.0] * 4)
    assert np.abs(distances(corners) - want).max() < 1e-4 * 40
    on_solid(x, corners)


def cone_error(x, rest, apex2d, slant, radius):
    """RMS distance of the vertices from the exact cone whose rulings are the rest rays
    from ``apex2d`` (a ray's point at rest distance d lies d * radius / slant from the
    axis and d * h / slant along it), fitted over apex and axis."""
    d = np.linalg.norm(rest - np.asarray(apex2d), axis=1)
    h = math.sqrt(slant ** 2 - radius ** 2)

    def res(p):
        a, ax = p[:3], p[3:] / np.linalg.norm(p[3:])
        along = (x - a) @ ax
        off = np.linalg.norm((x - a) - np.outer(along, ax), axis=1)
        return np.concatenate([off - radius / slant * d, along - h / slant * d])

    rim = x[d > d.max() - 1e-6]
    c = rim.mean(axis=0)
    n = np.linalg.svd(rim - c)[2][2]
    fits = [least_squares(res, np.concatenate([c + s * n * h, -s * n])) for s in (1, -1)]
    return min(math.sqrt(np.mean(f.fun ** 2)) for f in fits)


def check_cone(x, rest, tris):
    # sector of radius 60 about (70, 10) for a cone of base radius 25; a meshed sector
    # (rulings not mesh edges) is a polyhedral cone: 0.32 mm RMS at spacing 6
    assert cone_error(x, rest, (70.0, 10.0), 60.0, 25.0) < 1e-2 * 60


def check_lampshade(x, rest, tris):
    # frustum r 30 / 50, height 40: its apex 111.8 mm from the outer arc, off the sheet.
    # Within the mesh's own sagitta at the top rim, spacing^2 / (8 r) = 0.15 mm (1.3e-3
    # of the slant): the paper's bend links are lowest on a frustum a little out of
    # round on this mesh (Gauss-Newton with a Laplacian damping goes on from the exact
    # cone step to an energy 17% lower, 0.12 mm RMS off the cone, the top rim's radius
    # 29.6-30.2; with the identity damping it had stopped near the cone step, 0.03 mm)
    slant = 50 * math.hypot(20, 40) / 20
    apex = (10 + slant, 120.73 - (10 + slant))  # page height 120.73 mm, y flipped
    assert cone_error(x, rest, apex, slant, 50.0) < 1.5e-3 * slant


def waterbomb_angles(big_deg):
    """Fold angles (one family, the other) of the 4-fold symmetric rigid folding of the
    8-crease waterbomb vertex: rays at azimuths k 45 degrees, the first family at
    elevation e1, the other at e2 (big_deg / 2), adjacent rays 45 degrees apart: the
    first family folds by big_deg."""
    e2 = math.radians(big_deg) / 2
    c = math.cos(math.pi / 4)
    e1 = brentq(lambda e: math.cos(e) * math.cos(e2) * c + math.sin(e) * math.sin(e2) - c,
                1e-12, e2)
    rays = [np.array([math.cos(e) * math.cos(k * math.pi / 4),
                      math.cos(e) * math.sin(k * math.pi / 4), math.sin(e)])
            for k, e in enumerate([e1, e2] * 4)]

    def dihedral(k):
        n1, n2 = np.cross(rays[k - 1], rays[k]), np.cross(rays[k], rays[(k + 1) % 8])
        return abs(math.degrees(math.atan2(np.cross(n1, n2) @ rays[k], n1 @ n2)))

    return dihedral(0), dihedral(1)


def check_waterbomb(x, rest, tris):
    """Each of the 8 rays from the centre has the rigid folding's fold angle: the angle
    between its two neighbouring sector planes, from positions only."""
    valley, mountain = waterbomb_angles(90.0)
    assert abs(valley - 90) < 1e-9 and abs(mountain - 38.9424) < 1e-4
    o = x[near(rest, (100, 100))]
    ends = [(200, 100), (200, 200), (100, 200), (0, 200), (0, 100), (0, 0), (100, 0), (200, 0)]
    rays = [x[near(rest, e)] - o for e in ends]
    for k in range(8):
        n1, n2 = np.cross(rays[k - 1], rays[k]), np.cross(rays[k], rays[(k + 1) % 8])
        cos = n1 @ n2 / np.linalg.norm(n1) / np.linalg.norm(n2)
        got = math.degrees(math.acos(np.clip(cos, -1, 1)))
        assert abs(got - (mountain if k % 2 == 0 else valley)) < 0.05, (k, got)


def check_popup(x, rest, tris):
    """Card open at 90 degrees; the box between the cuts is a square step: its left
    panel parallel to the card's right half, its right panel to the left half."""
    centre = rest[tris].mean(axis=1)

    def panel(x0, x1, y0, y1):
        t = tris[(centre[:, 0] > x0) & (centre[:, 0] < x1)
                 & (centre[:, 1] > y0) & (centre[:, 1] < y1)]
        ns = np.array([normal(x, tr) for tr in t])
        assert np.abs(ns - ns[0]).max() < 1e-4  # flat
        return ns[0]

    left, right = panel(0, 100, 0, 40), panel(100, 200, 0, 40)
    box_left, box_right = panel(80, 100, 52, 88), panel(100, 120, 52, 88)
    assert abs(left @ right) < 1e-4  # 90 degrees
    assert abs(abs(box_left @ right) - 1) < 1e-6 and abs(abs(box_right @ left) - 1) < 1e-6
    # popped up: the box's mountain fold lies inside the card's right angle, at the
    # corner of the 20 mm square on the card's fold
    # the left edge is held where it lies, so every fold line stays parallel to y
    y = np.array([0.0, 1.0, 0.0])

    def across(p):  # p without its component along the fold lines
        return p - (p @ y) * y

    o = x[near(rest, (100, 20))]
    u, v = across(x[near(rest, (60, 20))] - o), across(x[near(rest, (140, 20))] - o)
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    b = x[near(rest, (100, 70))]
    assert np.linalg.norm(across(b - o) - 20 * (u + v)) < 1e-3

CHECKS = {"cube_net_fold.json": check_cube, "cube_net_tabs_fold.json": check_cube,
          "pyramid_fold.json": check_pyramid, "cone_close.json": check_cone,
          "lampshade_close.json": check_lampshade, "waterbomb_fold.json": check_waterbomb,
          "popup_card_fold.json": check_popup}


def test_every_gallery_scene_has_a_check():
    assert set(SCENES) == set(CHECKS)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in SCENES])
def test_gallery_scene_closes(name):
    scene = load_scene(GALLERY / name)
    run = run_scene(scene)
    m = run.metrics()
    edge = float(np.mean(scene.sheet.edge_rest_length))
    assert m["max_strain"] < 1e-4
    assert all(s["converged"] for s in m["solves"])
    if m["seams"]:
        assert m["max_seam_gap"] < 1e-4 * edge
    if m["creases"]:
        assert m["max_crease_error_deg"] < 0.5
    assert m["seams"] or m["creases"]  # every gallery scene glues or folds
    CHECKS[name](run.sim.positions, scene.pattern.rest[:, :2], scene.pattern.triangles)


@pytest.mark.slow
def test_a_fine_popup_card_folds_through_hybrid_and_closes():
    """The pop-up card meshed finer (spacing 3.5: 4223 vertices, over GN_MAX_VERTICES,
    so ``auto`` is hybrid: PD frames, whole-sheet Gauss-Newton in the solve).  Measured
    2026-12-17 before the fixes: 270 s, and then (fold frames taken for one frame, PD
    gradient steps that raised the energy) frames at strain 94.  Now: every frame under
    5.1e-3, the solve converged in 79 Gauss-Newton steps (newton's soft start), 11 s
    in all."""
    import json

    raw = json.loads((GALLERY / "popup_card_fold.json").read_text())
    raw["pattern"]["spacing"] = 3.5
    from paperpbd.scene import parse_scene

    scene = parse_scene(raw, "popup_card_fine", GALLERY)
    assert scene.sheet.n_vertices > 4000
    strains = []
    run = run_scene(scene, on_frame=lambda sim: strains.append(sim.max_strain()))
    assert run.sim.method == "hybrid"
    m = run.metrics()
    assert max(strains[:-1]) < 1e-2
    assert all(s["converged"] for s in m["solves"])
    assert m["max_strain"] < 1e-4
    check_popup(run.sim.positions, scene.sheet.rest, scene.sheet.triangles)
