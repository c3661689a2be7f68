"""Point grabs (the paper's constraint points) under PD and Gauss-Newton: the sheet stays
paper next to the grabbed vertex and bends instead of folding there, and PD's numba
back-substitution solves what SuperLU solves."""

import numpy as np
import pytest
import scipy.sparse as sp
from bench import cases, runner
from bench.methods import PaperpbdMethod
from scipy.sparse.linalg import spsolve

from paperpbd.constraints.isometric import isometric_bending
from paperpbd.constraints.links import max_strain
from paperpbd.metrics import dihedral_angles
from paperpbd.pattern.generate import rectangle
from paperpbd.sheet import SheetModel
from paperpbd.simulator import Simulator
from paperpbd.solvers.factor import Factor
from tests.conftest import ends
from tests.elastica import pinned_elastica

#: a solve on PD's factor, L in 32 bits, to this fraction of the solution's size (about
#: 6e-8 on these matrices; a wrong sweep is off by its size)
SINGLE = 1e-6


def _mesh_laplacian(pattern, seed: int = 3):
    """A weighted graph Laplacian of the pattern's edges plus 1e-3 I (PD's kind)."""
    rng = np.random.default_rng(seed)
    tri = pattern.triangles
    i = np.r_[tri[:, 0], tri[:, 1], tri[:, 2]]
    j = np.r_[tri[:, 1], tri[:, 2], tri[:, 0]]
    n = pattern.n_vertices
    w = rng.uniform(0.5, 3.0, i.size)
    lap = sp.coo_matrix((np.r_[w, w, -w, -w], (np.r_[i, j, i, j], np.r_[i, j, j, i])),
                        shape=(n, n)).tocsc()
    return (lap + 1e-3 * sp.identity(n)).tocsc()


def test_factor_solves_the_system():
    a = _mesh_laplacian(cases.jittered_rectangle(1.0, 0.5, 20, 10))
    b = np.random.default_rng(3).standard_normal((a.shape[0], 3))
    f = Factor(a)
    # L in 32 bits (factor.py): single precision's solve, about 6e-8 of x here
    assert f._ldl[1].dtype == np.int32 and f._ldl[2].dtype == np.float32
    x = f.solve(b)
    assert np.abs(x - spsolve(a, b)).max() <= SINGLE * np.abs(x).max()


def test_a_large_factor_is_split_between_two_threads_and_solves_the_same(monkeypatch):
    """From SPLIT_FROM unknowns on, PD's factor is ordered by nested dissection and its
    columns renumbered into two sets of whole subtrees and the columns above them; the
    renumbered L is still unit lower triangular with sorted rows, the sets are
    balanced, and the split solve solves what SuperLU solves (also by SuperLU's own
    solve on the dissection's order, the fallback); without pymetis, no split; a
    refactorisation of the same pattern takes the dissection made before."""
    import numba as nb

    from paperpbd.solvers import factor

    if nb.get_num_threads() < 2:
        pytest.skip("one numba thread: no split")
    monkeypatch.setattr(factor, "SPLIT_FROM", 0)
    a = _mesh_laplacian(cases.jittered_rectangle(1.0, 0.5, 60, 30))
    n = a.shape[0]
    b = np.random.default_rng(4).standard_normal((n, 3))
    want = spsolve(a, b)
    split = Factor(a)
    assert split.split is not None
    bounds, above = split.split
    assert bounds[0] == 0 and bounds[3] == n
    sizes = np.diff(bounds)
    assert min(sizes[:2]) > 0.3 * n and sizes[2] < 0.2 * n
    entries = np.diff(split._ldl[0][bounds])
    assert split.path_nnz == entries[2] + entries[:2].max() < 0.7 * split.nnz
    lp, li = split._ldl[0], split._ldl[1]
    for j in range(n):
        rows = li[lp[j]:lp[j + 1]]
        assert rows[0] == j and np.all(np.diff(rows) > 0)
        set_j = np.searchsorted(bounds, j, side="right") - 1
        if set_j < 2:  # a set's column reaches only its own set's rows and those above
            assert np.all((rows < bounds[set_j + 1]) | (rows >= bounds[2]))
            assert li[above[j]:lp[j + 1]].min(initial=n) >= bounds[2]
    got = split.solve(b)
    assert np.abs(got - want).max() <= SINGLE * np.abs(want).max()
    split._ldl = None  # SuperLU's solve, on the dissection's order
    assert np.abs(split.solve(b) - want).max() <= 1e-9 * np.abs(want).max()
    monkeypatch.setattr(factor, "pymetis", None)
    alone = Factor(a)
    assert alone.split is None
    assert np.abs(alone.solve(b) - want).max() <= SINGLE * np.abs(want).max()
    # a refactorisation of the same pattern with the dissection made before: no METIS
    monkeypatch.setattr(factor, "nested_dissection", lambda a: pytest.fail("ordered again"))
    again = Factor(2.0 * a, split.dissection)
    assert np.array_equal(again._ldl[1], li)
    assert np.abs(again.solve(b) - 0.5 * want).max() <= SINGLE * np.abs(want).max()


def test_pd_orders_a_large_sheet_once_for_every_grab_set(monkeypatch):
    """Where PD's factor is split (SPLIT_FROM, patched here to 0), the sheet's nested
    dissection is made once: a new grab set's factorisation takes it in its free
    vertices' rows and runs no METIS of its own, and solves PD's matrix."""
    import numba as nb

    from paperpbd.solvers import factor

    if nb.get_num_threads() < 2:
        pytest.skip("one numba thread: no split")
    monkeypatch.setattr(factor, "SPLIT_FROM", 0)
    calls = []  # the size of each matrix METIS orders
    metis = factor.nested_dissection
    monkeypatch.setattr(factor, "nested_dissection",
                        lambda a: calls.append(a.shape[0]) or metis(a))
    p = cases.drag("1k", irregular=True, points=True)
    sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness, iterations=5,
                    positions=p.start)
    pd = sim.solver
    b = np.random.default_rng(6).standard_normal((p.sheet.n_vertices, 3))
    for grabbed in (p.grabbed, np.r_[p.grabbed, 500]):
        sim.grab(grabbed)
        for v in grabbed:
            sim.set_target(int(v), sim.positions[v] + np.array([0.0, 0.0, 0.01]))
        sim.step()
        lu = pd._lu
        assert lu.split is not None and len(lu.dissection) == len(pd.free_index)
        rhs = b[pd.free_index]
        want = spsolve(pd._matrix.tocsc(), rhs)
        assert np.abs(lu.solve(rhs) - want).max() <= SINGLE * np.abs(want).max()
    assert calls == [p.sheet.n_vertices]


def test_point_drag_frames_stay_near_paper():
    """The benchmark's 1k point drag (jittered Delaunay strip held by one vertex at each
    end, one carried over a half circle), PD with 30 steps a frame: with uniform edge
    weights the worst frame was 1.2e-2, its max strain on the grabbed vertex's own edges
    (POINT_GRAB_WEIGHT in solvers/pd.py); now under 6e-3, away from the grabs."""
    p = cases.drag("1k", irregular=True, points=True)
    sim = Simulator(p.sheet, method="pd", bend_stiffness=p.bend_stiffness, iterations=30,
                    tolerance=1e-3, positions=p.start)
    sim.grab(p.grabbed)
    sheet = p.sheet
    worst, near = 0.0, []
    h = sheet.edge_rest_length.mean()
    for f in range(1, 61):
        t = p.targets(f)
        for k in p.moving:
            sim.set_target(int(p.grabbed[k]), t[k])
        sim.step()
        x = sim.positions
        s = max_strain(x, sheet.edges, sheet.edge_rest_length)
        worst = max(worst, s)
        length = np.linalg.norm(x[sheet.edges[:, 0]] - x[sheet.edges[:, 1]], axis=1)
        at = sheet.edges[np.argmax(np.abs(length / sheet.edge_rest_length - 1))]
        near.append(np.linalg.norm(sheet.rest[at[0]] - sheet.rest[p.grabbed], axis=1).min())
    assert worst < 6e-3
    # the worst edge of most frames is not one of the grabbed vertices' own
    assert np.median(near) > 1.5 * h


@pytest.mark.parametrize("cells, by_size", [((40, 10), False), ((400, 20), True)])
def test_a_point_grabs_pd_weight_reaches_ten_edges_or_a_twentieth_of_the_sheet(
        cells, by_size):
    """The PD weight 1 + R / d of an edge at rest distance d from a point grab: R is 10
    mean edges (POINT_GRAB_WEIGHT) on a coarse sheet, and 0.05 of the sheet's size
    (POINT_GRAB_REACH) where that is more: a finer mesh's weight reaches as far."""
    from paperpbd.solvers.pd import POINT_GRAB_REACH, POINT_GRAB_WEIGHT

    sheet = SheetModel(rectangle(4.0, 0.2, *cells))
    sim = Simulator(sheet, method="pd")
    grab = sheet.pattern.nearest_vertex([2.0, 0.1])[0]
    sim.grab([grab])
    pd = sim.solver
    pd.refresh(sim.control)
    h = float(sheet.edge_rest_length.mean())
    in_edges, of_size = POINT_GRAB_WEIGHT * h, POINT_GRAB_REACH * sheet.size
    assert (of_size > in_edges) == by_size
    reach = of_size if by_size else in_edges
    e = sheet.edges
    d = np.linalg.norm(0.5 * (sheet.rest[e[:, 0]] + sheet.rest[e[:, 1]]) - sheet.rest[grab],
                       axis=1)
    far = d > 0.1 * h
    got = pd.link_weight[: sheet.n_edges][far] / pd._base_weight[: sheet.n_edges][far]
    np.testing.assert_allclose(got, 1.0 + reach / d[far], rtol=1e-12)


def _worst_frames(m: PaperpbdMethod, p: cases.Problem) -> tuple[float, float]:
    """Run the problem's frames; (worst max strain, worst max dihedral in degrees)."""
    worst_angle = worst_strain = 0.0
    for f in range(1, p.frames + 1):
        m.set_targets(p.targets(f))
        m.frame()
        worst_strain = max(worst_strain, runner.strain_of(p, m.positions()))
        worst_angle = max(worst_angle, runner.max_dihedral_deg(p, m.positions()))
    return worst_strain, worst_angle


def test_a_gauss_newton_point_drag_bends_instead_of_folding_next_to_its_grabs():
    """The 1k point drag's first 60 frames with newton (what ``auto`` runs on sheets of up
    to 1000 vertices) at the Simulator's frame budget, the paper's bend links: with an
    identity damping every frame moved each vertex as little as the grabs allowed, the
    sheet next to each held point stayed put while the rest turned, and the hinge
    between them folded (worst angle between neighbouring faces 179.9 degrees, measured
    before the Laplacian damping metric, newton.DAMPING_METRIC; 16.6 with it)."""
    p = cases.drag("1k", irregular=True, points=True, run_frames=60)
    m = PaperpbdMethod("newton")
    m.prepare(p, 30, 1e-4)
    worst_strain, worst_angle = _worst_frames(m, p)
    assert worst_strain <= 1e-4
    assert worst_angle < 30.0


def test_a_point_drag_of_paper_with_isometric_bending_bends_smoothly():
    """The benchmark's point-drag-isometric case at 1k (the point drag above, the sheet
    80 g/m2 paper 10 cm long bent by the isometric energy, no bend links), `auto` to
    1e-3 every frame: the paper's bend links resist a fold only at fourth order in its
    angle, and on this locked Delaunay mesh the same drag crumples (worst angle between
    neighbouring faces 64 degrees over these 40 frames, measured); the isometric energy
    keeps every frame smooth (8.9 degrees at c16de7e; 8.7 since the sheet with bending off
    has no bend links, b59b352), and paper (every frame under 1e-3)."""
    p = cases.DRAG_CASES["point-drag-isometric"]("1k", cases.DRAG_FRAMES, 40)
    assert p.bend_stiffness == 0.0 and p.isometric > 0.0
    m = PaperpbdMethod("auto")
    m.prepare(p, 1000, 1e-3)
    assert [k.name for k in m.sim.model.rows] == ["isometric"]
    worst_strain, worst_angle = _worst_frames(m, p)
    assert worst_strain <= 1e-3
    assert worst_angle < 15.0


def test_pd_caps_a_stiff_isometric_weight_so_point_drag_frames_do_not_stall():
    """The same 1k drag with a stiff isometric weight (w = 3e-2 h^2: card on a fine
    mesh).  PD weighs bending against its unit stretch, so next to a point grab its
    minimum was stretched and the 40 frames took 943 PD steps and 33 Gauss-Newton
    steps; with the weight capped in PD (ENERGY_ROW_WEIGHT) 133 PD steps.  Counts, not
    times: the machines are shared."""
    p = cases.DRAG_CASES["point-drag-isometric"]("1k", cases.DRAG_FRAMES, 40)
    p.isometric = 3e-2 * float(np.mean(p.sheet.edge_rest_length ** 2))
    m = PaperpbdMethod("auto")
    r = runner.run_drag(m, p, 1000, cap=1e9, tolerance=1e-3)
    solver = m.sim.solver
    assert solver.pd.capped_rows
    assert r["frames_run"] == 40 and r["max_strain"] <= 1e-3
    assert solver.pd_steps + solver.gn_steps + solver.patch_steps < 300


def test_a_flat_strip_pushed_together_at_point_grabs_arches_into_the_elastica():
    """A flat 1 x 0.25 strip (40 x 10 cells, isometric bending) held at the middle of
    each short end, one end pushed 20% closer over 20 frames at the Simulator's
    defaults (newton), then solved: the sheet starts the first frame from the Euler
    arch of that frame's shortening (Simulator ``buckle`` "arch") and follows the
    pinned elastica (tests/elastica.py) smoothly.  Measured: worst angle between
    neighbouring faces over the frames 4 degrees, centreline 3.4e-4 of the length from
    the elastica; from the tiny bump alone (``buckle`` "bump", Gauss-Newton's
    linearised stretch has no out-of-plane stiffness at a flat sheet) 126 degrees next
    to the grab and 0.27."""
    sheet = SheetModel(rectangle(1.0, 0.25, 40, 10))
    r = sheet.rest
    sim = Simulator(sheet, method="newton", bend_stiffness=0.0,
                    constraints=(isometric_bending(sheet, 1e-3),))
    a, b = ends(sheet.pattern)
    sim.grab([a, b])
    worst = 0.0
    for f in range(1, 21):
        sim.set_target(b, [1.0 - 0.2 * f / 20, 0.125, 0.0])
        sim.step()
        assert sim.max_strain() < 1e-3
        worst = max(worst, float(np.degrees(np.nanmax(dihedral_angles(sheet, sim.positions)))))
    assert worst < 10.0
    sim.solve(1e-6, 300)
    assert sim.max_strain() < 1e-6
    mid = np.flatnonzero(np.isclose(r[:, 1], 0.125))
    mid = mid[np.argsort(r[mid, 0])]
    centre = sim.positions[mid][:, [0, 2]]
    assert np.all(centre[1:-1, 1] > 0.0)  # up, towards +z
    assert np.linalg.norm(centre - pinned_elastica(1.0, 0.2, s=r[mid, 0]), axis=1).max() < 1e-2


def test_a_flat_sheet_arches_only_when_its_grabs_are_pushed_together():
    """The Euler arch replaces the flat sheet's bump only for a push: grabs held where
    they are leave the bump (1e-4 of the size), a 1% push gives the arch of that
    shortening, (2 d / pi) sqrt(c / (1 - c)) high (0.063 of the grabs' distance), which
    the frame's solve keeps within a factor of two."""
    sheet = SheetModel(rectangle(1.0, 0.25, 20, 5))
    a, b = ends(sheet.pattern)
    held = Simulator(sheet, method="newton")
    held.grab([a, b])
    held.step()
    assert 0.0 < np.abs(held.positions[:, 2]).max() <= 2e-4 * sheet.size
    pushed = Simulator(sheet, method="newton")
    pushed.grab([a, b])
    pushed.set_target(b, [0.99, 0.125, 0.0])
    pushed.step()
    arch = 2 * 0.99 / np.pi * np.sqrt(0.01 / 0.99)
    assert 0.5 * arch < pushed.positions[:, 2].max() < 2.0 * arch


def test_a_stalled_point_drag_frame_is_not_handed_to_a_patch_that_folds_the_sheet():
    """On sheets above GN_MAX_VERTICES a stalled PD frame went to Gauss-Newton on a
    patch about the strained edges, the rest held.  A held patch is rigid: it can lose
    its strain only by bending, and the paper's bend links let it fold next to the
    point grab, a fold the next frames' prediction carried on; whole-sheet Gauss-Newton
    folds it there too.  The 1k point drag on three jittered meshes with
    GN_MAX_VERTICES lowered to 100 (so that the 10k rules apply), 40 frames to 1e-3:
    with the patches the worst angle between neighbouring faces was 82, 66 and 58
    degrees in 1599, 911 and 1090 PD steps (measured 2026-12-22); with whole-sheet
    Gauss-Newton on a stall 31, 33 and 19 degrees in 363, 285 and 343; with PD to its
    PD_MAX steps 14, 24 and 14 degrees in 476, 631 and 491."""
    for seed in (0, 1, 2):
        p = cases.drag("1k", run_frames=40, irregular=True, points=True, seed=seed)
        m = PaperpbdMethod("auto")
        m.prepare(p, 1000, 1e-3)
        solver = m.sim.solver
        solver.GN_MAX_VERTICES = 100
        worst_strain, worst_angle = _worst_frames(m, p)
        assert worst_strain <= 1e-3
        assert worst_angle < 30.0, seed
        assert solver.patch_steps == solver.gn_steps == 0 and solver.pd_steps < 800


def test_a_point_drag_at_the_simulators_defaults_keeps_every_frame_paper(tmp_path):
    """Where the frames are PD's (auto's hybrid on an uncreased sheet above 1000
    vertices) a frame's default is up to 1000 iterations to 1e-3: the benchmark's 1k
    point drag (1105 vertices), 40 frames, every one under 1e-3.  At the old default,
    30 iterations to 1e-4, its worst frame was 1.7e-3 (docs/benchmarks.md's quick run).
    Small sheets (newton's frames) and creased ones keep 30 to 1e-4."""
    from paperpbd.solvers import base, pd

    p = cases.drag("1k", run_frames=40, irregular=True, points=True)
    sim = Simulator(p.sheet, bend_stiffness=p.bend_stiffness, positions=p.start)
    assert sim.method == "hybrid"
    assert (sim.iterations, sim.tolerance) == (pd.PD_FRAME_ITERATIONS,
                                               pd.PD_FRAME_TOLERANCE)
    sim.grab(p.grabbed)
    worst = slip = 0.0
    for f in range(1, p.frames + 1):
        t = p.targets(f)
        for k in p.moving:
            sim.set_target(int(p.grabbed[k]), t[k])
        sim.step()
        worst = max(worst, sim.max_strain())
        # and the grabs are where the user put them (PD's mixing keeps them fixed points)
        slip = max(slip, float(np.abs(sim.positions[p.grabbed] - t).max()))
    assert worst <= 1e-3 and slip == 0.0
    small = Simulator(SheetModel(rectangle(1.0, 0.25, 20, 5)))
    assert small.method == "newton"
    assert (small.iterations, small.tolerance) == (base.FRAME_ITERATIONS,
                                                   base.FRAME_TOLERANCE)
    from paperpbd.scene import parse_scene
    from tests.test_rigid_fold import MAP_FOLD_SVG

    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    creased = parse_scene({"pattern": {"file": "map.svg", "spacing": 4.0}, "steps": []},
                          "s.json", tmp_path).simulator()
    assert creased.method == "hybrid" and creased.sheet.n_vertices > 1000
    assert (creased.iterations, creased.tolerance) == (base.FRAME_ITERATIONS,
                                                       base.FRAME_TOLERANCE)


@pytest.mark.parametrize("piece", ["disk", "star"])
def test_pd_frames_mix_in_the_metric_of_pds_matrix(monkeypatch, piece):
    """PD's Anderson mixing in frames takes its least squares in M's metric (the force
    the step solved for); with the Euclidean one, as before, the point drag of a
    Triangle-meshed 1k piece (bench/cases.py piece_drag, 120 frames to 1e-3) took more
    PD steps: the disk 1324 against 1033, the star 1654 against 997."""
    from bench import meshes

    from paperpbd.solvers import kernels

    steps = [meshes.run(f"point-drag-{piece}", "1k", 0, 120)["pd_steps"]]
    mix = kernels.anderson_mix
    monkeypatch.setattr(kernels, "anderson_mix",
                        lambda x, g, h, *rest: mix(x, g, g - x, *rest))
    steps.append(meshes.run(f"point-drag-{piece}", "1k", 0, 120)["pd_steps"])
    assert steps[0] < 0.9 * steps[1], steps
