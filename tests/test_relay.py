"""A solve that stops on a crumpled patch lays it again smooth and goes on
(solvers/relay.py, Simulator._relay_stalls)."""

from pathlib import Path

import numpy as np

import paperpbd as pp
import paperpbd.simulator as simulator
from paperpbd.pattern.generate import rectangle
from paperpbd.pattern.pattern import Pattern
from paperpbd.sheet import SheetModel
from paperpbd.solvers.relay import MAX_PIECE_FRACTION, relay_patch, strained_patch

KNOT = Path(__file__).parent / "data" / "knot_blob5k.npz"


def knotted_blob() -> pp.Simulator:
    """The state a user-like session left before its solve: bench/sessions.py's blob
    (Triangle, 5019 vertices), seed 1's regrab, its frames run with the PD bend weight
    quartered after 100 stalled steps (an experiment, not the code): a knot of folds
    next to the grab at (-0.17, 0.91), 30 edges over 1e-3."""
    d = np.load(KNOT)
    sim = pp.Simulator(SheetModel(Pattern.from_arrays(d["rest"], d["triangles"])))
    sim.grab([int(v) for v in d["grabbed"]])
    for v, t in zip(d["grabbed"], d["targets"], strict=True):
        sim.set_target(int(v), t)
    sim.state.positions[:] = d["positions"]
    return sim


def test_a_solve_stuck_on_a_knot_next_to_a_grab_lays_it_again_and_converges(monkeypatch):
    sim = knotted_blob()
    assert sim.infeasible_grabs().size == 0  # no taut sheet: the knot is what holds it
    monkeypatch.setattr(simulator, "RELAY_TRIES", 0)
    stuck = sim.solve(1e-6)
    assert stuck < 1000 and sim.max_strain() > 1e-3  # Gauss-Newton flat: its stall
    assert sim.relaid == 0

    sim = knotted_blob()
    monkeypatch.setattr(simulator, "RELAY_TRIES", 3)
    done = sim.solve(1e-6)
    assert sim.max_strain() < 1e-6
    assert done < stuck + 200
    assert 0 < sim.relaid < 0.05 * sim.sheet.n_vertices  # a patch, not the sheet
    held = sim.positions[sim.control.grabbed]
    assert np.allclose(held, sim.control.targets, atol=1e-12)


def test_relay_lays_a_displaced_vertex_back_and_leaves_the_rest():
    sheet = SheetModel(rectangle(1.0, 1.0, 20, 20))
    rest = sheet.flat_positions()
    x = rest.copy()
    v = int(np.argmin(np.linalg.norm(rest[:, :2] - 0.5, axis=1)))
    x[v] += [0.02, -0.01, 0.05]
    held = np.zeros(sheet.n_vertices, bool)
    held[0] = True
    before = x.copy()
    moved = relay_patch(sheet, x, held)
    patch = strained_patch(sheet, before, held)
    assert moved == patch.sum() > 1 and patch[v]
    assert np.array_equal(x[~patch], before[~patch])
    # the mean of its neighbours on this grid is where each vertex was drawn
    assert np.allclose(x, rest, atol=1e-12)


def test_relay_leaves_held_vertices_and_a_sheet_strained_all_over():
    sheet = SheetModel(rectangle(1.0, 1.0, 20, 20))
    x = sheet.flat_positions()
    v = int(np.argmin(np.linalg.norm(x[:, :2] - 0.5, axis=1)))
    x[v, 2] += 0.05
    held = np.zeros(sheet.n_vertices, bool)
    held[v] = True
    assert not strained_patch(sheet, x, held)[v]
    stretched = 1.01 * sheet.flat_positions()  # every edge 1% long
    patch = strained_patch(sheet, stretched, np.zeros(sheet.n_vertices, bool))
    assert patch.sum() == 0 < MAX_PIECE_FRACTION
    assert relay_patch(sheet, stretched.copy(), np.zeros(sheet.n_vertices, bool)) == 0


def test_a_frame_whose_gauss_newton_crawls_through_a_knot_lays_it_again(monkeypatch):
    """A frame (the Simulator's defaults: at most 1000 steps to 1e-3) from the knotted
    state: PD stalls, whole-sheet Gauss-Newton takes over, and after FRAME_RELAY_STEPS
    of its steps the patch is laid again.  Without that (measured) the frame ran out its
    1000 steps, 560 of them Gauss-Newton, in 28 s and ended at 2.3e-3; with it, 39
    Gauss-Newton steps, 2.2 s, 6.0e-4."""
    import paperpbd.solvers.hybrid as hybrid

    laid = []
    monkeypatch.setattr(hybrid, "relay_patch",
                        lambda *a: laid.append(relay_patch(*a)) or laid[-1])
    sim = knotted_blob()
    done = sim.step()
    assert sim.max_strain() < 1e-3 and done < 1000
    assert len(laid) == 1 and 0 < laid[0] < 0.05 * sim.sheet.n_vertices
    assert sim.solver.frames_relaid == 1  # what a scene's metrics report
    assert sim.solver.gn_steps < 200
