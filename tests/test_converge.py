"""The default solver converges on irregular, shaped patterns (issue 13): a jittered
Delaunay sector closed into a cone and solved with `auto` reaches its tolerance, as do
fuzzed irregular strips with point grabs."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

import paperpbd as pp
from paperpbd.pattern.pattern import Pattern
from paperpbd.shaping import shape_simulator


def delaunay_sector(n_r=40, angle=90.0, seed=0):
    """A 90-degree unit sector meshed from jittered polar points (1330 vertices at
    n_r = 40): irregular, like a drawn pattern, not a grid."""
    rng = np.random.default_rng(seed)
    pts = [[0.0, 0.0]]
    for i in range(1, n_r + 1):
        r = i / n_r
        m = max(2, int(round(np.radians(angle) * r * n_r)) + 1)
        t = np.linspace(0, np.radians(angle), m)
        jit = np.zeros(m)
        jit[1:-1] = rng.uniform(-0.3, 0.3, m - 2) * (t[1] - t[0])
        rr = np.full(m, r)
        if i < n_r:
            rr += rng.uniform(-0.3, 0.3, m) / n_r
        pts += np.column_stack([rr * np.cos(t + jit), rr * np.sin(t + jit)]).tolist()
    pts = np.array(pts)
    tri = Delaunay(pts).simplices
    keep = np.linalg.norm(pts[tri].mean(1), axis=1) < 1.0
    return Pattern.from_arrays(pts, tri[keep])


def jittered_strip(nx, ny, seed):
    """A 1 x 0.25 strip from a jittered grid, Delaunay-triangulated."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 0.25, ny + 1))
    p = np.column_stack([x.ravel(), y.ravel()])
    inner = (p[:, 0] > 0) & (p[:, 0] < 1) & (p[:, 1] > 0) & (p[:, 1] < 0.25)
    p[inner] += rng.uniform(-0.3, 0.3, (inner.sum(), 2)) * [1 / nx, 0.25 / ny]
    return Pattern.from_arrays(p, Delaunay(p).simplices)


def test_auto_solve_converges_on_a_shaped_delaunay_sector():
    """Above hybrid's Gauss-Newton frame limit (1000 vertices) a solve still converges:
    when PD stalls, the long call hands over to Gauss-Newton (before: PD alone stalled at
    1.2e-3 after 3000 steps)."""
    p = delaunay_sector()
    sheet = pp.SheetModel(p)
    assert sheet.n_vertices > 1000
    a, b = p.nearest_vertex([1, 0])[0], p.nearest_vertex([0, 1])[0]
    sim = pp.Simulator(sheet)  # method auto
    sim.grab([a, b])
    shape_simulator(sim, "cone", a, b, distance=0.0)
    sim.solve(1e-6, 3000)
    assert sim.method == "hybrid" and sim.max_strain() < 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_point_grab_drags_on_fuzzed_irregular_strips_converge(seed):
    """One vertex held at each short end of an irregular strip, one carried up and in:
    every `auto` solve after the drag reaches 1e-6."""
    p = jittered_strip(24 + 4 * seed, 6, seed)
    sheet = pp.SheetModel(p)
    a, b = p.nearest_vertex([0, 0.125])[0], p.nearest_vertex([1, 0.125])[0]
    sim = pp.Simulator(sheet, iterations=30)
    sim.grab([a, b])
    sim.drag(b, [0.6, 0.125, 0.3], frames=10)
    sim.solve(1e-6, 2000)
    assert sim.max_strain() < 1e-6
