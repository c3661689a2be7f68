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
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.sparse.linalg import splu

from paperpbd.core.jit import FASTMATH


def symmetric_lu(a):
    """SuperLU of a symmetric positive definite matrix (CSC): a symmetric ordering and
    no pivoting, so that L and U keep the matrix's symmetry and fill."""
    return splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options={"SymmetricMode": True})


class Factor:
    """A = P^T L D L^T P from SuperLU's A = Pr^T L U Pc^T (scipy's convention) of a
    symmetric positive definite A, where Pr = Pc and U = D L^T; ``solve(b)`` for (n, 3)
    b.  Where SuperLU did pivot (A not positive definite), SuperLU's own solve."""

    def __init__(self, a):
        lu = symmetric_lu(a)
        self.shape = a.shape
        self.superlu = lu  # the fallback, and the benchmark's comparison
        self._ldl = None
        lower = lu.L  # SuperLU makes a new matrix at every access (1.2 ms at 10k vertices)
        # a factorisation's cost, the sum of the squared column counts of L (hybrid.py
        # prices Gauss-Newton's by it before that one exists)
        self.operations = float((np.diff(lower.indptr).astype(np.float64) ** 2).sum())
        if np.array_equal(lu.perm_r, lu.perm_c):
            lower = lower.tocsc()
            lower.sort_indices()
            self.nnz = lower.nnz
            self._ldl = (lower.indptr.astype(np.int64), lower.indices.astype(np.int64),
                         lower.data, 1.0 / lu.U.diagonal(), lu.perm_r.astype(np.int64))
        else:
            self.nnz = lower.nnz + lu.U.nnz

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b, b (n, 3) float64 (a new array)."""
        if self._ldl is None:
            return self.superlu.solve(np.asarray(b, dtype=np.float64))
        out = np.empty((self.shape[0], 3))
        _ldl_solve3(*self._ldl, np.ascontiguousarray(b, dtype=np.float64), out)
        return out


@nb.njit(cache=True, fastmath=FASTMATH)
def _ldl_solve3(lp, li, lx, inv_d, perm, b, out):
    """out = P^T L^-T D^-1 L^-1 P b for three right-hand sides; L unit lower triangular
    in CSC with sorted rows (its diagonal first in each column)."""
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
