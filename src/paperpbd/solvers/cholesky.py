"""Sparse Cholesky for symmetric positive definite matrices that share one pattern.

Supernodal and multifrontal: the columns of L that share a row structure are one
dense panel, factored by LAPACK / BLAS (scipy's OpenBLAS, called from numba), and each
panel hands its Schur complement up the elimination tree.  Everything that depends
only on the pattern -- the fill-reducing order, the elimination tree, the supernodes,
where each entry of the matrix lands in its front -- is worked out once, in
``SparseCholesky(indptr, indices, n, block)``; ``factor(data)`` then only does
arithmetic.  This is what CHOLMOD does; scikit-sparse, which wraps it, has no wheel,
and SuperLU (scipy's) has no Cholesky, no dense kernels and no reuse of its analysis.

``block`` is the number of unknowns per node (3 for a vertex's x, y, z): the order
and the supernodes are made on the node graph, which is block^2 times smaller.  The
order is SuperLU's minimum degree on that graph (scipy exposes no ordering on its
own), or from DISSECTION_FROM nodes on METIS's nested dissection (pymetis), which
needs fewer operations there (``_fill_order``).  Amalgamation follows CHOLMOD's
default relaxation rule.

A large factorisation runs on two threads (``_split``): two sets of whole subtrees
of the elimination tree side by side, each panel's BLAS on one thread, then the
panels above them.  Each panel's arithmetic and its order are those of one thread,
so the factor is the same to the bit; the split solve sums the two sets' updates of
the rows above them apart (the same to rounding).  Factorisation and solve, one
thread against split, back to back: the 10k shaped cone's matrix (1.3e9 operations)
48-51 and 12 ms against 29-31 and 7.2 ms (in a solve as alone); the 20k jittered
strip's 171-265 and 29-53 ms against 117-189 and 21-36 ms; the 50k strip's 1150-1160
and 140-144 ms against 525-590 and 78-96 ms.
"""

from __future__ import annotations

import heapq

import llvmlite.binding as ll
import numba as nb
import numpy as np
from numba import types
from numba.extending import get_cython_function_address
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import spilu

from paperpbd.core.jit import one_blas_thread

try:
    import pymetis
except ImportError:  # a platform with no wheel: minimum degree alone
    pymetis = None

# LAPACK / BLAS from scipy, as external symbols: numba caches a kernel that calls a
# named symbol (a ctypes pointer would be a "dynamic global" and stop the cache)
for _module, _name in (("cython_lapack", "dpotrf"), ("cython_blas", "dtrsm"),
                       ("cython_blas", "dsyrk"), ("cython_blas", "dgemm")):
    ll.add_symbol(f"paperpbd_{_name}",
                  get_cython_function_address(f"scipy.linalg.{_module}", _name))
_vp = types.voidptr
_dpotrf = types.ExternalFunction("paperpbd_dpotrf", types.void(*[_vp] * 5))
_dtrsm = types.ExternalFunction("paperpbd_dtrsm", types.void(*[_vp] * 11))
_dsyrk = types.ExternalFunction("paperpbd_dsyrk", types.void(*[_vp] * 10))
_dgemm = types.ExternalFunction("paperpbd_dgemm", types.void(*[_vp] * 13))

#: CHOLMOD's relaxed amalgamation (nrelax, zrelax): a child panel joins its parent
#: while the joint panel has at most this many node columns, or its share of explicit
#: zeros is below the bound
RELAX_ALWAYS = 4
RELAX_RULES = ((16, 0.8), (48, 0.1))
RELAX_ANY_SIZE = 0.05
#: from this many nodes on, the order is nested dissection's, below minimum degree's.
#: Operations (the sum of the squared column counts of L) of nested dissection against
#: minimum degree on Gauss-Newton's node graphs (edges and bend links) of jittered
#: Delaunay sheets (``python bench/orderings.py``): 1 x 0.25 strips of 1k, 2k, 4k, 6k,
#: 10k vertices +38%, +32%, +22%, +5%, 0%, of 20k, 30k, 50k -12%, -22%, -25%; the
#: shaped cones of 1.3k and 9.9k +11% and -16%, the squares of 1.1k and 10.2k +5% and
#: -30%; a solve's graph (edges alone) of the shaped 98k cone -42%.  Both orders were
#: made and the cheaper kept until 2026-12-25: above 8000 nodes dissection won or tied
#: on every graph measured, and minimum degree with the comparison cost 0.3-0.4 s at
#: 100k
DISSECTION_FROM = 8000
#: a factorisation of at least this many operations runs on two threads: two sets of
#: whole subtrees of the elimination tree side by side, then the panels above them
#: (``_split``).  Below, the threads' start-up and the imbalance cost more than they save
PARALLEL_FROM = 5e7
#: ``_split`` opens at most this many subtrees with more than one child (or none)
#: looking for a balanced pair of sets
SPLIT_OPENINGS = 256
#: ... and splits only where the split's time is below this fraction of one thread's
SPLIT_WORTH = 0.8


class NotPositiveDefinite(ValueError):
    """The matrix handed to ``factor`` has a non-positive pivot."""


class SparseCholesky:
    """L L^T = P A P^T for SPD matrices with the sparsity pattern (indptr, indices) of
    a full symmetric CSR (or CSC) matrix of size n = nodes x block."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, n: int, block: int = 1,
                 node_keys: np.ndarray | None = None):
        """``node_keys``: the sorted keys I * nodes + J of the node blocks, where the
        caller has them (newton builds its pattern from them); else found here."""
        if n % block:
            raise ValueError(f"matrix size {n} is not a multiple of the block {block}")
        indptr = np.asarray(indptr, np.int64)
        indices = np.asarray(indices, np.int64)
        self.n, self.block = int(n), int(block)
        nodes = n // block
        row_of = np.repeat(np.arange(n), np.diff(indptr))  # each entry's row
        keys = _node_pairs(indptr, indices, row_of, block, nodes) if node_keys is None \
            else np.asarray(node_keys, np.int64)
        graph_ptr, graph_idx = _csr(keys // nodes, keys % nodes, nodes)
        order = _fill_order(graph_ptr, graph_idx, nodes)
        # the order postordered by its elimination tree (same fill, panels contiguous)
        inv = np.empty(nodes, np.int64)
        inv[order] = np.arange(nodes)
        pptr, pidx = _csr(inv[keys // nodes], inv[keys % nodes], nodes)
        post = _postorder(_etree(pptr, pidx))
        order = order[post]
        inv[order] = np.arange(nodes)
        pptr, pidx = _csr(inv[keys // nodes], inv[keys % nodes], nodes)
        parent = _etree(pptr, pidx)
        lp, li = _l_pattern(pptr, pidx, parent)
        first, sparent = _supernodes(parent, lp)
        node_rows_ptr, node_rows = _panel_rows(first, lp, li)
        b = self.block
        # unknown-level panels: a node r becomes rows b r .. b r + b - 1
        self.rows_ptr = b * node_rows_ptr
        self.rows = (b * node_rows[:, None] + np.arange(b)[None, :]).ravel()
        self.ncols = b * np.diff(first)
        self.nrows = np.diff(self.rows_ptr)
        self.l_ptr = np.concatenate([[0], np.cumsum(self.nrows * self.ncols)])
        self.children_ptr, self.children = _children(sparent)
        self.rel_ptr, self.rel = _relative_rows(self.rows_ptr, self.rows, self.ncols,
                                                self.children_ptr, self.children, n)
        self.order = (b * order[:, None] + np.arange(b)[None, :]).ravel()  # new -> old
        inv_dof = np.empty(n, np.int64)
        inv_dof[self.order] = np.arange(n)
        col_of = np.repeat(np.arange(len(self.ncols)), self.ncols)  # panel of each column
        self.a_ptr, self.a_src, self.a_dst = _assembly_map(
            indptr, indices, row_of, inv_dof, col_of,
            self.rows_ptr, self.rows, b * first[:-1], n)
        self.nnz = int(self.l_ptr[-1])
        # sum over the unknowns' columns of their squared counts: panel s's k columns
        # count m, m - 1, ..., m - k + 1
        m, k = self.nrows.astype(np.float64), self.ncols.astype(np.float64)
        panel_operations = _squares(m) - _squares(m - k)
        self.operations = float(panel_operations.sum())
        self.group = _split(sparent, panel_operations) \
            if self.operations >= PARALLEL_FROM and nb.get_num_threads() > 1 \
            else np.zeros(len(self.ncols), np.int64)
        n_groups = int(self.group.max()) + 1 if len(self.group) else 1
        most, at = _stack_size(self.nrows, self.ncols, self.children_ptr, self.children,
                               self.group, n_groups)
        # what the factorisation and a solve cost on their critical path, the panels
        # above plus the larger set where split (hybrid's work clock)
        entries = (self.nrows * self.ncols).astype(np.float64)
        self.path_operations, self.path_entries = (
            float(v[self.group == 2].sum() + max(v[self.group == 0].sum(),
                                                 v[self.group == 1].sum()))
            for v in (panel_operations, entries))
        bases = np.concatenate([[0], np.cumsum(most)])
        self._at = at + bases[self.group]
        self.stack_size = int(bases[-1])
        self.split = bool((self.group == 1).any())
        self._members, self._members_ptr = _by_group(self.group)
        self._lx = np.empty(self.nnz)
        square = (self.nrows ** 2).astype(np.int64)
        self._front = np.empty(int(square.max()) if len(square) else 0)
        self._front1 = np.empty(int(square[self.group == 1].max()) if self.split else 0)
        self._stack = np.empty(max(self.stack_size, 1))
        # each set's panels' own rows (their columns), for the split solve's merge
        self._own, self._own_ptr = _by_group(np.repeat(self.group, self.ncols))
        self.factored = False

    def factor(self, data: np.ndarray) -> None:
        """Numeric factorisation of the matrix with these values (the pattern's order);
        raises NotPositiveDefinite."""
        self.factored = False
        data = np.ascontiguousarray(data, dtype=np.float64)
        common = (data, self.a_ptr, self.a_src, self.a_dst, self.nrows, self.ncols,
                  self.l_ptr, self.children_ptr, self.children, self.rel_ptr, self.rel,
                  self._lx)
        with one_blas_thread():
            if self.split:
                bad = _factor_split(*common, self._front, self._front1, self._stack,
                                    self._at, self._members_ptr, self._members)
            else:
                bad = _factor_group(*common, self._front, self._stack, self._at,
                                    self._members)
        if bad:
            raise NotPositiveDefinite(f"pivot block {bad - 1} is not positive definite")
        self.factored = True

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b for b of shape (n,) or (n, k) (a new array)."""
        if not self.factored:
            raise RuntimeError("factor() has not succeeded on this pattern")
        b = np.asarray(b, dtype=np.float64)
        x = np.ascontiguousarray(b.reshape(self.n, -1)[self.order])
        with one_blas_thread():
            if self.split:
                _solve_split(self._lx, self.l_ptr, self.nrows, self.ncols, self.rows_ptr,
                             self.rows, x, self._members_ptr, self._members,
                             self._own_ptr, self._own)
            else:
                _solve(self._lx, self.l_ptr, self.nrows, self.ncols, self.rows_ptr,
                       self.rows, x)
        out = np.empty_like(x)
        out[self.order] = x
        return out.reshape(b.shape)

    __call__ = solve


def _split(sparent: np.ndarray, work: np.ndarray) -> np.ndarray:
    """Each panel's group: 0 or 1 (two sets of whole subtrees, to be factored side by
    side) or 2 (the panels above them, after).  The subtrees are found by opening the
    largest one from the roots down, each time sharing the open subtrees between the
    two sets largest first; the split kept is the one whose time, the panels above plus
    the larger set, is least.  Panels are postordered: a subtree is the range of
    panels up to its root."""
    ns = len(sparent)
    sparent = np.asarray(sparent, np.int64)
    sub, size = _subtree_sums(sparent, work.astype(np.float64))
    # each panel's children, in increasing order: kids[kids_ptr[p]:kids_ptr[p + 1]]
    kids = np.argsort(sparent, kind="stable")
    kids_ptr = np.searchsorted(sparent[kids], np.arange(ns + 1))
    total = float(work.sum())
    frontier = [(-sub[r], r) for r in np.flatnonzero(sparent < 0)]
    heapq.heapify(frontier)
    above, best = 0.0, (np.inf, None)
    openings = 0
    while openings < SPLIT_OPENINGS:
        bins, sets = [0.0, 0.0], ([], [])
        for w, r in sorted(frontier):  # largest first, each to the lighter set
            t = int(bins[1] < bins[0])
            bins[t] -= w
            sets[t].append(r)
        if above + max(bins) < best[0]:
            best = (above + max(bins), sets)
        if not frontier or -frontier[0][0] < 0.02 * total or above > best[0]:
            break
        _, r = heapq.heappop(frontier)
        above += float(work[r])
        # a chain (one child) is not a choice: PD's scalar tree has a column for each
        # node of a separator (316 on the 100k square's top one), where a panel tree
        # has one panel
        openings += kids_ptr[r + 1] - kids_ptr[r] != 1
        for c in kids[kids_ptr[r]:kids_ptr[r + 1]]:
            heapq.heappush(frontier, (-sub[c], int(c)))
    if not best[0] < SPLIT_WORTH * total:
        return np.zeros(ns, np.int64)
    group = np.full(ns, 2, np.int64)
    for t, roots in enumerate(best[1]):
        for r in roots:
            group[r - size[r] + 1: r + 1] = t
    return group


@nb.njit(cache=True)
def _subtree_sums(sparent, work):
    """(each panel's subtree work, its subtree's panel count), panels postordered
    (children before parents)."""
    sub = work.copy()
    size = np.ones(len(sparent), np.int64)
    for s in range(len(sparent)):
        p = sparent[s]
        if p >= 0:
            sub[p] += sub[s]
            size[p] += size[s]
    return sub, size


def _by_group(group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(items in increasing order within each group 0, 1, 2, the groups' CSR
    pointers)."""
    items = np.argsort(group, kind="stable")
    return items, np.searchsorted(group[items], np.arange(4))


def _squares(x: np.ndarray) -> np.ndarray:
    """1^2 + 2^2 + ... + x^2."""
    return x * (x + 1.0) * (2.0 * x + 1.0) / 6.0


def block_csr(node_ptr: np.ndarray, node_cols: np.ndarray, block: int) \
        -> tuple[np.ndarray, np.ndarray]:
    """The unknowns' sorted CSR (indptr, indices) of a pattern of full block x block
    blocks, given as the nodes' sorted CSR: row b I + a holds b deg(I) columns."""
    node_ptr, node_cols = np.asarray(node_ptr, np.int64), np.asarray(node_cols, np.int64)
    deg = np.diff(node_ptr)
    lengths = np.repeat(deg, block)  # blocks in each unknown's row
    indptr = np.concatenate([[0], np.cumsum(block * lengths)])
    order = np.arange(int(lengths.sum())) \
        + np.repeat(np.repeat(node_ptr[:-1], block) - np.cumsum(lengths) + lengths, lengths)
    indices = (block * node_cols[order])[:, None] + np.arange(block)[None, :]
    return indptr, indices.ravel()


def _node_pairs(indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray, block: int,
                nodes: int) -> np.ndarray:
    """Sorted keys I * nodes + J of the blocks the entries touch.  A sorted pattern of
    full blocks (newton's) has them at its entries (b I, b J), found with no sort (a
    10k strip's 962k entries: 40 ms); any other pattern has them sorted out of every
    entry's."""
    first = (rows % block == 0) & (indices % block == 0)
    keys = rows[first] // block * nodes + indices[first] // block
    if block > 1 and keys.size * block * block == indices.size:
        ptr = np.concatenate([[0], np.cumsum(np.bincount(keys // nodes, minlength=nodes))])
        full_ptr, full_idx = block_csr(ptr, keys % nodes, block)
        if np.array_equal(full_ptr, indptr) and np.array_equal(full_idx, indices):
            return keys
    return np.unique(rows // block * nodes + indices // block)


def _csr(rows: np.ndarray, cols: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted CSR pattern of distinct (row, col) pairs (sorted, not made unique: a 10k
    strip's node graph sorts in 8 ms, np.unique took 55 ms)."""
    key = np.sort(rows.astype(np.int64) * n + cols)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(key // n, minlength=n))])
    return ptr.astype(np.int64), (key % n).astype(np.int64)


def _fill_order(ptr: np.ndarray, idx: np.ndarray, n: int) -> np.ndarray:
    """Old node at each new position: minimum degree, from DISSECTION_FROM nodes on
    nested dissection (where pymetis is installed)."""
    if n < DISSECTION_FROM or pymetis is None:
        return _min_degree_order(ptr, idx, n)
    return dissection_order(ptr, idx, n)


def dissection_order(ptr: np.ndarray, idx: np.ndarray, n: int) -> np.ndarray:
    """Old node at each new position: METIS's multilevel nested dissection of the
    graph (its CSR pattern, the diagonal dropped; METIS's fixed seed: one answer)."""
    rows = np.repeat(np.arange(n), np.diff(ptr))
    off = rows != idx
    adj_ptr = np.concatenate([[0], np.cumsum(np.bincount(rows[off], minlength=n))])
    perm, _ = pymetis.nested_dissection(adjacency=pymetis.CSRAdjacency(adj_ptr, idx[off]))
    return np.asarray(perm, np.int64)


def order_operations(order: np.ndarray, keys: np.ndarray, n: int) -> float:
    """The sum of the squared column counts of L in ``order`` (old node at each new
    position), for the node graph of the sorted keys I * n + J: what a factorisation
    costs, up to the block's constant."""
    inv = np.empty(n, np.int64)
    inv[order] = np.arange(n)
    ptr, idx = _csr(inv[keys // n], inv[keys % n], n)
    lp, _ = _l_pattern(ptr, idx, _etree(ptr, idx))
    return float((np.diff(lp).astype(np.float64) ** 2).sum())


def _min_degree_order(ptr: np.ndarray, idx: np.ndarray, n: int) -> np.ndarray:
    """Old node at each new position: SuperLU's minimum degree on A + A^T, run on the
    graph's Laplacian plus the identity (positive definite, so no pivoting moves it).

    scipy offers SuperLU's order only with a factorisation after it.  Its incomplete
    LU, dropping every entry it may, orders the columns as its LU does (the same
    preorder: tests/test_cholesky.py) and costs less than half as much (the 10k cone's
    node graph: 20 against 42 ms, of which the order is about 10)."""
    if n <= 1:
        return np.arange(n)
    rows = np.repeat(np.arange(n), np.diff(ptr))
    degree = np.bincount(rows, minlength=n)
    vals = np.where(rows == idx, degree[rows] + 1.0, -1.0)
    m = csc_matrix((vals, idx, ptr), shape=(n, n))
    lu = spilu(m, drop_tol=np.inf, fill_factor=1.0, permc_spec="MMD_AT_PLUS_A",
               diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.argsort(lu.perm_c)


@nb.njit(cache=True)
def _etree(ptr, idx):
    """Elimination tree of a symmetric pattern (Liu's algorithm, path compression)."""
    n = len(ptr) - 1
    parent = -np.ones(n, np.int64)
    ancestor = -np.ones(n, np.int64)
    for i in range(n):
        for p in range(ptr[i], ptr[i + 1]):
            r = idx[p]
            if r >= i:
                continue
            while ancestor[r] != -1 and ancestor[r] != i:
                t = ancestor[r]
                ancestor[r] = i
                r = t
            if ancestor[r] == -1:
                ancestor[r] = i
                parent[r] = i
    return parent


@nb.njit(cache=True)
def _postorder(parent):
    """Nodes in a depth-first postorder of the forest, children in increasing order."""
    n = len(parent)
    head = -np.ones(n, np.int64)
    nxt = -np.ones(n, np.int64)
    for j in range(n - 1, -1, -1):
        p = parent[j]
        if p >= 0:
            nxt[j] = head[p]
            head[p] = j
    post = np.empty(n, np.int64)
    stack = np.empty(n, np.int64)
    k = 0
    for root in range(n):
        if parent[root] != -1:
            continue
        top = 0
        stack[0] = root
        while top >= 0:
            j = stack[top]
            c = head[j]
            if c == -1:
                top -= 1
                post[k] = j
                k += 1
            else:
                head[j] = nxt[c]
                top += 1
                stack[top] = c
    return post


@nb.njit(cache=True)
def _l_pattern(ptr, idx, parent):
    """Column pattern of L (CSC, rows sorted, diagonal first) from row subtrees."""
    n = len(ptr) - 1
    count = np.ones(n, np.int64)
    mark = -np.ones(n, np.int64)
    for sweep in range(2):
        if sweep == 1:
            lp = np.zeros(n + 1, np.int64)
            lp[1:] = np.cumsum(count)
            li = np.empty(lp[n], np.int64)
            fill = lp[:-1].copy()
            for j in range(n):
                li[fill[j]] = j
                fill[j] += 1
            mark[:] = -1
        for i in range(n):  # rows in increasing order: each column's rows come sorted
            mark[i] = i
            for p in range(ptr[i], ptr[i + 1]):
                k = idx[p]
                if k >= i:
                    continue
                while mark[k] != i:  # i is an ancestor of k: the walk ends there
                    if sweep == 0:
                        count[k] += 1
                    else:
                        li[fill[k]] = i
                        fill[k] += 1
                    mark[k] = i
                    k = parent[k]
    return lp, li


@nb.njit(cache=True)
def _supernodes(parent, lp):
    """First column of each relaxed supernode (and n at the end), and each supernode's
    parent (-1 at a root)."""
    n = len(parent)
    count = lp[1:] - lp[:-1]
    nchild = np.zeros(n, np.int64)
    for j in range(n):
        if parent[j] >= 0:
            nchild[parent[j]] += 1
    # fundamental supernodes: a chain of columns whose structures nest exactly
    sn_of = np.empty(n, np.int64)
    s = -1
    for j in range(n):
        if j > 0 and parent[j - 1] == j and count[j - 1] == count[j] + 1 and nchild[j] == 1:
            sn_of[j] = s
        else:
            s += 1
            sn_of[j] = s
    ns = s + 1
    first = np.empty(ns, np.int64)
    ncols = np.zeros(ns, np.int64)
    nz = np.zeros(ns, np.float64)
    for j in range(n - 1, -1, -1):
        first[sn_of[j]] = j
    for j in range(n):
        ncols[sn_of[j]] += 1
        nz[sn_of[j]] += count[j]
    sparent = -np.ones(ns, np.int64)
    noff = np.empty(ns, np.int64)
    for s in range(ns):
        last = first[s] + ncols[s] - 1
        noff[s] = count[last] - 1
        if parent[last] >= 0:
            sparent[s] = sn_of[parent[last]]
    # relaxed amalgamation: a child whose columns end where its parent's begin joins it
    into = np.arange(ns)
    for s in range(ns):  # children before parents
        p = sparent[s]
        if p < 0 or first[s] + ncols[s] != first[p]:
            continue
        nc = ncols[s] + ncols[p]
        dense = nc * (nc + 1) / 2 + nc * noff[p]
        zeros = 1.0 - (nz[s] + nz[p]) / dense
        if (nc <= RELAX_ALWAYS or zeros < RELAX_ANY_SIZE
                or (nc <= RELAX_RULES[0][0] and zeros < RELAX_RULES[0][1])
                or (nc <= RELAX_RULES[1][0] and zeros < RELAX_RULES[1][1])):
            first[p] = first[s]
            ncols[p] = nc
            nz[p] += nz[s]
            into[s] = p
    kept = 0
    for s in range(ns):
        if into[s] == s:
            kept += 1
    out_first = np.empty(kept + 1, np.int64)
    new_id = -np.ones(ns, np.int64)
    k = 0
    for s in range(ns):
        if into[s] == s:
            out_first[k] = first[s]
            new_id[s] = k
            k += 1
    out_first[kept] = n
    out_parent = -np.ones(kept, np.int64)
    for s in range(ns):
        if into[s] != s:
            continue
        p = sparent[s]
        while p >= 0 and into[p] != p:
            p = into[p]
        if p >= 0:
            out_parent[new_id[s]] = new_id[p]
    return out_first, out_parent


@nb.njit(cache=True)
def _panel_rows(first, lp, li):
    """Sorted rows of each panel: the union of its columns' patterns."""
    ns = len(first) - 1
    n = len(lp) - 1
    mark = -np.ones(n, np.int64)
    ptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        c = 0
        for j in range(first[s], first[s + 1]):
            for p in range(lp[j], lp[j + 1]):
                if mark[li[p]] != s:
                    mark[li[p]] = s
                    c += 1
        ptr[s + 1] = ptr[s] + c
    rows = np.empty(ptr[ns], np.int64)
    mark[:] = -1
    for s in range(ns):
        c = ptr[s]
        for j in range(first[s], first[s + 1]):
            for p in range(lp[j], lp[j + 1]):
                if mark[li[p]] != s:
                    mark[li[p]] = s
                    rows[c] = li[p]
                    c += 1
        rows[ptr[s]:ptr[s + 1]] = np.sort(rows[ptr[s]:ptr[s + 1]])
    return ptr, rows


@nb.njit(cache=True)
def _children(sparent):
    """Each supernode's children, in increasing order (CSR)."""
    ns = len(sparent)
    ptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        if sparent[s] >= 0:
            ptr[sparent[s] + 1] += 1
    ptr = np.cumsum(ptr)
    fill = ptr[:-1].copy()
    out = np.empty(ptr[ns], np.int64)
    for s in range(ns):
        p = sparent[s]
        if p >= 0:
            out[fill[p]] = s
            fill[p] += 1
    return ptr, out


@nb.njit(cache=True)
def _relative_rows(rows_ptr, rows, ncols, children_ptr, children, n):
    """Where each row of a child's update lands in its parent's front."""
    ns = len(ncols)
    rel_ptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        rel_ptr[s + 1] = rel_ptr[s] + (rows_ptr[s + 1] - rows_ptr[s] - ncols[s])
    rel = np.empty(rel_ptr[ns], np.int64)
    pos = np.empty(n, np.int64)
    for p in range(ns):
        for a in range(rows_ptr[p], rows_ptr[p + 1]):
            pos[rows[a]] = a - rows_ptr[p]
        for ci in range(children_ptr[p], children_ptr[p + 1]):
            c = children[ci]
            start = rows_ptr[c] + ncols[c]
            for a in range(start, rows_ptr[c + 1]):
                rel[rel_ptr[c] + a - start] = pos[rows[a]]
    return rel_ptr, rel


@nb.njit(cache=True)
def _assembly_map(indptr, indices, row_of, inv, col_of, rows_ptr, rows, first_col, n):
    """For each panel, the entries of A's lower triangle that it takes: their index in
    the data array and their place in the (column-major) front."""
    ns = len(first_col)
    count = np.zeros(ns + 1, np.int64)
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            r, c = inv[i], inv[indices[p]]
            if r >= c:
                count[col_of[c] + 1] += 1
    ptr = np.cumsum(count)
    src = np.empty(ptr[ns], np.int64)
    fill = ptr[:-1].copy()
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            r, c = inv[i], inv[indices[p]]
            if r >= c:
                s = col_of[c]
                src[fill[s]] = p
                fill[s] += 1
    dst = np.empty(ptr[ns], np.int64)
    pos = np.empty(n, np.int64)
    for s in range(ns):
        m = rows_ptr[s + 1] - rows_ptr[s]
        for a in range(rows_ptr[s], rows_ptr[s + 1]):
            pos[rows[a]] = a - rows_ptr[s]
        for e in range(ptr[s], ptr[s + 1]):
            p = src[e]
            r, c = inv[row_of[p]], inv[indices[p]]
            dst[e] = pos[r] + (c - first_col[s]) * m
    return ptr, src, dst


@nb.njit(cache=True)
def _stack_size(nrows, ncols, children_ptr, children, group, n_groups):
    """Most floats each group's update stack holds at once in ``_factor_group``'s
    order, and each panel's update's place in its group's stack."""
    ns = len(nrows)
    at = np.empty(ns, np.int64)
    sp = np.zeros(n_groups, np.int64)
    most = np.zeros(n_groups, np.int64)
    for s in range(ns):
        g = group[s]
        for ci in range(children_ptr[s], children_ptr[s + 1]):
            if group[children[ci]] == g:
                sp[g] = at[children[ci]]
                break
        u = nrows[s] - ncols[s]
        at[s] = sp[g]
        sp[g] += u * u
        most[g] = max(most[g], sp[g])
    return most, at


@nb.njit(cache=True)
def _factor_group(data, a_ptr, a_src, a_dst, nrows, ncols, l_ptr, children_ptr, children,
                  rel_ptr, rel, lx, front, stack, at, members):
    """Multifrontal numeric factorisation of the panels ``members`` (increasing, one
    group's), each child's update read at ``at`` in the shared stack, a child of
    another group's included; 0, or 1 + the panel with a bad pivot."""
    lower = np.array([ord("L")], np.uint8)
    right = np.array([ord("R")], np.uint8)
    trans = np.array([ord("T")], np.uint8)
    notrans = np.array([ord("N")], np.uint8)
    one = np.ones(1)
    minus = -np.ones(1)
    dims = np.zeros(3, np.int32)
    info = np.zeros(1, np.int32)
    for s in members:
        m, k = nrows[s], ncols[s]
        u = m - k
        front[:m * m] = 0.0
        for e in range(a_ptr[s], a_ptr[s + 1]):
            front[a_dst[e]] += data[a_src[e]]
        for ci in range(children_ptr[s], children_ptr[s + 1]):
            c = children[ci]
            uc = nrows[c] - ncols[c]
            base = at[c]
            r0 = rel_ptr[c]
            for b in range(uc):
                col = rel[r0 + b] * m
                for a in range(b, uc):
                    front[rel[r0 + a] + col] += stack[base + a + b * uc]
        dims[0] = k
        dims[1] = m
        dims[2] = u
        _dpotrf(lower.ctypes, dims[0:].ctypes, front.ctypes, dims[1:].ctypes, info.ctypes)
        if info[0] != 0:
            return s + 1
        if u > 0:
            below = front[k:]
            _dtrsm(right.ctypes, lower.ctypes, trans.ctypes, notrans.ctypes,
                   dims[2:].ctypes, dims[0:].ctypes, one.ctypes, front.ctypes,
                   dims[1:].ctypes, below.ctypes, dims[1:].ctypes)
            schur = front[k + k * m:]
            _dsyrk(lower.ctypes, notrans.ctypes, dims[2:].ctypes, dims[0:].ctypes,
                   minus.ctypes, below.ctypes, dims[1:].ctypes, one.ctypes,
                   schur.ctypes, dims[1:].ctypes)
        lx[l_ptr[s]:l_ptr[s + 1]] = front[:m * k]
        sp = at[s]
        for b in range(u):
            col = k + (k + b) * m
            for a in range(b, u):
                stack[sp + a + b * u] = front[a + col]
    return 0


@nb.njit(cache=True, parallel=True)
def _factor_split(data, a_ptr, a_src, a_dst, nrows, ncols, l_ptr, children_ptr, children,
                  rel_ptr, rel, lx, front0, front1, stack, at, members_ptr, members):
    """``_factor_group`` on groups 0 and 1 (whole subtrees) side by side, then on
    group 2 (the panels above them)."""
    bad = np.zeros(2, np.int64)
    for t in nb.prange(2):
        bad[t] = _factor_group(data, a_ptr, a_src, a_dst, nrows, ncols, l_ptr,
                               children_ptr, children, rel_ptr, rel, lx,
                               front0 if t == 0 else front1, stack, at,
                               members[members_ptr[t]:members_ptr[t + 1]])
    if bad[0] or bad[1]:
        return max(bad[0], bad[1])
    return _factor_group(data, a_ptr, a_src, a_dst, nrows, ncols, l_ptr, children_ptr,
                         children, rel_ptr, rel, lx, front0, stack, at,
                         members[members_ptr[2]:members_ptr[3]])


@nb.njit(cache=True)
def _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, members, forward):
    """One sweep of x = L^-T L^-1 x (x permuted, (n, nrhs)) over the panels
    ``members`` in their given order, with BLAS: the forward one L^-1 (increasing
    panels), the backward one L^-T (decreasing)."""
    nrhs = x.shape[1]
    most = 0
    for s in members:
        most = max(most, nrows[s])
    work = np.empty(most * nrhs)
    lower = np.array([ord("L")], np.uint8)
    trans = np.array([ord("T")], np.uint8)
    notrans = np.array([ord("N")], np.uint8)
    one = np.ones(1)
    minus = -np.ones(1)
    dims = np.zeros(4, np.int32)  # k, nrhs, m, u
    for s in members:
        m, k, r0 = nrows[s], ncols[s], rows_ptr[s]
        u = m - k
        panel = lx[l_ptr[s]:]
        below = panel[k:]
        for a in range(m):  # gather this panel's rows, column-major (m, nrhs)
            for t in range(nrhs):
                work[a + t * m] = x[rows[r0 + a], t]
        rest = work[k:]
        dims[0], dims[1], dims[2], dims[3] = k, nrhs, m, u
        if forward:  # L11 y = b1, then b2 -= L21 y
            _dtrsm(lower.ctypes, lower.ctypes, notrans.ctypes, notrans.ctypes,
                   dims[0:].ctypes, dims[1:].ctypes, one.ctypes, panel.ctypes,
                   dims[2:].ctypes, work.ctypes, dims[2:].ctypes)
            if u > 0:
                _dgemm(notrans.ctypes, notrans.ctypes, dims[3:].ctypes, dims[1:].ctypes,
                       dims[0:].ctypes, minus.ctypes, below.ctypes, dims[2:].ctypes,
                       work.ctypes, dims[2:].ctypes, one.ctypes, rest.ctypes,
                       dims[2:].ctypes)
            top = m
        else:  # y1 -= L21^T x2, then L11^T x1 = y1
            if u > 0:
                _dgemm(trans.ctypes, notrans.ctypes, dims[0:].ctypes, dims[1:].ctypes,
                       dims[3:].ctypes, minus.ctypes, below.ctypes, dims[2:].ctypes,
                       rest.ctypes, dims[2:].ctypes, one.ctypes, work.ctypes,
                       dims[2:].ctypes)
            _dtrsm(lower.ctypes, lower.ctypes, trans.ctypes, notrans.ctypes,
                   dims[0:].ctypes, dims[1:].ctypes, one.ctypes, panel.ctypes,
                   dims[2:].ctypes, work.ctypes, dims[2:].ctypes)
            top = k
        for a in range(top):
            for t in range(nrhs):
                x[rows[r0 + a], t] = work[a + t * m]


@nb.njit(cache=True)
def _solve(lx, l_ptr, nrows, ncols, rows_ptr, rows, x):
    """x = L^-T L^-1 x in place (x permuted, (n, nrhs)), panel by panel."""
    members = np.arange(len(nrows))
    _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, members, True)
    _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, members[::-1], False)


@nb.njit(cache=True, parallel=True)
def _solve_split(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, members_ptr, members,
                 own_ptr, own):
    """``_solve`` with the factor's split: the forward sweep of sets 0 and 1 side by
    side, each on its own copy of x (both update the rows of the panels above them,
    ``own`` set 2's), then above; the backward sweep above, then the two sets side by
    side (each writes its own panels' rows, ``own`` sets 0 and 1's, and reads those
    above)."""
    copies = np.empty((2, x.shape[0], x.shape[1]))
    for t in nb.prange(2):
        copies[t] = x
        _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, copies[t],
                     members[members_ptr[t]:members_ptr[t + 1]], True)
    nrhs = x.shape[1]
    for t in range(2):
        for r in own[own_ptr[t]:own_ptr[t + 1]]:
            for c in range(nrhs):
                x[r, c] = copies[t, r, c]
    for r in own[own_ptr[2]:own_ptr[3]]:
        for c in range(nrhs):
            x[r, c] = copies[0, r, c] + copies[1, r, c] - x[r, c]
    above = members[members_ptr[2]:members_ptr[3]]
    _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, above, True)
    _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x, above[::-1], False)
    for t in nb.prange(2):
        _solve_sweep(lx, l_ptr, nrows, ncols, rows_ptr, rows, x,
                     members[members_ptr[t]:members_ptr[t + 1]][::-1], False)
