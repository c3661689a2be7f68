"""A fixed sparse factorisation whose solves run in numba.

PD back-substitutes with the same matrix at every step.  Its matrix is symmetric
positive definite, and SuperLU factors it with a symmetric ordering and no pivoting,
so U = D L^T: the solves run on L and D alone (half the factor's memory), the
forward sweep scattering down L's columns and the backward one gathering along them,
for x, y and z together.  Against the same sweeps on L and U (the kernel before
this one) on the PD matrix of the benchmark's 10k point drag (``python
bench/factorisations.py``, shared AMD EPYC, 2026-12-22, medians of 50): isometric
energy (L 535k nonzeros) 2.0 against 3.0 ms; bend links (222k) see the benchmark.
(Our supernodal Cholesky's BLAS panels took 4.5 ms: three right-hand sides are too
few for dense kernels to pay for their calls.)

On large sheets a solve runs on two threads (SPLIT_FROM, ``_split_columns``): METIS's
nested dissection orders the matrix, and L's elimination tree is cut into two sets
of whole subtrees (cholesky.py's ``_split``) whose sweeps run side by side, the
columns above them after (before them, going back).  The 100k strips of the
benchmark, one thread against split (``python bench/factorisations.py``, calls
alternating, 2026-12-25): the edge drag 13.3 -> 10.0 ms a solve, the point drag 17.0
-> 12.0 ms, its isometric twin 45.5 -> 29.2 ms; in the drags' frames (one process, the
two factors of the same matrix swapped frame by frame) 13.5 -> 9.9, 21.5 -> 12.5 and
50.1 -> 28.6 ms.  The dissection's factor has 9-15% fewer entries (3.51M -> 3.20M,
9.15M -> 7.75M); a factorisation takes 0.69 -> 0.95 s (METIS 0.46 s).  PD makes the
sheet's dissection once and gives each grab set its free rows (pd.py ``_free_order``):
a new grab set's factorisation then takes 0.35-0.43 s, not 0.78-0.81 s.

The sweeps stream L from memory (the 10k isometric factor's 535k entries are 8.6 MB at
16 bytes an entry, past what this shared machine's cache holds), so L is kept in 32
bits, its row indices and (SINGLE_PIVOT) its values: 8 bytes an entry, the sums in
double precision.  A solve is then as exact as single precision (about 1e-7 of the
solution): PD's steps solve for the force at their iterate, not for the positions
(pd.py), so their fixed point is the matrix's own whatever the factor's rounding.
Medians of blocks alternating in one process (``/tmp`` scripts, 2026-12-25), 64-bit
against 32-bit indices: the 10k point drag's factor 1.36 -> 1.05 ms a solve, its
isometric twin 6.18 -> 5.55, the edge drag 0.46 -> 0.43; at 100k (split) 22.4 -> 20.5,
48.9 -> 42.5 and 19.0 -> 16.9 ms.  Then double against single-precision values (a
slower minute): 10k 1.03 -> 0.99, 8.49 -> 6.99, 0.78 -> 0.78 ms; 100k 27.4 -> 23.4,
48.4 -> 37.7, 16.3 -> 13.5 ms.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.sparse.linalg import splu

from paperpbd.core.jit import FASTMATH
from paperpbd.solvers.cholesky import _postorder, _split, dissection_order, pymetis

#: from this many unknowns on, PD's factor is split between two threads (``Factor``).
#: A solve, one thread against split (the point drag's PD matrix on jittered strips,
#: medians of blocks alternating in one process, 2026-12-25): 10k 0.85 / 0.75 ms, 20k
#: 1.22 / 1.41, 30k 2.16 / 2.12, 50k 5.1 / 3.0, 100k 14.9-20.5 / 11.0-12.2 ms; the
#: dissection and the split cost 0.07-0.1 s more at 10k-30k, 0.2-0.3 s at 50k-100k
SPLIT_FROM = 40000
#: L's values are kept in single precision unless a pivot is under this fraction of the
#: largest: a piece held by nothing but PD's proximal term (pd.py PROXIMAL) has its
#: translations at a pivot of 1e-6 to 1e-5 of the largest, and a single-precision
#: solve moved them (a free 1k sheet's centre 1.9e-4 of its size in 100 PD steps,
#: against 4e-12 in double precision); a sheet held at its ends has every pivot within
#: 0.13 of the largest
SINGLE_PIVOT = 1e-4


def symmetric_lu(a):
    """SuperLU of a symmetric positive definite matrix (CSC): a symmetric ordering and
    no pivoting, so that L and U keep the matrix's symmetry and fill."""
    return splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options={"SymmetricMode": True})


class Factor:
    """A = P^T L D L^T P from SuperLU's A = Pr^T L U Pc^T (scipy's convention) of a
    symmetric positive definite A, where Pr = Pc and U = D L^T; ``solve(b)`` for (n, 3)
    b.  Where SuperLU did pivot (A not positive definite), SuperLU's own solve.

    From SPLIT_FROM unknowns on (and with two threads and METIS), A is ordered by
    nested dissection and L's columns renumbered so that two sets of whole subtrees
    of its elimination tree (cholesky.py ``_split``) come first, then the columns
    above them: each set's part of a sweep runs on a thread of its own."""

    def __init__(self, a, dissection: np.ndarray | None = None):
        """``dissection``: a nested dissection of a's pattern made elsewhere (PD's: the
        sheet's, in its free vertices' rows), used where the split applies."""
        n = a.shape[0]
        self.shape = a.shape
        self._ldl = None
        # the nested dissection a was ordered by before SuperLU, where it was (also for a
        # refactorisation of the same pattern)
        self.dissection = None
        self.split = None  # (the sets' column bounds (4,), each column's first row above)
        order = None
        if splits(n):
            order = nested_dissection(a) if dissection is None else dissection
        if order is not None:
            a = a[order][:, order].tocsc()
            self.dissection = order
        lu = symmetric_lu(a) if order is None else splu(
            a, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        self.superlu = lu  # the fallback, and the benchmark's comparison
        lower = lu.L  # SuperLU makes a new matrix at every access (1.2 ms at 10k vertices)
        # a factorisation's cost, the sum of the squared column counts of L (hybrid.py
        # prices Gauss-Newton's by it before that one exists)
        self.operations = float((np.diff(lower.indptr).astype(np.float64) ** 2).sum())
        if not np.array_equal(lu.perm_r, lu.perm_c):
            self.nnz = self.path_nnz = lower.nnz + lu.U.nnz
            return
        lower = lower.tocsc()
        lower.sort_indices()
        ldl = [lower.indptr.astype(np.int64), lower.indices.astype(np.int64), lower.data,
               1.0 / lu.U.diagonal(), lu.perm_r.astype(np.int64)]  # perm: each unknown's column
        if order is not None:
            *ldl, self.split = _split_columns(*ldl)
            perm = np.empty(n, np.int64)
            perm[order] = ldl[4]  # the original unknowns' columns
            ldl[4] = perm
        self.nnz = len(ldl[1])
        # a solve's entries on its critical path, the columns above plus the larger set
        # where split (hybrid's work clock)
        self.path_nnz = self.nnz if self.split is None else _path_entries(ldl[0], self.split[0])
        # L's row indices in 32 bits, and its values where no pivot is under SINGLE_PIVOT
        # of the largest: the sweeps stream L from memory (module docstring)
        ldl[1] = ldl[1].astype(np.int32)
        pivots = 1.0 / ldl[3]
        if pivots.min() > SINGLE_PIVOT * pivots.max():
            ldl[2] = ldl[2].astype(np.float32)
        self._ldl = tuple(ldl)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b, b (n, 3) float64 (a new array), to single precision where
        the solve runs on L (module docstring), to double on SuperLU's."""
        if self._ldl is None:
            b = np.asarray(b, dtype=np.float64)
            if self.dissection is None:
                return self.superlu.solve(b)
            out = np.empty_like(b)
            out[self.dissection] = self.superlu.solve(b[self.dissection])
            return out
        out = np.empty((self.shape[0], 3))
        b = np.ascontiguousarray(b, dtype=np.float64)
        if self.split is None:
            _ldl_solve3(*self._ldl, b, out)
        else:
            _ldl_solve3_split(*self._ldl, *self.split, b, out)
        return out


def splits(n: int) -> bool:
    """Whether ``Factor`` orders a matrix of n unknowns by nested dissection and splits
    its solve: from SPLIT_FROM on, on two threads (METIS permitting)."""
    return n >= SPLIT_FROM and nb.get_num_threads() > 1


def nested_dissection(a) -> np.ndarray | None:
    """METIS's nested dissection of a's pattern (old unknown at each new position), or
    None without pymetis."""
    if pymetis is None:
        return None
    a = a.tocsc()
    a.sort_indices()
    return dissection_order(a.indptr.astype(np.int64), a.indices.astype(np.int64), a.shape[0])


def _split_columns(lp, li, lx, inv_d, perm):
    """L's columns (and rows) renumbered: two sets of whole subtrees of its elimination
    tree, then the columns above them, each in its old order (a topological one, so L
    stays lower triangular, and each column's rows stay sorted: its rows are its
    ancestors, and those in its own set come before those above).  Takes and returns
    ``Factor._ldl``'s (lp, li, lx, inv_d, perm), and then (bounds, above) -- bounds (4,)
    the sets' column ranges, above (n,) each column's first entry in a row above the
    sets -- or None where no split pays (cholesky.py SPLIT_WORTH)."""
    n = len(lp) - 1
    count = np.diff(lp)
    # column j's parent is its first row below the diagonal
    parent = np.where(count > 1, li[np.minimum(lp[:-1] + 1, max(len(li) - 1, 0))], -1)
    post = _postorder(parent)  # old column at each postorder position
    at = np.empty(n, np.int64)
    at[post] = np.arange(n)
    post_parent = np.where(parent[post] >= 0, at[np.maximum(parent[post], 0)], -1)
    group = np.empty(n, np.int64)
    group[post] = _split(post_parent, count[post].astype(np.float64))
    if not (group == 1).any():
        return lp, li, lx, inv_d, perm, None
    order = np.argsort(group, kind="stable")  # old column at each new position
    new = np.empty(n, np.int64)
    new[order] = np.arange(n)
    lp, li, lx = _renumber(lp, li, lx, order, new)
    bounds = np.searchsorted(group[order], np.arange(4)).astype(np.int64)
    return lp, li, lx, inv_d[order], new[perm], (bounds, _first_row_from(lp, li, bounds[2]))


def _path_entries(lp: np.ndarray, bounds: np.ndarray) -> int:
    """Entries of the columns above the two sets plus those of the larger set."""
    per_set = np.diff(lp[bounds])
    return int(per_set[2] + max(per_set[0], per_set[1]))


@nb.njit(cache=True)
def _renumber(lp, li, lx, order, new):
    """L's CSC (lp, li, lx) with column order[j] as column j and row r as row new[r]."""
    n = len(lp) - 1
    out_p = np.empty(n + 1, np.int64)
    out_p[0] = 0
    for j in range(n):
        out_p[j + 1] = out_p[j] + lp[order[j] + 1] - lp[order[j]]
    out_i = np.empty(len(li), np.int64)
    out_x = np.empty(len(lx))
    for j in range(n):
        k0 = out_p[j] - lp[order[j]]
        for k in range(lp[order[j]], lp[order[j] + 1]):
            out_i[k0 + k] = new[li[k]]
            out_x[k0 + k] = lx[k]
    return out_p, out_i, out_x


@nb.njit(cache=True)
def _first_row_from(lp, li, row):
    """Each column's first entry (in li) whose row is at least ``row``."""
    n = len(lp) - 1
    out = np.empty(n, np.int64)
    for j in range(n):
        k = lp[j]
        while k < lp[j + 1] and li[k] < row:
            k += 1
        out[j] = k
    return out


@nb.njit(cache=True, fastmath=FASTMATH)
def _ldl_solve3(lp, li, lx, inv_d, perm, b, out):
    """out = P^T L^-T D^-1 L^-1 P b for three right-hand sides; L unit lower triangular
    in CSC with sorted rows (its diagonal first in each column).

    Its sweeps are ``_forward`` and ``_backward`` written out: on its own array z
    they ran 2-8% faster than the same loops as functions of z (as an argument, z may
    alias the factor's arrays), alternating in one process on the 10k point drag's
    factors with and without the isometric energy."""
    n = b.shape[0]
    z = np.empty((n, 3))
    for i in range(n):
        r = perm[i]
        z[r, 0] = b[i, 0]
        z[r, 1] = b[i, 1]
        z[r, 2] = b[i, 2]
    for j in range(n):  # L y = P b: column j scatters y[j] down
        z0, z1, z2 = z[j, 0], z[j, 1], z[j, 2]
        for k in range(lp[j] + 1, lp[j + 1]):
            r = li[k]
            v = lx[k]
            z[r, 0] -= v * z0
            z[r, 1] -= v * z1
            z[r, 2] -= v * z2
    for j in range(n - 1, -1, -1):  # L^T w = D^-1 y: row j of L^T is column j of L
        # two sums a coordinate, alternate entries: one sum is a chain of dependent
        # adds (0.56 against 0.27 ms on the 10k point drag's L, 224k entries)
        d = inv_d[j]
        s0, s1, s2 = z[j, 0] * d, z[j, 1] * d, z[j, 2] * d
        t0 = t1 = t2 = 0.0
        k, end = lp[j] + 1, lp[j + 1]
        while k + 1 < end:
            r, v = li[k], lx[k]
            q, u = li[k + 1], lx[k + 1]
            s0 -= v * z[r, 0]
            s1 -= v * z[r, 1]
            s2 -= v * z[r, 2]
            t0 -= u * z[q, 0]
            t1 -= u * z[q, 1]
            t2 -= u * z[q, 2]
            k += 2
        if k < end:
            r, v = li[k], lx[k]
            s0 -= v * z[r, 0]
            s1 -= v * z[r, 1]
            s2 -= v * z[r, 2]
        z[j, 0], z[j, 1], z[j, 2] = s0 + t0, s1 + t1, s2 + t2
    for i in range(n):
        r = perm[i]
        out[i, 0] = z[r, 0]
        out[i, 1] = z[r, 1]
        out[i, 2] = z[r, 2]


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _ldl_solve3_split(lp, li, lx, inv_d, perm, bounds, above, b, out):
    """``_ldl_solve3`` with L's columns in two sets and the columns above them
    (``_split_columns``): the forward sweep of the two sets side by side, each adding
    its updates of the rows above into a buffer of its own; then above, forward and
    backward; then the backward sweep of the two sets side by side (each writes its
    own rows and reads those above)."""
    n = b.shape[0]
    top = bounds[2]
    z = np.empty((n, 3))
    _permute_in(perm, b, z)
    buffers = np.zeros((2, n - top, 3))
    for t in nb.prange(2):
        _forward_set(lp, li, lx, z, bounds[t], bounds[t + 1], above, buffers[t], top)
    for r in range(n - top):
        for c in range(3):
            z[top + r, c] += buffers[0, r, c] + buffers[1, r, c]
    _forward(lp, li, lx, z, top, n)
    _backward(lp, li, lx, inv_d, z, top, n)
    for t in nb.prange(2):
        _backward(lp, li, lx, inv_d, z, bounds[t], bounds[t + 1])
    _permute_out(perm, z, out)


@nb.njit(cache=True)
def _permute_in(perm, b, z):
    for i in range(b.shape[0]):
        r = perm[i]
        z[r, 0] = b[i, 0]
        z[r, 1] = b[i, 1]
        z[r, 2] = b[i, 2]


@nb.njit(cache=True)
def _permute_out(perm, z, out):
    for i in range(out.shape[0]):
        r = perm[i]
        out[i, 0] = z[r, 0]
        out[i, 1] = z[r, 1]
        out[i, 2] = z[r, 2]


@nb.njit(cache=True, fastmath=FASTMATH)
def _forward(lp, li, lx, z, lo, hi):
    """L y = z over columns lo..hi-1 (z in place): column j scatters y[j] down its rows."""
    for j in range(lo, hi):
        z0, z1, z2 = z[j, 0], z[j, 1], z[j, 2]
        for k in range(lp[j] + 1, lp[j + 1]):
            r = li[k]
            v = lx[k]
            z[r, 0] -= v * z0
            z[r, 1] -= v * z1
            z[r, 2] -= v * z2


@nb.njit(cache=True, fastmath=FASTMATH)
def _forward_set(lp, li, lx, z, lo, hi, above, buffer, top):
    """``_forward`` over one set's columns lo..hi-1, each column's entries from
    above[j] on (its rows from ``top`` on, above the sets) into ``buffer`` at row - top."""
    for j in range(lo, hi):
        z0, z1, z2 = z[j, 0], z[j, 1], z[j, 2]
        mid = above[j]
        for k in range(lp[j] + 1, mid):
            r = li[k]
            v = lx[k]
            z[r, 0] -= v * z0
            z[r, 1] -= v * z1
            z[r, 2] -= v * z2
        for k in range(mid, lp[j + 1]):
            r = li[k] - top
            v = lx[k]
            buffer[r, 0] -= v * z0
            buffer[r, 1] -= v * z1
            buffer[r, 2] -= v * z2


@nb.njit(cache=True, fastmath=FASTMATH)
def _backward(lp, li, lx, inv_d, z, lo, hi):
    """L^T w = D^-1 y over columns hi-1..lo (z in place): row j of L^T is column j of L."""
    for j in range(hi - 1, lo - 1, -1):
        # two sums a coordinate, alternate entries: one sum is a chain of dependent
        # adds (0.56 against 0.27 ms on the 10k point drag's L, 224k entries)
        d = inv_d[j]
        s0, s1, s2 = z[j, 0] * d, z[j, 1] * d, z[j, 2] * d
        t0 = t1 = t2 = 0.0
        k, end = lp[j] + 1, lp[j + 1]
        while k + 1 < end:
            r, v = li[k], lx[k]
            q, u = li[k + 1], lx[k + 1]
            s0 -= v * z[r, 0]
            s1 -= v * z[r, 1]
            s2 -= v * z[r, 2]
            t0 -= u * z[q, 0]
            t1 -= u * z[q, 1]
            t2 -= u * z[q, 2]
            k += 2
        if k < end:
            r, v = li[k], lx[k]
            s0 -= v * z[r, 0]
            s1 -= v * z[r, 1]
            s2 -= v * z[r, 2]
        z[j, 0], z[j, 1], z[j, 2] = s0 + t0, s1 + t1, s2 + t2
