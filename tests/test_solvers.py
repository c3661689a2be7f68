"""The engine on the strip: frame budget, convergence, constraint points, agreement."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.model import Model
from tests.conftest import ends

TARGET = [0.55, 0.125, 0.35]


def _drag(sheet, method, frames=40, iterations=30, tolerance=1e-4):
    sim = pp.Simulator(sheet, method=method, iterations=iterations, tolerance=tolerance)
    a, b = ends(sheet.pattern)
    sim.grab([a, b])
    worst = []
    sim.drag(b, TARGET, frames, on_frame=lambda f: worst.append(sim.max_strain()))
    return sim, max(worst), (a, b)


def test_newton_drag_keeps_strain_under_1e3_at_30_iterations(strip_sheet):
    sim, worst, _ = _drag(strip_sheet, "newton")
    assert worst < 1e-3
    assert sim.total_iterations <= 40 * 30


def test_solve_reaches_1e6_and_targets_are_held(strip_sheet):
    sim, _, (a, b) = _drag(strip_sheet, "newton")
    sim.solve(tolerance=1e-6, max_iterations=200)
    assert sim.max_strain() < 1e-6
    assert np.linalg.norm(sim.positions[b] - TARGET) < 1e-6
    assert np.linalg.norm(sim.positions[a] - [0, 0.125, 0]) < 1e-6
    # it really bent: the middle of the strip left the plane
    assert sim.positions[:, 2].max() > 0.2


def test_gs_converges_from_a_nearby_state(strip_sheet):
    """gs is a local method: from a perturbed solved state it removes the strain and
    stays at the solution (far from one it is slow: that is the global error)."""
    ref, _, (a, b) = _drag(strip_sheet, "newton")
    ref.solve(1e-9, 200)
    rng = np.random.default_rng(0)
    start = ref.positions + 1e-4 * rng.standard_normal(ref.positions.shape)
    sim = pp.Simulator(strip_sheet, method="gs", bend_stiffness=0.0, positions=start)
    sim.grab([a, b], ref.positions[[a, b]])
    before = sim.max_strain()
    sim.solve(tolerance=1e-6, max_iterations=5000)
    assert before > 2e-3 and sim.max_strain() < before / 50
    assert np.abs(sim.positions - ref.positions).max() < 1e-3


def test_flat_in_plane_push_leaves_the_plane_deterministically(strip_sheet):
    """A purely in-plane push on a perfectly flat sheet: the +z bump breaks the symmetry.
    Without shaping the result is the paper's Fig. 11c crumple, but it is inextensible,
    off the plane, and the same on every run."""
    runs = []
    for _ in range(2):
        sim = pp.Simulator(strip_sheet, method="newton")
        a, b = ends(strip_sheet.pattern)
        sim.grab([a, b])
        sim.drag(b, [0.8, 0.125, 0.0], 10)
        sim.solve(1e-6, 200)
        assert sim.max_strain() < 1e-6
        runs.append(sim.positions.copy())
    assert np.ptp(runs[0][:, 2]) > 0.02
    assert np.array_equal(runs[0], runs[1])


def test_released_sheet_keeps_its_shape_and_stays_finite(strip_sheet):
    sim, _, _ = _drag(strip_sheet, "newton", frames=10)
    sim.release()
    before = sim.positions.copy()
    sim.step()
    assert np.isfinite(sim.positions).all()
    assert np.abs(sim.positions - before).max() < 1e-3


@pytest.mark.parametrize("method", ["gs", "newton"])
def test_unknown_and_known_methods(strip_sheet, method):
    assert pp.Simulator(strip_sheet, method=method).method == method
    with pytest.raises(pp.SceneError, match="unknown solver method 'cg'"):
        pp.Simulator(strip_sheet, method="cg")


def test_auto_picks_newton_on_small_sheets_and_hybrid_on_large_ones():
    from paperpbd.solvers import HybridSolver, make_solver, resolve_method

    small = pp.SheetModel(pp.patterns.rectangle(1.0, 0.25, 40, 10))  # 451 vertices
    large = pp.SheetModel(pp.patterns.rectangle(1.0, 1.0, 40, 40))  # 1681 vertices
    assert small.n_vertices <= HybridSolver.GN_MAX_VERTICES < large.n_vertices
    assert resolve_method("auto", small) == "newton"
    assert resolve_method("auto", large) == "hybrid"
    assert resolve_method("gs", large) == "gs"
    assert make_solver("auto", Model(large)).name == "hybrid"
    assert pp.Simulator(small).method == "newton"  # the Python default is auto too



def test_a_material_with_bending_off_has_no_bend_links():
    """bend_stiffness 0 (a sheet bent by the isometric energy instead): a sheet folded
    90 degrees along a grid line keeps every edge's length, so its energy is zero (to
    rounding) in PD and in Gauss-Newton; the bend links across the fold are shorter than at rest,
    and with k > 0 they count.  (PD weighed bend links at its own PD_BEND_WEIGHT
    whatever k was, so with k = 0 it bent a sheet the material does not bend.)"""
    from paperpbd.solvers.newton import GaussNewtonSolver
    from paperpbd.solvers.pd import ProjectiveDynamics
    from paperpbd.state import Control

    sheet = pp.SheetModel(pp.patterns.rectangle(1.0, 1.0, 6, 6))
    r = sheet.rest
    folded = np.column_stack([np.minimum(r[:, 0], 0.5), r[:, 1],
                              np.maximum(r[:, 0] - 0.5, 0.0)])
    pinned = np.flatnonzero(r[:, 0] < 1e-9)
    control = Control(pinned, folded[pinned].copy(), version=1)
    off, on = Model(sheet, 0.0), Model(sheet, 0.05)
    assert len(off.links) == sheet.n_edges and not off.links.is_bend.any()
    assert on.links.is_bend.sum() > 0
    energies = []
    for model in (off, on):
        pd = ProjectiveDynamics(model)
        pd.refresh(control)
        energies.append((pd.local_step(folded, control).energy,
                         GaussNewtonSolver(model).energy(folded, control)))
    assert max(energies[0]) < 1e-20 and min(energies[1]) > 1e-6, energies
