"""The default solver converges on irregular, shaped patterns (issue 13): a jittered
Delaunay sector closed into a cone and solved with `auto` reaches its tolerance, as do
fuzzed irregular strips with point grabs, and 20 fuzzed sheets with cuts."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

import paperpbd as pp
from paperpbd.constraints.isometric import isometric_bending
from paperpbd.material import PRESETS
from paperpbd.metrics import dihedral_angles
from paperpbd.pattern.generate import slit_rectangle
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


def fuzzed_cut_sheet(seed):
    """A random rectangle (1-2 x 0.3-1, 16-60 cells across) with 0-2 random slits (from
    the bottom edge, or both tips inside), its interior vertices jittered by up to 0.2
    of a cell (slit lips and the outline stay, so no triangle flips): 150-1500
    vertices, irregular, cut like a net.  Returns (pattern, the seed's rng)."""
    rng = np.random.default_rng(seed)
    w, height = rng.uniform(1.0, 2.0), rng.uniform(0.3, 1.0)
    nx = int(rng.integers(16, 60))
    ny = max(4, int(round(nx * height / w * rng.uniform(0.8, 1.25))))
    slits, columns = [], set()
    for _ in range(int(rng.integers(0, 3))):
        x = rng.uniform(0.2, 0.8) * w
        slit = ((x, 0.0, rng.uniform(0.3, 0.7) * height) if rng.random() < 0.5 else
                (x, rng.uniform(0.2, 0.4) * height, rng.uniform(0.6, 0.8) * height))
        column = int(round(x / (w / nx)))
        if column not in columns and 0 < column < nx:
            columns.add(column)
            slits.append(slit)
    p = slit_rectangle(w, height, nx, ny, slits=tuple(slits))
    sheet = pp.SheetModel(p)
    outline = np.zeros(sheet.n_vertices, bool)
    outline[sheet.edges[sheet.edge_triangles[:, 1] < 0].ravel()] = True
    rest = p.rest.copy()
    rest[~outline] += rng.uniform(-0.2, 0.2, (int((~outline).sum()), 2)) * [w / nx, height / ny]
    return Pattern.from_arrays(rest, p.triangles), rng


@pytest.mark.parametrize("seed", range(20))
def test_point_grab_drags_on_fuzzed_cut_sheets_converge(seed):
    """Two random vertices grabbed, one carried 10 frames towards the other (10-50%
    closer) and lifted, Simulator defaults; then `auto`'s solve reaches 1e-6.  Measured
    2026-12-18: all 20 converge (150-1485 vertices, 3 of them through hybrid), 6.9 s for
    the 20, at most 1.8 s (seed 16, 950 vertices, two boundary points pushed together:
    the sheet buckles; on 2026-12-17 it took 212 Gauss-Newton iterations and 15-18 s,
    when seeds 6-19 were marked slow).  And no sheet folds: starting the first frame
    from the Euler arch of the push (Simulator ``buckle``), every sheet ends with its
    largest angle between neighbouring faces at 10-56 degrees (measured 2026-12-22;
    from the tiny bump alone 19-85, four seeds over 80)."""
    sim = fuzzed_drag_and_solve(seed, lambda sheet: {})  # method auto, the bend links
    assert sim.infeasible_grabs().size == 0
    assert sim.max_strain() < 1e-6
    assert np.degrees(np.nanmax(dihedral_angles(sim.sheet, sim.positions))) < 80.0


def fuzzed_drag_and_solve(seed, material):
    """The drag of ``test_point_grab_drags_on_fuzzed_cut_sheets_converge`` on the seed's
    sheet, then ``solve(1e-6, 5000)``; ``material(sheet)`` gives the Simulator's material
    arguments.  Returns the Simulator."""
    p, rng = fuzzed_cut_sheet(seed)
    sheet = pp.SheetModel(p)
    piece = np.flatnonzero(sheet.piece == np.argmax(np.bincount(sheet.piece)))
    a, b = rng.choice(piece, 2, replace=False)
    ra, rb = p.rest[a], p.rest[b]
    closer = rng.uniform(0.5, 0.9)
    to = np.r_[ra + closer * (rb - ra), rng.uniform(0.1, 0.4) * np.linalg.norm(rb - ra)]
    sim = pp.Simulator(sheet, **material(sheet))
    sim.grab([a, b])
    sim.drag(b, to, frames=10)
    sim.solve(1e-6, 5000)
    return sim


def test_the_geodesic_correction_saves_factorisations(monkeypatch):
    """newton corrects a rejected step for the links' second-order stretch before it
    factors again: on the shaped Delaunay sector fewer factorisations reach the same
    tolerance (measured 2026-12-17: 11 against 16; on delaunay_sector above, whose apex
    has no ray fan, 7 and 7)."""
    from bench.shape import cone_problem

    from paperpbd.solvers import cholesky, newton

    counts = []
    real = cholesky.SparseCholesky.factor

    def counted(self, data):
        counts[-1] += 1
        return real(self, data)

    monkeypatch.setattr(cholesky.SparseCholesky, "factor", counted)
    sheet, a, b, _ = cone_problem("1k", "delaunay")  # bench/shape.py's 1271 vertices
    for bound in (newton.CORRECTION_MAX, 0.0):  # 0: no correction is ever small enough
        monkeypatch.setattr(newton, "CORRECTION_MAX", bound)
        counts.append(0)
        sim = pp.Simulator(sheet, method="newton")
        sim.grab([a, b])
        shape_simulator(sim, "cone", a, b, distance=0.0)
        sim.solve(1e-6, 200)
        assert sim.max_strain() < 1e-6
    assert counts[0] < counts[1], counts


def test_a_solves_tail_picks_by_strain(monkeypatch):
    """Within TAIL_NEAR of its tolerance a solve keeps an accepted step's geodesic
    correction, and the hard sweeps after a step, only where they lower the strain:
    the buckled square of the paper's Fig. 11 (assets/scenes/fig11_compress.json,
    newton) ends its solve, after frames to 1e-4, in fewer iterations than with the
    tail off (measured 2026-12-25: 1 against 15; the shaped 98k cone of bench/shape.py
    13 against 20)."""
    from pathlib import Path

    from paperpbd.scene import load_scene, run_scene
    from paperpbd.solvers import newton

    scene = load_scene(Path(__file__).resolve().parents[1] / "assets/scenes/fig11_compress.json")
    runs = []
    for near in (newton.TAIL_NEAR, 0.0):  # 0: no residual is in the tail
        monkeypatch.setattr(newton, "TAIL_NEAR", near)
        solve = run_scene(scene).solves[-1]
        assert solve["converged"], solve
        runs.append(solve["iterations"])
    assert 2 * runs[0] <= runs[1], runs


@pytest.mark.parametrize("residuals, reached, chunks", [
    # measured on the 10k square's solve to 1e-5: the sweeps slow to 0.93 a chunk
    ([2.70e-4, 1.83e-4, 1.71e-4, 1.66e-4, 1.63e-4], False, 2),
    # the 10k shaped cone's solve to 1e-6: slower each chunk, but each time enough
    ([8.47e-6, 3.66e-6, 2.61e-6, 2.04e-6, 1.65e-6, 1.36e-6, 1.14e-6, 9.76e-7], True, 7),
])
def test_finishing_sweeps_stop_once_their_rate_cannot_reach_the_tolerance(
        monkeypatch, residuals, reached, chunks):
    """Gauss-Newton's finishing sweeps (FINISH_SWEEPS, in FINISH_CHUNK chunks) are kept
    only if they reach the tolerance; they stop once the chunks left, at the last
    chunk's ratio, cannot (the ratios only grow), and give the positions back."""
    from paperpbd.solvers import newton

    tolerance = 1e-5 if residuals[0] > 1e-5 else 1e-6
    from paperpbd.model import Model

    solver = newton.GaussNewtonSolver(Model(pp.SheetModel(pp.patterns.rectangle(1, 1, 4, 4))))
    x = np.zeros((solver.sheet.n_vertices, 3))
    seq = iter(residuals)
    monkeypatch.setattr(newton, "residual", lambda *a: next(seq))
    ran = []

    def sweep(_self, y, sweeps):
        ran.append(sweeps)
        y += 1.0  # the sweeps move the sheet

    monkeypatch.setattr(newton.GaussNewtonSolver, "_polish", sweep)
    solver._finish(x, None, tolerance)
    assert len(ran) == chunks and set(ran) == {newton.FINISH_CHUNK}
    assert (x == chunks).all() if reached else (x == 0).all()  # kept, or given back


def test_a_solve_that_cannot_reach_its_tolerance_stops_soon():
    """A jittered Delaunay square of 1089 vertices pushed together by 20% (bench's
    relax-irregular case at 1k) has no isometric arch: its triangles have no straight
    lines of edges to bend along, so the strain only crawls down (a fraction of a
    percent per Gauss-Newton step).  The solve stops at that floor after a few hundred
    iterations (measured: 482, 1.9 s, strain 2.3e-4), not at its cap (it ran 9600
    Gauss-Newton steps, 95 s, while the hybrid solver's chunks of GN_CHUNK steps each
    started the count of steps without progress afresh)."""
    from bench import cases

    p = cases.relax("1k", irregular=True)
    sim = pp.Simulator(p.sheet, bend_stiffness=p.bend_stiffness, positions=p.start)
    sim.grab(p.grabbed)
    assert p.sheet.n_vertices > sim.solver.GN_MAX_VERTICES  # auto: hybrid, in chunks
    done = sim.solve(1e-6, 5000)
    assert done < 1500
    assert 1e-6 < sim.max_strain() < 1e-3  # converged as far as it goes, not to 1e-6


@pytest.mark.parametrize("seed", range(20))
def test_point_grab_drags_of_paper_with_isometric_bending_converge(seed):
    """The same 20 fuzzed drags of the sheet bent by 80 g/m2 paper's isometric energy
    (the sheet 20 cm across) instead of the bend links, then `auto`'s solve to 1e-6.
    Measured 2026-12-18: all 20 converge, at most 103 solve iterations, 8.9 s for the
    20 (at most 2.2 s, seed 16)."""
    def paper(sheet):
        weight = PRESETS["paper-80"].isometric_stiffness(0.2, sheet)
        return {"bend_stiffness": 0.0, "constraints": (isometric_bending(sheet, weight),)}

    sim = fuzzed_drag_and_solve(seed, paper)
    assert sim.infeasible_grabs().size == 0
    assert sim.max_strain() < 1e-6


@pytest.mark.slow
def test_a_25k_vertex_pattern_file_solves_to_its_tolerance():
    """Above the 20k vertices of a frame's Gauss-Newton a solve still converges
    (hybrid.GN_SOLVE_MAX_VERTICES): the bundled 200 x 50 mm strip SVG meshed at 0.85 mm
    (25,040 vertices), both short ends' middles grabbed, one carried up and in over 20
    frames, then `solve(1e-6)`, every setting the default.  Measured 2026-12-24: 22 s,
    converged in 50 iterations; before, 71 s and the iteration cap at 1.3e-4."""
    from pathlib import Path

    from paperpbd.scene import parse_scene, run_scene

    svg = Path(__file__).resolve().parents[1] / "assets" / "patterns" / "paper_strip.svg"
    raw = {"pattern": {"file": str(svg), "spacing": 0.85},
           "steps": [{"grab": [{"near": [0, 25]}, {"near": [200, 25]}]},
                     {"drag": {"vertex": {"near": [200, 25]}, "to": [120, 25, 60],
                               "frames": 20}},
                     {"solve": {"tolerance": 1e-6}}]}
    run = run_scene(parse_scene(raw, source="<test>", scene_dir=svg.parent))
    assert run.sim.sheet.n_vertices > 20000
    assert run.solves[-1]["converged"], run.solves[-1]
    assert run.sim.max_strain() < 1e-6
