"""Randomised patterns and drags: invariants hold whatever the input (seeded, reproducible)."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

import paperpbd as pp
from paperpbd.errors import PatternError

SEEDS = range(12)


def _random_pattern(rng):
    pts = rng.random((int(rng.integers(25, 70)), 2)) * [1.0, rng.uniform(0.3, 1.0)]
    tri = Delaunay(pts).simplices
    keep = rng.random(len(tri)) > rng.uniform(0.0, 0.2)  # random cuts and holes
    tri = tri[keep]
    used = np.unique(tri)
    remap = -np.ones(len(pts), np.int64)
    remap[used] = np.arange(len(used))
    return pts[used], remap[tri]


def _fans(tri: np.ndarray, v: int) -> int:
    """How many edge-connected fans of triangles meet at vertex ``v`` (1: manifold)."""
    around = [set(t) for t in tri if v in t]
    seen, fans = set(), 0
    for start in range(len(around)):
        if start in seen:
            continue
        fans += 1
        stack = [start]
        while stack:
            i = stack.pop()
            if i in seen:
                continue
            seen.add(i)
            # two triangles around v are joined when they share an edge through v
            stack += [j for j in range(len(around)) if j not in seen
                      and len(around[i] & around[j]) == 2]
    return fans


def _pieces(n: int, tri: np.ndarray) -> int:
    """Connected pieces by union-find over the triangles' vertices."""
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in tri:
        parent[root(b)] = root(a)
        parent[root(c)] = root(a)
    return len({root(i) for i in range(n)})


@pytest.mark.parametrize("seed", SEEDS)
def test_random_patterns_validate_or_fail_cleanly(seed):
    """A random cut-up Delaunay triangulation validates exactly when every vertex has one
    fan of triangles (checked here independently); otherwise a PatternError names the
    source and a vertex that really is non-manifold.  The uncut triangulation of the same
    points always validates, with the same pieces and boundary as counted here."""
    rng = np.random.default_rng(seed)
    rest, tri = _random_pattern(rng)
    bad = [v for v in range(len(rest)) if _fans(tri, v) > 1]
    try:
        pattern = pp.Pattern.from_arrays(rest, tri, source=f"fuzz[{seed}]")
    except PatternError as exc:  # any other exception class fails the test
        assert bad, f"a manifold pattern was refused: {exc}"
        msg = str(exc)
        assert msg.startswith(f"fuzz[{seed}]: vertex ") and "non-manifold" in msg
        assert int(msg.split("vertex ")[1].split()[0]) in bad
    else:
        assert not bad, f"non-manifold vertices {bad} were accepted"
        _check_sheet(pattern, tri)
    whole = Delaunay(rest).simplices  # a triangulated convex region: always a valid sheet
    _check_sheet(pp.Pattern.from_arrays(rest, whole, source=f"whole[{seed}]"), whole)


def _check_sheet(pattern, tri):
    sheet = pp.SheetModel(pattern)
    assert sheet.n_pieces == _pieces(pattern.n_vertices, tri)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    boundary = {tuple(e) for e in uniq[count == 1]}
    assert {tuple(sorted(e)) for e in np.asarray(sheet.boundary_edges)} == boundary
    assert sum(len(loop) for loop in sheet.boundary_loops) == len(boundary)


def _random_drag_run(seed, method="newton", recovers_below=1e-3):
    rng = np.random.default_rng(1000 + seed)
    for _attempt in range(50):  # draw until the random pattern is a valid one
        rest, tri = _random_pattern(rng)
        try:
            pattern = pp.Pattern.from_arrays(rest, tri)
            break
        except PatternError:
            continue
    sheet = pp.SheetModel(pattern)
    big = np.argmax(np.bincount(sheet.piece))
    candidates = np.flatnonzero(sheet.piece == big)
    grabbed = rng.choice(candidates, size=2, replace=False)
    sim = pp.Simulator(sheet, method=method)
    sim.grab(grabbed)
    v = grabbed[1]
    for _ in range(3):
        to = sim.control.target_of(v) + rng.normal(scale=0.2 * sheet.size, size=3)
        sim.drag(v, to, 4)
        assert np.isfinite(sim.positions).all()
    sim.solve(1e-6, 300)
    assert np.isfinite(sim.positions).all()
    held = sim.held_targets()
    assert np.array_equal(sim.positions[sim.control.grabbed], held)  # pinned exactly
    if sim.infeasible_grabs().size == 0:
        assert np.array_equal(held, sim.control.targets)
    loaded = sim.max_strain()
    sim.release()
    sim.solve(1e-6, 300)
    assert np.isfinite(sim.positions).all() and sim.max_strain() < recovers_below
    return loaded


def test_random_drags_keep_the_invariants():
    """A generic random triangulation has few isometric motions (about one per boundary
    vertex), so some random targets lock it: finite, pinned and recovering always, and
    inextensible under load in all but a few of the runs (seeds 0 and 7 lock; seed 9's
    grabs are taut around a reflex corner of its outline, held at the path around it,
    0.444, which only a fold at the corner reaches: 1.0e-3.  Held at the straight line
    between them, 0.414, as before core/geodesic.py, it relaxed to 3.9e-7)."""
    loaded = np.array([_random_drag_run(seed) for seed in SEEDS])
    assert (loaded < 1e-3).sum() >= len(SEEDS) - 3, loaded


def test_random_drags_keep_the_invariants_in_pd_with_prediction(monkeypatch):
    """The same runs through hybrid's PD phase and its prediction alone (Gauss-Newton
    switched off, as on sheets above 1000 vertices): finite, pinned exactly, and free
    sheets (all released: the proximal term keeps the global step regular) relax."""
    from paperpbd.solvers.hybrid import HybridSolver

    monkeypatch.setattr(HybridSolver, "GN_MAX_VERTICES", 0)
    # PD converges slowly on these near-rigid random triangulations (after release,
    # 300 steps leave up to 1.1e-2 where newton reaches 6e-7): a looser recovery bound
    loaded = np.array([_random_drag_run(seed, "hybrid", recovers_below=5e-2)
                       for seed in SEEDS])
    assert np.isfinite(loaded).all()


@pytest.mark.parametrize("seed", [28, 30, 45])
def test_released_random_sheets_relax(seed):
    """Released after locking random drags, these sheets stayed stretched (6.6e-2 after
    51 iterations for seed 30: the damping held Gauss-Newton's steps to nothing) until
    newton added the stretched links' geometric stiffness at high damping."""
    _random_drag_run(seed)  # asserts the release's solve gets under 1e-3
