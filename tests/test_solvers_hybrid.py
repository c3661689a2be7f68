"""The hybrid solver (PD on a prefactored Laplacian, then Gauss-Newton) against the
newton reference and exact answers on small cases."""

import numpy as np
import pytest

from paperpbd.constraints.links import accumulate_projections, max_strain
from paperpbd.metrics import edge_strain, grab_residual
from paperpbd.model import Model
from paperpbd.pattern.generate import rectangle
from paperpbd.sheet import SheetModel
from paperpbd.simulator import Simulator
from paperpbd.solvers import METHODS, kernels, make_solver
from paperpbd.solvers.hybrid import HybridSolver
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.state import Control, State

_versions = iter(range(1, 1 << 30))


def grab(solver, pinned):
    """Give the solver a new grab set (a Control of its own, as the Simulator would)."""
    pinned = np.asarray(pinned, np.int64)
    solver.test_control = Control(pinned, np.zeros((len(pinned), 3)), version=next(_versions))


def iterate(solver, x, iterations, tolerance=0.0):
    return solver.step(State(x), solver.test_control, iterations, tolerance)


def predict(solver, x, held):
    return solver.predict(State(x), solver.test_control, held)


def pd_step(solver, x):
    solver.pd.refresh(solver.test_control)
    solver.pd.pd_step(x, solver.test_control)


def pd_energy(solver, x):
    solver.pd.refresh(solver.test_control)
    return solver.pd.local_step(x, solver.test_control).energy


def relax_problem(n=8, span=0.8):
    sheet = SheetModel(rectangle(1.0, 1.0, n, n))
    r = sheet.rest
    x = np.column_stack([span * r[:, 0], r[:, 1], 0.01 * np.sin(np.pi * r[:, 0])])
    pinned = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9))
    return sheet, x, pinned


def test_registered():
    assert METHODS["hybrid"] is HybridSolver
    assert isinstance(make_solver("hybrid", Model(SheetModel(rectangle(1, 1, 2, 2)))), HybridSolver)


def test_accumulate_projections_matches_numpy():
    rng = np.random.default_rng(3)
    sheet = SheetModel(rectangle(1.0, 0.5, 4, 2))
    x = sheet.flat_positions() + 0.05 * rng.standard_normal((sheet.n_vertices, 3))
    links, rest, is_bend = sheet.links, sheet.link_rest_length, sheet.link_is_bend
    weight = np.where(is_bend, 0.3, 1.0)
    row = np.arange(sheet.n_vertices)
    row[[0, 5]] = -1
    free = row >= 0
    row[free] = np.arange(int(free.sum()))
    got = np.zeros((int(free.sum()), 3))
    _, strain = accumulate_projections(x, links, rest, is_bend, weight, row, got)
    assert strain == pytest.approx(max_strain(x, sheet.edges, sheet.edge_rest_length),
                                   rel=1e-12)
    d = x[links[:, 0]] - x[links[:, 1]]
    length = np.linalg.norm(d, axis=1)
    s = rest / length
    # the force p - d (bend links: zero unless compressed)
    s = (np.where(is_bend, np.maximum(s, 1.0), s) - 1.0) * weight
    p = d * s[:, None]
    full = np.zeros((sheet.n_vertices, 3))
    np.add.at(full, links[:, 0], p)
    np.add.at(full, links[:, 1], -p)
    np.testing.assert_allclose(got, full[free], rtol=1e-12, atol=1e-14)


def test_pd_step_fixes_an_isometry():
    """A rigidly moved sheet is a fixed point of the PD step (all projections exact)."""
    sheet = SheetModel(rectangle(1.0, 0.5, 6, 3))
    c, s = np.cos(0.4), np.sin(0.4)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    x = sheet.flat_positions() @ rot.T + [0.1, 0.2, 0.3]
    solver = HybridSolver(Model(sheet))
    grab(solver, np.array([0, 7]))
    y = x.copy()
    pd_step(solver, y)
    np.testing.assert_allclose(y, x, atol=1e-12)


def _energy_gradient(sheet, x, weight, pinned):
    """(F,) norms of the energy gradient at the free vertices, written out here:
    E = sum 0.5 w_k c_k^2 over stretch links and compressed bend links, c_k = |d_k| - L_k,
    so dE/dx_i = sum_k w_k c_k d_k / |d_k| (+ at the link's first vertex, - at its second)."""
    links, rest, is_bend = sheet.links, sheet.link_rest_length, sheet.link_is_bend
    d = x[links[:, 0]] - x[links[:, 1]]
    length = np.linalg.norm(d, axis=1)
    c = length - rest
    active = ~is_bend | (c < 0)
    f = (weight * c * active)[:, None] * d / length[:, None]
    g = np.zeros_like(x)
    np.add.at(g, links[:, 0], f)
    np.add.at(g, links[:, 1], -f)
    free = np.ones(len(x), bool)
    free[pinned] = False
    return np.linalg.norm(g[free], axis=1)


def test_relax_reaches_a_newton_fixed_point():
    """The buckling case: hybrid ends where newton's energy is stationary (its gradient,
    computed here, has all but vanished) and a newton step from there goes nowhere."""
    sheet, x0, pinned = relax_problem(6)
    x = x0.copy()
    hybrid = HybridSolver(Model(sheet))
    grab(hybrid, pinned)
    hybrid.begin_frame()
    iterate(hybrid, x, 300)
    assert hybrid.pd_steps > 0 and hybrid.gn_steps > 0
    assert edge_strain(sheet, x).max() < 1e-6
    # an arch of arc length 1 over span 0.8, bulging to +z like the start
    assert x[:, 2].max() > 0.2
    np.testing.assert_array_equal(x[pinned], x0[pinned])
    newton = GaussNewtonSolver(Model(sheet))
    grab(newton, pinned)
    g0 = _energy_gradient(sheet, x0, newton.link_weight, pinned).max()
    g = _energy_gradient(sheet, x, newton.link_weight, pinned).max()
    # stationary: the largest force on a free vertex 1e-5 of the start's (1e-2 after 50
    # steps, 2e-3 after 100: the bound needs convergence, not progress)
    assert g < 1e-5 * g0
    step = x.copy()
    iterate(newton, step, 1)
    # newton's own step from there: under 1e-5 of the sheet size (a step from a state
    # half-way, 100 steps in, moves 5e-3) and the energy lower by under 0.1 % (50 % then)
    assert np.abs(step - x).max() < 1e-5 * sheet.size
    assert newton.energy(step) > (1 - 1e-3) * newton.energy(x)


@pytest.mark.slow
def test_newton_relaxes_the_buckling_case_and_hybrid_ends_as_low():
    """The compressed square buckles.  With an identity damping newton's LM stalled on it
    (strain 1.6e-4 after 20 iterations, 6e-6 and energy 3.7e-4 after 400, where hybrid
    reached 9.7e-6); with the Laplacian metric (newton.DAMPING_METRIC) 20 iterations
    reach 1.1e-7.  After 400 iterations hybrid's energy is within 1.5 times newton's
    (measured 9.6e-6 and 8.4e-6)."""
    sheet, x0, pinned = relax_problem()
    x = x0.copy()
    hybrid = HybridSolver(Model(sheet))
    grab(hybrid, pinned)
    hybrid.begin_frame()
    iterate(hybrid, x, 400)
    alone = x0.copy()
    newton = GaussNewtonSolver(Model(sheet))
    grab(newton, pinned)
    iterate(newton, alone, 20)
    assert edge_strain(sheet, alone).max() < 1e-6
    iterate(newton, alone, 380)
    assert hybrid.energy(x) <= 1.5 * newton.energy(alone)


def test_drag_matches_newton():
    """Same drag, both to strain 1e-4 every frame, then both solved to 1e-6.  Frames stop
    at the tolerance, not at the energy minimum, and the energy at a frame's end is
    mostly its stretch residual (newton's 8.8e-5 at strain 3.4e-5, hybrid's 1.9e-3 at
    9.7e-5), so the solved states are compared: the strip buckles, and the two settle
    into different buckles, hybrid's energy within a factor 10 of newton's (measured
    1.3e-4 and 2.0e-5; before newton's Laplacian damping its frames stopped stretched,
    130 iterations at the last, and its solve at 3.2e-6 and 1.4e-3, 17 times
    hybrid's).  Two corners are held at each end so that the strip cannot turn about
    the line between them."""
    sheet = SheetModel(rectangle(1.0, 0.25, 12, 3))
    near = sheet.pattern.nearest_vertex
    held = [near([0, 0])[0], near([0, 0.25])[0]]
    ends = [near([1, 0])[0], near([1, 0.25])[0]]
    out = {}
    for method in ("newton", "hybrid"):
        sim = Simulator(sheet, method=method, iterations=400, tolerance=1e-4)
        sim.grab(held + ends)
        for f in range(1, 6):
            for v in ends:
                start = sheet.flat_positions()[v]
                sim.set_target(v, start + (np.array([0.6, start[1], 0.3]) - start) * f / 5)
            sim.step()
        assert sim.max_strain() < 1e-4, method
        assert grab_residual(sim.positions, sim.control.grabbed, sim.control.targets) == 0.0
        assert sim.solve(1e-6, 2000) < 2000 and sim.max_strain() < 1e-6, method
        out[method] = sim.solver.energy(sim.positions)
    assert out["hybrid"] <= 10.0 * out["newton"]


def test_tolerance_stops_early():
    sheet, x0, pinned = relax_problem()
    solver = HybridSolver(Model(sheet))
    grab(solver, pinned)
    solver.begin_frame()
    n = iterate(solver, x0, 1000, tolerance=1e-4)
    assert n < 1000
    assert edge_strain(sheet, x0).max() < 1e-4


def test_small_sheet_tracks_a_drag_like_newton():
    """The strip scene's drag (451 vertices, 30 iterations a frame): every frame ends
    near the tolerance, as with newton (PD first used to spend the budget: 4e-2)."""
    sheet = SheetModel(rectangle(1.0, 0.25, 40, 10))
    a = sheet.pattern.nearest_vertex([0, 0.125])[0]
    b = sheet.pattern.nearest_vertex([1, 0.125])[0]
    sim = Simulator(sheet, method="hybrid", iterations=30, tolerance=1e-4)
    sim.grab([a, b])
    worst = []
    sim.drag(b, [0.55, 0.125, 0.35], frames=40, on_frame=lambda f: worst.append(sim.max_strain()))
    assert len(worst) == 40
    assert max(worst) < 2e-4
    assert grab_residual(sim.positions, sim.control.grabbed, sim.control.targets) == 0.0


@pytest.mark.parametrize("m", [3, kernels.UNROLLED_DEPTH])
def test_anderson_mix_matches_least_squares(rng, m):
    """The numba mixing against the textbook formula: with secant pairs from the
    iterates of a linear map, gamma = lstsq in the metric of a symmetric positive
    definite M (h = M f the force) and x+ = g - dG gamma; at depth 3 (the loops) and
    at the unrolled depth, its history filling and then wrapping round its ring (PD's
    default depth is the unrolled one)."""
    from paperpbd.solvers.pd import ANDERSON_DEPTH

    assert ANDERSON_DEPTH == kernels.UNROLLED_DEPTH
    n = 12
    a = 0.3 * rng.standard_normal((n, n))
    b = rng.standard_normal(n)
    q = rng.standard_normal((n, n))
    metric = q @ q.T + 0.5 * np.eye(n)
    root = np.linalg.cholesky(metric).T  # |v|_M = |root v|
    xs = [rng.standard_normal(n)]
    last = np.zeros((3, n))
    d_g, d_f, gram = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, m))
    state = np.zeros(3, np.int64)
    gs, fs = [], []
    for _ in range(m + 4):
        x = xs[-1]
        g = a @ x + b
        cand = np.zeros(n)
        mixed = kernels.anderson_mix(x, g, metric @ (g - x), last, d_g, d_f, gram, state, cand)
        gs.append(g)
        fs.append(g - x)
        assert mixed == (len(gs) > 1)
        if mixed:
            k = min(len(gs) - 1, m)
            dg = np.column_stack([gs[i + 1] - gs[i] for i in range(len(gs) - 1 - k, len(gs) - 1)])
            df = np.column_stack([fs[i + 1] - fs[i] for i in range(len(fs) - 1 - k, len(fs) - 1)])
            gamma = np.linalg.lstsq(root @ df, root @ fs[-1], rcond=None)[0]
            # (normal equations against QR: M's metric squares their condition)
            np.testing.assert_allclose(cand, g - dg @ gamma, rtol=1e-6, atol=1e-8)
            # not the Euclidean least squares
            euclid = np.linalg.lstsq(df, fs[-1], rcond=None)[0]
            assert not np.allclose(gamma, euclid, rtol=1e-3)
            xs.append(cand)
        else:
            xs.append(g)
    # and it does better than the plain iteration from the same start
    y = xs[0]
    for _ in range(len(fs) - 1):
        y = a @ y + b
    assert np.linalg.norm(fs[-1]) < 0.5 * np.linalg.norm(a @ y + b - y)


def test_pd_steps_never_raise_the_pd_energy():
    """The stretch-only global matrix with bend links on the right-hand side is a
    preconditioned gradient step: the PD energy must not rise, step after step."""
    sheet, x0, pinned = relax_problem(10)
    solver = HybridSolver(Model(sheet))
    grab(solver, pinned)
    x = x0.copy()
    energies = [pd_energy(solver, x)]
    for _ in range(30):
        pd_step(solver, x)
        energies.append(pd_energy(solver, x))
    assert all(b <= a * (1 + 1e-12) for a, b in zip(energies, energies[1:], strict=False))
    assert energies[-1] < 0.1 * energies[0]


def _turned(sheet, angle):
    c, s = np.cos(angle), np.sin(angle)
    return sheet.flat_positions() @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T


def test_predict_continues_a_steady_turn_exactly():
    """A flat sheet turning in its own plane by 0.1 rad a frame: every link turned by
    the same rotation, so the prediction of the third frame is that turn again."""
    sheet = SheetModel(rectangle(1.0, 0.5, 6, 3))
    g = np.array([0, 7])
    solver = HybridSolver(Model(sheet))
    grab(solver, g)
    x = _turned(sheet, 0.0)
    assert not predict(solver, x, _turned(sheet, 0.1)[g])  # no history yet
    x[:] = _turned(sheet, 0.1)
    solver.begin_frame()
    iterate(solver, x, 1)
    assert predict(solver, x, _turned(sheet, 0.2)[g])
    # exact but for the global step's proximal pull towards the last frame (weight 1e-8
    # of the mean degree; the turn moves vertices by up to 0.1)
    np.testing.assert_allclose(x, _turned(sheet, 0.2), atol=1e-6)


def test_predict_declines_when_it_cannot_know_the_motion():
    sheet = SheetModel(rectangle(1.0, 0.5, 6, 3))
    g = np.array([0, 7])
    solver = HybridSolver(Model(sheet))
    grab(solver, g)

    def two_frames(a, b):
        x = _turned(sheet, a)
        predict(solver, x, _turned(sheet, b)[g])
        x[:] = _turned(sheet, b)
        solver.begin_frame()
        iterate(solver, x, 1)
        return x

    x = two_frames(0.0, 0.1)
    held = x[g].copy()
    assert not predict(solver, x, held)  # no grabbed move: a solve, not a drag frame
    x = two_frames(0.0, 0.1)
    assert not predict(solver, x, _turned(sheet, 0.0)[g])  # the drag reversed
    x = two_frames(0.0, 0.1)
    x[3] += 0.01  # something moved the sheet after the solver (a shaping step)
    assert not predict(solver, x, _turned(sheet, 0.2)[g])
    x = two_frames(0.0, 0.1)
    grab(solver, g)  # a new grab set
    assert not predict(solver, x, _turned(sheet, 0.2)[g])


def test_predict_beats_the_generic_warm_start_on_a_drag():
    """The benchmark's drag on its smallest strip: after a few PD-solved frames the
    prediction starts each frame at a lower max strain than follow_grabbed_moves."""
    from bench.cases import drag

    from paperpbd.simulator import follow_grabbed_moves

    p = drag("warmup")
    solver = HybridSolver(Model(p.sheet, p.bend_stiffness))
    grab(solver, p.grabbed)
    x = p.start.copy()
    e, r = p.sheet.edges, p.sheet.edge_rest_length
    better = []
    for f in range(1, 16):
        held = p.targets(f)
        y = x.copy()
        follow_grabbed_moves(p.sheet, y, p.grabbed, held)
        y[p.grabbed] = held
        if predict(solver, x, held):
            better.append(max_strain(x, e, r) < max_strain(y, e, r))
        else:
            x[:] = y
        solver.begin_frame()
        iterate(solver, x, 30)
    assert len(better) >= 10 and all(better)


def test_pd_on_a_sheet_with_no_grab_stays_put_and_relaxes(monkeypatch):
    """No grabbed vertex: the Laplacian alone is singular (the sheet may translate);
    the proximal term keeps the step regular and the sheet where it was."""
    monkeypatch.setattr(HybridSolver, "GN_MAX_VERTICES", 0)
    sheet = SheetModel(rectangle(1.0, 0.5, 12, 6))
    rng = np.random.default_rng(7)
    x = sheet.flat_positions() + 0.01 * rng.standard_normal((sheet.n_vertices, 3))
    solver = HybridSolver(Model(sheet))
    grab(solver, np.zeros(0, np.int64))
    before = max_strain(x, sheet.edges, sheet.edge_rest_length)
    centre = x.mean(0)
    solver.begin_frame()
    iterate(solver, x, 200)
    assert np.isfinite(x).all()
    assert max_strain(x, sheet.edges, sheet.edge_rest_length) < 0.1 * before
    assert np.abs(x.mean(0) - centre).max() < 1e-3


def _compressed_square_in_a_solve():
    """A 1225-vertex square (above GN_MAX_VERTICES) pushed together by 20%, its x-edges
    held, in a solve (Gauss-Newton allowed on the whole sheet): (solver, positions)."""
    sheet = SheetModel(rectangle(1.0, 1.0, 34, 34))
    solver = HybridSolver(Model(sheet))
    assert sheet.n_vertices > solver.GN_MAX_VERTICES
    r = sheet.rest
    x = np.column_stack([0.8 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0])])
    edges = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9))
    solver.test_control = Control(edges, x[edges].copy(), version=next(_versions))
    solver.refresh(solver.test_control)
    solver.pd.refresh(solver.test_control)
    solver._long_call = True
    return solver, x


@pytest.mark.parametrize("pd_rate, hands_back", [(np.inf, True), (0.0, False)])
def test_whole_sheet_gauss_newton_gives_the_frame_back_when_pd_was_faster(pd_rate, hands_back):
    """Above GN_MAX_VERTICES, whole-sheet Gauss-Newton after a PD phase runs GN_CHUNK
    steps at a time and hands the frame back to PD once its progress per second is
    below PD's (pd_rate): never faster than an infinite rate, always than 0."""
    from paperpbd.solvers.hybrid import GN_CHUNK, GN_CHUNKS_JUDGED, FramePhase

    solver, x = _compressed_square_in_a_solve()
    solver.frame = FramePhase(pd=False, started=True, pd_rate=pd_rate, window=(0.0, 1.0))
    done = solver._gn_phase(State(x), solver.test_control, 12, 0.0)
    assert done == 12  # the whole budget, spent by one method or the other
    assert solver.frame.pd_only is hands_back
    assert solver.gn_steps == (GN_CHUNKS_JUDGED * GN_CHUNK if hands_back else 12)
    assert np.isfinite(x).all()


@pytest.mark.parametrize("share, keeps", [(0.5, True), (2.0, False), (np.inf, False)])
def test_a_slowing_pd_keeps_a_solve_it_finishes_for_less_than_gauss_newtons_work(
        share, keeps):
    """A PD phase that slows (STALL_RATIO) keeps a call with a tolerance while its rate
    reaches the tolerance for less work than GN_WORTH whole-sheet factorisations,
    priced from PD's factor before Gauss-Newton's own analysis; with patches (the
    isometric energy) the rule is the old one.  ``share``: PD's work left to the
    tolerance over GN_WORTH factorisations' (inf: a rate of 0)."""
    from paperpbd.solvers.hybrid import GN_WORTH, FramePhase

    solver, x = _compressed_square_in_a_solve()
    work = solver._factorisation_work()
    assert solver.gn.pattern is None and work > 0
    best, tolerance = 1.05e-3, 1e-3
    rate = np.log(best / tolerance) / (share * GN_WORTH * work)
    f = FramePhase(pd=True, started=True, pd_rate=rate, pd_best=best)
    assert solver._pd_cheaper_than_gn(f, tolerance) is keeps
    assert not solver._pd_cheaper_than_gn(f, 0.0)  # no tolerance: no estimate
    solver.patches = True
    assert not solver._pd_cheaper_than_gn(f, tolerance)


def test_pds_turn_after_a_hand_back_is_judged_by_its_own_progress():
    """Gauss-Newton hands the frame back to PD when PD was faster; PD's rate is then
    measured over its own turn, from where Gauss-Newton left the sheet.  (Judged by its
    first window's rate for ever -- a turn that starts between two stall checks was
    never measured -- PD kept a 10k relax for turns of up to 5120 steps that did not
    lower the strain, and a solve to 1e-6 took 77 s instead of 20 s.)"""
    from paperpbd.solvers.hybrid import FramePhase

    solver, x = _compressed_square_in_a_solve()
    solver.switch_strain = 1.0  # PD's turns end at their length, as below 1e-4 they do
    # the first PD phase handed over 5 steps after a stall check, at an infinite rate:
    # Gauss-Newton hands the frame back after its judged chunks
    solver.frame = FramePhase(pd=False, started=True, pd_count=5, pd_rate=np.inf,
                              window=(0.0, 1.0))
    solver._gn_phase(State(x), solver.test_control, 300, 0.0)
    assert solver.frame.handbacks >= 1
    assert solver.frame.pd_count > 5 + 20  # PD had a turn longer than a window...
    assert 0.0 <= solver.frame.pd_rate < np.inf  # ... and its rate is that turn's


def _creased_card(spacing=10.0):
    """The gallery's pop-up card (flat faces: a crease on nearly every edge), its left
    edge held, every crease's target its full drawn angle: a simulator and control."""
    import json
    from pathlib import Path

    from paperpbd.scene import parse_scene

    gallery = Path(__file__).resolve().parents[1] / "assets" / "gallery"
    raw = json.loads((gallery / "popup_card_fold.json").read_text())
    raw["pattern"]["spacing"] = spacing
    raw["steps"] = raw["steps"][:1]  # the grab
    scene = parse_scene(raw, "card", gallery)
    sim = scene.simulator()
    for step in scene.steps:
        from paperpbd.scene import STEP_KINDS
        STEP_KINDS[step[0]].run(step[1], sim, None)
    kind = sim.model.row("crease")
    sim.set_row_target("crease", kind.target.copy())
    return sim


def test_pd_steps_never_raise_the_energy_on_a_creased_card(monkeypatch):
    """Creases enter PD as gradient terms; where they sit on most edges the plain step
    overshoots (M does not dominate their Hessian) and is halved until the PD energy
    does not rise.  Checked at weight cap 1, where a fine card blew up before the
    creases' Gram went into M."""
    from paperpbd.solvers import pd as pd_module
    from paperpbd.solvers.pd import ProjectiveDynamics

    monkeypatch.setattr(pd_module, "GRADIENT_ROW_WEIGHT", 1.0)
    sim = _creased_card()
    pd = ProjectiveDynamics(sim.model)
    control = sim.control
    pd.refresh(control)
    x = sim.positions.copy()
    energies = []
    for _ in range(60):
        pd.anderson_step(x, control)
        energies.append(pd.local.energy)
    assert all(b <= a for a, b in zip(energies, energies[1:], strict=False))
    assert energies[-1] < energies[0]
    assert max_strain(x, sim.sheet.edges, sim.sheet.edge_rest_length) < 0.5


def test_a_fold_frame_is_a_new_frame():
    """A frame that moves only row targets (a fold) is not the last frame going on:
    taken for one, a fine pop-up card ran its whole fold on the first frame's phase."""
    sim = _creased_card()
    solver = HybridSolver(sim.model)
    state = State(sim.positions.copy())
    control = sim.control.copy()
    solver.begin_frame()
    solver.step(state, control, 5, 1e-4)
    solver.begin_frame()
    assert solver._still(state, control)  # nothing moved: the same frame goes on
    target = control.row_target["crease"].copy()
    control.row_target["crease"] = 0.5 * target
    assert not solver._still(state, control)


def test_the_creases_gram_in_pds_matrix_lets_a_fold_converge(monkeypatch):
    """With their Gram in M, creases weighted as stiff as stretch converge in a few PD
    steps: the coarse pop-up card (557 vertices), three frames of 20 steps, measured
    2026-12-17: strain 5.3e-4 and crease error 0.05 degrees, against 6.4e-2 and 11
    degrees with M the stretch Laplacian alone."""
    from paperpbd.metrics import assembly_summary
    from paperpbd.solvers.pd import ProjectiveDynamics

    results = []
    for gram in (True, False):
        sim = _creased_card()
        pd = ProjectiveDynamics(sim.model)
        if not gram:
            monkeypatch.setattr(pd, "_refresh_gram", lambda x, control: None)
        control = sim.control
        pd.refresh(control)
        x = sim.positions.copy()
        for _ in range(3):
            pd.begin_frame()
            for _ in range(20):
                pd.anderson_step(x, control)
        results.append((max_strain(x, sim.sheet.edges, sim.sheet.edge_rest_length),
                        assembly_summary(sim.model, control, x)["max_crease_error_deg"],
                        pd.local.energy))
    (strain, crease, energy), (_, _, energy_without) = results
    assert strain < 2e-3 and crease < 0.5, results
    assert energy < 1e-2 * energy_without, results


def test_a_non_finite_iterate_does_not_poison_pds_matrix():
    """The creases' Gram is made from the positions: made at an iterate with a NaN
    crease, it leaves that crease out (its residual has no rows where a wing is not a
    triangle), so the matrix stays finite and the next finite iterate steps as before."""
    from paperpbd.solvers.pd import ProjectiveDynamics

    sim = _creased_card()
    pd = ProjectiveDynamics(sim.model)
    control = sim.control
    pd.refresh(control)
    x = sim.positions.copy()
    pd.anderson_step(x, control)
    bad = x.copy()
    bad[sim.model.row("crease").verts[0]] = np.nan  # a crease's four vertices
    pd._frames_since_gram = 99  # due for a new Gram
    pd.anderson_step(bad, control)
    probe = pd._lu.solve(np.ones((len(pd.free_index), 3)))
    assert np.isfinite(probe).all() and np.isfinite(pd._row_gram.data).all()
    pd.local = None
    pd.anderson_step(x, control)
    assert np.isfinite(x).all()


def test_pd_holds_short_edges_tighter():
    """PD weighs each edge by (mean length / its rest length) ** PD_LENGTH_POWER: on a
    jittered Delaunay square pushed together by 20% (bench relax-irregular, 1089
    vertices), 800 PD steps of a solve leave the max strain at 5.7e-4, against 1.4e-3
    with one weight for every edge (where the short edges keep the strain).  Measured
    2026-12-22; on an AVX-512 machine (2026-12-24), whose rounding takes PD on another
    path, 6.1e-4 against 1.3e-3.  At 400 steps the two machines gave ratios of 0.58
    and 0.63, too close to call."""
    from bench import cases

    from paperpbd.solvers.pd import PD_LENGTH_POWER

    strains = []
    for uniform in (False, True):
        p = cases.relax("1k", irregular=True)
        sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness,
                        positions=p.start)
        if uniform:
            length = p.sheet.edge_rest_length
            sim.solver._base_weight[: len(length)] /= (length.mean() / length) ** PD_LENGTH_POWER
        sim.grab(p.grabbed)
        sim.solve(tolerance=1e-9, max_iterations=800)
        strains.append(sim.max_strain())
    assert strains[0] < 0.6 * strains[1], strains


def test_pd_reaches_its_stationary_point_on_a_single_precision_factor():
    """PD's factor keeps L in 32 bits (solvers/factor.py), a solve to about 1e-7 of its
    size; a step solves for the force at its iterate, so the iteration still goes to
    E_PD's stationary point: on the 1k square pushed together by 20% (bench relax),
    1000 PD steps leave the max strain at 1.2e-5 (7.6e-6 after 2000, as with the factor
    in double precision).  Solving for the positions with the same factor, PD stalled
    at 6.8e-5 there (at 1.6e-4 on the 10k square)."""
    from bench import cases

    p = cases.relax("1k")
    sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness, positions=p.start)
    sim.grab(p.grabbed)
    sim.solve(tolerance=1e-9, max_iterations=1000)
    assert sim.solver._lu._ldl[2].dtype == np.float32
    assert sim.max_strain() < 3e-5


def test_pd_keeps_a_free_pieces_factor_in_double_precision():
    """A sheet held by nothing has its translations pinned by PD's proximal term alone,
    at pivots 4e-6 of the largest (factor.py SINGLE_PIVOT): its factor keeps L's values
    in double precision, and PD's steps do not move its centre (in single precision
    it moved 1.9e-4 of the sheet's size in 100 steps)."""
    from bench import cases

    p = cases.relax("1k", irregular=True)
    x = p.start + 0.002 * np.random.default_rng(0).standard_normal(p.start.shape)
    sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness, positions=x)
    sim.solve(tolerance=1e-9, max_iterations=100)
    assert sim.solver._lu._ldl[2].dtype == np.float64
    assert np.linalg.norm(sim.positions.mean(0) - x.mean(0)) < 1e-9
    assert sim.max_strain() < 2e-3


def test_a_solve_keeps_pds_anderson_history_through_a_rejected_step(monkeypatch):
    """In a solve a rejected Anderson candidate leaves the history alone, and the mixing
    is Euclidean (a frame restarts it, in M's metric): on the jittered Delaunay square
    pushed together by 20% (bench relax-irregular, 10k vertices) most candidates are
    rejected, and restarted after each the history never grew past one step.  PD's
    solve to 1e-3: 233 steps, against 302 with a frame's restart and its mixing in M's
    metric (pd.py SOLVE_TOLERANCE; 1089 vertices: 195 against 201).  Before the metric,
    with the restart Euclidean too: 219 against 682 (with the short edges' PD weights
    at power 1, 254 against 1419; 1089 vertices 440 against 896)."""
    from bench import cases

    from paperpbd.solvers import pd as pd_module

    assert pd_module.is_solve(1001, 1e-3) and pd_module.is_solve(30, 1e-6)
    assert not pd_module.is_solve(1000, 1e-3) and not pd_module.is_solve(30, 1e-4)
    steps = []
    for restart in (False, True):
        if restart:
            monkeypatch.setattr(pd_module, "is_solve", lambda iterations, tolerance: False)
        p = cases.relax("10k", irregular=True)
        sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness,
                        positions=p.start)
        sim.grab(p.grabbed)
        steps.append(sim.solve(1e-3, 5000))
        assert sim.max_strain() < 1e-3
    assert steps[0] < 0.8 * steps[1], steps


@pytest.mark.parametrize("solve_limit, converges", [(None, True), (1000, False)])
def test_a_solve_gets_gauss_newton_on_sheets_too_large_for_it_in_frames(
        monkeypatch, solve_limit, converges):
    """A solve (pd.is_solve) hands a stalled PD over to whole-sheet Gauss-Newton on sheets
    of up to GN_SOLVE_MAX_VERTICES vertices, above the limit of a long frame
    (GN_LONG_CALL_MAX_VERTICES), whose 1000 iterations stay PD's.  The limits are set
    under this 1.7k-vertex strip's size, as 20k and 50k are over 20k- and 50k-vertex
    sheets'; with the solve's limit under it too, PD alone stays above 1e-6 (a 30.5k
    strip: strain 5.0e-4 after 10,000 steps, against 7.6e-7 with Gauss-Newton)."""
    from paperpbd.solvers import hybrid
    from tests.test_converge import jittered_strip

    monkeypatch.setattr(hybrid, "GN_LONG_CALL_MAX_VERTICES", 1000)
    if solve_limit is not None:
        monkeypatch.setattr(hybrid, "GN_SOLVE_MAX_VERTICES", solve_limit)
    p = jittered_strip(80, 20, seed=3)
    sheet = SheetModel(p)
    assert sheet.n_vertices > 1000
    a, b = p.nearest_vertex([0, 0.125])[0], p.nearest_vertex([1, 0.125])[0]
    sim = Simulator(sheet)  # auto: hybrid, PD's frames (1000 iterations to 1e-3)
    sim.grab([a, b])
    sim.drag(b, [0.6, 0.125, 0.3], frames=10)
    assert sim.solver.gn_steps == 0  # the frames stayed PD's
    sim.solve(1e-6, 3000)
    assert (sim.solver.gn_steps > 0) == converges
    assert (sim.max_strain() < 1e-6) == converges


def test_gauss_newtons_turns_double_after_each_hand_back(monkeypatch):
    """Each time Gauss-Newton hands the frame back to PD, its next turn is judged after
    twice as many chunks: from PD's state its first steps raise the max strain (PD's
    minimum bends the sheet otherwise), and judged after two chunks every turn, the
    jump of a 30.5k strip was handed back 8 times and its solve ran out its 10,000
    steps at 5.9e-6 (doubling: 2.6e-7 in 251)."""
    from paperpbd.solvers.hybrid import GN_CHUNK, GN_CHUNKS_JUDGED, FramePhase

    solver, x = _compressed_square_in_a_solve()
    solver.switch_strain = 1.0  # PD's turns end at their length, as below 1e-4 they do
    solver.frame = FramePhase(pd=False, started=True, pd_rate=np.inf, window=(0.0, 1.0))
    turns, pd_phase = [], solver._pd_phase

    def pd_turn(*args):
        turns.append(solver.gn_steps)
        out = pd_phase(*args)
        solver.frame.pd_rate = np.inf  # PD always the faster: every turn is judged out
        return out

    monkeypatch.setattr(solver, "_pd_phase", pd_turn)
    solver._gn_phase(State(x), solver.test_control, 400, 0.0)
    lengths = np.diff([0, *turns])
    first = GN_CHUNKS_JUDGED * GN_CHUNK
    assert lengths[:3].tolist() == [first, 2 * first, 4 * first]


def test_a_solves_hand_overs_do_not_depend_on_the_machines_speed(monkeypatch):
    """PD and Gauss-Newton's rates are per second of the work's estimate, not of the
    wall clock: a solve takes the same path however loaded the machine is (with the
    wall clock a 30.5k strip's jump took 287 steps in one run and 529 in the next).
    Here the wall clock runs at random speeds in the second run; the result is the same
    to the bit."""
    import time

    from paperpbd.solvers import hybrid
    from tests.test_converge import jittered_strip

    monkeypatch.setattr(hybrid, "GN_LONG_CALL_MAX_VERTICES", 1000)
    p = jittered_strip(80, 20, seed=3)
    sheet = SheetModel(p)
    a, b = p.nearest_vertex([0, 0.125])[0], p.nearest_vertex([1, 0.125])[0]

    def run():
        sim = Simulator(sheet)
        sim.grab([a, b])
        sim.set_target(b, [0.9, 0.125, 0.1])
        sim.solve(1e-6, 3000)
        return sim.positions.copy(), sim.solver.gn_steps, sim.solver.pd_steps

    first, gn_steps, pd_steps = run()
    assert gn_steps > 0 and pd_steps > 0  # both ran, so hand-overs were judged
    rng, clock = np.random.default_rng(0), [0.0]

    def erratic():
        clock[0] += rng.exponential(1.0) ** 4  # from microseconds to minutes a call
        return clock[0]

    monkeypatch.setattr(time, "perf_counter", erratic)
    second, *_ = run()
    assert np.array_equal(first, second)
