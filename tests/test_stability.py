"""Hard cases (issue 6): finite always, inextensible where feasible, recovery after load."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import SolverError
from tests.conftest import ends

#: hybrid is what "auto" picks above 1000 vertices; on these small sheets it runs its
#: Gauss-Newton phase, which its own tests (test_solvers_hybrid.py) cover beside PD
METHODS = ["newton", "gs", "hybrid"]


def _frames_to_recover(sim, limit=1e-3, max_frames=20):
    for frame in range(max_frames + 1):
        if sim.max_strain() < limit:
            return frame
        sim.step()
    return None


@pytest.mark.parametrize("method", METHODS)
def test_single_point_jerked_ten_sheets_away(strip_sheet, method):
    sim = pp.Simulator(strip_sheet, method=method)
    _, b = ends(strip_sheet.pattern)
    sim.grab([b])
    target = np.array([11.0, 0.125, 3.0])
    sim.set_target(b, target)
    sim.step()
    assert np.isfinite(sim.positions).all()
    assert np.linalg.norm(sim.positions[b] - target) < 1e-12
    assert sim.max_strain() < 1e-3  # it followed without stretching


def test_points_pulled_apart_go_taut_and_recover(strip_sheet):
    sim = pp.Simulator(strip_sheet, method="newton")
    a, b = ends(strip_sheet.pattern)
    sim.grab([a, b])
    sim.drag(b, [2.0, 0.125, 0.0], 5)
    assert np.isfinite(sim.positions).all()
    assert sorted(sim.infeasible_grabs().tolist()) == sorted([a, b])
    d = np.linalg.norm(sim.positions[a] - sim.positions[b])
    assert abs(d - 1.0) < 1e-9  # taut: exactly the rest distance apart
    assert sim.max_strain() < 1e-3
    residual = pp.metrics.grab_residual(sim.positions, sim.control.grabbed, sim.control.targets)
    assert abs(residual - 0.5) < 1e-9  # each end is 0.5 short of its target
    sim.drag(b, [0.8, 0.125, 0.2], 5)  # back into reach
    assert sim.infeasible_grabs().size == 0
    assert _frames_to_recover(sim) is not None
    assert np.linalg.norm(sim.positions[b] - [0.8, 0.125, 0.2]) < 1e-12


@pytest.mark.parametrize("method", METHODS)
def test_total_crumple_stays_finite_and_recovers(method):
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 1, 8, 8))
    sim = pp.Simulator(sheet, method=method)
    loop = sheet.boundary_loops[0]
    sim.grab(loop)
    centre = sim.positions[loop].mean(0)
    for v in loop:
        sim.set_target(v, centre)
    sim.step()
    assert np.isfinite(sim.positions).all()
    crushed = sim.max_strain()
    assert crushed > 0.5  # every boundary vertex on one point: edges crushed to nothing
    sim.release()
    if method == "gs":
        # gs is local: it unfolds the crush, then creeps (the error that is left is global);
        # recovered means every edge back within 3 % of its length in 200 frames
        for _ in range(200):
            sim.step()
        assert np.isfinite(sim.positions).all() and sim.max_strain() < 3e-2
    else:
        # global methods: the 1e-3 interactive target within 5 frames (a step each is a
        # Gauss-Newton solve of the whole sheet)
        frames = _frames_to_recover(sim)
        assert np.isfinite(sim.positions).all()
        assert frames is not None and frames <= 5


def test_target_exactly_at_another_grabbed_point(strip_sheet):
    sim = pp.Simulator(strip_sheet, method="newton")
    a, b = ends(strip_sheet.pattern)
    sim.grab([a, b])
    sim.drag(b, sim.positions[a].copy(), 20)
    assert np.isfinite(sim.positions).all()
    assert np.array_equal(sim.positions[a], sim.positions[b])
    assert sim.max_strain() < 1e-2
    sim.release([b])
    assert _frames_to_recover(sim) is not None


def _scaled_run(scale):
    p = pp.patterns.rectangle(1, 0.25, 20, 5)
    sheet = pp.SheetModel(pp.Pattern.from_arrays(p.rest * scale, p.triangles))
    sim = pp.Simulator(sheet, method="newton")
    a, b = ends(p)
    sim.grab([a, b])
    sim.drag(b, np.array([0.6, 0.125, 0.3]) * scale, 10)
    sim.solve(1e-6, 100)
    return sim


def test_scale_power_of_two_is_bitwise_identical():
    ref = _scaled_run(1.0)
    for scale in (2.0 ** -10, 2.0 ** 10):  # ~1e-3 (metres vs millimetres) and ~1e3
        sim = _scaled_run(scale)
        assert np.array_equal(sim.positions / scale, ref.positions)
        assert sim.total_iterations == ref.total_iterations


def test_scale_decimal_gives_the_same_metrics():
    ref = _scaled_run(1.0)
    for scale in (1e-3, 1e3):
        sim = _scaled_run(scale)
        assert sim.max_strain() < 1e-6
        b = ends(pp.patterns.rectangle(1, 0.25, 20, 5))[1]
        assert np.linalg.norm(sim.positions[b] / scale - ref.positions[b]) < 1e-12
        assert np.linalg.norm(sim.positions[b] / scale - [0.6, 0.125, 0.3]) < 1e-12


def _strip_with(rest, tri):
    return pp.SheetModel(pp.Pattern.from_arrays(rest, tri))


def test_slivers_and_tiny_edges_stay_finite_and_solve():
    p = pp.patterns.rectangle(1, 0.25, 20, 5)
    rest = p.rest.copy()
    # squash one column of cells to aspect ratio ~1000 and one to a 1e-9 width
    col = np.isclose(rest[:, 0], 0.5)
    rest[col, 0] = 0.45 + 0.05 / 1000
    tiny = np.isclose(rest[:, 0], 0.75)
    rest[tiny, 0] = 0.7 + 1e-9
    sheet = _strip_with(rest, p.triangles)
    assert sheet.edge_rest_length.min() < 1e-8
    sim = pp.Simulator(sheet, method="newton")
    a, b = ends(p)
    sim.grab([a, b])
    sim.drag(b, [0.7, 0.125, 0.3], 10)
    sim.solve(1e-4, 200)
    assert np.isfinite(sim.positions).all()
    # strain of the ordinary edges; the 1e-9 edges are reported separately
    strain = pp.metrics.edge_strain(sheet, sim.positions)
    normal = sheet.edge_rest_length > 1e-6
    assert strain[normal].max() < 1e-3
    assert np.isfinite(strain).all()


def test_zero_frame_and_long_drags():
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.25, 8, 2))
    a, b = ends(sheet.pattern)
    sim = pp.Simulator(sheet, method="newton")
    sim.grab([a, b])
    sim.set_target(b, [0.7, 0.125, 0.3])  # a 0-frame drag: one jump
    sim.step()
    assert sim.max_strain() < 1e-3
    sim.drag(b, [0.9, 0.125, 0.1], 10_000)
    assert sim.frames == 10_001 and sim.max_strain() < 1e-3


@pytest.mark.parametrize("bend, tolerance", [(0.0, 1e-6), (1e6, 1e-4)])
def test_bend_stiffness_zero_and_huge(strip_sheet, bend, tolerance):
    """Stretch stays far stiffer than bending whatever k is (rho = 1e7 max(1, k)); with a
    huge k the bend energy dominates and solve settles slowly (2.7e-5 after 200 steps)."""
    sim = pp.Simulator(strip_sheet, method="newton", bend_stiffness=bend)
    a, b = ends(strip_sheet.pattern)
    sim.grab([a, b])
    sim.drag(b, [0.55, 0.125, 0.35], 40)
    assert sim.max_strain() < 1e-3
    sim.solve(tolerance, 200)
    assert np.isfinite(sim.positions).all() and sim.max_strain() < tolerance


def test_non_finite_targets_are_refused(strip_sheet):
    sim = pp.Simulator(strip_sheet)
    _, b = ends(strip_sheet.pattern)
    sim.grab([b])
    with pytest.raises(SolverError, match=r"target of vertex \d+ must be 3 finite numbers"):
        sim.set_target(b, [np.nan, 0, 0])


def test_solver_failure_keeps_the_previous_frame(strip_sheet, monkeypatch):
    sim = pp.Simulator(strip_sheet, method="gs")
    _, b = ends(strip_sheet.pattern)
    sim.grab([b])
    before = sim.positions.copy()

    def poison(state, control, iterations, tolerance=0.0):
        state.positions[3] = np.nan
        return 1

    monkeypatch.setattr(sim.solver, "step", poison)
    with pytest.raises(SolverError, match="non-finite positions; the previous frame was kept"):
        sim.step()
    assert np.array_equal(sim.positions, before)


def test_warm_start_spreads_the_one_dragged_point_among_many_held():
    """A hundred held points and one jumped: the jump is spread over the sheet (the
    dragged point is a Shepard source even when sources are capped)."""
    from paperpbd.simulator import SPREAD_SOURCES, follow_grabbed_moves

    sheet = pp.SheetModel(pp.patterns.rectangle(1.0, 0.25, 120, 10))
    dragged = sheet.pattern.nearest_vertex([0.504, 0.0])[0]  # between two FPS picks
    held = np.setdiff1d(np.unique(sheet.boundary_edges), [dragged])
    grabbed = np.r_[held, dragged]
    assert len(grabbed) > SPREAD_SOURCES
    x = sheet.flat_positions()
    targets = x[grabbed].copy()
    targets[-1] += [0.0, 0.0, 0.3]
    y = x.copy()
    follow_grabbed_moves(sheet, y, grabbed, targets)
    near = sheet.pattern.nearest_vertex([0.504, 0.03])[0]
    assert y[near, 2] > 0.05  # its neighbourhood followed the jump
