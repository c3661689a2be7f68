"""Shaped drags against the exact developable shapes (issue 3, 'What it must show').

A strip whose end midpoints are brought to a chord d must become the circular
cylinder with that chord; a disk sector whose outer corners are brought together
must become the cone of base radius r = S / (pi c).  The shaping writes the state,
the Gauss-Newton solver (A and B grabbed) cleans up to 1e-8, and the result is
compared with the exact smooth surface after rigid alignment.
"""

import numpy as np
import pytest

from paperpbd import metrics
from paperpbd.scene import parse_scene, run_scene
from paperpbd.shaping import exact_turn

RMS_LIMIT = 1e-3  # of the strip length / sector radius
STRAIN_LIMIT = 1e-4


def exact_cylinder(rest, chord, length=1.0, mid=0.125):
    """The smooth circular cylinder: the strip's centre line an arc with this chord."""
    turn = exact_turn(length, chord)
    s, t = rest[:, 0], rest[:, 1] - mid
    if turn < 1e-12:
        return np.column_stack([s, t, 0 * s])
    r = length / turn
    return np.column_stack([r * np.sin(s / r), t, r * (np.cos(s / r) - 1)])


def cone_sin_beta(phi, chord, radius=1.0):
    """sin of the cone's half apex angle, from first principles.

    Rolled into a cone of half apex angle beta, the sector point at distance l and angle
    psi goes to the base-circle angle psi / sin(beta) at radius l sin(beta).  The corners
    (l = radius, psi = 0 and phi) are then 2 radius sin(beta) sin(phi / (2 sin(beta)))
    apart.  In theta = phi / sin(beta), from phi (flat) to 2 pi (closed), that distance
    2 radius phi sin(theta / 2) / theta falls monotonically, so bisection finds the one
    theta that gives ``chord``."""
    def gap(theta):
        return 2 * radius * phi * np.sin(theta / 2) / theta - chord

    lo, hi = phi, 2 * np.pi
    assert gap(lo) >= 0 >= gap(hi) - 1e-12  # sin(pi) is 1e-16, not 0, in floats
    for _ in range(200):  # bisection to the float's resolution
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    return phi / (0.5 * (lo + hi))


def exact_cone(rest, angle_deg, chord, radius=1.0):
    """The smooth cone of a sector (apex at the origin) whose corners are ``chord`` apart."""
    phi = np.radians(angle_deg)
    sb = cone_sin_beta(phi, chord, radius)
    l = np.linalg.norm(rest, axis=1)
    psi = np.mod(np.arctan2(rest[:, 1], rest[:, 0]), 2 * np.pi)
    psi[l < 1e-12] = 0.0
    out = np.column_stack([l * sb * np.cos(psi / sb), l * sb * np.sin(psi / sb),
                           -l * np.sqrt(1 - sb * sb)])
    return out, sb


def strip_scene(chord, shape="cylinder", variant="exact", nx=40, ny=10, frames=10,
                max_iterations=200):
    drag = {"vertex": {"near": [1, 0.125]}, "to": [chord, 0.125, 0.0], "frames": frames}
    if shape:
        drag["shape"] = {"kind": shape, "variant": variant}
    return {"pattern": {"generator": "rectangle", "width": 1, "height": 0.25, "nx": nx,
                        "ny": ny},
            "solver": {"method": "newton", "iterations": 10},
            "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]}, {"drag": drag},
                      {"solve": {"tolerance": 1e-8, "max_iterations": max_iterations}}]}


def sector_scene(angle, chord, shape="cone", variant="exact", n_radial=8, n_angular=24,
                 frames=10, max_iterations=200):
    corner = [float(np.cos(np.radians(angle))), float(np.sin(np.radians(angle)))]
    a, b = np.array([1.0, 0, 0]), np.array(corner + [0.0])
    to = a + chord * (b - a) / np.linalg.norm(b - a)
    drag = {"vertex": {"near": corner}, "to": to.tolist(), "frames": frames}
    if shape:
        drag["shape"] = {"kind": shape, "variant": variant}
    return {"pattern": {"generator": "sector", "radius": 1, "angle": angle,
                        "n_radial": n_radial, "n_angular": n_angular},
            "solver": {"method": "newton", "iterations": 10},
            "steps": [{"grab": [{"near": [1, 0]}, {"near": corner}]}, {"drag": drag},
                      {"solve": {"tolerance": 1e-8, "max_iterations": max_iterations}}]}


def play(raw):
    scene = parse_scene(raw)
    run = run_scene(scene)
    return scene, run, run.sim.positions


def error_to(x, exact):
    return metrics.shape_error(metrics.rigid_align(x, exact), exact, 1.0)["rms_shape_error"]


@pytest.mark.parametrize("chord", [0.0, 0.3, 0.6, 0.9])
def test_strip_rolls_into_the_exact_cylinder(chord):
    scene, run, x = play(strip_scene(chord))
    assert error_to(x, exact_cylinder(scene.pattern.rest, chord)) < RMS_LIMIT
    assert metrics.edge_strain(scene.sheet, x).max() < STRAIN_LIMIT
    a, b = run.sim.control.grabbed
    assert abs(np.linalg.norm(x[a] - x[b]) - chord) < 1e-6
    assert metrics.grab_residual(x, run.sim.control.grabbed, run.sim.control.targets) < 1e-9


@pytest.mark.parametrize("angle", [270.0, 60.0])
@pytest.mark.parametrize("chord", [0.0, 0.3])
def test_sector_closes_into_the_exact_cone(angle, chord):
    scene, run, x = play(sector_scene(angle, chord))
    exact, sin_beta = exact_cone(scene.pattern.rest, angle, chord)
    assert error_to(x, exact) < RMS_LIMIT
    assert metrics.edge_strain(scene.sheet, x).max() < STRAIN_LIMIT
    if chord == 0.0:  # closed: the base radius is S / (pi c) = c phi / (2 pi)
        r = np.radians(angle) / (2 * np.pi)
        assert sin_beta == pytest.approx(r, rel=1e-12)  # the bisection meets the closed form
        rim = np.flatnonzero(np.isclose(np.linalg.norm(scene.pattern.rest, axis=1), 1.0))
        rim = rim[rim != run.sim.control.grabbed[1]]  # B sits on A: count the spot once
        radius = np.linalg.norm(x[rim] - x[rim].mean(0), axis=1)
        assert radius.mean() == pytest.approx(r, rel=5e-3)


@pytest.mark.parametrize("kind, raw_of, exact_of", [
    ("cylinder", lambda shape: strip_scene(0.3, shape, frames=5, max_iterations=10),
     lambda rest: exact_cylinder(rest, 0.3)),
    ("cone", lambda shape: sector_scene(60.0, 0.0, shape, frames=5, max_iterations=10),
     lambda rest: exact_cone(rest, 60.0, 0.0)[0]),
])
def test_without_shaping_the_same_drag_is_far_worse(kind, raw_of, exact_of):
    # measured with these drags: shaped 9.9e-5 (strip) and 2.9e-4 (cone), unshaped
    # 0.16 and 0.10 -- ratios of 1640 and 340; assert a factor 50
    scene, _, shaped = play(raw_of(kind))
    _, _, plain = play(raw_of(None))
    exact = exact_of(scene.pattern.rest)
    e_shaped, e_plain = error_to(shaped, exact), error_to(plain, exact)
    assert e_plain > 50 * e_shaped
    assert e_plain > 0.02
