"""solvers/cholesky.py against scipy's direct solvers on the matrices newton builds."""

import numpy as np
import pytest
from bench import cases
from scipy.sparse import csr_matrix, identity, kron
from scipy.sparse.linalg import splu, spsolve

import paperpbd as pp
from paperpbd.model import Model
from paperpbd.solvers.cholesky import NotPositiveDefinite, SparseCholesky
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.state import Control, State


def mesh_matrix(sheet, seed=0, shift=1e-3):
    """SPD, 3x3 blocks on the sheet's vertex graph: a random block Laplacian plus a
    small multiple of the identity."""
    rng = np.random.default_rng(seed)
    i, j = sheet.edges[:, 0], sheet.edges[:, 1]
    n = sheet.n_vertices
    rows, cols, vals = [], [], []
    diag = np.zeros((n, 3, 3))
    for a, b in zip(i, j, strict=True):
        g = rng.standard_normal((3, 3))
        w = g @ g.T  # a PSD block per edge: (e_a - e_b) (e_a - e_b)^T kron w
        for r, c, s in ((a, b, -1.0), (b, a, -1.0)):
            rows.append(r)
            cols.append(c)
            vals.append(s * w)
        diag[a] += w
        diag[b] += w
    rows += list(range(n))
    cols += list(range(n))
    vals += list(diag + shift * np.eye(3))
    blocks = np.array(vals)
    r = (3 * np.array(rows)[:, None, None] + np.arange(3)[None, :, None]).repeat(3, 2)
    c = (3 * np.array(cols)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, 1)
    return csr_matrix((blocks.ravel(), (r.ravel(), c.ravel())), shape=(3 * n, 3 * n))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_solves_match_scipy_on_a_jittered_mesh(seed):
    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 0.4, 25, 10, seed=seed))
    a = mesh_matrix(sheet, seed)
    a.sort_indices()
    chol = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    rng = np.random.default_rng(seed)
    for refill in range(2):  # the second time: new values on the same analysis
        values = a.copy()
        values.data *= 1.0 + refill  # still SPD
        chol.factor(values.data)
        b = rng.standard_normal((a.shape[0], 3))
        expected = spsolve(values.tocsc(), b)
        got = chol.solve(b)
        assert np.abs(got - expected).max() <= 1e-8 * np.abs(expected).max()
        one = chol.solve(b[:, 0])
        assert one.shape == (a.shape[0],)
        assert np.abs(one - expected[:, 0]).max() <= 1e-8 * np.abs(expected).max()


def test_fill_is_close_to_superlus():
    """The minimum-degree order is applied the right way round: a wrong one (the
    inverse permutation) had ten times the fill."""
    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 1.0, 30, 30))
    a = mesh_matrix(sheet).tocsc()
    a.sort_indices()
    chol = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    lu = splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    assert chol.nnz < 2.0 * lu.L.nnz


def test_separate_pieces_scalar_blocks_and_one_node():
    # two disconnected paths (a forest of two trees), block 1
    lap = np.diag([2.0] * 6) - np.diag([1.0, 1.0, 0.0, 1.0, 1.0], 1) \
        - np.diag([1.0, 1.0, 0.0, 1.0, 1.0], -1)
    a = csr_matrix(lap + 0.1 * np.eye(6))
    chol = SparseCholesky(a.indptr, a.indices, 6)
    chol.factor(a.data)
    b = np.arange(6.0)
    assert np.allclose(chol.solve(b), np.linalg.solve(a.toarray(), b), atol=1e-12)
    one = csr_matrix(np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]]))
    chol = SparseCholesky(one.indptr, one.indices, 3, block=3)
    chol.factor(one.data)
    assert np.allclose(chol.solve(np.ones(3)), np.linalg.solve(one.toarray(), np.ones(3)))


def test_an_indefinite_matrix_is_refused_and_not_solved():
    a = csr_matrix(kron(identity(4), np.array([[1.0, 2.0], [2.0, 1.0]])))
    chol = SparseCholesky(a.indptr, a.indices, 8, block=2)
    with pytest.raises(NotPositiveDefinite):
        chol.factor(a.data)
    with pytest.raises(RuntimeError, match="factor"):
        chol.solve(np.ones(8))
    with pytest.raises(ValueError, match="multiple"):
        SparseCholesky(a.indptr, a.indices, 8, block=3)


def _compressed_strip():
    """A jittered strip's Gauss-Newton solver, both short ends held 10% closer, and the
    start (a sine arch): (solver, positions, control)."""
    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 0.25, 30, 8))
    r = sheet.rest
    ends = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1 - 1e-9))
    x = np.column_stack([0.9 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0])])
    return GaussNewtonSolver(Model(sheet, 0.05)), x, Control(ends, x[ends].copy(), version=1)


def test_newton_step_is_superlus():
    """newton factors with SparseCholesky, its analysis reused over the pattern; its
    step must be SuperLU's on the same matrix."""
    from scipy.sparse import csc_matrix

    gn, x, control = _compressed_strip()
    gn.step(State(x.copy()), control, 1)
    pat = gn.pattern
    h = csc_matrix((pat.data, pat.indices, pat.indptr), shape=(gn.n_dof, gn.n_dof))
    b = np.random.default_rng(1).standard_normal(gn.n_dof)
    expected = splu(h).solve(b)
    analysis = pat.cholesky
    assert analysis is not None
    for _ in range(2):
        got = gn._solve(h, b)[0]
        assert gn.pattern.cholesky is analysis  # made once per pattern
        assert np.abs(got - expected).max() <= 1e-8 * np.abs(expected).max()


def test_a_solve_factors_without_the_bend_couplings_and_frames_keep_them():
    """A solve's matrix drops the bend links' couplings (vertices two apart) and keeps
    their diagonal blocks; frames keep the full matrix.  Each pattern and its analysis
    is made once per grab set, however frames and solves take turns, and only solves
    get the finishing sweeps."""
    gn, x, control = _compressed_strip()
    sheet, ends = gn.sheet, control.grabbed
    state = State(x.copy())
    seen, finished = {}, []
    gn._finish = lambda *args: finished.append(args)  # solves' own sweeps, not frames'
    for solve in (False, True, False, True):
        before = len(finished)
        gn.step(state, control, 1, 1e-7 if solve else 1e-3)
        assert (len(finished) > before) == solve
        seen.setdefault(solve, (gn.pattern.indices, gn.pattern.cholesky))
        assert gn.pattern.indices is seen[solve][0] and gn.pattern.cholesky is seen[solve][1]
    frame, solve = (len(seen[k][0]) for k in (False, True))
    # couplings: the pairs a bend link joins that no stretch edge does (free vertices)
    free = np.ones(sheet.n_vertices, bool)
    free[ends] = False
    edges = {tuple(sorted(e)) for e in sheet.edges.tolist()}
    bend = gn.model.links.is_bend
    pairs = {tuple(sorted(p)) for p in gn.model.links.verts[bend].tolist()
             if free[p].all()} - edges
    assert frame - solve == 2 * 9 * len(pairs) > 0


def _jittered_block_matrix():
    """A small jittered sheet's 3 x 3-block matrix (sorted CSR): (sheet, matrix, each
    entry's row, the sorted node-block keys I * nodes + J)."""
    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 0.4, 8, 4, seed=3))
    a = mesh_matrix(sheet, 3)
    a.sort_indices()
    rows = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
    keys = np.unique(rows // 3 * sheet.n_vertices + a.indices // 3)
    return sheet, a, rows, keys


def test_the_node_graph_of_full_and_partial_block_patterns():
    """A sorted pattern of full 3 x 3 blocks gives its node graph from the blocks'
    corners (no sort: block_csr rebuilds the pattern to check it); a pattern with a
    block missing entries, its corner among them, still counts that block."""
    from paperpbd.solvers.cholesky import _node_pairs, block_csr

    sheet, a, rows, want = _jittered_block_matrix()
    n = sheet.n_vertices
    ptr = np.concatenate([[0], np.cumsum(np.bincount(want // n, minlength=n))])
    full_ptr, full_idx = block_csr(ptr, want % n, 3)
    assert np.array_equal(full_ptr, a.indptr) and np.array_equal(full_idx, a.indices)
    got = _node_pairs(a.indptr.astype(np.int64), a.indices.astype(np.int64), rows, 3, n)
    assert np.array_equal(got, want)
    # drop the corner entry (3 I, 3 J) of one off-diagonal block: the block remains
    i, j = sheet.edges[0]
    keep = ~((rows == 3 * i) & (a.indices == 3 * j))
    assert (~keep).sum() == 1
    sub = csr_matrix((a.data[keep], (rows[keep], a.indices[keep])), shape=a.shape)
    sub.sort_indices()
    sub_rows = np.repeat(np.arange(a.shape[0]), np.diff(sub.indptr))
    got = _node_pairs(sub.indptr.astype(np.int64), sub.indices.astype(np.int64), sub_rows, 3, n)
    assert np.array_equal(got, want)


def test_node_keys_from_the_caller_give_the_same_analysis():
    """newton hands over the node blocks it built its pattern from (skipping the
    search of the entries for them: 11 against 14 ms of analysis at 1.3k vertices);
    the order, the assembly and the factor are those found from the entries."""
    _, a, _, keys = _jittered_block_matrix()
    found = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    given = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3, node_keys=keys)
    assert np.array_equal(found.order, given.order)
    assert np.array_equal(found.a_dst, given.a_dst)
    found.factor(a.data)
    given.factor(a.data)
    b = np.arange(a.shape[0], dtype=float)
    assert np.array_equal(found.solve(b), given.solve(b))


def _square_node_graph(cells):
    """(ptr, idx, keys, n) of a jittered square's vertex graph (its edges, diagonal
    included): the node graph of a 1-block pattern."""
    from paperpbd.solvers import cholesky as ch

    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 1.0, cells, cells))
    n = sheet.n_vertices
    i, j = sheet.edges[:, 0], sheet.edges[:, 1]
    keys = np.unique(np.concatenate([i * n + j, j * n + i, np.arange(n) * (n + 1)]))
    ptr, idx = ch._csr(keys // n, keys % n, n)
    return ptr, idx, keys, n


def test_a_large_sheet_is_ordered_by_nested_dissection_where_it_costs_less():
    """From DISSECTION_FROM nodes on the order is nested dissection's (on a 10k square,
    30% fewer operations than minimum degree on newton's node graph,
    bench/orderings.py); below, and with no pymetis, minimum degree's."""
    from paperpbd.solvers import cholesky as ch

    ptr, idx, keys, n = _square_node_graph(100)
    assert n >= ch.DISSECTION_FROM
    mmd, nd = ch._min_degree_order(ptr, idx, n), ch.dissection_order(ptr, idx, n)
    assert np.array_equal(np.sort(nd), np.arange(n))
    kept = ch._fill_order(ptr, idx, n)
    assert ch.order_operations(nd, keys, n) < 0.9 * ch.order_operations(mmd, keys, n)
    assert np.array_equal(kept, nd)
    ptr_s, idx_s, _, n_s = _square_node_graph(30)
    assert np.array_equal(ch._fill_order(ptr_s, idx_s, n_s),
                          ch._min_degree_order(ptr_s, idx_s, n_s))


@pytest.mark.parametrize("cells", [12, 60])
def test_the_minimum_degree_order_is_superlus_own(cells):
    """The order is read from SuperLU's incomplete LU (no factorisation to pay for):
    it is the order of its LU, the one scipy's splu applies."""
    from scipy.sparse import csc_matrix

    from paperpbd.solvers import cholesky as ch

    ptr, idx, keys, n = _square_node_graph(cells)
    rows = np.repeat(np.arange(n), np.diff(ptr))
    vals = np.where(rows == idx, np.bincount(rows, minlength=n)[rows] + 1.0, -1.0)
    lu = splu(csc_matrix((vals, idx, ptr), shape=(n, n)), permc_spec="MMD_AT_PLUS_A",
              diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    order = ch._min_degree_order(ptr, idx, n)
    assert np.array_equal(order, np.argsort(lu.perm_c))
    assert not np.array_equal(order, np.arange(n))


def test_with_no_pymetis_the_order_is_minimum_degree(monkeypatch):
    from paperpbd.solvers import cholesky as ch

    ptr, idx, keys, n = _square_node_graph(100)
    monkeypatch.setattr(ch, "pymetis", None)
    assert np.array_equal(ch._fill_order(ptr, idx, n), ch._min_degree_order(ptr, idx, n))


def test_a_dissection_ordered_factorisation_solves():
    """A matrix large enough for nested dissection factors and solves as SuperLU does."""
    from paperpbd.solvers import cholesky as ch

    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 1.0, 90, 90))
    assert sheet.n_vertices >= ch.DISSECTION_FROM
    a = mesh_matrix(sheet)
    a.sort_indices()
    chol = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    chol.factor(a.data)
    b = np.random.default_rng(0).standard_normal(a.shape[0])
    expected = spsolve(a.tocsc(), b)
    assert np.abs(chol.solve(b) - expected).max() <= 1e-8 * np.abs(expected).max()


def test_a_large_factorisation_splits_its_tree_between_two_threads_to_the_same_factor(
        monkeypatch):
    """From PARALLEL_FROM operations on, two sets of whole subtrees are factored side
    by side and the panels above them after: the same arithmetic in the same order per
    panel, so the factor is the one-thread factor to the bit, and its solves are the
    one-thread solves to rounding; a bad pivot in either set, or above them, is still
    refused."""
    import numba as nb

    from paperpbd.solvers import cholesky as ch

    if nb.get_num_threads() < 2:
        pytest.skip("one numba thread: no split")
    sheet = pp.SheetModel(cases.jittered_rectangle(1.0, 1.0, 90, 90))
    a = mesh_matrix(sheet)
    a.sort_indices()
    split = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    assert split.operations >= ch.PARALLEL_FROM
    parent = -np.ones(len(split.ncols), np.int64)
    for p in range(len(split.ncols)):
        parent[split.children[split.children_ptr[p]:split.children_ptr[p + 1]]] = p
    g = split.group
    has_parent = parent >= 0
    # sets 0 and 1 are whole subtrees: a panel's parent is in its own set or above
    assert np.all(np.isin(g[parent[has_parent]], [2]) | (g[parent[has_parent]] == g[has_parent]))
    assert np.all(g[parent[has_parent & (g == 2)]] == 2)
    m, k = split.nrows.astype(float), split.ncols.astype(float)
    work = ch._squares(m) - ch._squares(m - k)
    share = [work[g == t].sum() / work.sum() for t in range(3)]
    assert min(share[:2]) > 0.3 and share[2] < 0.2
    monkeypatch.setattr(ch, "PARALLEL_FROM", np.inf)
    alone = SparseCholesky(a.indptr, a.indices, a.shape[0], block=3)
    assert np.all(alone.group == 0)
    split.factor(a.data)
    alone.factor(a.data)
    assert np.array_equal(split._lx, alone._lx)
    b = np.random.default_rng(1).standard_normal(a.shape[0])
    # the split solve sums the two sets' updates of the rows above them apart
    got, want = split.solve(b), alone.solve(b)
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    assert np.abs(a @ got - b).max() <= 1e-8 * np.abs(b).max()
    for t in range(3):  # a negative pivot in a panel of each set
        first_col = int(np.concatenate([[0], np.cumsum(split.ncols)])[np.flatnonzero(g == t)[0]])
        bad = a.copy()
        row = split.order[first_col]
        bad[row, row] = -1.0
        with pytest.raises(NotPositiveDefinite):
            split.factor(bad.data)


def test_the_split_of_a_tree_keeps_whole_subtrees_and_is_not_made_where_it_gains_little():
    """_split on postordered trees: a chain, or one panel, is not split (no two
    subtrees side by side); two equal subtrees under a light root go one to each set,
    the root above them; a tree whose root holds most of the work is not split; two
    subtrees under a chain longer than SPLIT_OPENINGS are split."""
    from paperpbd.solvers.cholesky import _split

    assert np.array_equal(_split(np.array([-1]), np.array([5.0])), [0])
    chain = np.array([1, 2, 3, -1])
    assert np.array_equal(_split(chain, np.ones(4)), np.zeros(4))
    # panels 0-2 and 3-5 are two subtrees of three (leaves, then their root), 6 the root
    parent = np.array([2, 2, 6, 5, 5, 6, -1])
    work = np.array([1.0, 1.0, 2.0, 1.0, 1.0, 2.0, 0.5])
    group = _split(parent, work)
    assert group[6] == 2
    assert len(set(group[:3])) == 1 and len(set(group[3:6])) == 1
    assert {group[0], group[3]} == {0, 1}
    heavy = work.copy()
    heavy[6] = 20.0
    assert np.array_equal(_split(parent, heavy), np.zeros(7))
    # the two subtrees under a light chain longer than SPLIT_OPENINGS (a separator's
    # columns in PD's scalar tree): a chain's nodes are no choice and cost no opening
    from paperpbd.solvers.cholesky import SPLIT_OPENINGS
    top = 2 * SPLIT_OPENINGS
    long_parent = np.concatenate([parent[:6], 7 + np.arange(top - 1), [-1]])
    long_work = np.concatenate([work[:6], np.full(top, 1e-3)])
    group = _split(long_parent, long_work)
    assert np.all(group[6:] == 2)
    assert {group[0], group[3]} == {0, 1}
